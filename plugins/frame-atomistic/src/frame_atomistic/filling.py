"""Scene ``atomistic.capillary_filling`` (spec/atomistic.md section 5, thesis 5.2):
propane at 150 K rising into a Au(100) slit from a reservoir, dry or pre-wetted
gold, against the inertial speed (5.6) and the slip-modified Lucas–Washburn law
(5.15). OpenMM units inside (nm, ps, kJ/mol, amu, K); the models in SI.

Geometry (builders.propane_gold_filling; x along the slit, y periodic, z across
the gap and periodic):

    | vacuum | reservoir (propane, full height H) | slit: walls at z = z_c ± b/2 | vacuum |
             x_R                                  x_0 (entrance)              x_1 (far end)

The two 4-layer walls' back layers lie one lattice constant a apart through the
periodic boundary in z (H = b + 2 walls + a/10): they form one plate and leave
the liquid no second channel behind them.

Start (the closed slit): the reservoir is held at x ≤ x_0 − ``shutter_gap`` by a
``plane_wall`` on its sites and Langevin-relaxed for ``n_relax`` steps (gold:
fixed, or its inner layers in the bath); the reservoir's (and the mobile
monolayer's) centre-of-mass momentum is then zeroed. At t = 0 the shutter is
removed and the liquid's thermostat with it: propane runs NVE. ``gold=frozen``
(the default here: the cheap model, see the slit scene's trade-off table) holds
every gold atom on its fcc site, no EAM and no heat bath (the whole system is
then NVE and its energy drift is reported); ``gold=eam`` runs the spec's walls
(2 fixed back layers, 2 Langevin layers).

Measured every ``sample_every`` steps: propane mass in the slit (x ≥ x_0 between
the walls), in the reservoir (x < x_0) and elsewhere; the reservoir's x-momentum
p_R = Σ_{x<x_0} m v_x; the slit's p_S; the total propane momentum; the mobile
propane's kinetic temperature; the total energy. Accumulated over ``block``
samples: the propane density map ρ(x, z). From each map: the rise height x_S (the
interface position on the slit's centre line |z − z_c| < b/4, from the entrance)
and θ_D (circle fit to the interface rows more than ``exclude`` [nm] from each
wall, the first adsorbed layer left out). The interface of each row is its
equimolar dividing surface by default — for a symmetric interface the spec's
50 %-density crossing, but summed over every bin, so that maps of a few samples
give usable interfaces — or, with ``interface=half_density``, the first 50 %
crossing itself; each row is read against its own (layered) liquid density in
the slit (interface_points). θ_D at each map comes from the interfaces of
``theta_window`` consecutive maps aligned on their centre-line positions (a
symmetric arc, fit_symmetric_meniscus): one map of the default's 2.3 nm deep slit
holds too few molecules for a curvature.

Analysis: the constant early speed c from a straight-line fit of x_S(t) on the
window [``c_window_start``, ``c_window_end``] (0: from τ_Men to 3 τ_Men, within
the run's first 60 %), compared with c = √(2σ cos θ_D/(ρ b)) (5.6) at θ_D = 0 and
at the mean θ_D of the window; the later rise (t > window end) against (5.15),
written t = t_0 + (α/2) x_S² + α X_0 x_S with α = 6η/(σ b cos θ_D) and X_0 = I −
L_s(0)/m_L (zero without slip): a least-squares fit gives α and X_0, compared with
α at θ_D = 0 and at the mean θ_D; τ_Men = √(ρb³/(8σ)), τ_vis = ρb²/(4η), the
Ohnesorge number Oh = η/√(ρσb) and the crossover time Oh⁻² √(ρb³/σ). σ, η, ρ are
parameters (defaults: this model measured by atomistic.propane.slab and
atomistic.propane.viscosity; see the plugin README).

A staged scene (:mod:`frame.rundata`): ``simulate`` keeps the probe (series and
density maps) and the slit's geometry in ``rundata.h5``; the analysis
(:func:`filling_analysis`) reads only them, so ``frame analyse OUT --set
exclude=0.5 --set theta_window=5`` (any of ``analysis_parameters``: the interface
reading, the θ_D window, the early-speed window, σ, η, ρ of the models) analyses a
stored run again.
"""

from __future__ import annotations

import os
import sys

import numpy as np

import frame
from frame import Param, Result, ValidationError, params
from frame.continuum.meniscus import (
    equimolar_positions,
    fit_symmetric_meniscus,
    interface_positions,
    symmetric_contact_angle,
)
from frame.plotting import pyplot, write_figure
from frame.terms import plane_wall_term

from .builders import FIRST_LAYER_NM, au_cell_nm, filling_counts, propane_gold_filling, to_system
from .constants import ETA, RHO, SIGMA
from .observables import AMU_NM3_TO_KG_M3
from .scenes import COMMON, KB, _GoldWallScene

NM_PER_PS = 1000.0  # 1 nm/ps in m/s


