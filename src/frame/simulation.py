"""The run loop.

A :class:`Simulation` couples a System, ForceField, Integrator and Backend
with observables, an optional H5MD trajectory and checkpoints. At each step
where something is due, it fetches the union of what the due observables
(and the trajectory writer) require from the engine once.

Example
-------
>>> import numpy as np, frame
>>> pos, L = frame.fcc_lattice(3, 0.8442)
>>> sys_ = frame.System(pos, frame.Box(L), velocities=frame.maxwell_boltzmann(np.ones(len(pos)), 0.72, 1))
>>> ff = frame.ForceField([frame.lj_term()])
>>> sim = frame.Simulation(sys_, ff, frame.VelocityVerlet(dt=0.005), observables=[frame.Thermo(every=10)])
>>> _ = sim.run(20)
>>> round(sim.results()["temperature"].value, 1) > 0
True
"""

from __future__ import annotations

import os
import time as _time

from .backends.base import force_pass_needs
from .errors import FrameError, SimulationError, ValidationError
from .io.h5md import H5MDWriter, read_checkpoint, write_checkpoint
from .observables import Observable, as_trigger
from .registry import get_registry
from .runctl import output_rank


def backend_options(cls) -> list[str]:
    """The keyword options a backend class accepts (``skin``, ``threads``, ``platform`` ...)."""
    import inspect

    sig = inspect.signature(cls.__init__)
    return [k for k, p in sig.parameters.items() if k != "self" and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]


def parse_option_value(text: str):
    """A backend option's value from its command-line text: true/false, none, an integer,
    a number, else the string (``"2"`` -> 2, ``"Reference"`` -> ``"Reference"``).

    >>> [parse_option_value(t) for t in ("2", "0.4", "none", "True", "CPU")]
    [2, 0.4, None, True, 'CPU']
    """
    low = text.lower()
    if low in ("true", "false"):
        return low == "true"
    if low == "none":
        return None
    try:
        return int(text)
    except ValueError:
        try:
            return float(text)
        except ValueError:
            return text


#: what a backend option's annotation allows, as the error names it
_TYPE_WORDS = {"int": "an integer", "float": "a number", "str": "a string", "bool": "true or false", "None": "none"}


def _annotation_types(annotation) -> tuple | None:
    """The names of the types a backend option's annotation allows (``"int | None"`` ->
    ``("int", "None")``), or None where it is absent or not of these simple types."""
    import inspect

    if annotation is inspect.Parameter.empty:
        return None
    text = annotation if isinstance(annotation, str) else getattr(annotation, "__name__", str(annotation))
    names = tuple(x.strip() for x in str(text).replace("NoneType", "None").split("|"))
    return names if all(n in _TYPE_WORDS for n in names) else None


def _fits(value, names: tuple) -> bool:
    """True when ``value`` has one of the types ``names`` (an integer fits a number;
    a bool fits neither)."""
    import numbers

    import numpy as np

    if value is None:
        return "None" in names
    if isinstance(value, (bool, np.bool_)):
        return "bool" in names
    if isinstance(value, numbers.Integral):
        return "int" in names or "float" in names
    if isinstance(value, numbers.Real):
        return "float" in names
    if isinstance(value, str):
        return "str" in names
    return False


def check_option_types(cls, options: dict) -> None:
    """Refuse, before any work, a backend option whose value is not of the type the
    backend's ``__init__`` annotates (``skin: float``, ``threads: int | None``): e.g.
    ``skin='abc'`` or ``threads=1.5``. Options without such an annotation pass."""
    import inspect

    sig = inspect.signature(cls.__init__)
    for key, value in options.items():
        p = sig.parameters.get(key)
        names = _annotation_types(p.annotation) if p is not None else None
        if names is not None and not _fits(value, names):
            what = " or ".join(_TYPE_WORDS[n] for n in names)
            raise ValidationError(
                f"backend {getattr(cls, 'name', cls.__name__)!r}: option {key} must be {what}, got {value!r}"
            )


