"""Mass scaling at the thesis' set-up (spec section 4): a 381-particle green body at eta = 0,
mass-scaled DEM with m = 8.6e-11 and 8.6e-8 (reduced units of frame_dem.sintering) against
the inertia-free (minimum-norm) curve, through the ``dem.sintering_mass_scan`` scene
(cube cut from a 742-particle 60 % packing, seed 1: 381 particles). Reports rho/rho0(t) of
every run and the differences m - inertia-free at every comparison time. Not a test;
writes JSON.

Usage
-----
    .venv/bin/python bench/dem_mass_scaling_381.py --t-ends 4e-6,2e-5 --samples 16,20 \
        --json bench/results/dem_mass_scaling_381.json
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

BODY = {"n_particles": 742, "shape": "cube", "shape_size": 0.8, "seed": 1, "relative_density": 0.60}
MASSES = "8.6e-8,8.6e-11"


def one_scan(t_end: float, n_samples: int, out: str) -> dict:
    """The scene at this window: curves, differences, the scene's results and its costs."""
    import frame
    from frame_dem.sintering_scenes import _mass_scan_curves

    kw = {**BODY, "eta": 0.0, "masses": MASSES, "t_end": t_end, "n_samples": n_samples}
    t0 = time.perf_counter()
    res = frame.scene("dem.sintering_mass_scan", **kw).run(out=out, progress=False)
    wall = time.perf_counter() - t0
    data = frame.RunData.load(out)
    p = {**frame.scene("dem.sintering_mass_scan", **kw).params}
    ts, ref, curves = _mass_scan_curves(p, data)
    runs = {}
    for m, rho in curves.items():
        diff = rho - ref
        runs[f"{m:g}"] = {
            "rho_ratio": rho.tolist(),
            "difference": diff.tolist(),
            "max_abs_difference": float(np.abs(diff).max()),
            "difference_end": float(diff[-1]),
            "dt": data.meta["mass_runs"][f"{m:g}"]["dt"],
            "steps": data.meta["mass_runs"][f"{m:g}"]["steps"],
        }
    return {
        "parameters": kw,
        "n_particles_body": int(res["n_particles_body"].value),
        "body_size_R": float(res["body_size"].value),
        "proposed_mass": float(res["proposed_mass"].value),
        "times": ts.tolist(),
        "rho_ratio_inertia_free": ref.tolist(),
        "mass_scaled": runs,
        "wall_seconds": wall,
        "performance": data.performance,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--t-ends", default="4e-6,2e-5")
    ap.add_argument("--samples", default="16,20")
    ap.add_argument("--out", default="/tmp/dem_mass_scaling_381")
    ap.add_argument("--json", default="bench/results/dem_mass_scaling_381.json")
    a = ap.parse_args()
    scans = []
    for t_end, n in zip((float(x) for x in a.t_ends.split(",")), (int(x) for x in a.samples.split(","))):
        scans.append(one_scan(t_end, n, os.path.join(a.out, f"t{t_end:g}")))
        s = scans[-1]
        print(
            json.dumps({"t_end": t_end, "n": s["n_particles_body"], "wall_s": round(s["wall_seconds"], 1)}),
            {m: round(r["max_abs_difference"], 5) for m, r in s["mass_scaled"].items()},
            flush=True,
        )
    os.makedirs(os.path.dirname(a.json), exist_ok=True)
    with open(a.json, "w") as f:
        cmd = "PYTHONPATH=... .venv/bin/python bench/dem_mass_scaling_381.py " + " ".join(
            f"--{k.replace('_', '-')} {v}" for k, v in vars(a).items() if k != "out"
        )
        json.dump(
            {"benchmark": "dem_mass_scaling_381", "command": cmd, "cpus": os.cpu_count(), "scans": scans},
            f,
            indent=1,
            default=float,
        )


if __name__ == "__main__":
    main()
