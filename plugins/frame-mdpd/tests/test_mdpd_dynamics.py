"""DPD thermostat and integrator: momentum, thread-count independence,
equations of state (pure DPD and MDPD), temperature control, extremes."""

import numba
import numpy as np
import pytest
from mdpd_helpers import bulk_run, random_fluid

import frame
from frame_mdpd import DPDVelocityVerlet, mdpd_term, warren_eos


def short_sim(threads=1, n=None, dt=0.01, noise="uniform", gamma=18.0, seed=3):
    s = random_fluid(6.0, 3.0, seed=seed)
    ff = frame.ForceField([mdpd_term()])
    return frame.Simulation(
        s,
        ff,
        DPDVelocityVerlet(dt=dt, gamma=gamma, seed=seed, noise=noise),
        backend=frame.NumbaBackend(threads=threads),
    )


@pytest.mark.parametrize("noise", ["uniform", "gaussian"])
def test_momentum_conserved_every_step(noise):
    sim = short_sim(noise=noise)
    eng = sim.engine
    p0 = eng.vel.sum(0)
    scale = np.abs(eng.vel).sum()
    worst = 0.0
    for _ in range(30):
        sim.run(1)
        p = eng.vel.sum(0)
        worst = max(worst, np.abs(p - p0).max() / scale)
        p0 = p
    assert worst < 1e-12, worst
    assert np.abs(eng.force.sum(0)).max() < 1e-10 * np.abs(eng.force).max() * 10


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads")
def test_thread_count_independent_trajectory():
    a = short_sim(threads=1)
    a.run(60)
    b = short_sim(threads=2)
    b.run(60)
    assert np.array_equal(a.engine.pos, b.engine.pos)
    assert np.array_equal(a.engine.vel, b.engine.vel)
    c = short_sim(threads=2, seed=4)
    c.run(60)
    assert not np.array_equal(a.engine.pos, c.engine.pos)


def test_pair_noise_symmetric_and_unit_variance():
    """Random force alone (A = B = 0, v = 0): forces sum to zero and the kick
    variance per particle matches σ² Σ_j ω²/δt (uniform noise has unit variance)."""
    s = random_fluid(6.0, 3.0, seed=2)
    s.velocities[:] = 0.0
    ff = frame.ForceField([mdpd_term(A=0.0, B=0.0)])
    sim = frame.Simulation(s, ff, DPDVelocityVerlet(dt=1e-8, gamma=2.0, seed=7), backend=frame.NumbaBackend(threads=1))
    from frame_mdpd import reference as R

    _, r = R.pair_geometry(np.array(sim.engine.pos), s.box.lengths, np.array([True] * 3))
    w2 = (np.clip(1 - r, 0, None) ** 2).sum(1)
    expected = 2.0 * 2.0 * 1.0 / 1e-8 * w2.sum()  # Σ_i E|F_i|² = σ²/δt Σ_i Σ_j ω²
    acc = []
    for _ in range(40):
        sim.run(1)
        F = sim.engine.force
        assert np.abs(F.sum(0)).max() < 1e-9 * np.abs(F).max()
        acc.append((F**2).sum())
    assert np.mean(acc) == pytest.approx(expected, rel=0.04)


def test_pure_dpd_equation_of_state():
    """B = 0, A > 0 is Groot–Warren DPD. (i) High density, weak A (ρ = 8, A = 10):
    α = (p − ρk_BT)/(Aρ²) = 0.101 ± 0.001 (Groot & Warren 1997). (ii) ρ = 3,
    A = 25 against the precise value p = 23.637(2) at k_BT = 1 (Allen &
    Tildesley's DPD example, Lowe/Shardlow integrators), which shows that GW's α
    is ~9 % high there (α ≈ 0.092): the fit's accuracy holds only at high ρ."""
    res, _ = bulk_run(8.0, 4.0, 10.0, 0.0, gamma=4.5, n_equil=800, n_steps=2000)
    p, T = res["pressure"], res["temperature"]
    alpha = (p.value - 8.0 * T.value) / (10.0 * 64)
    err = np.hypot(p.error, 8.0 * T.error) / 640
    assert abs(alpha - 0.101) < 0.001 + 3 * err, (alpha, err)
    res, _ = bulk_run(3.0, 5.0, 25.0, 0.0, gamma=4.5, n_equil=1500, n_steps=2500)
    p = res["pressure"]
    assert abs(p.value - 23.637) < 3 * p.error + 0.05, p  # +0.05: T = 1 + O(δt²) heating allowance
    alpha3 = (p.value - 3.0) / 225.0
    assert 0.088 < alpha3 < 0.096, alpha3


