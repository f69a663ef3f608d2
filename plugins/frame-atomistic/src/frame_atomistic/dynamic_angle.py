"""Scene ``atomistic.dynamic_contact_angle`` (spec/atomistic.md section 7, thesis
5.4): the advancing angle of the driven slug of ``atomistic.contact_line`` over a
sweep of capillary numbers, the generalized Eggers fit (5.18), and the
lubrication equation (5.20) with and without the structural disjoining pressure
(5.26) against the measured angles.

The sweep runs the ``ca_values`` in increasing order on one slug: relaxed once,
then at each Ca spun up from the previous Ca's steady state (``n_spinup``) and
sampled (``n_steps``), so that each Ca costs less than a fresh start. Per Ca the
contact-line analysis of ``atomistic.contact_line`` gives the measured Ca = ηU/σ,
θ_A (block mean ± error, steadiness), Ca_M = ηU_M/σ of the first layer, the slip
fit (5.16), and the advancing meniscus' contour on all rows.

Fits over the sweep (frame.continuum, angles in radians inside): the generalized
Eggers law θ_D³ = 9 Ca ln(α Ca^β) (5.18) with errors and Ca_min = α^(−1/β), below
which it predicts θ_D³ < 0 (reported, not hidden); Eggers (4.27) with 1.85 R/λ.

Lubrication (per Ca, ``lubrication``): the measured contour (both walls folded,
x = ξ_CL − ξ into the liquid, h from the wall) is made single-valued across the
layers by frame.continuum.fit_layered_profile (straight lines per layer, Fermi
steps over the gaps between the measured layers) and inverted to h(x); Π_s(h)
from it by (5.26) (disjoining_pressure_from_profile with Ca, Ca_M, h_M, the slip
fit; zero beyond ``h_cut``); then solve_meniscus shoots (5.20) from (h_SP, m_SP),
m_SP the measured slope at h_SP, to the gap's centre, without and with Π_s, and
its apparent angle is compared with θ_A. Flagged and skipped per Ca: θ_A ≥ 90°
(no lubrication profile), a contour that cannot be inverted, a shot that fails.

A staged scene (:mod:`frame.rundata`): ``simulate`` keeps each Ca's probe (block
maps and series, ``slug_ca<Ca>``) and geometry (box, surface planes, g, target Ca:
``meta["sweep"]``) in ``rundata.h5``; the analysis (:func:`sweep_rows`, then
:func:`sweep_results`) reads only them, so ``frame analyse OUT --set h_cut=1.5``
(or ``lubrication``, ``h_sp``, ``h_m`` and the contact-line analysis' ``exclude``,
``dz_theta``, ``flow_cell``, ``theta_max``) analyses a stored sweep again;
``dynamic_contact_angle.json`` and each Ca's ``maps_ca<Ca>.npz`` are written with
the plot.
"""

from __future__ import annotations

import os
import sys

import numpy as np

import frame
from frame import Param, Result, ValidationError
from frame.plotting import pyplot, save_figure

from .contact_line import AtomisticContactLine, save_maps, slug_analysis, warn_flags

M = 1e-9  # nm → m


def meniscus_contour(points, surface_z, xi_cl):
    """(x, h) [nm] of an advancing-meniscus contour (ξ_i, z_i): both walls folded,
    h = distance from the nearer surface plane, x = ξ_CL − ξ_i (into the liquid);
    finite points only, sorted by h."""
    xi, z = points
    lo, hi = surface_z
    ok = np.isfinite(xi)
    h = np.minimum(z[ok] - lo, hi - z[ok])
    x = xi_cl - xi[ok]
    o = np.argsort(h)
    return x[o], h[o]


