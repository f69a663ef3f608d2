"""Meniscus shape from the lubrication equation with slip, a moving monolayer
and a structural disjoining pressure (thesis 5.4, equations 5.19–5.28).

Frame and sign conventions (those of the thesis): the meniscus is at rest,
the wall moves at speed U, Ca = eta U / sigma > 0 for an advancing meniscus
(imbibition). x runs along the wall from the contact-line region into the
liquid, h(x) is the distance of the liquid–vapour interface from the wall,
rising from the wall to the slit centre h = b/2 (the meniscus bottom, where
the interface is perpendicular to the wall). A monolayer of thickness h_M
moves at U_M (Ca_M = eta U_M / sigma). Then (5.20–5.22, 5.27)

    3 (Ca h - Ca_M h_M) / h^3 = (p'/sigma) (1 + 3 L_s(x)/h),
    p = sigma kappa + Pi_s(h),   kappa = -h'' / (1 + h'^2)^(3/2).

The solver works in arc length s with the tangent angle phi (h' = tan phi):
x' = cos phi, h' = sin phi, phi' = -kappa and
kappa' = cos phi * 3 (Ca h - Ca_M h_M) / (h^2 (h + 3 L_s)) - sin phi Pi_s'(h)/sigma,
so that the vertical interface at the meniscus bottom is regular.

Apparent angle: the circle through the meniscus bottom with the bottom's
curvature meets the wall at theta_app with cos(theta_app) = -kappa_bottom b/2
(for a static meniscus this is exactly the contact angle of the circle).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import integrate, optimize, special

from ._util import finite, finite_array, positive

__all__ = [
    "MeniscusResult",
    "GapScanResult",
    "LayeredProfile",
    "DisjoiningPressureResult",
    "solve_meniscus",
    "scan_gap_widths",
    "thin_film_profile",
    "similarity_profile",
    "similarity_scales",
    "fermi_step",
    "fit_layered_profile",
    "disjoining_pressure_from_profile",
    "static_meniscus_angle",
]


# --------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------


def fermi_step(h, h0: float, width: float):
    """Smooth step 1/(1 + exp(-(h - h0)/width)) rising from 0 to 1 at h0 [m]
    (a Fermi function; width [m] > 0). Overflow-safe (scipy.special.expit).

    >>> fermi_step(1.0, 1.0, 0.1)
    0.5
    """
    width = positive(width, "width")
    out = special.expit((np.asarray(h, dtype=float) - float(h0)) / width)
    return out if np.ndim(h) else float(out)


def _slip_function(slip) -> Callable[[float], float]:
    if callable(slip):
        return slip
    val = positive(slip, "slip", allow_zero=True)
    return lambda x: val


def _derivative_function(pi_s, dpi_dh, scale: float):
    if pi_s is None:
        return None
    if dpi_dh is not None:
        return dpi_dh
    step = 1e-4 * scale

    def deriv(h):
        return (float(pi_s(h + step)) - float(pi_s(h - step))) / (2.0 * step)

    return deriv


def static_meniscus_angle(b: float, h_sp: float, m_sp: float) -> float:
    """Contact angle [rad] of the static circular meniscus (Ca = 0, Pi_s = 0)
    that passes through h_SP [m] with slope m_SP and is perpendicular to the
    wall at the slit centre b/2: cos(theta) = b cos(phi_SP) / (b - 2 h_SP).

    >>> round(math.degrees(static_meniscus_angle(2.0, 0.0, 1.0)), 9)
    45.0
    """
    b = positive(b, "b")
    h_sp = positive(h_sp, "h_sp", allow_zero=True)
    if 2.0 * h_sp >= b:
        raise ValueError("h_sp must be below the slit centre b/2")
    phi = math.atan(finite(m_sp, "m_sp"))
    c = b * math.cos(phi) / (b - 2.0 * h_sp)
    if c > 1.0:
        raise ValueError("no circular meniscus through (h_sp, m_sp): slope too small for this gap")
    return math.acos(c)


# --------------------------------------------------------------------------
# shooting solver
# --------------------------------------------------------------------------


@dataclass
class MeniscusResult:
    """Meniscus profile from :func:`solve_meniscus`.

    s, x, h [m] arc length, position along the wall (x = 0 at the start
    point h_SP, > 0 into the liquid) and height; phi [rad] tangent angle
    (h' = tan phi); kappa [1/m] curvature (5.22); index ``i_sp`` of the start
    point. theta_app [rad] apparent angle (bottom-curvature circle);
    theta_end [rad] the angle phi where the extrapolation toward the wall
    stopped, at height h_end [m]; x_contact [m] the contact line obtained by
    extending the profile from there with a straight line (from the tangent
    at h_SP if the profile flattens into a film); x_bottom [m] the
    meniscus bottom (align the profile with measurements there); kappa_sp
    [1/m] the shot curvature at h_SP; ``message`` notes.
    """

    s: np.ndarray
    x: np.ndarray
    h: np.ndarray
    phi: np.ndarray
    kappa: np.ndarray
    i_sp: int
    theta_app: float
    theta_end: float
    h_end: float
    x_contact: float
    x_bottom: float
    kappa_sp: float
    b: float
    ca: float
    iterations: int
    message: str = ""


class _Model:
    def __init__(self, ca, ca_m, h_m, slip, dpi, sigma, scale):
        self.ca = ca
        self.ca_m = ca_m
        self.hm = h_m / scale
        self.slip = slip
        self.dpi = dpi
        self.sigma = sigma
        self.scale = scale

    def rhs(self, s, y):
        x, h, phi, k = y
        if h <= 0.0:
            h = 1e-12
        ls = float(self.slip(x * self.scale)) / self.scale
        visc = 3.0 * (self.ca * h - self.ca_m * self.hm) / (h * h * (h + 3.0 * ls))
        dk = math.cos(phi) * visc
        if self.dpi is not None:
            dk -= math.sin(phi) * self.scale**2 * float(self.dpi(h * self.scale)) / self.sigma
        return [math.cos(phi), math.sin(phi), -k, dk]


def _shoot(model: _Model, u: float, hb: float, s_max: float, rtol: float, dense: bool = False):
    """Integrate outward from (0, 1, phi_sp, -u); returns (miss, sol, kind)."""

    def ev_bottom(s, y):
        return y[1] - hb

    ev_bottom.terminal = True
    ev_bottom.direction = 1

    def ev_over(s, y):
        return y[2] - math.pi

    ev_over.terminal = True

    def ev_flat(s, y):
        return y[2]

    ev_flat.terminal = True
    ev_flat.direction = -1

    def ev_wall(s, y):
        return y[1] - 1e-6

    ev_wall.terminal = True
    ev_wall.direction = -1

    sol = integrate.solve_ivp(
        model.rhs,
        (0.0, s_max),
        model.y0(u),
        method="DOP853",
        rtol=rtol,
        atol=rtol * 1e-3,
        events=[ev_bottom, ev_over, ev_flat, ev_wall],
        dense_output=dense,
    )
    if sol.status == -1:
        raise RuntimeError(f"solve_meniscus: integration failed: {sol.message}")
    if sol.t_events[0].size:
        ye = sol.y_events[0][0]
        return ye[2] - math.pi / 2.0, sol, "bottom"
    if sol.t_events[1].size:
        return math.pi / 2.0, sol, "overturned"
    if sol.t_events[2].size or sol.t_events[3].size:
        return -math.pi / 2.0, sol, "flat"
    return float(sol.y[2, -1]) - math.pi / 2.0, sol, "arc limit"


def solve_meniscus(
    ca: float,
    b: float,
    h_sp: float,
    m_sp: float,
    ca_m: float = 0.0,
    h_m: float = 0.0,
    slip=0.0,
    pi_s: Callable[[float], float] | None = None,
    dpi_dh: Callable[[float], float] | None = None,
    sigma: float | None = None,
    h_stop: float | None = None,
    rtol: float = 1e-10,
    n_points: int = 1500,
) -> MeniscusResult:
    """Shoot the lubrication equation (5.20–5.22, 5.27) from (h_SP, m_SP) into
    the meniscus bottom and extrapolate the profile toward the wall.

    The unknown curvature at h_SP is found (Brent's method) such that the
    interface is perpendicular to the wall exactly at the slit centre h = b/2.
    From the start point the same solution is then integrated backward
    toward the wall down to h_stop (default max(h_M, h_SP/20)).

    Parameters
    ----------
    ca : wall capillary number Ca = eta U/sigma [-] (> 0 advancing).
    b : slit width [m]; h_sp : start height [m] (thesis 2.2 nm);
    m_sp : slope dh/dx at h_SP [-] (thesis Table 5.2).
    ca_m, h_m : monolayer capillary number [-] and thickness [m] (5.20).
    slip : Navier slip length L_s [m], constant or callable L_s(x) with x
        [m] measured from the start point (x > 0 into the liquid).
    pi_s : structural disjoining pressure Pi_s(h) [Pa] (callable) or None;
        needs ``sigma`` [N/m]; dpi_dh optional derivative [Pa/m] (else
        central differences).
    rtol : relative tolerance of the ODE integration.

    Returns a :class:`MeniscusResult`; raises ValueError for invalid input
    or when no meniscus through (h_SP, m_SP) reaches the centre.

    >>> r = solve_meniscus(0.0, b=20e-9, h_sp=2e-9, m_sp=1.0)
    >>> round(math.degrees(r.theta_app), 6) == round(math.degrees(static_meniscus_angle(20e-9, 2e-9, 1.0)), 6)
    True
    """
    ca = finite(ca, "ca")
    ca_m = finite(ca_m, "ca_m")
    b = positive(b, "b")
    h_sp = positive(h_sp, "h_sp")
    m_sp = finite(m_sp, "m_sp")
    h_m = positive(h_m, "h_m", allow_zero=True)
    if m_sp <= 0:
        raise ValueError("m_sp must be > 0 (h rising from the wall into the liquid)")
    if 2.0 * h_sp >= b:
        raise ValueError(f"h_sp = {h_sp:g} must lie below the slit centre b/2 = {b / 2:g}")
    if h_m >= h_sp:
        raise ValueError("h_m must be smaller than h_sp")
    if pi_s is not None:
        if sigma is None:
            raise ValueError("pi_s needs the surface tension sigma [N/m]")
        sigma = positive(sigma, "sigma")
    if n_points < 50:
        raise ValueError("n_points must be >= 50")
    scale = h_sp
    slip_f = _slip_function(slip)
    l0 = float(slip_f(0.0))
    if not math.isfinite(l0) or l0 < 0:
        raise ValueError("slip length must be finite and >= 0")
    model = _Model(ca, ca_m, h_m, slip_f, _derivative_function(pi_s, dpi_dh, scale), sigma, scale)
    phi_sp = math.atan(m_sp)
    model.y0 = lambda u: [0.0, 1.0, phi_sp, -u]
    hb = 0.5 * b / scale
    s_max = 20.0 * hb + 50.0

    u_static = math.cos(phi_sp) / (hb - 1.0)
    count = [0]

    def f(u):
        count[0] += 1
        return _shoot(model, u, hb, s_max, rtol)[0]

    lo, hi = 0.0, 2.0 * u_static + 1.0 / hb
    f_lo, f_hi = f(lo), f(hi)
    step = u_static + 1.0 / hb
    for _ in range(200):
        if f_lo < 0:
            break
        lo -= step
        step *= 2.0
        f_lo = f(lo)
    else:
        raise ValueError("solve_meniscus: could not bracket the start curvature (lower side)")
    for _ in range(200):
        if f_hi > 0:
            break
        lo, f_lo = hi, f_hi
        hi *= 2.0
        f_hi = f(hi)
    else:
        raise ValueError("solve_meniscus: could not bracket the start curvature (upper side)")
    u_star = optimize.brentq(f, lo, hi, xtol=1e-14 * max(abs(hi), 1e-300), rtol=4e-15, maxiter=200)
    miss, sol, kind = _shoot(model, u_star, hb, s_max, rtol, dense=True)
    messages: list[str] = []
    if kind != "bottom" or abs(miss) > 1e-5:
        raise ValueError(
            f"solve_meniscus: no meniscus through h_sp={h_sp:g}, m_sp={m_sp:g} reaches the centre "
            f"perpendicularly (ended: {kind}, angle miss {miss:.3g} rad)"
        )
    s_end = float(sol.t_events[0][0])
    y_end = sol.y_events[0][0]
    cos_app = -y_end[3] * hb
    if cos_app > 1.0 or cos_app < -1.0:
        messages.append(f"bottom circle does not meet the wall (cos theta_app = {cos_app:.4g}); clipped")
        cos_app = min(1.0, max(-1.0, cos_app))
    theta_app = math.acos(cos_app)

    # outward part on a grid dense at both ends
    q = np.linspace(0.0, 1.0, n_points)
    s_out = np.unique(np.concatenate([s_end * q, s_end * q**3, s_end * (1 - (1 - q) ** 3)]))
    y_out = sol.sol(s_out)

    # backward toward the wall
    h_stop_v = max(h_m, h_sp / 20.0) if h_stop is None else positive(h_stop, "h_stop")
    if h_stop_v >= h_sp:
        raise ValueError("h_stop must be below h_sp")

    def ev_stop(s, y):
        return y[1] - h_stop_v / scale

    ev_stop.terminal = True

    def ev_turn(s, y):
        return y[2]

    ev_turn.terminal = True

    back = integrate.solve_ivp(
        model.rhs,
        (0.0, -50.0),
        model.y0(u_star),
        method="LSODA",
        rtol=max(rtol, 1e-10),
        atol=1e-13,
        events=[ev_stop, ev_turn],
        dense_output=True,
    )
    if back.status == -1:
        raise RuntimeError(f"solve_meniscus: backward integration failed: {back.message}")
    s_back_end = float(back.t[-1])
    if back.t_events[1].size and not back.t_events[0].size:
        messages.append("extrapolation toward the wall stopped where the profile turned flat (phi = 0)")
    elif not back.t_events[0].size:
        messages.append("extrapolation toward the wall reached its arc-length limit")
    s_back = np.linspace(s_back_end, 0.0, max(n_points // 3, 50))[:-1]
    y_back = back.sol(s_back)
    y_all = np.concatenate([y_back, y_out], axis=1)
    s_all = np.concatenate([s_back, s_out])
    yb_end = back.sol(s_back_end)
    phi_end = float(yb_end[2])
    h_end = float(yb_end[1]) * scale
    x_end = float(yb_end[0]) * scale
    if phi_end > 0.05:
        x_contact = x_end - h_end / math.tan(phi_end)
    else:
        x_contact = -h_sp / m_sp
        messages.append("profile flattens toward the wall (film): x_contact from the tangent at h_SP")
    if not np.all(np.isfinite(y_all)):
        raise RuntimeError("solve_meniscus: non-finite values in the profile")
    return MeniscusResult(
        s=s_all * scale,
        x=y_all[0] * scale,
        h=y_all[1] * scale,
        phi=y_all[2],
        kappa=y_all[3] / scale,
        i_sp=int(s_back.size),
        theta_app=theta_app,
        theta_end=phi_end,
        h_end=h_end,
        x_contact=x_contact,
        x_bottom=float(y_end[0]) * scale,
        kappa_sp=-u_star / scale,
        b=b,
        ca=ca,
        iterations=count[0],
        message="; ".join(messages),
    )


@dataclass
class GapScanResult:
    """Dynamic angle versus gap width: b [m], theta_app [rad], theta_end [rad]
    (angle where the extrapolation toward the wall stopped); failures lists
    (b, message) for gaps without a solution (theta_app NaN-free: such
    gaps are left out of the arrays); messages the solver notes per gap
    (e.g. a clipped apparent angle in gaps narrower than the meniscus)."""

    b: np.ndarray
    theta_app: np.ndarray
    theta_end: np.ndarray
    failures: list[tuple] = field(default_factory=list)
    messages: list[str] = field(default_factory=list)


def scan_gap_widths(b_values: Sequence[float], ca: float, h_sp: float, m_sp: float, **kwargs) -> GapScanResult:
    """Apparent dynamic angle over gap widths b (e.g. 1e-9 ... 1e-5 m) for
    fixed microscopic conditions (h_SP, m_SP, monolayer, slip, Pi_s); all
    keyword arguments go to :func:`solve_meniscus`. Gaps too narrow for the
    start point (b <= 2 h_sp) or without a solution are reported in
    ``failures``.

    >>> r = scan_gap_widths([20e-9, 200e-9], 0.0, 2e-9, 1.0)
    >>> bool(r.theta_app[1] > r.theta_app[0])   # static: wider gap, angle -> atan(m_sp)
    True
    """
    bs, th, te, fails, msgs = [], [], [], [], []
    for b in b_values:
        try:
            r = solve_meniscus(ca, float(b), h_sp, m_sp, **kwargs)
        except ValueError as exc:
            fails.append((float(b), str(exc)))
            continue
        bs.append(float(b))
        th.append(r.theta_app)
        te.append(r.theta_end)
        msgs.append(r.message)
    return GapScanResult(np.array(bs), np.array(th), np.array(te), fails, msgs)


# --------------------------------------------------------------------------
# small-slope lubrication equation and its similarity solutions (5.23–5.25)
# --------------------------------------------------------------------------


def thin_film_profile(
    ca: float,
    x_end: float,
    h0: float,
    slope0: float,
    curv0: float,
    ca_m: float = 0.0,
    h_m: float = 0.0,
    slip: float = 0.0,
    n_points: int = 400,
    rtol: float = 1e-10,
):
    """Small-slope form of (5.20) with p = -sigma h'':
    h''' = -3 (Ca h - Ca_M h_M) / (h^2 (h + 3 L_s)), integrated from x = 0
    (h0 [m], h'(0) = slope0, h''(0) = curv0 [1/m]) to x_end [m].

    Special cases: constant slip, no monolayer (5.23); no slip, monolayer
    with U_M = U (5.24, 5.25). Returns (x, h, h', h'') arrays.

    >>> x, h, hp, hpp = thin_film_profile(0.0, 1.0, 0.0, 1.0, 0.0)
    >>> round(float(h[-1]), 9)
    1.0
    """
    ca = finite(ca, "ca")
    x_end = positive(x_end, "x_end")
    h0 = positive(h0, "h0", allow_zero=True)
    slip = positive(slip, "slip", allow_zero=True)
    h_m = positive(h_m, "h_m", allow_zero=True)
    if h0 == 0.0 and (ca != 0.0):
        raise ValueError("h0 must be > 0 when Ca != 0 (the equation is singular at h = 0)")

    def rhs(x, y):
        h = y[0]
        if ca == 0.0 and ca_m == 0.0:
            return [y[1], y[2], 0.0]
        if h <= 0:
            raise ValueError("thin_film_profile: film thickness reached zero")
        return [y[1], y[2], -3.0 * (ca * h - ca_m * h_m) / (h * h * (h + 3.0 * slip))]

    xs = np.linspace(0.0, x_end, n_points)
    sol = integrate.solve_ivp(
        rhs,
        (0.0, x_end),
        [h0, slope0, curv0],
        t_eval=xs,
        method="DOP853",
        rtol=rtol,
        atol=rtol * 1e-6 * max(h0, x_end * abs(slope0), 1e-300),
    )
    if not sol.success:
        raise RuntimeError(f"thin_film_profile: {sol.message}")
    return sol.t, sol.y[0], sol.y[1], sol.y[2]


def similarity_scales(ca: float, length: float):
    """Scales of the similarity solutions (5.23)–(5.25): with the microscopic
    length ``length`` (lambda for (5.23), h_M for (5.24)), h = length H,
    x = length Ca^(-1/3) X, so h' = Ca^(1/3) H' and h'' = Ca^(2/3) H''/length.
    Returns (h_scale [m], x_scale [m], slope_scale [-], curvature_scale [1/m]).

    >>> [round(v, 12) for v in similarity_scales(1e-3, 1.0)]
    [1.0, 10.0, 0.1, 0.01]
    """
    ca = positive(ca, "ca")
    length = positive(length, "length")
    c3 = ca ** (1.0 / 3.0)
    return length, length / c3, c3, c3 * c3 / length


def similarity_profile(kind: str, x_end: float, h0: float, slope0: float, curv0: float, n_points: int = 400):
    """Universal profile in similarity variables (X, H):

    kind='slip' (5.23): H''' = -3 / (H^2 (1 + 3/H)) (lengths in lambda);
    kind='monolayer' (5.24, 5.25): H''' = -3 (H - 1) / H^3 (lengths in h_M).

    Returns (X, H, H', H''); dimensional profiles follow with
    :func:`similarity_scales`.

    >>> X, H, Hp, Hpp = similarity_profile("slip", 1.0, 1.0, 1.0, 0.0)
    >>> bool(Hp[-1] < 1.0)   # advancing, zero initial curvature: the slope decreases
    True
    """
    if kind == "slip":
        return thin_film_profile(1.0, x_end, h0, slope0, curv0, slip=1.0, n_points=n_points)
    if kind == "monolayer":
        return thin_film_profile(1.0, x_end, h0, slope0, curv0, ca_m=1.0, h_m=1.0, n_points=n_points)
    raise ValueError("kind must be 'slip' or 'monolayer'")


# --------------------------------------------------------------------------
# structural disjoining pressure from a measured profile (5.26)
# --------------------------------------------------------------------------


@dataclass
class LayeredProfile:
    """A layered (not single-valued) meniscus contour represented as x(h):
    straight lines x = a_k + c_k h in each layer k, joined across the gaps
    between layers by Fermi functions centred at gap_centres [m] with widths
    gap_widths [m]:

        x(h) = L_0(h) + sum_k (L_{k+1}(h) - L_k(h)) fermi_step(h, g_k, w_k).
    """

    intercepts: np.ndarray
    slopes: np.ndarray
    gap_centres: np.ndarray
    gap_widths: np.ndarray

    def x_of_h(self, h):
        """Smoothed contour position x [m] at heights h [m]."""
        h = np.asarray(h, dtype=float)
        lines = [a + c * h for a, c in zip(self.intercepts, self.slopes)]
        x = lines[0].copy()
        for k, (g, w) in enumerate(zip(self.gap_centres, self.gap_widths)):
            x = x + (lines[k + 1] - lines[k]) * special.expit((h - g) / w)
        return x

    def h_of_x(self, h_min: float, h_max: float, n: int = 4001):
        """Invert to the single-valued profile h(x): returns (x, h) arrays on
        n heights in [h_min, h_max]. Raises ValueError if x(h) is not
        strictly increasing there (widen the gaps or check the lines)."""
        h = np.linspace(float(h_min), float(h_max), int(n))
        x = self.x_of_h(h)
        bad = np.flatnonzero(np.diff(x) <= 0)
        if bad.size:
            raise ValueError(
                f"the smoothed contour x(h) is not monotonic near h = {h[bad[0]]:.4g}: "
                "cannot invert to h(x) (use wider Fermi gaps)"
            )
        return x, h


def fit_layered_profile(x_points, h_points, gap_centres, gap_widths) -> LayeredProfile:
    """Fermi-function treatment of a layered contour: the measured contour
    points (x, h) [m] are split into layers by the gap centres [m]; in each
    layer a straight line x = a + c h is fitted (vertical line x = mean if
    fewer than two distinct heights); the gaps get Fermi functions of the
    given widths [m] (scalar or one per gap).

    >>> p = fit_layered_profile([0, 0, 1, 1], [0.1, 0.3, 0.5, 0.7], [0.4], 0.02)
    >>> [round(float(v), 3) for v in p.x_of_h([0.2, 0.6])]
    [0.0, 1.0]
    """
    x = finite_array(x_points, "x_points").ravel()
    h = finite_array(h_points, "h_points").ravel()
    if x.size != h.size:
        raise ValueError("x_points and h_points must have the same length")
    g = np.sort(finite_array(gap_centres, "gap_centres").ravel())
    w = np.broadcast_to(finite_array(gap_widths, "gap_widths"), g.shape).astype(float)
    if np.any(w <= 0):
        raise ValueError("gap widths must be > 0")
    edges = np.concatenate([[-np.inf], g, [np.inf]])
    a_list, c_list = [], []
    for k in range(g.size + 1):
        sel = (h >= edges[k]) & (h < edges[k + 1])
        if not np.any(sel):
            raise ValueError(f"layer {k} (between gaps) has no contour points")
        hk, xk = h[sel], x[sel]
        if np.unique(hk).size >= 2:
            c, a = np.polyfit(hk, xk, 1)
        else:
            c, a = 0.0, float(np.mean(xk))
        a_list.append(float(a))
        c_list.append(float(c))
    return LayeredProfile(np.array(a_list), np.array(c_list), g, w)


@dataclass
class DisjoiningPressureResult:
    """Pi_s extracted from a profile (5.26): x, h [m], kappa [1/m], the raw
    Pi_s(x) [Pa] before the cut-off and pi_s [Pa] after it; ``pi_of_h`` is a
    callable Pi_s(h) (zero outside the sampled range) usable as the pi_s
    argument of :func:`solve_meniscus`."""

    x: np.ndarray
    h: np.ndarray
    kappa: np.ndarray
    pi_raw: np.ndarray
    pi_s: np.ndarray
    h_cut: float
    x_ref: float
    pi_of_h: Callable = field(repr=False, default=None)


def disjoining_pressure_from_profile(
    x,
    h,
    ca: float,
    sigma: float,
    ca_m: float = 0.0,
    h_m: float = 0.0,
    slip=0.0,
    h_cut: float = 2e-9,
    cut_width: float = 0.1e-9,
    x_ref: float | None = None,
) -> DisjoiningPressureResult:
    """Structural disjoining pressure from a single-valued profile h(x) (5.26):

        Pi_s(x) = sigma ( int_{x_ref}^x 3 (Ca h - Ca_M h_M) / (h^2 (h + 3 L_s)) dx~ - kappa(x) ) + C,

    (the slip factor of (5.20) included; L_s = 0 gives (5.26) exactly), the
    constant C making Pi_s(x_ref) = 0 at a point far from the wall (default:
    the largest x). Then Pi_s is set to zero beyond h_cut (thesis 2 nm),
    smoothed by a Fermi function of width cut_width [m]. kappa from second
    order finite differences of h(x); x [m] increasing, h [m] > 0.

    >>> x = np.linspace(0, 1e-8, 201); r = disjoining_pressure_from_profile(x, 1e-9 + 0.5 * x, 0.0, 0.01)
    >>> float(np.max(np.abs(r.pi_s))) < 1e-3   # straight static wedge: no Pi_s [Pa] (sigma/h ~ 1e7 Pa)
    True
    """
    xa = finite_array(x, "x").ravel()
    ha = finite_array(h, "h").ravel()
    if xa.size != ha.size or xa.size < 5:
        raise ValueError("x and h must have the same length >= 5")
    if np.any(np.diff(xa) <= 0):
        raise ValueError(
            "x must be strictly increasing (single-valued profile); use fit_layered_profile for layered contours"
        )
    if np.any(ha <= 0):
        raise ValueError("h must be > 0")
    ca = finite(ca, "ca")
    ca_m = finite(ca_m, "ca_m")
    sigma = positive(sigma, "sigma")
    h_m = positive(h_m, "h_m", allow_zero=True)
    h_cut = positive(h_cut, "h_cut")
    cut_width = positive(cut_width, "cut_width")
    slip_f = _slip_function(slip)
    ls = np.array([float(slip_f(v)) for v in xa])
    hp = np.gradient(ha, xa, edge_order=2)
    hpp = np.gradient(hp, xa, edge_order=2)
    kappa = -hpp / (1.0 + hp * hp) ** 1.5
    q = 3.0 * (ca * ha - ca_m * h_m) / (ha * ha * (ha + 3.0 * ls))
    p_int = integrate.cumulative_trapezoid(q, xa, initial=0.0)
    raw = sigma * (p_int - kappa)
    xr = xa[-1] if x_ref is None else finite(x_ref, "x_ref")
    raw = raw - np.interp(xr, xa, raw)
    pi = raw * special.expit((h_cut - ha) / cut_width)
    order = np.argsort(ha)
    hs, ps = ha[order], pi[order]
    if np.any(np.diff(hs) <= 0):
        warnings.warn(
            "h(x) is not monotonic: Pi_s(h) is ambiguous; pi_of_h uses sorted samples", RuntimeWarning, stacklevel=2
        )

    def pi_of_h(hv):
        return np.interp(hv, hs, ps, left=ps[0], right=0.0)

    return DisjoiningPressureResult(xa, ha, kappa, raw, pi, h_cut, xr, pi_of_h)
