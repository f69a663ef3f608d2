"""Cost of the MDPD wall model per particle-step against bulk MDPD (issue 14:
wall particles may add at most 15 %).

The same equilibrated liquid (10 × 10 × 14, ρ = 6, N = 8 400, thesis parameters,
Warren kernel, dpd_vv γ = 18, δt = 0.01) run twice with the same N:

- bulk: fully periodic, one ``mdpd`` term;
- walls: cut at z < 2 and z > 12 into tethered rough walls (mdpd.wall's set-up:
  two types with A_sl = −35, ``mdpd_tether`` k_s = 3, ``mdpd_wall_confinement``),
  non-periodic in z.

Particle-steps/s (median of ``--repeats`` alternated runs) at 1 and 2 numba
threads; the ratio walls/bulk. Forces only between samples (no observables).

    .venv/bin/python bench/bench_mdpd_walls.py [--steps 500] [--repeats 3] [--json bench/results/mdpd_walls.json]
"""

import argparse
import json
import statistics
import time

import numpy as np

import frame
import frame_mdpd
from frame_mdpd.walls import confinement_term, cut_walls, tether_term


def liquid():
    rng = np.random.default_rng(1)
    L = np.array([10.0, 10.0, 14.0])
    n = int(6 * L.prod())
    s = frame.System(rng.random((n, 3)) * L, frame.Box(L), velocities=rng.normal(0, 1, (n, 3)), units="dpd")
    for dt, k in ((0.0025, 100), (0.01, 400)):
        sim = frame.Simulation(
            s,
            frame.ForceField([frame_mdpd.mdpd_term()]),
            frame_mdpd.DPDVelocityVerlet(dt=dt, kT=1.0, gamma=18.0, seed=k),
        )
        sim.run(k)
        s = sim.to_system()
    return s


def setups(s):
    bulk = (s, frame.ForceField([frame_mdpd.mdpd_term()]))
    w = cut_walls(s, 2.0, 12.0)
    walls = (
        w,
        frame.ForceField(
            [
                frame_mdpd.mdpd_term(types=("A", "S"), pairs={("A", "S"): -35.0}),
                tether_term(k_s=3.0),
                confinement_term(2.0, 12.0, d=0.25, k=25.0),
            ]
        ),
    )
    return {"bulk": bulk, "walls": walls}


def rate(system, ff, threads, steps):
    sim = frame.Simulation(
        system,
        ff,
        frame_mdpd.DPDVelocityVerlet(dt=0.01, kT=1.0, gamma=18.0, seed=3),
        backend=frame.NumbaBackend(skin=0.3, threads=threads),
    )
    sim.run(100)
    t = time.perf_counter()
    sim.run(steps)
    return system.n * steps / (time.perf_counter() - t)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    cases = setups(liquid())
    out = {"n_particles": cases["bulk"][0].n, "steps": a.steps, "repeats": a.repeats, "rows": []}
    for threads in (1, 2):
        r = {k: [] for k in cases}
        for _ in range(a.repeats):
            for k, (s, ff) in cases.items():
                r[k].append(rate(s, ff, threads, a.steps))
        med = {k: statistics.median(v) for k, v in r.items()}
        row = {
            "threads": threads,
            **{f"{k}_particle_steps_per_s": med[k] for k in cases},
            "walls_over_bulk_cost": med["bulk"] / med["walls"],
            "all": r,
        }
        out["rows"].append(row)
        print(
            f"threads {threads}: bulk {med['bulk']:.3e}, walls {med['walls']:.3e} particle-steps/s; "
            f"cost walls/bulk = {row['walls_over_bulk_cost']:.3f}"
        )
    from frame.scene import versions

    out["versions"] = versions()
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=2)


if __name__ == "__main__":
    main()
