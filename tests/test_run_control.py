"""Resume, interrupts and safe outputs (frame.runctl, Scene.run, the CLI).

Kill tests run ``frame run lj.fluid`` in a subprocess, signal it while a
chosen phase runs (melt, equilibration, NVE production: the phase is known
from the checkpoint file that appears), resume it with ``--resume`` and
compare summary.json and the trajectory with an uninterrupted run, bit for
bit (numba backend)."""

from __future__ import annotations

import glob
import json
import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

import frame
from frame.cli import main
from frame.runctl import RunControl, RunInterrupted, active

SCENE = "lj.fluid"
SETS = [
    "--set",
    "n_cells=3",
    "--set",
    "n_equil=12000",
    "--set",
    "n_steps=16000",
    "--set",
    "frame_every=200",
    "--set",
    "sample_every=20",
]
TIMING = {"particle_steps_per_second"}  # results that measure the machine, not the physics


def _cli(*args):
    return [sys.executable, "-c", "import sys; from frame.cli import main; sys.exit(main(sys.argv[1:]))", *args]


def _run(out, *extra):
    return subprocess.run(
        _cli("run", SCENE, *SETS, "--quiet", "--out", str(out), "--checkpoint-every", "500", *extra),
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "run"
    r = _run(out)
    assert r.returncode == 0, r.stderr
    return out


def _same_run(a, b):
    sa = json.load(open(os.path.join(a, "summary.json")))
    sb = json.load(open(os.path.join(b, "summary.json")))
    assert sb["status"] == "complete"
    assert set(sa["results"]) == set(sb["results"])
    for k in sa["results"]:
        if k not in TIMING:
            assert sa["results"][k] == sb["results"][k], k
    assert sorted(sa["files"]) == sorted(sb["files"])
    with h5py.File(os.path.join(a, "trajectory.h5")) as fa, h5py.File(os.path.join(b, "trajectory.h5")) as fb:
        names = []
        fa.visit(lambda n: names.append(n) if isinstance(fa[n], h5py.Dataset) else None)
        assert "particles/all/position/value" in names and "observables/thermo/total_energy/value" in names
        for n in names:
            np.testing.assert_array_equal(fa[n][()], fb[n][()], err_msg=n)
    assert not os.path.exists(os.path.join(b, "RUNNING"))


@pytest.mark.parametrize(
    "phase,sig",
    # SIGINT, SIGTERM and SIGKILL, one phase each (SIGINT in NVE as well added 13 s and nothing the others miss)
    [("melt", signal.SIGINT), ("equilibrate", signal.SIGTERM), ("NVE", signal.SIGKILL)],
)
def test_killed_run_resumes_to_the_uninterrupted_result(reference, tmp_path, phase, sig):
    out = tmp_path / "run"
    p = subprocess.Popen(
        _cli("run", SCENE, *SETS, "--quiet", "--out", str(out), "--checkpoint-every", "500"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    t0 = time.time()
    while not glob.glob(str(out / "checkpoints" / f"*-{phase}.h5")):
        assert p.poll() is None, f"run ended before phase {phase}: {p.communicate()}"
        assert time.time() - t0 < 120
        time.sleep(0.01)
    p.send_signal(sig)
    _, err = p.communicate(timeout=120)
    assert p.returncode == (-9 if sig == signal.SIGKILL else 128 + sig), err
    if sig != signal.SIGKILL:
        assert "Traceback" not in err
        assert f"--resume {out}" in err  # the resume command is printed
        s = json.load(open(out / "summary.json"))
        assert s["status"] == "interrupted" and "results" not in s
        assert not (out / "RUNNING").exists()
    else:
        assert (out / "RUNNING").exists()  # a killed run is marked
        assert json.load(open(out / "summary.json"))["status"] == "interrupted"
    r = subprocess.run(_cli("run", SCENE, "--resume", str(out), "--quiet"), capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    _same_run(reference, out)


def test_rerun_without_flags_is_refused_and_overwrite_replaces(reference, tmp_path, capsys):
    out = tmp_path / "run"
    assert (
        main(
            [
                "run",
                SCENE,
                "--set",
                "n_cells=3",
                "--set",
                "n_equil=10",
                "--set",
                "n_steps=200",
                "--quiet",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    (out / "stale.png").write_text("old plot")  # a file frame wrote, no longer written
    manifest = json.load(open(out / "manifest.json"))
    manifest["files"].append("stale.png")
    json.dump(manifest, open(out / "manifest.json", "w"))
    capsys.readouterr()
    rc = main(["run", SCENE, "--set", "n_cells=3", "--set", "n_equil=10", "--set", "n_steps=200", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and "not empty" in err and "--overwrite" in err and "Traceback" not in err
    assert (
        main(
            [
                "run",
                SCENE,
                "--set",
                "n_cells=3",
                "--set",
                "n_equil=10",
                "--set",
                "n_steps=300",
                "--quiet",
                "--out",
                str(out),
                "--overwrite",
            ]
        )
        == 0
    )
    assert not (out / "stale.png").exists()  # nothing of the old run is left beside the new
    listed = set(json.load(open(out / "manifest.json"))["files"])
    assert {"summary.json", "run.json", "trajectory.h5"} <= listed and "stale.png" not in listed
    s = json.load(open(out / "summary.json"))
    assert s["parameters"]["n_steps"] == 300 and s["status"] == "complete"
    assert all((out / f).exists() for f in s["files"].values())


def test_overwrite_refuses_a_folder_that_is_not_a_frame_run(tmp_path, capsys):
    d = tmp_path / "mine"
    d.mkdir()
    (d / "thesis.tex").write_text("precious")
    assert main(["run", SCENE, "--out", str(d), "--overwrite"]) == 2
    assert "does not hold a frame run" in capsys.readouterr().err
    assert (d / "thesis.tex").read_text() == "precious"


@pytest.mark.parametrize("marker", ["summary.json", "run.json", "RUNNING", "manifest.json"])
def test_overwrite_never_deletes_a_file_frame_did_not_write(tmp_path, capsys, marker):
    """Issue 30, item 1: a folder with a frame marker file beside a user's files is refused whole."""
    d = tmp_path / "d"
    d.mkdir()
    (d / marker).write_text("{}")
    (d / "thesis.tex").write_text("precious")
    (d / "figs").mkdir()
    (d / "figs" / "a.png").write_text("mine")
    args = [
        "run",
        SCENE,
        "--set",
        "n_cells=3",
        "--set",
        "n_equil=10",
        "--set",
        "n_steps=10",
        "--quiet",
        "--out",
        str(d),
        "--overwrite",
    ]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "--overwrite refused" in err and "Traceback" not in err
    assert (d / "thesis.tex").read_text() == "precious" and (d / "figs" / "a.png").read_text() == "mine"
    assert main([*args, "--dry-run"]) == 2  # the dry run refuses it the same way


def test_overwrite_of_a_run_with_a_foreign_file_names_it_and_removes_nothing(tmp_path, capsys):
    out = tmp_path / "run"
    base = [
        "run",
        SCENE,
        "--set",
        "n_cells=3",
        "--set",
        "n_equil=10",
        "--set",
        "n_steps=20",
        "--quiet",
        "--out",
        str(out),
    ]
    assert main(base) == 0
    before = sorted(p.name for p in out.rglob("*"))
    (out / "checkpoints" / "notes.txt").write_text("mine")
    capsys.readouterr()
    assert main([*base, "--overwrite"]) == 2
    err = capsys.readouterr().err
    assert "checkpoints/notes.txt" in err and "did not write" in err
    assert sorted(p.name for p in out.rglob("*")) == sorted([*before, "notes.txt"])
    (out / "checkpoints" / "notes.txt").unlink()
    assert main([*base, "--overwrite"]) == 0  # only frame's files: replaced


def test_manifest_of_a_killed_run_lists_its_checkpoints_and_trajectory(tmp_path):
    out = tmp_path / "run"
    p = subprocess.Popen(
        _cli("run", SCENE, *SETS, "--quiet", "--out", str(out), "--checkpoint-every", "500"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    t0 = time.time()
    while not glob.glob(str(out / "checkpoints" / "*-NVE.h5")):
        assert p.poll() is None, p.communicate()
        assert time.time() - t0 < 120
        time.sleep(0.01)
    p.kill()
    p.communicate(timeout=60)
    listed = set(json.load(open(out / "manifest.json"))["files"])
    assert {"RUNNING", "run.json", "summary.json", "trajectory.h5"} <= listed
    assert any(f.startswith("checkpoints/") for f in listed)
    assert (
        main(
            [
                "run",
                SCENE,
                "--quiet",
                "--out",
                str(out),
                "--overwrite",
                "--set",
                "n_cells=3",
                "--set",
                "n_equil=10",
                "--set",
                "n_steps=10",
            ]
        )
        == 0
    )


@pytest.mark.parametrize(
    "case",
    [
        "file",
        "under_file",
        "unwritable",
        "overflow",
        "fraction",
        "text",
        "unknown",
        "resume_missing",
        "bad_checkpoint_every",
    ],
)
def test_bad_input_is_one_line_no_traceback_no_output(tmp_path, capsys, case):
    f = tmp_path / "afile"
    f.write_text("x")
    out = str(tmp_path / "out")
    args = {
        "file": ["--out", str(f)],
        "under_file": ["--out", str(f / "sub")],
        "unwritable": ["--out", "/proc/frame-test-out"],
        "overflow": ["--set", "n_steps=1e400", "--out", out],
        "fraction": ["--set", "n_steps=2.5", "--out", out],
        "text": ["--set", "kT=warm", "--out", out],
        "unknown": ["--set", "n_step=10", "--out", out],
        "resume_missing": ["--resume", out],
        "bad_checkpoint_every": ["--checkpoint-every", "0", "--out", out],
    }[case]
    want = {
        "file": "is a file",
        "under_file": "which is a file",
        "unwritable": "output folder",
        "overflow": "finite",
        "fraction": "must be an integer, got 2.5",
        "text": "must be a number",
        "unknown": "did you mean",
        "resume_missing": "nothing to resume",
        "bad_checkpoint_every": "positive integer",
    }[case]
    try:
        rc = main(["run", SCENE, *args])
    except SystemExit as exc:  # argparse's own errors (usage line + message)
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2
    assert want in err and "Traceback" not in err
    lines = [ln for ln in err.strip().splitlines() if "error:" in ln]  # (argparse adds its usage lines)
    assert len(lines) == 1, err
    assert not os.path.exists(out)  # nothing left behind
    assert f.read_text() == "x"


def test_debug_shows_the_traceback(tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("x")
    assert main(["--debug", "run", SCENE, "--out", str(f)]) == 2
    assert "Traceback" in capsys.readouterr().err


def test_resume_with_other_parameters_is_refused(tmp_path, capsys):
    out = tmp_path / "run"
    assert (
        main(
            [
                "run",
                SCENE,
                "--set",
                "n_cells=3",
                "--set",
                "n_equil=10",
                "--set",
                "n_steps=200",
                "--quiet",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    capsys.readouterr()
    assert main(["run", SCENE, "--resume", str(out), "--set", "n_steps=400"]) == 2
    assert "its own parameters" in capsys.readouterr().err
    assert main(["run", "mdpd.bulk", "--resume", str(out)]) in (2,)  # another scene (or an unknown one)


def test_disk_full_stops_cleanly_and_keeps_the_last_checkpoint(tmp_path, capsys, monkeypatch):
    import errno

    import frame.simulation as simmod

    out = tmp_path / "run"
    real = simmod.write_checkpoint
    calls = {"n": 0}

    def full_after_two(path, data, attrs=None):
        calls["n"] += 1
        if calls["n"] > 2:
            raise OSError(errno.ENOSPC, "No space left on device", path)
        return real(path, data, attrs)

    monkeypatch.setattr(simmod, "write_checkpoint", full_after_two)
    rc = main(
        [
            "run",
            SCENE,
            "--set",
            "n_cells=3",
            "--set",
            "n_equil=400",
            "--set",
            "n_steps=400",
            "--quiet",
            "--out",
            str(out),
            "--checkpoint-every",
            "100",
        ]
    )
    err = capsys.readouterr().err
    assert rc == 1 and "disk full" in err and "Traceback" not in err
    good = sorted(glob.glob(str(out / "checkpoints" / "*.h5")))
    assert good, "the checkpoints written before the disk filled are kept"
    data, attrs = frame.io.h5md.read_checkpoint(good[-1])  # and readable
    assert int(attrs["steps_done"]) > 0
    assert json.load(open(out / "summary.json"))["status"] == "failed"


def test_version_show_and_dry_run_of_every_installed_scene(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert "frame " in capsys.readouterr().out
    reg = frame.get_registry()
    for name, cls in sorted(reg.scenes.items()):
        assert main(["show", name]) == 0
        text = capsys.readouterr().out
        for p in cls.parameters:
            assert p.name in text and (p.unit in text)
        out = tmp_path / name
        assert main(["run", name, "--dry-run", "--out", str(out), "--set", "seed=2"]) == 0, name
        o = capsys.readouterr()
        doc = json.loads(o.out)
        assert not out.exists()  # a dry run writes nothing
        assert doc["planned_steps"] > 0
        assert doc["estimated_wall_seconds"] > 0 and doc["n_particles"] > 0, name
        # the memory estimate counts, from the parameters alone, the largest system: at least the first one built
        assert doc["n_particles"] <= doc["memory"]["particles"] <= 1.5 * doc["n_particles"], name
        assert "would run" in o.err and "peak memory about" in o.err


def test_backend_without_the_scenes_terms_is_refused_before_work(tmp_path, capsys):
    pytest.importorskip("frame_dem")
    out = tmp_path / "p"
    assert main(["run", "dem.packing", "--backend", "openmm", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "dem_repulsion" in err and "openmm" in err and "numba" in err
    assert not out.exists()


def test_provenance_and_files_in_the_summary(tmp_path):
    res = frame.scene(SCENE, n_cells=3, n_equil=20, n_steps=200).run(
        out=str(tmp_path / "r"), progress=False, command=["frame", "test"]
    )
    s = json.load(open(tmp_path / "r" / "summary.json"))
    prov = s["provenance"]
    assert prov["command"] == ["frame", "test"] and prov["started"] and prov["ended"] and prov["host"]
    assert prov["engines"] and all(e["backend"] == "numba" and e["threads"] >= 1 for e in prov["engines"])
    assert set(s["files"]) == {"trajectory", "plot", "summary", "rundata"}
    assert all((tmp_path / "r" / f).exists() for f in s["files"].values())
    assert res.files["trajectory"].endswith("trajectory.h5")


# ------------------------------------------------------------ in process
def _model(n_cells=3, seed=3):
    pos, L = frame.fcc_lattice(n_cells, 0.8442)
    s = frame.System(pos, frame.Box(L), velocities=frame.maxwell_boltzmann(np.ones(len(pos)), 1.0, seed))
    return s, frame.ForceField([frame.lj_term()])


def test_run_until_stops_at_the_same_step_after_an_interrupt(tmp_path):
    """A stop criterion that reads the state is evaluated on the states an
    uninterrupted run reaches: resumed mid-block, it stops at the same step."""

    def stop(sim):  # the melting crystal's mean squared displacement passes 0.45 sigma^2 (~ step 500)
        u = sim.to_system().unwrapped_positions()
        return float(((u - x0) ** 2).sum(1).mean()) > 0.45

    x0 = _model()[0].positions.copy()

    def make(out, resume=False):
        s, ff = _model()
        return RunControl(out=str(out), resume=resume, checkpoint_every=35), s, ff

    runs = []
    for out in (tmp_path / "a", tmp_path / "b"):
        out.mkdir()
        ctl, s, ff = make(out)
        with active(ctl):
            sim = frame.Simulation(s, ff, frame.Langevin(dt=0.005, kT=1.5, gamma=1.0, seed=1), label="cool")
            if out.name == "b":  # SIGINT while the second block runs (the handler only sets a flag)
                real = sim.engine.advance

                def advance(n, need=frozenset(), _real=real, _sim=sim):
                    if _sim._counters()[0] + n > 150 and not getattr(_sim, "_sent", False):
                        _sim._sent = True
                        os.kill(os.getpid(), signal.SIGINT)
                    return _real(n, need)

                sim.engine.advance = advance
                with pytest.raises(RunInterrupted):
                    sim.run_until(stop, 5000, every=100)
                ctl, s, ff = make(out, resume=True)
                with active(ctl):
                    sim = frame.Simulation(s, ff, frame.Langevin(dt=0.005, kT=1.5, gamma=1.0, seed=1), label="cool")
                    assert sim.restored and 150 < sim.steps_done < 200  # mid-block
                    sim.run_until(stop, 5000, every=100)
            else:
                sim.run_until(stop, 5000, every=100)
        runs.append(sim)
    a, b = runs
    assert a.stopped and b.stopped and a.steps_done == b.steps_done and a.steps_done % 100 == 0
    assert a.steps_done > 200  # the criterion was not met at once
    np.testing.assert_array_equal(a.to_system().positions, b.to_system().positions)


def test_run_after_run_until_resumes_to_the_same_step(tmp_path):
    """run_until, then run(), then run_until again on one Simulation, interrupted during
    run() and during the second run_until and resumed each time: the run ends at the
    uninterrupted run's step and state, each call with its stopped flag (the checkpoint
    records where every finished call ended: the restored steps beyond the replayed
    run_until belong to the run() after it, which advances only its remainder)."""
    x0 = _model()[0].positions.copy()
    first_end = []

    def stop(sim):  # the melting crystal's mean squared displacement passes 0.2 sigma^2
        u = sim.to_system().unwrapped_positions()
        return float(((u - x0) ** 2).sum(1).mean()) > 0.2

    def calls(sim):
        flags = []
        sim.run_until(stop, 5000, every=50)
        flags.append(sim.stopped)
        sim.run(120)
        sim.run_until(lambda s: s.steps_done >= first_end[0] + 300, first_end[0] + 310, every=50)
        flags.append(sim.stopped)
        sim.run_until(lambda s: False, first_end[0] + 400, every=50)  # ends by its bound: not stopped
        flags.append(sim.stopped)
        return flags, sim.steps_done

    def make(out, resume=False):
        s, ff = _model()
        ctl = RunControl(out=str(out), resume=resume, checkpoint_every=35)
        with active(ctl):
            return frame.Simulation(s, ff, frame.Langevin(dt=0.005, kT=1.5, gamma=1.0, seed=1), label="cool"), ctl

    out_a = tmp_path / "a"
    out_a.mkdir()
    sim, ctl = make(out_a)
    with active(ctl):
        sim.run_until(stop, 5000, every=50)
        first_end.append(sim.steps_done)
    sim, ctl = make(out_a)
    with active(ctl):
        ref = calls(sim)
    assert first_end[0] % 50 == 0 and first_end[0] > 0  # the criterion met at a block boundary
    assert ref == ([True, True, False], first_end[0] + 400)
    x_ref = sim.to_system().positions
    for k, at in enumerate((first_end[0] + 60, first_end[0] + 170)):  # inside run(), inside the second run_until
        out = tmp_path / f"b{k}"
        out.mkdir()
        sim, ctl = make(out)
        real = sim.engine.advance

        def advance(n, need=frozenset(), _real=real, _sim=sim, _at=at):
            if _sim._counters()[0] + n > _at and not getattr(_sim, "_sent", False):
                _sim._sent = True
                os.kill(os.getpid(), signal.SIGINT)
            return _real(n, need)

        sim.engine.advance = advance
        with active(ctl), pytest.raises(RunInterrupted):
            calls(sim)
        sim, ctl = make(out, resume=True)
        assert sim.restored and at < sim.steps_done < at + 50
        with active(ctl):
            assert calls(sim) == ref
        np.testing.assert_array_equal(sim.to_system().positions, x_ref)


def test_wall_time_checkpoints_are_written_during_a_long_call(tmp_path, monkeypatch):
    s, ff = _model()
    saved = []
    with active(RunControl(out=str(tmp_path), checkpoint_wall=1e-9)):
        sim = frame.Simulation(s, ff, frame.VelocityVerlet(dt=0.005), label="nve")
        real = sim.save_checkpoint
        monkeypatch.setattr(sim, "save_checkpoint", lambda path=None: saved.append(sim._counters()[0]) or real(path))
        sim.run(400)
    assert len(saved) >= 3 and saved[0] < 400 and saved[-1] == 400  # during the call, and at its end
    _, attrs = frame.io.h5md.read_checkpoint(sim.checkpoint_path)
    assert int(attrs["steps_done"]) == 400 and float(attrs["wall_seconds"]) > 0


def test_chunked_advance_is_bit_identical_to_one_call():
    """The run loop splits long stretches into chunks (to see signals); the
    trajectory must not change by a bit."""
    s, ff = _model()
    a = frame.Simulation(
        s, ff, frame.Langevin(dt=0.005, kT=1.0, gamma=1.0, seed=4), observables=[frame.Thermo(every=97)]
    )
    a.run(1000)
    b = frame.Simulation(
        s, ff, frame.Langevin(dt=0.005, kT=1.0, gamma=1.0, seed=4), observables=[frame.Thermo(every=97)]
    )
    for n in (1, 2, 3, 5, 8, 13, 21, 34, 55, 89, 144, 233, 392):
        b.run(n)
    assert b.step == a.step == 1000
    np.testing.assert_array_equal(a.to_system().positions, b.to_system().positions)
    np.testing.assert_array_equal(a.observables[0].array("total_energy"), b.observables[0].array("total_energy"))


# ------------------------------------------- edited, damaged and bad resume input
TINY = ["--set", "n_cells=3", "--set", "n_equil=10", "--set", "n_steps=10", "--quiet"]


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """A finished tiny lj.fluid run with a checkpoint of each of its three phases."""
    out = tmp_path_factory.mktemp("tiny") / "run"
    assert main(["run", SCENE, *TINY, "--out", str(out), "--checkpoint-every", "5"]) == 0
    return out


def _copy_run(tiny_run, tmp_path):
    import shutil

    out = tmp_path / "run"
    shutil.copytree(tiny_run, out)
    return out


def _one_line_error(err):
    assert "Traceback" not in err, err
    lines = [ln for ln in err.strip().splitlines() if "error:" in ln]
    assert len(lines) == 1 and err.strip().startswith("frame: error: "), err
    return lines[0]


def test_checkpoints_and_run_json_carry_the_record_digest(tiny_run):
    from frame.io import record

    doc = json.load(open(tiny_run / "run.json"))
    assert doc["record_sha256"] == record.digest(record.record_of(doc)) == record.digest(doc["record"])
    paths = record.checkpoint_files(tiny_run)
    assert [os.path.basename(p)[:3] for p in paths] == ["001", "002", "003"]
    for p in paths:
        sha, rec = record.checkpoint_record(p)
        assert sha == doc["record_sha256"] and rec == doc["record"]


@pytest.mark.parametrize(
    "key,new,checkpoints",
    [("dt", 0.004, True), ("seed", 2, True), ("dt", 0.004, False)],
)
def test_resume_refuses_an_edited_run_json_before_work(tiny_run, tmp_path, capsys, key, new, checkpoints):
    """Item 3: run.json edited after the run started (dt 0.005 -> 0.004, seed 1 -> 2):
    refused, naming the key and both values, and nothing in the folder changes."""
    import shutil

    out = _copy_run(tiny_run, tmp_path)
    if not checkpoints:
        shutil.rmtree(out / "checkpoints")
    doc = json.load(open(out / "run.json"))
    old = doc["parameters"][key]
    doc["parameters"][key] = new
    json.dump(doc, open(out / "run.json", "w"))
    summary = (out / "summary.json").read_text()
    capsys.readouterr()
    rc = main(["run", SCENE, "--resume", str(out), "--quiet"])
    line = _one_line_error(capsys.readouterr().err)
    made = "the checkpoints were made" if checkpoints else "the run started"
    assert rc == 2
    assert f"run.json was edited after the run started: parameters.{key} is {new}, {made} with {old}" in line
    assert (out / "summary.json").read_text() == summary  # refused before any work
    assert not (out / "RUNNING").exists()


def _corrupt(path, keep=0):
    """Random bytes over ``path`` from byte ``keep`` on (HDF5 superblock kept if keep > 0)."""
    b = bytearray(open(path, "rb").read())
    b[keep:] = np.random.default_rng(3).integers(0, 256, len(b) - keep, dtype=np.uint8).tobytes()
    open(path, "wb").write(bytes(b))


def _bad_resume_input(case, out):
    """Spoil the run folder ``out`` as ``case`` says; return the extra CLI arguments."""
    ckpt = out / "checkpoints" / "003-lj-fluid-NVE.h5"
    if case == "run_json_empty":
        (out / "run.json").write_text("")
    elif case == "run_json_not_json":
        (out / "run.json").write_text('{"scene": "lj.fluid", ')
    elif case == "run_json_list":
        (out / "run.json").write_text("[1, 2]")
    elif case == "checkpoint_shape":
        with h5py.File(ckpt, "a") as f:
            del f["engine/positions"]
            f["engine/positions"] = np.zeros((108, 2))
    elif case == "checkpoint_bytes":
        _corrupt(ckpt)
    elif case == "checkpoint_inner_bytes":
        _corrupt(ckpt, keep=2048)
    elif case == "trajectory_bytes":
        _corrupt(out / "trajectory.h5", keep=2048)
    elif case == "resume_preset":
        return ["--preset", "paper"]
    return []


@pytest.mark.parametrize(
    "case,rc,want",
    [
        ("run_json_empty", 1, "run.json is damaged: empty"),
        ("run_json_not_json", 1, "run.json is damaged: not JSON"),
        ("run_json_list", 2, "does not hold a run record (a JSON object), but a JSON list"),
        ("checkpoint_shape", 2, "003-lj-fluid-NVE.h5 does not fit this run (positions of shape (108, 2)"),
        ("checkpoint_bytes", 1, "003-lj-fluid-NVE.h5 is damaged"),
        ("checkpoint_inner_bytes", 1, "003-lj-fluid-NVE.h5 is damaged"),
        ("trajectory_bytes", 1, "trajectory.h5 is damaged"),
        ("resume_preset", 2, "it ran with preset 'default', not 'paper'"),
    ],
)
def test_bad_resume_input_is_one_line_no_traceback(tiny_run, tmp_path, capsys, case, rc, want):
    """Items 6 and 8: a damaged or unfitting run.json, checkpoint or trajectory, and a
    --preset other than the run's: one line ``frame: error: ...``; exit 1 for a file
    that cannot be read (damaged), 2 for input that does not fit."""
    out = _copy_run(tiny_run, tmp_path)
    extra = _bad_resume_input(case, out)
    capsys.readouterr()
    got = main(["run", SCENE, "--resume", str(out), "--quiet", *extra])
    line = _one_line_error(capsys.readouterr().err)
    assert got == rc and want in line, line
    if case.startswith("checkpoint_") and case != "checkpoint_shape":
        assert "restarted from that phase (lj-fluid-NVE)" in line and "intact" not in line


@pytest.mark.parametrize(
    "case,args,want",
    [
        ("skin_text", ["--backend-option", "skin=abc"], "option skin must be a number, got 'abc'"),
        ("threads_fraction", ["--backend-option", "threads=1.5"], "option threads must be an integer or none"),
        ("skin_none", ["--backend-option", "skin=none"], "option skin must be a number, got None"),
        ("set_twice", ["--set", "n_steps=20"], "--set n_steps given twice"),
    ],
)
def test_bad_run_input_is_one_line_no_traceback_no_output(tmp_path, capsys, case, args, want):
    """Items 6 and 8: backend options of the wrong type and a repeated --set are refused
    (exit 2) before anything is written."""
    out = tmp_path / "out"
    rc = main(["run", SCENE, *TINY, "--out", str(out), *args])
    line = _one_line_error(capsys.readouterr().err)
    assert rc == 2 and want in line, line
    assert not out.exists()


@pytest.mark.parametrize("who", ["unrelated", "python", "other_host"])
def test_a_stale_running_marker_blocks_only_a_live_frame_run_here(tmp_path, capsys, who):
    """Issue 30, item 8: RUNNING blocked --resume when any process of that pid lived on this
    host, whatever host had written it."""
    import platform

    out = tmp_path / "run"
    tiny = ["--set", "n_cells=3", "--set", "n_equil=10", "--set", "n_steps=20", "--quiet"]
    assert main(["run", SCENE, *tiny, "--out", str(out)]) == 0
    cmd = ["sleep", "30"] if who == "unrelated" else [sys.executable, "-c", "import time; time.sleep(30)"]
    p = subprocess.Popen(cmd)
    try:
        host = "elsewhere.example" if who == "other_host" else platform.node()
        (out / "RUNNING").write_text(json.dumps({"pid": p.pid, "host": host, "started": "earlier"}))
        capsys.readouterr()
        rc = main(["run", SCENE, "--resume", str(out), "--quiet"])
        err = capsys.readouterr().err
    finally:
        p.kill()
        p.wait()
    if who == "unrelated":
        assert rc == 0  # a live pid that is no frame run: the marker is stale
    elif who == "python":
        assert rc == 2 and "run in progress" in err
    else:
        assert rc == 2 and "elsewhere.example" in err and "remove" in err


def test_bad_input_found_while_building_leaves_no_folder(tmp_path, capsys):
    """Issue 30, item 8: a cut-off beyond the box is found when the scene builds its system,
    after the folder was made; the folder used to stay (a 'failed' summary), so the same
    --out was then refused."""
    out = tmp_path / "rc"
    assert main(["run", SCENE, "--set", "r_cut=10", "--set", "n_cells=2", "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "larger than half the periodic box" in err and "Traceback" not in err
    assert not out.exists()
    tiny = ["--set", "n_cells=3", "--set", "n_equil=10", "--set", "n_steps=20", "--quiet"]
    assert main(["run", SCENE, *tiny, "--out", str(out)]) == 0  # the same --out, no flag needed
