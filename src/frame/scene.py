"""Scenes: named, validated recipes that build and run a simulation.

A scene declares its parameters (:class:`frame.Param`: default, unit,
bounds, doc) and presets (``default``: laptop, about a minute; ``paper``: the
thesis' sizes). Backend settings (threads, platform, precision ...) are
not scene parameters: they are ``backend_options`` (``--backend-option
KEY=VALUE``), which win over a preset's defaults (``preset_backend_options``)
and those over the scene's ``backend_preferences()``. A scene
implements three stages with data between them (:mod:`frame.rundata`):

- ``simulate(self, out, progress) -> RunData``: build System, ForceField,
  Integrator and Observables, run them, keep what analysis needs;
- ``analyse(cls, params, data) -> {name: Result}`` (a classmethod: pure, no
  engine and no scene state);
- ``plot(cls, params, data, results, out) -> {name: path}``.

:meth:`Scene.run` wraps them: output folder, ``rundata.h5`` (the analysis
reads the copy saved there), ``summary.json``, plots; ``frame analyse OUT
[--set ...]`` (:func:`analyse_run`) analyses a stored run again with other
``analysis_parameters``. The registry refuses a scene without ``simulate`` and
``analyse``.

Example
-------
>>> import frame
>>> scene = frame.scene("lj.fluid", n_cells=3, n_equil=20, n_steps=40)
>>> result = scene.run(out=None, progress=False)
>>> result["temperature"].unit
'epsilon/k_B'
"""

from __future__ import annotations

import json
import os
import platform
import re
import time as _time
import warnings
from dataclasses import dataclass, field

from .errors import DamagedFileError, ValidationError, suggest
from .forcefield import REQUIRED
from .observables import Result
from .registry import get_registry
from .rundata import RunData


class UntestedSetting(UserWarning):
    """A scene parameter set beyond what the scene's trade-off table measured."""


@dataclass
class SceneResult:
    """Results of a scene run: scalar/array :class:`Result` by name, files written."""

    scene: str
    results: dict
    parameters: dict
    files: dict = field(default_factory=dict)
    performance: dict = field(default_factory=dict)

    def __getitem__(self, key) -> Result:
        if key not in self.results:
            raise KeyError(f"no result {key!r}{suggest(key, self.results)}")
        return self.results[key]

    def __contains__(self, key):
        return key in self.results

    def keys(self):
        return self.results.keys()

    def scalars(self) -> dict:
        import numpy as np

        return {k: r for k, r in self.results.items() if np.ndim(r.value) == 0}