def smooth_contour(x, h, layer_bounds, b, gap_width):
    """A single-valued smoothed contour h(x) [nm] of a layered meniscus (the thesis'
    treatment, 5.26): below the last layer boundary, straight lines per layer joined
    by Fermi steps of ``gap_width`` over the gaps between layers
    (frame.continuum.fit_layered_profile); above it, the symmetric arc through the
    points there (the bulk meniscus keeps its curvature), blended in by one more
    Fermi step. Returns (x, h) on 800 heights up to b/2, or raises ValueError where
    x(h) is not increasing."""
    from scipy.special import expit

    from frame.continuum import fit_layered_profile
    from frame.continuum.meniscus import fit_symmetric_meniscus

    x, h = np.asarray(x, float), np.asarray(h, float)
    gaps = [g for g in layer_bounds[1:] if h.min() < g < h.max()]
    top = gaps[-1] if gaps else h.min()
    up = h > top
    h_grid = np.linspace(max(float(h.min()), 0.05), 0.5 * b - 0.02, 800)
    if gaps and (h < top).sum() >= 2:
        lp = (
            fit_layered_profile(x[h < top], h[h < top], gaps[:-1], gap_width)
            if len(gaps) > 1
            else fit_layered_profile(x[h < top], h[h < top], [], gap_width)
        )
        lower = lp.x_of_h(h_grid)
    else:
        lower = None
    if up.sum() >= 3:
        # the arc x(w) = x_apex + (1 − √(1 − κ²w²))/κ, w = h − b/2 (centre on the mid-plane)
        x_apex, kappa = fit_symmetric_meniscus(x[up], h[up], 0.5 * b)
        w = h_grid - 0.5 * b
        if abs(kappa) < 1e-12:
            arc = x_apex + 0.5 * kappa * w * w
        else:
            arc = x_apex + (1.0 - np.sqrt(np.maximum(1.0 - (kappa * w) ** 2, 0.0))) / kappa
    else:
        arc = None
    if lower is None and arc is None:
        raise ValueError("too few contour points")
    if lower is None:
        xs = arc
    elif arc is None:
        xs = lower
    else:
        xs = lower + (arc - lower) * expit((h_grid - top) / gap_width)
    if np.any(np.diff(xs) <= 0):
        raise ValueError(
            f"the smoothed contour x(h) is not increasing near h = {h_grid[np.argmax(np.diff(xs) <= 0)]:.3g}"
            f" nm: cannot invert to h(x)"
        )
    return xs, h_grid


def lubrication_angles(
    x, h, layer_bounds, b, ca, ca_m, h_m, slip, sigma, h_sp, h_cut, gap_widths=(0.05, 0.1, 0.2), rtols=(1e-5, 1e-9)
):
    """θ_app [deg] of (5.20) shot from the measured contour's (h_SP, m_SP) without
    and with the Π_s (5.26) extracted from it; lengths in nm, ``slip`` a callable
    L_s(x) [nm] of the distance x from the contact line into the liquid (or a
    number), σ [N/m]. The Fermi gaps get the first of ``gap_widths`` [nm] that makes
    the contour invertible; the shooting runs at the first of ``rtols`` that lands on
    the centre (1e-5: within 1e-3° of 1e-10 on a static arc and 20× faster; measured
    contours may need 1e-9, about a minute a shot). Returns a dict (theta_no_pi, theta_pi, m_sp, pi: (h, Π_s
    [MPa]), profile: (x, h) smoothed, shots, gap_width) or raises ValueError."""
    from frame.continuum import disjoining_pressure_from_profile, solve_meniscus

    err = None
    for w in gap_widths:
        try:
            xs, hs = smooth_contour(x, h, layer_bounds, b, w)
            break
        except ValueError as e:
            err = e
    else:
        raise ValueError(f"{err} (Fermi gaps up to {gap_widths[-1]} nm)")
    slip_x = slip if callable(slip) else (lambda v, c=float(slip): c)
    dpr = disjoining_pressure_from_profile(
        xs * M, hs * M, ca, sigma, ca_m, h_m * M, slip=lambda v: slip_x(v / M) * M, h_cut=h_cut * M
    )
    x_sp = float(np.interp(h_sp, hs, xs))
    dxdh = np.gradient(xs, hs)
    m_sp = 1.0 / float(np.interp(h_sp, hs, dxdh))
    if not np.isfinite(m_sp) or m_sp <= 0:
        raise ValueError(f"the measured contour has no positive slope at h_SP = {h_sp} nm")
    slip_sp = lambda v: slip_x(v / M + x_sp) * M
    out = {"m_sp": m_sp, "pi": (hs, dpr.pi_s * 1e-6), "profile": (xs, hs), "shots": {}, "gap_width": w}
    for tag, pi in (("no_pi", None), ("pi", dpr.pi_of_h)):
        for k, rtol in enumerate(rtols):
            try:
                r = solve_meniscus(
                    ca,
                    b * M,
                    h_sp * M,
                    m_sp,
                    ca_m=ca_m,
                    h_m=h_m * M,
                    slip=slip_sp,
                    pi_s=pi,
                    sigma=sigma if pi is not None else None,
                    rtol=rtol,
                    n_points=400,
                )
                break
            except ValueError:
                if k == len(rtols) - 1:
                    raise
        out[f"theta_{tag}"] = float(np.degrees(r.theta_app))
        out["shots"][tag] = (r.x / M + x_sp, r.h / M)
    return out


