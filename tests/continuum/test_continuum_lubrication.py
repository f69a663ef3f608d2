"""Lubrication equation (5.20-5.27): closed-form limits, similarity scaling,
convergence, Cox-Voinov behaviour at large gaps, and the Pi_s inversion."""

import math

import numpy as np
import pytest
from scipy import integrate
from scipy.interpolate import CubicSpline

from frame.continuum import (
    disjoining_pressure_from_profile,
    fermi_step,
    fit_layered_profile,
    scan_gap_widths,
    similarity_profile,
    similarity_scales,
    solve_meniscus,
    thin_film_profile,
)

NM = 1e-9
SIGMA = 7.0e-3


def test_static_meniscus_is_the_circle_of_elementary_geometry():
    b, h_sp, m_sp = 20.4 * NM, 2.2 * NM, 1.25
    r = solve_meniscus(0.0, b, h_sp, m_sp)
    phi = math.atan(m_sp)
    # circle perpendicular to the wall at b/2 through (h_sp, slope m_sp): R cos(phi) = b/2 - h_sp
    radius = (b / 2 - h_sp) / math.cos(phi)
    assert r.theta_app == pytest.approx(math.acos(b / (2 * radius)), abs=1e-9)
    assert r.kappa_sp == pytest.approx(-1 / radius, rel=1e-8)
    centre_x, centre_h = r.x_bottom - radius, b / 2  # centre on the vapour side
    np.testing.assert_allclose(np.hypot(r.x - centre_x, r.h - centre_h), radius, rtol=1e-7)


def _universal(kind, x_end, y0):
    """Independent integration of the similarity ODEs written out here."""
    if kind == "slip":  # (5.23) in units of lambda: H''' = -3/(H^2 + 3H)
        rhs = lambda X, y: [y[1], y[2], -3.0 / (y[0] ** 2 + 3.0 * y[0])]
    else:  # (5.24, 5.25) in units of h_M: H''' = -3 (H - 1)/H^3
        rhs = lambda X, y: [y[1], y[2], -3.0 * (y[0] - 1.0) / y[0] ** 3]
    xs = np.linspace(0, x_end, 200)
    sol = integrate.solve_ivp(rhs, (0, x_end), y0, t_eval=xs, rtol=1e-11, atol=1e-13)
    return sol.t, sol.y


@pytest.mark.parametrize("kind", ["slip", "monolayer"])
def test_similarity_solutions_scale_as_ca_one_third(kind):
    length = 1.0 * NM if kind == "slip" else 0.43 * NM
    y0 = [2.0, 1.0, 0.5]  # H, H', H'' at X = 0 (the film stays above h_M)
    X, Y = _universal(kind, 5.0, y0)
    for ca in (1e-3, 0.02, 0.186):
        hs, xs, ss, ks = similarity_scales(ca, length)
        assert ss == pytest.approx(ca ** (1 / 3)) and xs == pytest.approx(length * ca ** (-1 / 3))
        kwargs = dict(slip=length) if kind == "slip" else dict(ca_m=ca, h_m=length)
        x, h, hp, hpp = thin_film_profile(ca, 5.0 * xs, y0[0] * hs, y0[1] * ss, y0[2] * ks, n_points=200, **kwargs)
        np.testing.assert_allclose(x / xs, X, rtol=1e-12)
        np.testing.assert_allclose(h / hs, Y[0], rtol=1e-7)
        np.testing.assert_allclose(hp / ss, Y[1], rtol=1e-6, atol=1e-9)
    # the library's own universal form agrees as well
    X2, H2, Hp2, _ = similarity_profile(kind, 5.0, *y0, n_points=200)
    np.testing.assert_allclose(H2, Y[0], rtol=1e-7)


def test_shooting_converges_with_tolerance_refinement():
    args = (0.093, 20.4 * NM, 2.2 * NM, 0.96)
    kw = dict(ca_m=-0.136, h_m=0.43 * NM)
    th = [solve_meniscus(*args, rtol=tol, **kw).theta_app for tol in (1e-5, 1e-7, 1e-9, 1e-11)]
    d = np.abs(np.diff(th))
    assert d[-1] < 1e-7
    assert d[-1] <= d[0]
    # and the profile resolution does not change the angle
    coarse = solve_meniscus(*args, n_points=100, **kw)
    fine = solve_meniscus(*args, n_points=3000, **kw)
    assert coarse.theta_app == pytest.approx(fine.theta_app, abs=1e-12)