class FillingProbe(frame.MapObservable):
    """Per sample (see the module docstring): propane mass [amu] in the slit, the
    reservoir and elsewhere; x-momenta p_S, p_R and the total momentum of the mobile
    propane [amu nm/ps]; its kinetic temperature [K]; the total energy [kJ/mol];
    and, accumulated in blocks of ``block`` samples, the density map ρ(x, z)
    [kg/m³] on (nx, nz) bins."""

    name = "filling"

    def __init__(self, every, geometry: dict, box, bins, block):
        super().__init__(every)
        self.g = dict(geometry)
        self.L = np.asarray(box, float)
        self.bins, self.block = (int(bins[0]), int(bins[1])), int(block)
        self.requires = frozenset({"positions", "velocities", "energy"})
        self.blocks = frame.BlockMaps((self.bins[1], self.bins[0]), block)

    def setup(self, sim):
        s = sim.system
        self.idx = s.group("propane")
        held = s.group(sim.integrator.fixed) if sim.integrator.fixed else np.zeros(0, int)
        self.mobile = np.setdiff1d(self.idx, held)
        self.m_all = np.asarray(s.masses, float)
        self.blocks.scale = AMU_NM3_TO_KG_M3 / (self.L[0] / self.bins[0] * self.L[2] / self.bins[1] * self.L[1])

    def context(self):
        """The slit's geometry, the box and the map bins (what the analysis and
        :meth:`set_state` need besides the samples)."""
        return {
            **super().context(),
            "geometry": self.g,
            "box": [float(v) for v in self.L],
            "bins": list(self.bins),
            "block": self.block,
        }

    def restore_context(self, ctx):
        super().restore_context(ctx)
        self.g = dict(ctx["geometry"])
        self.L = np.asarray(ctx["box"], float)
        self.bins, self.block = (int(ctx["bins"][0]), int(ctx["bins"][1])), int(ctx["block"])
        self.requires = frozenset({"positions", "velocities", "energy"})
        self.blocks = frame.BlockMaps((self.bins[1], self.bins[0]), self.block)

    def sample(self, st):
        g = self.g
        pos = np.asarray(st.positions)
        vel = np.asarray(st.velocities)
        p, v, m = pos[self.idx], vel[self.idx], self.m_all[self.idx]
        x, z = p[:, 0], p[:, 2]
        slit = (x >= g["entrance_x"]) & (x <= g["far_end_x"]) & (z > g["surface_z"][0]) & (z < g["surface_z"][1])
        res = x < g["entrance_x"]
        u = np.minimum((x / self.L[0] * self.bins[0]).astype(np.int64), self.bins[0] - 1)
        w = np.minimum((np.mod(z, self.L[2]) / self.L[2] * self.bins[1]).astype(np.int64), self.bins[1] - 1)
        self.blocks.add(
            np.bincount(
                w * self.bins[0] + np.clip(u, 0, None), weights=m, minlength=self.bins[0] * self.bins[1]
            ).reshape(self.bins[1], self.bins[0]),
            st.step,
        )
        mv = m[:, None] * v
        mob = self.mobile
        ke_mob = 0.5 * float((self.m_all[mob, None] * vel[mob] ** 2).sum())
        ke_all = 0.5 * float((self.m_all[:, None] * vel**2).sum())
        ptot = (self.m_all[mob, None] * vel[mob]).sum(0)
        return {
            "m_slit": float(m[slit].sum()),
            "m_reservoir": float(m[res].sum()),
            "m_else": float(m[~slit & ~res].sum()),
            "p_slit": float(mv[slit, 0].sum()),
            "p_reservoir": float(mv[res, 0].sum()),
            "px": float(ptot[0]),
            "py": float(ptot[1]),
            "pz": float(ptot[2]),
            "temperature": 2.0 * ke_mob / (3 * len(mob) * KB),
            "total_energy": float(st.potential_energy) + ke_all,
        }


def interface_points(m, x_centres, z_centres, entrance_x, surface_z, rho_bulk, exclude, method="equimolar", x_end=None):
    """Interface of one density map ``m`` (nz × nx): (x_S − x_0 [nm], x_i, z_i) for
    the rows more than ``exclude`` from each wall, searched from 1 nm before the
    entrance x_0.

    Each row is read against its own liquid density: ``rho_bulk`` before the
    entrance, and inside the slit the row's mean density over the filled part
    (x_0 + 0.3 nm to 0.6 nm behind the centre-line interface; ``rho_bulk`` while
    that is shorter than two bins) — the liquid is layered across the slit, and a
    row between two layers would otherwise read its interface far behind the
    others. ``equimolar``: the Gibbs dividing surface up to ``x_end``
    (frame.continuum.equimolar_positions; the 50 % crossing of a symmetric
    interface, summed over every bin: robust to the maps' noise);
    ``half_density``: the first crossing of half the row's density. x_S is the
    mean over the centre rows |z − z_c| < b/4 (bulk-like, read against
    ``rho_bulk``)."""
    lo, hi = surface_z
    b = hi - lo
    xc = np.asarray(x_centres, float)
    x_start = entrance_x - 1.0
    rows = (z_centres > lo + exclude) & (z_centres < hi - exclude)
    centre = np.abs(z_centres - 0.5 * (lo + hi)) < 0.25 * b

    def read(sel, ref_rows):
        ref = np.where(xc[None, :] < entrance_x, rho_bulk, np.asarray(ref_rows, float)[:, None])
        if method == "equimolar":
            return equimolar_positions(m[sel], xc, ref, x_start, x_end)
        return np.array(
            [
                interface_positions(m[k][None, :], xc, 0.5 * r, x_start)[0]
                for k, r in zip(np.flatnonzero(sel), ref[:, -1])
            ]
        )

    xcen = read(centre, np.full(centre.sum(), rho_bulk))
    xs = float(np.nanmean(xcen)) - entrance_x if np.isfinite(xcen).any() else np.nan
    rho_rows = np.full(len(z_centres), float(rho_bulk))
    if np.isfinite(xs):
        filled = (xc > entrance_x + 0.3) & (xc < entrance_x + xs - 0.6)
        if filled.sum() >= 2:
            own = m[:, filled].mean(1)
            rho_rows = np.where(own > 0.3 * rho_bulk, own, rho_bulk)
    xi = read(rows, rho_rows[rows])
    return xs, xi, z_centres[rows]


def arc_angle(points, mid, half_width):
    """θ_D [deg] of the symmetric arc (frame.continuum.fit_symmetric_meniscus: centre
    on the mid-plane ``mid``, smooth through a flat interface) fitted to the union of
    ``points`` = [(x_i, z_i), ...] (maps aligned on their centre-line positions);
    NaN with fewer than 3 finite points."""
    xi = np.concatenate([p[0] for p in points])
    zi = np.concatenate([p[1] for p in points])
    ok = np.isfinite(xi)
    if ok.sum() < 3:
        return np.nan
    _, kappa = fit_symmetric_meniscus(xi[ok], zi[ok], mid)
    return symmetric_contact_angle(kappa, half_width)


def meniscus_from_map(
    m, x_centres, z_centres, entrance_x, surface_z, rho_liquid, exclude, method="equimolar", x_end=None
):
    """(x_S − x_0 [nm], θ_D [deg], (x_i, z_i)) of one map: :func:`interface_points`
    and :func:`arc_angle` (NaN while the interface is more than 1 nm before the
    entrance: the slit is still empty)."""
    lo, hi = surface_z
    xs, xi, zi = interface_points(m, x_centres, z_centres, entrance_x, surface_z, rho_liquid, exclude, method, x_end)
    th = arc_angle([(xi, zi)], 0.5 * (lo + hi), 0.5 * (hi - lo)) if np.isfinite(xs) and xs > -1.0 else np.nan
    return xs, th, (xi, zi)


