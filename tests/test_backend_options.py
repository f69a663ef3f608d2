"""make_backend(name, **options) and a scene's backend options: options reach
the engine, unknown ones are refused before work, a scene's preferences apply
only where the backend takes them, and a resume keeps the run's options."""

import json
import subprocess
import sys

import pytest

import frame
from frame.simulation import backend_options, make_backend


def test_options_reach_the_backend_and_unknown_ones_are_refused():
    b = make_backend("numba", skin=0.45, threads=1)
    assert (b.skin, b.threads) == (0.45, 1)
    with pytest.raises(frame.ValidationError, match="no option.*platfrom.*accepts: skin, threads"):
        make_backend("numba", platfrom="CPU")
    assert "device_index" in backend_options(frame.OpenMMBackend)
    assert make_backend("openmm", platform="Reference", device_index=None).platform == "Reference"


def test_preferences_apply_only_where_accepted():
    assert make_backend("numba", prefer={"skin": 0.2, "platform": "CPU"}).skin == 0.2
    r = make_backend("reference", prefer={"skin": 0.2})  # no skin option: ignored
    assert isinstance(r, frame.ReferenceBackend)
    assert make_backend("numba", prefer={"skin": 0.2}, skin=0.5).skin == 0.5  # explicit wins


def test_scene_backend_options_reach_the_engine_and_the_record(tmp_path):
    sc = frame.scene("lj.fluid", n_cells=3, n_equil=10, n_steps=20, backend_options={"skin": 0.37, "threads": 1})
    sim = sc.build()
    assert sim.engine.skin == 0.37
    out = tmp_path / "run"
    sc.run(out=str(out), progress=False)
    doc = json.loads((out / "summary.json").read_text())
    assert doc["backend"]["skin"] == 0.37 and doc["backend"]["threads"] == 1
    with pytest.raises(frame.ValidationError, match="no option"):
        frame.scene("lj.fluid", backend_options={"precision": "double"})


def test_an_engine_thread_count_does_not_leak_into_the_process():
    """A small engine runs on one thread (automatic choice) but puts numba's thread count
    back after each call: later numba work in the process keeps its threads."""
    import numba

    from frame.simulation import engine_info

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 numba threads")
    old = numba.get_num_threads()
    try:
        numba.set_num_threads(2)
        sim = frame.scene("lj.fluid", n_cells=3, n_equil=10, n_steps=20).build()  # 108 particles
        assert sim.engine.thread_count() == 1 and engine_info(sim.engine)["threads"] == 1
        assert numba.get_num_threads() == 2
        sim.run(30)
        sim.engine.evaluate()
        assert numba.get_num_threads() == 2
    finally:
        numba.set_num_threads(old)


def test_resume_refuses_other_backend_options(tmp_path):
    out = str(tmp_path / "r")
    cmd = [
        sys.executable,
        "-m",
        "frame.cli",
        "run",
        "lj.fluid",
        "--set",
        "n_cells=3",
        "--set",
        "n_equil=10",
        "--set",
        "n_steps=20",
        "--backend-option",
        "skin=0.35",
        "--out",
        out,
        "--quiet",
    ]
    assert subprocess.run(cmd, capture_output=True, text=True, timeout=300).returncode == 0
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "frame.cli",
            "run",
            "lj.fluid",
            "--resume",
            out,
            "--backend-option",
            "skin=0.4",
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 2 and "backend options" in r.stderr


def test_cli_output_into_a_closed_pipe_is_not_an_error():
    """The reader of ``frame show`` goes away before it writes (as ``| head`` does):
    exit 0, no 'error', no word of checkpoints."""
    p = subprocess.Popen(
        [sys.executable, "-m", "frame.cli", "show", "mdpd.slab"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    p.stdout.close()  # before the child (still importing) writes a byte
    err = p.stderr.read()
    assert p.wait(timeout=120) == 0 and "error" not in err and "checkpoint" not in err, err


def _with_preset_options():
    """lj.fluid with a preset ``tiny`` that carries a default backend option (one thread)."""
    base = frame.get_registry().scene("lj.fluid")

    class Tiny(base):
        presets = {**base.presets, "tiny": {"n_cells": 3, "n_equil": 10, "n_steps": 20}}
        preset_backend_options = {"tiny": {"threads": 1, "platform": "Reference"}}

    return Tiny


def test_a_preset_carries_default_backend_options_that_explicit_ones_override():
    """A preset's backend options reach the backend built by name (only those it accepts:
    numba takes threads, not platform); an explicit option wins; another preset, or a
    backend given built, gets none; the run record holds what was used."""
    from frame.scene import run_record

    Tiny = _with_preset_options()
    sc = Tiny(preset="tiny")
    assert sc.backend_options == {"threads": 1}
    assert sc.make_backend().options["threads"] == 1
    assert run_record(sc)["backend_options"] == {"threads": 1}
    assert Tiny(preset="tiny", backend_options={"threads": 2}).make_backend().options["threads"] == 2
    assert Tiny(preset="tiny", backend="openmm").backend_options == {"threads": 1, "platform": "Reference"}
    assert Tiny(preset="default").backend_options == {}
    assert Tiny(preset="tiny", backend=frame.NumbaBackend(threads=2)).backend_options == {}


def test_frame_sweep_and_tradeoff_pass_backend_options_to_every_run(tmp_path, capsys):
    """``--backend-option`` on ``frame sweep`` and ``frame tradeoff`` reaches every run (its
    summary's backend) and is recorded in the report; an option the backend lacks is refused."""
    from frame.cli import main

    tiny = ["--set", "n_cells=3", "--set", "n_equil=10", "--set", "n_steps=40", "--quiet"]
    out = tmp_path / "sweep"
    args = ["sweep", "lj.fluid", "--param", "kT=1.0,1.2", *tiny, "--backend-option", "skin=0.41", "--out", str(out)]
    assert main(args) == 0
    assert json.loads((out / "sweep.json").read_text())["backend_options"] == {"skin": 0.41}
    for kT in ("1.0", "1.2"):
        assert json.loads((out / f"lj.fluid-kT={kT}" / "summary.json").read_text())["backend"]["skin"] == 0.41
    t = tmp_path / "tradeoff"
    args = ["tradeoff", "lj.fluid", "--knob", "dt=0.005,0.01", *tiny, "--backend-option", "skin=0.41", "--out", str(t)]
    assert main(args) == 0
    assert json.loads((t / "tradeoff.json").read_text())["backend_options"] == {"skin": 0.41}
    assert json.loads((t / "dt=0.005" / "summary.json").read_text())["backend"]["skin"] == 0.41
    capsys.readouterr()
    bad = ["--backend-option", "platform=CPU", "--out", str(tmp_path / "bad")]
    assert main(["sweep", "lj.fluid", "--param", "kT=1.0,1.2", *tiny, *bad]) == 2
    assert "no option(s) platform" in capsys.readouterr().err
