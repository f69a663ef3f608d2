"""The pressure tensor as a measurement: which pair forces enter it (``virial``),
the time level of its kinetic part, the test-area route to σ, and (slow) the
slab's mechanical equilibrium against δt and the seed scatter of σ."""

import numpy as np
import pytest

import frame
from frame_mdpd import DPDVelocityVerlet, mdpd_term
from frame_mdpd import reference as R
from frame_mdpd.observables import PressureTensor, TestArea, halves_drift

PER = np.array([True, True, True])


def cluster(n=120, seed=2):
    """A drop in the middle of a large box: no pair crosses a boundary, so the
    virial of pairwise forces is Σ_i x_i ⊗ F_i (an independent reference)."""
    rng = np.random.default_rng(seed)
    pos = 5.0 + rng.random((n, 3)) * 2.6
    v = rng.normal(size=(n, 3))
    v -= v.mean(0)
    return frame.System(pos, frame.Box([12.6, 12.6, 12.6]), velocities=v, units="dpd")


def test_virial_option_differs_by_thermostat_virial_and_drift_kinetic():
    """After one dpd_vv step: P_all − P_cons = [Σ x_i ⊗ (F_i − F_C,i) + (δt²/4m) Σ F_i ⊗ F_i]/V with F
    the step's total force and F_C the NumPy reference's conservative force at the same positions."""
    s = cluster()
    dt = 0.01
    pt = PressureTensor(every=1, virial="conservative")
    sim = frame.Simulation(
        s,
        frame.ForceField([mdpd_term()]),
        DPDVelocityVerlet(dt=dt, gamma=18.0, seed=4),
        backend=frame.NumbaBackend(threads=1),
        observables=[pt],
    )
    sim.run(1)
    eng = sim.engine
    x = np.array(eng.pos)
    F = np.array(eng.integ.f_prev)
    FC, WC, _ = R.forces(x, s.box.lengths, PER, -40.0, 25.0, 1.0, 0.75)
    V = s.box.volume
    W_th = np.einsum("ia,ib->ab", x, F - FC)
    assert np.abs(W_th).max() > 1.0  # the thermostat virial is not negligible here
    extra = (W_th + 0.25 * dt * dt * np.einsum("ia,ib->ab", F, F)) / V
    idx = ([0, 0, 0, 1, 1, 2], [0, 1, 2, 1, 2, 2])
    d = np.array(pt.series["p_other"][-1]) - np.array(pt.series["p"][-1])
    assert np.allclose(d, extra[idx], rtol=1e-9, atol=1e-12 * np.abs(extra).max())
    # and the conservative form is exactly kinetic + W_C of the reference
    K = np.einsum("ia,ib->ab", eng.vel, eng.vel)
    assert np.allclose(pt.series["p"][-1], ((K + WC) / V)[idx], rtol=1e-10, atol=1e-12)
    # the split: W_D and W_R recorded separately add up to W_th
    assert np.allclose(
        (np.array(pt.series["w_d"][-1]) + pt.series["w_r"][-1]) * V,
        W_th[idx],
        rtol=1e-9,
        atol=1e-9 * np.abs(W_th).max(),
    )


def test_virial_parameter_validated():
    with pytest.raises(frame.ValidationError):
        PressureTensor(virial="thermostat")
    with pytest.raises(frame.ValidationError):
        frame.scene("mdpd.slab", virial="random")


def test_test_area_energy_change_is_finite_difference_of_energy():
    """ΔU± of the test-area observable equals the NumPy reference's energy difference of the
    scaled configuration, and to first order in ε the virial anisotropy:
    dU/dε = W_zz − ½(W_xx + W_yy) (the exact strain derivative)."""
    rng = np.random.default_rng(7)
    L = np.array([4.0, 4.0, 9.0])
    n = 300
    pos = np.column_stack([rng.random(n) * 4, rng.random(n) * 4, 2.5 + rng.random(n) * 4])
    s = frame.System(pos, frame.Box(L), units="dpd")
    for eps in (1e-2, 1e-6):
        ta = TestArea(every=1, eps=eps)
        sim = frame.Simulation(s, frame.ForceField([mdpd_term()]), frame.VelocityVerlet(dt=1e-9), observables=[ta])
        up, um = ta.delta_u(pos)
        u0 = R.energy(pos, L, PER, -40.0, 25.0, 1.0, 0.75)
        for du, e in ((up, eps), (um, -eps)):
            S = np.array([np.sqrt(1 + e), np.sqrt(1 + e), 1 / (1 + e)])
            ref = R.energy(pos * S, L * S, PER, -40.0, 25.0, 1.0, 0.75) - u0
            assert du == pytest.approx(ref, rel=1e-9, abs=1e-9 * abs(u0))
    _, W, _ = R.forces(pos, L, PER, -40.0, 25.0, 1.0, 0.75)
    dUde = (up - um) / (2 * 1e-6)
    assert dUde == pytest.approx(W[2, 2] - 0.5 * (W[0, 0] + W[1, 1]), rel=1e-5)
    del sim


