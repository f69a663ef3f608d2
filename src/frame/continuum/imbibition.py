"""Capillary filling of a slit of width b: Lucas–Washburn, the inertial early
regime, the inertial model and the modified Lucas–Washburn law with a
position-dependent slip length (thesis 4.4 and 5.2).

All functions are unit-agnostic; the docstrings state SI units in brackets.
The slit is translation invariant in y (length ``length`` per momentum), the
pore entrance is at x = 0 and x_S(t) is the meniscus position.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import integrate, optimize

from ._util import as_function, finite_array, positive

__all__ = [
    "ImbibitionResult",
    "lucas_washburn",
    "lucas_washburn_velocity",
    "inertial_speed",
    "inertial_early",
    "inertial_imbibition",
    "tau_meniscus",
    "tau_viscous",
    "ohnesorge",
    "linear_slip_length",
    "slip_length_from_layers",
    "SlipFit",
    "fit_linear_slip",
    "slip_constant_i",
    "modified_lucas_washburn",
    "modified_lucas_washburn_linear",
]


def _cos_theta(theta_d: float) -> float:
    th = float(theta_d)
    if not math.isfinite(th) or th < 0.0 or th > math.pi:
        raise ValueError(f"theta_d must lie in [0, pi] rad, got {theta_d!r}")
    return math.cos(th)


def _times(t) -> np.ndarray:
    arr = finite_array(t, "t")
    if np.any(arr < 0):
        raise ValueError("times t must be >= 0")
    return arr


def lucas_washburn(t, sigma: float, b: float, eta: float, theta_d: float = 0.0):
    """Lucas–Washburn rise x_S(t) = sqrt(sigma b cos(theta_d) t / (3 eta)) (4.37).

    Follows from x_S v_S = sigma b cos(theta_d) / (6 eta) (4.36), i.e. the
    inertial model (4.35) without inertia.

    Parameters: t [s] (scalar or array, >= 0), sigma surface tension [N/m],
    b slit width [m], eta shear viscosity [Pa s], theta_d contact angle [rad]
    (default 0: complete wetting). Returns x_S [m] with the shape of t.

    >>> round(float(lucas_washburn(3.0, sigma=1.0, b=1.0, eta=1.0)), 12)
    1.0
    """
    sigma = positive(sigma, "sigma")
    b = positive(b, "b")
    eta = positive(eta, "eta")
    c = _cos_theta(theta_d)
    if c <= 0.0:
        raise ValueError("theta_d >= 90 deg: the liquid does not imbibe (cos theta_d <= 0)")
    tt = _times(t)
    x = np.sqrt(sigma * b * c * tt / (3.0 * eta))
    return x if np.ndim(t) else float(x)


def lucas_washburn_velocity(t, sigma: float, b: float, eta: float, theta_d: float = 0.0):
    """Lucas–Washburn speed v_S = dx_S/dt = x_S / (2 t) [m/s] (4.37); diverges
    as t -> 0 (no inertia), so t must be > 0.

    >>> round(float(lucas_washburn_velocity(3.0, 1.0, 1.0, 1.0)), 12)
    0.166666666667
    """
    tt = _times(t)
    if np.any(tt <= 0):
        raise ValueError("the Lucas–Washburn speed diverges at t = 0; pass t > 0")
    v = lucas_washburn(tt, sigma, b, eta, theta_d) / (2.0 * tt)
    return v if np.ndim(t) else float(v)


def inertial_speed(sigma: float, b: float, rho: float, theta_d: float = 0.0) -> float:
    """Rise speed of the inertial early regime c = sqrt(2 sigma cos(theta_d) / (rho b))
    [m/s] (5.6), from rho b d(x_S v_S)/dt = 2 sigma cos(theta_d) (5.5).

    Parameters: sigma [N/m], b [m], rho mass density [kg/m^3], theta_d [rad].

    >>> inertial_speed(sigma=2.0, b=1.0, rho=1.0)
    2.0
    """
    sigma = positive(sigma, "sigma")
    b = positive(b, "b")
    rho = positive(rho, "rho")
    c = _cos_theta(theta_d)
    if c <= 0.0:
        raise ValueError("theta_d >= 90 deg: no capillary driving (cos theta_d <= 0)")
    return math.sqrt(2.0 * sigma * c / (rho * b))


def inertial_early(t, sigma: float, b: float, rho: float, theta_d: float = 0.0):
    """Early inertial rise x_S = c t [m] (5.6) with c from :func:`inertial_speed`.

    >>> inertial_early(0.5, sigma=2.0, b=1.0, rho=1.0)
    1.0
    """
    c = inertial_speed(sigma, b, rho, theta_d)
    tt = _times(t)
    x = c * tt
    return x if np.ndim(t) else float(x)


def tau_meniscus(rho: float, b: float, sigma: float) -> float:
    """Meniscus formation time tau_Men = sqrt(rho b^3 / (8 sigma)) [s].

    >>> tau_meniscus(rho=8.0, b=1.0, sigma=1.0)
    1.0
    """
    return math.sqrt(positive(rho, "rho") * positive(b, "b") ** 3 / (8.0 * positive(sigma, "sigma")))


def tau_viscous(rho: float, b: float, eta: float) -> float:
    """Viscous relaxation time tau_vis = rho b^2 / (4 eta) [s].

    >>> tau_viscous(rho=4.0, b=1.0, eta=1.0)
    1.0
    """
    return positive(rho, "rho") * positive(b, "b") ** 2 / (4.0 * positive(eta, "eta"))


def ohnesorge(eta: float, b: float, rho: float, sigma: float) -> float:
    """Ohnesorge number Oh = eta / sqrt(b rho sigma) [-]; the inertial-to-viscous
    crossover of the rise happens at times of order Oh^-2 (in units of
    sqrt(rho b^3/sigma)).

    >>> ohnesorge(eta=1.0, b=1.0, rho=1.0, sigma=4.0)
    0.5
    """
    return positive(eta, "eta") / math.sqrt(positive(b, "b") * positive(rho, "rho") * positive(sigma, "sigma"))


@dataclass
class ImbibitionResult:
    """Solution of the inertial model (4.35).

    t [s], x [m] meniscus position x_S, v [m/s] its speed v_S, p_s [kg m/s]
    slit momentum rho b l x_S v_S, theta_d [rad] the angle used, p_r [kg m/s]
    the reservoir momentum used; ``clipped`` is True where the model asked for
    x_S^2 < 0 (the meniscus would leave the slit) and x_S was set to 0.
    """

    t: np.ndarray
    x: np.ndarray
    v: np.ndarray
    p_s: np.ndarray
    theta_d: np.ndarray
    p_r: np.ndarray
    clipped: bool = False
    message: str = ""


def inertial_imbibition(
    t,
    sigma: float,
    b: float,
    eta: float,
    rho: float,
    theta_d=0.0,
    p_r=None,
    length: float = 1.0,
    x0: float = 0.0,
    v0: float = 0.0,
    rtol: float = 1e-9,
    atol: float = 1e-14,
    method: str = "LSODA",
) -> ImbibitionResult:
    """Integrate the inertial imbibition model (4.35) with SciPy's solve_ivp.

        d(p_S + p_R)/dt = 2 l sigma cos(theta_D) - 12 eta (l/b) x_S v_S,
        p_S = rho b l x_S v_S.

    Written in u = x_S^2/2 (so that du/dt = x_S v_S) the system is regular at
    x_S = 0:  du/dt = (Q - p_R/l)/(rho b),  dQ/dt = 2 sigma cos(theta_D) -
    (12 eta/b) du/dt  with Q = (p_S + p_R)/l.

    Parameters
    ----------
    t : output times [s], increasing, >= 0 (integration starts at t[0]).
    sigma [N/m], b [m], eta [Pa s], rho [kg/m^3].
    theta_d : dynamic angle [rad]: number, callable theta_d(t) or sampled
        series (t_samples, theta_samples), interpolated linearly.
    p_r : reservoir momentum [kg m/s] for the slab of length ``length`` [m] in
        y: None (zero), callable p_r(t) or sampled series (t_samples, p).
    x0, v0 : initial meniscus position [m] and speed [m/s] at t[0].

    Returns an :class:`ImbibitionResult`. Without inertia (rho -> 0) the
    result tends to :func:`lucas_washburn`, at early times to x = c t (5.6).

    >>> r = inertial_imbibition([0.0, 1e-3], sigma=1.0, b=1.0, eta=1e-6, rho=1.0)
    >>> round(float(r.x[-1]), 6)   # nearly inviscid: x = c t, c = sqrt(2)
    0.001414
    """
    sigma = positive(sigma, "sigma")
    b = positive(b, "b")
    eta = positive(eta, "eta")
    rho = positive(rho, "rho")
    length = positive(length, "length")
    x0 = positive(x0, "x0", allow_zero=True)
    tt = _times(t)
    if tt.ndim != 1 or tt.size < 1:
        raise ValueError("t must be a 1-D array of output times")
    if tt.size > 1 and np.any(np.diff(tt) <= 0):
        raise ValueError("t must be strictly increasing")
    theta_f = as_function(theta_d, "theta_d")
    p_r_f = (lambda s: 0.0) if p_r is None else as_function(p_r, "p_r")

    def cos_th(s: float) -> float:
        th = float(theta_f(s))
        if not math.isfinite(th):
            raise ValueError(f"theta_d({s}) is not finite")
        return math.cos(th)

    u0 = 0.5 * x0 * x0
    q0 = rho * b * x0 * float(v0) + float(p_r_f(tt[0])) / length

    def rhs(s, y):
        dudt = (y[1] - float(p_r_f(s)) / length) / (rho * b)
        dqdt = 2.0 * sigma * cos_th(s) - 12.0 * eta / b * dudt
        return [dudt, dqdt]

    if tt.size == 1:
        u = np.array([u0])
        q = np.array([q0])
    else:
        # scale of the solution, for an absolute tolerance that means something
        x_scale = max(x0, math.sqrt(sigma * b * (tt[-1] - tt[0]) / (3.0 * eta)) if tt[-1] > tt[0] else 1.0)
        q_scale = max(abs(q0), 2.0 * sigma * (tt[-1] - tt[0]), 1e-300)
        sol = integrate.solve_ivp(
            rhs,
            (tt[0], tt[-1]),
            [u0, q0],
            t_eval=tt,
            method=method,
            rtol=rtol,
            atol=[atol * max(x_scale**2, 1e-300), atol * q_scale],
        )
        if not sol.success:
            raise RuntimeError(f"inertial_imbibition: integration failed: {sol.message}")
        u, q = sol.y
    p_r_arr = np.array([float(p_r_f(s)) for s in tt])
    dudt = (q - p_r_arr / length) / (rho * b)
    clipped = bool(np.any(u < 0))
    x = np.sqrt(np.clip(2.0 * u, 0.0, None))
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.where(x > 0, dudt / np.where(x > 0, x, 1.0), 0.0)
    msg = ""
    if clipped:
        msg = "x_S^2 < 0 at some times (meniscus pushed out of the slit): x_S clipped to 0"
        warnings.warn(msg, RuntimeWarning, stacklevel=2)
    theta_arr = np.array([float(theta_f(s)) for s in tt])
    return ImbibitionResult(
        t=tt,
        x=x,
        v=v,
        p_s=rho * b * length * dudt,
        theta_d=theta_arr,
        p_r=p_r_arr,
        clipped=clipped,
        message=msg,
    )


# --------------------------------------------------------------------------
# Modified Lucas–Washburn law with position-dependent slip (5.7–5.16)
# --------------------------------------------------------------------------


def linear_slip_length(ls0: float, m_l: float) -> Callable:
    """Linear slip law (5.16) L_s(xi) = m_L (xi + L_s(0)/m_L) Theta(xi + L_s(0)/m_L).

    xi [m] is the position relative to the contact line (xi <= 0 in the
    liquid); L_s(0) = ``ls0`` [m] >= 0 is the slip length at the contact line
    and ``m_l`` > 0 [-] its slope: the slip vanishes a distance L_s(0)/m_L
    behind the contact line. Returns a vectorised callable.

    >>> f = linear_slip_length(2e-9, 0.5)
    >>> round(float(f(-1e-9)), 20), float(f(-5e-9))
    (1.5e-09, 0.0)
    """
    ls0 = positive(ls0, "ls0", allow_zero=True)
    m_l = positive(m_l, "m_l")

    def slip(xi):
        xi = np.asarray(xi, dtype=float)
        val = m_l * (xi + ls0 / m_l)
        return np.where(val > 0.0, val, 0.0)

    return slip


def slip_length_from_layers(u_2, u_3, z_2: float, z_3: float, u_wall=0.0, u_err=None):
    """Navier slip length [m] from the wall-parallel velocities of the second and
    third adsorbed layers (the first is a glassy subsystem, thesis 5.3):

        γ̇ = (u_3 − u_2)/(z_3 − z_2),   L_s = (u_2 − u_wall)/γ̇ − z_2,

    the distance behind the wall plane z = 0 at which the layers' linear profile
    reaches the wall speed. z_2 < z_3 [m] are the layers' distances from the wall
    plane; u_2, u_3 [m/s] arrays (e.g. against x) or numbers. Where the shear
    rate vanishes L_s is infinite (plug flow: returned as inf). With ``u_err``
    (the standard error of each layer velocity, independent) returns (L_s, its
    error) by linear propagation: σ_L = (σ_u/|γ̇|) √((1 + a)² + a²), a = (u_2 −
    u_wall)/(γ̇ d) — use them as weights in :func:`fit_linear_slip`, since the
    ratio makes the errors grow with L_s.

    >>> round(float(slip_length_from_layers(1.5, 2.0, 0.5, 1.0)), 12)   # u = z + 1: zero at z = -1
    1.0
    """
    u_2, u_3 = np.asarray(u_2, float), np.asarray(u_3, float)
    if not z_3 > z_2:
        raise ValueError(f"slip_length_from_layers: z_3 = {z_3} must exceed z_2 = {z_2}")
    rate = (u_3 - u_2) / (z_3 - z_2)
    with np.errstate(divide="ignore", invalid="ignore"):
        ls = np.where(rate != 0, (u_2 - np.asarray(u_wall, float)) / rate - z_2, np.inf)
        if u_err is not None:
            a = (u_2 - np.asarray(u_wall, float)) / (rate * (z_3 - z_2))
            err = np.asarray(u_err, float) / np.abs(rate) * np.sqrt((1 + a) ** 2 + a**2)
            return (ls, err) if ls.ndim else (float(ls), float(err))
    return ls if ls.ndim else float(ls)


@dataclass
class SlipFit:
    """Fit of the linear slip law (5.16): ``ls0`` = L_s(0) [m] and ``m_l`` [-] with
    their standard errors, ``chi2``/``dof`` (reduced χ² when errors were given,
    else the residual variance), the points used."""

    ls0: float
    ls0_error: float
    m_l: float
    m_l_error: float
    chi2_dof: float
    n: int


def fit_linear_slip(xi, ls, ls_err=None) -> SlipFit:
    """Least-squares fit of (5.16) L_s(ξ) = m_L (ξ + L_s(0)/m_L) Θ(ξ + L_s(0)/m_L)
    to slip lengths ``ls`` [m] at positions ξ = x − x_CL ≤ 0 [m] behind the
    contact line (e.g. from :func:`slip_length_from_layers`), with optional
    errors ``ls_err``. The kink makes the model non-linear: SciPy's bounded
    least squares (L_s(0) ≥ 0, m_L > 0), started from a straight-line fit of the
    points with L_s > 0; errors from the Jacobian, scaled by the residuals when
    no errors are given. Points with non-finite L_s are left out. Errors
    propagated from noisy layer velocities depend on the noise itself (a point
    that fluctuated low gets more weight): with the shear rate known to 2 % the
    fit is unbiased within its errors (tested); at 7 % it reads L_s(0) about one
    standard error low — average the layers until γ̇ is known to a few percent.

    >>> x = np.linspace(-6e-9, 0, 25); f = linear_slip_length(2e-9, 0.5)
    >>> r = fit_linear_slip(x, f(x)); round(r.ls0 * 1e9, 6), round(r.m_l, 6)
    (2.0, 0.5)
    """
    xi = np.asarray(xi, float)
    ls = np.asarray(ls, float)
    err = None if ls_err is None else np.asarray(ls_err, float)
    ok = np.isfinite(xi) & np.isfinite(ls) & (np.ones_like(ls, bool) if err is None else np.isfinite(err) & (err > 0))
    xi, ls = xi[ok], ls[ok]
    err = None if err is None else err[ok]
    if len(xi) < 3:
        raise ValueError(f"fit_linear_slip: needs at least 3 finite points, got {len(xi)}")
    scale = float(np.max(np.abs(xi))) or 1.0
    u, y = xi / scale, ls / scale
    w = np.ones_like(u) if err is None else scale / err
    pos = y > 0
    if pos.sum() >= 2:
        m0, c0 = np.polyfit(u[pos], y[pos], 1)
    else:
        m0, c0 = 1.0, max(float(np.max(y)), 1e-3)
    m0, c0 = max(float(m0), 1e-3), max(float(c0), 0.0)

    def model(p):
        ls0, m = p
        return np.maximum(m * u + ls0, 0.0)

    sol = optimize.least_squares(lambda p: (model(p) - y) * w, [c0, m0], bounds=([0.0, 1e-9], [np.inf, np.inf]))
    dof = max(len(u) - 2, 1)
    chi2 = float(np.sum(sol.fun**2))
    J = sol.jac
    try:
        cov = np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        cov = np.full((2, 2), np.nan)
    if err is None:
        cov = cov * chi2 / dof
    e = np.sqrt(np.maximum(np.diag(cov), 0.0))
    return SlipFit(
        float(sol.x[0] * scale),
        float(e[0] * scale),
        float(sol.x[1]),
        float(e[1]),
        chi2 / dof * (1.0 if err is not None else scale**2),
        int(len(u)),
    )


def slip_constant_i(b: float, ls0: float, m_l: float) -> float:
    """Constant I [m] of the closed form (5.15) for the linear slip law (5.16):

        I = int_{-L_s(0)/m_L}^{0} dxi / (1 + 6 L_s(xi)/b) = b/(6 m_L) ln(1 + 6 L_s(0)/b).

    b [m] slit width, ls0 = L_s(0) [m], m_l [-].

    >>> round(slip_constant_i(b=6.0, ls0=1.0, m_l=1.0) / math.log(2.0), 12)
    1.0
    """
    b = positive(b, "b")
    ls0 = positive(ls0, "ls0", allow_zero=True)
    m_l = positive(m_l, "m_l")
    return b / (6.0 * m_l) * math.log1p(6.0 * ls0 / b)


def _eval_slip(slip, xi: np.ndarray) -> np.ndarray:
    if callable(slip):
        try:
            vals = np.asarray(slip(xi), dtype=float)
            if vals.shape != xi.shape:
                raise ValueError
        except Exception:  # not vectorised
            vals = np.array([float(slip(v)) for v in xi])
    else:
        vals = np.full_like(xi, float(slip))
    if not np.all(np.isfinite(vals)):
        raise ValueError("slip length L_s(x) returned NaN or inf")
    return vals


def _cumulative(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    if hasattr(integrate, "cumulative_simpson"):
        return integrate.cumulative_simpson(y, x=x, initial=0.0)
    return integrate.cumulative_trapezoid(y, x, initial=0.0)


def _slip_tables(x_max: float, b: float, slip, n: int):
    """x grid (dense near 0), F(x) = int_{-x}^0 w dxi and G(x) = int_0^x F."""
    s = np.linspace(0.0, 1.0, n)
    x = x_max * s * s
    ls = _eval_slip(slip, -x)
    denom = 1.0 + 6.0 * ls / b
    if np.any(denom <= 0):
        raise ValueError("slip length below -b/6: 1 + 6 L_s/b <= 0 (flow reverses)")
    w = 1.0 / denom
    f = _cumulative(w, x)
    g = _cumulative(f, x)
    return x, f, g


def modified_lucas_washburn(
    t,
    sigma: float,
    b: float,
    eta: float,
    slip=0.0,
    theta_d=0.0,
    theta_of_ca: Callable[[float], float] | None = None,
    n_grid: int = 4001,
):
    """Modified Lucas–Washburn law with position-dependent slip (5.14):

        dx_S/dt * int_0^{x_S} dx / (1 + 6 L_s(x)/b) = sigma b cos(theta_D) / (6 eta).

    L_s is given relative to the contact line: ``slip(xi)`` with xi = x - x_S
    <= 0 [m] (as in (5.16), see :func:`linear_slip_length`), or a constant
    [m]. The law is solved exactly in quadrature: with F(x) = int_{-x}^0
    dxi/(1+6L_s(xi)/b) and G(x) = int_0^x F, G(x_S(t)) = sigma b/(6 eta)
    int_0^t cos(theta_D) dt'.

    theta_d : [rad] number, callable theta_d(t) or sampled series.
    theta_of_ca : optional constitutive law theta_D(Ca) [rad], Ca = eta v_S /
        sigma. The law is then implicit in v_S; it is solved for v_S at each
        x_S by root finding (the exact rho -> 0 limit of the inertial
        regularisation), and t(x_S) = int dx/v_S.

    Returns x_S [m] at the times t [s]. Zero slip gives :func:`lucas_washburn`.

    >>> x = modified_lucas_washburn([0.0, 3.0], sigma=1.0, b=1.0, eta=1.0)
    >>> round(float(x[-1]), 6)
    1.0
    """
    sigma = positive(sigma, "sigma")
    b = positive(b, "b")
    eta = positive(eta, "eta")
    tt = _times(t)
    scalar = np.ndim(t) == 0
    tt = np.atleast_1d(tt)
    if n_grid < 101:
        raise ValueError("n_grid must be >= 101")
    a_coef = sigma * b / (6.0 * eta)
    t_max = float(tt.max())
    if t_max == 0.0:
        out = np.zeros_like(tt)
        return float(out[0]) if scalar else out

    if theta_of_ca is not None:

        def cos_of_v(v):
            th = float(theta_of_ca(eta * v / sigma))
            if not math.isfinite(th):
                raise ValueError(f"theta_of_ca({eta * v / sigma}) is not finite")
            return math.cos(th)

        if cos_of_v(0.0) <= 0.0:
            raise ValueError("theta_D(Ca=0) >= 90 deg: no imbibition")

        def t_of_x(x_max):
            x, f, _ = _slip_tables(x_max, b, slip, n_grid)
            inv_v = np.zeros_like(x)
            for j in range(1, x.size):
                vmax = a_coef / f[j]
                fun = lambda v: v * f[j] - a_coef * cos_of_v(v)  # noqa: B023  (used in this iteration only)
                if fun(vmax) <= 0.0:
                    inv_v[j] = 1.0 / vmax
                    continue
                v = optimize.brentq(fun, 0.0, vmax, xtol=1e-14 * vmax, rtol=1e-12)
                inv_v[j] = 1.0 / v
            inv_v[0] = inv_v[1]
            return x, _cumulative(inv_v, x)

        x_max = 2.0 * math.sqrt(2.0 * a_coef * t_max)
        for _ in range(60):
            x, tx = t_of_x(x_max)
            if tx[-1] >= t_max:
                break
            x_max *= 2.0
        else:
            raise RuntimeError("modified_lucas_washburn: could not bracket x_S(t_max)")
        out = np.interp(tt, tx, x)
        return float(out[0]) if scalar else out

    theta_f = as_function(theta_d, "theta_d")
    if not callable(theta_d) and np.isscalar(theta_d):
        c = _cos_theta(theta_d)
        if c <= 0:
            raise ValueError("theta_d >= 90 deg: no imbibition")
        h = a_coef * c * tt
    else:
        grid = np.union1d(np.linspace(0.0, t_max, 20001), tt)
        cos_vals = np.cos([float(theta_f(s)) for s in grid])
        if not np.all(np.isfinite(cos_vals)):
            raise ValueError("theta_d(t) returned NaN or inf")
        hgrid = a_coef * integrate.cumulative_trapezoid(cos_vals, grid, initial=0.0)
        if np.any(np.diff(hgrid) < 0):
            raise ValueError("theta_d(t) exceeds 90 deg: the meniscus would recede (not modelled)")
        h = np.interp(tt, grid, hgrid)
    h_max = float(h.max())
    x_max = 2.0 * math.sqrt(2.0 * max(h_max, 1e-300))
    for _ in range(60):
        x, _, g = _slip_tables(x_max, b, slip, n_grid)
        if g[-1] >= h_max:
            break
        x_max *= 2.0
    else:
        raise RuntimeError("modified_lucas_washburn: could not bracket x_S(t_max)")
    # G ~ x^2 near 0: invert sqrt(G) (nearly linear in x) for accuracy
    out = np.interp(np.sqrt(h), np.sqrt(g), x)
    return float(out[0]) if scalar else out


def _g_linear(x: np.ndarray, a: float, k: float) -> np.ndarray:
    """G(x) = int_0^x F for x <= L_s(0)/m_L, linear slip law: (a/k^2)[u+(1-u)ln(1-u)]."""
    u = k * np.asarray(x, dtype=float) / a
    small = u < 1e-4
    series = u * u / 2.0 + u**3 / 6.0 + u**4 / 12.0
    with np.errstate(divide="ignore", invalid="ignore"):
        full = u + (1.0 - u) * np.log1p(-np.minimum(u, 1.0 - 1e-300))
    return a / k**2 * np.where(small, series, full)


def modified_lucas_washburn_linear(t, sigma: float, b: float, eta: float, ls0: float, m_l: float, theta_d: float = 0.0):
    """Closed form of (5.14) for the linear slip law (5.16), i.e. (5.15):

        dx_S/dt = sigma b cos(theta_D) / (6 eta (I + x_S - L_s(0)/m_L))   for x_S > L_s(0)/m_L,

    integrated: with ell = L_s(0)/m_L, a = 1 + 6 L_s(0)/b, k = 6 m_L / b,
    G(x) = (a/k^2)[u + (1-u) ln(1-u)], u = k x / a for x <= ell and
    G(x) = (a-1-ln a)/k^2 + I (x - ell) + (x - ell)^2/2 beyond, and
    G(x_S) = sigma b cos(theta_D) t / (6 eta). I from :func:`slip_constant_i`.

    t [s], sigma [N/m], b [m], eta [Pa s], ls0 = L_s(0) [m], m_l [-],
    theta_d [rad] constant. Returns x_S [m].

    >>> x = modified_lucas_washburn_linear(3.0, 1.0, 1.0, 1.0, ls0=0.0, m_l=1.0)
    >>> round(float(x), 12)   # no slip: Lucas–Washburn
    1.0
    """
    sigma = positive(sigma, "sigma")
    b = positive(b, "b")
    eta = positive(eta, "eta")
    ls0 = positive(ls0, "ls0", allow_zero=True)
    m_l = positive(m_l, "m_l")
    c = _cos_theta(theta_d)
    if c <= 0:
        raise ValueError("theta_d >= 90 deg: no imbibition")
    tt = _times(t)
    scalar = np.ndim(t) == 0
    tt = np.atleast_1d(tt)
    y = sigma * b * c * tt / (6.0 * eta)
    ell = ls0 / m_l
    a = 1.0 + 6.0 * ls0 / b
    k = 6.0 * m_l / b
    i_const = slip_constant_i(b, ls0, m_l)
    g_ell = (a - 1.0 - math.log(a)) / k**2 if ls0 > 0 else 0.0
    out = np.empty_like(tt)
    beyond = y >= g_ell
    yb = y[beyond] - g_ell
    out[beyond] = ell - i_const + np.sqrt(i_const**2 + 2.0 * yb)
    for j in np.flatnonzero(~beyond):
        if y[j] == 0:
            out[j] = 0.0
            continue
        out[j] = optimize.brentq(
            lambda xx: float(_g_linear(np.array([xx]), a, k)[0]) - y[j],  # noqa: B023  (this iteration only)
            0.0,
            ell,
            xtol=1e-15 * max(ell, 1e-300),
            rtol=1e-13,
        )
    return float(out[0]) if scalar else out
