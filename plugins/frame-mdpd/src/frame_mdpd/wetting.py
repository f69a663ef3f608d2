"""Static wetting analysis (thesis 4.2, spec/mdpd.md section 4): the two routes
to the equilibrium contact angle θ₀.

**Young** (4.17): γ_sv − γ_sl = γ_lv cos θ₀, the tensions from integrals of the
pressure-tensor anisotropy (4.15) γ = ∫ (p_N − p_T) dz across each interface,
the external-potential term φ (4.16) of the wall confinement included (it is
that term's per-particle virial).

**Meniscus fit** (Fig. 4.4): the time-averaged liquid density in slices parallel
to the meniscus' axis, each slice's interface at half the bulk density, a circle
fitted to the interface points away from the walls, and θ₀ where the circle
meets the nominal interface z_int.

All lengths [r_c], tensions [k_BT/r_c²], angles [deg].

Example (a circle of radius 5 centred 3 r_c beyond a meniscus in a channel
-4 < z < 4, liquid on the −x side):

>>> import numpy as np
>>> z = np.linspace(-3, 3, 13); x = 3.0 - np.sqrt(25 - z ** 2)
>>> xc, zc, R = fit_circle(x, z)
>>> round(float(circle_contact_angle(xc, zc, R, 4.0, x)), 3)   # arccos(4/5)
36.87
"""
from __future__ import annotations

import numpy as np

from frame import ValidationError


def fit_circle(x, z):
    """Least-squares circle through points (x_i, z_i): the algebraic (Kåsa) fit
    as the start, refined by minimising the geometric distances Σ (|p_i − c| − R)².
    Returns (x_c, z_c, R)."""
    x = np.asarray(x, float)
    z = np.asarray(z, float)
    ok = np.isfinite(x) & np.isfinite(z)
    x, z = x[ok], z[ok]
    if len(x) < 3:
        raise ValidationError(f"fit_circle: needs at least 3 interface points, got {len(x)}")
    A = np.vstack([2 * x, 2 * z, np.ones_like(x)]).T
    (a, b, c), *_ = np.linalg.lstsq(A, x * x + z * z, rcond=None)
    R0 = np.sqrt(max(c + a * a + b * b, 1e-12))
    from scipy.optimize import least_squares

    def res(p):
        return np.hypot(x - p[0], z - p[1]) - p[2]
    # a nearly flat interface has a huge radius: scale the problem by it
    sol = least_squares(res, [a, b, R0], x_scale=[max(R0, 1.0)] * 3)
    xc, zc, R = sol.x
    return float(xc), float(zc), float(abs(R))


def circle_contact_angle(xc, zc, R, z_wall, x_points, liquid_side=-1):
    """θ₀ [deg] where the circle (x_c, z_c, R) meets the wall plane z = z_wall,
    measured through the liquid, which lies on the ``liquid_side`` (−1: smaller x)
    of the interface points ``x_points``. With s = sign(mean x_points − x_c) (which
    arc of the circle the interface is) and a = z_wall − z_c, the interface's slope
    at the wall gives cos θ₀ = s·liquid_side·|a|/R (θ₀ < 90° when the liquid climbs
    the walls). A circle that does not reach the wall (|a| > R: the interface
    turns parallel to the wall before it, as in complete wetting) gives 0 or 180."""
    a = abs(z_wall - zc)
    s = np.sign(np.nanmean(np.asarray(x_points, float)) - xc) or 1.0
    return float(np.degrees(np.arccos(np.clip(s * liquid_side * min(a / R, 1.0), -1.0, 1.0))))


def interface_positions(density, x_centres, level, x_start):
    """For each row of ``density`` (slices × bins along x), the x where the
    density first falls below ``level`` going from ``x_start`` (inside the
    liquid) towards larger x, linearly interpolated between bin centres; NaN
    where the slice holds no liquid at x_start or never falls below."""
    density = np.atleast_2d(np.asarray(density, float))
    xc = np.asarray(x_centres, float)
    i0 = int(np.searchsorted(xc, x_start))
    out = np.full(density.shape[0], np.nan)
    for k, row in enumerate(density):
        if i0 >= len(xc) or row[i0] < level:
            continue
        below = np.flatnonzero(row[i0:] < level)
        if not len(below):
            continue
        j = i0 + below[0]
        r0, r1 = row[j - 1], row[j]
        out[k] = xc[j - 1] + (r0 - level) / (r0 - r1) * (xc[j] - xc[j - 1])
    return out


def young_angle(gamma_sv, gamma_sl, gamma_lv, errors=(0.0, 0.0, 0.0)):
    """θ₀ [deg] by Young (4.17), cos θ₀ = (γ_sv − γ_sl)/γ_lv, with its error by
    propagation (errors of γ_sv, γ_sl, γ_lv independent). cos θ₀ ≥ 1 (spreading
    coefficient S = γ_sv − γ_sl − γ_lv ≥ 0) is complete wetting: θ₀ = 0.
    Returns (θ₀, error, cos θ₀, error of cos θ₀)."""
    if not gamma_lv > 0:
        raise ValidationError(f"young_angle: gamma_lv must be positive, got {gamma_lv}")
    e_sv, e_sl, e_lv = errors
    c = (gamma_sv - gamma_sl) / gamma_lv
    ce = float(np.sqrt(e_sv ** 2 + e_sl ** 2 + (c * e_lv) ** 2) / gamma_lv)
    if c >= 1.0:
        return 0.0, float(np.degrees(np.arccos(max(1.0 - ce, -1.0)))), float(c), ce
    if c <= -1.0:
        return 180.0, float(180.0 - np.degrees(np.arccos(min(-1.0 + ce, 1.0)))), float(c), ce
    th = float(np.degrees(np.arccos(c)))
    return th, float(np.degrees(ce / np.sqrt(1 - c * c))), float(c), ce
