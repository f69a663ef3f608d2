"""Bad input fails before work; blow-ups name step and quantity and keep the
last good frame; H5MD files stay readable when a run is killed; restarts
are exact."""

import json
import shutil
import signal
import subprocess
import sys
import textwrap
import time

import h5py
import numpy as np
import pytest

import frame
from frame.io.h5md import read_checkpoint


def test_bad_scene_parameter_suggests():
    with pytest.raises(frame.ValidationError, match="did you mean: n_steps"):
        frame.scene("lj.fluid", n_step=10)
    with pytest.raises(frame.ValidationError, match="dt must be > 0"):
        frame.scene("lj.fluid", dt=0)
    with pytest.raises(frame.RegistryError, match="unknown backend 'numbaa'"):
        frame.scene("lj.fluid", backend="numbaa")
    with pytest.raises(frame.ValidationError, match="preset"):
        frame.scene("lj.fluid", preset="papper")


def test_bad_system_input(lj_ff):
    box = frame.Box([10, 10, 10])
    with pytest.raises(frame.ValidationError, match="masses must be finite and > 0"):
        frame.Simulation(
            frame.System([[0, 0, 0], [2, 0, 0]], box, masses=[1.0, 0.0]), lj_ff, frame.VelocityVerlet(dt=0.01)
        )
    with pytest.raises(frame.ValidationError, match="NaN"):
        frame.Simulation(frame.System([[0, 0, 0], [np.nan, 0, 0]], box), lj_ff, frame.VelocityVerlet(dt=0.01))
    with pytest.raises(frame.ValidationError, match="larger than half the periodic box"):
        frame.Simulation(
            frame.System([[0, 0, 0], [2, 0, 0]], frame.Box([4.0, 10, 10])), lj_ff, frame.VelocityVerlet(dt=0.01)
        )
    with pytest.raises(frame.ValidationError, match="larger than half the periodic box"):
        frame.OpenMMBackend(platform="Reference").compile(
            frame.System([[0, 0, 0], [2, 0, 0]], frame.Box([4.0, 10, 10])), lj_ff, frame.VelocityVerlet(dt=0.01)
        )
    with pytest.raises(frame.ValidationError, match="box lengths"):
        frame.Box([1.0, -1.0, 1.0])
    with pytest.raises(frame.ValidationError, match="unknown parameter 'epsilonn'"):
        frame.Simulation(
            frame.System([[0, 0, 0], [2, 0, 0]], box),
            frame.ForceField([frame.Term("lj_cut_shift", pairs={("A", "A"): {"epsilonn": 1, "sigma": 1}})]),
            frame.VelocityVerlet(dt=0.01),
        )
    with pytest.raises(frame.ValidationError, match=r"no parameters for type pair \(A, B\)"):
        frame.Simulation(
            frame.System([[0, 0, 0], [2, 0, 0]], box, types=[0, 1]),
            frame.ForceField([frame.Term("lj_cut_shift", pairs={("A", "A"): {"epsilon": 1, "sigma": 1}})]),
            frame.VelocityVerlet(dt=0.01),
        )


def test_blowup_names_step_and_keeps_last_good_frame(tmp_path, lj_ff):
    # two particles far inside the repulsive core: the first step launches them
    box = frame.Box([10, 10, 10])
    s = frame.System([[5, 5, 5], [5.3, 5, 5], [1, 1, 1]], box)
    sim = frame.Simulation(
        s,
        lj_ff,
        frame.VelocityVerlet(dt=0.01),
        trajectory=str(tmp_path / "t.h5"),
        trajectory_every=1,
        checkpoint=str(tmp_path / "ckpt.h5"),
        checkpoint_every=1000,
    )
    sim.engine.check_every = 1
    with pytest.raises(frame.SimulationError) as exc:
        sim.run(100)
    e = exc.value
    assert e.quantity in ("positions", "velocities") and f"step {e.step}" in str(e)
    good, attrs = read_checkpoint(tmp_path / "last_good.h5")
    assert int(attrs["step"]) < e.step
    assert np.isfinite(good["positions"]).all()
    with h5py.File(tmp_path / "t.h5", "r") as f:  # the trajectory holds only finite frames
        assert np.isfinite(f["particles/all/position/value"][()]).all()