def make_backend(backend=None, registry=None, *, prefer: dict | None = None, **options):
    """A Backend instance from a name (``"numba"``, ``"openmm"`` ...), a class or an instance.

    ``options`` are passed to the backend (``make_backend("openmm", platform="CPU",
    threads=2)``, ``make_backend("numba", skin=0.4, threads=1)``); one it does not
    accept is refused, naming those it does. ``prefer``: defaults a caller would like
    (a scene's ``skin``) applied only where the backend accepts them. An instance is
    returned as it is (options then refused: it is already built).

    >>> make_backend("numba", threads=1).options["threads"]
    1
    """
    from .backends.base import Backend

    reg = registry or get_registry()
    if backend is None:
        backend = "numba"
    if isinstance(backend, str):
        backend = reg.backend(backend)
    if isinstance(backend, type):
        accepted = backend_options(backend)
        bad = sorted(set(options) - set(accepted))
        if bad:
            raise ValidationError(
                f"backend {getattr(backend, 'name', backend.__name__)!r} has no option(s) "
                f"{', '.join(bad)}; it accepts: {', '.join(accepted) or 'none'}"
            )
        check_option_types(backend, options)
        kw = {k: v for k, v in (prefer or {}).items() if k in accepted and v is not None}
        kw.update(options)
        return backend(**kw)
    if isinstance(backend, Backend) or hasattr(backend, "compile"):
        if options:
            raise ValidationError(f"backend options {sorted(options)} given with an already built backend {backend!r}")
        return backend
    raise ValidationError(f"not a backend: {backend!r}")


def check_quantities(observables, forcefield, integrator, registry) -> None:
    """Refuse, before any work, an observable that requires a quantity (beyond
    positions, velocities, forces, energy, virial, images) that no term kind of
    the force field and not the integrator declares (``TermSpec.provides``,
    ``Integrator.provides``)."""
    from .api import declared_quantities
    from .backends.base import REQUIREMENTS

    have = set(getattr(integrator, "provides", ()))
    for t in forcefield:
        have |= set(getattr(registry.term_spec(t.kind), "provides", ()))
    for o in observables:
        for q in sorted(set(o.requires) - set(REQUIREMENTS) - have):
            who = declared_quantities(registry).get(q)
            raise ValidationError(
                f"observable {o.name!r} requires {q!r}, which nothing in this run provides"
                + (f" (declared by {', '.join(who)})" if who else " (no registered term or integrator declares it)")
            )


def engine_info(engine) -> dict:
    """What a compiled engine actually runs on: backend, platform, threads."""
    d = {"backend": getattr(engine, "backend_name", type(engine).__name__)}
    ctx = getattr(engine, "context", None)
    if ctx is not None:
        plat = ctx.getPlatform()
        d["platform"] = plat.getName()
        for prop in ("Threads", "DeterministicForces", "Precision"):
            try:
                d[prop.lower() if prop != "DeterministicForces" else "deterministic_forces"] = plat.getPropertyValue(
                    ctx, prop
                )
            except Exception:  # the platform has no such property
                pass
    elif d["backend"] in ("numba", "reference"):
        import numba

        count = getattr(engine, "thread_count", None)
        d["threads"] = int(count() if callable(count) else numba.get_num_threads())
    return d


def _check_particle_arrays(eng: dict, n: int) -> None:
    """Refuse checkpoint engine arrays of one row per particle whose shape is not (n, 3)
    (NumPy would broadcast a single row over every particle)."""
    import numpy as np

    for key in ("positions", "velocities", "images", "forces", "ref_positions"):
        if key not in eng:
            continue
        shape = np.shape(eng[key])
        if shape != (n, 3):
            raise ValueError(f"{key} of shape {shape}, the run has ({n}, 3)")


