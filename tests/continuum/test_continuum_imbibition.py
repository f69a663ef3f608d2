"""Imbibition laws against closed forms and independent quadrature."""

import math

import numpy as np
import pytest
from scipy import integrate

from frame.continuum import (
    inertial_early,
    inertial_imbibition,
    inertial_speed,
    linear_slip_length,
    lucas_washburn,
    lucas_washburn_velocity,
    modified_lucas_washburn,
    modified_lucas_washburn_linear,
    ohnesorge,
    slip_constant_i,
    tau_meniscus,
    tau_viscous,
)

# propane-like SI inputs (illustrative)
SIGMA, ETA, RHO, B = 7.0e-3, 1.33e-4, 500.0, 20.4e-9


def closed_form_inertial(t, sigma, b, eta, rho, cos_th=1.0):
    """Hand-derived solution of rho b u'' = 2 sigma cos - (12 eta/b) u', u = x^2/2,
    u(0) = u'(0) = 0: u = A (t - tau (1 - exp(-t/tau))), A = sigma b cos/(6 eta),
    tau = rho b^2/(12 eta)."""
    a = sigma * b * cos_th / (6 * eta)
    tau = rho * b**2 / (12 * eta)
    return np.sqrt(2 * a * (t - tau * (-np.expm1(-t / tau))))


def test_lucas_washburn_satisfies_its_ode_by_finite_differences():
    t = np.linspace(1e-10, 1e-8, 50)
    x = lucas_washburn(t, SIGMA, B, ETA)
    dt = 1e-14
    v = (lucas_washburn(t + dt, SIGMA, B, ETA) - lucas_washburn(t - dt, SIGMA, B, ETA)) / (2 * dt)
    np.testing.assert_allclose(x * v, SIGMA * B / (6 * ETA), rtol=1e-6)  # (4.36)
    np.testing.assert_allclose(lucas_washburn_velocity(t, SIGMA, B, ETA), v, rtol=1e-6)


def test_inertial_model_matches_hand_closed_form():
    tau = RHO * B**2 / (12 * ETA)
    t = np.linspace(0, 20 * tau, 200)
    r = inertial_imbibition(t, SIGMA, B, ETA, RHO)
    ref = closed_form_inertial(t, SIGMA, B, ETA, RHO)
    np.testing.assert_allclose(r.x, ref, rtol=1e-6, atol=1e-6 * ref.max())


def test_inertial_model_reduces_to_lucas_washburn_without_inertia():
    t = np.concatenate([[0.0], np.linspace(1e-10, 2e-9, 40)])
    for rho in (1e-2, 1e-4):
        r = inertial_imbibition(t, SIGMA, B, ETA, rho)
        lw = lucas_washburn(t[1:], SIGMA, B, ETA)
        tau = rho * B**2 / (12 * ETA)
        # relative deviation ~ tau/(2t) from the closed form: must shrink with rho
        dev = np.max(np.abs(r.x[1:] / lw - 1))
        assert dev < tau / t[1] and dev > 0.1 * tau / t[1]
    # inertia present: LW overestimates the early rise
    r = inertial_imbibition(t, SIGMA, B, ETA, RHO)
    assert np.all(r.x[1:] < lucas_washburn(t[1:], SIGMA, B, ETA))


def test_inertial_model_is_x_equals_ct_at_early_times():
    tau = RHO * B**2 / (12 * ETA)
    t = np.linspace(0, 1e-3 * tau, 20)
    r = inertial_imbibition(t, SIGMA, B, ETA, RHO)
    c = inertial_speed(SIGMA, B, RHO)
    assert c == pytest.approx(math.sqrt(2 * SIGMA / (RHO * B)))  # (5.6)
    np.testing.assert_allclose(r.x[1:], c * t[1:], rtol=1e-3)
    np.testing.assert_allclose(inertial_early(t, SIGMA, B, RHO), c * t)
    # early speed equals c (5.6), with theta_d too
    th = 0.7
    r = inertial_imbibition(t, SIGMA, B, ETA, RHO, theta_d=th)
    np.testing.assert_allclose(r.v[1:], inertial_speed(SIGMA, B, RHO, th), rtol=1e-3)


