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


def fit_symmetric_meniscus(x, z, z_centre):
    """Least-squares circular arc through interface points (x_i, z_i), symmetric
    about the plane z = ``z_centre`` (a meniscus in a symmetric slit), in the
    curvature form

        x(w) = x_apex + (1 − √(1 − κ² w²))/κ,   w = z − z_centre,

    smooth through κ = 0 (a flat interface), so that nearly flat and noisy
    interfaces fit without the runaway radius of a free circle. κ > 0: the
    interface bulges towards −x (the contact lines lead at larger x). Returns
    (x_apex, κ); |κ| is bounded by 1/max|w| (the arc spans the points).

    >>> import numpy as np
    >>> w = np.linspace(-1.5, 1.5, 13); x = 2.0 + (1 - np.sqrt(1 - (0.4 * w) ** 2)) / 0.4
    >>> [round(v, 6) for v in fit_symmetric_meniscus(x, w + 3.0, 3.0)]
    [2.0, 0.4]
    """
    x = np.asarray(x, float)
    w = np.asarray(z, float) - float(z_centre)
    ok = np.isfinite(x) & np.isfinite(w)
    x, w = x[ok], w[ok]
    if len(x) < 3:
        raise ValidationError(f"fit_symmetric_meniscus: needs at least 3 interface points, got {len(x)}")
    from scipy.optimize import least_squares

    wmax = float(np.max(np.abs(w))) or 1.0
    kmax = (1.0 - 1e-9) / wmax

    def arc(p):
        k = p[1]
        if abs(k) < 1e-12:
            return p[0] + 0.5 * k * w * w
        return p[0] + (1.0 - np.sqrt(np.maximum(1.0 - (k * w) ** 2, 0.0))) / k

    # start from the parabola x = x0 + κ w²/2 (linear least squares)
    A = np.vstack([np.ones_like(w), 0.5 * w * w]).T
    (x0, k0), *_ = np.linalg.lstsq(A, x, rcond=None)
    k0 = float(np.clip(k0, -0.9 * kmax, 0.9 * kmax))
    sol = least_squares(lambda p: arc(p) - x, [float(x0), k0], bounds=([-np.inf, -kmax], [np.inf, kmax]))
    return float(sol.x[0]), float(sol.x[1])


def symmetric_contact_angle(kappa, half_width):
    """θ [deg] where the symmetric arc of curvature κ (:func:`fit_symmetric_meniscus`)
    meets walls at w = ± ``half_width``, through the liquid on the −x side:
    cos θ = κ·half_width (0° where the arc turns parallel to the walls before
    reaching them, κ·half_width ≥ 1; 180° for ≤ −1)."""
    return float(np.degrees(np.arccos(np.clip(kappa * half_width, -1.0, 1.0))))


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


def equimolar_positions(density, x_centres, rho_liquid, x_start, x_end=None):
    """For each row of ``density`` (slices × bins along x), the equimolar (Gibbs)
    dividing surface between ``x_start`` (inside the liquid) and ``x_end``
    (beyond the interface, in the vapour; default the last bin): the x where a
    step from ``rho_liquid`` to 0 holds the same amount,

        x_i = x_start + ∫_{x_start}^{x_end} ρ(x)/ρ_l dx   (bins summed, edges exact).

    ``rho_liquid``: a number, one value per row, or one per row and bin (rows ×
    bins: a liquid whose density changes along x, e.g. layered inside a slit
    and bulk before it); the liquid check uses its value at ``x_start``.

    For an interface symmetric about its midpoint (tanh) it is the 50 %-density
    crossing, but it averages the noise of every bin instead of reading one
    crossing, so block-averaged molecular maps give usable interfaces. NaN
    where the row holds no liquid at ``x_start`` (the mean of the 5 bins up to it
    below half of ``rho_liquid``).
    The liquid between x_start and the interface counts at its own density:
    a liquid 2 % denser than ``rho_liquid`` over 3 units moves x_i by 0.06.

    >>> import numpy as np
    >>> x = np.arange(0.05, 10, 0.1); rho = 0.5 * (1 - np.tanh((x - 4.0) / 0.3))
    >>> round(float(equimolar_positions(rho[None, :], x, 1.0, 1.0)[0]), 6)
    4.0
    """
    density = np.atleast_2d(np.asarray(density, float))
    xc = np.asarray(x_centres, float)
    ref = np.asarray(rho_liquid, float)
    ref = ref[:, None] if ref.ndim == 1 else ref
    ref = np.broadcast_to(ref, density.shape)
    if not np.all(ref > 0):
        raise ValidationError("equimolar_positions: rho_liquid must be > 0 everywhere")
    x_end = float(xc[-1] + 0.5 * (xc[-1] - xc[-2])) if x_end is None else float(x_end)
    edges = np.concatenate(
        [[xc[0] - 0.5 * (xc[1] - xc[0])], 0.5 * (xc[1:] + xc[:-1]), [xc[-1] + 0.5 * (xc[-1] - xc[-2])]]
    )
    lo = np.clip(edges[:-1], x_start, x_end)
    hi = np.clip(edges[1:], x_start, x_end)
    w = np.maximum(hi - lo, 0.0)  # each bin's length inside [x_start, x_end]
    i0 = min(int(np.searchsorted(xc, x_start)), len(xc) - 1)
    out = x_start + (density / ref * w[None, :]).sum(1)
    here = density[:, max(i0 - 4, 0) : i0 + 1].mean(1)  # the liquid check over 5 bins: noise-robust
    out[here < 0.5 * ref[:, i0]] = np.nan
    return out