class Scene:
    """Base class of scenes. Subclasses set ``name``, ``description``,
    ``parameters`` (list of Param), ``presets`` and implement ``execute``.
    ``tradeoff_knobs`` maps knob names to 'low' or 'high' (which end is the
    most accurate) or, for non-numeric knobs, to the most accurate value;
    ``tradeoff_metrics`` lists result names compared across knob values;
    ``tradeoff_references`` gives their exact values where physics fixes them
    (see :mod:`frame.tradeoff`)."""

    name = "scene"
    description = ""
    parameters: list = []
    presets: dict = {"default": {}, "paper": {}}
    units = "lj"
    tradeoff_knobs: dict = {}
    #: knobs that are backend options, not scene parameters (``{"precision": "double"}``): a
    #: trade-off point passes them to its backend (``--backend-option``), as ``tradeoff_knobs``
    #: declares them (the most accurate end or value)
    tradeoff_backend_knobs: dict = {}
    tradeoff_metrics: tuple = ()
    #: knobs that change the statistics, not the cost per time unit (run length)
    tradeoff_statistical_knobs: tuple = ()
    #: exact values of metrics where physics fixes them: a number, or the name of the
    #: scene parameter that holds it (``{"energy_drift": 0.0, "temperature": "kT"}``)
    tradeoff_references: dict = {}
    #: the trade-off report's cost axis: None (wall seconds per simulated time unit of the
    #: production phase) or a performance key such as "total_wall_seconds"
    tradeoff_cost: str | None = None
    #: step-count parameters that a ``dt`` trade-off scales by dt0/dt, so that every point
    #: simulates the same time (equilibration and production)
    tradeoff_time_steps: tuple = ()
    #: parameters that only ``analyse``/``plot`` read: ``frame analyse OUT --set`` may change them
    analysis_parameters: tuple = ()
    #: knob -> (low, high, what the trade-off table measured there): a value outside the
    #: range a scene's trade-off table tested prints one warning quoting the table
    tested_ranges: dict = {}
    #: small parameter values with which the registry's tests run the scene end to end
    #: (a staged scene's re-analysis test; seconds, not physics)
    smoke_overrides: dict = {}
    #: the smoke run takes more than ~20 s: the registry's re-analysis test of it is in the
    #: slow tier, and the scene's own default test calls frame.testing.check_reanalysis
    smoke_slow: bool = False
    #: backend options of the registry's smoke runs (beside :attr:`smoke_overrides`, which are
    #: scene parameters only), e.g. ``{"threads": 1}``
    smoke_backend_options: dict = {}
    #: default backend options of a preset, ``{preset: {option: value}}`` (e.g. a test preset's
    #: ``{"platform": "Reference"}``): a scene of that preset gets those its backend accepts,
    #: under the explicit ``backend_options`` (``--backend-option``), which win; they are recorded
    #: in run.json with the explicit ones. Backend settings are never scene parameters
    preset_backend_options: dict = {}
    #: parameters an earlier version declared that a stored run's run.json may still hold and
    #: that no longer exist (backend settings, now backend options): ``frame analyse`` of such a
    #: run leaves them out (they never reached the analysis); a resume of it is refused
    retired_parameters: tuple = ()
    #: parameters that set the particle count: the memory guard names them when it refuses
    size_parameters: tuple = ()
    #: memory model (:mod:`frame.memory`): bytes per particle of the engine's and the scene's
    #: per-particle arrays; with ``memory_per_neighbour`` the numba MD engine's (lj.fluid: 2.3 kB
    #: per particle measured at 78 neighbours, 2048 + 16 x 78 = 3.3 kB modelled; README "Memory")
    memory_per_particle: int = 2048
    #: bytes per neighbour-list entry per particle (int32 half table for the fullest row, the
    #: full list, the table a rebuild allocates beside the old one)
    memory_per_neighbour: int = 16
    #: what a run adds before its particles count: numba compiling the kernels on a cold cache
    #: (130 MiB measured), engine and library work space [bytes]
    memory_runtime: int = 256 * 1024**2

    def __init__(self, preset: str = "default", backend=None, backend_options: dict | None = None, **overrides):
        if preset not in self.presets:
            raise ValidationError(f"scene {self.name!r} has no preset {preset!r}{suggest(preset, self.presets)}")
        self.preset = preset
        if isinstance(backend, str):
            get_registry().backend(backend)  # unknown backend: clear error before work
        self.backend = backend
        #: options of the backend built by name (``make_backend(name, **options)``): threads,
        #: platform, precision, device_index, skin ... (they win over the scene's preferences);
        #: the explicit ones over the preset's defaults (:attr:`preset_backend_options`)
        self.backend_options = {**self._preset_options(), **self._checked_options(backend_options)}
        given = {**self.presets[preset], **overrides}
        self.params = self.validate(given)
        self.warnings = self.untested()
        for w in self.warnings:
            warnings.warn(w, UntestedSetting, stacklevel=2)

    def _checked_options(self, options) -> dict:
        """The explicit backend options, refused (before any work) where the backend built by
        name does not accept one or a value has the wrong type, or the backend is an instance."""
        options = dict(options or {})
        if not options:
            return options
        from .simulation import backend_options as accepted_options
        from .simulation import check_option_types

        if self.backend is not None and not isinstance(self.backend, str):
            raise ValidationError("backend_options go with a backend name, not a built backend")
        cls = get_registry().backend(self.backend or self.default_backend)
        bad = sorted(set(options) - set(accepted_options(cls)))
        if bad:
            raise ValidationError(
                f"backend {cls.name!r} has no option(s) {', '.join(bad)}; it accepts: "
                f"{', '.join(accepted_options(cls))}"
            )
        check_option_types(cls, options)
        return options

    def _preset_options(self) -> dict:
        """The preset's default backend options (:attr:`preset_backend_options`) that the
        backend built by name accepts (a preset written for OpenMM may run on LAMMPS); none
        for a backend given built."""
        defaults = dict(self.preset_backend_options.get(self.preset, {}))
        if not defaults or (self.backend is not None and not isinstance(self.backend, str)):
            return {}
        from .simulation import backend_options as accepted_options
        from .simulation import check_option_types

        cls = get_registry().backend(self.backend or self.default_backend)
        kept = {k: v for k, v in defaults.items() if k in accepted_options(cls)}
        check_option_types(cls, kept)
        return kept

    def untested(self) -> list:
        """One line per parameter set outside the range the scene's trade-off table tested
        (:attr:`tested_ranges`), quoting what the table measured."""
        out = []
        for name, (low, high, measured) in self.tested_ranges.items():
            v = self.params.get(name)
            if isinstance(v, (int, float)) and not isinstance(v, bool) and not (low <= v <= high):
                out.append(
                    f"{self.name}: {name}={v:g} lies outside the range its trade-off table tested "
                    f"({low:g} to {high:g}): {measured}"
                )
        return out

    @classmethod
    def validate(cls, given: dict) -> dict:
        known = {p.name: p for p in cls.parameters}
        for k in given:
            if k not in known:
                raise ValidationError(f"scene {cls.name!r}: unknown parameter {k!r}{suggest(k, known)}")
        out = {}
        for p in cls.parameters:
            if p.name in given:
                out[p.name] = p.check(given[p.name], f"scene {cls.name!r}")
            elif p.default is REQUIRED:
                raise ValidationError(f"scene {cls.name!r}: missing parameter {p.name!r}")
            else:
                out[p.name] = p.default
        cls.check(out)
        return out

    @classmethod
    def check(cls, params: dict) -> None:
        """Cross-parameter validation (override)."""

    @classmethod
    def parse_value(cls, key: str, text: str):
        """Convert a CLI ``--set key=value`` string to the parameter's type."""
        known = {p.name: p for p in cls.parameters}
        if key not in known:
            raise ValidationError(f"scene {cls.name!r}: unknown parameter {key!r}{suggest(key, known)}")
        p = known[key]
        if p.choices is not None:
            return parse_choice(p, text)
        if p.kind is bool:
            if text.lower() in ("1", "true", "yes", "on"):
                return True
            if text.lower() in ("0", "false", "no", "off"):
                return False
            raise ValidationError(f"{key} must be true/false, got {text!r}")
        if p.kind in (int, float):
            # numbers are checked (integer, finite, range) by Param.check
            try:
                return int(text) if p.kind is int else float(text)
            except ValueError:
                try:
                    return float(text)
                except ValueError:
                    what = "an integer" if p.kind is int else "a number"
                    raise ValidationError(f"{key} must be {what}, got {text!r}") from None
        return text

    # -- to implement: a staged scene ---------------------------------------------
    def simulate(self, out: str | None, progress: bool) -> RunData:
        """Build and run the simulations; return what the analysis needs (:class:`frame.RunData`)."""
        raise NotImplementedError

    @classmethod
    def analyse(cls, params: dict, data: RunData) -> dict:
        """Results {name: :class:`frame.Result`} from the parameters and the run data alone."""
        raise NotImplementedError

    @classmethod
    def plot(cls, params: dict, data: RunData, results: dict, out: str) -> dict:
        """Write PNG plots of the results (and the geometry) into ``out``; return name -> path."""
        return {}

    def _work(self, out, progress):
        """Run the scene's simulation stage: its RunData."""
        return self.simulate(out, progress)

    def _conclude(self, out, work, writes: bool, ctl=None):
        """(results, files, performance, data) from the work: the data is saved to
        ``out/rundata.h5`` and analysed as read back from there."""
        data = work
        if writes:
            if ctl is not None:
                ctl.claim(os.path.join(out, "rundata.h5"))
            data.save(out)
            data = RunData.load(out)
        results = type(self).analyse(dict(self.params), data)
        return results, dict(data.files), dict(data.performance), data

    # -- backends ----------------------------------------------------------------
    #: term kinds and integrator names the scene builds (for the backend check)
    term_kinds: tuple = ()
    integrator_names: tuple = ()

    @classmethod
    def supported_backends(cls, registry=None) -> list:
        """Registered backends that implement every term and integrator of the scene."""
        reg = registry or get_registry()
        impls = reg.implementations()
        need = tuple(cls.term_kinds) + tuple(cls.integrator_names)
        return sorted(b for b in reg.backends if all(b in impls.get(k, ()) for k in need))

    def check_backend(self) -> None:
        """Refuse, before any work, a backend that lacks a term or integrator of the scene."""
        b = self.backend
        if b is None or not (self.term_kinds or self.integrator_names):
            return
        name = b if isinstance(b, str) else getattr(b, "name", None)
        if name is None:
            return
        impls = get_registry().implementations()
        lacks = [k for k in tuple(self.term_kinds) + tuple(self.integrator_names) if name not in impls.get(k, ())]
        if lacks:
            ok = ", ".join(self.supported_backends()) or "none installed"
            raise ValidationError(
                f"scene {self.name!r} cannot run on backend {name!r}: it lacks "
                f"{', '.join(lacks)} (backends that run this scene: {ok})"
            )

    # -- memory known before work (frame.memory) ----------------------------------
    def estimated_particles(self) -> int | None:
        """Particles of the largest system the scene builds, from its parameters alone
        (nothing is built); None where the scene cannot tell (then only the other terms
        of :meth:`estimated_memory` count). Override."""
        return None

    def memory_neighbours(self) -> float:
        """Neighbours per particle within the neighbour-list cut-off (cut-off + skin) at the
        scene's density (:func:`frame.memory.neighbours`). Default: a dense liquid at a long
        cut-off (:data:`frame.memory.DEFAULT_NEIGHBOURS`)."""
        from .memory import DEFAULT_NEIGHBOURS

        return DEFAULT_NEIGHBOURS

    def memory_extras(self) -> dict:
        """Large things the scene keeps besides its particles: {name: :func:`frame.memory.term`}
        (maps, sample buffers, kept positions, a dense matrix). Override."""
        return {}

    def estimated_memory(self) -> dict:
        """The peak memory of a run from the parameters (:func:`frame.memory.estimate`): bytes
        (``peak_bytes``), the terms that make them up (particles x per-particle arrays,
        neighbour list, maps, buffers, start-up) and the term and parameters that drive it."""
        from .memory import estimate

        return estimate(self)

    def check_memory(self) -> dict:
        """The estimate with the memory available; refuses (:class:`frame.ValidationError`, one
        line naming the parameter that drives it) a run that needs more (:func:`frame.memory.check`)."""
        from .memory import check

        return check(self)

    def planned_steps(self) -> int:
        """Steps the scene asks for in all (upper bound where it stops on a criterion);
        used by :meth:`dry_run`. Default: the integer parameters named ``n_*``
        that count steps (``n_steps``, ``n_equil``, ...)."""
        keys = [
            p.name
            for p in self.parameters
            if p.kind is int and p.name.startswith("n_") and p.name not in ("n_particles", "n_molecules", "n_cells")
        ]
        return int(sum(int(self.params[k]) for k in keys))

    # -- wrapper ---------------------------------------------------------------
    def run(
        self,
        out: str | None = "runs/scene",
        progress: bool = True,
        *,
        resume: bool = False,
        overwrite: bool = False,
        checkpoint_every: int | None = None,
        checkpoint_wall: float | None = 600.0,
        command: list | None = None,
    ) -> SceneResult:
        """Run the scene, writing into ``out`` (H5MD, ``summary.json``, plots,
        ``checkpoints/``). A run whose estimated peak memory (:meth:`estimated_memory`)
        exceeds the memory available is refused first, before ``out`` is created.

        ``out`` must not exist or be empty unless ``overwrite`` (clears an earlier
        frame run there) or ``resume`` (continues it from its checkpoints: see
        :mod:`frame.runctl`). While the run is in progress ``out/RUNNING`` holds
        pid and start time and ``summary.json`` has ``"status": "interrupted"``;
        both are replaced when it completes. SIGINT/SIGTERM write checkpoints and
        raise :class:`frame.runctl.RunInterrupted`.
        """
        from .mpi import check_launch
        from .runctl import RunControl, RunInterrupted, active, output_rank

        self.check_backend()
        check_launch(self.backend)
        self.check_memory()  # before the output folder and before anything is allocated
        started = _time.time()
        ctl = RunControl(out=out, resume=resume, checkpoint_every=checkpoint_every, checkpoint_wall=checkpoint_wall)
        ctl.set_record(run_record(self))  # every checkpoint carries it (a resume compares)
        # under MPI (lammps backend) every rank runs the scene; rank 0 writes the folder
        writes = out is not None and output_rank()
        fresh = writes and not resume and not (os.path.isdir(out) and os.listdir(out))
        self._open_folder(out, ctl, command, started, writes, resume, overwrite)
        t0 = _time.perf_counter()
        try:
            with active(ctl):
                work = self._work(out, progress)
            results, files, perf, data = self._conclude(out, work, writes, ctl)
        except BaseException as exc:
            if writes and os.path.isdir(out):
                interrupted = isinstance(exc, (RunInterrupted, KeyboardInterrupt))
                try:
                    write_summary(
                        os.path.join(out, "summary.json"),
                        None,
                        self,
                        status="interrupted" if interrupted else "failed",
                        provenance=self._provenance(ctl, command, started, _time.time()),
                        note=f"{type(exc).__name__}: {exc}",
                        resume=resume_command(self, out),
                    )
                finally:  # the run's own error is the one to report, even if this write fails too
                    _remove(os.path.join(out, "RUNNING"))
                    ctl.claim()
                if fresh and isinstance(exc, ValidationError):
                    _remove_unstarted(out)
            raise
        perf = {**perf, "total_wall_seconds": _time.perf_counter() - t0}
        res = SceneResult(self.name, results, dict(self.params), dict(files), perf)
        if writes:
            files.update(type(self).plot(dict(self.params), data, results, out))
            files["rundata"] = os.path.join(out, "rundata.h5")
            res.files = dict(files)
            path = os.path.join(out, "summary.json")
            res.files["summary"] = path
            write_summary(
                path, res, self, status="complete", provenance=self._provenance(ctl, command, started, _time.time())
            )
            _remove(os.path.join(out, "RUNNING"))
            ctl.claim()
        return res

    def _open_folder(self, out, ctl, command, started, writes: bool, resume: bool, overwrite: bool) -> None:
        """On the writing rank: check and prepare ``out`` (:func:`prepare_out`) and mark the
        run in progress (``RUNNING``, ``run.json``, ``summary.json`` "interrupted"). Under a
        launch of several ranks the ranks' pids go into ``RUNNING`` (``rank_pids``: the
        launcher names a killed rank by its pid) and rank 0's verdict is shared, so that a
        refusal (an earlier run in ``out`` ...) ends every rank alike, before any work."""
        from .mpi import share_failure, watch, world

        comm = world()
        pids = None
        if comm is not None:
            with watch("gathering the ranks' pids at the start of the run"):
                pids = comm.allgather(os.getpid())
        failure = None
        if writes:
            try:
                self._mark_started(out, ctl, command, started, resume, overwrite, pids)
            except Exception as exc:  # noqa: BLE001 - shared with every rank, then raised
                if comm is None:
                    raise
                failure = exc
        share_failure(comm, failure)

    def _mark_started(self, out, ctl, command, started, resume, overwrite, pids) -> None:
        from .io.manifest import Manifest

        prepare_out(out, self, resume=resume, overwrite=overwrite)
        ctl.manifest = Manifest(out)
        ctl.claim(*(os.path.join(out, f) for f in ("RUNNING", "run.json", "summary.json")))
        marker = {"pid": os.getpid(), "host": platform.node(), "started": _iso(started)}
        if pids is not None:
            marker["rank_pids"] = list(pids)
        _write_json(os.path.join(out, "RUNNING"), marker)
        write_run_record(out, self, command)
        write_summary(
            os.path.join(out, "summary.json"),
            None,
            self,
            status="interrupted",
            provenance=self._provenance(ctl, command, started, None),
            note="written when the run started; replaced when it completes",
        )
        ctl.claim()

    def dry_run(self, out: str | None = None, *, resume: bool = False, overwrite: bool = False) -> dict:
        """Validate everything a run needs (parameters: done at construction;
        backend support; the output folder, without creating it) and estimate
        the cost: the scene is started and stopped at its first simulation
        after a short timed probe; ``particles x planned steps x seconds per
        particle-step`` of that probe gives the expected wall time (a rough
        guide: phases differ in cost, and set-up work outside simulations is
        not counted). First the peak memory is estimated from the parameters
        (:meth:`estimated_memory`, in the document as ``memory``): a run that
        needs more than is available is refused before the probe builds anything."""
        from .mpi import check_launch
        from .runctl import DryRunStop, RunControl, active

        self.check_backend()
        check_launch(self.backend)
        memory = self.check_memory()  # a run that cannot fit is refused before the probe builds it
        if out is not None:
            prepare_out(out, self, resume=resume, overwrite=overwrite, dry_run=True)
        ctl = RunControl(out=None, dry_run=True)
        t0 = _time.perf_counter()
        try:
            with active(ctl):
                self._work(None, False)
        except DryRunStop:
            pass
        setup = _time.perf_counter() - t0
        steps = self.planned_steps()
        doc = {
            "scene": self.name,
            "preset": self.preset,
            "parameters": dict(self.params),
            "backend": self.backend or "numba",
            "out": out,
            "planned_steps": steps,
            "estimated_peak_bytes": memory["peak_bytes"],
            "memory": memory,
        }
        if ctl.probes:
            pr = ctl.probes[0]
            doc.update(
                {
                    "n_particles": pr.n_particles,
                    "particle_steps": pr.n_particles * steps,
                    "probe": {
                        "label": pr.label,
                        "steps_timed": pr.steps_timed,
                        "seconds_per_step": pr.seconds_per_step,
                    },
                    "estimated_wall_seconds": steps * pr.seconds_per_step,
                    "setup_wall_seconds": setup,
                    "engines": ctl.engines,
                }
            )
        else:
            doc.update(
                {"n_particles": None, "estimated_wall_seconds": None, "note": "the scene ran no simulation to probe"}
            )
        if doc["n_particles"]:
            from .mpi import launch_size

            cm = self.cost_model(doc["n_particles"], steps, launch_size(), memory["peak_bytes"])
            if cm is not None:
                doc["cost_model"] = cm
        return doc

    def cost_model(self, n_particles: int, steps: int, n_ranks: int, peak_bytes: int) -> dict | None:
        """A scene's measured cost model for :meth:`dry_run` (None: none; the probe's
        estimate stands alone): a dict with at least ``hours`` on ``n_ranks`` and
        ``ranks_for_24_h``, from constants measured by a benchmark, for the cluster
        sizes a probe on this machine cannot time."""
        return None

    def _provenance(self, ctl, command, started, ended) -> dict:
        return {
            "requested_backend": self.backend if isinstance(self.backend, (str, type(None))) else repr(self.backend),
            "engines": list(ctl.engines),
            "command": command,
            "git_commit": git_commit(),
            "host": platform.node(),
            "pid": os.getpid(),
            "started": _iso(started),
            "ended": _iso(ended) if ended else None,
        }

    #: the backend a scene runs on when none is asked for
    default_backend = "numba"

    def backend_preferences(self) -> dict:
        """Options the scene would like on a backend it builds by name (e.g. its
        ``skin`` parameter), applied only where that backend accepts them."""
        return {}

    def make_backend(self):
        """The backend asked for (``self.backend``: a name, a class or an instance;
        None: ``default_backend``), built by :func:`frame.simulation.make_backend`."""
        from .simulation import make_backend

        if self.backend is not None and not isinstance(self.backend, str):
            return make_backend(self.backend)
        return make_backend(
            self.backend if self.backend is not None else self.default_backend,
            prefer=self.backend_preferences(),
            **self.backend_options,
        )

    def backend_description(self) -> dict:
        return self.make_backend().describe()


