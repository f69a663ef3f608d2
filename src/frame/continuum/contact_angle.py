"""Dynamic contact angle laws and their fits (thesis 4.3 and 5.4).

Angles are in radians, Ca = eta U / sigma is dimensionless. Laws:

* Cox (4.24, 4.25): g(theta_D) - g(theta_0) = Ca ln(R/s),
  g(theta) = int_0^theta (x - sin x cos x) / (2 sin x) dx;
* its cubic expansion (4.26): theta_D^3 - theta_0^3 = 9 Ca ln(R/s) (good to ~75 deg);
* Eggers (4.27), complete wetting: theta_D^3 = 9 Ca ln(1.85 R / (lambda Ca^(1/3)));
* generalized Eggers (5.18): theta_D^3 = 9 Ca ln(alpha Ca^beta), negative for
  Ca < Ca_min = alpha^(-1/beta) when beta > 0 (for Ca > alpha^(-1/beta) when beta < 0);
* Blake's molecular-kinetic law: Ca = A sinh(B (cos theta_0 - cos theta_D)),
  linear form cos theta_0 - cos theta_D = (zeta/eta) Ca, i.e. theta_D^2 ~ Ca
  for theta_0 = 0 at small Ca.

Fits return a :class:`FitResult` with the parameters, their standard errors,
the covariance and the goodness of fit. Nothing here returns NaN: a law that
has no real angle raises ``ValueError`` (or clips, when asked to).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize

from ._util import finite_array, positive

__all__ = [
    "FitResult",
    "cox_g",
    "cox_g_derivative",
    "cox_theta",
    "cox_theta_cubic",
    "eggers_theta_cubed",
    "eggers_theta",
    "generalized_eggers_theta_cubed",
    "generalized_eggers_theta",
    "generalized_eggers_ca_min",
    "blake_ca",
    "blake_theta",
    "fit_cox",
    "fit_cox_exact",
    "fit_eggers",
    "fit_generalized_eggers",
    "fit_blake",
]

_GL_X, _GL_W = np.polynomial.legendre.leggauss(64)


def _check_theta(theta, allow_pi: bool = False) -> np.ndarray:
    th = finite_array(theta, "theta")
    if np.any(th < 0):
        raise ValueError("contact angles must be >= 0 rad")
    if allow_pi:
        if np.any(th > math.pi):
            raise ValueError("contact angles must be <= pi rad")
    elif np.any(th >= math.pi):
        raise ValueError("cox_g diverges at theta = pi: angles must be < pi rad")
    return th


def cox_g_derivative(theta):
    """dg/dtheta = (theta - sin theta cos theta) / (2 sin theta) (integrand of
    (4.25)); -> theta^2/3 as theta -> 0. theta [rad] < pi.

    >>> round(float(cox_g_derivative(math.pi / 2)), 12)
    0.785398163397
    """
    th = _check_theta(theta)
    s = np.sin(th)
    small = th < 1e-3
    with np.errstate(divide="ignore", invalid="ignore"):
        full = (th - s * np.cos(th)) / (2.0 * np.where(small, 1.0, s))
    series = th**2 / 3.0 - th**4 / 90.0
    out = np.where(small, series, full)
    return out if np.ndim(theta) else float(out)


def cox_g(theta):
    """Cox's function g(theta) = int_0^theta (x - sin x cos x)/(2 sin x) dx (4.25).

    theta [rad] in [0, pi), scalar or array. Computed by 2 x 64-point
    Gauss–Legendre quadrature (the integrand is analytic on [0, pi), with a
    logarithmic singularity of g at pi). g(theta) ~ theta^3/9 for small theta.

    >>> round(float(cox_g(0.1)) / (0.1**3 / 9), 6)   # g = theta^3/9 - theta^5/450 + ...
    0.9998
    """
    th = _check_theta(theta)
    flat = np.atleast_1d(th).ravel()
    out = np.empty_like(flat)
    for i, a in enumerate(flat):
        if a == 0.0:
            out[i] = 0.0
            continue
        total = 0.0
        for lo, hi in ((0.0, 0.5 * a), (0.5 * a, a)):
            half = 0.5 * (hi - lo)
            nodes = lo + half * (_GL_X + 1.0)
            total += half * float(np.dot(_GL_W, cox_g_derivative(nodes)))
        out[i] = total
    out = out.reshape(np.shape(th))
    return out if np.ndim(theta) else float(out)


def _g_inverse(value: float) -> float:
    if value < 0:
        raise ValueError("g(theta) < 0 has no solution: the angle would be negative")
    if value == 0:
        return 0.0
    hi = math.pi - 1e-12
    if cox_g(hi) <= value:
        raise ValueError("g(theta) too large: the dynamic angle would exceed 180 deg")
    return optimize.brentq(lambda t: cox_g(t) - value, 0.0, hi, xtol=1e-14, rtol=1e-13)


def cox_theta(ca, theta0: float, ln_ratio: float):
    """Dynamic angle from Cox's law (4.24): g(theta_D) = g(theta_0) + Ca ln(R/s).

    ca [-] (scalar or array, >= 0 advancing, < 0 receding), theta0 [rad],
    ln_ratio = ln(R/s) [-]. Raises ValueError where no angle in [0, pi) exists.

    >>> round(cox_theta(0.0, 0.5, 5.0), 12)
    0.5
    """
    th0 = float(_check_theta(theta0))
    ca_arr = finite_array(ca, "ca")
    g0 = cox_g(th0)
    vals = np.array([_g_inverse(g0 + c * float(ln_ratio)) for c in np.atleast_1d(ca_arr).ravel()])
    vals = vals.reshape(np.shape(ca_arr))
    return vals if np.ndim(ca) else float(vals)


def cox_theta_cubic(ca, theta0: float, ln_ratio: float):
    """Cubic Cox law (4.26): theta_D = (theta_0^3 + 9 Ca ln(R/s))^(1/3) [rad].

    Accurate (vs (4.24)) to about 75 deg. Raises ValueError if theta_D^3 < 0.

    >>> round(cox_theta_cubic(1.0 / 9.0, 0.0, 1.0), 12)
    1.0
    """
    th0 = float(_check_theta(theta0, allow_pi=True))
    ca_arr = finite_array(ca, "ca")
    cube = th0**3 + 9.0 * ca_arr * float(ln_ratio)
    if np.any(cube < 0):
        raise ValueError("theta_0^3 + 9 Ca ln(R/s) < 0: no real dynamic angle")
    out = np.cbrt(cube)
    return out if np.ndim(ca) else float(out)


def _check_ca_positive(ca) -> np.ndarray:
    arr = finite_array(ca, "ca")
    if np.any(arr <= 0):
        raise ValueError("Ca must be > 0 for laws with ln Ca (Eggers); Ca -> 0 gives theta -> 0")
    return arr


def eggers_theta_cubed(ca, r_over_lambda: float):
    """theta_D^3 of Eggers' law (4.27): 9 Ca ln(1.85 (R/lambda) Ca^(-1/3)).

    ca > 0 [-], r_over_lambda = R/lambda [-] > 0. Returns theta_D^3 [rad^3],
    negative where the logarithm is (Ca > (1.85 R/lambda)^3).

    >>> round(eggers_theta_cubed(1.0, math.e / 1.85), 12)
    9.0
    """
    ca_arr = _check_ca_positive(ca)
    k = positive(r_over_lambda, "r_over_lambda")
    out = 9.0 * ca_arr * (math.log(1.85 * k) - np.log(ca_arr) / 3.0)
    return out if np.ndim(ca) else float(out)


def _cube_root_or_raise(cube, clip: bool, what: str, bound: str):
    cube = np.asarray(cube, dtype=float)
    if np.any(cube < 0):
        if not clip:
            raise ValueError(f"{what}: theta_D^3 < 0 ({bound}); pass clip=True to get 0 there")
        cube = np.clip(cube, 0.0, None)
    return np.cbrt(cube)


def eggers_theta(ca, r_over_lambda: float, clip: bool = False):
    """Dynamic angle of Eggers' law (4.27) [rad]. Where the logarithm is
    negative (Ca > (1.85 R/lambda)^3) raises ValueError, or returns 0 if
    ``clip``.

    >>> round(eggers_theta(1.0, math.e / 1.85) ** 3, 12)   # 9 Ca ln(e) = 9
    9.0
    """
    cube = eggers_theta_cubed(ca, r_over_lambda)
    out = _cube_root_or_raise(cube, clip, "Eggers law (4.27)", f"Ca > {(1.85 * r_over_lambda) ** 3:.4g}")
    return out if np.ndim(ca) else float(out)


def generalized_eggers_ca_min(alpha: float, beta: float) -> float:
    """Ca_min = alpha^(-1/beta) where theta_D^3 = 9 Ca ln(alpha Ca^beta) (5.18)
    changes sign (negative below it when beta > 0, above it when beta < 0).
    Returns inf/0 for beta = 0 (no sign change).

    >>> round(generalized_eggers_ca_min(100.0, 2.0), 12)
    0.1
    """
    alpha = positive(alpha, "alpha")
    beta = float(beta)
    if beta == 0.0:
        return math.inf if alpha < 1 else 0.0
    return math.exp(-math.log(alpha) / beta)


def generalized_eggers_theta_cubed(ca, alpha: float, beta: float):
    """theta_D^3 = 9 Ca ln(alpha Ca^beta) of the generalized Eggers law (5.18)
    [rad^3]; ca > 0. May be negative (see :func:`generalized_eggers_ca_min`).

    >>> round(generalized_eggers_theta_cubed(1.0, math.e, 0.5), 12)
    9.0
    """
    ca_arr = _check_ca_positive(ca)
    alpha = positive(alpha, "alpha")
    out = 9.0 * ca_arr * (math.log(alpha) + float(beta) * np.log(ca_arr))
    return out if np.ndim(ca) else float(out)


def generalized_eggers_theta(ca, alpha: float, beta: float, clip: bool = False):
    """Dynamic angle of (5.18) [rad]; ValueError (or 0 with ``clip``) where
    theta_D^3 < 0, never NaN.

    >>> round(generalized_eggers_theta(1.0 / 9.0, math.e * 9.0**0.5, 0.5), 12)
    1.0
    """
    cube = generalized_eggers_theta_cubed(ca, alpha, beta)
    ca_min = generalized_eggers_ca_min(alpha, beta)
    side = "Ca < " if beta > 0 else "Ca > "
    out = _cube_root_or_raise(cube, clip, "generalized Eggers law (5.18)", f"{side}{ca_min:.4g}")
    return out if np.ndim(ca) else float(out)


def blake_ca(theta_d, theta0: float, a: float, b: float):
    """Blake's molecular-kinetic law Ca = A sinh(B (cos theta_0 - cos theta_D)).

    theta_d, theta0 [rad]; a = A [-] > 0 and b = B [-] > 0 (B = sigma lambda^2
    /(2 k_B T), A = 2 kappa_0 lambda eta / sigma in the MKT).

    >>> round(blake_ca(math.pi / 2, 0.0, 2.0, 1.0), 12) == round(2 * math.sinh(1.0), 12)
    True
    """
    th = _check_theta(theta_d, allow_pi=True)
    a = positive(a, "a")
    b = positive(b, "b")
    out = a * np.sinh(b * (math.cos(float(theta0)) - np.cos(th)))
    return out if np.ndim(theta_d) else float(out)


def blake_theta(ca, theta0: float, a: float, b: float):
    """Inverse of :func:`blake_ca`: theta_D = arccos(cos theta_0 - asinh(Ca/A)/B) [rad].
    Raises ValueError where the cosine would leave [-1, 1].

    >>> round(blake_theta(0.0, 0.3, 1.0, 1.0), 12)
    0.3
    """
    ca_arr = finite_array(ca, "ca")
    a = positive(a, "a")
    b = positive(b, "b")
    cosv = math.cos(float(theta0)) - np.arcsinh(ca_arr / a) / b
    if np.any(np.abs(cosv) > 1.0):
        raise ValueError("Blake law: cos(theta_D) outside [-1, 1] (Ca too large for A, B)")
    out = np.arccos(cosv)
    return out if np.ndim(ca) else float(out)


# --------------------------------------------------------------------------
# Fits
# --------------------------------------------------------------------------


@dataclass
class FitResult:
    """Result of a contact-angle fit.

    params / errors: best values and standard errors by name; covariance in
    the order of ``param_names``; chi2, dof, reduced_chi2 (chi2/dof, with
    the given errors; with no errors the residual variance is used and the
    standard errors are scaled by it); r_squared of the fitted quantity;
    derived: further quantities (value, std err); ca_min and
    negative_region for laws that can give theta_D^3 < 0; notes: warnings
    raised during the fit.
    """

    model: str
    param_names: list[str]
    params: dict[str, float]
    errors: dict[str, float]
    covariance: np.ndarray
    chi2: float
    dof: int
    reduced_chi2: float
    r_squared: float
    n_points: int
    absolute_sigma: bool
    derived: dict[str, tuple] = field(default_factory=dict)
    ca_min: float | None = None
    negative_region: str = ""
    negative_in_range: bool = False
    notes: list[str] = field(default_factory=list)
    predictor: Callable | None = field(default=None, repr=False)

    def predict(self, ca):
        """The fitted law's theta_D [rad] (or theta_D^3 for the cubic laws, see
        the model name) at ``ca``."""
        if self.predictor is None:
            raise ValueError("no predictor stored")
        return self.predictor(np.asarray(ca, dtype=float))


def _prepare(ca, theta_d, theta_err, need_positive_ca: bool):
    ca_arr = finite_array(ca, "ca").ravel()
    th = _check_theta(theta_d).ravel()
    if ca_arr.size != th.size:
        raise ValueError("ca and theta_d must have the same length")
    if need_positive_ca and np.any(ca_arr <= 0):
        raise ValueError("Ca must be > 0 for this law (it contains ln Ca)")
    if theta_err is None:
        err = None
    else:
        err = np.broadcast_to(finite_array(theta_err, "theta_err"), th.shape).astype(float)
        if np.any(err <= 0):
            raise ValueError("theta_err must be > 0")
    return ca_arr, th, err


def _linear_fit(design: np.ndarray, y: np.ndarray, sigma_y: np.ndarray | None):
    n, p = design.shape
    if n < p:
        raise ValueError(f"need at least {p} data points for {p} parameters, got {n}")
    w = np.ones(n) if sigma_y is None else 1.0 / sigma_y
    aw = design * w[:, None]
    yw = y * w
    coef, *_ = np.linalg.lstsq(aw, yw, rcond=None)
    resid = yw - aw @ coef
    chi2 = float(resid @ resid)
    dof = n - p
    cov = np.linalg.pinv(aw.T @ aw)
    if sigma_y is None:
        scale = chi2 / dof if dof > 0 else math.inf
        cov = cov * scale
    red = chi2 / dof if dof > 0 else math.inf
    ybar = np.sum(w * w * y) / np.sum(w * w)
    ss_tot = float(np.sum((w * (y - ybar)) ** 2))
    r2 = 1.0 - chi2 / ss_tot if ss_tot > 0 else 1.0
    return coef, cov, chi2, dof, red, r2


def _result(model, names, coef, cov, chi2, dof, red, r2, n, absolute, predictor, **extra):
    errs = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    return FitResult(
        model=model,
        param_names=list(names),
        params={k: float(v) for k, v in zip(names, coef)},
        errors={k: float(e) for k, e in zip(names, errs)},
        covariance=np.asarray(cov, dtype=float),
        chi2=float(chi2),
        dof=int(dof),
        reduced_chi2=float(red),
        r_squared=float(r2),
        n_points=int(n),
        absolute_sigma=absolute,
        predictor=predictor,
        **extra,
    )


def fit_cox(ca, theta_d, theta_err=None, theta0: float | None = None) -> FitResult:
    """Fit the cubic Cox law (4.26) theta_D^3 = theta_0^3 + slope Ca, slope = 9 ln(R/s).

    ca [-], theta_d [rad]; theta_err [rad] standard errors of the angles
    (propagated to theta^3 as 3 theta^2 err), or None (errors from the
    residual scatter). theta0 [rad]: fixed static angle, or None to fit the
    intercept theta_0^3 as well. Params: 'slope' (and 'theta0_cubed');
    derived: 'ln_r_over_s', 'theta0'.

    >>> ca = np.array([0.01, 0.02, 0.04]); th = np.cbrt(0.2 + 45.0 * ca)
    >>> round(fit_cox(ca, th).params["slope"], 9)
    45.0
    """
    ca_arr, th, err = _prepare(ca, theta_d, theta_err, False)
    y = th**3
    sy = None if err is None else 3.0 * th**2 * err
    if theta0 is None:
        design = np.column_stack([np.ones_like(ca_arr), ca_arr])
        names = ["theta0_cubed", "slope"]
    else:
        t0 = float(_check_theta(theta0, allow_pi=True))
        y = y - t0**3
        design = ca_arr[:, None]
        names = ["slope"]
    coef, cov, chi2, dof, red, r2 = _linear_fit(design, y, sy)
    res = _result("cox_cubic (theta^3)", names, coef, cov, chi2, dof, red, r2, ca_arr.size, err is not None, None)
    res.derived["ln_r_over_s"] = (res.params["slope"] / 9.0, res.errors["slope"] / 9.0)
    if theta0 is None:
        c0, e0 = res.params["theta0_cubed"], res.errors["theta0_cubed"]
        t0v = float(np.cbrt(c0))
        res.derived["theta0"] = (t0v, e0 / (3.0 * t0v**2) if t0v != 0 else math.inf)
        res.predictor = lambda c: coef[0] + coef[1] * c  # theta_D^3
    else:
        res.predictor = lambda c: t0**3 + coef[0] * c
    return res


def fit_cox_exact(ca, theta_d, theta_err=None, theta0: float | None = None) -> FitResult:
    """Fit Cox's law (4.24) g(theta_D) = g(theta_0) + Ca ln(R/s) (linear in ln(R/s)).

    Errors of the angles propagate as g'(theta) err. Params 'ln_r_over_s'
    (and 'g0' if theta0 is None; derived 'theta0').

    >>> ca = np.array([0.01, 0.02, 0.04]); th = cox_theta(ca, 0.6, 5.0)
    >>> round(fit_cox_exact(ca, th, theta0=0.6).params["ln_r_over_s"], 8)
    5.0
    """
    ca_arr, th, err = _prepare(ca, theta_d, theta_err, False)
    y = cox_g(th)
    sy = None if err is None else cox_g_derivative(th) * err
    if theta0 is None:
        design = np.column_stack([np.ones_like(ca_arr), ca_arr])
        names = ["g0", "ln_r_over_s"]
    else:
        t0 = float(_check_theta(theta0))
        y = y - cox_g(t0)
        design = ca_arr[:, None]
        names = ["ln_r_over_s"]
    coef, cov, chi2, dof, red, r2 = _linear_fit(design, y, sy)
    res = _result("cox_exact (g)", names, coef, cov, chi2, dof, red, r2, ca_arr.size, err is not None, None)
    if theta0 is None:
        g0 = res.params["g0"]
        try:
            t0v = _g_inverse(g0)
            res.derived["theta0"] = (t0v, res.errors["g0"] / max(cox_g_derivative(t0v), 1e-300))
        except ValueError as exc:
            res.notes.append(f"theta0 not recoverable from g0 = {g0:.4g}: {exc}")
        res.predictor = lambda c: np.array([_g_inverse(coef[0] + coef[1] * v) for v in np.atleast_1d(c)])
    else:
        g0 = cox_g(t0)
        res.predictor = lambda c: np.array([_g_inverse(g0 + coef[0] * v) for v in np.atleast_1d(c)])
    return res


def fit_eggers(ca, theta_d, theta_err=None) -> FitResult:
    """Fit Eggers' law (4.27) theta_D^3 = 9 Ca ln(K Ca^(-1/3)), K = 1.85 R/lambda.

    Linear in ln K. Params 'ln_k'; derived 'k' (= 1.85 R/lambda) and
    'r_over_lambda'; ca_min here is the Ca above which theta_D^3 < 0 (K^3).

    >>> ca = np.array([0.01, 0.02, 0.04]); th = eggers_theta(ca, 50.0)
    >>> round(fit_eggers(ca, th).derived["r_over_lambda"][0], 8)
    50.0
    """
    ca_arr, th, err = _prepare(ca, theta_d, theta_err, True)
    y = th**3 + 3.0 * ca_arr * np.log(ca_arr)
    sy = None if err is None else 3.0 * th**2 * err
    coef, cov, chi2, dof, red, r2 = _linear_fit((9.0 * ca_arr)[:, None], y, sy)
    res = _result(
        "eggers (theta^3)",
        ["ln_k"],
        coef,
        cov,
        chi2,
        dof,
        red,
        r2,
        ca_arr.size,
        err is not None,
        lambda c: 9.0 * c * (coef[0] - np.log(c) / 3.0),
    )
    k = math.exp(coef[0])
    ek = k * res.errors["ln_k"]
    res.derived["k"] = (k, ek)
    res.derived["r_over_lambda"] = (k / 1.85, ek / 1.85)
    res.ca_min = k**3
    res.negative_region = f"theta_D^3 < 0 for Ca > {k**3:.4g}"
    if np.any(ca_arr > k**3):
        res.negative_in_range = True
        msg = f"Eggers fit: the logarithm is negative within the data ({res.negative_region})"
        res.notes.append(msg)
        warnings.warn(msg, RuntimeWarning, stacklevel=2)
    return res


def fit_generalized_eggers(ca, theta_d, theta_err=None) -> FitResult:
    """Fit the generalized Eggers law (5.18) theta_D^3 = 9 Ca ln(alpha Ca^beta).

    Linear least squares in (ln alpha, beta). Params 'ln_alpha', 'beta';
    derived 'alpha', 'ca_min' (= alpha^(-1/beta), with propagated error).
    ``ca_min`` and ``negative_region`` say where the law gives theta_D^3 < 0
    (below Ca_min for beta > 0); if that region overlaps the data a
    RuntimeWarning is issued and ``negative_in_range`` is set. The predictor
    returns theta_D^3 (possibly negative), never NaN.

    >>> ca = np.array([0.02, 0.05, 0.1, 0.2]); th3 = generalized_eggers_theta_cubed(ca, 40.0, 0.4)
    >>> r = fit_generalized_eggers(ca, np.cbrt(th3)); round(r.derived["alpha"][0], 6), round(r.params["beta"], 6)
    (40.0, 0.4)
    """
    ca_arr, th, err = _prepare(ca, theta_d, theta_err, True)
    y = th**3
    sy = None if err is None else 3.0 * th**2 * err
    design = np.column_stack([9.0 * ca_arr, 9.0 * ca_arr * np.log(ca_arr)])
    coef, cov, chi2, dof, red, r2 = _linear_fit(design, y, sy)
    res = _result(
        "generalized_eggers (theta^3)",
        ["ln_alpha", "beta"],
        coef,
        cov,
        chi2,
        dof,
        red,
        r2,
        ca_arr.size,
        err is not None,
        lambda c: 9.0 * c * (coef[0] + coef[1] * np.log(c)),
    )
    ln_a, beta = float(coef[0]), float(coef[1])
    alpha = math.exp(ln_a)
    res.derived["alpha"] = (alpha, alpha * res.errors["ln_alpha"])
    if beta != 0.0:
        ln_cmin = -ln_a / beta
        grad = np.array([-1.0 / beta, ln_a / beta**2])
        e_ln = float(np.sqrt(max(grad @ cov @ grad, 0.0)))
        ca_min = math.exp(min(ln_cmin, 700.0))
        res.ca_min = ca_min
        res.derived["ca_min"] = (ca_min, ca_min * e_ln)
        if beta > 0:
            res.negative_region = f"theta_D^3 < 0 for Ca < Ca_min = {ca_min:.4g}"
            neg = np.any(ca_arr < ca_min)
        else:
            res.negative_region = f"theta_D^3 < 0 for Ca > {ca_min:.4g} (beta < 0)"
            neg = np.any(ca_arr > ca_min)
    else:
        res.ca_min = math.inf if ln_a < 0 else 0.0
        res.negative_region = "theta_D^3 < 0 for all Ca" if ln_a < 0 else "theta_D^3 >= 0 for all Ca"
        neg = ln_a < 0
    res.negative_in_range = bool(neg)
    if neg:
        msg = f"generalized Eggers fit (5.18): {res.negative_region}, inside the fitted Ca range"
        res.notes.append(msg)
        warnings.warn(msg, RuntimeWarning, stacklevel=2)
    return res


def fit_blake(ca, theta_d, theta0: float = 0.0, theta_err=None, linear: bool = False) -> FitResult:
    """Fit Blake's molecular-kinetic law as an alternative to Cox/Eggers.

    linear=True: cos theta_0 - cos theta_D = zeta_ratio * Ca (one parameter,
    'zeta_ratio' = zeta/eta; for theta_0 = 0 this is theta_D^2 ~ 2 zeta_ratio
    Ca at small Ca), fitted on the cosine difference (errors sin(theta) err).
    linear=False: theta_D = arccos(cos theta_0 - asinh(Ca/A)/B), params 'a',
    'b' by scipy.optimize.curve_fit on the angles.

    >>> ca = np.array([0.01, 0.02, 0.04]); th = np.arccos(1.0 - 3.0 * ca)
    >>> round(fit_blake(ca, th, linear=True).params["zeta_ratio"], 9)
    3.0
    """
    ca_arr, th, err = _prepare(ca, theta_d, theta_err, False)
    c0 = math.cos(float(theta0))
    if linear:
        y = c0 - np.cos(th)
        sy = None if err is None else np.abs(np.sin(th)) * err
        if sy is not None:
            sy = np.where(sy > 0, sy, err)  # theta = 0: fall back to the angle error
        coef, cov, chi2, dof, red, r2 = _linear_fit(ca_arr[:, None], y, sy)
        return _result(
            "blake_linear (cos)",
            ["zeta_ratio"],
            coef,
            cov,
            chi2,
            dof,
            red,
            r2,
            ca_arr.size,
            err is not None,
            lambda c: np.arccos(np.clip(c0 - coef[0] * c, -1.0, 1.0)),
        )
    if ca_arr.size < 3:
        raise ValueError("the nonlinear Blake fit needs at least 3 points")

    def model(c, log_a, log_b):
        cosv = c0 - np.arcsinh(c / np.exp(log_a)) / np.exp(log_b)
        return np.arccos(np.clip(cosv, -1.0, 1.0))

    lin = fit_blake(ca_arr, th, theta0=theta0, theta_err=err, linear=True)
    k = max(lin.params["zeta_ratio"], 1e-12)
    # start: B = 1, A = 1/k (A B = 1/zeta_ratio in the linear limit)
    p0 = [math.log(1.0 / k), 0.0]
    try:
        popt, pcov = optimize.curve_fit(
            model, ca_arr, th, p0=p0, sigma=err, absolute_sigma=err is not None, maxfev=20000
        )
    except RuntimeError as exc:
        raise ValueError(f"nonlinear Blake fit did not converge: {exc}") from exc
    if not np.all(np.isfinite(pcov)):
        raise ValueError("nonlinear Blake fit: A and B are not separately determined by these data (use linear=True)")
    resid = th - model(ca_arr, *popt)
    w = np.ones_like(th) if err is None else 1.0 / err
    chi2 = float(np.sum((w * resid) ** 2))
    dof = th.size - 2
    ybar = np.sum(w * w * th) / np.sum(w * w)
    ss_tot = float(np.sum((w * (th - ybar)) ** 2))
    r2 = 1.0 - chi2 / ss_tot if ss_tot > 0 else 1.0
    a, bb = math.exp(popt[0]), math.exp(popt[1])
    # covariance of (a, b) from that of the logs
    jac = np.diag([a, bb])
    cov_ab = jac @ pcov @ jac
    res = _result(
        "blake (theta)",
        ["a", "b"],
        [a, bb],
        cov_ab,
        chi2,
        dof,
        chi2 / dof if dof > 0 else math.inf,
        r2,
        th.size,
        err is not None,
        lambda c: model(c, *popt),
    )
    res.derived["log_a"] = (float(popt[0]), float(math.sqrt(pcov[0, 0])))
    res.derived["log_b"] = (float(popt[1]), float(math.sqrt(pcov[1, 1])))
    return res
