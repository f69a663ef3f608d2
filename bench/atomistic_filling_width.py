"""The capillary filling's width scan (issue: atomistic chapter toward the thesis'
set-up, item 1): collect finished ``atomistic.capillary_filling`` runs into one
table, the early speed c(b) against (5.6), θ_D for both surfaces, and the trend
toward the thesis' b = 20.4 nm.

The runs (EAM gold on the LAMMPS backend, 2 fs, the default's 8 y cells and
closed start; b = 4, 6, 8 nm with slits of 5, 7.5, 10 nm and 30 000, 55 000,
85 000 filling steps, so that the early-speed window, capped at 60 % of the
run, spans about 2 τ_Men at every width), e.g.

    frame run atomistic.capillary_filling --backend lammps --set gold=eam --set surface=dry \\
        --set seed=1 --set width=6 --set slit_length=7.5 --set n_steps=55000 --out runs/afw6_dry_s1

Run:  .venv/bin/python bench/atomistic_filling_width.py RUN_DIR ... [--out bench/results/atomistic_filling_width.json]
      [--plot docs/atomistic_filling_width.png]
Output: JSON, one row per run with ``width`` [nm], ``surface`` (dry|prewet),
``gold``, ``seed``, ``early_speed`` and ``early_speed_error`` [nm/ps], (5.6) at
θ_D = 0 and at the window's mean θ_D [nm/ps], the θ_D summary (first, mean and
its error [deg]: the mean over the whole rise), τ_Men [ps], Oh, the rise at the end [nm], the run's steps and
sizes; per width and surface the mean c and its standard error over seeds; and
a fit of c / c₅.₆(θ = 0) against 1/b with its extrapolation to b = 20.4 nm.
"""

import argparse
import json
import os

import numpy as np

THESIS_WIDTH = 20.4  # nm


def _value(res, key):
    r = res.get(key) or {}
    return r.get("value"), r.get("error")


def row(run_dir) -> dict | None:
    """One table row from a run folder, or None if the run is not complete."""
    with open(os.path.join(run_dir, "summary.json")) as fh:
        doc = json.load(fh)
    if doc.get("status") != "complete":
        return None
    with open(os.path.join(run_dir, "run.json")) as fh:
        p = json.load(fh)["parameters"]
    res = doc["results"]
    c, dc = _value(res, "early_speed")
    th_mean, dth = _value(res, "contact_angle_dynamic_mean")
    return {
        "run": os.path.basename(os.path.normpath(run_dir)),
        "width": p["width"],
        "surface": p["surface"],
        "gold": p["gold"],
        "seed": p["seed"],
        "slit_length": p["slit_length"],
        "n_steps": p["n_steps"],
        "dt_fs": p["dt"],
        "early_speed": c,
        "early_speed_error": dc,
        "early_speed_56_theta0": _value(res, "early_speed_56_theta0")[0],
        "early_speed_56_theta_mean": _value(res, "early_speed_56_theta_mean")[0],
        "theta_d_first": _value(res, "contact_angle_dynamic_first")[0],
        "theta_d_mean": th_mean,
        "theta_d_mean_error": dth,
        "tau_meniscus": _value(res, "tau_meniscus")[0],
        "ohnesorge": _value(res, "ohnesorge")[0],
        "rise_height_end": _value(res, "rise_height")[0],
        "slit_gain": _value(res, "slit_gain")[0],
        "n_gold": _value(res, "n_gold")[0],
        "n_sites": _value(res, "n_sites")[0],
        "liquid_temperature_end": _value(res, "liquid_temperature_end")[0],
    }


def groups(rows) -> list:
    """Mean c, its standard error over seeds (or the one run's error), and the mean
    ratio to (5.6) at θ_D = 0, per (width, surface, gold)."""
    out = []
    keys = sorted({(r["width"], r["surface"], r["gold"]) for r in rows})
    for w, s, g in keys:
        sel = [r for r in rows if (r["width"], r["surface"], r["gold"]) == (w, s, g) and r["early_speed"] is not None]
        if not sel:
            continue
        c = np.array([r["early_speed"] for r in sel])
        err = float(np.std(c, ddof=1) / np.sqrt(len(c))) if len(c) > 1 else float(sel[0]["early_speed_error"] or np.nan)
        c56 = sel[0]["early_speed_56_theta0"]
        th = np.array([r["theta_d_mean"] for r in sel if r["theta_d_mean"] is not None], float)
        out.append(
            {
                "width": w,
                "surface": s,
                "gold": g,
                "seeds": [r["seed"] for r in sel],
                "early_speed_mean": float(c.mean()),
                "early_speed_error": err,
                "early_speed_56_theta0": c56,
                "ratio_to_56_theta0": float(c.mean() / c56),
                "ratio_error": err / c56,
                "theta_d_mean_over_seeds": float(th.mean()) if len(th) else None,
            }
        )
    return out


