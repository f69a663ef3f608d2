"""frame.stats: the sign convention of the half-run drift (second half − first half) is
pinned here, and the error estimates are checked against independent references."""

import numpy as np
import pytest

from frame.stats import block_average, drift_result, half_drift, steady_start


def test_drift_sign_is_second_half_minus_first():
    up = np.concatenate([np.zeros(100), np.ones(100)])
    d, e, z = half_drift(up)
    assert d == 1.0 and e == 0.0 and z == np.inf  # grows: positive
    assert half_drift(np.ones(50))[2] == 0.0
    assert half_drift(up[::-1])[0] == -1.0  # falls: negative
    assert "second half" in drift_result(up, "K", "T").doc


def test_drift_error_of_white_noise_matches_the_analytic_value():
    # white noise of unit variance: each half-mean has error 1/sqrt(n/2); the difference sqrt(2) times that
    rng = np.random.default_rng(4)
    n = 20000
    d, e, z = half_drift(rng.normal(size=n))
    assert e == pytest.approx(np.sqrt(2.0 / (n / 2)), rel=0.1)
    assert abs(d) < 4 * e


def test_block_average_sees_correlation():
    # AR(1) with phi = 0.9: the error of the mean is sqrt((1 + phi) / (1 - phi)) = 4.36 times the naive one
    rng = np.random.default_rng(5)
    phi, n = 0.9, 2**16
    x = np.empty(n)
    x[0] = 0.0
    eps = rng.normal(size=n)
    for i in range(1, n):
        x[i] = phi * x[i - 1] + eps[i]
    _, err = block_average(x)
    naive = x.std() / np.sqrt(n)
    assert err / naive == pytest.approx(np.sqrt((1 + phi) / (1 - phi)), rel=0.2)


def test_steady_start_finds_the_end_of_a_relaxation():
    rng = np.random.default_rng(6)
    relax = 3.0 * np.exp(-np.arange(600) / 60.0)
    x = np.concatenate([relax, np.zeros(3400)]) + rng.normal(scale=0.3, size=4000)
    k = steady_start(x)
    assert 60 < k <= 1200  # past the first e-folding time, not beyond twice the relaxation
    assert steady_start(rng.normal(size=1000)) < 500  # noise: steady (at some early start)
    assert steady_start(np.ones(100)) == 0
    assert steady_start(np.linspace(0, 10, 1000)) == 1000  # a ramp is never steady
