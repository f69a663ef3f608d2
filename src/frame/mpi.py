"""Runs under an MPI launcher (``mpiexec -n N``, ``srun``): what the ranks must agree on.

Under a launcher every rank runs the same Python. A backend that distributes
(``Backend.distributes``: the lammps backend) splits one simulation over the
ranks, and every collective call it makes (a LAMMPS ``run``, a gather) must be
made by every rank, in the same order, with the same sizes. So:

- :func:`check_launch` refuses, before any work, a launch of several ranks on a
  backend that does not distribute (every rank would run the whole scene) and
  one without mpi4py (the ranks could not agree on anything, and a rank that
  exits can take the others down);
- :func:`agree` shares what one process alone would decide (its clock: the
  length of the next chunk of a run, a checkpoint by wall time; its signals:
  SIGINT/SIGTERM): rank 0's decision and the first rank's signal, the same on
  every rank, so every rank runs the same steps and stops at the same one;
- :class:`Watchdog`: a rank that stays in one collective call longer than
  ``FRAME_MPI_WATCHDOG`` seconds (default 120; 0 switches it off) aborts every
  rank, naming itself and the call, instead of a hung ``mpiexec``;
- :func:`end_failed_rank`: a rank whose run failed ends every rank (MPI_Abort
  with its exit code), rank 0 at once (it has written the run folder), another
  after a grace period in which rank 0 may still write its ``failed`` summary.

Outside a launch (or on one rank) every function here does nothing: a
single process decides alone.

>>> launch_size() if not mpi_launch() else 1
1
>>> agree(None, (8, False), None)
((8, False), None)
"""

from __future__ import annotations

import os
import sys
import threading
import time
from contextlib import contextmanager, nullcontext

from .errors import ValidationError
from .runctl import RANK_VARIABLES, mpi_launch

#: environment variables by which MPI launchers give the number of ranks
SIZE_VARIABLES = ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "MV2_COMM_WORLD_SIZE", "SLURM_NTASKS")
#: seconds a rank may stay in one collective call before the watchdog aborts every rank
WATCHDOG_VARIABLE = "FRAME_MPI_WATCHDOG"
WATCHDOG_DEFAULT = 120.0
#: seconds a failed rank other than 0 waits for rank 0 (writing the failed summary) before aborting
GRACE_SECONDS = 10.0


class LaunchError(ValidationError):
    """A launch refused before any work; every rank raises it alike, so rank 0 alone reports it."""

    all_ranks = True


class RankFailure(ValidationError):
    """An error rank 0 found before any work (its output folder) and shared with every rank."""

    all_ranks = True

    def __init__(self, message: str, exit_code: int = 2):
        super().__init__(message)
        self.exit_code = int(exit_code)


def _env_int(names) -> int | None:
    for k in names:
        v = os.environ.get(k, "").strip()
        if v.isdigit():
            return int(v)
    return None


def launch_size() -> int:
    """Ranks the launcher started: 1 outside a launch; 0 where a launcher started this
    process but names no size (then only mpi4py can say)."""
    if not mpi_launch():
        return 1
    n = _env_int(SIZE_VARIABLES)
    return n if n is not None else 0


def rank() -> int:
    """This process' rank in the launch (0 outside one)."""
    for k in RANK_VARIABLES:
        v = os.environ.get(k, "").strip()
        if v.isdigit():
            return int(v)
    return 0


def who() -> str:
    """``"rank R of N"`` under a launch of several ranks, else ``""``."""
    n = launch_size()
    if n == 1:
        return ""
    return f"rank {rank()} of {n}" if n else f"rank {rank()}"


def world():
    """mpi4py's COMM_WORLD under a launch of several ranks, else None (also when
    mpi4py is missing: :func:`check_launch` refuses that first)."""
    if launch_size() == 1:
        return None
    try:
        from mpi4py import MPI
    except ImportError:
        return None
    return MPI.COMM_WORLD if MPI.COMM_WORLD.Get_size() > 1 else None


def _distributing(registry) -> list:
    return sorted(n for n, cls in registry.backends.items() if getattr(cls, "distributes", False))


def _backend_class(backend, registry):
    if backend is None:
        backend = "numba"
    if isinstance(backend, str):
        return registry.backend(backend)
    return backend if isinstance(backend, type) else type(backend)


def watchdog_limit() -> float:
    """``FRAME_MPI_WATCHDOG`` [s] (default 120; 0: no watchdog); a bad value is refused."""
    text = os.environ.get(WATCHDOG_VARIABLE, "").strip()
    if not text:
        return WATCHDOG_DEFAULT
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value >= 0:
        raise LaunchError(f"{WATCHDOG_VARIABLE} must be a number of seconds >= 0 (0: no watchdog), got {text!r}")
    return value


