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
from frame.plotting import pyplot, write_figure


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


def run_or_reuse(overrides, preset, out, progress, scene="mdpd.dynamic_contact_angle"):
    """The scalars ({name: {"value", "error"}}) of ``scene`` run into ``out``, through the
    core's many-run rule (:func:`frame.batch.run_point`): a complete run of the same
    set-up there is reused, an interrupted one resumed, else it runs fresh (so a long
    series survives being stopped). A failed run raises its error."""
    from frame.batch import Point, run_point

    got = run_point(Point(scene, dict(overrides), out, preset), progress)
    if got.failed:
        raise ValidationError(f"{out}: {got.error}")
    return {k: {"value": r.value, "error": r.error} for k, r in got.result.scalars().items()}


def theta_ca_series(
    velocities, A_sl, k_s, seeds=(1,), preset="default", overrides=None, out="runs/theta_ca", progress=False
):
    """θ_D at each wall speed U for one wall (A_sl, k_s), over ``seeds``: one run per
    (U, seed) in ``out/U=<U>/seed=<s>`` (finished runs are reused, interrupted ones
    resumed). Per U: Ca, the mean θ_D over the seeds [deg] and its error — the seed
    scatter's standard error, or the block errors combined, whichever is larger (one
    seed: its block error) — with the per-seed values, drifts and steadiness. Runs
    that stop with an error (tether bound, detached meniscus) are listed under
    ``failed`` with the message."""
    rows, failed = [], []
    for u in velocities:
        got = []
        for seed in seeds:
            ov = {**(overrides or {}), "A_sl": A_sl, "k_s": k_s, "U": u, "seed": seed}
            try:
                got.append(run_or_reuse(ov, preset, os.path.join(out, f"U={u:g}", f"seed={seed}"), progress))
            except (RuntimeError, ValidationError) as exc:
                failed.append({"U": u, "seed": seed, "failed": str(exc)})
        got = [g for g in got if "contact_angle_dynamic" in g]
        if not got:
            continue
        th = np.array([g["contact_angle_dynamic"]["value"] for g in got])
        be = np.array([g["contact_angle_dynamic"]["error"] for g in got])
        err = float(np.sqrt(np.sum(be**2)) / len(th))
        if len(th) > 1:
            err = max(err, float(th.std(ddof=1) / np.sqrt(len(th))))
        rows.append(
            {
                "U": u,
                "ca": float(got[0]["capillary_number"]["value"]),
                "theta": float(th.mean()),
                "theta_error": err,
                "theta_seeds": th.tolist(),
                "theta_block_errors": be.tolist(),
                "drift": [g["contact_angle_dynamic_drift"]["value"] for g in got],
                "drift_error": [g["contact_angle_dynamic_drift"]["error"] for g in got],
                "steady": [int(g["steady"]["value"]) for g in got],
                "seeds": len(th),
            }
        )
    return rows, failed


def theta_ca_sweep(
    velocities,
    A_sl=(-35.0, -40.0),
    k_s=None,
    theta0=None,
    preset="default",
    overrides=None,
    out="runs/theta_ca",
    progress=False,
    seeds=(1,),
):
    """Run mdpd.dynamic_contact_angle at each wall speed for each A_sl (k_s: one per
    A_sl, default 3 for partial and 12.5 for A_sl <= -40) over ``seeds``
    (:func:`theta_ca_series`) and fit Cox to the partial- and Eggers to the complete-
    wetting series. θ₀ per A_sl from ``theta0`` (a dict of the static angles [deg],
    e.g. mdpd.meniscus'): Cox is then fitted twice, with θ₀ free and with θ₀ fixed,
    and the free fit's θ₀ is compared with the static one (the check θ_D → θ₀ as
    Ca → 0). Writes ``theta_ca.json`` and ``theta_ca.png`` in ``out``."""
    from frame import scene as make_scene

    k_s = k_s or [12.5 if a <= -40 else 3.0 for a in A_sl]
    gap = make_scene("mdpd.dynamic_contact_angle", preset=preset, **(overrides or {})).params["gap"]
    series = {}
    for a, k in zip(A_sl, k_s):
        rows, failed = theta_ca_series(
            velocities,
            a,
            k,
            seeds=seeds,
            preset=preset,
            overrides=overrides,
            out=os.path.join(out, f"A_sl={a:g}"),
            progress=progress,
        )
        law = "eggers" if a <= -40 else "cox"
        s = {
            "A_sl": a,
            "k_s": k,
            "law": law,
            "seeds": list(seeds),
            "rows": rows,
            "ca": [r["ca"] for r in rows],
            "theta": [r["theta"] for r in rows],
            "theta_error": [r["theta_error"] for r in rows],
            "failed": failed,
            "half_gap": 0.5 * gap,
        }
        if law == "cox":
            s["ln_R_over_s_expected"] = float(np.log(0.5 * gap / 1.0))
        fits = fit_series(s, (theta0 or {}).get(a))
        series[a] = (s, fits)
    doc = {"series": [s for s, _ in series.values()]}
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "theta_ca.json"), "w") as f:
        json.dump(doc, f, indent=2, default=float)
    plot_theta_ca(series, os.path.join(out, "theta_ca.png"))
    return doc


