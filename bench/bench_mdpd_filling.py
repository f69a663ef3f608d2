"""Benchmark: the cost of mdpd.capillary_filling at its presets — numba (1 and 2
threads) and, with --lammps, frame's LAMMPS backend on one rank, the same system
and steps.

For each preset the scene's filling system is built (the periodic liquid after a
short warm-up only, no equilibration: the cost per step does not depend on it),
the slit is opened and ``--steps`` timed after ``--warmup``. Reported: particle-
steps per second, wall seconds per simulated τ (100 steps at δt = 0.01), and the
preset's whole filling run (n_steps) extrapolated on this machine.

The LAMMPS estimate for N ranks: the MDPD pair force is LAMMPS-native (``pair
mdpd``), but the slit confinement and the tethers go through ``fix external`` with
frame-mdpd's NumPy law on one rank; LAMMPS' ``pair mdpd`` is the Lucy kernel, so
the LAMMPS rows run ``kernel=lucy force_weight=lammps`` (the scene's default is
Warren's). The LAMMPS run is therefore timed twice, with
the whole force field and with the pair term alone; the difference is the serial
part t_ext, and the estimate is t(N) = t_pair / N + t_ext with ideal strong scaling
of the pair part down to ``--atoms-per-rank`` particles per rank (an assumption,
stated with the number). Not a test: writes JSON to bench/results/mdpd_filling.json.

Usage
-----
    .venv/bin/python bench/bench_mdpd_filling.py --preset paper --lammps --steps 20
"""

from __future__ import annotations

import argparse
import json
import os
import platform as _platform
import time

import frame
from frame import ForceField


def measure(preset, backend, threads, steps, warmup, pair_only=False):
    t0 = time.perf_counter()
    # LAMMPS' pair mdpd is the Lucy kernel: the LAMMPS rows run that kernel (same cut-offs and density)
    kernel = {"kernel": "lucy", "force_weight": "lammps"} if backend == "lammps" else {}
    # threads: a backend option of numba (LAMMPS runs one rank here and takes none)
    opts = {"threads": threads} if backend == "numba" and threads else {}
    sc = frame.scene(
        "mdpd.capillary_filling", preset=preset, n_warm=50, n_equil=0, backend=backend, backend_options=opts, **kernel
    )
    s = sc.build(False, {})
    build = time.perf_counter() - t0
    ff = sc.forcefield(hold=False)
    if pair_only:
        ff = ForceField([t for t in ff.terms if t.kind == "mdpd"])
    sim = frame.Simulation(s, ff, sc.integrator(seed_offset=20), backend=sc.make_backend())
    sim.run(warmup)
    t1 = time.perf_counter()
    sim.run(steps)
    wall = time.perf_counter() - t1
    sim.close()
    p = sc.params
    rate = steps / wall
    return {
        "preset": preset,
        "backend": backend,
        "kernel": p["kernel"],
        "threads": threads,
        "pair_only": pair_only,
        "n_particles": int(s.n),
        "n_liquid": int(len(s.group("liquid"))),
        "steps": steps,
        "wall_seconds": wall,
        "steps_per_second": rate,
        "particle_steps_per_second": s.n * rate,
        "wall_seconds_per_tau": 1.0 / (rate * p["dt"]),
        "production_steps": int(p["n_steps"]),
        "production_hours_here": p["n_steps"] / rate / 3600.0,
        "build_seconds": build,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--preset", action="append", help="default, paper (repeatable; default both)")
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--warmup", type=int, default=3)
    ap.add_argument("--lammps", action="store_true", help="also time the LAMMPS backend (one rank)")
    ap.add_argument("--atoms-per-rank", type=int, default=2000)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results", "mdpd_filling.json"))
    a = ap.parse_args()
    rows = []
    for preset in a.preset or ["default", "paper"]:
        runs = [("numba", 1, False), ("numba", 2, False)]
        if a.lammps:
            runs += [("lammps", 0, False), ("lammps", 0, True)]
        got = {}
        for backend, threads, pair_only in runs:
            r = measure(preset, backend, threads, a.steps, a.warmup, pair_only)
            got[(backend, threads, pair_only)] = r
            rows.append(r)
            print(
                f"{preset:8s} {backend:6s} threads {threads} {'pair only' if pair_only else 'full     '} "
                f"N = {r['n_particles']:7d}: {r['steps_per_second']:7.2f} steps/s, "
                f"{r['particle_steps_per_second']:.3g} particle-steps/s, {r['wall_seconds_per_tau']:.3g} s/tau, "
                f"production {r['production_hours_here']:.3g} h here",
                flush=True,
            )
        if a.lammps:
            full, pair = got[("lammps", 0, False)], got[("lammps", 0, True)]
            t_pair = 1.0 / pair["steps_per_second"]
            t_ext = max(1.0 / full["steps_per_second"] - t_pair, 0.0)
            ranks = max(1, full["n_particles"] // a.atoms_per_rank)
            t_n = t_pair / ranks + t_ext
            est = {
                "preset": preset,
                "estimate": "lammps_ranks",
                "ranks_assumed": ranks,
                "seconds_per_step_pair_one_rank": t_pair,
                "seconds_per_step_fix_external": t_ext,
                "seconds_per_step_on_ranks": t_n,
                "production_hours_on_ranks": full["production_steps"] * t_n / 3600.0,
                "production_hours_on_ranks_if_walls_native": full["production_steps"] * t_pair / ranks / 3600.0,
            }
            rows.append(est)
            print(
                f"{preset:8s} LAMMPS on {ranks} ranks (ideal pair scaling, fix external serial "
                f"{t_ext * 1e3:.1f} ms/step): {est['production_hours_on_ranks']:.3g} h "
                f"({est['production_hours_on_ranks_if_walls_native']:.3g} h if the walls were native)",
                flush=True,
            )
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    with open(a.out, "w") as f:
        json.dump(
            {"machine": _platform.platform(), "cpu_count": os.cpu_count(), "frame": frame.__version__, "rows": rows},
            f,
            indent=1,
        )
    print("wrote", a.out)


if __name__ == "__main__":
    main()
