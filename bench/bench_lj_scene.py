"""The LJ scene as a user runs it (observables and trajectory writing included)
against LAMMPS ``lj/cut`` with the peer's own input (shared/peers/lammps/
lj_bench.in: thermo every 1000 steps, rebuild every 20 steps unchecked), both on
one core, alternated ``--repeats`` times in one run; medians and their ratio.

    NUMBA_NUM_THREADS=1 .venv/bin/python bench/bench_lj_scene.py [--n-cells 20] [--steps 3000] [--repeats 3]

frame: ``frame run lj.fluid --set n_cells=N --set n_equil=200 --set n_steps=S``
(production NVE: Thermo with pressure and Momentum every 20 steps, RDF, H5MD frames
every 500 steps); its ``particle_steps_per_second`` (production only). LAMMPS: the
``Matom-step/s`` of the second ``run`` (NSTEP = S). JSON to bench/results/lj_scene.json.
"""

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile

import frame
from frame.peers import lammps_env, lmp_executable

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def frame_once(n_cells, steps):
    out = tempfile.mkdtemp(prefix="ljscene")
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "frame.cli",
            "run",
            "lj.fluid",
            "--set",
            f"n_cells={n_cells}",
            "--set",
            "n_equil=200",
            "--set",
            f"n_steps={steps}",
            "--out",
            out,
            "--overwrite",
        ],
        env=env,
        check=True,
        capture_output=True,
        timeout=3600,
    )
    with open(os.path.join(out, "summary.json")) as fh:
        return json.load(fh)["results"]["particle_steps_per_second"]["value"]


def lammps_once(n_cells, steps, checked=False):
    """The peer input as it is, or (``checked``) with frame's rebuild rule
    (``neigh_modify delay 0 every 1 check yes``: rebuild when an atom moved skin/2)."""
    exe = lmp_executable()
    inp = os.path.join(os.path.dirname(ROOT), "shared", "peers", "lammps", "lj_bench.in")
    if checked:
        text = (
            open(inp).read().replace("neigh_modify delay 0 every 20 check no", "neigh_modify delay 0 every 1 check yes")
        )
        fd, inp = tempfile.mkstemp(suffix=".in")
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
    r = subprocess.run(
        [exe, "-in", inp, "-var", "NCELL", str(n_cells), "-var", "NSTEP", str(steps), "-log", "none", "-nocite"],
        env=dict(lammps_env(), OMP_NUM_THREADS="1"),
        capture_output=True,
        text=True,
        check=True,
        timeout=3600,
    )
    perf = re.findall(r"([\d.]+) Matom-step/s", r.stdout)
    return float(perf[-1]) * 1e6


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n-cells", type=int, default=20)
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=os.path.join(HERE, "results", "lj_scene.json"))
    a = ap.parse_args()
    fr, lm, lc = [], [], []
    for k in range(a.repeats):
        fr.append(frame_once(a.n_cells, a.steps))
        lm.append(lammps_once(a.n_cells, a.steps))
        lc.append(lammps_once(a.n_cells, a.steps, checked=True))
        print(
            f"repeat {k}: frame scene {fr[-1] / 1e6:.3f} M, LAMMPS (peer input: every 20, no check) "
            f"{lm[-1] / 1e6:.3f} M, LAMMPS (check yes, frame's rule) {lc[-1] / 1e6:.3f} M atom-steps/s",
            flush=True,
        )
    doc = {
        "benchmark": "lj_scene_vs_lammps",
        "n_atoms": 4 * a.n_cells**3,
        "steps": a.steps,
        "frame_scene_particle_steps_per_second": fr,
        "lammps_atom_steps_per_second": lm,
        "lammps_checked_atom_steps_per_second": lc,
        "ratio_of_medians": statistics.median(fr) / statistics.median(lm),
        "ratio_of_medians_vs_checked": statistics.median(fr) / statistics.median(lc),
        "versions": frame.versions(),
    }
    print(
        f"ratio frame scene / LAMMPS peer input (medians): {doc['ratio_of_medians']:.3f}; "
        f"/ LAMMPS with frame's rebuild rule: {doc['ratio_of_medians_vs_checked']:.3f}"
    )
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    with open(a.out, "w") as fh:
        json.dump(doc, fh, indent=1)


if __name__ == "__main__":
    main()
