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
>>> sim.run(20)
>>> round(sim.results()["temperature"].value, 1) > 0
True
"""
from __future__ import annotations

import os
import time as _time

import numpy as np

from .backends.base import force_pass_needs
from .errors import SimulationError, ValidationError
from .io.h5md import H5MDWriter, read_checkpoint, write_checkpoint
from .observables import Observable, as_trigger


def make_backend(backend, registry=None):
    """A Backend instance from a name, a class or an instance."""
    from .backends.base import Backend
    from .registry import get_registry
    reg = registry or get_registry()
    if backend is None:
        backend = "numba"
    if isinstance(backend, str):
        return reg.backend(backend)()
    if isinstance(backend, type):
        return backend()
    if isinstance(backend, Backend) or hasattr(backend, "compile"):
        return backend
    raise ValidationError(f"not a backend: {backend!r}")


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

    def __init__(self, system, forcefield, integrator, backend="numba", observables=(), trajectory=None,
                 trajectory_every: int = 1000, checkpoint=None, checkpoint_every: int | None = None,
                 energy_drift_limit: float | None = None, progress: bool = False, registry=None,
                 parameters: dict | None = None, restart: bool = False, label: str = "run"):
        from .registry import get_registry
        self.registry = registry or get_registry()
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
        self.engine = self.backend.compile(system, forcefield, integrator, self.registry)
        self.trajectory_path = trajectory
        self.trajectory_trigger = as_trigger(trajectory_every) if trajectory else None
        self.checkpoint_path = checkpoint
        self.engine.keep_last_good = checkpoint is not None   # last_good.h5 goes next to the checkpoint
        self.checkpoint_trigger = as_trigger(checkpoint_every) if (checkpoint and checkpoint_every) else None
        self.energy_drift_limit = energy_drift_limit
        self.progress = progress
        self.parameters = parameters or {}
        self.label = label
        self.writer = None
        self.wall_time = 0.0
        self.steps_done = 0
        self._e0 = None
        if restart:
            if not (checkpoint and os.path.exists(checkpoint)):
                raise ValidationError(f"restart requested but no checkpoint at {checkpoint!r}")
            self.load_checkpoint(checkpoint)
        if trajectory:
            self.writer = H5MDWriter(trajectory, system, mode="a" if restart else "w",
                                     truncate_step=self.engine.step if restart else None, parameters=self.parameters)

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
                    step=st.step, quantity="total energy")
        for o in obs:
            row = o.record(st)
            if self.writer is not None and row:
                self.writer.write_observable(o.name, st.step, st.time, row, o.units)
        if traj and self.writer is not None:
            self.writer.write_frame(st)
        if ckpt and not first:
            self.save_checkpoint()

    def run(self, n_steps: int) -> "Simulation":
        """Advance ``n_steps`` steps, sampling what is due."""
        if int(n_steps) != n_steps or n_steps < 0:
            raise ValidationError(f"n_steps must be a non-negative integer, got {n_steps!r}")
        eng = self.engine
        end = eng.step + int(n_steps)
        bar = None
        if self.progress and n_steps > 0:
            from tqdm.auto import tqdm
            bar = tqdm(total=int(n_steps), unit="step", desc=self.label, dynamic_ncols=True, leave=True)
        t0 = _time.perf_counter()
        start_step = eng.step
        try:
            if self.steps_done == 0 and not any(len(o.steps) for o in self.observables):
                self._sample(eng.step, first=True)
            while eng.step < end:
                nxt = self._next(eng.step, end)
                obs, traj, _ = self._due(nxt)
                need = force_pass_needs(self._requires(obs, traj))
                before = eng.step
                eng.advance(nxt - eng.step, need)
                self._sample(eng.step)
                if bar is not None:
                    bar.update(eng.step - before)
        except SimulationError as exc:
            self._on_blowup(exc)
            raise
        finally:
            self.wall_time += _time.perf_counter() - t0
            self.steps_done += eng.step - start_step
            if bar is not None:
                bar.close()
            if self.writer is not None and self.writer.f is not None:
                self.writer.f.flush()
        return self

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
        path = path or self.checkpoint_path
        if path is None:
            raise ValidationError("no checkpoint path given")
        data = {f"engine/{k}": v for k, v in self.engine.get_checkpoint().items()}
        for o in self.observables:
            for k, v in o.get_state().items():
                data[f"observables/{o.name}/{k}"] = v
        write_checkpoint(path, data, {"step": int(self.engine.step), "backend": self.engine.backend_name,
                                      "steps_done": int(self.steps_done)})
        return path

    def load_checkpoint(self, path) -> None:
        data, attrs = read_checkpoint(path)
        eng = {k[7:]: v for k, v in data.items() if k.startswith("engine/")}
        if attrs.get("backend") not in (None, self.engine.backend_name):
            raise ValidationError(f"checkpoint {path} was written by backend {attrs.get('backend')!r}, "
                                  f"not {self.engine.backend_name!r}")
        self.engine.set_checkpoint(eng)
        self.steps_done = int(attrs.get("steps_done", 0))
        for o in self.observables:
            pre = f"observables/{o.name}/"
            o.set_state({k[len(pre):]: v for k, v in data.items() if k.startswith(pre)})

    # -------------------------------------------------------------- results
    def results(self) -> dict:
        out = {}
        for o in self.observables:
            out.update(o.results())
        return out

    def performance(self) -> dict:
        n = self.system.n
        ps = n * self.steps_done / self.wall_time if self.wall_time > 0 else float("nan")
        return {"wall_seconds": self.wall_time, "steps": self.steps_done, "particle_steps_per_second": ps,
                "wall_seconds_per_time_unit": self.wall_time / max(self.steps_done * self.integrator.dt, 1e-300)}

    def to_system(self):
        return self.engine.to_system()