def fit_line(t, x):
    """Least-squares x = x0 + c t: (c, error of c, x0), the error from the
    residual scatter (the points' correlation is not modelled)."""
    t, x = np.asarray(t, float), np.asarray(x, float)
    A = np.vstack([t, np.ones_like(t)]).T
    coef, res, *_ = np.linalg.lstsq(A, x, rcond=None)
    dof = max(len(t) - 2, 1)
    s2 = float(np.sum((x - A @ coef) ** 2)) / dof
    cov = s2 * np.linalg.inv(A.T @ A)
    return float(coef[0]), float(np.sqrt(cov[0, 0])), float(coef[1])


def fit_washburn(t, x):
    """Fit of the later rise to (5.15) as t = t_0 + (α/2) x² + α X_0 x (see the
    module docstring): (α, error, X_0, error) from linear least squares of t on
    (1, x, x²) with the residual scatter as the error scale."""
    t, x = np.asarray(t, float), np.asarray(x, float)
    ts, xs = float(np.max(np.abs(t))) or 1.0, float(np.max(np.abs(x))) or 1.0  # scaled: any units
    u, y = x / xs, t / ts
    A = np.vstack([np.ones_like(u), u, u * u]).T
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    dof = max(len(t) - 3, 1)
    s2 = float(np.sum((y - A @ coef) ** 2)) / dof
    scale = np.array([ts, ts / xs, ts / xs**2])
    cov = s2 * np.linalg.pinv(A.T @ A) * np.outer(scale, scale)
    coef = coef * scale
    c1, c2 = coef[1], coef[2]
    alpha = 2.0 * c2
    x0 = c1 / (2.0 * c2) if c2 != 0 else np.nan
    # error propagation of X_0 = c1 / (2 c2)
    j = np.array([0.0, 1.0 / (2 * c2), -c1 / (2 * c2**2)]) if c2 != 0 else np.zeros(3)
    return float(alpha), float(2.0 * np.sqrt(cov[2, 2])), float(x0), float(np.sqrt(max(j @ cov @ j, 0.0)))