def test_halves_drift_detects_a_trend():
    rng = np.random.default_rng(0)
    flat = rng.normal(size=4000)
    assert halves_drift(flat)[2] < 4
    assert halves_drift(flat + np.linspace(0, 1, 4000))[2] > 5


SLAB = dict(L_xy=5.0, L_z=16.0, width=6.0, bins=32, n_warm=100, sample_every=10)
ONE = {"threads": 1}  # one numba thread: a backend option


@pytest.mark.slow
def test_slab_pzz_flat_and_offset_shrinks_with_dt(tmp_path):
    """Mechanical equilibrium of a planar slab. 'all' form (momentum flux of the discrete dynamics):
    p_zz = vapour pressure at every δt, and the Irving–Kirkwood p_N is the same inside the liquid as in
    the vapour. 'conservative' form: offset from the vapour pressure, which shrinks with δt
    (by about half from δt = 0.02 to 0.01)."""
    r = {}
    for dt, n in ((0.02, 6000), (0.01, 12000)):
        r[dt] = frame.scene("mdpd.slab", dt=dt, n_equil=int(20 / dt), n_steps=n, backend_options=ONE, **SLAB).run(
            out=str(tmp_path / f"dt{dt}"), progress=False
        )
    for dt, res in r.items():
        a = res["p_zz_minus_vapour_all"]
        assert abs(a.value) < 4 * a.error + 0.02, (dt, a)
        lq, vp = res["ik_p_normal_liquid_all"], res["ik_p_normal_vapour_all"]
        assert abs(lq.value - vp.value) < 4 * np.hypot(lq.error, vp.error) + 0.05, (dt, lq, vp)
    c1, c2 = r[0.02]["p_zz_minus_vapour"], r[0.01]["p_zz_minus_vapour"]
    assert c1.value < -5 * c1.error  # a real offset at δt = 0.02 ...
    assert abs(c2.value) < abs(c1.value) - 4 * np.hypot(c1.error, c2.error)  # ... that shrinks with δt
    assert 0.25 < c2.value / c1.value < 0.75  # about linearly
    # and in the conservative form the step between liquid and vapour p_N is that offset's source
    lq, vp = r[0.02]["ik_p_normal_liquid"], r[0.02]["ik_p_normal_vapour"]
    assert lq.value - vp.value < -5 * np.hypot(lq.error, vp.error)


@pytest.mark.slow
def test_four_seed_scatter_of_sigma_matches_its_error(tmp_path):
    """σ from four seeds: the scatter must agree with the reported (block-averaged) errors."""
    vals, errs = [], []
    for seed in (1, 2, 3, 4):
        res = frame.scene("mdpd.slab", seed=seed, n_equil=1500, n_steps=8000, backend_options=ONE, **SLAB).run(
            out=str(tmp_path / f"s{seed}"), progress=False
        )
        vals.append(res["surface_tension"].value)
        errs.append(res["surface_tension"].error)
        assert abs(res["surface_tension_drift"].value) < 4 * res["surface_tension_drift"].error
        ta = res["test_area_surface_tension"]
        assert abs(ta.value - vals[-1]) < 4 * np.hypot(ta.error, errs[-1]) + 0.3
    vals, errs = np.array(vals), np.array(errs)
    ratio = vals.std(ddof=1) / np.sqrt((errs**2).mean())
    # 3 degrees of freedom: the ratio lies in [0.2, 2.0] with ~96 % probability if the errors are right
    assert 0.2 < ratio < 2.0, (vals, errs, ratio)
