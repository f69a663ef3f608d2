"""The (5.15) prediction path (frame_atomistic.predict): against the closed form of
(5.15) for the linear slip law, slower with a dynamic angle, and built only from the
contact-line and dynamic-angle runs (no parameter of the filling run it is compared with)."""

import numpy as np
import pytest

from frame.continuum import modified_lucas_washburn_linear
from frame_atomistic.predict import RiseInputs, inputs_from_summaries, predict_rise

T_PS = np.array([1.0, 10.0, 50.0, 200.0])


def test_prediction_equals_the_closed_form_of_5_15():
    """θ_D = 0 and L_s(0) = 1 nm, m_L = 0.5: the quadrature of (5.14) equals (5.15)."""
    inp = RiseInputs(ls0_nm=1.0, m_l=0.5, ln_alpha=None, beta=None)
    x = predict_rise(inp, 4.0, T_PS)
    ref = modified_lucas_washburn_linear(T_PS * 1e-12, inp.sigma, 4e-9, inp.eta, ls0=1e-9, m_l=0.5) * 1e9
    np.testing.assert_allclose(x, ref, rtol=2e-3)
    lw = predict_rise(RiseInputs(0.0, 1.0, None, None), 4.0, T_PS)
    assert np.all(x > lw)  # slip speeds the rise


def test_a_dynamic_angle_slows_the_rise():
    """θ_D(Ca) of (5.18) with ln α = 3, β = 0 (θ_D³ = 27 Ca) lowers the driving σ cos θ_D:
    the rise lags the θ_D = 0 prediction, and its speed gives back Ca consistent with θ_D."""
    fast = predict_rise(RiseInputs(0.5, 1.0, None, None), 4.0, T_PS)
    slow_in = RiseInputs(0.5, 1.0, ln_alpha=3.0, beta=0.0)
    slow = predict_rise(slow_in, 4.0, T_PS)
    assert np.all(slow < fast)
    th = slow_in.theta_of_ca()
    assert th(0.01) == pytest.approx((27 * 0.01) ** (1 / 3))
    assert th(1e-9) > 0 and RiseInputs(0.5, 1.0, ln_alpha=-1.0, beta=0.0).theta_of_ca()(0.1) == 0.0


def test_the_prediction_reads_no_parameter_of_the_filling_run():
    """inputs_from_summaries takes the slip law from the contact-line run and θ_D(Ca)
    from the dynamic-angle run only: the fitted (5.15) of a filling run (washburn_alpha,
    washburn_offset, early_speed) changes nothing, and a filling run's summary cannot
    stand in for the contact-line run (it has no slip fit)."""
    cl = {"slip_length_contact_line": {"value": 1.2}, "slip_slope": {"value": 0.4}}
    dca = {"eggers_generalized_ln_alpha": {"value": 2.0}, "eggers_generalized_beta": {"value": -0.1}}
    fill = {"washburn_alpha": {"value": 6.7}, "washburn_offset": {"value": 1.5}, "early_speed": {"value": 0.07}}
    a = inputs_from_summaries(cl, dca)
    b = inputs_from_summaries({**cl, **fill}, {**dca, **fill})
    assert a == b
    np.testing.assert_array_equal(predict_rise(a, 4.0, T_PS), predict_rise(b, 4.0, T_PS))
    with pytest.raises(ValueError, match="slip fit"):
        inputs_from_summaries(fill, dca)
    import inspect

    assert set(inspect.signature(predict_rise).parameters) == {"inputs", "width_nm", "t_ps"}
