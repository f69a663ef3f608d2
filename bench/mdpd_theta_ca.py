"""θ_D(Ca) of the MDPD wall model over seeds, with the static angle of the same
set-up: the measurement behind the frame-mdpd README's dynamic-contact-angle table
(issue 15; spec/mdpd.md section 6). Not a test.

For each wall (A_sl, k_s): mdpd.meniscus (U = 0, the same geometry, ``n_steps``
sampled) over the seeds gives the static θ₀ (mean ± standard error over seeds);
then ``frame_mdpd.dynamics.theta_ca_sweep`` runs mdpd.dynamic_contact_angle at each
U and seed, and fits Cox (θ₀ free, and fixed at the static θ₀) or Eggers. Finished
runs are reused and interrupted ones resumed, so the script can be stopped and
started again. One thread per run (run two walls side by side on two cores).

Usage
-----
    .venv/bin/python bench/mdpd_theta_ca.py --A_sl -35 --k_s 3 --U 0.0125,0.025,0.05,0.1,0.2 --seeds 1,2,3
    .venv/bin/python bench/mdpd_theta_ca.py --A_sl -40 --k_s 12.5 --U 0.025,0.05,0.1,0.2,0.4 --seeds 1,2 --no-static
    .venv/bin/python bench/mdpd_theta_ca.py --combine     # both walls on one plot: runs/theta_ca/theta_ca.png
    .venv/bin/python bench/mdpd_theta_ca.py --preset paper --set L_y=4 --A_sl -37.5 --n_steps 50000 \
        --U 0.0125,0.025,0.05,0.1 --seeds 1,2,3      # b = 20 (the thesis' slit); JSON with its geometry
"""

from __future__ import annotations

import argparse
import json
import os

import numpy as np

from frame_mdpd.dynamics import fit_series, plot_theta_ca, run_or_reuse, theta_ca_sweep


def _value(text):
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def geometry(preset, overrides) -> dict:
    """The set-up every run of the series shares (recorded in the JSON)."""
    from frame import scene

    p = scene("mdpd.dynamic_contact_angle", preset=preset, **overrides).params
    return {k: p[k] for k in ("gap", "L_y", "liquid", "vacuum", "piston", "wall", "n_relax", "n_steps", "discard")}