class AtomisticDynamicContactAngle(AtomisticContactLine):
    """θ_D(Ca) of the driven slug (see the module docstring)."""

    name = "atomistic.dynamic_contact_angle"
    description = (
        "the advancing angle of a driven propane slug on gold over a Ca sweep: generalized Eggers "
        "(5.18), lubrication (5.20) with and without the structural disjoining pressure (5.26)"
    )
    tradeoff_metrics = ("eggers_generalized_beta", "eggers_generalized_ln_alpha")
    #: read by the analysis alone (``frame analyse OUT --set h_cut=1.5``): the contact-line
    #: analysis' four and the lubrication comparison's
    analysis_parameters = (*AtomisticContactLine.analysis_parameters, "lubrication", "h_sp", "h_m", "h_cut")
    #: the contact-line smoke slug at three strong drives (frozen gold, ~3 500 particles, 4 800 steps),
    #: without the lubrication shots (minutes each where the contour needs rtol 1e-9; they have their own test)
    smoke_slow = True  # ~2 minutes: its own test_dynamic_contact_angle_tiny checks the re-analysis
    smoke_overrides = {
        "lubrication": False,
        "width": 3.5,
        "wall_length": 9.0,
        "slug_length": 5.0,
        "n_relax": 300,
        "n_spinup": 500,
        "n_steps": 1000,
        "blocks": 4,
        "ca_values": "0.5,1.0,1.5",
        "frame_every": 1000,
    }
    parameters = [p for p in AtomisticContactLine.parameters if p.name not in ("ca", "stress_every")] + [
        Param(
            "ca_values",
            "0.1,0.2,0.4",
            "",
            "target capillary numbers, comma separated (the thesis: 0.023, 0.047, 0.070, 0.093, 0.186)",
            kind=str,
        ),
        Param(
            "stress_every",
            0,
            "",
            "P_xz sampling interval [steps] (0: none; the sweep does not need it)",
            low=0,
            kind=int,
        ),
        Param("lubrication", True, "", "compare each θ_A with the lubrication equation (5.20)", kind=bool),
        Param(
            "h_sp",
            0.0,
            "nm",
            "start height of the shooting (0: half the half-gap; thesis 2.2 nm at b = 20.4 nm)",
            low=0,
        ),
        Param("h_m", 0.43, "nm", "monolayer thickness in (5.20) (thesis, by particle count)", low=0),
        Param("h_cut", 2.0, "nm", "Π_s set to zero beyond this height (thesis 2 nm)", low=0, low_inclusive=False),
    ]
    presets = {
        # three Ca on a 10 nm wall: about 9 minutes on OpenMM here; Ca from 0.2 up, since the 5 nm slug's
        # centre-of-mass velocity scatters by ~3.6 m/s over 12 ps (Ca = 0.1 is U = 4.7 m/s)
        "default": {
            "ca_values": "0.2,0.4,0.8",
            "wall_length": 10.0,
            "slug_length": 5.0,
            "n_relax": 1000,
            "n_spinup": 4000,
            "n_steps": 6000,
            "blocks": 4,
        },
        "paper": {
            **{k: v for k, v in AtomisticContactLine.presets["paper"].items() if k != "ca"},
            "ca_values": "0.023,0.047,0.070,0.093,0.186",
            "stress_every": 0,
            "h_sp": 2.2,
        },
    }

    @classmethod
    def check(cls, params):
        super().check(params)
        cas = cls.ca_list(params)
        if len(cas) < 3:
            raise ValidationError(f"{cls.name}: ca_values needs at least 3 values for the (5.18) fit, got {cas}")
        if min(cas) <= 0:
            raise ValidationError(f"{cls.name}: capillary numbers must be > 0, got {cas}")

    @staticmethod
    def ca_list(params):
        try:
            return sorted(float(v) for v in str(params["ca_values"]).split(",") if v.strip())
        except ValueError:
            raise ValidationError(f"ca_values: comma-separated numbers, got {params['ca_values']!r}") from None

    def simulate(self, out, progress) -> frame.RunData:
        """Relax the slug once, then at each Ca (increasing) spin it up from the previous
        steady state and sample it; keep each Ca's probe (``slug_ca<Ca>``) and geometry
        (``meta["sweep"]``, in the order of the sweep)."""
        p = self.params
        system, perf_relax = self.relax(progress, "dynamic contact angle")
        data = frame.RunData(performance={"relax": perf_relax}, meta={"sweep": []})
        for ca in self.ca_list(p):
            g = self.acceleration(ca)
            traj = {}
            if out:
                path = os.path.join(out, f"trajectory_ca{ca:g}.h5")
                traj = {"trajectory": path, "trajectory_every": p["frame_every"], "parameters": {**p, "ca": ca}}
                data.files[f"trajectory_ca{ca:g}"] = path
            probe, system, pf = self.run_at(g, traj, progress, f"Ca = {ca:g}", with_stress=False, system=system)
            data.performance[f"ca{ca:g}"] = pf
            data.add_observable(probe, f"slug_ca{ca:g}")
            data.meta["sweep"].append(self.slug_geometry(system, g))
        return data

    @classmethod
    def analyse(cls, params, data) -> dict:
        """:func:`sweep_analysis` of the stored probes (the contact-line analysis at each Ca,
        the fits and the lubrication comparison); each flag on stderr."""
        res, _, _ = sweep_analysis(params, data, cls.name, warn=True)
        for fl in res["flags"].value:
            print(f"{cls.name}: warning: {fl}", file=sys.stderr)
        return dict(res)

    @classmethod
    def plot(cls, params, data, results, out):
        """dynamic_contact_angle.png (θ_D(Ca) with the fits and (5.20), the contours with
        the shots, Π_s(h)), dynamic_contact_angle.json (:func:`write_table`) and each Ca's
        maps_ca<Ca>.npz (:func:`save_maps`)."""
        _, rows, sweep = sweep_analysis(params, data, cls.name)
        files = {"table": write_table(os.path.join(out, "dynamic_contact_angle.json"), sweep)}
        for r, geo in zip(rows, data.meta["sweep"]):
            probe = data.observable(f"slug_ca{r['target']:g}")
            save_maps(os.path.join(out, f"maps_ca{r['target']:g}.npz"), probe, geo["box"], r["lay"])
        files["plot"] = plot_sweep(params, results, sweep, out)
        return files


