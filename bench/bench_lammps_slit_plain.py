"""frame on LAMMPS against the same propane–gold slit as a plain LAMMPS input,
at 1 and 2 ranks and two sizes, side by side in one run; the cost model of
the atomistic wetting scenes on LAMMPS comes from it.

The model: the slit of ``atomistic.propane_gold.slit`` (EAM gold with fixed
back layers and a Langevin bath, united-atom propane NVE, 2 fs, LJ cut and
shifted at 2.5 σ). frame's side runs under ``mpiexec -n N`` with ``Thermo``
sampled every ``--every`` steps (the sampling interval of the filling scene);
after its timed run the engine writes itself as a plain input
(``write_input``: the same styles, groups, fixes and computes on a
``read_data`` of its state), and ``mpiexec -n N lmp -in`` runs that input for
the same number of steps: LAMMPS' own "Loop time" is the plain time. Each pair
is repeated ``--repeats`` times alternately; the best of each is compared
(this VM's speed drifts by 20-30 % within minutes).

Run:  .venv/bin/python bench/bench_lammps_slit_plain.py [--sizes 25:4,40:6] [--steps 200]
      [--out bench/results/lammps_slit_plain.json]
Output: JSON with, per size and rank count, frame's and plain LAMMPS' seconds,
atom-steps/s, the overhead frame/plain - 1, and the cost per atom-step
[s] at 1 and 2 ranks (the constants of frame_atomistic.cost).
"""

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import tempfile

from frame.peers import lammps_env

CHILD = r"""
import json, sys, time
import frame
from frame.units import BOLTZMANN_KJ_PER_MOL_K as KB
from frame_atomistic.builders import propane_gold_slit, to_system
from frame_atomistic.forcefield import propane_gold_forcefield

cells, width, steps, every, path = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), sys.argv[5]
asm = propane_gold_slit(size=(cells, cells), b=width, seed=1)
s = to_system(asm, temperature=150.0, seed=1)
sim = frame.Simulation(
    s,
    propane_gold_forcefield(),
    frame.Langevin(dt=0.002, kT=KB * 150, gamma=2.0, group="au_thermostat", fixed="au_fixed", seed=1),
    backend=frame.make_backend("lammps"),
    observables=[frame.Thermo(every=every)],
)
sim.engine.minimize(50.0)
sim.run(50)
t0, l0 = time.perf_counter(), sim.engine.lammps_seconds
sim.run(steps)
dt = time.perf_counter() - t0
inside = sim.engine.lammps_seconds - l0
sim.engine.write_input(path, steps)
if sim.engine.rank == 0:
    print("RESULT " + json.dumps({"seconds": dt, "n": s.n, "n_gold": int(len(s.group("au"))),
                                  "outside_lammps_fraction": 1.0 - inside / dt}), flush=True)
"""

LOOP = re.compile(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")


def _mpiexec():
    return os.path.join(os.path.dirname(sys.executable), "mpiexec")


def frame_run(ranks, cells, width, steps, every, path):
    env = lammps_env()
    env["OMP_NUM_THREADS"] = "1"
    cmd = [_mpiexec(), "-n", str(ranks), sys.executable, "-c", CHILD, str(cells), str(width), str(steps), str(every)]
    r = subprocess.run([*cmd, path], env=env, capture_output=True, text=True, timeout=3600)
    line = [x for x in r.stdout.splitlines() if x.startswith("RESULT ")]
    if r.returncode != 0 or not line:
        raise RuntimeError(f"frame run failed: {r.stderr[-3000:]}")
    return json.loads(line[0][7:])


def plain_run(ranks, path):
    env = lammps_env()
    env["OMP_NUM_THREADS"] = "1"
    lmp = os.path.join(os.path.dirname(sys.executable), "lmp")
    log = path + f".n{ranks}.log"
    r = subprocess.run(
        [_mpiexec(), "-n", str(ranks), lmp, "-in", path, "-log", log, "-screen", "none", "-nocite"],
        env=env,
        capture_output=True,
        text=True,
        timeout=3600,
    )
    with open(log) as fh:
        m = LOOP.findall(fh.read())
    if r.returncode != 0 or not m:
        raise RuntimeError(f"plain LAMMPS failed: {r.stderr[-3000:]}")
    t, procs, steps, atoms = m[-1]
    return {"seconds": float(t), "ranks": int(procs), "steps": int(steps), "n": int(atoms)}


def measure(cells, width, ranks, steps, every, repeats, tmp):
    fr, pl = [], []
    for k in range(repeats):
        path = os.path.join(tmp, f"slit_{cells}_{ranks}_{k}.in")
        fr.append(frame_run(ranks, cells, width, steps, every, path))
        pl.append(plain_run(ranks, path))
        print(
            f"  cells {cells} ranks {ranks}: frame {fr[-1]['seconds']:.2f} s, plain {pl[-1]['seconds']:.2f} s",
            flush=True,
        )
    bf = min(fr, key=lambda r: r["seconds"])
    bp = min(pl, key=lambda r: r["seconds"])
    n = bf["n"]
    return {
        "cells": cells,
        "width_nm": width,
        "ranks": ranks,
        "n": n,
        "n_gold": bf["n_gold"],
        "steps": steps,
        "frame_seconds": [r["seconds"] for r in fr],
        "plain_seconds": [r["seconds"] for r in pl],
        "frame_atom_steps_per_second": n * steps / bf["seconds"],
        "plain_atom_steps_per_second": n * steps / bp["seconds"],
        "overhead": bf["seconds"] / bp["seconds"] - 1.0,
        "outside_lammps_fraction": bf["outside_lammps_fraction"],
        "seconds_per_atom_step": bf["seconds"] / (n * steps),
    }


def _median_overhead(row) -> float:
    import statistics

    return statistics.median(row["frame_seconds"]) / statistics.median(row["plain_seconds"]) - 1.0


def cost_constants(rows) -> dict:
    """The cost model's constants from the largest size measured on 1 and 2 ranks:
    c1 = seconds per atom-step on one rank, e = t(1) / (2 t(2)) (frame's best times)."""
    big = max(r["n"] for r in rows)
    by = {r["ranks"]: r for r in rows if r["n"] == big}
    t1 = by[1]["seconds_per_atom_step"]
    return {"n": big, "c1_seconds_per_atom_step": t1, "efficiency_2": t1 / (2.0 * by[2]["seconds_per_atom_step"])}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="25:4,40:6", help="cells:width[nm] pairs, comma separated")
    ap.add_argument("--ranks", default="1,2")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--every", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--out", default="bench/results/lammps_slit_plain.json")
    a = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for size in a.sizes.split(","):
            cells, width = size.split(":")
            for ranks in (int(r) for r in a.ranks.split(",")):
                rows.append(measure(int(cells), float(width), ranks, a.steps, a.every, a.repeats, tmp))
                print(json.dumps(rows[-1]), flush=True)
    from frame_lammps.runtime import available

    doc = {
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "python": platform.python_version()},
        "lammps": available()[1],
        "model": "propane-gold slit: EAM Au (fixed back layers, Langevin bath), UA propane NVE, dt 2 fs",
        "every": a.every,
        "rows": rows,
        "worst_overhead": max(r["overhead"] for r in rows),
        "median_overheads": [_median_overhead(r) for r in rows],
        "cost": cost_constants(rows),
    }
    with open(a.out, "w") as fh:
        json.dump(doc, fh, indent=1)
    print(json.dumps({"worst_overhead": doc["worst_overhead"]}))


if __name__ == "__main__":
    main()
