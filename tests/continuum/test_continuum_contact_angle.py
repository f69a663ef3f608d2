"""Dynamic contact angle laws: quadrature references and fit coverage."""

import math
import warnings

import numpy as np
import pytest
from scipy import integrate

from frame.continuum import (
    blake_ca,
    blake_theta,
    cox_g,
    cox_g_derivative,
    cox_theta,
    cox_theta_cubic,
    eggers_theta,
    eggers_theta_cubed,
    fit_blake,
    fit_cox,
    fit_cox_exact,
    fit_eggers,
    fit_generalized_eggers,
    generalized_eggers_ca_min,
    generalized_eggers_theta,
    generalized_eggers_theta_cubed,
)


def g_quad(theta):
    """Independent reference: adaptive quadrature of (4.25)."""
    f = lambda x: (x - math.sin(x) * math.cos(x)) / (2 * math.sin(x)) if x > 0 else 0.0
    return integrate.quad(f, 0.0, theta, epsabs=0, epsrel=1e-13, limit=200)[0]


@pytest.mark.parametrize("deg", [0.5, 5, 30, 60, 75, 90, 120, 150, 170, 179])
def test_cox_g_against_quadrature(deg):
    th = math.radians(deg)
    assert cox_g(th) == pytest.approx(g_quad(th), rel=1e-10, abs=1e-300)


def test_cox_g_tiny_angles_against_series():
    # the quadrature of the raw integrand loses digits by cancellation below ~0.1 deg;
    # reference: g = theta^3/9 - theta^5/450 + O(theta^7)
    for th in (1e-8, 1e-5, 1e-3, 1e-2):
        assert cox_g(th) == pytest.approx(th**3 / 9 - th**5 / 450, rel=1e-9)


def test_cox_g_vectorised_and_derivative_by_finite_differences():
    th = np.radians([10, 45, 89.9, 90, 135])
    np.testing.assert_allclose(cox_g(th), [g_quad(t) for t in th], rtol=1e-10)
    h = 1e-6
    fd = (cox_g(th + h) - cox_g(th - h)) / (2 * h)
    np.testing.assert_allclose(cox_g_derivative(th), fd, rtol=1e-7)


def test_cubic_expansion_accuracy_up_to_75_degrees():
    # g(theta) = theta^3/9 (1 - theta^2/50 + ...): within 3 % up to 75 deg (2.8 % at 75),
    # and the cubic law (4.26) reproduces the exact Cox angle (4.24) within 1.5 deg there
    for deg in np.linspace(1, 75, 40):
        th = math.radians(deg)
        assert abs(th**3 / 9 / g_quad(th) - 1) < 0.03
    assert abs(math.radians(160) ** 3 / 9 / g_quad(math.radians(160)) - 1) > 0.10  # fails far beyond
    theta0, ln_ratio = math.radians(20), 8.0
    for ca in np.linspace(1e-4, 0.05, 20):
        exact = cox_theta(ca, theta0, ln_ratio)
        if exact <= math.radians(75):
            assert abs(cox_theta_cubic(ca, theta0, ln_ratio) - exact) < math.radians(1.5)
    # exact law: g(theta_D) - g(theta_0) = Ca ln(R/s) checked with the quadrature
    th = cox_theta(0.03, theta0, ln_ratio)
    assert g_quad(th) - g_quad(theta0) == pytest.approx(0.03 * ln_ratio, rel=1e-9)


def _coverage(fitter, make_data, truth, n_seeds=200):
    inside = {k: 0 for k in truth}
    for seed in range(n_seeds):
        rng = np.random.default_rng(seed)
        ca, th, err = make_data(rng)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = fitter(ca, th, err)
        for k, v in truth.items():
            inside[k] += abs(res.params[k] - v) <= res.errors[k]
    return {k: c / n_seeds for k, c in inside.items()}


CA = np.array([0.023, 0.047, 0.070, 0.093, 0.14, 0.186])
SIG_TH = math.radians(0.5)


def test_fit_generalized_eggers_coverage():
    ln_a, beta = math.log(40.0), 0.35
    th_true = np.cbrt(generalized_eggers_theta_cubed(CA, math.exp(ln_a), beta))

    def data(rng):
        return CA, th_true + rng.normal(0, SIG_TH, CA.size), SIG_TH

    cov = _coverage(fit_generalized_eggers, data, {"ln_alpha": ln_a, "beta": beta})
    for k, frac in cov.items():
        assert 0.55 <= frac <= 0.80, (k, frac)


def test_fit_cox_and_eggers_coverage():
    theta0, ln_ratio = math.radians(25), 4.0
    th_c = cox_theta_cubic(CA, theta0, ln_ratio)
    cov = _coverage(
        fit_cox,
        lambda rng: (CA, th_c + rng.normal(0, SIG_TH, CA.size), SIG_TH),
        {"slope": 9 * ln_ratio, "theta0_cubed": theta0**3},
    )
    th_x = cox_theta(CA, theta0, ln_ratio)
    cov.update(
        _coverage(
            lambda c, t, e: fit_cox_exact(c, t, e, theta0=theta0),
            lambda rng: (CA, th_x + rng.normal(0, SIG_TH, CA.size), SIG_TH),
            {"ln_r_over_s": ln_ratio},
        )
    )
    k = 1.85 * 30.0
    th_e = eggers_theta(CA, 30.0)
    cov.update(
        _coverage(fit_eggers, lambda rng: (CA, th_e + rng.normal(0, SIG_TH, CA.size), SIG_TH), {"ln_k": math.log(k)})
    )
    for key, frac in cov.items():
        assert 0.55 <= frac <= 0.80, (key, frac)