def sweep_analysis(params, data, name, warn=False):
    """(results, rows, sweep) of the stored sweep: :func:`sweep_rows`, then
    :func:`sweep_results`. Pure: the parameters and the run data alone. The last answer
    is kept on ``data`` (an attribute, not saved) for the same parameters, so that the
    plot does not repeat the lubrication shots (minutes at the default size); ``warn``
    always prints each Ca's flags."""
    import json

    key = json.dumps(params, sort_keys=True, default=str)
    memo = getattr(data, "_sweep_analysis", None)
    if memo is not None and memo[0] == key:
        if warn:
            for r in memo[1][1]:
                warn_flags(name, r["flags"])
        return memo[1]
    rows = sweep_rows(params, data, name, warn=warn)
    res, sweep = sweep_results(params, rows)
    data._sweep_analysis = (key, (res, rows, sweep))
    return res, rows, sweep


def sweep_rows(params, data, name, warn=False):
    """One row per Ca of the stored sweep (:func:`slug_analysis` of its probe, no
    stress): the target and measured Ca, θ_A (error, steadiness), θ_R, Ca_M, the
    slip fit (L_s(0) [nm], m_L), U [m/s], the flags, the layer analysis (``lay``)
    and the surface planes (``surf``) [nm]. ``warn``: each Ca's flags on stderr."""
    rows = []
    for geo in data.meta["sweep"]:
        ca = geo["target_ca"]
        r, detail = slug_analysis(params, data.observable(f"slug_ca{ca:g}"), geo, stress=False, name=name)
        if warn:
            warn_flags(name, r["flags"].value)
        row = {
            "target": ca,
            "ca": r["capillary_number"].value,
            "ca_err": r["capillary_number"].error,
            "theta": r["contact_angle_advancing"].value,
            "theta_err": r["contact_angle_advancing"].error,
            "theta_steady": r["contact_angle_advancing_steadiness"].value,
            "theta_r": r["contact_angle_receding"].value,
            "ca_m": r["capillary_number_monolayer"].value,
            "ls0": r["slip_length_contact_line"].value,
            "m_l": r["slip_slope"].value,
            "U": r["wall_speed"].value,
            "flags": list(r["flags"].value),
            "lay": dict(detail["lay"]),
            "surf": detail["maps"]["surf"],
        }
        rows.append(row)
    return rows


