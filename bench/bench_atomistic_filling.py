"""Benchmark: the cost of atomistic.capillary_filling (or, with --scene contact_line,
atomistic.contact_line) at its presets, on the OpenMM CPU platform and (with --lammps)
frame's LAMMPS backend on one rank, the same system and steps.

For each preset and gold model (frozen, eam) the scene's production system is built (the
closed-start assembly or the driven slug, no relaxation), ``--warmup`` steps are run, then
``--steps`` timed;
the numbers are particle-steps per second (all particles, fixed gold included, and the
mobile ones), wall seconds per simulated ps, and the preset's whole production
(n_steps) extrapolated on this machine. A LAMMPS cluster estimate assumes ideal strong
scaling of the measured one-rank rate down to ``--atoms-per-rank`` particles per rank
(state it with the number; LAMMPS' scaling for short-range MD holds to about a thousand
atoms per core). Not a test: writes JSON to bench/results/.

Usage
-----
    .venv/bin/python bench/bench_atomistic_filling.py                    # default and paper, frozen and eam
    .venv/bin/python bench/bench_atomistic_filling.py --preset default --lammps --steps 100
    .venv/bin/python bench/bench_atomistic_filling.py --scene contact_line --lammps   # -> atomistic_contact_line.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform as _platform
import time

import frame
from frame_atomistic.contact_line import AtomisticContactLine
from frame_atomistic.filling import AtomisticCapillaryFilling

SCENES = {"capillary_filling": AtomisticCapillaryFilling, "contact_line": AtomisticContactLine}


def production_model(sc):
    """(force field, integrator) of the scene's production phase."""
    if isinstance(sc, AtomisticContactLine):
        return sc.forcefield(sc.acceleration()), sc.production_integrator()
    return sc.forcefield(shutter=False), sc.production_integrator()


def measure(preset, gold, steps, warmup, backend, threads, scene="capillary_filling"):
    t0 = time.perf_counter()
    # threads: a backend option of OpenMM's CPU platform (0: OpenMM's default); LAMMPS takes none
    opts = {"threads": threads} if backend == "openmm" and threads else {}
    sc = SCENES[scene](preset=preset, gold=gold, backend=backend, backend_options=opts)
    s = sc.build_system()
    build = time.perf_counter() - t0
    p = sc.params
    dt = p["dt"] * 1e-3
    ff, integ = production_model(sc)
    sim = frame.Simulation(s, ff, integ, backend=sc.make_backend())
    sim.run(warmup)
    t1 = time.perf_counter()
    sim.run(steps)
    wall = time.perf_counter() - t1
    sim.close()
    mobile = s.n - len(s.group(sc.held))
    rate = steps / wall
    return {
        "scene": sc.name,
        "preset": preset,
        "gold": gold,
        "backend": backend,
        "n_particles": int(s.n),
        "n_gold": int(len(s.group("au"))),
        "n_propane_sites": int(len(s.group("propane"))),
        "n_mobile": int(mobile),
        "steps": steps,
        "wall_seconds": wall,
        "steps_per_second": rate,
        "particle_steps_per_second": s.n * rate,
        "mobile_particle_steps_per_second": mobile * rate,
        "wall_seconds_per_ps": 1.0 / (rate * dt),
        "production_steps": int(p["n_steps"]),
        "production_hours_here": p["n_steps"] / rate / 3600.0,
        "build_seconds": build,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default="capillary_filling", choices=sorted(SCENES))
    ap.add_argument("--preset", action="append", help="default, paper (repeatable; default both)")
    ap.add_argument("--gold", action="append", help="frozen, eam (repeatable; default both)")
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--lammps", action="store_true", help="also time the LAMMPS backend (one rank)")
    ap.add_argument("--atoms-per-rank", type=int, default=2000)
    ap.add_argument(
        "--out", default=None, help="default: bench/results/atomistic_filling.json or atomistic_contact_line.json"
    )
    a = ap.parse_args()
    if a.out is None:
        name = "atomistic_filling.json" if a.scene == "capillary_filling" else f"atomistic_{a.scene}.json"
        a.out = os.path.join(os.path.dirname(__file__), "results", name)
    rows = []
    for preset in a.preset or ["default", "paper"]:
        for gold in a.gold or ["frozen", "eam"]:
            for backend in ["openmm", "lammps"] if a.lammps else ["openmm"]:
                r = measure(preset, gold, a.steps, a.warmup, backend, a.threads, a.scene)
                if backend == "lammps":
                    ranks = max(1, r["n_particles"] // a.atoms_per_rank)
                    r["cluster_ranks_assumed"] = ranks
                    r["cluster_production_hours_estimate"] = r["production_hours_here"] / ranks
                rows.append(r)
                print(
                    f"{preset:8s} {gold:6s} {backend:7s} N = {r['n_particles']:7d} ({r['n_mobile']} mobile): "
                    f"{r['steps_per_second']:8.2f} steps/s, {r['particle_steps_per_second']:.3g} particle-steps/s, "
                    f"{r['wall_seconds_per_ps']:.3g} s/ps, production {r['production_hours_here']:.3g} h here"
                    + (
                        f", ~{r['cluster_production_hours_estimate']:.3g} h on {r['cluster_ranks_assumed']} ranks"
                        if "cluster_ranks_assumed" in r
                        else ""
                    ),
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