class Simulation:
    """Parameters
    ----------
    system, forcefield, integrator : the model
    backend : name (``numba``, ``reference``, ``openmm``) or Backend instance
    observables : list of :class:`Observable`
    trajectory : path of an H5MD file to write, or None
    trajectory_every : frames every n steps (also every observable row goes there)
    checkpoint : path of the checkpoint file, or None
    checkpoint_every : steps between checkpoints
    energy_drift_limit : stop when |E(t) − E(0)|/N exceeds this [energy] (needs energy each check)
    progress : show a progress bar (steps/s, ETA)
    """

    def __init__(
        self,
        system,
        forcefield,
        integrator,
        backend="numba",
        observables=(),
        trajectory=None,
        trajectory_every: int = 1000,
        checkpoint=None,
        checkpoint_every: int | None = None,
        energy_drift_limit: float | None = None,
        progress: bool = False,
        registry=None,
        parameters: dict | None = None,
        restart: bool = False,
        label: str = "run",
    ):
        from . import runctl

        self.registry = registry or get_registry()
        ctl = runctl.current()
        self.control = ctl
        self._replay = False  # restored by a RunControl: run() calls replay up to the checkpoint
        if ctl is not None:
            auto = ctl.next_checkpoint(label)
            if checkpoint is None:
                checkpoint = auto
            if checkpoint is not None and checkpoint_every is None:
                checkpoint_every = ctl.checkpoint_every
            if ctl.resume and checkpoint is not None and os.path.exists(checkpoint):
                restart = True
                self._replay = True
        self.checkpoint_wall = ctl.checkpoint_wall if ctl is not None else None
        system.validate()
        integrator.validate(system)
        self.system = system
        self.forcefield = forcefield
        self.integrator = integrator
        self.backend = make_backend(backend, self.registry)
        self.observables: list[Observable] = list(observables)
        names = [o.name for o in self.observables]
        if len(set(names)) != len(names):
            raise ValidationError(f"observable names must be unique, got {names}")
        for o in self.observables:
            o.setup(self)
        check_quantities(self.observables, forcefield, integrator, self.registry)
        self.engine = self.backend.compile(system, forcefield, integrator, self.registry)
        #: the ranks of a distributed engine (an mpi4py communicator), or None: then the run
        #: loop's decisions (chunk lengths, checkpoints by wall time, interrupts) are this
        #: process' own; with one they are rank 0's, shared (:func:`frame.mpi.agree`)
        self.comm = getattr(self.engine, "comm", None)
        if ctl is not None:
            info = engine_info(self.engine)
            if info not in ctl.engines:
                ctl.engines.append(info)
        self.trajectory_path = trajectory
        self.trajectory_trigger = as_trigger(trajectory_every) if trajectory else None
        self.checkpoint_path = checkpoint
        # a full copy of the state at every finite check, written to last_good.h5 next to the
        # checkpoint if the run blows up
        self.engine.keep_last_good = checkpoint is not None
        self.checkpoint_trigger = as_trigger(checkpoint_every) if (checkpoint and checkpoint_every) else None
        self.energy_drift_limit = energy_drift_limit
        self.progress = progress
        self.parameters = parameters or {}
        self.label = label
        self.writer = None
        self.wall_time = 0.0
        self._open = None
        self._last_ckpt = None  # wall clock of the last checkpoint by time (set at the first step)
        self.steps_done = 0
        self._target = 0  # steps_done at the end of the last run()/run_until() call (its target)
        #: (steps_done, stopped) at the end of each finished run()/run_until() call, in order
        #: (checkpointed): a resume replays the calls a checkpoint had finished from it
        self._calls: list = []
        self._finished: list = []  # the restored checkpoint's record (replay only)
        self.stopped = False  # run_until's criterion was met
        self.replayed = False  # the last run() call advanced nothing (replayed from a checkpoint)
        #: restored from a checkpoint at construction (code that prepares a fresh state, such as an
        #: energy minimisation, must not run again on a restored one)
        self.restored = bool(restart)
        self._e0 = None
        if restart:
            if not (checkpoint and os.path.exists(checkpoint)):
                raise ValidationError(f"restart requested but no checkpoint at {checkpoint!r}")
            self.load_checkpoint(checkpoint)
        if ctl is not None:
            ctl.claim(*(p for p in (trajectory, checkpoint) if p))  # listed before they are written
        if trajectory:
            self.writer = H5MDWriter(
                trajectory,
                system,
                mode="a" if restart else "w",
                truncate_step=self.engine.step if restart else None,
                parameters=self.parameters,
            )

    # ------------------------------------------------------------------ api
    @property
    def step(self) -> int:
        return self.engine.step

    def _due(self, step):
        obs = [o for o in self.observables if o.trigger.due(step)]
        traj = self.trajectory_trigger is not None and self.trajectory_trigger.due(step)
        ckpt = self.checkpoint_trigger is not None and self.checkpoint_trigger.due(step)
        return obs, traj, ckpt

    def _next(self, step, end):
        cands = [end]
        for o in self.observables:
            cands.append(o.trigger.next(step))
        for t in (self.trajectory_trigger, self.checkpoint_trigger):
            if t is not None:
                cands.append(t.next(step))
        return min(cands)

    def _requires(self, obs, traj) -> set:
        req = set()
        for o in obs:
            req |= set(o.requires)
        if traj:
            req |= {"positions", "velocities", "images"}
        if self.energy_drift_limit is not None:
            req |= {"energy", "velocities"}
        return req

    def _sample(self, step, first=False):
        obs, traj, ckpt = self._due(step)
        req = self._requires(obs, traj)
        if not req and not ckpt:
            return
        st = self.engine.fetch(req)
        if self.energy_drift_limit is not None and st.potential_energy is not None:
            e = (st.kinetic_energy + st.potential_energy) / st.n
            if self._e0 is None:
                self._e0 = e
            elif abs(e - self._e0) > self.energy_drift_limit:
                raise SimulationError(
                    f"energy drift {e - self._e0:+.3e} per particle at step {st.step} exceeds the limit "
                    f"{self.energy_drift_limit:g}: time step too large or forces discontinuous",
                    step=st.step,
                    quantity="total energy",
                )
        for o in obs:
            row = o.record(st)
            if self.writer is not None and row:
                self.writer.write_observable(o.name, st.step, st.time, row, o.units)
        if traj and self.writer is not None:
            self.writer.write_frame(st)
        if ckpt and not first:
            self.save_checkpoint()

    def run(self, n_steps: int) -> Simulation:
        """Advance ``n_steps`` steps, sampling what is due.

        Under a resumed :class:`frame.runctl.RunControl` the calls replay: the
        steps the checkpoint already holds are not advanced again (see
        :mod:`frame.runctl`)."""
        if isinstance(n_steps, bool) or int(n_steps) != n_steps or n_steps < 0:
            raise ValidationError(f"n_steps must be a non-negative integer, got {n_steps!r}")
        if self._replay_finished():
            self.replayed = int(n_steps) > 0
            return self
        self._target += int(n_steps)
        todo = int(n_steps)
        if self._replay:
            todo = max(0, self._target - self.steps_done)
        self.replayed = todo == 0 and int(n_steps) > 0
        if self.control is not None and self.control.dry_run:
            self._probe(int(n_steps))
        self._advance_steps(todo)
        self._calls.append((self.steps_done, False))
        if todo and self.checkpoint_path and self.control is not None:
            self.save_checkpoint()  # the end of every call: a resume restores finished phases at their end
        return self

    def _replay_finished(self) -> bool:
        """On a resume, True when the call about to run had finished before the checkpoint:
        the counters are set to its end (``stopped`` as it ended) and it advances nothing.
        The restored steps may lie beyond it, in a later call of this simulation (a
        ``run()`` after a ``run_until()``): that call then advances only its remainder."""
        k = len(self._calls)
        if not (self._replay and k < len(self._finished)):
            return False
        end, stopped = self._finished[k]
        self._target = end
        self.stopped = stopped
        self._calls.append((end, stopped))
        return True

    def run_until(self, stop, max_steps: int, every: int) -> Simulation:
        """Advance in blocks of ``every`` steps until ``stop(self)`` is true at a
        block boundary (boundaries at multiples of ``every`` steps of this
        simulation) or ``max_steps`` steps of this simulation are done (counted
        from its start, over all calls); sets :attr:`stopped` (False when the
        bound ended the call).

        The criterion is evaluated only on states an uninterrupted run also
        reaches, so a resumed run stops at the same step."""
        if int(every) < 1 or int(max_steps) < 0:
            raise ValidationError(f"run_until needs every >= 1 and max_steps >= 0, got {every}, {max_steps}")
        every, max_steps = int(every), int(max_steps)
        if self.control is not None and self.control.dry_run:
            self._probe(max_steps)
        if self._replay_finished():
            return self
        start = self._target
        self.stopped = False
        # resumed inside this call at a block boundary: the checkpoint may have been written
        # before the criterion was evaluated there (by wall time, at the end of the block)
        at_boundary = self.steps_done % every == 0 or self.steps_done >= max_steps
        if self._replay and self.steps_done > start and at_boundary and stop(self):
            self.stopped = True
        while not self.stopped and self.steps_done < max_steps:
            nxt = min((self.steps_done // every + 1) * every, max_steps)
            self._advance_steps(nxt - self.steps_done)
            if stop(self):
                self.stopped = True
        self._target = self.steps_done
        self._calls.append((self.steps_done, self.stopped))
        if self.checkpoint_path and self.control is not None:
            self.save_checkpoint()
        return self

    def _probe(self, n_requested):
        """Dry run: time a few steps (after one that compiles), record, stop.
        Blocks of doubling length until one takes >= 0.2 s (or holds
        ``probe_steps`` x 64 steps); the rate of the last block counts (rank 0's
        clock decides for every rank). The first block never counts: kernels
        compiled on a cold cache at the first neighbour rebuild fall into it (a
        cold-cache estimate was 25x too high)."""
        from .mpi import agree
        from .runctl import DryRunStop, Probe

        self.engine.advance(1)
        k, dt = max(1, self.control.probe_steps), float("nan")
        first = True
        while True:
            t0 = _time.perf_counter()
            self.engine.advance(k)
            el = _time.perf_counter() - t0
            enough = not first and (el >= 0.2 or k >= 64 * self.control.probe_steps)
            (done, dt), _ = agree(self.comm, (enough, el / k), None)
            if done:
                break
            first = False
            k *= 2
        self.control.probes.append(Probe(self.label, self.system.n, int(n_requested), k, dt))
        raise DryRunStop

    def _agree(self, cap: int, last_ckpt: float, end: int):
        """(pending signal, checkpoint by wall time now?, steps in the next chunk) before
        the next chunk: rank 0's clock decides, and a signal on any rank stops every rank
        (:func:`frame.mpi.agree`), so that all run the same steps and stop at the same one."""
        from .mpi import agree
        from .runctl import pending_interrupt

        due = bool(
            self.checkpoint_wall and self.checkpoint_path and _time.perf_counter() - last_ckpt > self.checkpoint_wall
        )
        what = f"agreeing on the next chunk at step {self.engine.step} of {self.label!r} (run to step {end})"
        (cap, due), sig = agree(self.comm, (cap, due), pending_interrupt(), what)
        return sig, due, cap

    def _advance_steps(self, n_steps: int) -> None:
        eng = self.engine
        end = eng.step + int(n_steps)
        bar = None
        if self.progress and n_steps > 0 and output_rank():
            from tqdm.auto import tqdm

            bar = tqdm(total=int(n_steps), unit="step", desc=self.label, dynamic_ncols=True, leave=True)
        t0 = _time.perf_counter()
        start_step = eng.step
        self._open = (start_step, t0)  # counters of the call in progress (for checkpoints)
        if self._last_ckpt is None:
            self._last_ckpt = t0  # kept across calls: run_until's short blocks still see the wall clock
        # chunks of at most ~0.5 s so that interrupts and wall-time checkpoints are seen;
        # splitting a stretch with nothing due does not change a bit of the trajectory
        cap = 8
        try:
            if self.steps_done == 0 and not any(len(o.steps) for o in self.observables):
                self._sample(eng.step, first=True)
            while True:
                sig, due, cap = self._agree(cap, self._last_ckpt, end)
                if due:
                    self.save_checkpoint()
                    self._last_ckpt = _time.perf_counter()
                if sig is not None or eng.step >= end:
                    break
                nxt = min(self._next(eng.step, end), eng.step + cap)
                obs, traj, _ = self._due(nxt)
                need = force_pass_needs(self._requires(obs, traj))
                before = eng.step
                tc = _time.perf_counter()
                eng.advance(nxt - eng.step, need)
                el = _time.perf_counter() - tc
                cap = int(min(max(1, cap * 2 if el < 0.25 else cap // 2 if el > 1.0 else cap), 1 << 20))
                self._sample(eng.step)
                if bar is not None:
                    bar.update(eng.step - before)
            if sig is not None:
                self._interrupted(sig)
        except SimulationError as exc:
            self._on_blowup(exc)
            raise
        finally:
            self.wall_time += _time.perf_counter() - t0
            self.steps_done += eng.step - start_step
            self._open = None
            if bar is not None:
                bar.close()
            if self.writer is not None and self.writer.f is not None:
                self.writer.flush()

    def _counters(self):
        """(steps done, wall seconds) including the call in progress."""
        if self._open is None:
            return self.steps_done, self.wall_time
        s0, t0 = self._open
        return self.steps_done + self.engine.step - s0, self.wall_time + _time.perf_counter() - t0

    def _interrupted(self, signum):
        import signal as _signal

        from .runctl import RunInterrupted

        name = {_signal.SIGINT: "SIGINT", _signal.SIGTERM: "SIGTERM"}.get(signum, f"signal {signum}")
        msg = f"{name} at step {self.engine.step} of {self.label}"
        if self.checkpoint_path:
            self.save_checkpoint()
            msg += f"; checkpoint written to {self.checkpoint_path}"
        self.close()
        raise RunInterrupted(msg, signum=signum, step=self.engine.step)

    def _on_blowup(self, exc):
        good = self.engine.last_good
        if good is not None and "positions" in good and self.checkpoint_path:
            path = os.path.join(os.path.dirname(os.path.abspath(self.checkpoint_path)), "last_good.h5")
            write_checkpoint(path, good, {"step": int(good["step"]), "reason": str(exc)})
            exc.args = (exc.args[0] + f" Last good frame saved to {path}.",)
        if self.writer is not None:
            self.writer.close()

    def close(self):
        if self.writer is not None:
            self.writer.close()

    # ---------------------------------------------------------- checkpoints
    def save_checkpoint(self, path=None) -> str:
        import numpy as np

        path = path or self.checkpoint_path
        if path is None:
            raise ValidationError("no checkpoint path given")
        if self.writer is not None and self.writer.f is not None:
            self.writer.flush()  # every sample up to this step in the file: a resume truncates there
        data = {f"engine/{k}": v for k, v in self.engine.get_checkpoint().items()}
        for o in self.observables:
            for k, v in o.get_state().items():
                data[f"observables/{o.name}/{k}"] = v
        steps, wall = self._counters()
        data["run/call_ends"] = np.array([c[0] for c in self._calls], np.int64)
        data["run/call_stopped"] = np.array([c[1] for c in self._calls], np.int64)
        if self.control is not None:
            self.control.claim(path)  # listed before it is written: a kill mid-write leaves it listed
        write_checkpoint(
            path,
            data,
            {
                "step": int(self.engine.step),
                "backend": self.engine.backend_name,
                "steps_done": int(steps),
                "wall_seconds": float(wall),
                "stopped": int(self.stopped),
                "label": self.label,
                "n_particles": int(self.system.n),
                **(self.control.checkpoint_attrs() if self.control is not None else {}),
            },
        )
        return path

    def load_checkpoint(self, path) -> None:
        """Restore engine, counters and observables from the checkpoint ``path``; a damaged
        file (:class:`frame.DamagedFileError`) or one that does not fit this run (other
        particle count, backend or array shapes: :class:`ValidationError`) names it."""
        import numpy as np

        from .io.record import damaged_checkpoint, mismatched_checkpoint

        try:
            data, attrs = read_checkpoint(path)
        except (OSError, RuntimeError, ValueError, KeyError) as exc:
            raise damaged_checkpoint(path, exc) from None
        eng = {k[7:]: v for k, v in data.items() if k.startswith("engine/")}
        if attrs.get("backend") not in (None, self.engine.backend_name):
            raise ValidationError(
                f"checkpoint {path} was written by backend {attrs.get('backend')!r}, not {self.engine.backend_name!r}"
            )
        if "n_particles" in attrs and int(attrs["n_particles"]) != self.system.n:
            raise ValidationError(
                f"checkpoint {path} holds {int(attrs['n_particles'])} particles, this run "
                f"{self.system.n}: it belongs to another run (parameters changed?)"
            )
        try:
            _check_particle_arrays(eng, self.system.n)
            self.engine.set_checkpoint(eng)
            self.steps_done = int(attrs.get("steps_done", 0))
            self.wall_time = float(attrs.get("wall_seconds", 0.0))
            self.stopped = bool(int(attrs.get("stopped", 0)))
            ends = np.asarray(data.get("run/call_ends", []), np.int64).reshape(-1)
            flags = np.asarray(data.get("run/call_stopped", []), np.int64).reshape(-1)
            self._finished = [(int(e), bool(f)) for e, f in zip(ends, flags)]
            for o in self.observables:
                pre = f"observables/{o.name}/"
                o.set_state({k[len(pre) :]: v for k, v in data.items() if k.startswith(pre)})
        except FrameError:
            raise
        except (ValueError, TypeError, KeyError, IndexError) as exc:
            raise mismatched_checkpoint(path, exc) from None

    # -------------------------------------------------------------- results
    def results(self) -> dict:
        out = {}
        for o in self.observables:
            out.update(o.results())
        return out

    def performance(self) -> dict:
        n = self.system.n
        ps = n * self.steps_done / self.wall_time if self.wall_time > 0 else float("nan")
        return {
            "wall_seconds": self.wall_time,
            "steps": self.steps_done,
            "particle_steps_per_second": ps,
            "wall_seconds_per_time_unit": self.wall_time / max(self.steps_done * self.integrator.dt, 1e-300),
        }

    def to_system(self):
        return self.engine.to_system()