def sweep_fits(rows):
    """The generalized Eggers (5.18) and Eggers (4.27) fits of θ_A(Ca) over the rows with
    a finite Ca > 0 and a finite positive angle error (angles in radians inside):
    ({"generalized", "eggers"}: the fits that succeeded, flags)."""
    from frame.continuum import fit_eggers, fit_generalized_eggers

    ca = np.array([r["ca"] for r in rows])
    th = np.array([r["theta"] for r in rows])
    te = np.array([r["theta_err"] if r["theta_err"] is not None else np.nan for r in rows])
    ok = np.isfinite(ca) & np.isfinite(th) & (ca > 0) & np.isfinite(te) & (te > 0)
    flags, fits = [], {}
    if ok.sum() >= 3:
        for name, fn in (("generalized", fit_generalized_eggers), ("eggers", fit_eggers)):
            try:
                fits[name] = fn(ca[ok], np.radians(th[ok]), np.radians(te[ok]))
            except (ValueError, RuntimeError, np.linalg.LinAlgError) as e:
                flags.append(f"{name} fit failed: {e}")
    else:
        flags.append(f"{int(ok.sum())} usable angles: no (5.18) fit")
    return fits, flags


def sweep_lubrication(params, rows, h_sp):
    """Per Ca, (5.20) shot from the measured contour (:func:`lubrication_angles`) where
    ``lubrication`` is on and θ_A < 90°, else NaN angles; each entry with the contour
    (:func:`meniscus_contour`). Returns (entries, flags)."""
    p = params
    sig = p["sigma"] * 1e-3
    b = p["width"]
    lub, flags = [], []
    for r in rows:
        entry = {"theta_no_pi": np.nan, "theta_pi": np.nan}
        lay = r["lay"]
        if p["lubrication"] and np.isfinite(r["theta"]) and r["theta"] < 90:
            x, h = meniscus_contour(lay["profile"], r["surf"], lay["xi_cl"])
            keep = h >= lay["peaks"][0]  # no liquid between the wall and its first layer
            x, h = x[keep], h[keep]
            s = lay["slip"]
            slip = (lambda v, s=s: max(s.ls0 * 1e9 - s.m_l * v, 0.0)) if s is not None else 0.0
            try:
                entry = lubrication_angles(
                    x, h, lay["bounds"], b, r["ca"], r["ca_m"], p["h_m"], slip, sig, h_sp, p["h_cut"]
                )
            except (ValueError, RuntimeError) as e:
                flags.append(f"Ca = {r['target']:g}: no lubrication comparison: {e}")
        elif p["lubrication"]:
            flags.append(f"Ca = {r['target']:g}: θ_A = {r['theta']:.0f}°: no lubrication profile")
        entry["contour"] = meniscus_contour(lay["profile"], r["surf"], lay["xi_cl"])
        lub.append(entry)
    return lub, flags