# ------------------------------------------------- the analysis: pure, from parameters and stored data
def filling_menisci(maps, box, geometry, params):
    """The menisci of the density maps (n_z × n_x each): the bulk density (the
    reservoir's interior in the first map; ``rho`` if it has none), x_S − x_0 [nm] and
    (x_i, z_i) of each map (:func:`interface_points`), and θ_D [deg] of each map from
    the interfaces of ``theta_window`` consecutive maps aligned on their centre-line
    positions (:func:`arc_angle`; NaN before the liquid reaches the entrance)."""
    p, g, L = params, geometry, box
    nx, nz = maps[0].shape[1], maps[0].shape[0]
    xc = (np.arange(nx) + 0.5) * L[0] / nx
    zc = (np.arange(nz) + 0.5) * L[2] / nz
    x0 = g["entrance_x"]
    rx0, rx1 = g["reservoir_x"]
    cols = (xc > rx0 + 1.5) & (xc < rx1 - 1.0)
    bulk = float(np.mean(maps[0][:, cols])) if cols.any() else p["rho"]
    pts = [
        interface_points(m, xc, zc, x0, g["surface_z"], bulk, p["exclude"], p["interface"], g["far_end_x"] + 1.0)
        for m in maps
    ]
    xs = np.array([q[0] for q in pts])
    lo_s, hi_s = g["surface_z"]
    K = p["theta_window"]
    th = np.full(len(maps), np.nan)
    for i in range(len(maps)):
        if not (np.isfinite(xs[i]) and xs[i] > -1.0):
            continue
        js = [j for j in range(max(0, i - K // 2), min(len(maps), i + K // 2 + 1)) if np.isfinite(xs[j])]
        th[i] = arc_angle(
            [(pts[j][1] - xs[j] + xs[i], pts[j][2]) for j in js], 0.5 * (lo_s + hi_s), 0.5 * (hi_s - lo_s)
        )
    return bulk, xs, th, [(q[1], q[2]) for q in pts]


def early_speed(tb, xs, th, good, tau_m, params, warn):
    """The constant early speed c: a straight line x_S = x_0 + c t on the window
    [``c_window_start``, ``c_window_end``] (both 0: [τ_Men, 3 τ_Men]; end 0: two τ_Men
    from the start; within the run's first 60 %), for comparison with (5.6). Returns
    (window start, end [ps], c, its error [nm/ps], the window's mean θ_D [deg]);
    NaN with a note in ``warn`` where fewer than 3 maps lie in the window."""
    t_end = float(tb[-1])
    wa, wb = params["c_window_start"], params["c_window_end"]
    if wa == 0 and wb == 0:
        wa, wb = tau_m, min(3 * tau_m, 0.6 * t_end)
    elif wb == 0:
        wb = min(wa + 2 * tau_m, 0.6 * t_end)
    win = good & (tb >= wa) & (tb <= wb)
    c = dc = np.nan
    th_win = np.nan
    if win.sum() >= 3:
        c, dc, _ = fit_line(tb[win], xs[win])
        tw = th[win & np.isfinite(th)]
        th_win = float(np.mean(tw)) if len(tw) else np.nan
    else:
        warn.append(
            f"{int(win.sum())} maps in the early window [{wa:.1f}, {wb:.1f}] ps: no early-speed fit "
            f"(raise n_steps or lower block)"
        )
    return wa, wb, c, dc, th_win


def later_rise(tb, xs, th, good, wb, warn):
    """The rise after the early window (x_S > 0) fitted to (5.15) by :func:`fit_washburn`:
    (the maps used, α, its error [ps/nm²], X_0, its error [nm], their mean θ_D [deg]);
    NaN with a note in ``warn`` where the fit does not determine α (α ≤ 0 or its error
    above half of it); fewer than 5 maps: no fit."""
    late = good & (tb > wb) & (xs > 0)
    alpha = dalpha = X0 = dX0 = np.nan
    th_late = float(np.nanmean(th[late])) if late.any() and np.isfinite(th[late]).any() else np.nan
    if late.sum() >= 5:
        alpha, dalpha, X0, dX0 = fit_washburn(tb[late], xs[late])
        if not (alpha > 0 and dalpha < 0.5 * alpha):
            warn.append(
                f"the later rise ({int(late.sum())} maps after {wb:.1f} ps, x_S {np.nanmin(xs[late]):.2f} to "
                f"{np.nanmax(xs[late]):.2f} nm) does not determine (5.15) (α = {alpha:.3g} ± {dalpha:.2g} "
                f"ps/nm²): reported as NaN; run longer"
            )
            alpha = dalpha = X0 = dX0 = np.nan
    return late, alpha, dalpha, X0, dX0, th_late


def filling_models(params):
    """(σ [N/m], η [Pa s], ρ [kg/m³], b [m]) for the continuum laws."""
    p = params
    return p["sigma"] * 1e-3, p["eta"] * 1e-3, p["rho"], p["width"] * 1e-9


def filling_analysis(params, probe, meta):
    """The filling's analysis (module docstring) from its :class:`FillingProbe` (live or
    rebuilt from run data) and ``meta`` (the slit's ``geometry``, ``box``, the mass of a
    molecule ``m_mol`` [amu], ``n_mobile_sites``, ``propane_mass`` [amu]): returns
    (results, detail), detail holding what the plots read and the warnings. Pure."""
    from frame.continuum import tau_meniscus, tau_viscous

    p, g = params, meta["geometry"]
    L = np.asarray(meta["box"], float)
    maps = list(probe.maps)
    if len(maps) < 4:
        raise ValidationError(
            f"atomistic.capillary_filling: only {len(maps)} density maps: raise n_steps or lower block / sample_every"
        )
    q = {"t": np.asarray(probe.times), "tb": np.asarray(probe.map_steps) * p["dt"] * 1e-3, "warn": []}
    q["bulk"], q["xs"], q["th"], q["pts"] = filling_menisci(maps, L, g, p)
    q["good"] = good = np.isfinite(q["xs"])
    if good.sum() < 3:
        raise RuntimeError(
            "atomistic.capillary_filling: no meniscus found on the slit's centre line (did the liquid enter?)"
        )
    if np.nanmax(q["xs"]) > g["slit_length"] - max(1.0, p["fixed_end"] if p["surface"] == "prewet" else 1.0):
        q["warn"].append(
            f"the meniscus reached {np.nanmax(q['xs']):.1f} nm of the slit's {g['slit_length']:.1f} nm: the late "
            f"points feel its end"
        )
    sig, eta, rho, b = filling_models(p)
    q["tau_m"], q["tau_v"] = tau_meniscus(rho, b, sig) * 1e12, tau_viscous(rho, b, eta) * 1e12  # ps
    tb, xs, th = q["tb"], q["xs"], q["th"]
    q["wa"], q["wb"], q["c"], q["dc"], q["th_win"] = early_speed(tb, xs, th, good, q["tau_m"], p, q["warn"])
    late = later_rise(tb, xs, th, good, q["wb"], q["warn"])
    q["late"], q["alpha"], q["dalpha"], q["X0"], q["dX0"], q["th_late"] = late
    q.update(filling_balance(probe, meta, p))
    # α of (5.15) in ps/nm²: 6η/(σ b cos θ) [s/m²] × 1e12 ps/s × 1e-18 m²/nm²
    q["alpha_lw"] = 6 * eta / (sig * b) * 1e-6
    res = {**rise_results(p, q), **balance_results(p, q, meta)}
    pick = np.unique(np.linspace(0, len(maps) - 1, 6).astype(int))
    detail = {k: q[k] for k in ("t", "p_r", "p_s", "T", "tb", "xs", "th", "x_mass", "gain", "loss", "c", "alpha")}
    detail.update(X0=q["X0"], late=late[0], alpha_lw=q["alpha_lw"], window=(q["wa"], q["wb"]), warnings=q["warn"])
    detail["strip"] = [(tb[i], maps[i], q["pts"][i]) for i in pick]
    detail["geom"] = (L, g, q["bulk"])
    return res, detail


def filling_balance(probe, meta, params):
    """The sampled series: momenta p_R, p_S, the liquid's temperature, the total momentum
    at the opening, the slit's gain and the reservoir's loss [molecules], x_S from the
    mass taken up (a plug of bulk density ρ across the gap), the energy drift per
    mobile site [kJ/mol/ps]."""
    ms, mr = probe.array("m_slit"), probe.array("m_reservoir")
    t = np.asarray(probe.times)
    ptot = np.stack([probe.array(k) for k in ("px", "py", "pz")], 1)
    etot = probe.array("total_energy")
    m_mol, L = meta["m_mol"], meta["box"]
    out = {"p_r": probe.array("p_reservoir"), "p_s": probe.array("p_slit"), "T": probe.array("temperature")}
    out["gain"] = (ms - ms[0]) / m_mol
    out["loss"] = (mr[0] - mr) / m_mol
    out["x_mass"] = (ms - ms[0]) / (params["rho"] / AMU_NM3_TO_KG_M3 * L[1] * params["width"])
    out["drift"] = float(np.polyfit(t, etot, 1)[0]) / meta["n_mobile_sites"] if len(t) > 2 else np.nan
    out["p0"] = float(np.linalg.norm(ptot[0]))
    return out


def rise_results(params, q):
    """The results of the rise: x_S(t), θ_D(t), the early speed against (5.6), the later
    rise against (5.15)."""
    from frame.continuum import inertial_speed

    p = params
    sig, eta, rho, b = filling_models(p)
    tb, xs, th, good = q["tb"], q["xs"], q["th"], q["good"]
    th_valid = np.isfinite(th)
    wa, wb, th_win, th_late = q["wa"], q["wb"], q["th_win"], q["th_late"]
    c0 = inertial_speed(sig, b, rho, 0.0) / NM_PER_PS
    c_th = (
        inertial_speed(sig, b, rho, np.radians(th_win)) / NM_PER_PS if np.isfinite(th_win) and th_win < 90 else np.nan
    )
    alpha_lw = q["alpha_lw"]
    alpha_lw_th = alpha_lw / np.cos(np.radians(th_late)) if np.isfinite(th_late) and th_late < 90 else np.nan
    return {
        "rise_height": Result(
            float(xs[good][-1]),
            float(p["dx"]),
            "nm",
            f"x_S at t = {tb[good][-1]:.1f} ps (centre-line interface, from the entrance)",
        ),
        "rise_height_t": Result(tb, None, "ps", "times of the density maps (block ends)"),
        "rise_height_series": Result(xs, None, "nm", "x_S(t) from each block map"),
        "rise_height_from_mass_series": Result(
            q["x_mass"], None, "nm", "(mass gained by the slit)/(ρ L_y b) at every sample: a plug of bulk density"
        ),
        "contact_angle_dynamic_series": Result(
            th, None, "deg", "θ_D(t) by the circle fit (NaN while the interface is more than 1 nm before the entrance)"
        ),
        "contact_angle_dynamic_first": Result(
            float(th[th_valid][0]) if th_valid.any() else np.nan,
            None,
            "deg",
            "first valid θ_D (the flat start: near 90°)",
        ),
        "contact_angle_dynamic_mean": Result(
            float(np.nanmean(th)) if th_valid.any() else np.nan,
            float(np.nanstd(th) / np.sqrt(th_valid.sum())) if th_valid.sum() > 1 else None,
            "deg",
            "mean θ_D over the rise",
        ),
        "early_speed": Result(
            q["c"],
            q["dc"],
            "nm/ps",
            f"slope of x_S(t) on [{wa:.1f}, {wb:.1f}] ps (error from the residuals; map-to-map correlation not modelled)",
        ),
        "early_speed_window": Result([float(wa), float(wb)], None, "ps"),
        "early_speed_56_theta0": Result(c0, None, "nm/ps", "(5.6) c = √(2σ/(ρb)) at θ_D = 0"),
        "early_speed_56_theta_mean": Result(c_th, None, "nm/ps", f"(5.6) at the window's mean θ_D = {th_win:.1f}°"),
        "washburn_alpha": Result(
            q["alpha"], q["dalpha"], "ps/nm^2", "fit of the later rise to (5.15): t = t0 + (α/2)x² + α X0 x"
        ),
        "washburn_offset": Result(
            q["X0"],
            q["dX0"],
            "nm",
            "X0 = I − L_s(0)/m_L of (5.15) from the fit (entrance and slip; 0 for Lucas–Washburn without slip)",
        ),
        "washburn_alpha_lw_theta0": Result(alpha_lw, None, "ps/nm^2", "(5.15) α = 6η/(σb) at θ_D = 0"),
        "washburn_alpha_lw_theta_mean": Result(
            alpha_lw_th, None, "ps/nm^2", f"α at the later rise's mean θ_D = {th_late:.1f}°"
        ),
        "washburn_points": Result(int(q["late"].sum()), None, "", "maps in the later-rise fit"),
    }


def balance_results(params, q, meta):
    """The results of the mass, momentum and energy balances and the model's time
    scales: τ_Men, τ_vis, Oh, the crossover time."""
    from frame.continuum import ohnesorge

    p = params
    sig, eta, rho, b = filling_models(p)
    tau_m, tau_v, T, gain, loss = q["tau_m"], q["tau_v"], q["T"], q["gain"], q["loss"]
    oh = ohnesorge(eta, b, rho, sig)
    scale = float(meta["propane_mass"] * np.sqrt(3 * KB * p["temperature"] / 14.0))
    return {
        "reservoir_momentum_series": Result(
            q["p_r"], None, "amu nm/ps", "p_R(t), x-momentum of the propane at x < x_0"
        ),
        "momentum_at_opening": Result(
            q["p0"], None, "amu nm/ps", "|total momentum of the mobile propane| at t = 0 (zeroed: round-off)"
        ),
        "momentum_at_opening_relative": Result(q["p0"] / scale, None, "", "over Σm·√(3kT/m_CH2): 0 to round-off"),
        "mass_balance_error": Result(
            float(np.max(np.abs(gain - loss))),
            None,
            "molecules",
            "largest |slit gain − reservoir loss| over the samples (what went elsewhere: vapour, beyond the far end)",
        ),
        "slit_gain": Result(float(gain[-1]), None, "molecules", "propane taken up by the slit at the end"),
        "liquid_temperature_start": Result(
            float(np.mean(T[: max(1, len(T) // 10)])), None, "K", "mobile propane, first 10 % of the samples"
        ),
        "liquid_temperature_end": Result(
            float(np.mean(T[-max(1, len(T) // 10) :])),
            None,
            "K",
            "last 10 %: no thermostat on the liquid (heat of wetting)",
        ),
        "energy_drift": Result(
            q["drift"],
            None,
            "kJ/mol/ps",
            "slope of the total energy per mobile site (gold=frozen: NVE; gold=eam: the bath exchanges heat, not "
            "conserved)",
        ),
        "bulk_density": Result(
            q["bulk"], None, "kg/m^3", f"reservoir interior in the first map (50 % level: {0.5 * q['bulk']:.0f})"
        ),
        "tau_meniscus": Result(tau_m, None, "ps", "√(ρ b³/(8σ))"),
        "tau_viscous": Result(tau_v, None, "ps", "ρ b²/(4η)"),
        "tau_relaxation": Result(tau_m + tau_v, None, "ps", "τ_Men + τ_vis"),
        "ohnesorge": Result(oh, None, "", "Oh = η/√(ρσb)"),
        "crossover_time": Result(
            oh**-2 * np.sqrt(rho * b**3 / sig) * 1e12, None, "ps", "inertial-to-viscous crossover Oh⁻² √(ρb³/σ)"
        ),
    }


class AtomisticCapillaryFilling(_GoldWallScene):
    """Capillary filling of a Au(100) slit by propane (see the module docstring)."""

    name = "atomistic.capillary_filling"
    description = (
        "propane filling a Au(100) slit from a reservoir at 150 K: x_S(t), theta_D(t), p_R(t); "
        "the early speed against (5.6), the later rise against (5.15)"
    )
    term_kinds = ("lj_molecular", "harmonic_bond", "harmonic_angle", "eam", "plane_wall")
    tradeoff_time_steps = ("n_relax", "n_steps")
    tradeoff_knobs = {"dt": "low", "gold": "eam", "r_cut_sigma": "high"}
    tradeoff_metrics = (
        "early_speed",
        "contact_angle_dynamic_mean",
        "rise_height",
        "slit_gain",
        "liquid_temperature_end",
    )
    #: read by the analysis alone: ``frame analyse OUT --set exclude=0.5 --set theta_window=5``
    analysis_parameters = (
        "exclude",
        "interface",
        "theta_window",
        "c_window_start",
        "c_window_end",
        "sigma",
        "eta",
        "rho",
    )
    #: the plugin tests' tiny dry slit (frozen gold, ~1 300 particles, 6 000 steps)
    smoke_slow = True  # ~70 s: its own test_capillary_filling_tiny checks the re-analysis
    smoke_overrides = {
        "width": 2.6,
        "cells_y": 7,
        "slit_length": 2.5,
        "reservoir_length": 4.0,
        "dt": 4.0,
        "n_relax": 1000,
        "n_steps": 5000,
        "sample_every": 10,
        "block": 25,
        "frame_every": 1000,
    }
    parameters = [p for p in COMMON if p.name != "frame_every"] + [
        Param(
            "surface",
            "dry",
            "",
            "dry gold, or prewet: one flat propane monolayer per wall, the molecules "
            "within fixed_end of the far end held",
            kind=str,
            choices=("dry", "prewet"),
        ),
        Param(
            "gold",
            "frozen",
            "",
            "frozen: every gold atom fixed on its fcc site, no EAM, no heat bath (the "
            "cheap model); eam: dynamic EAM gold, the two back layers fixed and the two facing the gap a "
            "Langevin bath (spec)",
            kind=str,
            choices=("frozen", "eam"),
        ),
        Param(
            "eam_mode",
            "auto",
            "",
            "EAM as analytic ZJW expressions or tables (gold=eam)",
            kind=str,
            choices=("auto", "analytic", "table"),
        ),
        Param("width", 4.0, "nm", "slit width b between the Au surface atom planes", low=1.5),
        Param("cells_y", 8, "", "Au(100) surface cells along y (a/√2 = 0.2885 nm each)", low=7, kind=int),
        Param("slit_length", 5.0, "nm", "slit length L_s along x (rounded to whole cells)", low=2.0),
        Param("reservoir_length", 7.0, "nm", "reservoir length along x", low=2.0),
        Param(
            "fixed_end", 3.5, "nm", "prewet: monolayer molecules within this distance of the far end are held", low=0
        ),
        Param(
            "density",
            RHO.value,
            RHO.unit,
            "propane density of the packed reservoir (the slab's coexistence value)",
            low=300,
            high=800,
        ),
        Param(
            "shutter_gap",
            0.3,
            "nm",
            "closed start: the reservoir's sites held at x <= x_0 - shutter_gap",
            low=0.0,
            high=2.0,
        ),
        Param("shutter_k", 5000.0, "kJ/(mol nm^2)", "stiffness of the shutter wall", low=0, low_inclusive=False),
        params.steps("n_relax", 3000, "Langevin steps of the closed start", low=0),
        params.steps("n_steps", 25000, "filling steps after the slit opens (propane NVE)", low=100),
        params.sample_every(20, "sampling interval [steps]"),
        Param(
            "block",
            25,
            "",
            "samples per density map (the time resolution of x_S and θ_D; ~50 sites per "
            "0.2 nm bin at the default size: θ_D scatters by ~5° from map to map)",
            low=1,
            kind=int,
        ),
        Param("dx", 0.2, "nm", "density-map bin along x", low=0.02),
        Param("dz", 0.2, "nm", "density-map bin across the slit", low=0.02),
        Param(
            "interface",
            "equimolar",
            "",
            "interface of each row of a map: equimolar (Gibbs dividing surface: "
            "the 50 % crossing of a symmetric interface, averaged over every bin) or half_density (the first 50 % "
            "crossing, noisier)",
            kind=str,
            choices=("equimolar", "half_density"),
        ),
        Param(
            "exclude",
            0.5,
            "nm",
            "next to each wall left out of the circle fit: the first adsorbed layer (at "
            "0.3 nm; the rows beyond are read against their own layered density)",
            low=0,
        ),
        Param(
            "theta_window",
            5,
            "",
            "maps per θ_D fit: the interfaces of this many consecutive maps, aligned on "
            "their centre-line positions (θ_D's time resolution: theta_window × block × sample_every steps)",
            low=1,
            kind=int,
        ),
        Param(
            "sigma",
            SIGMA.value,
            SIGMA.unit,
            "surface tension for the models (atomistic.propane.slab: 13.8-16.7 ± 1.5 at 1-4 fs, plugin README)",
            low=0,
            low_inclusive=False,
        ),
        Param(
            "eta",
            ETA.value,
            ETA.unit,
            "shear viscosity for the models (atomistic.propane.viscosity default: 0.324 ± "
            "0.018 at 615 kg/m³, 150.8 K, plugin README)",
            low=0,
            low_inclusive=False,
        ),
        Param(
            "rho",
            RHO.value,
            RHO.unit,
            "liquid density for the models (slab coexistence, README)",
            low=0,
            low_inclusive=False,
        ),
        Param("c_window_start", 0.0, "ps", "start of the early-speed fit window (0 with end 0: τ_Men)", low=0),
        Param(
            "c_window_end", 0.0, "ps", "end of the early-speed fit window (0: 3 τ_Men, at most 60 % of the run)", low=0
        ),
        Param(
            "frame_every",
            2500,
            "",
            "trajectory frame interval [steps] (trajectory.h5: every site, nm)",
            low=1,
            kind=int,
        ),
    ]
    presets = {
        "default": {},
        # the thesis' slit: b = 20.4 nm, 42 y cells (12.1 nm), ~70 000 Au for 60 nm of slit, a reservoir of
        # ~150 000 molecules (70 nm here), 3.054 ns; for OpenMM on a GPU or the LAMMPS backend on a cluster
        "paper": {
            "width": 20.4,
            "cells_y": 42,
            "slit_length": 60.0,
            "reservoir_length": 70.0,
            "gold": "eam",
            "n_relax": 50000,
            "n_steps": 1527000,
            "sample_every": 250,
            "block": 8,
            "dx": 0.4,
            "dz": 0.4,
            "exclude": 1.2,
            "frame_every": 50000,
        },
    }

    @classmethod
    def check(cls, params):
        super().check(params)
        p = params
        if p["reservoir_length"] <= p["shutter_gap"] + 1.0:
            raise ValidationError("atomistic.capillary_filling: reservoir_length must exceed shutter_gap + 1 nm")
        if p["width"] <= 2 * p["exclude"] + 4 * p["dz"]:
            raise ValidationError(
                f"atomistic.capillary_filling: width = {p['width']} nm leaves fewer than 4 bins "
                f"of dz = {p['dz']} between the excluded layers (exclude = {p['exclude']} nm); "
                f"no circle fit is possible"
            )
        if p["exclude"] < FIRST_LAYER_NM:
            print(
                f"atomistic.capillary_filling: warning: exclude = {p['exclude']} nm keeps the first adsorbed "
                f"layer (at {FIRST_LAYER_NM} nm) in the circle fit",
                file=sys.stderr,
            )

    # ----------------------------------------------------------- memory
    size_parameters = ("reservoir_length", "slit_length", "cells_y", "width")

    def memory_counts(self) -> dict:
        """Walls and reservoir of :func:`propane_gold_filling` (:func:`filling_counts`)."""
        p = self.params
        return filling_counts(
            p["cells_y"], p["width"], p["slit_length"], p["reservoir_length"], 4, p["density"], p["surface"] == "prewet"
        )

    def memory_extras(self) -> dict:
        """The probe's block density maps: bins dx x dz over the box (x: 2 nm vacuum, the
        reservoir, the slit, 2 nm vacuum; z: the slit, both walls and a lattice constant)."""
        from frame.memory import map_term

        p = self.params
        Ls = max(1, int(round(p["slit_length"] / au_cell_nm()))) * au_cell_nm()
        Lx = 4.0 + p["reservoir_length"] + Ls
        H = p["width"] + 2 * 3 * 0.204 + 0.408
        cells = int(round(Lx / p["dx"])) * int(round(H / p["dz"]))
        maps = p["n_steps"] // p["sample_every"] // p["block"]
        return {"maps": map_term(cells, maps, 1, ("dx", "dz", "block"), "raise dx, dz or block")}

    # ----------------------------------------------------------- build
    def build_system(self):
        p = self.params
        asm = propane_gold_filling(
            cells_y=p["cells_y"],
            b=p["width"],
            slit_length=p["slit_length"],
            reservoir_length=p["reservoir_length"],
            density=p["density"],
            prewet=p["surface"] == "prewet",
            fixed_end=p["fixed_end"],
            seed=p["seed"],
        )
        self._asm = asm
        s = to_system(asm, temperature=p["temperature"], seed=p["seed"])
        self.add_frozen_group(s)
        return s

    def forcefield(self, shutter: bool):
        p = self.params
        ff = self.gold_forcefield()
        if shutter:
            g = self._asm.info
            ff = frame.ForceField(
                list(ff.terms)
                + [
                    plane_wall_term(
                        "x",
                        hi=g["entrance_x"] - p["shutter_gap"],
                        k=p["shutter_k"],
                        groups=("reservoir",),
                        name="shutter",
                    )
                ]
            )
        return ff

    def simulate(self, out, progress) -> frame.RunData:
        """The closed start (Langevin behind the shutter, momenta zeroed), then the
        filling with the probe; keep the probe, the slit's geometry and the counts."""
        p = self.params
        system0 = self.build_system()
        g = self._asm.info
        system, perf_relax = self.prepare(
            system0,
            self.forcefield(shutter=True),
            p["n_relax"],
            progress,
            "capillary filling: closed slit",
            group="all",
            fixed=self.held,
        )
        system.step, system.time = 0, 0.0
        self.zero_momenta(system)
        L = system.box.lengths
        nb = (int(round(L[0] / p["dx"])), int(round(L[2] / p["dz"])))
        probe = FillingProbe(p["sample_every"], g, L, nb, p["block"])
        sim = frame.Simulation(
            system,
            self.forcefield(shutter=False),
            self.production_integrator(),
            backend=self.make_backend(),
            observables=[probe],
            progress=progress,
            label="capillary filling",
            **self.trajectory(out),
        )
        try:
            sim.run(p["n_steps"])
        finally:
            sim.close()
        perf = {"closed_start": perf_relax, "production": sim.performance()}
        data = frame.RunData(meta=self.filling_meta(system, g), performance=perf, files=self.files(out))
        data.add_observable(probe, "filling")
        return data

    def zero_momenta(self, system) -> None:
        """Zero the centre-of-mass momentum of the reservoir and of the mobile monolayer
        (it matters: spec 5)."""
        held = set(system.group(self.held).tolist())
        for name in ("reservoir", "monolayer"):
            idx = np.array([i for i in system.group(name) if i not in held], int)
            if len(idx):
                m = system.masses[idx]
                system.velocities[idx] -= (m[:, None] * system.velocities[idx]).sum(0) / m.sum()

    def filling_meta(self, system, geometry) -> dict:
        """What the analysis needs of the system besides the probe."""
        propane = system.group("propane")
        return {
            "geometry": dict(geometry),
            "box": [float(v) for v in system.box.lengths],
            "m_mol": float(system.masses[:3].sum()) if system.n >= 3 else 44.1,
            "n_mobile_sites": int(len(np.setdiff1d(propane, system.group(self.held)))),
            "propane_mass": float(np.sum(system.masses[propane])),
            "n_gold": int(len(system.group("au"))),
            "n_sites": int(len(propane)),
            "n_mobile": int(system.n - len(system.group(self.held))),
        }

    def models(self):
        """(σ [N/m], η [Pa s], ρ [kg/m³], b [m]) for the continuum laws."""
        return filling_models(self.params)

    @classmethod
    def analyse(cls, params, data) -> dict:
        """:func:`filling_analysis` of the stored probe, the counts and the cost."""
        res, detail = filling_analysis(params, data.observable("filling"), data.meta)
        for w in detail["warnings"]:
            print(f"{cls.name}: warning: {w}", file=sys.stderr)
        res["n_gold"] = Result(data.meta["n_gold"], None, "")
        res["n_sites"] = Result(data.meta["n_sites"], None, "")
        mob = data.meta["n_mobile"]
        wall = data.performance["production"].get("wall_seconds")
        if wall:
            sim_ps = params["n_steps"] * params["dt"] * 1e-3
            res["cost_wall_seconds_per_ps"] = Result(float(wall) / sim_ps, None, "s/ps", "filling phase")
            res["mobile_atom_steps_per_second"] = Result(
                mob * params["n_steps"] / float(wall), None, "1/s", f"{mob} mobile particles"
            )
        return res

    @classmethod
    def plot(cls, params, data, results, out):
        """x_S(t) against (5.6) and (5.15), θ_D(t), the momenta; and six density maps."""
        _, detail = filling_analysis(params, data.observable("filling"), data.meta)
        return {
            "plot": plot_rise(params, results, detail, os.path.join(out, "atomistic_capillary_filling.png")),
            "frames": plot_frames(detail, os.path.join(out, "atomistic_capillary_filling_frames.png")),
        }


# ------------------------------------------------------------------ plots
def plot_rise(params, results, detail, path):
    """atomistic_capillary_filling.png: x_S(t) with (5.6), Lucas–Washburn and the (5.15)
    fit; θ_D(t); the reservoir's and the slit's momenta and the liquid's temperature."""
    plt = pyplot()

    s = detail
    tb, th = s["tb"], s["th"]
    fig, ax = plt.subplots(1, 3, figsize=(16, 4.4))
    _plot_rise_height(ax[0], params, results, s)
    ax[0].set_title(
        f"{params['surface']} gold ({params['gold']}), b = {params['width']:g} nm, "
        f"Oh = {results['ohnesorge'].value:.3f}",
        fontsize=10,
    )
    ax[1].plot(tb, th, "o-", ms=3)
    tau = results["tau_relaxation"].value
    ax[1].axvline(tau, color="0.5", lw=0.8, ls="--", label=f"τ_Men + τ_vis = {tau:.1f} ps")
    ax[1].set_xlabel("t [ps]")
    ax[1].set_ylabel("θ_D [deg] (circle fit)")
    ax[1].legend(fontsize=8)
    ax[2].plot(s["t"], s["p_r"], lw=0.8, label="reservoir p_R")
    ax[2].plot(s["t"], s["p_s"], lw=0.8, label="slit p_S")
    ax[2].set_xlabel("t [ps]")
    ax[2].set_ylabel("x-momentum [amu nm/ps]")
    a2 = ax[2].twinx()
    a2.plot(s["t"], s["T"], color="C3", lw=0.6)
    a2.set_ylabel("T of the liquid [K]", color="C3")
    ax[2].legend(fontsize=8, loc="upper left")
    write_figure(fig, path)
    return path


def _plot_rise_height(ax, params, results, s):
    """x_S(t), the mass-based x_S, (5.6) at θ_D = 0, the early fit, Lucas–Washburn
    without slip and the (5.15) fit."""
    tb, xs = s["tb"], s["xs"]
    ax.plot(tb, xs, "o", ms=3, label="x_S (centre-line interface)")
    ax.plot(s["t"], s["x_mass"], "-", lw=0.8, color="0.5", label="mass taken up / (ρ L_y b)")
    wa, wb = s["window"]
    tt = np.linspace(0, tb[-1], 200)
    sig, eta, rho, b = filling_models(params)
    c0 = results["early_speed_56_theta0"].value
    ax.plot(tt, c0 * tt, ":", color="k", label=f"(5.6) c t at θ_D = 0 ({c0:.3f} nm/ps)")
    if np.isfinite(s["c"]):
        sel = (tb >= wa) & (tb <= wb)
        x_at = np.interp(0.5 * (wa + wb), tb[sel], xs[sel]) if sel.any() else 0.0
        tw = np.linspace(wa, wb, 20)
        ax.plot(tw, x_at + s["c"] * (tw - 0.5 * (wa + wb)), "-", lw=2, color="C3", label=f"fit c = {s['c']:.3f} nm/ps")
    x_lw = np.sqrt(sig * b * tt * 1e-12 / (3 * eta)) * 1e9
    ax.plot(tt, x_lw, "--", color="C2", label="Lucas–Washburn (no slip, θ = 0)")
    if np.isfinite(s["alpha"]):
        late = s["late"]
        xl = np.linspace(np.nanmin(xs[late]), np.nanmax(xs[late]), 50)
        t1, x1 = tb[late][0], xs[late][0]
        tl = t1 + 0.5 * s["alpha"] * ((xl + s["X0"]) ** 2 - (x1 + s["X0"]) ** 2)
        lab = f"(5.15) fit: α = {s['alpha']:.2f} ps/nm² (no-slip θ=0: {s['alpha_lw']:.2f})"
        ax.plot(tl, xl, "-", color="C4", lw=2, label=lab)
    ax.axvspan(wa, wb, color="C3", alpha=0.08)
    ax.set_xlabel("t [ps]")
    ax.set_ylabel("x_S [nm]")
    ax.set_ylim(bottom=min(-0.5, np.nanmin(xs) - 0.2), top=max(1.0, 1.15 * np.nanmax(xs)))
    ax.legend(fontsize=7)


def plot_frames(detail, path):
    """atomistic_capillary_filling_frames.png: six density maps over the run with the
    gold surfaces and the interface points."""
    plt = pyplot()

    L, g, bulk = detail["geom"]
    strip = detail["strip"]
    fig, axs = plt.subplots(len(strip), 1, figsize=(9, 1.3 * len(strip) + 0.6), sharex=True)
    x0 = g["entrance_x"]
    for a, (tt, m, (xi, zi)) in zip(np.atleast_1d(axs), strip):
        a.imshow(
            m, origin="lower", extent=(-x0, L[0] - x0, 0, L[2]), aspect="equal", cmap="Blues", vmin=0, vmax=1.6 * bulk
        )
        for zs in g["surface_z"]:
            a.plot([0, g["slit_length"]], [zs, zs], color="goldenrod", lw=1.5)
        ok = np.isfinite(xi)
        a.plot(xi[ok] - x0, zi[ok], ".", color="C3", ms=3)
        a.set_ylabel(f"{tt:.0f} ps", fontsize=8)
    np.atleast_1d(axs)[-1].set_xlabel("x − x_0 [nm] (propane density; gold surfaces; 50 % interface points)")
    write_figure(fig, path, dpi=90)
    return path
