"""Scene ``atomistic.contact_line`` (spec/atomistic.md section 6, thesis 5.3): a
propane slug between two long Au(100) walls, pushed along them, and what happens
at its moving contact lines. OpenMM units inside (nm, ps, kJ/mol, amu, K).

Geometry (builders.propane_gold_slug): x along the walls and periodic (walls
without ends), y periodic, z across the gap of width b (periodic, the walls' back
layers forming one plate). The slug fills the gap over ``slug_length``; the rest
of the walls is dry or, with ``surface=prewet``, carries one propane monolayer
whose molecules in a ``fixed_length`` strip opposite the slug are held.

**The drive (the form chosen, and why).** The thesis pushes the liquid with an
"evolving parabolic potential that mimics an infinitely long Poiseuille flow"
without giving its form. frame uses the potential whose pressure field *is* that
of an infinitely long Poiseuille channel: a uniform acceleration g along x on
every mobile propane site (core term ``body_force``, U = −Σ m_i g x_i). Its
pressure gradient −dp/dx = ρ g is the same everywhere in the liquid, so the slug
flows as a piece of an endless channel with the parabolic (Poiseuille) profile
u(z), there is no piston and no localised force anywhere; the two menisci carry
the capillary pressure jumps. The state it drives evolves from rest (the flow
spins up over τ_vis = ρb²/(4η); ``n_spinup`` steps are not sampled) to a steady
translation at U; steadiness is checked, not assumed (first against second half
of the production). g is set from the target capillary number ``ca`` by the
slip-corrected Poiseuille estimate U = ρ g b_h²/(12 η) (1 + 6 L_s/b_h) with b_h =
b − 2·0.37 nm and L_s = ``slip_guess``; the wall speed U that results is measured
(the slug's centre-of-mass speed relative to the walls, as the thesis measures U
from the displaced liquid) and Ca = ηU/σ is reported from it. In the liquid's rest
frame the walls move at −U.

**Heat.** The drive's work M g U becomes heat. ``thermostat=y_rescale`` (the
default with frozen gold, which has no bath) rescales the mobile propane's
y-velocities (about their mean) to the set temperature every ``segment`` steps:
y is the direction without flow, so the x–z flow is not touched; collisions pass
the heat to y within picoseconds. With ``gold=eam`` the gold's Langevin layers
are the spec's heat sink (``thermostat=none`` there by default).

Sampled every ``sample_every`` steps in the slug's rest frame (ξ = x − X_cm, the
velocity minus the slug's centre-of-mass velocity), in ``blocks`` block averages:
mass and momentum on a fine (ξ, z) grid (``dx_fine`` × ``dz_fine``). From them:

* the density map on the fine grid (layering up to the contact line);
* the flow field on ``flow_cell`` cells (0.4 nm: the layers' scale), a vector plot;
* the layers: peaks of the wall-folded density profile in the slug's middle
  (|ξ| < slug_length/4), their distances d_1 < d_2 < d_3 from the surface atom
  plane, and the wall-parallel velocity of each layer against ξ (both walls
  folded) in the walls' frame;
* the slip length L_s(ξ) from the second and third layers
  (frame.continuum.slip_length_from_layers), fitted to (5.16) against ξ − ξ_CL
  (frame.continuum.fit_linear_slip), ξ_CL the advancing contact line (the
  equimolar edge of the band of layers 1–3);
* the advancing and receding dynamic contact angles: each row's equimolar
  interface (read against its own density in the slug's middle, rows more than
  ``exclude`` from a wall; 0: beyond the outer boundary of the second layer, as
  the first two layers run ahead of the meniscus as films on dry gold), a
  symmetric arc fit (as atomistic.capillary_filling) to the all-blocks map, its
  error by the jackknife over the blocks (each block alone is too noisy for a
  curvature), steadiness as the second-half map's angle − the first half's (frame.stats' sign);
* every ``stress_every`` steps the virial shear stress P_xz on ``stress_cell``
  cells (5.17; observables.LocalStress with the Au–CH_x pairs): in the slug's
  middle its slope across the gap must equal ρ g (the momentum balance of steady
  flow, independent of η), and at the advancing contact line it is compared with
  the estimate 2Uη/d_L (d_L: the measured layer spacing d_3 − d_2).

Flagged, not silently fitted: a slug that breaks up or cavitates under the drive
(a column in its middle below half the liquid density, or a meniscus not found),
Ca beyond the circle fit's range (an advancing angle above ``theta_max``).

A staged scene (:mod:`frame.rundata`): ``simulate`` keeps the probe (block maps,
series, P_xz maps) and the geometry (box, surface planes, g) in ``rundata.h5``;
the analysis (:func:`slug_analysis`) reads only them, so ``frame analyse OUT --set
exclude=1.2`` (or ``dz_theta``, ``flow_cell``, ``theta_max``) analyses a stored run
again; ``contact_line_maps.npz`` (the maps with the layer analysis' arrays) is
written with the plots.
"""

from __future__ import annotations

import os
import sys
import warnings

import numpy as np

import frame
from frame import Param, Result, ValidationError, params
from frame.continuum.imbibition import fit_linear_slip, slip_length_from_layers
from frame.continuum.meniscus import equimolar_positions
from frame.plotting import pyplot, write_figure
from frame.terms import body_force_term

from .builders import FIRST_LAYER_NM, au_cell_nm, propane_gold_slug, slug_counts, to_system
from .constants import ETA, RHO, SIGMA
from .filling import NM_PER_PS, arc_angle
from .observables import AMU_NM3_TO_KG_M3, LocalStress
from .scenes import COMMON, KB, _GoldWallScene

M_S2_PER_NM_PS2 = 1e15  # 1 nm/ps² in m/s²


def rescale_velocities_y(engine, idx, masses, kT: float) -> float:
    """Set the kinetic temperature of the y-velocities of particles ``idx`` (about
    their mass-weighted mean) to kT [kJ/mol]; returns the factor applied. Through the
    engine's checkpoint dict, so it works on every backend; idempotent (a second call
    applies 1), so a resumed run that repeats it stays exact."""
    d = engine.get_checkpoint()
    v = np.array(d["velocities"], float)
    m = np.asarray(masses, float)[idx]
    vy = v[idx, 1]
    mean = float((m * vy).sum() / m.sum())
    t_y = float((m * (vy - mean) ** 2).sum()) / len(idx)
    f = float(np.sqrt(kT / t_y)) if t_y > 0 else 1.0
    v[idx, 1] = mean + (vy - mean) * f
    d["velocities"] = v
    for k in ("openmm_checkpoint", "lammps_v"):
        d.pop(k, None)
    engine.set_checkpoint(d)
    return f