def test_killed_run_leaves_readable_h5md(tmp_path):
    script = tmp_path / "run.py"
    script.write_text(
        textwrap.dedent(f"""
        import frame
        sc = frame.scene("lj.fluid", n_cells=4, n_equil=0, n_steps=10**7, frame_every=5, sample_every=5)
        sc.run(out={str(tmp_path / "out")!r}, progress=False)
    """)
    )
    p = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    path = tmp_path / "out" / "trajectory.h5"
    t0 = time.time()
    try:
        while time.time() - t0 < 120:
            time.sleep(0.5)
            if path.exists() and path.stat().st_size > 200_000:
                break
        time.sleep(0.3)
    finally:
        p.send_signal(signal.SIGKILL)
        p.wait()
    with h5py.File(path, "r") as f:
        pos = f["particles/all/position/value"]
        steps = f["particles/all/position/step"][()]
        assert pos.shape[0] >= 2
        n = min(pos.shape[0], len(steps))
        assert np.isfinite(pos[:n]).all()
        assert f["h5md"].attrs["version"].tolist() == [1, 1]
        assert "thermo" in f["observables"]


@pytest.mark.parametrize("backend", ["numba", "reference"])
def test_restart_is_exact(tmp_path, small_liquid, lj_ff, backend):
    def make(out, restart=False):
        return frame.Simulation(
            small_liquid,
            lj_ff,
            frame.Langevin(dt=0.005, kT=0.8, gamma=1.0, seed=5),
            backend=backend,
            observables=[frame.Thermo(every=10)],
            trajectory=str(out / "t.h5"),
            trajectory_every=20,
            checkpoint=str(out / "c.h5"),
            checkpoint_every=100,
            restart=restart,
        )

    a = tmp_path / "a"
    b = tmp_path / "b"
    sa = make(a)
    sa.run(300)
    sa.close()
    sb = make(b)
    sb.run(240)
    sb.close()  # last checkpoint at 200; 240 is 'lost'
    sc = make(b, restart=True)
    assert sc.step == 200
    sc.run(100)
    sc.close()
    xa, xb = sa.to_system(), sc.to_system()
    np.testing.assert_array_equal(xa.positions, xb.positions)
    np.testing.assert_array_equal(xa.velocities, xb.velocities)
    np.testing.assert_array_equal(sa.observables[0].array("total_energy"), sc.observables[0].array("total_energy"))
    with h5py.File(a / "t.h5") as fa, h5py.File(b / "t.h5") as fb:
        np.testing.assert_array_equal(fa["particles/all/position/step"][()], fb["particles/all/position/step"][()])
        np.testing.assert_array_equal(fa["particles/all/position/value"][()], fb["particles/all/position/value"][()])
        np.testing.assert_array_equal(
            fa["observables/thermo/total_energy/value"][()], fb["observables/thermo/total_energy/value"][()]
        )


def test_openmm_restart_continues_same_trajectory(tmp_path, small_liquid, lj_ff):
    def make(restart=False):
        return frame.Simulation(
            small_liquid,
            lj_ff,
            frame.VelocityVerlet(dt=0.005),
            backend=frame.OpenMMBackend(platform="Reference"),
            checkpoint=str(tmp_path / "c.h5"),
            checkpoint_every=50,
            restart=restart,
        )

    sa = make()
    sa.run(100)
    sb = make(restart=True)  # checkpoint of step 100
    sa.run(50)
    sb.run(50)
    np.testing.assert_array_equal(sa.to_system().positions, sb.to_system().positions)


def test_scene_run_writes_h5md_summary_and_plot(tmp_path):
    res = frame.scene("lj.fluid", n_cells=3, n_equil=100, n_steps=200, sample_every=10, frame_every=50).run(
        out=str(tmp_path), progress=False
    )
    doc = json.loads((tmp_path / "summary.json").read_text())
    for k in ("temperature", "pressure", "potential_energy", "energy_drift"):
        assert set(doc["results"][k]) >= {"value", "error", "unit"}
        assert doc["results"][k]["value"] == pytest.approx(res[k].value)
    assert doc["parameters"]["n_steps"] == 200 and doc["versions"]["numpy"] == np.__version__
    assert (tmp_path / "lj_fluid.png").stat().st_size > 1000
    with h5py.File(tmp_path / "trajectory.h5") as f:
        assert f["particles/all/position/value"].shape == (5, 108, 3)
        assert list(f["particles/all/box"].attrs["boundary"]) == [b"periodic"] * 3
        ke = f["observables/thermo/kinetic_energy/value"][()]
        assert len(ke) == 21
    # pressure from the virial agrees with the finite-difference volume derivative (checked elsewhere);
    # here: T from summary equals 2 KE/(3N-3) of the stored series
    assert doc["results"]["temperature"]["value"] == pytest.approx(np.mean(2 * ke / (3 * 108 - 3)))


