"""The memory model (frame.memory, issue 30) against measured peak RSS.

For each scene family (lj, mdpd, dem, atomistic) runs of growing size, each in a fresh
process (frame.testing.peak_rss_increase: resident bytes after import and construction,
ru_maxrss after the run, written into a temporary folder with its plots): the measured
increase, the estimate (Scene.estimated_memory) and their ratio, and per family the
measured bytes per particle between the two largest runs (the slope the per-particle
and per-neighbour constants must exceed). Short runs: memory does not grow with steps.
Not a test (tests/test_memory_guard.py runs the smallest case of each family); writes
bench/results/memory.json.

Usage
-----
    .venv/bin/python bench/bench_memory.py            # all families (~5 min on 2 cores)
    .venv/bin/python bench/bench_memory.py lj mdpd    # some
"""

from __future__ import annotations

import json
import os
import sys

from frame.memory import human
from frame.testing import peak_rss_increase

SHORT_MD = {"n_equil": 20, "n_steps": 40, "sample_every": 5}
SHORT_MDPD = {"n_warm": 5, "n_equil": 5, "n_steps": 20, "sample_every": 5}
SHORT_DEM = {"n_shake": 20, "ds": 0.005, "n_contact": 50, "n_contact_max": 100, "n_bond": 20}
SHORT_SINTER = {"n_contact": 200, "n_contact_max": 400, "n_bond": 50, "n_steps": 10, "etas": "0.1", "sample_every": 2}
SHORT_ATOM = {"n_equil": 10, "n_transient": 0, "n_steps": 40, "sample_every": 10, "stress_every": 20}

CASES = {
    "lj": [("lj.fluid", {**SHORT_MD, "n_cells": n}) for n in (3, 12, 20, 28)],
    "mdpd": [("mdpd.bulk", {**SHORT_MDPD, "scan": "", "L": L}) for L in (4.0, 10.0, 16.0, 22.0)]
    + [("mdpd.slab", {**SHORT_MDPD, "n_steps": 200, "L_xy": 30.0, "L_z": 24.0, "bins": 60})],
    "dem": [("dem.packing", {**SHORT_DEM, "n_particles": n}) for n in (300, 5000, 20000, 50000)]
    + [("dem.sintering", {**SHORT_SINTER, "n_particles": n}) for n in (5000, 20000)],
    "atomistic": [("atomistic.propane.viscosity", {**SHORT_ATOM, "n_molecules": n}) for n in (150, 1000, 3000, 10000)],
}


def measure(family: str) -> list:
    rows = []
    for name, kw in CASES[family]:
        r = peak_rss_increase(name, kw)
        est = r["estimate"]
        row = {
            "scene": name,
            "overrides": kw,
            "particles": est["particles"],
            "increase": r["increase"],
            "estimate": est["peak_bytes"],
            "ratio": est["peak_bytes"] / max(r["increase"], 1),
        }
        rows.append(row)
        print(
            f"{name:30s} N={row['particles']:>8}  measured +{human(row['increase']):>9}  "
            f"estimate {human(row['estimate']):>9}  ratio {row['ratio']:.2f}",
            flush=True,
        )
    same = [r for r in rows if r["scene"] == rows[0]["scene"]]
    a, b = same[-2], same[-1]
    slope = (b["increase"] - a["increase"]) / max(b["particles"] - a["particles"], 1)
    print(f"{family}: measured {slope:.0f} B per particle between N = {a['particles']} and {b['particles']}")
    return rows


def main(families):
    import platform

    import frame

    out = {f: measure(f) for f in families}
    out["machine"] = {"platform": platform.platform(), "cpus": os.cpu_count(), "versions": frame.versions()}
    path = os.path.join(os.path.dirname(__file__), "results", "memory.json")
    old = {}
    if os.path.exists(path):
        with open(path) as fh:
            old = json.load(fh)
    with open(path, "w") as fh:
        json.dump({**old, **out}, fh, indent=2)
    print(f"wrote {path}")


if __name__ == "__main__":
    main(sys.argv[1:] or list(CASES))