def sweep_results(params, rows):
    """The sweep's results from its rows (:func:`sweep_rows`): the per-Ca arrays, the
    (5.18) and (4.27) fits (:func:`sweep_fits`), the lubrication angles
    (:func:`sweep_lubrication`, h_SP = ``h_sp`` or b/4 [nm]), each Ca's scalars and the
    flags. Returns (results, sweep: rows, fits, lub for the table and the plot). Pure."""
    h_sp = params["h_sp"] or 0.25 * params["width"]
    fits, fit_flags = sweep_fits(rows)
    lub, lub_flags = sweep_lubrication(params, rows, h_sp)
    flags = [f"Ca = {r['target']:g}: {f}" for r in rows for f in r["flags"]] + fit_flags + lub_flags
    ca = np.array([r["ca"] for r in rows])
    th = np.array([r["theta"] for r in rows])
    te = np.array([r["theta_err"] if r["theta_err"] is not None else np.nan for r in rows])
    res = {
        "capillary_numbers": Result(ca, np.array([r["ca_err"] or np.nan for r in rows]), "", "measured ηU/σ"),
        "capillary_numbers_target": Result(np.array([r["target"] for r in rows]), None, ""),
        "contact_angle_advancing": Result(th, te, "deg", "θ_A at each Ca (block errors)"),
        "contact_angle_advancing_steadiness": Result(
            np.array([r["theta_steady"] for r in rows]), None, "deg", "second half − first half at each Ca"
        ),
        "contact_angle_receding": Result(np.array([r["theta_r"] for r in rows]), None, "deg"),
        "capillary_numbers_monolayer": Result(np.array([r["ca_m"] for r in rows]), None, "", "Ca_M (5.20)"),
        "slip_length_contact_line": Result(np.array([r["ls0"] for r in rows]), None, "nm", "L_s(0) of (5.16)"),
        "slip_slope": Result(np.array([r["m_l"] for r in rows]), None, "", "m_L of (5.16)"),
        **fit_results(fits),
        "lubrication_theta_no_pi": Result(
            np.array([q["theta_no_pi"] for q in lub]), None, "deg", "(5.20) without Π_s, from the measured (h_SP, m_SP)"
        ),
        "lubrication_theta_pi": Result(
            np.array([q["theta_pi"] for q in lub]), None, "deg", "(5.20) with Π_s (5.26) from the measured contour"
        ),
        "lubrication_h_sp": Result(h_sp, None, "nm"),
        "flags": Result(flags, None, ""),
    }
    for r, q in zip(rows, lub):
        tag = f"ca{r['target']:g}"
        res[f"capillary_number_{tag}"] = Result(r["ca"], r["ca_err"], "", f"measured at target {r['target']:g}")
        res[f"contact_angle_advancing_{tag}"] = Result(r["theta"], r["theta_err"], "deg")
        res[f"lubrication_theta_no_pi_{tag}"] = Result(q["theta_no_pi"], None, "deg")
        res[f"lubrication_theta_pi_{tag}"] = Result(q["theta_pi"], None, "deg")
    return res, {"rows": rows, "fits": fits, "lub": lub}


def fit_results(fits):
    """The (5.18) parameters ln α, β with errors, Ca_min = α^(−1/β) and χ²/dof, and the
    (4.27) k = 1.85 R/λ with χ²/dof (NaN where a fit is missing)."""
    g = fits.get("generalized")
    e = fits.get("eggers")
    has_min = g is not None and "ca_min" in g.derived
    return {
        "eggers_generalized_ln_alpha": Result(
            g.params["ln_alpha"] if g else np.nan, g.errors["ln_alpha"] if g else None, "", "(5.18)"
        ),
        "eggers_generalized_beta": Result(
            g.params["beta"] if g else np.nan, g.errors["beta"] if g else None, "", "(5.18)"
        ),
        "eggers_generalized_ca_min": Result(
            g.derived["ca_min"][0] if has_min else np.nan,
            g.derived["ca_min"][1] if has_min else None,
            "",
            "below it (5.18) gives θ_D³ < 0",
        ),
        "eggers_generalized_reduced_chi2": Result(g.reduced_chi2 if g else np.nan, None, ""),
        "eggers_k": Result(
            e.derived["k"][0] if e else np.nan, e.derived["k"][1] if e else None, "", "1.85 R/λ of (4.27)"
        ),
        "eggers_reduced_chi2": Result(e.reduced_chi2 if e else np.nan, None, ""),
    }


