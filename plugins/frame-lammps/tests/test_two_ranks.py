"""Runs under `mpiexec -n 2` (issue 30, finding 2): a two-rank LAMMPS run completes,
an interrupt stops every rank at one step and resumes, and a launch that cannot split
(a backend that does not distribute, no mpi4py) is refused before any work.

Every launch has a subprocess timeout (a hang fails the test) and a watchdog
(FRAME_MPI_WATCHDOG) shorter than it, so a hang also names the rank and the call."""

import json
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import frame
from frame_lammps.runtime import available

OK, WHY = available()
HAVE_MDPD = "mdpd" in frame.get_registry().terms
pytestmark = [
    pytest.mark.lammps,
    pytest.mark.skipif(not OK, reason=f"LAMMPS unavailable: {WHY}"),
    pytest.mark.skipif(not HAVE_MDPD, reason="frame-mdpd not installed"),
]

FRAME = [sys.executable, "-c", "import sys; from frame.cli import main; sys.exit(main(sys.argv[1:]))"]
#: a tiny mdpd.slab on LAMMPS' mdpd pair style: 384 particles, 30 steps of start, then production
#: (n_steps >= 50: the Irving-Kirkwood profile samples every 50 steps)
SLAB = [
    "mdpd.slab",
    "--backend",
    "lammps",
    "--set",
    "kernel=lucy",
    "--set",
    "force_weight=lammps",
    "--set",
    "L_xy=4",
    "--set",
    "L_z=10",
    "--set",
    "width=4",
    "--set",
    "bins=10",
    "--set",
    "n_warm=10",
    "--set",
    "n_equil=20",
]
PRODUCTION_CHECKPOINT = os.path.join("checkpoints", "003-mdpd-slab.h5")
STOPPED = re.compile(r"SIGTERM at step (\d+) of mdpd\.slab.*\(rank (\d) of 2\)")


def _mpiexec():
    exe = os.path.join(os.path.dirname(sys.executable), "mpiexec")
    if not os.path.exists(exe):
        pytest.skip("no mpiexec in the environment (pip install mpich)")
    return exe