def test_reservoir_momentum_linear_in_time_reduces_the_driving():
    # p_R = k t acts like a constant force: 2 sigma cos -> 2 sigma cos - k/l
    tau = RHO * B**2 / (12 * ETA)
    t = np.linspace(0, 10 * tau, 60)
    length = 12.24e-9
    k = 0.3 * 2 * SIGMA * length
    r = inertial_imbibition(t, SIGMA, B, ETA, RHO, p_r=lambda s: k * s, length=length)
    ref = closed_form_inertial(t, SIGMA, B, ETA, RHO, cos_th=1.0 - k / (2 * SIGMA * length))
    np.testing.assert_allclose(r.x, ref, rtol=1e-6, atol=1e-7 * ref.max())
    # the same input as a sampled series
    ts = np.linspace(0, 10 * tau, 11)
    r2 = inertial_imbibition(t, SIGMA, B, ETA, RHO, p_r=(ts, k * ts), length=length)
    np.testing.assert_allclose(r2.x, r.x, rtol=1e-6, atol=1e-9 * ref.max())
    np.testing.assert_allclose(r.p_s + r.p_r, r.p_s + k * t)


def test_theta_series_and_callable_agree():
    tau = RHO * B**2 / (12 * ETA)
    t = np.linspace(0, 10 * tau, 30)
    ts = np.linspace(0, 10 * tau, 200)
    f = lambda s: 0.2 + 0.5 * s / (10 * tau)
    a = inertial_imbibition(t, SIGMA, B, ETA, RHO, theta_d=f)
    b = inertial_imbibition(t, SIGMA, B, ETA, RHO, theta_d=(ts, f(ts)))
    np.testing.assert_allclose(a.x, b.x, rtol=1e-6, atol=1e-12)


def test_slip_constant_against_quad():
    for b in (1e-9, 20.4e-9, 1e-5):
        for ls0, m in ((2e-9, 0.3), (0.5e-9, 2.0)):
            f = linear_slip_length(ls0, m)
            ref, _ = integrate.quad(lambda xi: 1 / (1 + 6 * f(xi) / b), -ls0 / m, 0.0, epsabs=0, epsrel=1e-12)  # noqa: B023
            assert slip_constant_i(b, ls0, m) == pytest.approx(ref, rel=1e-9)


def _reference_5_14(t_out, sigma, b, eta, slip, cos_th=1.0):
    """Independent: integrate dx/dt = A/F(x), F(x) = int_{-x}^0 dxi/(1+6L_s/b)
    by quad, starting from the small-x asymptote F ~ x/(1+6 L_s(0)/b)."""
    a = sigma * b * cos_th / (6 * eta)
    w0 = 1 / (1 + 6 * slip(0.0) / b)
    t0 = 1e-6 * t_out[0]  # x0 << L_s(0)/m_L: the asymptote is accurate
    x0 = math.sqrt(2 * a * t0 / w0)

    def rhs(t, y):
        F, _ = integrate.quad(lambda xi: 1 / (1 + 6 * slip(xi) / b), -y[0], 0.0, epsabs=0, epsrel=1e-11, limit=200)
        return [a / F]

    sol = integrate.solve_ivp(rhs, (t0, t_out[-1]), [x0], t_eval=t_out, rtol=1e-10, atol=1e-22)
    return sol.y[0]


def test_closed_form_5_15_equals_5_14_integrated_numerically():
    ls0, m = 2.0e-9, 0.25  # slip vanishes 8 nm behind the contact line
    slip = linear_slip_length(ls0, m)
    t = np.linspace(2e-12, 4e-9, 25)
    closed = modified_lucas_washburn_linear(t, SIGMA, B, ETA, ls0, m)
    general = modified_lucas_washburn(t, SIGMA, B, ETA, slip=slip)
    ref = _reference_5_14(t, SIGMA, B, ETA, lambda xi: float(slip(xi)))
    assert closed[-1] > ls0 / m  # the (5.15) regime is reached
    np.testing.assert_allclose(closed, ref, rtol=2e-5)
    np.testing.assert_allclose(general, ref, rtol=2e-5)
    # beyond L_s(0)/m_L the speed obeys (5.15) exactly
    i_c = slip_constant_i(B, ls0, m)
    dt = 1e-15
    v = (
        modified_lucas_washburn_linear(t[-1] + dt, SIGMA, B, ETA, ls0, m)
        - modified_lucas_washburn_linear(t[-1] - dt, SIGMA, B, ETA, ls0, m)
    ) / (2 * dt)
    assert v == pytest.approx(SIGMA * B / (6 * ETA * (i_c + closed[-1] - ls0 / m)), rel=1e-5)
    # slip makes the rise faster than Lucas-Washburn
    assert np.all(closed > lucas_washburn(t, SIGMA, B, ETA))


