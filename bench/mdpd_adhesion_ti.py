"""Thermodynamic route to Young's γ_sv − γ_sl of the MDPD wall model (issue 33 item 1):
the A_sl-derivative of the interfacial free energies, measured on mdpd.young runs.

The solid–liquid attraction enters the energy linearly, U = ... + A_sl Σ_sl φ(r_ij) with
φ(r) = (r_c/2)(1 − r/r_c)² (the conservative pair energy per unit A, Warren's and
LAMMPS' A-term), so at fixed T, V and N (the Kirkwood coupling relation, exact)

    ∂γ_sl/∂A_sl = ⟨Σ_{sl pairs at the lower wall} φ⟩ / area,   likewise γ_sv at the upper wall,

    d(γ_sv − γ_sl)/dA_sl = (⟨Σ_upper φ⟩ − ⟨Σ_lower φ⟩) / area,

a free-energy derivative that contains the solid's response (no surface-stress term:
no strain is involved). d cos θ₀/dA_sl = that / γ_lv. Integrated between two A_sl
(trapezoid), it gives Δcos θ₀ without the pressure tensor; compare it with Young's
mechanical route and with the meniscus between the same A_sl.

Frames: the run's trajectory.h5 (H5MD, species S = solid); the A_sl, L_x, L_y from its
summary.json. Errors from the spread over frames (frames 1000 steps apart: independent).

Run:  .venv/bin/python bench/mdpd_adhesion_ti.py YOUNG_RUN [YOUNG_RUN ...] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import os

import h5py
import numpy as np
from scipy.spatial import cKDTree


def pair_sums(pos, solid, box, rc=1.0):
    """(Σ φ over sl pairs with the solid particle in the lower half, the same in the upper)."""
    big = np.array([box[0], box[1], 10.0 * box[2]])  # periodic in x, y only
    liq_t = cKDTree(np.mod(pos[~solid], big), boxsize=big)
    sol = pos[solid]
    sol_t = cKDTree(np.mod(sol, big), boxsize=big)
    m = sol_t.sparse_distance_matrix(liq_t, rc, output_type="coo_matrix")
    phi = 0.5 * rc * (1.0 - m.data / rc) ** 2
    lower = sol[m.row, 2] < 0.5 * box[2]
    return float(phi[lower].sum()), float(phi[~lower].sum())


def analyse(folder):
    summ = json.load(open(os.path.join(folder, "summary.json")))
    p = summ["parameters"]
    with h5py.File(os.path.join(folder, "trajectory.h5"), "r") as f:
        g = f["particles/all"]
        names = json.loads(g.attrs["type_names"])
        solid = np.asarray(g["species"]) == names.index("S")
        pos = g["position/value"]
        box = np.asarray(g["box/edges/value"][0])
        sums = np.array([pair_sums(np.asarray(pos[k]), solid, box) for k in range(1, pos.shape[0])])
    area = box[0] * box[1]
    d = (sums[:, 1] - sums[:, 0]) / area
    return {
        "folder": os.path.basename(os.path.normpath(folder)),
        "A_sl": p["A_sl"],
        "k_s": p["k_s"],
        "frames": int(len(d)),
        "d_gamma_sv_minus_sl_dA": [float(d.mean()), float(d.std(ddof=1) / np.sqrt(len(d)))],
        "young_cos": [summ["results"]["cos_contact_angle"]["value"], summ["results"]["cos_contact_angle"]["error"]],
        "gamma_lv": summ["results"]["gamma_lv"]["value"],
    }


def integrate(rows, gamma_lv):
    """Δcos θ₀ between successive A_sl (trapezoid over the wall's mean derivatives)."""
    by = {}
    for r in rows:
        by.setdefault((r["k_s"], r["A_sl"]), []).append(r["d_gamma_sv_minus_sl_dA"])
    pts = sorted(by)
    out = []
    for (k0, a0), (k1, a1) in zip(pts, pts[1:]):
        if k0 != k1:
            continue
        m0 = np.mean([v for v, _ in by[(k0, a0)]])
        e0 = np.sqrt(np.sum([e**2 for _, e in by[(k0, a0)]])) / len(by[(k0, a0)])
        m1 = np.mean([v for v, _ in by[(k1, a1)]])
        e1 = np.sqrt(np.sum([e**2 for _, e in by[(k1, a1)]])) / len(by[(k1, a1)])
        dc = 0.5 * (m0 + m1) * (a1 - a0) / gamma_lv
        dce = 0.5 * abs(a1 - a0) * np.hypot(e0, e1) / gamma_lv
        out.append({"k_s": k0, "from_A_sl": a0, "to_A_sl": a1, "delta_cos": [float(dc), float(dce)]})
    return out


def anchored(rows, steps):
    """The TI curve cos θ₀(A_sl) = C + Σ Δcos (from the least attractive A_sl of each k_s)
    with C fitted by weighted least squares to Young's mechanical cos θ₀ of the same
    runs: the anchor, χ²/dof and each run's residual (Young − TI). A curve that fits
    within the errors says that Young's tensions change with A_sl as the free energy does."""
    out = []
    for k in sorted({r["k_s"] for r in rows}):
        st = sorted((d for d in steps if d["k_s"] == k), key=lambda d: -d["to_A_sl"])
        if not st:
            continue
        top = st[0]["to_A_sl"]
        curve = {top: 0.0}
        for d in st:
            curve[d["from_A_sl"]] = curve[d["to_A_sl"]] - d["delta_cos"][0]
        rs = [r for r in rows if r["k_s"] == k and r["A_sl"] in curve]
        v = np.array([r["young_cos"][0] - curve[r["A_sl"]] for r in rs])
        w = 1.0 / np.array([r["young_cos"][1] for r in rs]) ** 2
        c = float((v * w).sum() / w.sum())
        chi2 = float((((v - c) ** 2) * w).sum())
        out.append(
            {
                "k_s": k,
                "anchor_cos_at_A_sl": top,
                "anchor": [c, float(1.0 / np.sqrt(w.sum()))],
                "chi2_per_dof": chi2 / max(len(rs) - 1, 1),
                "curve": {str(a): c + dc for a, dc in sorted(curve.items())},
                "residuals_young_minus_ti": {r["folder"]: float(r["young_cos"][0] - c - curve[r["A_sl"]]) for r in rs},
            }
        )
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+")
    ap.add_argument("--gamma-lv", type=float, default=7.56, help="γ_lv [k_BT/r_c²] (default: the slab's SIGMA)")
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    rows = [analyse(f) for f in a.folders]
    steps = integrate(rows, a.gamma_lv)
    doc = {
        "benchmark": "MDPD adhesion by the A_sl coupling derivative (issue 33 item 1)",
        "gamma_lv": a.gamma_lv,
        "rows": rows,
        "delta_cos": steps,
        "anchored_to_young": anchored(rows, steps),
    }
    text = json.dumps(doc, indent=1)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
