"""The static contact angle of the MDPD wall model by three routes, from finished run
folders (issue 33 item 1): Young's tensions (mdpd.young, 4.17), the circle fit to the
meniscus (mdpd.meniscus, Fig. 4.4) and the Laplace route of the same meniscus run (the
liquid's pressure in the column: R_L = γ_lv/(p_coex − p_l), cos θ = b/(2 R_L)).

Each folder is read as it is (its summary.json; nothing is re-run); a re-analysis
(``frame analyse RUN --set discard=25000``) is given as RUN/analyses/discard=25000. Rows are
grouped by wall (A_sl, k_s); per group the seeds are combined (weighted means in cos θ),
and the differences between the routes are given in cos θ with their errors.

Run:  .venv/bin/python bench/mdpd_static_routes.py RUN_DIR [RUN_DIR ...] [--out bench/results/mdpd_static_routes.json]
"""

from __future__ import annotations

import argparse
import json
import os

import numpy as np


def load(folder):
    """(scene, parameters, results) of one finished run folder."""
    summ = json.load(open(os.path.join(folder, "summary.json")))
    if summ.get("status") != "complete":
        raise SystemExit(f"{folder}: status {summ.get('status')!r}, not complete")
    return summ["scene"], summ["parameters"], summ["results"]


def cos_of(res, key):
    """(cos θ, its error) of an angle result [deg]."""
    th = res[key]
    c = float(np.cos(np.radians(th["value"])))
    e = float(np.sin(np.radians(th["value"])) * np.radians(th["error"] or 0.0))
    return c, e


def row(folder):
    scene, p, r = load(folder)
    parts = os.path.normpath(folder).split(os.sep)
    label = "/".join(parts[-3:]) if len(parts) >= 3 and parts[-2] == "analyses" else parts[-1]
    out = {"folder": label, "scene": scene, "seed": p["seed"]}
    out["wall"] = {"A_sl": p["A_sl"], "k_s": p["k_s"]}
    out["steps"] = {k: p[k] for k in ("n_equil", "n_relax", "n_steps")}
    if scene == "mdpd.young":
        out["geometry"] = {k: p[k] for k in ("L_x", "L_y", "film", "gap")}
        out["young_cos"] = [r["cos_contact_angle"]["value"], r["cos_contact_angle"]["error"]]
        out["gamma_sv_minus_sl"] = [r["gamma_sv_minus_sl"]["value"], r["gamma_sv_minus_sl"]["error"]]
        out["gamma_lv"] = [r["gamma_lv"]["value"], r["gamma_lv"]["error"]]
        if "film_pressure" in r:
            out["film_pressure"] = [r["film_pressure"]["value"], r["film_pressure"]["error"]]
    else:
        out["geometry"] = {k: p[k] for k in ("gap", "L_y", "liquid", "vacuum")}
        out["discard"] = p.get("discard", 0)
        if "contact_angle_drift" in r:
            out["drift_deg"] = [r["contact_angle_drift"]["value"], r["contact_angle_drift"]["error"]]
        out["circle_cos"] = list(cos_of(r, "contact_angle"))
        out["circle_angle"] = [r["contact_angle"]["value"], r["contact_angle"]["error"]]
        out["circle_radius"] = [r["meniscus_radius"]["value"], r["meniscus_radius"]["error"]]
        if "laplace_radius" in r:
            R, Re = r["laplace_radius"]["value"], r["laplace_radius"]["error"]
            c = 0.5 * p["gap"] / R
            out["laplace_cos"] = [c, c * Re / R]
            out["laplace_radius"] = [R, Re]
            out["liquid_pressure"] = [r["liquid_pressure"]["value"], r["liquid_pressure"]["error"]]
    return out


def wmean(pairs):
    """Weighted mean, its error and the χ²/dof of the values about it, of (value, error)
    pairs (errors > 0). Where the seeds scatter more than their errors (χ²/dof > 1: a
    meniscus pinned in one seed) the error is scaled by √(χ²/dof)."""
    v = np.array([a for a, _ in pairs])
    w = 1.0 / np.maximum(np.array([e for _, e in pairs]), 1e-12) ** 2
    m = float((v * w).sum() / w.sum())
    chi2 = float((w * (v - m) ** 2).sum() / (len(v) - 1)) if len(v) > 1 else float("nan")
    err = float(1.0 / np.sqrt(w.sum())) * (np.sqrt(chi2) if chi2 > 1 else 1.0)
    return [m, err, chi2]