def fit_series(s, theta0=None):
    """The fits of one wall's series ``s`` (a dict with law, ca, theta, theta_error; the
    results are added to it): ``free`` (Cox with θ₀ free, three points at least, or
    Eggers) and, for Cox with a static ``theta0`` [deg], ``fixed``."""
    ca, th, te = (np.asarray(s[k], float) for k in ("ca", "theta", "theta_error"))
    law = s["law"]
    fits = {}
    if len(ca) >= (2 if law == "eggers" else 3):
        fits["free"] = fit = fit_theta_ca(ca, th, te, law=law)
        s.update(params=fit.params, errors=fit.errors, derived=fit.derived, reduced_chi2=fit.reduced_chi2)
        if law == "cox":
            t, e = fit.derived["theta0"]
            s["theta0_fitted_deg"] = (float(np.degrees(t)), float(np.degrees(e)))
    if law == "cox" and theta0 is not None and len(ca) >= 2:
        fits["fixed"] = fixed = fit_theta_ca(ca, th, te, theta0=theta0, law="cox")
        s["theta0_static"] = theta0
        s["fixed_theta0"] = {
            "params": fixed.params,
            "errors": fixed.errors,
            "derived": fixed.derived,
            "reduced_chi2": fixed.reduced_chi2,
        }
    return fits


def plot_theta_ca(series, path):
    """θ_D(Ca) with its fits: Cox with θ₀ free (solid) and fixed at the static angle
    (dashed, the static θ₀ drawn at Ca = 0), Eggers for complete wetting."""
    plt = pyplot()

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for k, (a, (s, fits)) in enumerate(series.items()):
        ca = np.asarray(s["ca"])
        ax.errorbar(
            ca,
            s["theta"],
            s["theta_error"],
            fmt="o",
            color=f"C{k}",
            capsize=3,
            label=f"A_sl = {a:g} (MDPD, {len(s['seeds'])} seed{'s' if len(s['seeds']) > 1 else ''})",
        )
        if not len(ca):
            continue
        cc = np.linspace(0.0 if s["law"] == "cox" else 0.2 * ca.min(), 1.1 * ca.max(), 100)
        cc = cc[cc > 0] if s["law"] == "eggers" else cc
        for kind, style in (("free", "-"), ("fixed", "--")):
            fit = fits.get(kind)
            if fit is None:
                continue
            y = np.asarray(fit.predict(cc), float)
            if s["law"] == "eggers":
                lab = "Eggers: 1.85 R/lambda = {:.2g}".format(fit.derived["k"][0])
            else:
                lab = "Cox{}: 9 ln(R/s) = {:.1f} ± {:.1f}".format(
                    "" if kind == "free" else f" (theta_0 = {s['theta0_static']:.1f} fixed)",
                    fit.params["slope"],
                    fit.errors["slope"],
                )
            ax.plot(cc, np.degrees(np.cbrt(np.clip(y, 0, None))), style, color=f"C{k}", label=lab)
        if s.get("theta0_static") is not None:
            ax.plot([0.0], [s["theta0_static"]], "s", mfc="none", color=f"C{k}", ms=8, label="static theta_0")
    ax.set_xlabel("Ca = eta U / sigma")
    ax.set_ylabel("theta_D [deg]")
    ax.set_xlim(left=-0.01)
    ax.legend(fontsize=7)
    write_figure(fig, path)
