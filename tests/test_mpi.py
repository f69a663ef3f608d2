"""frame.mpi without a launcher: the launch is read from the launcher's environment
variables (set here by monkeypatch), the refusals come before any work, and the run
loop takes rank 0's decisions and any rank's signal (a fake communicator stands in
for mpi4py). The launches themselves: plugins/frame-lammps/tests/test_two_ranks.py."""

from __future__ import annotations

import signal
import sys

import numpy as np
import pytest

import frame
from frame import mpi
from frame.runctl import RunControl, RunInterrupted, active


@pytest.fixture
def two_ranks(monkeypatch):
    """This process as rank 0 of a Hydra launch of 2."""
    for k in (*mpi.RANK_VARIABLES, *mpi.SIZE_VARIABLES):
        monkeypatch.delenv(k, raising=False)
    monkeypatch.setenv("PMI_RANK", "0")
    monkeypatch.setenv("PMI_SIZE", "2")


class Distributing(frame.Backend):
    name = "distributing"
    distributes = True


def test_outside_a_launch_nothing_is_refused(monkeypatch):
    for k in (*mpi.RANK_VARIABLES, *mpi.SIZE_VARIABLES):
        monkeypatch.delenv(k, raising=False)
    assert mpi.launch_size() == 1 and mpi.who() == "" and mpi.world() is None
    mpi.check_launch("numba")


def test_one_rank_launch_runs_any_backend(monkeypatch, two_ranks):
    monkeypatch.setenv("PMI_SIZE", "1")
    assert mpi.launch_size() == 1
    mpi.check_launch("numba")


def test_a_backend_that_does_not_distribute_is_refused(two_ranks):
    assert mpi.launch_size() == 2 and mpi.who() == "rank 0 of 2"
    with pytest.raises(mpi.LaunchError, match="backend 'numba' does not distribute a run over MPI ranks") as info:
        mpi.check_launch("numba")
    assert "with 2 ranks every rank would run the whole scene" in str(info.value)
    assert info.value.all_ranks  # every rank refuses alike: rank 0 alone reports it


def test_without_mpi4py_a_distributed_run_is_refused(monkeypatch, two_ranks):
    monkeypatch.setitem(sys.modules, "mpi4py", None)  # import mpi4py -> ImportError
    with pytest.raises(mpi.LaunchError, match="a run on 2 ranks needs mpi4py"):
        mpi.check_launch(Distributing)


def test_a_bad_watchdog_limit_is_refused(monkeypatch, two_ranks):
    pytest.importorskip("mpi4py")
    monkeypatch.setenv(mpi.WATCHDOG_VARIABLE, "soon")
    with pytest.raises(mpi.LaunchError, match="FRAME_MPI_WATCHDOG must be a number of seconds"):
        mpi.check_launch(Distributing())


def test_scene_run_refuses_before_any_work(tmp_path, two_ranks):
    out = tmp_path / "run"
    sc = frame.scene("lj.fluid", n_cells=3, n_equil=10, n_steps=10, backend="numba")
    with pytest.raises(mpi.LaunchError):
        sc.run(out=str(out), progress=False)
    with pytest.raises(mpi.LaunchError):
        sc.dry_run(out=str(out))
    assert not out.exists()


class FakeComm:
    """Two ranks: this one and a rank 0 whose decisions are ``rank0(decision)`` and
    whose pending signal is ``signals[k]`` at the k-th agreement."""

    def __init__(self, rank0, signals=()):
        self.rank0 = rank0
        self.signals = list(signals)
        self.calls = 0

    def allgather(self, mine):
        decision, _ = mine
        sig = self.signals[self.calls] if self.calls < len(self.signals) else None
        self.calls += 1
        return [(self.rank0(decision), sig), mine]


def _sim():
    pos, L = frame.fcc_lattice(3, 0.8442)
    s = frame.System(pos, frame.Box(L), velocities=frame.maxwell_boltzmann(np.ones(len(pos)), 1.0, 3))
    return frame.Simulation(s, frame.ForceField([frame.lj_term()]), frame.VelocityVerlet(dt=0.005))


def test_the_run_loop_takes_rank_0s_chunk_lengths():
    """Chunks are as long as rank 0 says (here 3 steps whatever this rank's clock says)."""
    sim = _sim()
    sizes = []
    real = sim.engine.advance
    sim.engine.advance = lambda n, need=frozenset(): sizes.append(n) or real(n, need)
    sim.comm = FakeComm(lambda decision: (3, False))
    sim.run(10)
    assert sizes == [3, 3, 3, 1] and sim.step == 10


def test_a_signal_on_another_rank_stops_this_one_at_the_agreed_step(tmp_path):
    """Rank 0's SIGTERM at the third agreement: this rank stops there too (step 6 of
    chunks of 3), writes its checkpoint and raises RunInterrupted (exit 143)."""
    with active(RunControl(out=str(tmp_path))):
        sim = _sim()
        sim.comm = FakeComm(lambda decision: (3, False), signals=[None, None, signal.SIGTERM])
        with pytest.raises(RunInterrupted) as info:
            sim.run(30)
    assert info.value.step == 6 and info.value.exit_code == 143
    _, attrs = frame.io.h5md.read_checkpoint(sim.checkpoint_path)
    assert int(attrs["step"]) == 6


def test_rank_0_decides_checkpoints_by_wall_time(tmp_path, monkeypatch):
    """A checkpoint by wall time where rank 0 says so, never by this rank's clock."""
    with active(RunControl(out=str(tmp_path), checkpoint_wall=1e9)):
        sim = _sim()
        saved = []
        real = sim.save_checkpoint
        monkeypatch.setattr(sim, "save_checkpoint", lambda path=None: saved.append(sim.step) or real(path))
        sim.comm = FakeComm(lambda decision: (4, True))
        sim.run(8)
    assert saved == [0, 4, 8, 8]  # before each chunk and after the last (rank 0's), then the end of run()