class SlugProbe(frame.MapObservable):
    """Per sample: the slug's centre of mass x_cm [nm] (unwrapped) and velocity v_cm
    [nm/ps], the mobile propane's kinetic temperature (about its centre of mass)
    and that of its y motion [K]; accumulated in blocks of ``block`` samples: mass
    [amu] and rest-frame momentum (x, z) [amu nm/ps] on the fine (ξ, z) grid of
    ``bins`` = (n_ξ, n_z) over the box, ξ = x − x_cm + L_x/2. With ``stress`` (a
    LocalStress built with gold=True) every ``stress_every``-th sample its P_xz map
    [MPa] in the same frame, in blocks of ``stress_block``."""

    name = "slug"

    def __init__(self, every, box, bins, block, stress=None, stress_every=0, stress_block=1):
        super().__init__(every)
        self.L = np.asarray(box, float)
        self.bins = (int(bins[0]), int(bins[1]))
        self.requires = frozenset({"positions", "velocities"})
        self.blocks = frame.BlockMaps((3, self.bins[1], self.bins[0]), block)
        self.stress, self.stress_every = stress, int(stress_every)
        self.sblocks = frame.BlockMaps((stress.bins[1], stress.bins[0]), stress_block) if stress else None
        self.x_cm = None
        self._k = 0

    def setup(self, sim):
        s = sim.system
        held = s.group(sim.integrator.fixed) if sim.integrator.fixed else np.zeros(0, int)
        self.mob = np.setdiff1d(s.group("propane"), held)
        self.slug = np.intersect1d(s.group("slug"), self.mob)
        self.m = np.asarray(s.masses, float)
        if self.x_cm is None:
            xs = np.mod(np.asarray(s.positions, float)[self.slug, 0], self.L[0])
            self.x_cm = float(np.average(xs, weights=self.m[self.slug]))
        if self.stress is not None:
            self.stress.setup(sim)

    def sample(self, st):
        pos, vel = np.asarray(st.positions, float), np.asarray(st.velocities, float)
        Lx = self.L[0]
        ms = self.m[self.slug]
        xs = pos[self.slug, 0]
        xs = xs - Lx * np.rint((xs - self.x_cm) / Lx)
        self.x_cm = float(np.average(xs, weights=ms))
        v_cm = (ms[:, None] * vel[self.slug]).sum(0) / ms.sum()
        mob, m = self.mob, self.m[self.mob]
        xi = np.mod(pos[mob, 0] - self.x_cm + 0.5 * Lx, Lx)
        u = np.minimum((xi / Lx * self.bins[0]).astype(np.int64), self.bins[0] - 1)
        w = np.minimum((np.mod(pos[mob, 2], self.L[2]) / self.L[2] * self.bins[1]).astype(np.int64), self.bins[1] - 1)
        cell = w * self.bins[0] + u
        nc = self.bins[0] * self.bins[1]
        v = vel[mob] - v_cm
        grid = np.stack(
            [
                np.bincount(cell, weights=m, minlength=nc),
                np.bincount(cell, weights=m * v[:, 0], minlength=nc),
                np.bincount(cell, weights=m * v[:, 2], minlength=nc),
            ]
        ).reshape(3, self.bins[1], self.bins[0])
        self.blocks.add(grid, st.step)
        vm = vel[mob]
        vbar = (m[:, None] * vm).sum(0) / m.sum()
        pec = vm - vbar
        T = float((m[:, None] * pec**2).sum()) / (3 * len(mob) * KB)
        Ty = float((m * pec[:, 1] ** 2).sum()) / (len(mob) * KB)
        if self.stress is not None and self._k % self.stress_every == 0:
            ps = pos.copy()
            ps[:, 0] = pos[:, 0] - self.x_cm + 0.5 * Lx
            self.sblocks.add(self.stress.sample_map(ps, vel), st.step)
        self._k += 1
        return {
            "x_cm": self.x_cm,
            "v_cm": float(v_cm[0]),
            "vz_cm": float(v_cm[2]),
            "temperature": T,
            "temperature_y": Ty,
        }

    def context(self):
        """The grid and block sizes (what :meth:`set_state` needs to rebuild the maps)."""
        sb = self.sblocks
        return {
            **super().context(),
            "box": [float(v) for v in self.L],
            "bins": list(self.bins),
            "block": self.blocks.block,
            "stress_every": self.stress_every,
            "stress_shape": list(sb.shape) if sb is not None else None,
            "stress_block": sb.block if sb is not None else 1,
        }

    def restore_context(self, ctx):
        super().restore_context(ctx)
        self.L = np.asarray(ctx["box"], float)
        self.bins = (int(ctx["bins"][0]), int(ctx["bins"][1]))
        self.requires = frozenset({"positions", "velocities"})
        self.blocks = frame.BlockMaps((3, self.bins[1], self.bins[0]), int(ctx["block"]))
        self.stress, self.stress_every = None, int(ctx["stress_every"])
        shape = ctx["stress_shape"]
        self.sblocks = frame.BlockMaps(tuple(shape), int(ctx["stress_block"])) if shape else None
        self.x_cm = None
        self._k = 0

    def get_state(self):
        d = super().get_state()
        d["x_cm_last"], d["k"] = np.asarray(self.x_cm), np.asarray(self._k)
        if self.sblocks is not None:
            d.update({f"stress_{k}": v for k, v in self.sblocks.state().items()})
        return d

    def set_state(self, d):
        stress = {k[7:]: v for k, v in d.items() if k.startswith("stress_")}
        rest = {k: v for k, v in d.items() if not k.startswith("stress_") and k not in ("x_cm_last", "k")}
        super().set_state(rest)
        if "x_cm_last" in d:
            self.x_cm, self._k = float(d["x_cm_last"]), int(d["k"])
        if self.sblocks is not None and stress:
            self.sblocks.restore(stress)


# ------------------------------------------------------------------ analysis helpers
def fold_to_wall(z_centres, surface_z):
    """Distance of each z bin centre from the nearer surface atom plane [nm]
    (negative inside a wall) and which wall (0: bottom, 1: top)."""
    lo, hi = surface_z
    d_lo, d_hi = z_centres - lo, hi - z_centres
    top = d_hi < d_lo
    return np.where(top, d_hi, d_lo), top.astype(int)


def find_layers(d, rho, n: int = 3, d_max: float = 1.8):
    """The first ``n`` adsorbed layers of a wall-folded density profile ρ(d): the
    peak distances (n,) [nm] and the layer boundaries (n + 1,) [nm] (0, then the
    minima between successive peaks, then the minimum after the last), searching
    0 < d < ``d_max``. Peaks: maxima of the profile smoothed over 3 bins, at least
    0.25 nm apart, standing out by a prominence of 3 % of the highest (the third
    layer is weak next to the first); raises ValueError with fewer than ``n``.

    >>> d = np.linspace(0.0, 2.0, 801); r = 1 + np.cos(2 * np.pi * (d - 0.37) / 0.45) * np.exp(-d)
    >>> pk, _ = find_layers(d, np.where(d > 0.25, r, 0.0)); [round(float(x), 2) for x in pk]
    [0.36, 0.81, 1.26]
    """
    from scipy.signal import find_peaks

    d, rho = np.asarray(d, float), np.asarray(rho, float)
    # both walls folded give the same distances twice: average them
    d, inv = np.unique(np.round(d, 9), return_inverse=True)
    rho = np.bincount(inv, weights=rho) / np.bincount(inv)
    sel = (d > 0) & (d < d_max)
    dd, rr = d[sel], rho[sel]
    rs = np.convolve(np.pad(rr, 1, mode="edge"), np.ones(3) / 3, mode="valid")
    step = float(np.median(np.diff(dd))) if len(dd) > 1 else 1.0
    peaks, _ = find_peaks(rs, distance=max(1, int(0.25 / step)), prominence=0.03 * float(rs.max()))
    if len(peaks) < n:
        raise ValueError(f"find_layers: {len(peaks)} layer peaks below {d_max} nm, {n} needed")
    peaks = list(peaks[:n])
    bounds = [0.0]
    for a, b in zip(peaks[:-1], peaks[1:]):
        bounds.append(float(dd[a + int(np.argmin(rs[a : b + 1]))]))
    tail = peaks[-1] + int(np.argmin(rs[peaks[-1] : min(len(rs), peaks[-1] + int(0.5 / step) + 1)]))
    bounds.append(float(dd[tail]))
    return np.array([dd[k] for k in peaks]), np.array(bounds)