def _G(phi):
    """Model-consistent Voinov function of the full-curvature lubrication
    equation: in the intermediate region phi_s sin^2(phi)/cos(phi) = 3 Ca / s,
    so G(phi) = int_0^phi sin^2/cos = ln(sec + tan) - sin ~ phi^3/3."""
    return math.log(1 / math.cos(phi) + math.tan(phi)) - math.sin(phi)


def test_large_gaps_approach_cox_voinov():
    # Pi_s = 0, constant slip lambda = 1 nm: theta_app^3 - theta_m^3 = 9 Ca ln(b/(c lambda)),
    # so d(theta_app^3)/d ln b -> 9 Ca. Compared: cubic form (small angles) and the
    # model's own G(theta) (any angle); Ca = 0.002, b = 10 um -> 100 um.
    ca, lam = 0.002, 1.0 * NM
    b1, b2 = 1e-5, 1e-4
    t1 = solve_meniscus(ca, b1, 2.2 * NM, 0.3, slip=lam).theta_app
    t2 = solve_meniscus(ca, b2, 2.2 * NM, 0.3, slip=lam).theta_app
    ln_b = math.log(b2 / b1)
    ratio_g = (_G(t2) - _G(t1)) / (3 * ca * ln_b)
    ratio_cubic = (t2**3 - t1**3) / (9 * ca * ln_b)
    assert ratio_g == pytest.approx(1.0, abs=0.02)
    assert ratio_cubic == pytest.approx(1.0, abs=0.08)  # ~27 deg: cubic vs G differ by ~4 %
    # with faster walls the angle grows (advancing)
    t_fast = solve_meniscus(10 * ca, b1, 2.2 * NM, 0.3, slip=lam).theta_app
    assert t_fast > t1


def test_disjoining_pressure_round_trip():
    amp = 1e7  # [Pa]
    pi = lambda h: (
        amp * np.cos(2 * np.pi * h / (0.43 * NM)) * np.exp(-h / (0.6 * NM)) * (1 - fermi_step(h, 2 * NM, 0.1 * NM))
    )
    ca = 0.05
    r = solve_meniscus(ca, 20 * NM, 2.2 * NM, 1.0, ca_m=ca, h_m=0.43 * NM, pi_s=pi, sigma=SIGMA, n_points=3000)
    sel = r.phi < math.radians(60)
    x, h = r.x[sel], r.h[sel]
    xu = np.linspace(x[0], x[-1], 4000)
    res = disjoining_pressure_from_profile(xu, CubicSpline(x, h)(xu), ca, SIGMA, ca_m=ca, h_m=0.43 * NM)
    m = (res.h > r.h_end + 0.05 * NM) & (res.h < 1.8 * NM)
    assert np.max(np.abs(res.pi_s[m] - pi(res.h[m]))) < 0.01 * amp
    # the profile differs from the one without Pi_s near the wall
    r0 = solve_meniscus(ca, 20 * NM, 2.2 * NM, 1.0, ca_m=ca, h_m=0.43 * NM)
    assert (
        abs(
            np.interp(1.0 * NM, r.h[: r.i_sp], r.phi[: r.i_sp])
            - np.interp(1.0 * NM, r0.h[: r0.i_sp], r0.phi[: r0.i_sp])
        )
        > 1e-3
    )
    # cut-off: zero beyond h_cut
    assert np.all(np.abs(res.pi_s[res.h > 2.8 * NM]) < 1e-3 * amp)