def test_zero_and_constant_slip_give_lucas_washburn_back():
    t = np.linspace(0, 5e-9, 30)
    lw = lucas_washburn(t, SIGMA, B, ETA)
    np.testing.assert_allclose(modified_lucas_washburn(t, SIGMA, B, ETA, slip=0.0), lw, rtol=1e-7, atol=1e-15)
    np.testing.assert_allclose(modified_lucas_washburn_linear(t, SIGMA, B, ETA, 0.0, 0.5), lw, rtol=1e-12)
    ls = 1e-9  # constant slip: effective factor (1 + 6 L_s/b)
    np.testing.assert_allclose(
        modified_lucas_washburn(t, SIGMA, B, ETA, slip=ls), lw * math.sqrt(1 + 6 * ls / B), rtol=1e-7, atol=1e-15
    )


def test_time_dependent_angle_and_constitutive_law():
    t = np.linspace(0, 3.0, 31)
    # cos theta(t) = 1/(1+t): x^2 = (sigma b / 3 eta) ln(1+t) (no slip)
    th = lambda s: math.acos(1 / (1 + s))
    x = modified_lucas_washburn(t, 1.0, 1.0, 1.0, theta_d=th)
    np.testing.assert_allclose(x, np.sqrt(np.log1p(t) / 3.0), rtol=1e-6, atol=1e-9)
    # theta(Ca) with cos theta = 1 - k Ca: x^2/2 + ell x = A t, ell = A k eta/sigma
    k = 0.5
    law = lambda ca: math.acos(max(-1.0, 1 - k * ca))
    t = np.linspace(0.01, 3.0, 20)
    x = modified_lucas_washburn(t, 1.0, 1.0, 1.0, theta_of_ca=law)
    a, ell = 1 / 6, k / 6
    np.testing.assert_allclose(x, -ell + np.sqrt(ell**2 + 2 * a * t), rtol=2e-4)


def test_time_scales_and_ohnesorge():
    assert tau_meniscus(RHO, B, SIGMA) == pytest.approx(math.sqrt(RHO * B**3 / (8 * SIGMA)))
    assert tau_viscous(RHO, B, ETA) == pytest.approx(RHO * B**2 / (4 * ETA))
    oh = ohnesorge(ETA, B, RHO, SIGMA)
    # identity tau_vis / tau_Men = 1 / (sqrt(2) Oh)
    assert tau_viscous(RHO, B, ETA) / tau_meniscus(RHO, B, SIGMA) == pytest.approx(1 / (math.sqrt(2) * oh))


@pytest.mark.parametrize("b", [1e-9, 1e-8, 1e-7, 1e-6, 1e-5])
def test_gap_widths_nanometres_to_micrometres_are_finite(b):
    tau = RHO * b**2 / (12 * ETA)
    t = np.linspace(0, 50 * tau, 40)
    r = inertial_imbibition(t, SIGMA, b, ETA, RHO)
    assert np.all(np.isfinite(r.x)) and np.all(np.isfinite(r.v))
    np.testing.assert_allclose(r.x, closed_form_inertial(t, SIGMA, b, ETA, RHO), rtol=1e-5, atol=1e-6 * r.x.max())
    x = modified_lucas_washburn_linear(t, SIGMA, b, ETA, 2e-9, 0.25)
    assert np.all(np.isfinite(x)) and np.all(np.diff(x) > 0)
    for f in (tau_meniscus(RHO, b, SIGMA), tau_viscous(RHO, b, ETA), ohnesorge(ETA, b, RHO, SIGMA)):
        assert math.isfinite(f) and f > 0


