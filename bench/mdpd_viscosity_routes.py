"""The MDPD liquid's shear viscosity by two routes at the same state and size (issue 33
item 4): the double Poiseuille flow of ``mdpd.poiseuille`` and the cosine-acceleration
(periodic perturbation) NEMD of ``mdpd.cosine_viscosity``, both in a 6 x 6 x 16 box
(N = 3456, rho = 6, the thesis' A = -40, B = 25, dt = 0.01).

Every run is a point of :func:`frame.batch.run_points` under ``--root``: a finished
run is read back, not run again; an interrupted one resumes. The double Poiseuille
points are the runs behind ``frame_mdpd.constants.ETA`` (g = 0.05 and g2 = 0.1 in one
run each, seeds 1 and 2); ``--routes cosine`` leaves them out and takes ETA as their
value. Writes ``bench/results/mdpd_viscosity_routes.json``.

    .venv/bin/python bench/mdpd_viscosity_routes.py --root runs/mdpd_viscosity [--routes cosine,poiseuille]

About 20 min per cosine point and 40 min per Poiseuille point on one idle core of the
2-core VM (40 000 production steps).
"""

from __future__ import annotations

import argparse
import json
import os

import numpy as np

from frame.batch import Point, run_points

HERE = os.path.dirname(os.path.abspath(__file__))
COSINE = [(0.05, 1), (0.1, 1), (0.1, 2)]
POISEUILLE_SEEDS = (1, 2)
STEPS = 40000


def points(root: str, routes) -> list:
    pts = []
    if "cosine" in routes:
        for g, seed in COSINE:
            params = {"g": g, "n_steps": STEPS, "seed": seed}
            pts.append(Point("mdpd.cosine_viscosity", params, os.path.join(root, f"cos_g{g}_s{seed}")))
    if "poiseuille" in routes:
        for seed in POISEUILLE_SEEDS:
            params = {"g2": 0.1, "n_steps": STEPS, "seed": seed}
            pts.append(Point("mdpd.poiseuille", params, os.path.join(root, f"poiseuille_s{seed}")))
    return pts


def weighted(values, errors):
    """Inverse-variance mean and its error."""
    w = 1.0 / np.asarray(errors, float) ** 2
    return float((w * np.asarray(values, float)).sum() / w.sum()), float(w.sum() ** -0.5)


def rows_of(outcomes) -> list:
    rows = []
    for o in outcomes:
        r = o.result
        if r is None:
            rows.append({"scene": o.point.scene, "params": o.point.params, "status": o.how, "error": str(o.error)})
            continue
        keys = ("viscosity", "viscosity_g2") if o.point.scene == "mdpd.poiseuille" else ("viscosity",)
        for k in keys:
            g = o.point.params["g2"] if k == "viscosity_g2" else o.point.params.get("g", 0.05)
            rows.append(
                {
                    "scene": o.point.scene,
                    "g": g,
                    "seed": o.point.params["seed"],
                    "viscosity": r[k].value,
                    "viscosity_error": r[k].error,
                    "max_shear_rate": r["max_shear_rate"].value if "max_shear_rate" in r else None,
                    "temperature": r["temperature"].value,
                    "status": o.how,
                }
            )
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--root", default=os.path.join(HERE, "runs", "mdpd_viscosity"))
    ap.add_argument("--routes", default="cosine,poiseuille")
    ap.add_argument("--jobs", type=int, default=1)
    args = ap.parse_args()
    routes = args.routes.split(",")
    rows = rows_of(run_points(points(args.root, routes), jobs=args.jobs))
    doc = {"box": [6.0, 6.0, 16.0], "n_particles": 3456, "production_steps": STEPS, "rows": rows}
    for scene in ("mdpd.cosine_viscosity", "mdpd.poiseuille"):
        ok = [r for r in rows if r["scene"] == scene and "viscosity" in r]
        if ok:
            doc[scene] = dict(
                zip(("mean", "error"), weighted([r["viscosity"] for r in ok], [r["viscosity_error"] for r in ok]))
            )
    if "poiseuille" not in routes:
        from frame_mdpd.constants import ETA

        doc["mdpd.poiseuille"] = {"mean": ETA.value, "error": ETA.error, "from": ETA.run}
    if "mdpd.cosine_viscosity" in doc:
        a, b = doc["mdpd.cosine_viscosity"], doc["mdpd.poiseuille"]
        d = a["mean"] - b["mean"]
        doc["cosine_minus_poiseuille"] = {"value": d, "error": float(np.hypot(a["error"], b["error"]))}
    path = os.path.join(HERE, "results", "mdpd_viscosity_routes.json")
    with open(path, "w") as fh:
        json.dump(doc, fh, indent=2)
    print(json.dumps({k: v for k, v in doc.items() if k != "rows"}, indent=2))


if __name__ == "__main__":
    main()