def combine(rows):
    """Per wall (A_sl, k_s): each route's weighted mean cos θ (the meniscus routes per
        gap) and each route's difference from Young's (from cos θ = 1 where Young's cos θ exceeds 1
    by more than 2 errors: complete wetting)."""
    groups = {}
    for r in rows:
        groups.setdefault((r["wall"]["A_sl"], r["wall"]["k_s"]), []).append(r)
    out = []
    for (a, k), rs in sorted(groups.items()):
        g = {"A_sl": a, "k_s": k, "runs": [r["folder"] for r in rs]}
        routes = {}
        for r in rs:
            for key in ("young_cos", "circle_cos", "laplace_cos"):
                if key in r:
                    name = key if key == "young_cos" else f"{key} (gap {r['geometry']['gap']:g})"
                    routes.setdefault(name, []).append(tuple(r[key]))
        for name, vals in sorted(routes.items()):
            m, e, chi2 = wmean(vals)
            g[name] = [m, e]
            g[f"{name} chi2/dof"] = chi2
        if "young_cos" in g:
            y = g["young_cos"]
            if y[0] - 1.0 > 2.0 * y[1]:
                # complete wetting (spreading coefficient > 0): a meniscus can show cos θ = 1 at
                # most, so the meniscus routes are compared with 1
                g["young_complete_wetting"] = True
                y = [1.0, 0.0]
            for name in sorted(routes):
                if name != "young_cos":
                    d, e = g[name][0] - y[0], float(np.hypot(g[name][1], y[1]))
                    g[f"{name} minus young"] = {"cos": [d, e], "sigmas": abs(d) / e if e > 0 else None}
        out.append(g)
    return out


def plot(doc, ti_path, path):
    """cos θ₀ against A_sl: Young's points, the TI curve (anchored to them), the meniscus'
    circle and Laplace routes per gap."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    if ti_path:
        ti = json.load(open(ti_path))
        for a in ti.get("anchored_to_young", []):
            xs = sorted(float(k) for k in a["curve"])
            ax.plot(
                xs,
                [a["curve"][str(x)] for x in xs],
                "-",
                color="0.5",
                lw=1.5,
                label=f"A_sl coupling derivative (TI), k_s = {a['k_s']:g}, anchored to Young",
            )
    styles = {
        "young_cos": ("o", "C0", "Young (4.17), films 10 r_c"),
        "circle_cos": ("s", "C1", "meniscus circle"),
        "laplace_cos": ("^", "C2", "meniscus Laplace"),
    }
    seen = set()
    for r in doc["rows"]:
        if r["wall"]["k_s"] != 3.0:
            continue
        for key, (m, c, lab) in styles.items():
            if key not in r:
                continue
            gap = r["geometry"].get("gap")
            label = lab if key == "young_cos" else f"{lab}, gap {gap:g}"
            filled = key == "young_cos" or gap > 10
            dx = {"young_cos": 0.0, "circle_cos": 0.12, "laplace_cos": 0.24}[key] * (1 if filled else -1)
            ax.errorbar(
                r["wall"]["A_sl"] + dx,
                r[key][0],
                r[key][1],
                fmt=m,
                color=c,
                mfc=c if filled else "none",
                capsize=2,
                label=None if label in seen else label,
            )
            seen.add(label)
    ax.axhline(1.0, color="k", lw=0.6, ls=":")
    ax.set_xlabel("A_sl [k_BT/r_c]")
    ax.set_ylabel("cos theta_0")
    ax.set_title(
        "MDPD static angle by three routes (k_s = 3; b = 20: L_y = 4, last 25 000 of 50 000 steps)", fontsize=8
    )
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=130)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+")
    ap.add_argument("--out", default=None)
    ap.add_argument("--plot", default=None, help="PNG of cos theta_0 against A_sl")
    ap.add_argument("--ti", default=None, help="mdpd_adhesion_ti.py JSON whose anchored curve to draw")
    a = ap.parse_args(argv)
    rows = [row(f) for f in a.folders]
    doc = {
        "benchmark": "MDPD static contact angle: Young, circle fit, Laplace (issue 33 item 1)",
        "rows": rows,
        "walls": combine(rows),
    }
    text = json.dumps(doc, indent=1)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text + "\n")
    if a.plot:
        plot(doc, a.ti, a.plot)
    print(text)


if __name__ == "__main__":
    main()