def test_invalid_inputs_raise_clear_errors():
    with pytest.raises(ValueError, match="eta"):
        lucas_washburn(1.0, SIGMA, B, -1.0)
    with pytest.raises(ValueError, match="b"):
        lucas_washburn(1.0, SIGMA, 0.0, ETA)
    with pytest.raises(ValueError, match="90"):
        lucas_washburn(1.0, SIGMA, B, ETA, theta_d=math.pi / 2 + 0.1)
    with pytest.raises(ValueError, match="t"):
        lucas_washburn(-1.0, SIGMA, B, ETA)
    with pytest.raises(ValueError, match="rho"):
        inertial_imbibition([0, 1e-9], SIGMA, B, ETA, -1.0)
    with pytest.raises(ValueError, match="increasing"):
        inertial_imbibition([0, 1e-9], SIGMA, B, ETA, RHO, p_r=([1.0, 0.0], [0.0, 0.0]))
    with pytest.raises(ValueError, match="diverges"):
        lucas_washburn_velocity(0.0, SIGMA, B, ETA)
    with pytest.raises(ValueError, match="slip"):
        modified_lucas_washburn([0, 1.0], 1.0, 1.0, 1.0, slip=-0.5)
    with pytest.raises(ValueError, match="m_l"):
        linear_slip_length(1e-9, 0.0)


# --------------------------------------------------- slip length from layer velocities
def test_slip_length_from_layers_inverts_a_navier_profile():
    from frame.continuum import slip_length_from_layers

    rate, ls, u_w = 2.0e9, 1.3e-9, 5.0  # 1/s, m, m/s
    z2, z3 = 0.75e-9, 1.15e-9
    u = lambda z: u_w + rate * (z + ls)
    assert slip_length_from_layers(u(z2), u(z3), z2, z3, u_wall=u_w) == pytest.approx(ls, rel=1e-12)
    assert slip_length_from_layers(3.0, 3.0, z2, z3) == math.inf  # plug flow: no shear
    with pytest.raises(ValueError):
        slip_length_from_layers(1.0, 2.0, z3, z2)


def test_fit_linear_slip_recovers_a_known_law_from_noisy_layers():
    """Layer velocities u_k = γ̇ (z_k + L_s(ξ)) + noise for the linear law (5.16)
    (L_s(0) = 2 nm, m_L = 0.5): the slip lengths from the second and third layers,
    with their propagated errors, fitted to (5.16), give L_s(0) and m_L back; over
    40 noisy realisations the errors the fit states match the scatter (z-scores
    with unit spread)."""
    from frame.continuum import fit_linear_slip, slip_length_from_layers

    ls0, m_l, rate = 2e-9, 0.5, 1.0e9
    xi = np.linspace(-8e-9, 0.0, 41)
    truth = linear_slip_length(ls0, m_l)(xi)
    z2, z3 = 0.8e-9, 1.2e-9
    rng = np.random.default_rng(3)
    z_ls0, z_m = [], []
    for _ in range(40):
        u2 = rate * (z2 + truth) + rng.normal(0, 0.005, xi.size)  # m/s of noise: γ̇ to 2 %
        u3 = rate * (z3 + truth) + rng.normal(0, 0.005, xi.size)
        ls, err = slip_length_from_layers(u2, u3, z2, z3, u_err=0.005)
        r = fit_linear_slip(xi, ls, err)
        z_ls0.append((r.ls0 - ls0) / r.ls0_error)
        z_m.append((r.m_l - m_l) / r.m_l_error)
    assert abs(np.mean(z_ls0)) < 0.6 and abs(np.mean(z_m)) < 0.6
    assert 0.6 < np.std(z_ls0) < 1.5 and 0.6 < np.std(z_m) < 1.5
    exact = fit_linear_slip(xi, truth)
    assert exact.ls0 == pytest.approx(ls0, rel=1e-6) and exact.m_l == pytest.approx(m_l, rel=1e-6)
    # a constant-zero slip (pre-wetted gold): L_s(0) = 0
    assert fit_linear_slip(xi, np.zeros_like(xi) + rng.normal(0, 1e-11, xi.size)).ls0 < 5e-11