def static_angle(A_sl, k_s, seeds, n_steps, out, threads, preset="default", overrides=None):
    """θ₀ [deg] of mdpd.meniscus over seeds: (mean, standard error, per-seed values)."""
    vals = [
        run_or_reuse(
            {**(overrides or {}), "A_sl": A_sl, "k_s": k_s, "n_steps": n_steps, "seed": seed, "threads": threads},
            preset,
            os.path.join(out, "static", f"seed={seed}"),
            False,
            scene="mdpd.meniscus",
        )["contact_angle"]["value"]
        for seed in seeds
    ]
    v = np.asarray(vals, float)
    return float(v.mean()), float(v.std(ddof=1) / np.sqrt(len(v))) if len(v) > 1 else float("nan"), v.tolist()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--A_sl", type=float, default=-35.0)
    ap.add_argument("--k_s", type=float, default=3.0)
    ap.add_argument("--U", default="0.0125,0.025,0.05,0.1,0.2")
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--n_steps", type=int, default=12000)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--no-static", action="store_true", help="skip the static runs (complete wetting: theta_0 = 0)")
    ap.add_argument("--out", default="runs/theta_ca")
    ap.add_argument("--preset", default="default", help="preset of both scenes (paper: b = 20)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override of both scenes")
    ap.add_argument(
        "--json",
        default=None,
        help="series JSON with its geometry (default bench/results/mdpd_theta_ca_A<A>_gap<b>_Ly<L_y>.json)",
    )
    ap.add_argument(
        "--combine",
        action="store_true",
        help="only draw every wall_*/theta_ca.json of --out on one plot (fits recomputed)",
    )
    a = ap.parse_args()
    if a.combine:
        import glob

        series = {}
        for path in sorted(glob.glob(os.path.join(a.out, "wall_*", "theta_ca.json"))):
            s = json.load(open(path))["series"][0]
            series[s["A_sl"]] = (s, fit_series(s, s.get("theta0_static")))
        plot_theta_ca(series, os.path.join(a.out, "theta_ca.png"))
        with open(os.path.join(a.out, "theta_ca.json"), "w") as f:
            json.dump({"series": [s for s, _ in series.values()]}, f, indent=2, default=float)
        print("wrote", os.path.join(a.out, "theta_ca.png"))
        return
    seeds = [int(s) for s in a.seeds.split(",")]
    us = [float(u) for u in a.U.split(",")]
    overrides = {k: _value(v) for k, v in (item.split("=", 1) for item in a.set)}
    geo = geometry(a.preset, {**overrides, "n_steps": a.n_steps})
    out = os.path.join(a.out, f"wall_{a.A_sl:g}")  # runs in out/static/seed=S and out/A_sl=A/U=U/seed=S
    theta0 = None
    static = None
    if not a.no_static:
        static = static_angle(a.A_sl, a.k_s, seeds, a.n_steps, out, a.threads, a.preset, overrides)
        theta0 = {a.A_sl: static[0]}
        print(
            f"A_sl = {a.A_sl:g}: static theta_0 = {static[0]:.1f} ± {static[1]:.1f} deg "
            f"(seeds {', '.join(f'{x:.1f}' for x in static[2])})",
            flush=True,
        )
    doc = theta_ca_sweep(
        us,
        A_sl=(a.A_sl,),
        k_s=[a.k_s],
        theta0=theta0,
        seeds=seeds,
        preset=a.preset,
        overrides={**overrides, "n_steps": a.n_steps, "threads": a.threads},
        out=out,
    )
    s = doc["series"][0]
    s["theta0_static_seeds"] = static
    s.update(geometry=geo, preset=a.preset, overrides=overrides, A_sl=a.A_sl, k_s=a.k_s, seeds=seeds)
    with open(os.path.join(out, "theta_ca.json"), "w") as f:
        json.dump(doc, f, indent=2, default=float)
    path = a.json or f"bench/results/mdpd_theta_ca_A{a.A_sl:g}_gap{geo['gap']:g}_Ly{geo['L_y']:g}.json"
    with open(path, "w") as f:
        json.dump(doc, f, indent=2, default=float)
    for r in s["rows"]:
        print(
            f"U = {r['U']:g}  Ca = {r['ca']:.4f}  theta_D = {r['theta']:.1f} ± {r['theta_error']:.1f}  "
            f"(seeds {', '.join(f'{x:.1f}' for x in r['theta_seeds'])}; steady {r['steady']})"
        )
    for f in s["failed"]:
        print(f"U = {f['U']:g} seed {f['seed']}: failed: {f['failed']}")
    if s["law"] == "cox" and "derived" in s:
        ln, e = s["derived"]["ln_r_over_s"]
        print(
            f"Cox, theta_0 free: 9 ln(R/s) = {9 * ln:.2f} ± {9 * e:.2f} (ln(R/s) = {ln:.2f} ± {e:.2f} against "
            f"{s['ln_R_over_s_expected']:.2f}), theta_0 = {s['theta0_fitted_deg'][0]:.1f} ± "
            f"{s['theta0_fitted_deg'][1]:.1f}, chi2/dof = {s['reduced_chi2']:.2f}"
        )
    if "fixed_theta0" in s:
        fx = s["fixed_theta0"]
        ln, e = fx["derived"]["ln_r_over_s"]
        print(
            f"Cox, theta_0 = {s['theta0_static']:.1f} fixed: 9 ln(R/s) = {9 * ln:.2f} ± {9 * e:.2f}, "
            f"chi2/dof = {fx['reduced_chi2']:.2f}"
        )
    if s["law"] == "eggers" and "derived" in s:
        k, e = s["derived"]["k"]
        print(f"Eggers: 1.85 R/lambda = {k:.3g} ± {e:.2g}, chi2/dof = {s['reduced_chi2']:.2f}")


if __name__ == "__main__":
    main()