def test_fit_blake_coverage_and_recovery():
    a, b = 0.05, 3.0
    ca = np.linspace(0.01, 0.3, 8)
    th_true = blake_theta(ca, math.radians(10), a, b)
    cov = _coverage(
        lambda c, t, e: fit_blake(c, t, theta0=math.radians(10), theta_err=e),
        lambda rng: (ca, th_true + rng.normal(0, SIG_TH, ca.size), SIG_TH),
        {"a": a, "b": b},
        n_seeds=200,
    )
    for key, frac in cov.items():
        assert 0.55 <= frac <= 0.80, (key, frac)
    # noiseless data: exact recovery and good fit
    res = fit_blake(ca, th_true, theta0=math.radians(10))
    assert res.params["a"] == pytest.approx(a, rel=1e-5) and res.params["b"] == pytest.approx(b, rel=1e-5)
    assert res.r_squared > 0.999999


def test_blake_small_ca_gives_theta_squared_proportional_to_ca():
    a, b = 0.5, 2.0
    ca = np.array([1e-8, 1e-7, 1e-6])
    th = blake_theta(ca, 0.0, a, b)
    # cos theta ~ 1 - theta^2/2 = 1 - Ca/(A B)
    np.testing.assert_allclose(th**2 / ca, 2 / (a * b), rtol=1e-4)
    np.testing.assert_allclose(blake_ca(th, 0.0, a, b), ca, rtol=1e-6)
    res = fit_blake(ca, th, linear=True)
    assert res.params["zeta_ratio"] == pytest.approx(1 / (a * b), rel=1e-4)


def test_generalized_eggers_negative_region_is_flagged_not_nan():
    alpha, beta = 20.0, 0.5
    ca_min = generalized_eggers_ca_min(alpha, beta)
    assert ca_min == pytest.approx(alpha ** (-1 / beta))
    ca = np.array([0.5 * ca_min, 2 * ca_min, 5 * ca_min, 10 * ca_min])
    cube = generalized_eggers_theta_cubed(ca, alpha, beta)
    assert cube[0] < 0 and np.all(cube[1:] > 0) and np.all(np.isfinite(cube))
    with pytest.raises(ValueError, match="Ca <"):
        generalized_eggers_theta(ca, alpha, beta)
    clipped = generalized_eggers_theta(ca, alpha, beta, clip=True)
    assert clipped[0] == 0.0 and np.all(np.isfinite(clipped))
    # a fit to data that include the region: flagged, warned, Ca_min reported
    th = np.cbrt(np.abs(cube)) * np.sign(cube)
    th[0] = 0.0
    with pytest.warns(RuntimeWarning, match="Ca_min"):
        res = fit_generalized_eggers(ca, th)
    assert res.negative_in_range and res.ca_min > ca[0]
    assert np.all(np.isfinite(res.predict(np.logspace(-6, 0, 20))))
    # a fit on data well above Ca_min: no flag, Ca_min recovered
    ca2 = np.linspace(3, 20, 6) * ca_min
    res2 = fit_generalized_eggers(ca2, generalized_eggers_theta(ca2, alpha, beta))
    assert not res2.negative_in_range
    assert res2.ca_min == pytest.approx(ca_min, rel=1e-8)


def test_eggers_negative_logarithm_raises_clearly():
    k = 2.0  # (1.85 k)^3 = 50.6: negative log beyond
    assert eggers_theta_cubed(100.0, k) < 0
    with pytest.raises(ValueError, match="theta_D\\^3 < 0"):
        eggers_theta(100.0, k)
    assert eggers_theta(100.0, k, clip=True) == 0.0
    with pytest.raises(ValueError, match="Ca must be > 0"):
        eggers_theta(0.0, k)


def test_extremes_are_finite():
    # Ca -> 0: back to the static angle
    for theta0 in (math.radians(1), math.radians(45), math.radians(90), math.radians(179)):
        assert cox_theta(1e-14, theta0, 10.0) == pytest.approx(theta0, abs=1e-9)
    for ca in (1e-14, 1e-9):  # theta_0 = 0: theta_D ~ (9 Ca ln(R/s))^(1/3) -> 0
        assert cox_theta(ca, 0.0, 10.0) == pytest.approx((90 * ca) ** (1 / 3), rel=1e-6)
    assert cox_g(0.0) == 0.0 and math.isfinite(cox_g(1e-12))
    assert cox_g(1e-3) == pytest.approx(1e-9 / 9, rel=1e-6)
    assert math.isfinite(cox_g(math.pi - 1e-9))
    with pytest.raises(ValueError, match="pi"):
        cox_g(math.pi)
    with pytest.raises(ValueError, match=">= 0"):
        cox_g(-0.1)
    for ca in (1e-12, 1e-6, 1.0):
        assert math.isfinite(eggers_theta(ca, 1e4)) and eggers_theta(ca, 1e4) >= 0
    with pytest.raises(ValueError, match="negative"):
        cox_theta(-1.0, 0.1, 10.0)  # receding past theta = 0
    with pytest.raises(ValueError, match="180"):
        cox_theta(10.0, 3.0, 10.0)
    with pytest.raises(ValueError, match="NaN"):
        fit_cox([0.1, float("nan")], [0.5, 0.6])
