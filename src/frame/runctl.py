"""Run control: checkpoints in every phase of a scene, resume, interrupts, dry runs.

A scene is a sequence of :class:`frame.Simulation` phases (melt,
equilibration, production, the stages of a packing generator ...), each
built from the state the previous one left. :meth:`frame.Scene.run` makes a
:class:`RunControl` current while the scene executes; every Simulation
created under it

- gets a checkpoint file ``<out>/checkpoints/<nnn>-<label>.h5`` (``nnn``:
  the order in which the scene creates its simulations, which a re-execution
  of the same scene with the same parameters repeats exactly);
- writes it every ``checkpoint_every`` steps (if set), every
  ``checkpoint_wall`` wall-clock seconds [s] (default 600), at the end of
  every ``run()`` call, and when SIGINT or SIGTERM arrives (then it raises
  :class:`RunInterrupted`);
- on ``resume``, restores itself from that file and *replays* the scene's
  ``run()`` and ``run_until()`` calls: the checkpoint records where each call
  it had finished ended (and whether a ``run_until`` stopped), so such a call
  advances nothing; the first one past them advances the remainder. A phase that finished is thus restored at its end, and the
  scene's code after it sees exactly the state an uninterrupted run saw, so
  summary, plots and trajectories come out the same (bit for bit on the
  numba and reference backends);
- carries the run's record (scene, preset, parameters, backend, backend
  options) and its SHA-256 as attributes (:mod:`frame.io.record`), so that a
  resume refuses a ``run.json`` edited after the run started.

Code between two ``run()`` calls of one Simulation that *reads* the state to
decide what to do next (stop criteria) must use
:meth:`frame.Simulation.run_until`, whose checks are replayed correctly.

A dry run (``dry_run=True``) stops the scene at its first ``run()`` call,
after timing a short probe of that simulation; :meth:`frame.Scene.dry_run`
turns the probe into a cost estimate.

Example
-------
>>> import frame
>>> from frame.runctl import RunControl, active
>>> ctl = RunControl(out=None)
>>> with active(ctl):
...     sim = frame.scene("lj.fluid", n_cells=3).build()
>>> sim.checkpoint_path is None          # no output folder: no checkpoints
True
"""

from __future__ import annotations

import os
import re
import signal
import threading
from contextlib import contextmanager
from dataclasses import dataclass, field

from .errors import FrameError

#: signal number of a pending interrupt (SIGINT/SIGTERM), or None
_pending: dict = {"signum": None}
_current: list = []


class RunInterrupted(FrameError):
    """A run stopped on SIGINT/SIGTERM after writing its checkpoint."""

    def __init__(self, message, signum=None, step=None):
        super().__init__(message)
        self.signum = signum
        self.step = step

    @property
    def exit_code(self) -> int:
        return 128 + int(self.signum or signal.SIGINT)


class DryRunStop(Exception):
    """Raised by the first ``Simulation.run`` of a dry run after its probe."""


@dataclass
class Probe:
    label: str
    n_particles: int
    steps_requested: int
    steps_timed: int
    seconds_per_step: float


