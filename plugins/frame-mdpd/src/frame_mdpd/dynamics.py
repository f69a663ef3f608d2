"""θ_D(Ca) of the MDPD wall model against the hydrodynamic laws (thesis 4.3,
spec/mdpd.md section 6), using ``frame.continuum``'s fits:

- Cox (4.24–4.26), partial wetting: θ_D³ − θ₀³ = 9 Ca ln(R/s); the slope 9 ln(R/s)
  with its error, and ln(R/s) against R = half the gap, s ≈ r_c;
- Eggers (4.27), complete wetting: θ_D³ = 9 Ca ln(1.85 R/(λ Ca^(1/3))); 1.85 R/λ.

Angles in degrees at this boundary (radians inside ``frame.continuum``).

:func:`theta_ca_sweep` runs ``mdpd.dynamic_contact_angle`` over wall speeds for
one or more A_sl with ``frame.sweep`` and fits; :func:`plot_theta_ca` draws the
data and both fits on one plot.

Example (synthetic Cox data, θ₀ = 50°, ln(R/s) = 1.5):

>>> import numpy as np
>>> ca = np.array([0.05, 0.1, 0.2]); th = np.degrees(np.cbrt(np.radians(50.0) ** 3 + 13.5 * ca))
>>> f = fit_theta_ca(ca, th, np.full(3, 1.0), theta0=50.0, law="cox")
>>> round(f.derived["ln_r_over_s"][0], 6)
1.5
"""
from __future__ import annotations

import json
import os

import numpy as np

from frame import ValidationError


def fit_theta_ca(ca, theta_deg, err_deg=None, theta0=None, law="cox"):
    """Fit θ_D(Ca) [deg] with ``law`` = ``cox`` (θ₀ [deg] fixed when given, else
    fitted) or ``eggers``. Returns ``frame.continuum``'s FitResult."""
    from frame.continuum import fit_cox, fit_eggers
    ca = np.asarray(ca, float)
    th = np.radians(np.asarray(theta_deg, float))
    err = None if err_deg is None else np.radians(np.asarray(err_deg, float))
    if law == "cox":
        return fit_cox(ca, th, err, theta0=None if theta0 is None else np.radians(theta0))
    if law == "eggers":
        return fit_eggers(ca, th, err)
    raise ValidationError(f"fit_theta_ca: law must be 'cox' or 'eggers', got {law!r}")


def theta_ca_sweep(velocities, A_sl=(-35.0, -40.0), k_s=None, theta0=None, preset="default", overrides=None,
                   out="runs/theta_ca", progress=False):
    """Run mdpd.dynamic_contact_angle at each wall speed for each A_sl (k_s: one per
    A_sl, default 3 for partial and 12.5 for A_sl <= -40) and fit Cox to the partial-
    and Eggers to the complete-wetting series (θ₀ per A_sl from ``theta0``, a dict,
    else fitted). Writes ``theta_ca.json`` and ``theta_ca.png`` in ``out``."""
    from frame.sweep import run_sweep
    from frame import scene as make_scene
    k_s = k_s or [12.5 if a <= -40 else 3.0 for a in A_sl]
    series = {}
    for a, k in zip(A_sl, k_s):
        doc = run_sweep(["mdpd.dynamic_contact_angle"], "U", list(velocities), metrics=["contact_angle_dynamic"],
                        preset=preset, overrides={**(overrides or {}), "A_sl": a, "k_s": k},
                        out=os.path.join(out, f"A_sl={a:g}"), progress=progress)
        rows = [r for r in doc["rows"] if "contact_angle_dynamic" in r]
        p = make_scene("mdpd.dynamic_contact_angle", preset=preset, **(overrides or {})).params
        gap = p["gap"]
        ca = np.array([r["capillary_number"] for r in rows])
        th = np.array([r["contact_angle_dynamic"] for r in rows])
        te = np.array([r["contact_angle_dynamic_error"] for r in rows])
        law = "eggers" if a <= -40 else "cox"
        t0 = (theta0 or {}).get(a)
        fit = fit_theta_ca(ca, th, te, theta0=t0, law=law)
        s = {"A_sl": a, "k_s": k, "law": law, "ca": ca.tolist(), "theta": th.tolist(), "theta_error": te.tolist(),
             "steady": [r.get("steady") for r in rows], "failed": [r for r in doc["rows"] if "failed" in r],
             "params": fit.params, "errors": fit.errors, "derived": fit.derived, "reduced_chi2": fit.reduced_chi2,
             "half_gap": 0.5 * gap}
        if law == "cox":
            s["ln_R_over_s_expected"] = float(np.log(0.5 * gap / 1.0))
        series[a] = (s, fit)
    doc = {"series": [s for s, _ in series.values()]}
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "theta_ca.json"), "w") as f:
        json.dump(doc, f, indent=2, default=float)
    plot_theta_ca(series, os.path.join(out, "theta_ca.png"))
    return doc


def plot_theta_ca(series, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for k, (a, (s, fit)) in enumerate(series.items()):
        ca = np.asarray(s["ca"])
        ax.errorbar(ca, s["theta"], s["theta_error"], fmt="o", color=f"C{k}", capsize=3,
                    label=f"A_sl = {a:g} (MDPD)")
        if len(ca):
            cc = np.linspace(0.0 if s["law"] == "cox" else 0.2 * ca.min(), 1.1 * ca.max(), 100)
            cc = cc[cc > 0] if s["law"] == "eggers" else cc
            y = np.asarray(fit.predict(cc), float)
            ax.plot(cc, np.degrees(np.cbrt(np.clip(y, 0, None))), "-", color=f"C{k}",
                    label=("Cox: slope 9 ln(R/s) = {:.1f} ± {:.1f}".format(fit.params["slope"], fit.errors["slope"])
                           if s["law"] == "cox" else
                           "Eggers: 1.85 R/lambda = {:.2g}".format(fit.derived["k"][0])))
    ax.set_xlabel("Ca = eta U / sigma")
    ax.set_ylabel("theta_D [deg]")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
