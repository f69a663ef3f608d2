"""Continuum models on the thesis' inputs (Table 5.2): rise curves, dynamic
contact angle fits, meniscus profiles with/without a structural disjoining
pressure, and the dynamic angle over gap widths.

    python examples/continuum_demo.py --out runs/continuum

Writes rise.png, theta3_vs_ca.png, meniscus_dry.png, meniscus_prewetted.png,
gap_scan.png and summary.json. Material values are illustrative propane-like
SI numbers (eta/sigma chosen so that U = 9.8 m/s gives Ca = 0.186 as in the
thesis); the theta_D(Ca) "data" and Pi_s(h) are SYNTHETIC placeholders until
the atomistic runs provide measured ones.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import warnings

import numpy as np

from frame import continuum as cm
from frame.continuum import plotting

NM = 1e-9
SIGMA = 7.0e-3  # [N/m]
ETA = SIGMA * 0.186 / 9.8  # [Pa s]  (Ca = 0.186 at U = 9.8 m/s)
RHO = 500.0  # [kg/m^3]
B = 20.4e-9  # [m] slit width (atomistic.md)
H_SP, H_M = 2.2 * NM, 0.43 * NM
TABLE_5_2 = [  # Ca, dry Ca_M, dry m_SP, pre-wetted Ca_M, pre-wetted m_SP
    (0.023, -0.195, 0.76, 0.023, 0.83),
    (0.047, -0.160, 0.79, 0.047, 0.90),
    (0.070, -0.172, 0.80, 0.070, 1.01),
    (0.093, -0.136, 0.96, 0.093, 1.17),
    (0.186, -0.073, 1.25, 0.186, 1.60),
]


def synthetic_pi_s(h):
    """Illustrative structural disjoining pressure [Pa]: decaying oscillation
    with the layer period, zero beyond 2 nm (Fermi cut-off)."""
    return 1e7 * np.cos(2 * np.pi * h / H_M) * np.exp(-h / (0.6 * NM)) * (1 - cm.fermi_step(h, 2 * NM, 0.1 * NM))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="runs/continuum")
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    summary = {"inputs": {"sigma": SIGMA, "eta": ETA, "rho": RHO, "b": B, "h_sp": H_SP, "h_m": H_M}}

    # 1. rise curves
    tau = cm.tau_meniscus(RHO, B, SIGMA) + cm.tau_viscous(RHO, B, ETA)
    t = np.linspace(0, 40 * tau, 400)
    ls0, m_l = 2.0 * NM, 0.25  # illustrative linear slip law (5.16)
    curves = {
        "Lucas-Washburn (4.37)": cm.lucas_washburn(t, SIGMA, B, ETA),
        "inertial model (4.35)": cm.inertial_imbibition(t, SIGMA, B, ETA, RHO).x,
        "x = c t (5.6)": np.minimum(cm.inertial_early(t, SIGMA, B, RHO), 1.2 * cm.lucas_washburn(t[-1], SIGMA, B, ETA)),
        "modified LW, linear slip (5.15)": cm.modified_lucas_washburn_linear(t, SIGMA, B, ETA, ls0, m_l),
    }
    plotting.plot_rise_curves(t, curves, path=os.path.join(args.out, "rise.png"))
    summary["imbibition"] = {
        "tau_men": cm.tau_meniscus(RHO, B, SIGMA),
        "tau_vis": cm.tau_viscous(RHO, B, ETA),
        "ohnesorge": cm.ohnesorge(ETA, B, RHO, SIGMA),
        "c": cm.inertial_speed(SIGMA, B, RHO),
        "slip_constant_I": cm.slip_constant_i(B, ls0, m_l),
        "ls0": ls0,
        "m_l": m_l,
        "x_final": {k: float(v[-1]) for k, v in curves.items()},
    }

    # 2. contact angle fits on synthetic theta_D(Ca) at the thesis' Ca values
    ca = np.array([r[0] for r in TABLE_5_2])
    rng = np.random.default_rng(0)
    err = math.radians(1.0)
    theta = np.cbrt(cm.generalized_eggers_theta_cubed(ca, 60.0, 0.3)) + rng.normal(0, err, ca.size)
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        fits = [
            cm.fit_cox(ca, theta, err),
            cm.fit_eggers(ca, theta, err),
            cm.fit_generalized_eggers(ca, theta, err),
            cm.fit_blake(ca, theta, theta0=0.0, theta_err=err, linear=True),
        ]
    plotting.plot_theta_cubed_vs_ca(ca, theta, fits, theta_err=err, path=os.path.join(args.out, "theta3_vs_ca.png"))
    summary["contact_angle_fits"] = [
        {
            "model": f.model,
            "params": f.params,
            "errors": f.errors,
            "reduced_chi2": f.reduced_chi2,
            "r_squared": f.r_squared,
            "ca_min": f.ca_min,
            "negative_region": f.negative_region,
            "derived": {k: list(v) for k, v in f.derived.items()},
        }
        for f in fits
    ]

    # 3. meniscus profiles, Table 5.2
    rows = []
    for case, col in (("dry", 1), ("prewetted", 3)):
        profiles = {}
        for row in TABLE_5_2:
            ca_w, ca_m, m_sp = row[0], row[col], row[col + 1]
            r0 = cm.solve_meniscus(ca_w, B, H_SP, m_sp, ca_m=ca_m, h_m=H_M)
            r1 = cm.solve_meniscus(ca_w, B, H_SP, m_sp, ca_m=ca_m, h_m=H_M, pi_s=synthetic_pi_s, sigma=SIGMA)
            # slope error +-0.1 (Table 5.2)
            lo = cm.solve_meniscus(ca_w, B, H_SP, m_sp - 0.1, ca_m=ca_m, h_m=H_M).theta_app
            hi = cm.solve_meniscus(ca_w, B, H_SP, m_sp + 0.1, ca_m=ca_m, h_m=H_M).theta_app
            rows.append(
                {
                    "case": case,
                    "ca": ca_w,
                    "ca_m": ca_m,
                    "m_sp": m_sp,
                    "theta_app_deg": math.degrees(r0.theta_app),
                    "theta_app_deg_range_mSP_pm0.1": [math.degrees(lo), math.degrees(hi)],
                    "theta_app_with_pi_s_deg": math.degrees(r1.theta_app),
                    "h_end_nm": r0.h_end / NM,
                    "h_end_with_pi_s_nm": r1.h_end / NM,
                }
            )
            if ca_w in (0.023, 0.186):
                profiles[f"Ca={ca_w}"] = r0
                profiles[f"Ca={ca_w}, Pi_s"] = r1
        plotting.plot_meniscus_profiles(profiles, path=os.path.join(args.out, f"meniscus_{case}.png"))
    summary["meniscus"] = rows

    # 4. dynamic angle over gap widths, microscopic start inside the Pi_s range
    ca_w, ca_m, m_sp = TABLE_5_2[-1][0], TABLE_5_2[-1][1], TABLE_5_2[-1][2]
    ref = cm.solve_meniscus(ca_w, B, H_SP, m_sp, ca_m=ca_m, h_m=H_M, pi_s=synthetic_pi_s, sigma=SIGMA)
    back = slice(0, ref.i_sp + 1)
    h_start = 1.2 * NM
    m_start = math.tan(float(np.interp(h_start, ref.h[back], ref.phi[back])))
    bs = np.logspace(math.log10(5e-9), -5, 13)
    scans = {
        "with Pi_s": cm.scan_gap_widths(
            bs, ca_w, h_start, m_start, ca_m=ca_m, h_m=H_M, pi_s=synthetic_pi_s, sigma=SIGMA
        ),
        "without Pi_s": cm.scan_gap_widths(bs, ca_w, h_start, m_start, ca_m=ca_m, h_m=H_M),
        "SP start (2.2 nm)": cm.scan_gap_widths(bs, ca_w, H_SP, m_sp, ca_m=ca_m, h_m=H_M),
    }
    plotting.plot_gap_scan(scans, path=os.path.join(args.out, "gap_scan.png"))
    summary["gap_scan"] = {
        k: {"b": s.b.tolist(), "theta_app_deg": np.degrees(s.theta_app).tolist(), "failures": s.failures}
        for k, s in scans.items()
    }
    summary["gap_scan"]["start"] = {"h_start": h_start, "m_start": m_start, "ca": ca_w, "ca_m": ca_m}

    with open(os.path.join(args.out, "summary.json"), "w") as fh:
        json.dump(summary, fh, indent=1, allow_nan=False)
    print(f"wrote {args.out}/summary.json and 5 PNGs")
    for r in rows:
        print(
            f"{r['case']:9s} Ca={r['ca']:.3f}  theta_app={r['theta_app_deg']:.1f} deg  "
            f"(with Pi_s {r['theta_app_with_pi_s_deg']:.1f})"
        )


if __name__ == "__main__":
    main()