def test_mdpd_temperature_and_warren_eos():
    """Thesis parameters at δt = 0.01: ⟨T⟩ = k_BT within 0.02, pressure compared
    with Warren's fit (its deviation is reported, not asserted tighter than 2.5)."""
    res, _ = bulk_run(6.0, 4.0, -40.0, 25.0, n_equil=800, n_steps=2500)
    T, p = res["temperature"], res["pressure"]
    assert abs(T.value - 1.0) < 0.02 + 2 * T.error, T
    pw, _ = warren_eos(6.0)
    print(
        f"MDPD rho=6: p = {p.value:.3f} ± {p.error:.3f}, Warren fit {float(pw):.3f}, T = {T.value:.4f} ± {T.error:.4f}"
    )
    assert abs(p.value - float(pw)) < 2.5 + 3 * p.error


@pytest.mark.slow
def test_heating_at_large_dt_measured():
    """DPD-VV (λ = 0.5) heats with δt: record ⟨T⟩ − k_BT at 0.01, 0.02, 0.03
    (0.04 blows up for the thesis fluid: test_blow_up_stops_with_clear_error)."""
    dev = {}
    for dt in (0.01, 0.02, 0.03):
        res, _ = bulk_run(6.0, 5.0, -40.0, 25.0, dt=dt, n_equil=int(8 / dt), n_steps=int(30 / dt))
        dev[dt] = (res["temperature"].value - 1.0, res["temperature"].error)
    print("T - kT:", dev)
    assert dev[0.03][0] > dev[0.02][0] > dev[0.01][0]
    assert abs(dev[0.01][0]) < 0.02


def test_blow_up_stops_with_clear_error():
    sim = short_sim(dt=0.5)
    with pytest.raises(frame.SimulationError) as exc:
        sim.run(200)
    assert exc.value.step is not None and exc.value.step <= 200
    assert exc.value.quantity


def test_van_der_waals_loop_phase_separates():
    """ρ = 3 lies inside Warren's van der Waals loop (dp/dρ < 0): the fluid must
    split into liquid and vapour (many empty unit cells; a Poisson gas at
    ρ = 3 leaves 5 % empty, the homogeneous ρ = 6 liquid none), not produce NaN."""
    assert warren_eos(3.0)[1] < 0
    _, s = bulk_run(3.0, 6.0, -40.0, 25.0, n_equil=1000, n_steps=10)
    assert np.isfinite(s.positions).all() and np.isfinite(s.velocities).all()
    c = np.floor(s.positions % 6.0).astype(int)
    counts = np.bincount((c[:, 0] * 6 + c[:, 1]) * 6 + c[:, 2], minlength=216)
    assert np.mean(counts == 0) > 0.15, np.mean(counts == 0)
    assert counts.std() > 2.0, counts.std()


def test_restart_reproduces_trajectory(tmp_path):
    ck = str(tmp_path / "ck.h5")
    a = short_sim()
    a.run(20)
    a.save_checkpoint(ck)
    a.run(20)
    b = short_sim()
    b.load_checkpoint(ck)
    b.run(20)
    assert np.array_equal(a.engine.pos, b.engine.pos)


def test_dpd_vv_needs_mdpd_term():
    s = random_fluid(3.0, 3.0)
    with pytest.raises(frame.UnsupportedError, match="mdpd"):
        frame.Simulation(s, frame.ForceField([frame.lj_term(r_cut=1.0)]), DPDVelocityVerlet(dt=0.01, gamma=4.5))
    with pytest.raises(frame.ValidationError, match="lam"):
        frame.Simulation(s, frame.ForceField([mdpd_term()]), DPDVelocityVerlet(dt=0.01, lam=2.0))


def test_gaussian_noise_quantile_is_exact():
    """The Gaussian pair noise is Φ⁻¹(u) of one keyed uniform: check Acklam's
    approximation against scipy's ndtri over the whole range (tails included)."""
    from scipy.special import ndtri

    from frame_mdpd.kernels import normal_ppf_array

    p = np.concatenate([np.logspace(-15, -1, 300), np.linspace(0.01, 0.99, 2001), 1 - np.logspace(-15, -1, 300)])
    assert np.allclose(normal_ppf_array(p), ndtri(p), rtol=2e-9, atol=1e-12)