def parse_choice(p, text: str):
    """The choice of Param ``p`` that the command-line ``text`` names, typed as that
    choice is (``"sphere"`` -> ``"sphere"``, ``"4"`` -> ``4`` for integer choices), or a
    ValidationError listing the choices."""
    for c in p.choices:
        if isinstance(c, str):
            if text == c:
                return c
        elif isinstance(c, bool):
            if text.lower() in (("1", "true", "yes", "on") if c else ("0", "false", "no", "off")):
                return c
        else:
            try:
                if float(text) == c:
                    return c
            except (TypeError, ValueError):
                pass
    raise ValidationError(f"{p.name} must be one of {', '.join(map(str, p.choices))}, got {text!r}")


#: what a run folder holds before its first simulation has written anything
_START_FILES = {"run.json", "summary.json", "manifest.json", "RUNNING"}


def _remove_unstarted(out: str) -> None:
    """A fresh run that stopped on bad input (a ValidationError raised while the scene
    built its systems: a cut-off beyond the box, no particles ...) before anything but its
    start files was written leaves no folder: a rerun with the same ``--out`` is not
    refused. A folder with anything else in it (a checkpoint, a trajectory) is kept."""
    from .io import manifest

    left = set(os.listdir(out))
    empty_dirs = {d for d in left if os.path.isdir(os.path.join(out, d)) and not os.listdir(os.path.join(out, d))}
    if left - empty_dirs - _START_FILES:
        return
    try:
        manifest.clear(out)
        os.rmdir(out)
    except (OSError, ValidationError):
        pass