def check_launch(backend, registry=None) -> None:
    """Refuse, before any work, a launch of several ranks that cannot split: a backend
    (name, class or instance; None: numba) that does not distribute, or no mpi4py."""
    from .registry import get_registry

    n = launch_size()
    if n == 1:
        return
    reg = registry or get_registry()
    cls = _backend_class(backend, reg)
    ranks = f"{n} ranks" if n else "several ranks"
    name = getattr(cls, "name", cls.__name__)
    if not getattr(cls, "distributes", False):
        ok = ", ".join(_distributing(reg)) or "none installed"
        raise LaunchError(
            f"backend {name!r} does not distribute a run over MPI ranks: under mpiexec with {ranks} every rank "
            f"would run the whole scene; run it without mpiexec, or on a backend that distributes ({ok})"
        )
    try:
        import mpi4py  # noqa: F401 - only whether it imports
    except ImportError as exc:
        raise LaunchError(
            f"a run on {ranks} needs mpi4py, which does not import here ({exc}): without it the ranks cannot "
            f"agree when to stop and a rank that ends takes the others down; pip install mpi4py (the lammps "
            f"extra: pip install 'frame[lammps]'), or run on one rank without mpiexec"
        ) from None
    watchdog_limit()


def agree(comm, decision, signum, what: str = "agreeing on the next chunk"):
    """(rank 0's ``decision``, the pending signal of the lowest rank that has one, or
    None), the same on every rank of ``comm`` (one collective call); without a
    communicator, ``(decision, signum)`` as given."""
    if comm is None:
        return decision, signum
    with watch(what):
        got = comm.allgather((decision, signum))
    sig = next((s for _, s in got if s is not None), None)
    return got[0][0], sig


def share_failure(comm, failure) -> None:
    """Rank 0's ``failure`` (an exception, or None) raised on every rank of ``comm``: on
    rank 0 itself, elsewhere as a :class:`RankFailure` of the same message and exit
    code, both marked ``all_ranks`` (reported once); without a communicator, raised as it is."""
    if comm is None:
        if failure is not None:
            raise failure
        return
    doc = None
    if failure is not None:
        code = getattr(failure, "exit_code", 2 if isinstance(failure, ValidationError) else 1)
        doc = (str(failure), int(code))
    with watch("sharing rank 0's check of the output folder"):
        doc = comm.bcast(doc, root=0)
    if failure is not None:
        failure.all_ranks = True
        raise failure
    if doc is not None:
        raise RankFailure(*doc)


class Watchdog:
    """Aborts every rank of ``comm`` when this rank stays longer than ``limit`` seconds
    in one watched call (:meth:`call`), naming the rank and the call."""

    def __init__(self, comm, limit: float):
        self.comm = comm
        self.limit = float(limit)
        self._call = None  # (what, since) of the outermost watched call in progress
        self._thread = threading.Thread(target=self._watch, name="frame-mpi-watchdog", daemon=True)
        self._thread.start()

    @contextmanager
    def call(self, what: str):
        outer = self._call
        if outer is None:
            self._call = (what, time.monotonic())
        try:
            yield
        finally:
            self._call = outer

    def _watch(self) -> None:
        tick = max(0.05, min(1.0, self.limit / 10))
        while True:
            time.sleep(tick)
            current = self._call
            if current is not None and time.monotonic() - current[1] > self.limit:
                self._fire(*current)

    def _fire(self, what: str, since: float) -> None:
        waited = time.monotonic() - since
        sys.stderr.write(
            f"frame: error: {who()} has waited {waited:.0f} s in {what}: the other ranks are not in the same "
            f"call (one failed, was killed or took another path); aborting every rank "
            f"(limit {WATCHDOG_VARIABLE}={self.limit:g} s)\n"
        )
        sys.stderr.flush()
        abort(self.comm, 1)


_watchdog: list = []


def start_watchdog(comm) -> Watchdog | None:
    """This process' watchdog over ``comm`` (started once; None when the limit is 0)."""
    if not _watchdog:
        limit = watchdog_limit()
        _watchdog.append(Watchdog(comm, limit) if limit > 0 else None)
    return _watchdog[0]


#: whether this process has entered a collective call (see :func:`collectives_started`)
_state = {"collective": False}


def collectives_started() -> bool:
    """True once this process entered a collective call (:func:`watch`). Before that every
    rank makes the same checks of the same input, so an error there is every rank's."""
    return _state["collective"]


def watch(what: str):
    """Context of one collective call, watched when a watchdog runs in this process."""
    _state["collective"] = True
    dog = _watchdog[0] if _watchdog else None
    return dog.call(what) if dog is not None else nullcontext()


def abort(comm, code: int) -> None:
    """MPI_Abort every rank with exit ``code`` (without mpi4py: end this process, which
    the launcher turns into the end of every rank)."""
    try:
        if comm is None:
            from mpi4py import MPI

            comm = MPI.COMM_WORLD
        comm.Abort(int(code))
    except Exception:  # noqa: BLE001 - no MPI to abort through
        pass
    os._exit(int(code))


def end_failed_rank(code: int, comm=None) -> None:
    """End every rank of a multi-rank run whose run failed on this one (does not return):
    rank 0 at once, another rank after :data:`GRACE_SECONDS` (rank 0, if it failed too,
    writes the failed summary and aborts every rank first)."""
    sys.stderr.flush()
    if rank() != 0:
        time.sleep(GRACE_SECONDS)
    abort(comm if comm is not None else world(), code)