def rebin_x(a, factor: int):
    """Sum groups of ``factor`` columns (the last axis) of ``a``; a ragged end is dropped."""
    n = a.shape[-1] // factor * factor
    return a[..., :n].reshape(a.shape[:-1] + (n // factor, factor)).sum(-1)


def slug_menisci(rho, xi_c, z_c, surface_z, exclude, slug_length):
    """Advancing (+ξ) and receding (−ξ) menisci of one rest-frame density map ``rho``
    (n_z × n_ξ; ξ centres ``xi_c`` relative to the slug's centre): (θ_A, θ_R) [deg]
    from symmetric arcs fitted to the equimolar interface of the rows more than
    ``exclude`` from each wall, each row read against its own mean density over
    |ξ| < slug_length/4; with their points ((ξ_i, z_i) advancing, receding)."""
    lo, hi = surface_z
    rows = (z_c > lo + exclude) & (z_c < hi - exclude)
    mid = np.abs(xi_c) < 0.25 * slug_length
    ref = rho[rows][:, mid].mean(1)
    ok = ref > 0
    out = []
    for sgn in (1, -1):
        m = rho[rows] if sgn > 0 else rho[rows][:, ::-1]
        x = xi_c if sgn > 0 else -xi_c[::-1]
        xi = np.full(rows.sum(), np.nan)
        xi[ok] = equimolar_positions(m[ok], x, ref[ok, None], 0.0)
        th = arc_angle([(xi, z_c[rows])], 0.5 * (lo + hi), 0.5 * (hi - lo))
        out.append((th, (sgn * xi, z_c[rows])))
    return out[0][0], out[1][0], (out[0][1], out[1][1])


def slug_integrity(rho, xi_c, z_c, surface_z, slug_length):
    """(liquid density of the slug's middle half, 0.5 nm off the walls [map units];
    the emptiest column within 0.35 slug_length of its centre as a fraction of it):
    a fraction below ½ is a slug broken or cavitated by the drive.

    >>> xi = np.linspace(-5, 5, 101); z = np.linspace(0.05, 4.95, 50); m = np.ones((50, 101))
    >>> m[:, 45:48] = 0.1; round(slug_integrity(m, xi, z, (0.0, 5.0), 8.0)[1], 3)   # 0.1 of a middle at 0.93
    0.107
    """
    lo, hi = surface_z
    rows = (z_c > lo + 0.5) & (z_c < hi - 0.5)
    mid = np.abs(xi_c) < 0.25 * slug_length
    rho_liq = float(rho[rows][:, mid].mean())
    col = rho[rows].mean(0)
    inner = np.abs(xi_c) < 0.35 * slug_length
    return rho_liq, (float(col[inner].min() / rho_liq) if rho_liq > 0 else 0.0)


def run_flags(worst_column, theta_a, theta_diff, theta_diff_err, theta_max, ca):
    """What the contact-line analysis distrusts: a broken or cavitated slug (an emptiest
    column below half the liquid density, :func:`slug_integrity`), no advancing
    meniscus, an advancing angle above ``theta_max`` (Ca beyond the circle fit's
    range), an angle whose first and second halves differ by more than 3 errors.

    >>> run_flags(0.9, 60.0, 1.0, 2.0, 150.0, 0.2)
    []
    >>> [f.split(":")[0] for f in run_flags(0.2, 170.0, 20.0, 2.0, 150.0, 3.0)]
    ['the slug is broken or cavitated', 'advancing angle 170° above theta_max = 150°', 'the advancing angle is not steady']
    """
    flags = []
    if worst_column < 0.5:
        flags.append(
            f"the slug is broken or cavitated: a column within 0.35 slug_length of its centre holds "
            f"{worst_column:.0%} of the liquid density"
        )
    if not np.isfinite(theta_a):
        flags.append("no advancing meniscus found (the liquid detached or left the slit?)")
    elif theta_a == 0.0:
        flags.append(
            "the advancing arc is at its curvature bound (θ_A = 0: the rows next to the excluded layers "
            "lead the meniscus; raise exclude, or the gap is too narrow for a bulk meniscus)"
        )
    elif theta_a > theta_max:
        flags.append(
            f"advancing angle {theta_a:.0f}° above theta_max = {theta_max:.0f}°: Ca = {ca:.2f} is "
            f"beyond the range where the circle fit describes the meniscus"
        )
    if np.isfinite(theta_diff) and abs(theta_diff) > 3 * theta_diff_err:
        flags.append(
            f"the advancing angle is not steady: second half − first half = {theta_diff:.1f} ± {theta_diff_err:.1f}°"
        )
    return flags


def jackknife_angles(maps, angles):
    """Angles of the mean of block ``maps`` with jackknife errors: ``angles(map)`` →
    (θ_1, θ_2, ...) [deg]. For each angle (value, error, first-half map's angle −
    second half's, error of that difference ≈ 2 × error: each half holds half the
    data), and the leave-one-out angles (blocks × angles).

    >>> m = np.ones((4, 2, 2)) * np.arange(1, 5)[:, None, None]
    >>> (v, e, d, de), loo = jackknife_angles(m, lambda x: (float(x.mean()),))
    >>> round(v, 6), round(e, 6), round(d, 6)       # jackknife of a mean: the standard error
    (2.5, 0.645497, 2.0)
    """
    maps = np.asarray(maps, float)
    n = len(maps)
    total = maps.sum(0)
    full = np.asarray(angles(total / n), float)
    loo = np.array([angles((total - maps[i]) / (n - 1)) for i in range(n)], float)
    h = n // 2
    first = np.asarray(angles(maps[:h].mean(0)), float)
    second = np.asarray(angles(maps[h:].mean(0)), float)
    out = []
    for k in range(len(full)):
        col = loo[:, k]
        ok = np.isfinite(col)
        err = (
            float(np.sqrt((ok.sum() - 1) / ok.sum() * np.sum((col[ok] - col[ok].mean()) ** 2)))
            if ok.sum() > 1
            else np.nan
        )
        out.append((float(full[k]), err, float(second[k] - first[k]), 2.0 * err))
    return (*out, loo)


def block_stats(values):
    """(mean, standard error, second-half mean − first-half mean (frame.stats' sign), its
    error) of per-block values (NaNs dropped)."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if len(v) == 0:
        return np.nan, np.nan, np.nan, np.nan
    mean = float(v.mean())
    err = float(v.std(ddof=1) / np.sqrt(len(v))) if len(v) > 1 else np.nan
    h = len(v) // 2
    if h >= 1 and len(v) - h >= 1:
        a, b = v[:h], v[h:]
        ea = a.std(ddof=1) / np.sqrt(len(a)) if len(a) > 1 else err * np.sqrt(2)
        eb = b.std(ddof=1) / np.sqrt(len(b)) if len(b) > 1 else err * np.sqrt(2)
        return mean, err, float(b.mean() - a.mean()), float(np.hypot(ea, eb))
    return mean, err, np.nan, np.nan


# ------------------------------------------------- the analysis: pure, from parameters and stored data
def slug_grid(maps, box):
    """The fine (ξ, z) grid of block maps (blocks, 3, n_z, n_ξ) over ``box`` [nm]: the ξ
    bin centres (relative to the slug's centre), the z bin centres, the bin sizes
    dξ, dz [nm] and the factor from a bin's mass [amu] to density [kg/m³]."""
    L = np.asarray(box, float)
    _, _, nz, nx = maps.shape
    dxf, dzf = L[0] / nx, L[2] / nz
    vbin = dxf * dzf * L[1]
    xi_c = (np.arange(nx) + 0.5) * dxf - 0.5 * L[0]
    z_c = (np.arange(nz) + 0.5) * dzf
    return xi_c, z_c, dxf, dzf, AMU_NM3_TO_KG_M3 / vbin


def wall_speed_blocks(v_cm, n_blocks):
    """The slug's mean velocity relative to the walls [nm/ps] in each of ``n_blocks``
    consecutive parts of the series ``v_cm`` (the walls are at rest)."""
    per = np.array_split(np.arange(len(v_cm)), n_blocks)
    return np.array([v_cm[ix].mean() for ix in per])


def slug_layers(rho, xi_c, z_c, surface_z, slug_length, name="atomistic.contact_line"):
    """The adsorbed layers of the slug's middle (|ξ| < slug_length/4): the bins' distance
    d from the nearer surface plane, the bins between the walls, the folded profile,
    and :func:`find_layers`' peaks d_1 < d_2 < d_3 and boundaries. RuntimeError where
    the middle holds no layered liquid."""
    lo, hi = surface_z
    mid = np.abs(xi_c) < 0.25 * slug_length
    d, _ = fold_to_wall(z_c, (lo, hi))
    prof = rho[:, mid].mean(1)
    inside = (z_c > lo) & (z_c < hi)
    try:
        peaks, bounds = find_layers(d[inside], prof[inside], 3)
    except ValueError as e:
        raise RuntimeError(f"{name}: {e} in the slug's middle: no layered liquid (the slug left?)") from None
    return d, inside, prof, peaks, bounds


def layer_velocities(maps, d, inside, bounds, u_blocks, xi_c, f):
    """Wall-parallel velocity of layers 1-3 against ξ on cells of ``f`` fine bins, both
    walls folded, in the walls' frame (the rest-frame velocity + the block's U):
    (ξ of the cells, mean (3, cells), block error (3, cells), mass (3, blocks, cells))."""
    nb = len(maps)
    xi_l = rebin_x(xi_c[None, :], f)[0] / f
    u_layers = np.zeros((3, nb, len(xi_l)))
    m_layers = np.zeros((3, nb, len(xi_l)))
    for k in range(3):
        sel = inside & (d >= bounds[k]) & (d < bounds[k + 1])
        M = rebin_x(maps[:, 0][:, sel].sum(1), f)
        P = rebin_x(maps[:, 1][:, sel].sum(1), f)
        with np.errstate(invalid="ignore", divide="ignore"):
            u_layers[k] = np.where(M > 0, P / M, np.nan) + u_blocks[:, None]
        m_layers[k] = M
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # cells outside the liquid: NaN
        u_mean = np.nanmean(u_layers, 1)
        u_err = np.nanstd(u_layers, 1, ddof=1) / np.sqrt(nb)
    return xi_l, u_mean, u_err, m_layers


def contact_line_positions(maps, d, inside, bounds, xi_c, slug_length):
    """(ξ_CL advancing, ξ_CL receding) [nm]: the equimolar edges of the band of layers
    1-3, read against the band's density in the slug's middle."""
    mid = np.abs(xi_c) < 0.25 * slug_length
    band = inside & (d < bounds[3])
    band_rho = maps[:, 0][:, band].sum(1).mean(0)
    ref = band_rho[mid].mean()
    xi_cl = float(equimolar_positions(band_rho[None, :], xi_c, ref, 0.0)[0])
    xi_cl_r = -float(equimolar_positions(band_rho[None, ::-1], -xi_c[::-1], ref, 0.0)[0])
    return xi_cl, xi_cl_r


def slip_profile(u_mean, u_err, m_layers, peaks, xi_l, xi_cl, slug_length, flow_cell):
    """L_s(ξ) from layers 2 and 3 (walls at rest; slip_length_from_layers) and its fit to
    (5.16) against ξ − ξ_CL on the filled cells between the slug's middle and half a
    cell before ξ_CL: (L_s, errors, fitted cells, the fit or None, median L_s of the
    middle half [nm], flags)."""
    flags = []
    ls, ls_e = slip_length_from_layers(u_mean[1], u_mean[2], peaks[1], peaks[2], 0.0, np.maximum(u_err[1], u_err[2]))
    filled = m_layers[1].mean(0) > 0.5 * np.nanmax(m_layers[1].mean(0))
    fit_sel = filled & (xi_l > -0.25 * slug_length) & (xi_l < xi_cl - 0.5 * flow_cell) & np.isfinite(ls)
    slip = None
    if fit_sel.sum() >= 3:
        try:
            slip = fit_linear_slip(
                (xi_l[fit_sel] - xi_cl) * 1e-9,
                ls[fit_sel] * 1e-9,
                ls_e[fit_sel] * 1e-9 if np.all(np.isfinite(ls_e[fit_sel])) else None,
            )
        except ValueError as e:
            flags.append(f"no slip fit: {e}")
    else:
        flags.append(f"{int(fit_sel.sum())} layer-velocity cells behind the contact line: no slip fit")
    ls_mid = float(np.nanmedian(ls[filled & (np.abs(xi_l) < 0.25 * slug_length)]))
    return ls, ls_e, fit_sel, slip, ls_mid, flags


def first_layer_speed(u_mean, u_err, xi_l, xi_cl):
    """(u_1, error) [nm/ps]: the first layer's mean velocity between the slug's centre and
    ξ_CL (walls' frame). The thesis' monolayer speed is U_M = U − u_1 (the wall moves
    at U under a meniscus at rest; pre-wetted: u_1 = 0, U_M = U; a first layer running
    ahead of the meniscus gives U_M < 0)."""
    adv = (xi_l > 0) & (xi_l < xi_cl) & np.isfinite(u_mean[0])
    u1 = float(np.mean(u_mean[0][adv])) if adv.any() else np.nan
    u1_e = float(np.sqrt(np.sum(u_err[0][adv] ** 2)) / adv.sum()) if adv.any() else np.nan
    return u1, u1_e


def slug_angles(rho_b, xi_c, z_c, dzf, surface_z, bounds, params):
    """Advancing and receding angles of the block density maps ``rho_b`` on rows of
    ``dz_theta`` (:func:`jackknife_angles` of :func:`slug_menisci`, the rows within
    ``exclude`` of a wall left out; 0: to the second layer's outer boundary). A dict:
    A, R = (value, error, second half − first half, its error) [deg], loo (the
    leave-one-out angles), exclude [nm], pts (the fitted rows' menisci), profile
    (the advancing meniscus on every row)."""
    p = params
    fz = max(1, int(round(p["dz_theta"] / dzf)))
    zt = rebin_x(z_c[None, :], fz)[0] / fz
    rho_t = np.stack([rebin_x(rb.T, fz).T / fz for rb in rho_b])
    excl = p["exclude"] or float(bounds[2])
    a, r, loo = jackknife_angles(rho_t, lambda m: slug_menisci(m, xi_c, zt, surface_z, excl, p["slug_length"])[:2])
    _, _, pts = slug_menisci(rho_t.mean(0), xi_c, zt, surface_z, excl, p["slug_length"])
    _, _, pts_all = slug_menisci(rho_t.mean(0), xi_c, zt, surface_z, 0.5 * p["dz_theta"], p["slug_length"])
    return {"A": a, "R": r, "loo": loo, "exclude": excl, "pts": pts, "profile": pts_all[0]}


def slug_analysis(params, probe, geometry, stress=True, name="atomistic.contact_line"):
    """The contact-line analysis of one driven slug (module docstring) from its
    :class:`SlugProbe` (live or rebuilt from run data) and ``geometry`` (``box``,
    ``surface_z`` [nm], ``drive_acceleration`` g [nm/ps²], ``target_ca``): returns
    (results, detail); detail holds what the plots and the maps file read (``lay``,
    ``maps``, ``series``, ``stress``) and the flags are results["flags"]. Pure."""
    p = params
    L = np.asarray(geometry["box"], float)
    surf = tuple(float(v) for v in geometry["surface_z"])
    maps = np.asarray(probe.maps)  # (blocks, 3, nz, nx)
    if len(maps) < 2:
        raise ValidationError(f"{name}: {len(maps)} block maps: raise n_steps")
    xi_c, z_c, dxf, dzf, to_rho = slug_grid(maps, L)
    rho_b = maps[:, 0] * to_rho  # per block (nz, nx) kg/m³
    rho = rho_b.mean(0)
    q = {"maps": maps, "xi_c": xi_c, "z_c": z_c, "rho": rho, "surf": surf, "g": float(geometry["drive_acceleration"])}
    q["target_ca"] = geometry["target_ca"]
    q["t"], q["v_cm"] = np.asarray(probe.times), probe.array("v_cm")
    q["T"], q["Ty"] = probe.array("temperature"), probe.array("temperature_y")
    q["u_blocks"] = wall_speed_blocks(q["v_cm"], len(maps))
    q["U"], q["dU"], q["dU_half"], q["dU_half_e"] = block_stats(q["u_blocks"])
    q["ca"] = p["eta"] * 1e-3 * q["U"] * NM_PER_PS / (p["sigma"] * 1e-3)
    q["rho_liq"], worst = slug_integrity(rho, xi_c, z_c, surf, p["slug_length"])
    d, inside, prof, q["peaks"], q["bounds"] = slug_layers(rho, xi_c, z_c, surf, p["slug_length"], name)
    q["f"] = max(1, int(round(p["flow_cell"] / dxf)))
    q["xi_l"], q["u"], q["u_err"], m_layers = layer_velocities(
        maps, d, inside, q["bounds"], q["u_blocks"], xi_c, q["f"]
    )
    q["xi_cl"], q["xi_cl_r"] = contact_line_positions(maps, d, inside, q["bounds"], xi_c, p["slug_length"])
    sl = slip_profile(q["u"], q["u_err"], m_layers, q["peaks"], q["xi_l"], q["xi_cl"], p["slug_length"], p["flow_cell"])
    q["ls"], q["ls_err"], q["fit"], q["slip"], q["ls_mid"], slip_flags = sl
    q["u1"], q["u1_e"] = first_layer_speed(q["u"], q["u_err"], q["xi_l"], q["xi_cl"])
    q["angles"] = ang = slug_angles(rho_b, xi_c, z_c, dzf, surf, q["bounds"], p)
    q["flags"] = run_flags(worst, ang["A"][0], ang["A"][2], ang["A"][3], p["theta_max"], q["ca"]) + slip_flags
    q["prof"] = (d[inside], prof[inside])
    res = {**flow_results(p, q), **layer_results(p, q)}
    detail = slug_detail(p, q)
    if stress and probe.sblocks is not None and len(probe.sblocks.maps):
        est = res["shear_stress_estimate"].value
        more, detail["stress"] = stress_results(p, np.asarray(probe.sblocks.maps), L, surf, q, est)
        res.update(more)
    return res, detail


def slug_detail(params, q):
    """What the plots and the maps file read, from :func:`slug_analysis`' quantities."""
    eta, sig = params["eta"] * 1e-3, params["sigma"] * 1e-3
    lay = {k: q[k] for k in ("xi_cl", "xi_cl_r", "peaks", "bounds", "U", "ca", "ls", "ls_err", "fit", "slip", "u")}
    lay.update(xi=q["xi_l"], u_err=q["u_err"], profile=q["angles"]["profile"], theta_a=q["angles"]["A"][0])
    lay["ca_m"] = eta * (q["U"] - q["u1"]) * NM_PER_PS / sig
    m = q["maps"]
    flow = (m[:, 1].sum(0), m[:, 2].sum(0), m[:, 0].sum(0))
    fields = dict(rho=q["rho"], xi=q["xi_c"], z=q["z_c"], flow=flow, pts=q["angles"]["pts"], surf=q["surf"], f=q["f"])
    fields["prof"] = q["prof"]
    return {"lay": lay, "maps": fields, "series": dict(t=q["t"], v=q["v_cm"], T=q["T"], Ty=q["Ty"])}


def flow_results(params, q):
    """The results of the slug's motion and of its menisci: U, Ca, the drive, θ_A, θ_R,
    the temperature, the flags."""
    p = params
    sig, eta = p["sigma"] * 1e-3, p["eta"] * 1e-3
    U, dU, T = q["U"], q["dU"], q["T"]
    (thA, thA_e, thA_d, thA_de), (thR, thR_e, thR_d, thR_de) = q["angles"]["A"], q["angles"]["R"]
    return {
        "wall_speed": Result(
            U * NM_PER_PS,
            dU * NM_PER_PS,
            "m/s",
            "the slug's mean velocity relative to the walls (block error); in its rest frame the walls move at −U",
        ),
        "wall_speed_steadiness": Result(
            q["dU_half"] * NM_PER_PS, q["dU_half_e"] * NM_PER_PS, "m/s", "second half − first half of the production"
        ),
        "capillary_number": Result(
            q["ca"],
            eta * dU * NM_PER_PS / sig if np.isfinite(dU) else None,
            "",
            f"ηU/σ (η = {p['eta']} mPa s, σ = {p['sigma']} mN/m)",
        ),
        "capillary_number_target": Result(q["target_ca"], None, "", "the target that set g"),
        "drive_acceleration": Result(q["g"], None, "nm/ps^2", "body_force g on every mobile propane site"),
        "contact_angle_advancing": Result(thA, thA_e, "deg", "symmetric arc on each block's map (block error)"),
        "contact_angle_advancing_steadiness": Result(thA_d, thA_de, "deg", "second half − first half"),
        "contact_angle_receding": Result(thR, thR_e, "deg", "the slug's back meniscus"),
        "contact_angle_receding_steadiness": Result(thR_d, thR_de, "deg", "second half − first half"),
        "contact_angle_blocks": Result(
            q["angles"]["loo"][:, 0], None, "deg", "advancing angle of each leave-one-block-out map"
        ),
        "contact_angle_exclude": Result(
            q["angles"]["exclude"], None, "nm", "rows this close to a wall left out of the arcs"
        ),
        "liquid_density_middle": Result(q["rho_liq"], None, "kg/m^3", "slug middle, 0.5 nm off the walls"),
        "liquid_temperature": Result(
            float(np.mean(T)), float(np.std(T) / np.sqrt(len(T))), "K", "mobile propane about its centre of mass"
        ),
        "liquid_temperature_steadiness": Result(
            float(np.mean(T[len(T) // 2 :]) - np.mean(T[: len(T) // 2])),
            None,
            "K",
            "second half − first half (heating: > 0)",
        ),
        "flags": Result(q["flags"], None, "", "what the analysis distrusts"),
    }


def layer_results(params, q):
    """The results of the layers: distances, velocities, ξ_CL, U_M and Ca_M (5.20), the
    slip length and its (5.16) fit, the shear-stress estimate 2Uη/d_L."""
    sig, eta = params["sigma"] * 1e-3, params["eta"] * 1e-3
    U, peaks, slip = q["U"], q["peaks"], q["slip"]
    d_layer = float(peaks[2] - peaks[1])
    est = 2 * U * NM_PER_PS * eta / (d_layer * 1e-9) * 1e-6  # MPa
    return {
        "layer_distances": Result(
            peaks,
            None,
            "nm",
            "density peaks of the first three adsorbed layers from the surface atom plane (slug middle, both walls)",
        ),
        "layer_spacing": Result(d_layer, None, "nm", "d_3 − d_2"),
        "layer_velocity_xi": Result(q["xi_l"], None, "nm", "ξ of the layer-velocity cells (slug centre = 0)"),
        "layer_velocities": Result(
            q["u"], None, "nm/ps", "wall-parallel velocity of layers 1-3 against ξ, walls' frame"
        ),
        "layer_velocity_errors": Result(q["u_err"], None, "nm/ps", "block errors"),
        "contact_line_position": Result(q["xi_cl"], None, "nm", "ξ_CL: advancing edge of the layer 1-3 band"),
        "monolayer_speed": Result(
            (U - q["u1"]) * NM_PER_PS,
            q["u1_e"] * NM_PER_PS,
            "m/s",
            "U_M = U − u_1: the first layer's speed between the slug's centre and ξ_CL in the thesis' meniscus "
            "frame (pre-wetted: ≈ U; negative: it runs ahead of the meniscus)",
        ),
        "capillary_number_monolayer": Result(eta * (U - q["u1"]) * NM_PER_PS / sig, None, "", "Ca_M = ηU_M/σ (5.20)"),
        "slip_length_profile": Result(q["ls"], None, "nm", "L_s(ξ) from layers 2 and 3"),
        "slip_length_middle": Result(q["ls_mid"], None, "nm", "median L_s over the slug's middle half"),
        "slip_length_contact_line": Result(
            slip.ls0 * 1e9 if slip else np.nan, slip.ls0_error * 1e9 if slip else None, "nm", "L_s(0) of the (5.16) fit"
        ),
        "slip_slope": Result(
            slip.m_l if slip else np.nan, slip.m_l_error if slip else None, "", "m_L of the (5.16) fit"
        ),
        "slip_fit_chi2_dof": Result(slip.chi2_dof if slip else np.nan, None, "", f"{slip.n if slip else 0} cells"),
        "shear_stress_estimate": Result(est, None, "MPa", "2Uη/d_L, d_L = layer spacing"),
    }


def stress_results(params, S, L, surf, q, est):
    """P_xz (5.17) from its block maps ``S`` (blocks, n_z, n_x) [MPa]: the slope across
    the gap in the slug's middle against ρ g (steady flow's momentum balance), and the
    wall-adjacent cells at the advancing contact line against the estimate ``est`` =
    2Uη/d_L. Returns (results, the mean map with the gold rows blanked, for the plot)."""
    lo, hi = surf
    nbs, nz, nx = S.shape
    xc = (np.arange(nx) + 0.5) * L[0] / nx - 0.5 * L[0]
    zc = (np.arange(nz) + 0.5) * L[2] / nz
    h = 0.5 * L[2] / nz
    liquid = (zc - h > lo + 0.25) & (zc + h < hi - 0.25)
    mid = np.abs(xc) < 0.25 * params["slug_length"]
    prof_b = S[:, liquid][:, :, mid].mean(2)  # (blocks, rows)
    z_l = zc[liquid] - 0.5 * (lo + hi)
    slopes = np.array([np.polyfit(z_l, pb, 1)[0] for pb in prof_b])
    sl, sl_e, _, _ = block_stats(slopes)
    expect = q["rho_liq"] * q["g"] * M_S2_PER_NM_PS2 * 1e-9 * 1e-6  # ρ g [MPa/nm]
    # cells next to each wall within one cell of the contact line, antisymmetric part
    near = np.abs(xc - q["xi_cl"]) <= 1.5 * params["stress_cell"]
    bot = int(np.argmax(liquid))
    top = int(len(liquid) - 1 - np.argmax(liquid[::-1]))
    cl = 0.5 * (S[:, bot][:, near].mean(1) - S[:, top][:, near].mean(1))
    wall_mid = 0.5 * (S[:, bot][:, mid].mean(1) - S[:, top][:, mid].mean(1))
    c, c_e, _, _ = block_stats(cl)
    w, w_e, _, _ = block_stats(wall_mid)
    gold_rows = (zc + h <= lo) | (zc - h >= hi)
    shown = dict(S=np.where(gold_rows[:, None], np.nan, S.mean(0)), x=xc, z=zc)
    res = {
        "shear_stress_slope": Result(sl, sl_e, "MPa/nm", "dP_xz/dz across the gap in the slug's middle"),
        "shear_stress_slope_momentum_balance": Result(
            expect, None, "MPa/nm", "ρ g: steady flow's momentum balance (independent of η)"
        ),
        "shear_stress_contact_line": Result(
            c,
            c_e,
            "MPa",
            "P_xz in the wall-adjacent liquid cells within 1.5 cells of the advancing contact line (bottom − top)/2",
        ),
        "shear_stress_wall_middle": Result(
            w, w_e, "MPa", "the same in the slug's middle (Poiseuille: ρ g b/2 at the wall)"
        ),
    }
    return res, shown


def warn_flags(name, flags):
    """Each flag of the analysis on stderr."""
    for fl in flags:
        print(f"{name}: warning: {fl}", file=sys.stderr)


def save_maps(path, probe, box, lay=None):
    """``path`` (.npz): the block maps and series behind the analysis, with the layer
    analysis' arrays where ``lay`` (:func:`slug_analysis`' detail["lay"]) is given."""
    d = {
        "maps": np.asarray(probe.maps),
        "times": np.asarray(probe.times),
        "box": np.asarray(box, float),
        **{k: probe.array(k) for k in ("v_cm", "x_cm", "temperature", "temperature_y")},
    }
    if probe.sblocks is not None and len(probe.sblocks.maps):
        d["stress_maps"] = np.asarray(probe.sblocks.maps)
    if lay:
        d.update(
            {f"layer_{k}": np.asarray(lay[k], float) for k in ("xi", "u", "u_err", "ls", "ls_err", "peaks", "bounds")}
        )
    np.savez_compressed(path, **d)
    return path


class AtomisticContactLine(_GoldWallScene):
    """A driven propane slug between long gold walls (see the module docstring)."""

    name = "atomistic.contact_line"
    description = (
        "a propane slug driven along two long Au(100) walls: flow field, layering and layer "
        "velocities at the contact line, slip length L_s(x) (5.16), shear stress (5.17), θ_D"
    )
    term_kinds = ("lj_molecular", "harmonic_bond", "harmonic_angle", "eam", "body_force")
    tradeoff_time_steps = ("n_relax", "n_spinup", "n_steps")
    tradeoff_knobs = {"dt": "low", "gold": "eam", "r_cut_sigma": "high"}
    tradeoff_metrics = ("wall_speed", "contact_angle_advancing", "slip_length_contact_line", "slip_slope")
    #: read by the analysis alone (``frame analyse OUT --set exclude=1.2``); sigma, eta and rho also set the
    #: drive g, so they are simulation parameters
    analysis_parameters = ("exclude", "dz_theta", "flow_cell", "theta_max")
    #: the plugin tests' tiny slug (frozen gold, ~3 500 particles, 3 300 steps)
    smoke_slow = True  # ~80 s: its own test_contact_line_tiny checks the re-analysis
    smoke_overrides = {
        "width": 3.5,
        "wall_length": 9.0,
        "slug_length": 5.0,
        "n_relax": 300,
        "n_spinup": 1000,
        "n_steps": 2000,
        "blocks": 4,
        "ca": 1.0,
        "stress_every": 40,
        "frame_every": 1000,
    }
    parameters = [p for p in COMMON if p.name != "frame_every"] + [
        Param(
            "surface",
            "dry",
            "",
            "dry gold, or prewet: one flat propane monolayer on both walls, anchored by a held strip opposite the slug",
            kind=str,
            choices=("dry", "prewet"),
        ),
        Param(
            "gold",
            "frozen",
            "",
            "frozen: gold fixed on its fcc sites (3 layers: the 4th is beyond the Au–CH "
            "cut-off), no EAM; eam: 4 layers, EAM, 2 fixed and 2 Langevin (the spec's walls)",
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
        Param("width", 4.0, "nm", "gap b between the Au surface atom planes", low=1.5),
        Param("cells_y", 8, "", "Au(100) surface cells along y (a/√2 = 0.2885 nm each)", low=7, kind=int),
        Param("wall_length", 12.0, "nm", "wall length along x, periodic (rounded to whole cells)", low=5.0),
        Param("slug_length", 6.5, "nm", "length of the liquid slug", low=2.0),
        Param("fixed_length", 2.0, "nm", "prewet: the held strip of the monolayer, opposite the slug", low=0),
        Param("density", 650.0, "kg/m^3", "packing density of the slug (from 0.3 nm off each wall)", low=300, high=800),
        Param(
            "ca",
            0.2,
            "",
            "target capillary number ηU/σ (sets g; the measured U gives the reported Ca; the thesis: 0.186)",
            low=0,
        ),
        Param("slip_guess", 0.5, "nm", "slip length in the estimate that turns ca into g", low=0),
        Param(
            "thermostat",
            "auto",
            "",
            "y_rescale: the propane's y-velocities rescaled to T every segment; none; "
            "auto: y_rescale with frozen gold, none with eam (the gold bath)",
            kind=str,
            choices=("auto", "y_rescale", "none"),
        ),
        Param(
            "segment",
            200,
            "",
            "steps between y-velocity rescalings (the heat of a spreading film on dry gold "
            "warms the liquid by ~10 K in 1 ps at the start)",
            low=10,
            kind=int,
        ),
        params.steps("n_relax", 1500, "Langevin steps without drive (the slug settles, menisci form)", low=0),
        Param(
            "n_spinup",
            5000,
            "",
            "driven steps before sampling (τ_vis = ρb²/(4η) ≈ 7.5 ps at b = 4 nm)",
            low=0,
            kind=int,
        ),
        params.steps("n_steps", 20000, "driven, sampled steps", low=100),
        params.sample_every(10, "sampling interval [steps]"),
        Param(
            "blocks",
            6,
            "",
            "block averages over the production (errors, steadiness; the slug's velocity "
            "decorrelates over ~5 ps: keep blocks longer than that)",
            low=2,
            kind=int,
        ),
        Param("dx_fine", 0.1, "nm", "fine grid along x (density map, layers)", low=0.01),
        Param("dz_fine", 0.025, "nm", "fine grid across the gap", low=0.005),
        Param("flow_cell", 0.4, "nm", "cells of the flow field and of the layer velocities along x", low=0.05),
        Param("dz_theta", 0.1, "nm", "rows of the maps the menisci are read on (the fine rows summed)", low=0.005),
        Param("stress_every", 50, "", "P_xz sampling interval [steps] (0: none)", low=0, kind=int),
        Param("stress_cell", 0.4, "nm", "cells of the P_xz grid", low=0.1),
        Param(
            "exclude",
            0.0,
            "nm",
            "next to each wall left out of the circle fits; 0: the first two adsorbed "
            "layers (to the measured outer boundary of the second), which run ahead as films on dry gold",
            low=0,
        ),
        Param(
            "theta_max",
            150.0,
            "deg",
            "advancing angles above this are flagged: the arc no longer describes the meniscus",
            low=90,
            high=180,
        ),
        Param(
            "sigma",
            SIGMA.value,
            SIGMA.unit,
            "surface tension for Ca (atomistic.propane.slab, plugin README)",
            low=0,
            low_inclusive=False,
        ),
        Param(
            "eta",
            ETA.value,
            ETA.unit,
            "shear viscosity for Ca (atomistic.propane.viscosity)",
            low=0,
            low_inclusive=False,
        ),
        Param("rho", RHO.value, RHO.unit, "liquid density for the drive estimate", low=0, low_inclusive=False),
        params.frame_every(5000, "trajectory frame interval [steps]"),
    ]
    presets = {
        "default": {},
        # thesis 5.3: 132 nm of wall (~156 000 Au with 4 layers), a 40 nm slug (~73 000 molecules dry), b = 20.4
        # nm, Ca = 0.186 (U = 9.8 m/s), EAM gold; ns runs: a GPU or the LAMMPS backend on a cluster
        "paper": {
            "width": 20.4,
            "cells_y": 42,
            "wall_length": 132.0,
            "slug_length": 40.0,
            "gold": "eam",
            "ca": 0.186,
            "n_relax": 20000,
            "n_spinup": 250000,
            "n_steps": 1000000,
            "sample_every": 50,
            "blocks": 10,
            "stress_every": 1000,
            "exclude": 1.2,
            "frame_every": 50000,
            "fixed_length": 3.5,
        },
    }

    @classmethod
    def check(cls, params):
        super().check(params)
        p = params
        if p["width"] <= 2 * p["exclude"] + 4 * p["dz_fine"]:
            raise ValidationError(
                f"{cls.name}: width = {p['width']} nm leaves no rows for the circle fits between "
                f"the excluded layers (exclude = {p['exclude']} nm)"
            )
        if p["flow_cell"] < p["dx_fine"]:
            raise ValidationError(
                f"{cls.name}: flow_cell = {p['flow_cell']} nm is finer than dx_fine = {p['dx_fine']} nm"
            )
        if p["n_steps"] // p["sample_every"] < 2 * p["blocks"]:
            raise ValidationError(
                f"{cls.name}: {p['n_steps'] // p['sample_every']} samples for {p['blocks']} "
                f"blocks: raise n_steps or lower sample_every / blocks"
            )

    # ----------------------------------------------------------- memory
    size_parameters = ("wall_length", "slug_length", "cells_y", "width")

    def memory_counts(self) -> dict:
        """Walls (3 layers frozen, 4 EAM) and slug of :func:`propane_gold_slug` (:func:`slug_counts`)."""
        p = self.params
        layers = 3 if p["gold"] == "frozen" else 4
        return slug_counts(
            p["cells_y"], p["width"], p["wall_length"], p["slug_length"], layers, p["density"], p["surface"] == "prewet"
        )

    def memory_extras(self) -> dict:
        """The probe's block maps (mass and momentum x, z on the fine grid; P_xz on the
        stress grid), at most 2 blocks x ``blocks`` maps each."""
        from frame.memory import map_term

        p = self.params
        layers = 3 if p["gold"] == "frozen" else 4
        Lx = max(1, int(round(p["wall_length"] / au_cell_nm()))) * au_cell_nm()
        H = p["width"] + 2 * (layers - 1) * 0.204 + 0.408
        fine = int(round(Lx / p["dx_fine"])) * int(round(H / p["dz_fine"]))
        out = {"maps": map_term(fine, 2 * p["blocks"], 3, ("dx_fine", "dz_fine"), "raise dx_fine or dz_fine")}
        if p["stress_every"]:
            cells = int(round(Lx / p["stress_cell"])) * int(round(H / p["stress_cell"]))
            out["stress_maps"] = map_term(cells, 2 * p["blocks"], 1, ("stress_cell",), "raise stress_cell")
        return out

    # ----------------------------------------------------------- build
    def build_system(self):
        p = self.params
        frozen = p["gold"] == "frozen"
        asm = propane_gold_slug(
            cells_y=p["cells_y"],
            b=p["width"],
            wall_length=p["wall_length"],
            slug_length=p["slug_length"],
            density=p["density"],
            prewet=p["surface"] == "prewet",
            fixed_length=p["fixed_length"],
            seed=p["seed"],
            layers=3 if frozen else 4,
            fixed_layers=3 if frozen else 2,
        )
        self._asm = asm
        s = to_system(asm, temperature=p["temperature"], seed=p["seed"])
        self.add_frozen_group(s)
        s.groups["held"] = np.union1d(s.group("au_fixed"), s.group("propane_fixed")).astype(int)
        s.groups["driven"] = np.setdiff1d(s.group("propane"), s.group("propane_fixed"))
        return s

    def acceleration(self, ca: float | None = None) -> float:
        """g [nm/ps²] for the target ``ca`` (the module docstring's estimate); it
        becomes :attr:`target_ca`."""
        p = self.params
        ca = p["ca"] if ca is None else ca
        self.target_ca = float(ca)
        sig, eta, rho = p["sigma"] * 1e-3, p["eta"] * 1e-3, p["rho"]
        u = ca * sig / eta
        bh = (p["width"] - 2 * FIRST_LAYER_NM) * 1e-9
        g = 12 * eta * u / (rho * bh**2 * (1 + 6 * p["slip_guess"] * 1e-9 / bh))
        return g / M_S2_PER_NM_PS2

    def forcefield(self, g: float):
        ff = self.gold_forcefield()
        if g:
            ff = frame.ForceField(list(ff.terms) + [body_force_term("x", g=g, groups=("driven",), name="drive")])
        return ff

    @property
    def y_rescale(self) -> bool:
        t = self.params["thermostat"]
        return t == "y_rescale" or (t == "auto" and self.params["gold"] == "frozen")

    def driven_run(self, system, g, n_steps, observables, progress, label, traj=None):
        """``n_steps`` driven steps in segments, the y-velocities rescaled after each
        (thermostat); ``traj``: trajectory keywords of the Simulation; returns
        (system, performance)."""
        p = self.params
        sim = frame.Simulation(
            system,
            self.forcefield(g),
            self.production_integrator(),
            backend=self.make_backend(),
            observables=observables,
            progress=progress,
            label=label,
            **(traj or {}),
        )
        try:
            mob = np.setdiff1d(system.group("propane"), system.group(self.held))
            done = 0
            while done < n_steps:
                k = min(p["segment"], n_steps - done)
                sim.run(k)
                done += k
                if self.y_rescale:
                    rescale_velocities_y(sim.engine, mob, system.masses, self.kT)
            return sim.to_system(), sim.performance()
        finally:
            sim.close()

    def relax(self, progress, label):
        """The slug built and Langevin-relaxed without drive: (system, performance)."""
        p = self.params
        system, perf = self.prepare(
            self.build_system(),
            self.forcefield(0.0),
            p["n_relax"],
            progress,
            f"{label}: relax",
            group="all",
            fixed=self.held,
        )
        system.step, system.time = 0, 0.0
        return system, perf

    def run_at(self, g, traj, progress, label, with_stress=True, system=None):
        """Spin up and sample one driven slug (from ``system``, else a relaxed new
        one): (probe, system, performance)."""
        p = self.params
        perf_relax = {}
        if system is None:
            system, perf_relax = self.relax(progress, label)
        if p["n_spinup"]:
            system, perf_spin = self.driven_run(system, g, p["n_spinup"], [], progress, f"{label}: spin-up")
        else:
            perf_spin = {}
        L = system.box.lengths
        nb = (int(round(L[0] / p["dx_fine"])), int(round(L[2] / p["dz_fine"])))
        n_samples = p["n_steps"] // p["sample_every"]
        stress = None
        if with_stress and p["stress_every"]:
            k = max(1, p["stress_every"] // p["sample_every"])
            stress = LocalStress(
                p["stress_every"],
                bins=(int(round(L[0] / p["stress_cell"])), int(round(L[2] / p["stress_cell"]))),
                component=(0, 2),
                r_cut_sigma=p["r_cut_sigma"],
                gold=True,
            )
            n_st = (n_samples + k - 1) // k
            probe = SlugProbe(
                p["sample_every"], L, nb, max(1, n_samples // p["blocks"]), stress, k, max(1, n_st // p["blocks"])
            )
        else:
            probe = SlugProbe(p["sample_every"], L, nb, max(1, n_samples // p["blocks"]))
        system, perf = self.driven_run(system, g, p["n_steps"], [probe], progress, f"{label}: production", traj)
        return probe, system, {"relax": perf_relax, "spinup": perf_spin, "production": perf}

    def slug_geometry(self, system, g) -> dict:
        """What the analysis needs of the simulation besides the probe: the box, the
        surface atom planes, the drive g and the target Ca that set it."""
        return {
            "box": [float(v) for v in system.box.lengths],
            "surface_z": [float(v) for v in self._asm.info["surface_z"]],
            "drive_acceleration": float(g),
            "target_ca": self.target_ca,
        }

    def simulate(self, out, progress) -> frame.RunData:
        """Relax, spin up and sample the driven slug; keep the probe (block maps, series,
        P_xz maps) and the geometry."""
        g = self.acceleration()
        probe, system, perf = self.run_at(g, self.trajectory(out), progress, "contact line")
        data = frame.RunData(meta=self.slug_geometry(system, g), performance=perf, files=self.files(out))
        data.add_observable(probe, "slug")
        return data

    @classmethod
    def analyse(cls, params, data) -> dict:
        """:func:`slug_analysis` of the stored probe, and the production's cost per ps."""
        res, _ = slug_analysis(params, data.observable("slug"), data.meta, name=cls.name)
        warn_flags(cls.name, res["flags"].value)
        wall = data.performance["production"].get("wall_seconds")
        if wall:
            res["cost_wall_seconds_per_ps"] = Result(
                float(wall) / (params["n_steps"] * params["dt"] * 1e-3), None, "s/ps", "production (driven, sampled)"
            )
        return res

    @classmethod
    def plot(cls, params, data, results, out):
        """The density and flow fields, the layers (velocities, L_s against (5.16), P_xz),
        and contact_line_maps.npz (the block maps with the layer analysis' arrays)."""
        probe = data.observable("slug")
        _, detail = slug_analysis(params, probe, data.meta, name=cls.name)
        return {
            "fields": plot_fields(params, results, detail, os.path.join(out, "contact_line_fields.png")),
            "layers": plot_layers(results, detail, os.path.join(out, "contact_line_layers.png")),
            "maps": save_maps(os.path.join(out, "contact_line_maps.npz"), probe, data.meta["box"], detail["lay"]),
        }


# ------------------------------------------------------------------ plots
def plot_fields(params, results, detail, path):
    """contact_line_fields.png: the rest-frame density map with the fitted menisci, and
    the flow field on ``flow_cell`` cells over it."""
    plt = pyplot()

    mp = detail["maps"]
    xi, z = mp["xi"], mp["z"]
    fig, ax = plt.subplots(2, 1, figsize=(11, 7.5), sharex=True)
    ext = (xi[0] - 0.5 * (xi[1] - xi[0]), xi[-1] + 0.5 * (xi[1] - xi[0]), 0, z[-1] + 0.5 * (z[1] - z[0]))
    vmax = 2.5 * results["liquid_density_middle"].value
    ax[0].imshow(mp["rho"], origin="lower", extent=ext, aspect="auto", cmap="viridis", vmin=0, vmax=vmax)
    ax[0].set_ylabel("z [nm]")
    ax[0].set_title(
        f"density on {params['dx_fine']:g} × {params['dz_fine']:g} nm bins (rest frame; "
        f"{params['surface']} gold, Ca = {results['capillary_number'].value:.3f})",
        fontsize=10,
    )
    for (xa, za), c in zip(mp["pts"], ("C3", "C1")):
        ok = np.isfinite(xa)
        ax[0].plot(xa[ok], za[ok], ".", color=c, ms=3)
    ax[1].imshow(mp["rho"], origin="lower", extent=ext, aspect="auto", cmap="Greys", vmin=0, vmax=vmax, alpha=0.5)
    _plot_flow(ax[1], mp, params["flow_cell"])
    ax[1].set_title(
        f"flow field on {params['flow_cell']:g} nm cells, rest frame (U = {results['wall_speed'].value:.1f} m/s)",
        fontsize=10,
    )
    write_figure(fig, path)
    return path


def _plot_flow(ax, mp, flow_cell):
    """Arrows of the rest-frame velocity on ``flow_cell`` cells holding a tenth of the
    densest cell's mass, and the surface planes."""
    xi, z = mp["xi"], mp["z"]
    px, pz, mm = mp["flow"]
    fz = max(1, int(round(flow_cell / (z[1] - z[0]))))
    f = mp["f"]
    Mx = rebin_x(rebin_x(mm, f).T, fz).T
    Px = rebin_x(rebin_x(px, f).T, fz).T
    Pz = rebin_x(rebin_x(pz, f).T, fz).T
    xq = rebin_x(xi[None, :], f)[0] / f
    zq = rebin_x(z[None, :], fz)[0] / fz
    with np.errstate(invalid="ignore", divide="ignore"):
        ok = Mx > 0.1 * np.nanmax(Mx)
        U_ = np.where(ok, Px / Mx, np.nan)
        W_ = np.where(ok, Pz / Mx, np.nan)
    X, Z = np.meshgrid(xq, zq)
    scale = max(np.nanmax(np.hypot(U_, W_)), 1e-12) / (0.9 * flow_cell)
    ax.quiver(X, Z, U_, W_, color="C0", angles="xy", scale_units="xy", scale=scale, width=0.002)
    for zs in mp["surf"]:
        ax.axhline(zs, color="goldenrod", lw=1.5)
    ax.set_xlabel("ξ = x − x_cm [nm] (drive → +x; walls move at −U in this frame)")
    ax.set_ylabel("z [nm]")


def plot_layers(results, detail, path):
    """contact_line_layers.png: the layer velocities against ξ, L_s(ξ − ξ_CL) against the
    (5.16) fit, and the P_xz map (5.17) where it was sampled."""
    plt = pyplot()

    ly = detail["lay"]
    fig, ax = plt.subplots(1, 3, figsize=(16, 4.4))
    for k in range(3):
        ax[0].errorbar(
            ly["xi"],
            ly["u"][k] * NM_PER_PS,
            ly["u_err"][k] * NM_PER_PS,
            fmt="o-",
            ms=3,
            label=f"layer {k + 1} (d = {ly['peaks'][k]:.2f} nm)",
        )
    ax[0].axhline(ly["U"] * NM_PER_PS, color="0.4", ls=":", label="slug U")
    ax[0].axvline(ly["xi_cl"], color="C3", lw=0.8, label="advancing contact line")
    ax[0].set_xlabel("ξ [nm]")
    ax[0].set_ylabel("u_x [m/s] (walls' frame)")
    ax[0].legend(fontsize=7)
    _plot_slip(ax[1], ly)
    if "stress" in detail:
        _plot_stress(fig, ax[2], detail["stress"], detail["maps"]["surf"], results["shear_stress_estimate"].value)
    else:
        ax[2].axis("off")
    write_figure(fig, path)
    return path


def _plot_slip(ax, ly):
    """L_s(ξ − ξ_CL) of every cell, the fitted ones, and the (5.16) line."""
    ok = ly["fit"]
    ax.errorbar(ly["xi"] - ly["xi_cl"], ly["ls"], ly["ls_err"], fmt="o", ms=3, color="0.6")
    ax.errorbar(
        (ly["xi"] - ly["xi_cl"])[ok], ly["ls"][ok], ly["ls_err"][ok], fmt="o", ms=4, color="C0", label="fitted cells"
    )
    if ly["slip"] is not None:
        s = ly["slip"]
        xx = np.linspace(np.min((ly["xi"] - ly["xi_cl"])[ok]), 0, 50)
        ax.plot(
            xx,
            np.maximum(s.m_l * xx + s.ls0 * 1e9, 0),
            "C3-",
            label=f"(5.16): L_s(0) = {s.ls0 * 1e9:.2f} ± {s.ls0_error * 1e9:.2f} nm, "
            f"m_L = {s.m_l:.2f} ± {s.m_l_error:.2f}",
        )
    ax.set_ylim(-2, 8)
    ax.set_xlabel("ξ − ξ_CL [nm]")
    ax.set_ylabel("L_s [nm] (layers 2, 3)")
    ax.legend(fontsize=7)


def _plot_stress(fig, ax, st, surf, est):
    """The mean P_xz map (5.17), the colour range ±3 × the estimate 2Uη/d_L."""
    x_ = st["x"]
    ext = (
        x_[0] - 0.5 * (x_[1] - x_[0]),
        x_[-1] + 0.5 * (x_[1] - x_[0]),
        0,
        st["z"][-1] + 0.5 * (st["z"][1] - st["z"][0]),
    )
    im = ax.imshow(
        st["S"], origin="lower", aspect="auto", cmap="RdBu_r", extent=ext, vmin=-3 * abs(est), vmax=3 * abs(est)
    )
    fig.colorbar(im, ax=ax, label="P_xz [MPa]")
    for zs in surf:
        ax.axhline(zs, color="goldenrod", lw=1)
    ax.set_xlabel("ξ [nm]")
    ax.set_ylabel("z [nm]")
    ax.set_title("virial shear stress (5.17)", fontsize=10)
