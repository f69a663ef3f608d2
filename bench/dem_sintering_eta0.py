"""eta = 0 (minimum-norm) inertia-free solve: the bond-space stage against plain CG on M
from zero (``bond_space=False``), on the benchmark's spheres (green, and shrunk by 3 %:
"sintered", necks spread over decades), one process, both paths on the same matrix.
Reports iterations, seconds, residuals and the relative difference of the two solutions.
Not a test; writes JSON.

Usage
-----
    .venv/bin/python bench/dem_sintering_eta0.py --sizes 3000,30000,100000
    .venv/bin/python bench/dem_sintering_eta0.py --sizes 100000 --states sintered --bond-space-only --threads 2 \
        --json bench/results/dem_sintering_eta0_1e5_2threads.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from bench_dem_sintering import sintered, sphere, tiled_block  # noqa: E402


def numba_threads():
    import numba

    return numba.get_num_threads()


def main():
    from frame_dem.inertia_free import assemble, solve_velocities
    from frame_dem.sintering import Bonds, SinteringLaw

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="3000,30000,100000")
    ap.add_argument("--json", default="bench/results/dem_sintering_eta0.json")
    ap.add_argument("--states", default="green,sintered")
    ap.add_argument("--bond-space-only", action="store_true", help="skip plain CG on M (the slow path)")
    ap.add_argument("--threads", type=int, default=0, help="numba threads (default: numba's)")
    a = ap.parse_args()
    if a.threads:
        import numba

        numba.set_num_threads(a.threads)
    block, L = tiled_block(2000)
    rows = []
    for n in [int(x) for x in a.sizes.split(",")]:
        green = sphere(block, L, n)
        states = {"green": lambda: green, "sintered": lambda: sintered(green)}  # noqa: B023  (called below, same n)
        for state, pos in ((s, states[s]()) for s in a.states.split(",")):
            law = SinteringLaw(eta=0.0)
            pairs, rij, r = Bonds(len(pos)).update(pos, law)
            M, b = assemble(len(pos), pairs, rij, r, law)
            got = {}
            for bs in (True,) if a.bond_space_only else (False, True):
                t0 = time.perf_counter()
                v, info = solve_velocities(
                    M, b, pos, pairs, law, "cg", rtol=1e-8, max_iter=100000, strict=False, rij=rij, bond_space=bs
                )
                row = {
                    "n": n,
                    "state": state,
                    "bond_space": bs,
                    "bonds": len(pairs),
                    "threads": numba_threads(),
                    "seconds": time.perf_counter() - t0,
                    "iterations": info.iterations,
                    "bond_space_iterations": info.extra.get("bond_space_iterations", 0),
                    "residual": info.residual,
                }
                got[bs] = v
                rows.append(row)
            if len(got) == 2:
                rows[-1]["relative_difference"] = float(
                    np.linalg.norm(got[True] - got[False]) / np.linalg.norm(got[False])
                )
            for row in rows[-len(got) :]:
                print(json.dumps({k: (round(x, 4) if isinstance(x, float) else x) for k, x in row.items()}), flush=True)
    os.makedirs(os.path.dirname(a.json), exist_ok=True)
    with open(a.json, "w") as f:
        json.dump({"benchmark": "dem_sintering_eta0", "rtol": 1e-8, "cpus": os.cpu_count(), "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
