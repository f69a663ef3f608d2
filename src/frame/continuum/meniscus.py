"""Meniscus geometry shared by the wetting scenes of every scale (MDPD, atomistic):
interface points at a density level, the circle through them, and the angle where
that circle meets a wall (thesis Fig. 4.4; the apparent dynamic angle of 4.3, 5.2,
5.4). Unit-agnostic; angles in degrees.

Example (a circle of radius 5 centred 3 units beyond a meniscus in a channel
-4 < z < 4, liquid on the −x side):

>>> import numpy as np
>>> z = np.linspace(-3, 3, 13); x = 3.0 - np.sqrt(25 - z ** 2)
>>> xc, zc, R = fit_circle(x, z)
>>> round(float(circle_contact_angle(xc, zc, R, 4.0, x)), 3)   # arccos(4/5)
36.87
"""
from __future__ import annotations

import numpy as np

from ..errors import ValidationError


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