def _iso(t) -> str:
    return _time.strftime("%Y-%m-%dT%H:%M:%S%z", _time.localtime(t))


def _remove(path):
    try:
        os.remove(path)
    except FileNotFoundError:
        pass


def _write_json(path, doc):
    """Write ``doc`` to ``path`` through a temporary file (never half-written). On a full
    disk the temporary file is removed and, where ``path`` exists, it is rewritten in
    place from its own freed blocks (a short document fits in them: a failed run's
    summary still says so); else the OSError is raised."""
    import errno

    tmp = path + ".tmp"
    text = json.dumps(doc, indent=2, default=str)
    try:
        with open(tmp, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except OSError as exc:
        _remove(tmp)
        if exc.errno != errno.ENOSPC or not os.path.exists(path):
            raise
        with open(path, "r+") as fh:
            fh.truncate(0)
            fh.write(json.dumps(doc, separators=(",", ":"), default=str))


#: what marks a folder as a frame run folder (``--overwrite`` clears only those)
RUN_MARKERS = ("run.json", "summary.json", "RUNNING")


def _refuse_a_live_run(out: str, running: str) -> None:
    """Refuse a folder whose ``RUNNING`` names a run that may still be going: on this host a
    live frame process of that pid; on another host we cannot tell (the user must say so by
    removing RUNNING). A RUNNING of a dead process or an unrelated one is stale and ignored."""
    if not os.path.exists(running):
        return
    try:
        with open(running) as fh:
            doc = json.load(fh)
        pid = int(doc["pid"])
        host = str(doc.get("host", platform.node()))
    except (OSError, ValueError, KeyError, TypeError):
        return
    if host != platform.node():
        raise ValidationError(
            f"output folder {out!r} has a run started on host {host!r} (pid {pid}, {doc.get('started', '?')}) "
            f"that did not finish or was not marked finished: if it is over, remove {running} and try again"
        )
    if pid == os.getpid() or not _is_frame_process(pid):
        return
    raise ValidationError(f"output folder {out!r} has a run in progress (pid {pid}); wait for it or stop it")


def _is_frame_process(pid: int) -> bool:
    """A live process of that pid that runs Python (a frame run), as far as /proc tells."""
    try:
        os.kill(pid, 0)
    except OSError:
        return False
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as fh:
            cmd = fh.read().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return True  # no /proc: a live pid is taken as the run
    return "python" in cmd or "frame" in cmd


def prepare_out(out: str, scene: Scene, resume=False, overwrite=False, dry_run=False) -> None:
    """Check (and, unless ``dry_run``, create or clear) the output folder before any work.

    Refuses: a path that is a file or lies under a file, a folder that is not
    writable, a non-empty folder without ``overwrite``/``resume``, a folder that
    holds no frame run with ``overwrite``, a ``resume`` of a folder without a
    run record or of another scene or other parameters, and a folder whose run
    is still in progress (RUNNING names a live process)."""
    from .io import manifest

    if resume and overwrite:
        raise ValidationError("choose one of --resume and --overwrite")
    p = os.path.abspath(out)
    if os.path.exists(p) and not os.path.isdir(p):
        raise ValidationError(f"output path {out!r} is a file, not a folder")
    parent = p
    while not os.path.exists(parent):
        parent = os.path.dirname(parent)
    if not os.path.isdir(parent):
        raise ValidationError(f"output path {out!r} lies under {parent!r}, which is a file")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValidationError(f"output folder {parent!r} is not writable")
    entries = os.listdir(p) if os.path.isdir(p) else []
    _refuse_a_live_run(out, os.path.join(p, "RUNNING"))
    if resume:
        check_resume(out, scene)
    elif entries:
        if not overwrite:
            raise ValidationError(
                f"output folder {out!r} exists and is not empty: choose another --out, "
                f"--overwrite to replace it, or --resume to continue it"
            )
        if manifest.read(p) is None and not any(m in entries for m in RUN_MARKERS):
            raise ValidationError(
                f"--overwrite refused: {out!r} does not hold a frame run (no manifest.json, "
                f"run.json or summary.json), so frame will not delete its contents"
            )
        manifest.check_clearable(p, shown=out)  # only what frame wrote there: refused before work
    if dry_run:
        return
    if overwrite and entries:
        manifest.clear(p, shown=out)
    try:
        os.makedirs(p, exist_ok=True)
    except OSError as exc:
        raise ValidationError(f"cannot create the output folder {out!r}: {exc.strerror}") from None
    probe = os.path.join(p, f".frame-write-test-{os.getpid()}")
    try:
        with open(probe, "w") as fh:
            fh.write("ok")
        os.remove(probe)
    except OSError as exc:
        raise ValidationError(f"output folder {out!r} is not writable: {exc.strerror}") from None


def check_resume(out, scene: Scene) -> None:
    """Refuse a resume of ``out`` by ``scene`` unless the folder's run record (read and
    verified by :func:`read_run_record`) has the scene's preset, parameters, backend
    options and backend."""
    doc = read_run_record(out, scene.name)
    if doc.get("preset", "default") != scene.preset:
        raise ValidationError(
            f"cannot resume {out!r} with preset {scene.preset!r}: it ran with preset {doc.get('preset')!r}"
        )
    want = json.loads(json.dumps(dict(scene.params), default=str))
    if doc.get("parameters") != want:
        diff = sorted(
            k for k in set(want) | set(doc.get("parameters", {})) if want.get(k) != doc.get("parameters", {}).get(k)
        )
        raise ValidationError(
            f"cannot resume {out!r} with other parameters (differ: {', '.join(diff)}); "
            f"resume with the run's own settings or start a new run"
        )
    if dict(doc.get("backend_options") or {}) != json.loads(json.dumps(scene.backend_options, default=str)):
        raise ValidationError(
            f"cannot resume {out!r} with backend options {scene.backend_options}: it ran "
            f"with {doc.get('backend_options') or {}}"
        )
    if str(doc.get("backend")) != str(
        scene.backend if isinstance(scene.backend, (str, type(None))) else repr(scene.backend)
    ):
        raise ValidationError(f"cannot resume {out!r} on backend {scene.backend!r}: it ran on {doc.get('backend')!r}")


def read_run_record(out, scene_name: str) -> dict:
    """``out/run.json`` of a run of ``scene_name`` (what a resume rebuilds), or a clear
    error: no run.json, one that is not JSON (:class:`DamagedFileError`), not a run
    record, of another scene, edited after the run started, or a run folder whose
    checkpoints or trajectories cannot be read (:func:`frame.io.record.verify`)."""
    from .io import record

    rec = os.path.join(out, "run.json")
    if not os.path.exists(rec):
        raise ValidationError(f"nothing to resume in {out!r}: no run.json there")
    with open(rec, "rb") as fh:
        raw = fh.read()
    try:
        doc = json.loads(raw)
    except ValueError as exc:  # JSONDecodeError, UnicodeDecodeError
        what = "empty" if not raw.strip() else f"not JSON ({exc})"
        raise DamagedFileError(
            f"{rec} is damaged: {what}; frame cannot tell which run to resume: start afresh with --overwrite"
        ) from None
    if not isinstance(doc, dict):
        raise ValidationError(f"{rec} does not hold a run record (a JSON object), but a JSON {type(doc).__name__}")
    for key in ("parameters", "backend_options"):
        if not isinstance(doc.get(key) or {}, dict):
            raise ValidationError(f"{rec}: {key} must be a JSON object, got {doc[key]!r}")
    if doc.get("scene") != scene_name:
        raise ValidationError(f"{out!r} holds a run of scene {doc.get('scene')!r}, not {scene_name!r}")
    record.verify(out, doc)
    return doc


def analyse_run(out: str, overrides: dict | None = None, write: bool = True) -> SceneResult:
    """Analyse the stored run in ``out`` again (``frame analyse OUT --set KEY=VALUE``).

    Rebuilds the scene from ``out/run.json``, changes only its
    ``analysis_parameters`` (any other key is refused), reads ``out/rundata.h5``
    and runs the scene's ``analyse`` and ``plot``. With ``write``, the new
    summary and plots go to ``out/analyses/<tag>/`` (``tag``: the changed
    parameters, ``as-run`` for none), beside the run's own ``summary.json``,
    which stays as it was. With no change the results equal the stored ones
    bit for bit: the run itself analysed the same file.
    """
    from .io.manifest import Manifest

    overrides = dict(overrides or {})
    if not os.path.isdir(out):
        raise ValidationError(f"nothing to analyse: {out!r} is not a folder")
    rec = os.path.join(out, "run.json")
    if not os.path.exists(rec):
        raise ValidationError(f"nothing to analyse in {out!r}: no run.json there")
    try:
        with open(rec) as fh:
            doc = json.load(fh)
        name = doc["scene"]
    except (OSError, ValueError, KeyError, TypeError):
        raise ValidationError(f"{rec} is not a frame run record (unreadable or without a scene)") from None
    cls = get_registry().scene(name)
    sim_keys = sorted(k for k in overrides if k not in cls.analysis_parameters)
    if sim_keys:
        allowed = ", ".join(cls.analysis_parameters) or "none"
        raise ValidationError(
            f"{', '.join(sim_keys)}: not an analysis parameter of {name!r}; a stored run can change only "
            f"{allowed} (run the scene again for the others)"
        )
    stored = {k: v for k, v in dict(doc.get("parameters") or {}).items() if k not in cls.retired_parameters}
    if stored:
        # a parameter added after the run took its default then, not a preset's value of today
        stored.update({q.name: q.default for q in cls.parameters if q.name not in stored})
    sc = cls(preset=doc.get("preset", "default"), **{**stored, **overrides})
    sc.backend = doc.get("backend")
    data = RunData.load(out)
    results = cls.analyse(dict(sc.params), data)
    res = SceneResult(name, results, dict(sc.params), dict(data.files), dict(data.performance))
    if not write:
        return res
    tag = ",".join(f"{k}={overrides[k]}" for k in sorted(overrides)) or "as-run"
    where = os.path.join(out, "analyses", re.sub(r"[^A-Za-z0-9=.,_+-]+", "_", tag))
    man = Manifest(out)
    os.makedirs(where, exist_ok=True)
    res.files.update(cls.plot(dict(sc.params), data, results, where))
    path = os.path.join(where, "summary.json")
    res.files["summary"] = path
    prov = {"analysed": out, "analysis_overrides": overrides, "git_commit": git_commit(), "host": platform.node()}
    write_summary(path, res, sc, status="complete", provenance=prov, note="frame analyse of the stored run data")
    man.claim()
    return res


def run_record(scene: Scene) -> dict:
    """The record of a run of ``scene`` (:mod:`frame.io.record`): scene, preset,
    parameters, backend and backend options, as run.json holds them."""
    return {
        "scene": scene.name,
        "preset": scene.preset,
        "parameters": json.loads(json.dumps(dict(scene.params), default=str)),
        "backend": scene.backend if isinstance(scene.backend, (str, type(None))) else repr(scene.backend),
        "backend_options": json.loads(json.dumps(scene.backend_options, default=str)),
    }


def write_run_record(out, scene: Scene, command) -> None:
    """``run.json``: what a resume needs to rebuild the run (scene, preset, parameters,
    backend), the command, and the record with its digest (``record``, ``record_sha256``)."""
    from .io import record

    path = os.path.join(out, "run.json")
    if os.path.exists(path):
        return
    rec = run_record(scene)
    _write_json(path, {**rec, "command": command, "record": rec, "record_sha256": record.digest(rec)})


def resume_command(scene: Scene, out) -> str:
    b = f" --backend {scene.backend}" if isinstance(scene.backend, str) else ""
    return f"frame run {scene.name} --resume {out}{b}"


def git_commit() -> str | None:
    """The git commit of the frame source tree (with '+dirty' for local changes), if it is a checkout."""
    import subprocess

    here = os.path.dirname(os.path.abspath(__file__))
    try:
        sha = subprocess.run(
            ["git", "-C", here, "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5
        ).stdout.strip()
        if not sha:
            return None
        dirty = subprocess.run(
            ["git", "-C", here, "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.strip()
        return sha + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return None


def versions() -> dict:
    """Versions of frame and its main dependencies."""
    import importlib.metadata as md

    out = {"python": platform.python_version()}
    for pkg in ("frame", "numpy", "scipy", "numba", "h5py", "pluggy", "ase", "openmm", "matplotlib"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = None
    return out


def write_summary(
    path,
    res: SceneResult | None,
    scene: Scene,
    status: str = "complete",
    provenance=None,
    note: str | None = None,
    resume: str | None = None,
) -> None:
    """summary.json: status, every scalar result (value, error, unit), parameters,
    versions, provenance; ``files`` lists only files that exist."""
    import numpy as np

    doc = {
        "scene": scene.name,
        "status": status,
        "preset": scene.preset,
        "parameters": dict(res.parameters if res is not None else scene.params),
    }
    if note:
        doc["note"] = note
    if resume:
        doc["resume"] = resume
    try:
        doc["backend"] = scene.backend_description()
    except Exception:  # noqa: BLE001  (provenance must not fail the summary)
        doc["backend"] = {"name": str(scene.backend)}
    if res is not None:
        scalars = {k: r.to_dict() for k, r in res.results.items() if np.ndim(r.value) == 0}
        for _k, r in scalars.items():
            for kk in ("value", "error"):
                v = r[kk]
                if isinstance(v, float) and not np.isfinite(v):
                    r[kk] = None  # JSON has no NaN; None means 'not available'
        doc["results"] = scalars
        doc["performance"] = res.performance
        doc["files"] = {
            k: os.path.basename(v) for k, v in res.files.items() if v and (os.path.exists(v) or k == "summary")
        }
    doc["provenance"] = provenance or {}
    doc["versions"] = versions()
    doc["machine"] = {"platform": platform.platform(), "cpus": os.cpu_count()}
    doc["created"] = _time.strftime("%Y-%m-%dT%H:%M:%S%z")
    _write_json(path, doc)


def scene(name: str, preset: str = "default", backend=None, backend_options: dict | None = None, **overrides) -> Scene:
    """Instantiate a registered scene with validated parameters (``backend_options``:
    options of the backend it builds by name, e.g. ``{"threads": 1}``)."""
    cls = get_registry().scene(name)
    return cls(preset=preset, backend=backend, backend_options=backend_options, **overrides)
