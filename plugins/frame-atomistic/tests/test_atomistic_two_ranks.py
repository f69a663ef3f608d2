"""The paper preset of atomistic.capillary_filling as a route a cluster user can
take: its terms run natively on LAMMPS under ``mpiexec -n 2`` (a shortened
version completes; slow), its dry run prints the measured cost model (slow),
and the cost model itself."""

import json
import math
import os
import subprocess
import sys

import pytest

import frame
from frame_atomistic.cost import SLIT_COST

REG = frame.get_registry()
FRAME = [sys.executable, "-c", "import sys; from frame.cli import main; sys.exit(main(sys.argv[1:]))"]


def _two_ranks(args, timeout):
    if "lammps" not in REG.backends:
        pytest.skip("frame-lammps not installed")
    from frame_lammps.runtime import available

    ok, why = available()
    if not ok:
        pytest.skip(f"LAMMPS unavailable: {why}")
    exe = os.path.join(os.path.dirname(sys.executable), "mpiexec")
    if not os.path.exists(exe):
        pytest.skip("no mpiexec in the environment (pip install mpich)")
    from frame.peers import lammps_env

    env = lammps_env()
    env["OMP_NUM_THREADS"] = "1"
    return subprocess.run([exe, "-n", "2", *FRAME, *args], env=env, capture_output=True, text=True, timeout=timeout)


def test_ranks_for_a_wall_time_are_the_fewest_that_finish_in_it():
    """The cost model's inverse: the rank count it names for 24 h finishes within
    24 h, one rank fewer does not; a system too small to split gets no count."""
    n, steps = 528_813, 1_577_000
    r = SLIT_COST.ranks_for(n, steps, 24.0)
    assert r is not None and r > 2
    assert SLIT_COST.seconds_per_step(n, r) * steps <= 24 * 3600
    assert SLIT_COST.seconds_per_step(n, r - 1) * steps > 24 * 3600
    assert SLIT_COST.ranks_for(3000, 10**9, 1.0) is None
    plan = SLIT_COST.plan(n, steps, r, 8 << 30)
    assert plan["hours"] <= 24.0 and plan["ranks_for_24_h"] == r


SHORT = [
    "--set", "width=5",
    "--set", "surface=prewet",
    "--set", "cells_y=8",
    "--set", "slit_length=3",
    "--set", "fixed_end=1",
    "--set", "reservoir_length=3",
    "--set", "n_relax=100",
    "--set", "n_steps=400",
    "--set", "sample_every=10",
    "--set", "block=4",
    "--set", "theta_window=2",
    "--set", "frame_every=200",
]  # fmt: skip


@pytest.mark.slow
def test_shortened_paper_filling_completes_on_two_ranks(tmp_path):
    """The paper preset's terms (EAM gold with its Langevin bath and fixed layers, the
    pre-wetted monolayer with its held molecules, the shutter wall of the closed
    start) on 2 LAMMPS ranks at a small size for a few hundred steps: it completes,
    and the rise it reports is finite."""
    out = tmp_path / "fill"
    args = ["run", "atomistic.capillary_filling", "--preset", "paper", "--backend", "lammps", *SHORT]
    r = _two_ranks([*args, "--out", str(out), "--quiet"], 900)
    assert r.returncode == 0, r.stderr[-3000:]
    with open(out / "summary.json") as fh:
        doc = json.load(fh)
    assert doc["status"] == "complete"
    res = doc["results"]
    assert math.isfinite(res["rise_height"]["value"]), res["rise_height"]
    assert r.stdout.count('"status": "complete"') == 1  # rank 0 alone prints


@pytest.mark.slow
def test_paper_filling_dry_run_on_two_ranks_prints_the_cost_model(tmp_path):
    """``mpiexec -n 2 frame run atomistic.capillary_filling --preset paper --backend
    lammps --dry-run`` starts (every term maps natively, so two ranks are accepted),
    probes, and prints the cost model's hours on 2 ranks and the ranks for 24 h."""
    args = ["run", "atomistic.capillary_filling", "--preset", "paper", "--backend", "lammps", "--dry-run"]
    r = _two_ranks([*args, "--out", str(tmp_path / "paper")], 1200)
    assert r.returncode == 0, r.stderr[-3000:]
    doc = json.loads(r.stdout)
    cm = doc["cost_model"]
    assert cm["ranks"] == 2
    assert cm["hours"] == pytest.approx(
        SLIT_COST.seconds_per_step(doc["n_particles"], 2) * doc["planned_steps"] / 3600.0, rel=1e-9
    )
    assert "cost model:" in r.stderr and "ranks for 24 h" in r.stderr
