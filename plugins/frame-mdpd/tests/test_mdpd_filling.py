"""Capillary filling of a slit (spec/mdpd.md section 7, (4.35), (4.37)): the slit
walls' push-back against hand-computed forces, and a small filling run — the
liquid enters, every particle is accounted for, the reservoir feeds the slit,
and the inertial model with the measured reservoir momentum follows the rise
more closely than Lucas–Washburn at early times."""

import numpy as np
import pytest

import frame
from frame.testing import check_reanalysis
from frame_mdpd.walls import slit_confinement_term

# box 10 × 4 × 8 (periodic), walls at 2 < x < 8 outside the gap 3 < z < 5; d = 0.25, k = 25
CASES = {
    "front face nearest": ([2.6, 1.0, 0.5], 0, -25 * (0.6 - 0.25)),
    "lower gap face": ([5.0, 1.0, 2.5], 2, 25 * (0.5 - 0.25)),
    "upper face, through the periodic wall": ([5.0, 1.0, 7.6], 2, -25 * (2.6 - 0.25)),
    "in the gap": ([5.0, 1.0, 4.0], 0, 0.0),
    "in front of the slit": ([1.0, 1.0, 0.5], 0, 0.0),
    "shallower than d below the exit": ([7.8, 1.0, 7.0], 0, 0.0),
}


@pytest.mark.parametrize("backend", ["numba", "reference"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_slit_confinement_pushes_out_through_the_nearest_face(backend, case):
    x, axis, f = CASES[case]
    s = frame.System(np.array([x]), frame.Box([10.0, 4.0, 8.0]), units="dpd", groups={"liquid": [0]})
    st = frame.Simulation(
        s, frame.ForceField([slit_confinement_term(2.0, 8.0, 3.0, 5.0)]), frame.VelocityVerlet(dt=0.01), backend=backend
    ).engine.evaluate()
    expect = np.zeros(3)
    expect[axis] = f
    np.testing.assert_allclose(st.forces[0], expect, atol=1e-12)
    assert st.potential_energy == pytest.approx(0.5 * f * f / 25.0, abs=1e-12)
    assert st.virial[axis, axis] == pytest.approx(-f * f / 25.0, abs=1e-12)  # (x − x_t) F, (4.16)


FILL_KW = dict(
    b=6.0,
    L_y=4.0,
    reservoir=10.0,
    slit=8.0,
    buffer=3.0,
    n_warm=50,
    n_equil=200,
    n_relax=200,
    n_steps=1500,
    block=10,
    frame_every=500,
)


def test_small_filling_run(tmp_path):
    res = frame.scene("mdpd.capillary_filling", **FILL_KW).run(out=str(tmp_path / "f"), progress=False)
    check_reanalysis(tmp_path / "f")  # the registry's re-analysis check (smoke_slow), on this run
    assert res["mass_balance_error"].value == 0
    assert res["liquid_elsewhere_change"].value < 0.01 * res["liquid_in_slit"].value + 5
    xs = res["rise_height_series"].value
    good = np.isfinite(xs)
    assert xs[good][-1] > xs[good][0] + 1.0 and res["liquid_in_slit"].value > 100
    pr = res["reservoir_momentum_series"].value
    assert np.mean(pr[len(pr) // 2 :]) > 0  # the reservoir flows towards the slit
    assert res["rms_inertial_early"].value < res["rms_lucas_washburn_early"].value
    assert res["ohnesorge"].value == pytest.approx(7.63 / np.sqrt(6.0 * 6.0 * 7.56))


def test_filling_refuses_a_reservoir_too_small():
    with pytest.raises(frame.ValidationError, match="reservoir"):
        frame.scene("mdpd.capillary_filling", reservoir=5.0, slit=16.0)
    with pytest.raises(frame.ValidationError):
        frame.scene("mdpd.capillary_filling", b=3.0)


@pytest.mark.slow
def test_default_filling_follows_the_inertial_model(tmp_path):
    """mdpd.capillary_filling default preset (b = 10, 6 000 steps): every particle is
    accounted for at every sample, the reservoir feeds the slit, and the inertial model
    (4.35) with the measured p_R(t), θ_D(t) follows x_S(t) to within a quarter of
    Lucas–Washburn's rms error over the first half and to 10 % of the final rise over
    the whole run."""
    res = frame.scene("mdpd.capillary_filling").run(out=str(tmp_path / "f"), progress=False)
    assert res["mass_balance_error"].value == 0
    assert np.mean(res["reservoir_momentum_series"].value) > 0
    assert res["rms_inertial_early"].value < 0.25 * res["rms_lucas_washburn_early"].value
    xs, xi = res["rise_height_series"].value, res["inertial_model_series"].value
    good = np.isfinite(xs)
    assert np.sqrt(np.mean((xs[good] - xi[good]) ** 2)) < 0.1 * xs[good][-1]


@pytest.mark.filterwarnings("ignore:x_S")
def test_clip_diagnostic_measures_a_driving_the_model_lacks():
    """The inertial model (4.35) fed a reservoir momentum that grows twice as fast as
    its own driving 2 l σ cos θ_D (walls pulling with full adhesion while the apparent
    angle is 60°) clips x_S at 0; the diagnostic then reads the walls' force and the
    reservoir's momentum at 2× the model's drive and impulse. Fed the momentum its own
    driving gives, the model does not clip and the diagnostic is NaN."""
    from frame.continuum import inertial_imbibition
    from frame_mdpd.filling import clip_results

    p = {"L_y": 6.0, "sigma": 7.5, "b": 10.0, "eta": 7.6, "rho": 6.0}
    drive = 2 * p["L_y"] * p["sigma"] * np.cos(np.radians(60.0))
    t = np.linspace(0.0, 20.0, 401)
    tb = t[10::10]
    for factor, clipped in ((2.0, True), (0.5, False)):
        p_r = factor * drive * t
        inert = inertial_imbibition(
            np.concatenate([[0.0], tb]), p["sigma"], p["b"], p["eta"], p["rho"], np.radians(60.0), (t, p_r), p["L_y"]
        )
        assert inert.clipped is clipped
        out = clip_results(p, t, np.full_like(t, factor * drive), p_r, inert)
        if clipped:
            assert out["inertial_model_clipped_until"].value == pytest.approx(tb[-1])
            assert out["clipped_wall_force_over_model_drive"].value == pytest.approx(2.0, rel=1e-9)
            assert out["clipped_reservoir_momentum_over_model_impulse"].value == pytest.approx(2.0, rel=1e-6)
        else:
            assert np.isnan(out["clipped_wall_force_over_model_drive"].value)