def _env(**extra) -> dict:
    """The child's environment: LAMMPS' library path, one thread, the code this test
    imports (first on PYTHONPATH), a watchdog shorter than every timeout here."""
    import frame_lammps
    import frame_mdpd
    from frame.peers import lammps_env

    env = lammps_env()
    roots = [os.path.dirname(os.path.dirname(m.__file__)) for m in (frame, frame_lammps, frame_mdpd)]
    env["PYTHONPATH"] = os.pathsep.join(roots + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    env["OMP_NUM_THREADS"] = "1"
    env["FRAME_MPI_WATCHDOG"] = "60"
    env.update(extra)
    return env


def _command(n_ranks: int, args) -> list:
    return [_mpiexec(), "-n", str(n_ranks), *FRAME, "run", *args, "--quiet"]


def _descendants(pid: int) -> list:
    """Every process below ``pid`` (Hydra starts each rank in a session of its own, so a
    killed mpiexec can leave its ranks behind: a test that times out kills them by pid)."""
    children = {}
    for entry in os.listdir("/proc") if os.path.isdir("/proc") else ():
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    ppid = int(fh.read().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
            children.setdefault(ppid, []).append(int(entry))
    out, todo = [], [pid]
    while todo:
        kids = children.get(todo.pop(), [])
        out += kids
        todo += kids
    return out


def _finish(proc, timeout: float):
    """(stdout, stderr) of ``proc``; past ``timeout`` it and every process below it are
    killed and the test fails (a hang)."""
    try:
        return proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        for pid in [*_descendants(proc.pid), proc.pid]:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        out, err = proc.communicate()
        pytest.fail(f"hung: no end after {timeout:g} s; stderr: {err[-3000:]}")


def _launch(command, env, timeout: float):
    proc = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out, err = _finish(proc, timeout)
    return subprocess.CompletedProcess(command, proc.returncode, out, err)


def _run(n_ranks: int, args, timeout: float = 150, **env):
    return _launch(_command(n_ranks, args), _env(**env), timeout)


def _summary(out) -> dict:
    with open(os.path.join(out, "summary.json")) as fh:
        return json.load(fh)


def _complete(r, out) -> dict:
    assert r.returncode == 0, (r.returncode, r.stdout[-1500:], r.stderr[-3000:])
    doc = _summary(out)
    assert doc["status"] == "complete"
    assert not os.path.exists(os.path.join(out, "RUNNING"))
    return doc


def _interrupt(out, n_steps: int, every: int, timeout: float = 150):
    """Launch the slab on 2 ranks, SIGTERM the launcher once production wrote its first
    checkpoint (step ``every``): (launcher's exit code, stderr)."""
    args = [*SLAB, "--set", f"n_steps={n_steps}", "--checkpoint-every", str(every), "--out", str(out)]
    proc = subprocess.Popen(_command(2, args), env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + timeout
    while not os.path.exists(os.path.join(out, PRODUCTION_CHECKPOINT)):
        if proc.poll() is not None:
            pytest.fail(f"the run ended before production: {proc.communicate()[1][-3000:]}")
        if time.monotonic() > deadline:
            _finish(proc, 0.01)
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = _finish(proc, max(10.0, deadline - time.monotonic()))
    return proc.returncode, err


def _checkpoint_step(out) -> int:
    import h5py

    with h5py.File(os.path.join(out, PRODUCTION_CHECKPOINT), "r") as f:
        return int(f.attrs["step"])


def _stopped_at_one_step(code, err, out, n_steps) -> int:
    """Exit 143 on the launcher; each rank says where it stopped, at the same step,
    which is the checkpoint's; the folder says interrupted, RUNNING is gone."""
    assert code == 143, (code, err[-3000:])
    stops = {int(r): int(s) for s, r in STOPPED.findall(err)}
    assert sorted(stops) == [0, 1], err[-3000:]
    assert len(set(stops.values())) == 1, stops
    step = stops[0]
    assert 0 < step < n_steps
    assert _checkpoint_step(out) == step
    assert _summary(out)["status"] == "interrupted"
    assert not os.path.exists(os.path.join(out, "RUNNING"))
    return step


def test_two_rank_slab_completes(tmp_path):
    """(a) The README's `mpiexec -n 2 frame run mdpd.slab --backend lammps --set kernel=lucy
    --set force_weight=lammps`, tiny: it aborted with `Message truncated` at the first
    production sample (the ranks gathered the observables' quantities in the order of a
    set of strings, which follows each process' own hash seed)."""
    out = tmp_path / "slab"
    r = _run(2, [*SLAB, "--set", "n_steps=50", "--out", str(out)])
    doc = _complete(r, out)
    assert doc["backend"]["name"] == "lammps"
    assert r.stdout.count('"status": "complete"') == 1  # rank 0 alone prints the results


@pytest.mark.slow
def test_two_rank_slab_completes_ten_times(tmp_path):
    """(a) ten launches in a row, each complete (it aborted in 2 of 2 before the fix)."""
    done = []
    for k in range(10):
        out = tmp_path / f"slab{k}"
        doc = _complete(_run(2, [*SLAB, "--set", "n_steps=50", "--out", str(out)]), out)
        done.append(doc["status"])
    assert done == ["complete"] * 10


def test_sigterm_stops_every_rank_at_one_step(tmp_path):
    """(b) SIGTERM to mpiexec during production: exit 143, both ranks stopped at the same
    step (they stopped at 5960 and 5980 before: each rank checked its own flag)."""
    out = tmp_path / "slab"
    code, err = _interrupt(out, n_steps=2000, every=20)
    _stopped_at_one_step(code, err, out, 2000)


def _series(out, name="observables/thermo/temperature"):
    import h5py

    with h5py.File(os.path.join(out, "trajectory.h5"), "r") as f:
        return f[name + "/step"][:], f[name + "/value"][:]


@pytest.mark.slow
def test_sigterm_then_resume_matches_the_uninterrupted_run(tmp_path):
    """(b) interrupted on 2 ranks, resumed on 2 ranks: complete, the same samples as an
    uninterrupted run (steps), identical to it up to the interrupt, and the results
    within the tolerance the backend declares for a restart: LAMMPS' dpd_vv declares
    ``exact_restart = False`` (its pair noise is re-seeded from (seed, step): the same
    statistics, not the same numbers), so within 4 combined standard errors."""
    from frame_lammps.mapping import LammpsDPDVV

    n_steps = 400
    ref = tmp_path / "ref"
    _complete(_run(2, [*SLAB, "--set", f"n_steps={n_steps}", "--checkpoint-every", "40", "--out", str(ref)]), ref)
    out = tmp_path / "slab"
    code, err = _interrupt(out, n_steps=n_steps, every=40)
    step = _stopped_at_one_step(code, err, out, n_steps)
    doc = _complete(_run(2, ["mdpd.slab", "--resume", str(out)]), out)
    s_ref, v_ref = _series(ref)
    s_res, v_res = _series(out)
    np.testing.assert_array_equal(s_res, s_ref)  # every sample once, none twice
    before = s_ref <= step
    np.testing.assert_array_equal(v_res[before], v_ref[before])
    results, expected = doc["results"], _summary(ref)["results"]
    for key in ("surface_tension", "liquid_density", "temperature"):
        x, y = results[key], expected[key]
        if getattr(LammpsDPDVV, "exact_restart", True):
            assert x["value"] == pytest.approx(y["value"], rel=1e-9), key
        else:
            assert abs(x["value"] - y["value"]) < 4 * np.hypot(x["error"], y["error"]), (key, x, y)


def test_numba_under_two_ranks_is_refused(tmp_path):
    """(c) The numba backend does not distribute: under 2 ranks it ran the whole scene on
    each, silently. Now: one line from rank 0, exit 2, no folder."""
    out = tmp_path / "numba"
    r = _run(2, ["lj.fluid", "--backend", "numba", "--out", str(out)], timeout=90)
    assert r.returncode == 2, (r.stdout[-1000:], r.stderr[-2000:])
    lines = [x for x in r.stderr.splitlines() if x.startswith("frame:")]
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("frame: error: backend 'numba' does not distribute a run over MPI ranks")
    assert "lammps" in lines[0]
    assert not out.exists()


SITE_WITHOUT_MPI4PY = """
import sys


class _NoMPI4Py:
    def find_spec(self, name, path=None, target=None):
        if name == "mpi4py" or name.startswith("mpi4py."):
            raise ImportError("No module named 'mpi4py' (hidden by this test)")
        return None


sys.meta_path.insert(0, _NoMPI4Py())
"""


def test_two_ranks_without_mpi4py_are_refused(tmp_path):
    """(d) Without mpi4py (hidden by a sitecustomize in the child) a two-rank LAMMPS run
    is refused with a message (rank 0 used to be killed when rank 1 exited, exit 0)."""
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(SITE_WITHOUT_MPI4PY)
    env = _env()
    probe = _launch(
        [sys.executable, "-c", "import mpi4py"], {**env, "PYTHONPATH": f"{site}{os.pathsep}{env['PYTHONPATH']}"}, 60
    )
    assert probe.returncode != 0  # the hiding works
    out = tmp_path / "nompi"
    r = _run(2, [*SLAB, "--out", str(out)], timeout=90, PYTHONPATH=f"{site}{os.pathsep}{env['PYTHONPATH']}")
    assert r.returncode == 2, (r.stdout[-1000:], r.stderr[-2000:])
    lines = [x for x in r.stderr.splitlines() if x.startswith("frame:")]
    assert len(lines) == 1 and lines[0].startswith("frame: error: a run on 2 ranks needs mpi4py"), r.stderr
    assert not out.exists()


HUNG_RANK = """
import time
from mpi4py import MPI
from frame.mpi import start_watchdog, watch
comm = MPI.COMM_WORLD
start_watchdog(comm)
if comm.Get_rank() == 0:
    time.sleep(120)  # rank 0 is stuck outside MPI
with watch("a barrier rank 0 does not join"):
    comm.barrier()
"""

HUNG_LAMMPS_RANK = """
import time
import frame
from frame.terms import LJ_SPEC
s, t = LJ_SPEC.example()
eng = frame.make_backend("lammps").compile(s, frame.ForceField([t]), frame.VelocityVerlet(dt=0.001))
eng.advance(10)
if eng.rank == 0:
    time.sleep(120)       # rank 0 is stuck outside MPI
eng.fetch({"positions"})  # a collective gather rank 0 does not join
"""


def _hang(tmp_path, script: str):
    path = tmp_path / "hang.py"
    path.write_text(script)
    return _launch([_mpiexec(), "-n", "2", sys.executable, str(path)], _env(FRAME_MPI_WATCHDOG="2"), 60)


def test_watchdog_turns_a_hang_into_a_failure_naming_rank_and_call(tmp_path):
    """A rank left in a collective call by the others: after FRAME_MPI_WATCHDOG seconds
    it aborts every rank (exit 1), naming itself and the call, instead of a hung mpiexec."""
    r = _hang(tmp_path, HUNG_RANK)
    assert r.returncode == 1, (r.returncode, r.stderr[-2000:])
    assert "frame: error: rank 1 of 2 has waited 2 s in a barrier rank 0 does not join" in r.stderr


@pytest.mark.slow
def test_watchdog_names_the_lammps_call(tmp_path):
    """The same in a LAMMPS engine: the call is named with its step."""
    r = _hang(tmp_path, HUNG_LAMMPS_RANK)
    assert r.returncode == 1, (r.returncode, r.stderr[-2000:])
    assert "frame: error: rank 1 of 2 has waited 2 s in the LAMMPS call gathering 'x' at step 10" in r.stderr


FAILING_RANK_ONE = """
import frame
from frame.terms import LJ_SPEC
s, t = LJ_SPEC.example()
eng = frame.make_backend("lammps").compile(s, frame.ForceField([t]), frame.VelocityVerlet(dt=0.001))
eng.advance(10)
if eng.rank == 1:
    raise RuntimeError("rank 1 fails on purpose")
eng.fetch({"positions"})  # a collective gather rank 1 never joins
"""


@pytest.mark.slow  # the failed rank 1 waits GRACE_SECONDS (10 s) for rank 0 before it aborts
def test_a_failing_rank_other_than_0_ends_every_rank_naming_itself(tmp_path):
    script = tmp_path / "fail1.py"
    script.write_text(FAILING_RANK_ONE)
    r = _launch([_mpiexec(), "-n", "2", sys.executable, str(script)], _env(), 60)
    assert r.returncode == 1, (r.returncode, r.stderr[-2000:])
    assert "rank 1 fails on purpose" in r.stderr
    assert "frame: rank 1 of 2 ended with RuntimeError; aborting every rank" in r.stderr


@pytest.mark.slow
def test_a_refusal_of_the_output_folder_ends_every_rank_alike(tmp_path):
    """rank 0 alone checks the output folder; its refusal (an earlier run there) used to
    end rank 0 (exit 2) and leave rank 1 in LAMMPS' start-up, waiting for it forever (it
    ignored SIGTERM). Now rank 0's verdict is shared: one line, exit 2 on every rank."""
    out = tmp_path / "taken"
    out.mkdir()
    (out / "notes.txt").write_text("a user's file")
    r = _run(2, [*SLAB, "--out", str(out)], timeout=90)
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    lines = [x for x in r.stderr.splitlines() if x.startswith("frame:")]
    assert len(lines) == 1 and "exists and is not empty" in lines[0], r.stderr


WALL_TERMS = """
import sys
import numpy as np
import frame
from frame.registry import get_registry

reg = get_registry()
out = {}
for kind in ("mdpd_tether", "mdpd_wall_confinement", "mdpd_slit_confinement", "plane_wall"):
    s, t = reg.term_spec(kind).example()
    eng = frame.make_backend("lammps").compile(s, frame.ForceField([t]), frame.VelocityVerlet(dt=0.002), registry=reg)
    eng.advance(15)
    eng.advance(15)
    st = eng.fetch({"positions", "energy", "virial"})
    out[kind + "_x"], out[kind + "_e"], out[kind + "_w"] = st.positions, np.array(st.potential_energy), st.virial
if eng.rank == 0:
    np.savez(sys.argv[1], **out)
"""


def test_wall_terms_run_natively_on_two_ranks(tmp_path):
    """The MDPD wall terms and plane_wall map onto native LAMMPS styles (fix addforce
    with atom-style variables; no fix external): on 2 ranks they give the
    trajectory, energy and virial of the reference backend's integration of the
    same law to round-off (moving tether points included)."""
    from frame.registry import get_registry

    script = tmp_path / "walls.py"
    script.write_text(WALL_TERMS)
    res = tmp_path / "walls.npz"
    r = _launch([_mpiexec(), "-n", "2", sys.executable, str(script), str(res)], _env(), 120)
    assert r.returncode == 0, r.stderr[-3000:]
    got = np.load(res)
    reg = get_registry()
    for kind in ("mdpd_tether", "mdpd_wall_confinement", "mdpd_slit_confinement", "plane_wall"):
        s, t = reg.term_spec(kind).example()
        ref = frame.make_backend("reference").compile(
            s, frame.ForceField([t]), frame.VelocityVerlet(dt=0.002), registry=reg
        )
        ref.advance(30)
        st = ref.fetch({"positions", "energy", "virial"})
        moved = np.abs(st.positions - s.positions).max()
        assert moved > 1e-3, (kind, moved)
        d = got[kind + "_x"] - st.positions
        L, per = s.box.lengths, s.box.periodic
        d[:, per] -= L[per] * np.rint(d[:, per] / L[per])  # either side may wrap
        assert np.abs(d).max() < 1e-9, (kind, np.abs(d).max())
        assert float(got[kind + "_e"]) == pytest.approx(st.potential_energy, rel=1e-9, abs=1e-12), kind
        np.testing.assert_allclose(got[kind + "_w"], st.virial, rtol=1e-9, atol=1e-9, err_msg=kind)
        assert st.potential_energy > 0, kind  # the law acts in the example