def test_openmm_blowup_is_a_simulation_error(lj_ff):
    """NaN coordinates inside OpenMM's step surface as SimulationError with step and quantity."""
    box = frame.Box([10, 10, 10])
    s = frame.System([[5, 5, 5], [5.3, 5, 5], [1, 1, 1]], box)
    for platform, every in (("Reference", 1), ("CPU", 500)):  # frame's own check, or OpenMM's NaN exception
        sim = frame.Simulation(s, lj_ff, frame.VelocityVerlet(dt=0.05), backend=frame.OpenMMBackend(platform=platform))
        sim.engine.check_every = every
        with pytest.raises(frame.SimulationError) as exc:
            sim.run(1000)
        assert exc.value.step is not None and exc.value.quantity in ("positions", "velocities")
        assert "step" in str(exc.value) and "dt" in str(exc.value)


def test_every_choice_parameter_is_declared_with_the_type_of_its_choices():
    """Issue 30, item 5: a Param with choices declares ``kind`` as its choices' type
    (``kind=str`` for names), its default is one of them, and ``--set KEY=CHOICE``
    reads every choice back (dem.packing's shape was declared a float: 'shape must be
    a number, got sphere')."""
    reg = frame.get_registry()
    seen = 0
    for name, cls in sorted(reg.scenes.items()):
        for p in cls.parameters:
            if p.choices is None:
                continue
            seen += 1
            assert all(type(c) is p.kind for c in p.choices), (name, p.name, p.kind, p.choices)
            assert p.default in p.choices, (name, p.name)
            for c in p.choices:
                assert cls.parse_value(p.name, str(c)) == c, (name, p.name, c)
            with pytest.raises(frame.ValidationError, match=f"{p.name} must be one of"):
                cls.parse_value(p.name, "no-such-choice")
    assert seen > 0


@pytest.fixture
def tiny_disk(tmp_path):
    """A 3 MB tmpfs (root only; skipped where mounting is not allowed)."""
    d = tmp_path / "disk"
    d.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3M", "tmpfs", str(d)], capture_output=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here: {r.stderr.decode().strip()}")
    try:
        yield d
    finally:
        subprocess.run(["umount", "-l", str(d)], capture_output=True)


def test_a_full_disk_is_one_line_exit_1_a_failed_summary_and_a_resume(tiny_disk, tmp_path):
    """Issue 30, item 7: a real full disk (a 3 MB tmpfs fills with the trajectory). Before:
    the one-line error, ~85 lines of h5py noise, a segmentation fault (rc 139), the summary
    left 'interrupted', an empty summary.json.tmp and RUNNING left behind."""
    out = tiny_disk / "run"
    cli = [sys.executable, "-c", "import sys; from frame.cli import main; sys.exit(main(sys.argv[1:]))"]
    sets = ["--set", "n_cells=4", "--set", "n_equil=100", "--set", "n_steps=20000", "--set", "frame_every=10"]
    r = subprocess.run(
        [*cli, "run", "lj.fluid", *sets, "--out", str(out), "--quiet"], capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 1, r.stderr[-2000:]
    assert r.stderr.strip().count("\n") == 0 and "disk full" in r.stderr and "Traceback" not in r.stderr
    s = json.load(open(out / "summary.json"))
    assert s["status"] == "failed" and "No space left" in s["note"]
    left = sorted(p.name for p in out.rglob("*"))
    assert not [n for n in left if n.endswith(".tmp")] and "RUNNING" not in left
    # the cause fixed (the folder moved to a disk with room): the run resumes and completes
    room = tmp_path / "room"
    shutil.copytree(out, room)
    r = subprocess.run(
        [*cli, "run", "lj.fluid", "--resume", str(room), "--quiet"], capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stderr[-2000:]
    assert json.load(open(room / "summary.json"))["status"] == "complete"