def write_table(path, sweep):
    """dynamic_contact_angle.json: one row per Ca (measured Ca, θ_A, θ_R, Ca_M, the
    slip fit, the lubrication angles, flags) and the fits; returns ``path``."""
    import json

    keys = ("target", "ca", "ca_err", "theta", "theta_err", "theta_steady", "theta_r", "ca_m", "ls0", "m_l", "U")
    rows = [
        {
            **{k: r[k] for k in (*keys, "flags")},
            "lubrication_theta_no_pi": q["theta_no_pi"],
            "lubrication_theta_pi": q["theta_pi"],
            "m_sp": q.get("m_sp"),
        }
        for r, q in zip(sweep["rows"], sweep["lub"])
    ]
    fits = {
        n: {"params": f.params, "errors": f.errors, "derived": f.derived, "reduced_chi2": f.reduced_chi2}
        for n, f in sweep["fits"].items()
    }
    with open(path, "w") as fh:
        json.dump(
            {"rows": rows, "fits": fits, "units": {"theta": "deg", "U": "m/s", "ls0": "nm"}},
            fh,
            indent=2,
            default=lambda v: None if v is None or (isinstance(v, float) and not np.isfinite(v)) else float(v),
        )
    return path


def plot_sweep(params, results, sweep, out):
    """dynamic_contact_angle.png: θ_A(Ca) with the (5.18) and (4.27) fits and the (5.20)
    angles; the measured contours with the shots; Π_s(h) (5.26)."""
    plt = pyplot()

    ca = results["capillary_numbers"].value
    th = results["contact_angle_advancing"].value
    te = results["contact_angle_advancing"].error
    fig, ax = plt.subplots(1, 3, figsize=(16, 4.4))
    ax[0].errorbar(ca, th, te, fmt="o", capsize=3, color="k", label=f"θ_A ({params['surface']} gold)")
    cc = np.linspace(0.3 * np.nanmin(ca), 1.2 * np.nanmax(ca), 200)
    for k, (name, lab) in enumerate((("generalized", "(5.18) generalized Eggers"), ("eggers", "(4.27) Eggers"))):
        f = sweep["fits"].get(name)
        if f is not None:
            y = np.asarray(f.predict(cc), float)
            ax[0].plot(cc, np.degrees(np.cbrt(np.clip(y, 0, None))), "-", color=f"C{k}", label=lab)
    ax[0].plot(ca, results["lubrication_theta_no_pi"].value, "s", mfc="none", color="C2", label="(5.20) without Π_s")
    ax[0].plot(ca, results["lubrication_theta_pi"].value, "D", mfc="none", color="C3", label="(5.20) with Π_s")
    ax[0].set_xlabel("Ca = ηU/σ")
    ax[0].set_ylabel("θ_D [deg]")
    ax[0].legend(fontsize=7)
    for k, (r, q) in enumerate(zip(sweep["rows"], sweep["lub"])):
        x, h = q["contour"]
        ax[1].plot(x, h, ".", ms=3, color=f"C{k}", label=f"Ca = {r['ca']:.3f}")
        for tag, ls in (("no_pi", "--"), ("pi", "-")):
            if "shots" in q and tag in q["shots"]:
                xs, hs = q["shots"][tag]
                ax[1].plot(xs, hs, ls, color=f"C{k}", lw=1)
        if "pi" in q:
            ax[2].plot(q["pi"][0], q["pi"][1], color=f"C{k}", label=f"Ca = {r['ca']:.3f}")
    ax[1].set_xlabel("x = ξ_CL − ξ [nm] (into the liquid)")
    ax[1].set_ylabel("h [nm]")
    ax[1].set_title("contours (dots), (5.20) without (--) and with (—) Π_s", fontsize=9)
    ax[1].legend(fontsize=7)
    ax[2].set_xlabel("h [nm]")
    ax[2].set_ylabel("Π_s [MPa] (5.26)")
    ax[2].axhline(0, color="0.6", lw=0.6)
    ax[2].legend(fontsize=7)
    return save_figure(fig, out, "dynamic_contact_angle.png")