@dataclass
class RunControl:
    """Settings of one scene run (see module doc).

    out : output folder (None: no checkpoints)
    resume : restore each simulation from its checkpoint where one exists
    checkpoint_every : steps between checkpoints [steps] (None: by wall time only)
    checkpoint_wall : wall-clock seconds between checkpoints [s] (None: never by time)
    dry_run : stop at the first ``run()`` after a timed probe of ``probe_steps`` steps
    """

    out: str | None = None
    resume: bool = False
    checkpoint_every: int | None = None
    checkpoint_wall: float | None = 600.0
    dry_run: bool = False
    probe_steps: int = 20
    probes: list = field(default_factory=list)
    engines: list = field(default_factory=list)  # engine_info() of every engine compiled
    #: the run folder's :class:`frame.io.manifest.Manifest` (set by Scene.run on the writing rank)
    manifest: object = None
    #: the run's record as canonical JSON and its SHA-256 (:mod:`frame.io.record`), written
    #: into every checkpoint (set by Scene.run through :meth:`set_record`)
    record: str | None = None
    record_sha256: str | None = None
    _seq: int = 0

    def __post_init__(self):
        if self.checkpoint_every is not None and int(self.checkpoint_every) < 1:
            raise FrameError(f"checkpoint_every must be >= 1 step, got {self.checkpoint_every}")
        if self.checkpoint_wall is not None and not self.checkpoint_wall > 0:
            raise FrameError(f"checkpoint_wall must be > 0 seconds, got {self.checkpoint_wall}")
        # under MPI a checkpoint by wall time is decided on rank 0 and shared (frame.mpi.agree)

    def set_record(self, record: dict) -> None:
        """Carry the run record ``record`` (and its digest) into every checkpoint."""
        from .io.record import canonical, digest

        self.record = canonical(record)
        self.record_sha256 = digest(record)

    def checkpoint_attrs(self) -> dict:
        """Attributes of every checkpoint of this run: ``run_record``, ``run_sha256``."""
        if self.record is None:
            return {}
        return {"run_record": self.record, "run_sha256": self.record_sha256}

    def claim(self, *expected: str) -> None:
        """Record in the run folder's manifest every file frame has written there so far,
        and the ``expected`` paths it is about to write."""
        if self.manifest is not None:
            self.manifest.claim(expected)

    def next_checkpoint(self, label: str) -> str | None:
        """Path of the checkpoint of the next simulation the scene creates."""
        self._seq += 1
        if self.out is None or self.dry_run:
            return None
        slug = re.sub(r"[^A-Za-z0-9]+", "-", label).strip("-")[:60] or "run"
        folder = os.path.join(self.out, "checkpoints")
        if output_rank():  # other MPI ranks write nothing (and must not race rank 0's folder set-up)
            os.makedirs(folder, exist_ok=True)
        return os.path.join(folder, f"{self._seq:03d}-{slug}.h5")


#: environment variables by which MPI launchers name a process' rank
RANK_VARIABLES = ("PMI_RANK", "OMPI_COMM_WORLD_RANK", "PMIX_RANK", "MV2_COMM_WORLD_RANK", "SLURM_PROCID")


def mpi_launch() -> bool:
    """True when an MPI launcher (mpiexec, srun) started this process."""
    return any(k in os.environ for k in RANK_VARIABLES[:4]) or (
        "SLURM_PROCID" in os.environ and int(os.environ.get("SLURM_NTASKS", "1") or 1) > 1
    )


def output_rank() -> bool:
    """True unless this process is a rank other than 0 of an MPI launch
    (``mpiexec``/``srun``): under MPI every rank runs the same Python (the lammps
    backend), and only rank 0 writes H5MD files, checkpoints, summaries and plots;
    every rank reads them on a resume."""
    for k in RANK_VARIABLES:
        v = os.environ.get(k)
        if v is not None and v.strip().lstrip("-").isdigit():
            return int(v) == 0
    return True


def current() -> RunControl | None:
    """The RunControl of the scene run in progress, or None."""
    return _current[-1] if _current else None


@contextmanager
def active(ctl: RunControl):
    """Make ``ctl`` current; SIGINT/SIGTERM set a flag the run loop polls
    (between chunks of at most about a second) instead of raising inside a
    kernel, so the checkpoint written then is consistent."""
    _current.append(ctl)
    _pending["signum"] = None
    old = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                old[sig] = signal.signal(sig, _handler)
            except (ValueError, OSError):  # not settable here
                pass
    try:
        yield ctl
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)
        _current.pop()
        _pending["signum"] = None


def _handler(signum, _frame):
    if _pending["signum"] is not None:  # second signal: give up waiting for the chunk
        raise KeyboardInterrupt
    _pending["signum"] = signum


def pending_interrupt() -> int | None:
    """Signal number of a pending SIGINT/SIGTERM, or None."""
    return _pending["signum"]