def test_fermi_treatment_of_a_layered_contour():
    # synthetic layered contour: three layers (lines x = a + c h), gaps at 0.4 and 0.8 nm
    lines = [(1.0 * NM, 0.5), (2.0 * NM, 0.8), (3.2 * NM, 1.0)]
    bands = [(0.05, 0.32), (0.48, 0.72), (0.88, 1.4)]
    xs, hs = [], []
    for (a, c), (lo, hi) in zip(lines, bands):
        hh = np.linspace(lo, hi, 15) * NM
        xs.append(a + c * hh)
        hs.append(hh)
    # a non-single-valued bit: the contour wraps back inside a gap (dropped by the fit)
    p = fit_layered_profile(np.concatenate(xs), np.concatenate(hs), [0.4 * NM, 0.8 * NM], 0.03 * NM)
    np.testing.assert_allclose(p.intercepts, [l[0] for l in lines], rtol=1e-9)
    np.testing.assert_allclose(p.slopes, [l[1] for l in lines], rtol=1e-9)
    # deep inside a layer x(h) is that layer's line; in a gap it is the mean of both
    assert p.x_of_h(0.6 * NM) == pytest.approx(2.0 * NM + 0.8 * 0.6 * NM, rel=1e-4)
    mid = 0.5 * ((1.0 + 0.5 * 0.4) + (2.0 + 0.8 * 0.4)) * NM
    assert p.x_of_h(0.4 * NM) == pytest.approx(mid, rel=1e-12)
    x, h = p.h_of_x(0.05 * NM, 1.4 * NM)
    assert np.all(np.diff(x) > 0)
    np.testing.assert_allclose(p.x_of_h(np.interp(x, x, h)), x, rtol=1e-12)
    # a contour that overhangs cannot be inverted: clear error
    bad = fit_layered_profile(
        [0, 1 * NM, 0.5 * NM, 0.4 * NM], [0.1 * NM, 0.3 * NM, 0.5 * NM, 0.7 * NM], [0.4 * NM], 0.01 * NM
    )
    with pytest.raises(ValueError, match="not monotonic"):
        bad.h_of_x(0.1 * NM, 0.7 * NM)


def test_gap_scan_nanometres_to_micrometres_never_nan():
    bs = np.logspace(-9, -5, 9)
    r = scan_gap_widths(bs, 0.093, 2.2 * NM, 0.96, ca_m=-0.136, h_m=0.43 * NM)
    assert np.all(np.isfinite(r.theta_app)) and np.all((r.theta_app >= 0) & (r.theta_app <= math.pi))
    assert len(r.b) + len(r.failures) == len(bs)
    assert all(b <= 4.4 * NM or "no meniscus" in msg for b, msg in r.failures)
    assert r.b[-1] == pytest.approx(1e-5)
    # the dynamic angle grows with the gap (viscous bending over a longer distance)
    assert np.all(np.diff(r.theta_app[r.b > 1e-8]) > 0)


def test_extremes_and_invalid_inputs():
    # Ca -> 0 joins the static circle continuously
    r0 = solve_meniscus(0.0, 20 * NM, 2.2 * NM, 1.0)
    r1 = solve_meniscus(1e-9, 20 * NM, 2.2 * NM, 1.0)
    assert abs(r1.theta_app - r0.theta_app) < 1e-6
    # nearly vertical start (theta -> 90 deg) and very flat start (theta -> 0)
    for m in (1e3, 1e-3):
        try:
            r = solve_meniscus(0.01, 1e-6, 2.2 * NM, m)
            assert math.isfinite(r.theta_app) and np.all(np.isfinite(r.h))
        except ValueError as exc:
            assert "meniscus" in str(exc) or "bottom circle" in str(exc)
    with pytest.raises(ValueError, match="b/2"):
        solve_meniscus(0.1, 4 * NM, 2.2 * NM, 1.0)
    with pytest.raises(ValueError, match="m_sp"):
        solve_meniscus(0.1, 20 * NM, 2.2 * NM, -1.0)
    with pytest.raises(ValueError, match="sigma"):
        solve_meniscus(0.1, 20 * NM, 2.2 * NM, 1.0, pi_s=lambda h: 0.0)
    with pytest.raises(ValueError, match="slip"):
        solve_meniscus(0.1, 20 * NM, 2.2 * NM, 1.0, slip=-1e-9)
    with pytest.raises(ValueError, match="increasing"):
        disjoining_pressure_from_profile([0, 2, 1, 3, 4], [1, 2, 3, 4, 5], 0.1, SIGMA)
