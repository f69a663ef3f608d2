"""Why m = 8.6e-11 drifts away from the inertia-free curve late at eta = 0 (the 381-particle
body of bench/dem_mass_scaling_381.py): the numerics ruled out, the tangential viscosity
tried. Reads finished ``dem.sintering_mass_scan`` folders (one mass each) and writes the
deviation (m - inertia-free) of each at the comparison times, absolute and relative to the
inertia-free densification.

The runs (742-particle 60 % packing, seed 1, the cube cut of 381 particles, m = 8.6e-11,
t_end = 2e-5, 20 samples), e.g.

    B="--set n_particles=742 --set shape=cube --set shape_size=0.8 --set seed=1 \\
       --set relative_density=0.6 --set masses=8.6e-11 --set t_end=2e-5 --set n_samples=20"
    frame run dem.sintering_mass_scan $B --set eta=0 --out ms381_base
    frame run dem.sintering_mass_scan $B --set eta=0 --set max_disp=2.5e-4 --out ms381_md   # inertia-free step / 2
    frame run dem.sintering_mass_scan $B --set eta=0 --set dt_safety=0.25 --out ms381_dt    # mass-scaled dt / 2
    frame run dem.sintering_mass_scan $B --set eta=0.1 --out ms381_eta01                    # tangential viscosity

Run:  .venv/bin/python bench/dem_mass_scaling_381_checks.py LABEL=DIR ... [--json OUT]
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def curves(folder: str) -> dict:
    import frame
    from frame_dem.sintering_scenes import _mass_scan_curves

    data = frame.RunData.load(folder)
    with open(f"{folder}/run.json") as fh:
        p = json.load(fh)["parameters"]
    ts, ref, runs = _mass_scan_curves(p, data)
    (m, rho), *_ = runs.items()
    dev = rho - ref
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(ref > 1.0, dev / (ref - 1.0), np.nan)
    return {
        "eta": p["eta"],
        "mass": m,
        "dt": data.meta["mass_runs"][f"{m:g}"]["dt"],
        "inertia_free_max_disp": p["max_disp"],
        "times": ts.tolist(),
        "rho_ratio_inertia_free": ref.tolist(),
        "deviation": dev.tolist(),
        "deviation_relative": [None if not np.isfinite(x) else float(x) for x in rel],
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", help="LABEL=FOLDER")
    ap.add_argument("--json", default="bench/results/dem_mass_scaling_381_checks.json")
    a = ap.parse_args()
    doc = {"benchmark": __doc__.splitlines()[0], "runs": {}}
    for item in a.runs:
        label, folder = item.split("=", 1)
        doc["runs"][label] = curves(folder)
        c = doc["runs"][label]
        print(label, "eta", c["eta"], "dt", c["dt"], "deviation at the end", round(c["deviation"][-1], 5))
    with open(a.json, "w") as fh:
        json.dump(doc, fh, indent=1)


if __name__ == "__main__":
    main()