def trend(groups_, surface, gold="eam") -> dict | None:
    """c / c₅.₆(θ = 0) = a + k / b fitted (weighted) over the widths, extrapolated to
    b = 20.4 nm with its error from the fit's covariance; None below 3 widths."""
    g = [x for x in groups_ if x["surface"] == surface and x["gold"] == gold and np.isfinite(x["ratio_error"])]
    if len({x["width"] for x in g}) < 3:
        return None
    b = np.array([x["width"] for x in g], float)
    y = np.array([x["ratio_to_56_theta0"] for x in g])
    e = np.array([max(x["ratio_error"], 1e-6) for x in g])
    A = np.column_stack([np.ones_like(b), 1.0 / b]) / e[:, None]
    coef, *_ = np.linalg.lstsq(A, y / e, rcond=None)
    cov = np.linalg.inv(A.T @ A)
    chi2 = float(np.sum(((A @ coef) - y / e) ** 2))
    dof = max(len(b) - 2, 1)
    if chi2 / dof > 1:
        cov = cov * chi2 / dof
    at = np.array([1.0, 1.0 / THESIS_WIDTH])
    return {
        "surface": surface,
        "gold": gold,
        "model": "c / c56(theta=0) = a + k / b",
        "a": float(coef[0]),
        "k_nm": float(coef[1]),
        "chi2_per_dof": chi2 / dof,
        "ratio_at_20_4_nm": float(at @ coef),
        "ratio_at_20_4_nm_error": float(np.sqrt(at @ cov @ at)),
        "widths": sorted(set(b.tolist())),
    }


def plot(rows, groups_, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    bb = np.linspace(3.0, 21.0, 200)
    # (5.6) at theta = 0 with the model inputs every run used: c = sqrt(2 sigma / (rho b))
    c0 = [g["early_speed_56_theta0"] * np.sqrt(g["width"]) for g in groups_]
    if c0:
        ax.plot(bb, np.mean(c0) / np.sqrt(bb), "k-", label="(5.6), θ_D = 0")
    for s, m in (("dry", "o"), ("prewet", "s")):
        for gold, fill in (("eam", "full"), ("frozen", "none")):
            sel = [r for r in rows if r["surface"] == s and r["gold"] == gold and r["early_speed"] is not None]
            if not sel:
                continue
            ax.errorbar(
                [r["width"] + (0.08 if s == "prewet" else -0.08) for r in sel],
                [r["early_speed"] for r in sel],
                yerr=[r["early_speed_error"] or 0 for r in sel],
                fmt=m,
                fillstyle=fill,
                capsize=2,
                label=f"{s}, {gold} gold (each seed)",
            )
            th = [r for r in sel if r["theta_d_mean"] is not None]
            ax2.errorbar(
                [r["width"] + (0.08 if s == "prewet" else -0.08) for r in th],
                [r["theta_d_mean"] for r in th],
                yerr=[r["theta_d_mean_error"] or 0 for r in th],
                fmt=m,
                fillstyle=fill,
                capsize=2,
                label=f"{s}, {gold}",
            )
    ax.axvline(THESIS_WIDTH, color="0.6", ls=":")
    ax.text(THESIS_WIDTH, ax.get_ylim()[1] * 0.95, " thesis b", color="0.4", va="top")
    ax.set_xlabel("slit width b [nm]")
    ax.set_ylabel("early speed c [nm/ps]")
    ax.set_title("early rise speed against (5.6)")
    ax.legend(fontsize=7)
    ax2.set_xlabel("slit width b [nm]")
    ax2.set_ylabel("mean θ_D over the rise [°]")
    ax2.set_title("dynamic angle (mean over the run)")
    ax2.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def markdown(rows) -> str:
    """The runs as the README's table."""
    out = [
        "| b [nm] | surface | gold | seed | propane sites | c [nm/ps] | (5.6) at θ = 0 | c / (5.6) | θ_D first [°] "
        "| mean θ_D [°] | x_S end [nm] | slit gain | T end [K] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        c, dc, c0 = r["early_speed"], r["early_speed_error"] or 0.0, r["early_speed_56_theta0"]
        out.append(
            f"| {r['width']:g} | {r['surface']} | {r['gold']} | {r['seed']} | {r['n_sites']} | "
            f"{c:.4f} ± {dc:.4f} | {c0:.3f} | {c / c0:.2f} | {r['theta_d_first']:.0f} | "
            f"{r['theta_d_mean']:.0f} ± {r['theta_d_mean_error'] or 0:.0f} | {r['rise_height_end']:.2f} | "
            f"{r['slit_gain']:.0f} | {r['liquid_temperature_end']:.0f} |"
        )
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--out", default="bench/results/atomistic_filling_width.json")
    ap.add_argument("--plot", default=None)
    ap.add_argument("--markdown", action="store_true", help="print the runs as a Markdown table")
    a = ap.parse_args()
    rows = [r for r in (row(d) for d in a.runs) if r is not None]
    rows.sort(key=lambda r: (r["gold"], r["width"], r["surface"], r["seed"]))
    g = groups(rows)
    doc = {
        "scene": "atomistic.capillary_filling",
        "backend": "lammps",
        "model_inputs": "sigma 15 mN/m, eta 0.32 mPa s, rho 602 kg/m^3 (frame_atomistic.constants)",
        "rows": rows,
        "groups": g,
        "trend": [t for t in (trend(g, "dry"), trend(g, "prewet")) if t is not None],
        "missing": [d for d in a.runs if row(d) is None],
    }
    with open(a.out, "w") as fh:
        json.dump(doc, fh, indent=1)
    for x in g:
        print(json.dumps(x))
    for t in doc["trend"]:
        print(json.dumps(t))
    if a.plot:
        plot(rows, g, a.plot)
    if a.markdown:
        print(markdown(rows))


if __name__ == "__main__":
    main()
