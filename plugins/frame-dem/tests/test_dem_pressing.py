"""Coube contact law with history, die walls, punch, stress (3.8-3.10), restart."""

import shutil

import numba
import numpy as np
import pytest

import frame
from frame.testing import check_reanalysis
from frame_dem import kernels as K
from frame_dem.observables import PressingObservable, cylindrical_stress, macroscopic_stress, pair_stress
from frame_dem.pressing import die_packing, pressing_model, sound_speed_reduced

KL = np.pi * (2 + np.pi) / np.sqrt(3)
I, J = 28.654, 3010.2


def coube_ref(delta, dmin, R=1.0, s=1.0):
    """Independent NumPy transcription of (3.3)/(3.4)."""
    if delta <= 0:
        return 0.0
    if delta >= dmin:
        return KL * s * R * delta
    X = I + J * dmin / (2 * R)
    return max(0.0, s * R * ((X / 2) * delta - (X / 2 - KL) * dmin))


def test_coube_continuous_and_never_attractive():
    rng = np.random.default_rng(0)
    for dmin in (1e-4, 0.01, 0.05, 0.2, 0.5):
        at = K.coube_normal_force(dmin, dmin, 1.0, 2.0, I, J)
        below = K.coube_normal_force(dmin * (1 - 1e-9), dmin, 1.0, 2.0, I, J)
        assert at == pytest.approx(KL * 2.0 * dmin, rel=1e-12)
        assert below == pytest.approx(at, rel=1e-6)
    d = rng.random(2000) * 0.3
    dm = rng.random(2000) * 0.3
    f = np.array([K.coube_normal_force(a, b, 1.3, 1.0, I, J) for a, b in zip(d, dm)])
    assert np.all(f >= 0.0)
    ref = np.array([coube_ref(a, b, 1.3) for a, b in zip(d, dm)])
    assert np.allclose(f, ref, rtol=1e-12, atol=1e-15)
    # the unloading branch reaches zero at delta0 = dmin (1 - 2 k_L / X) and stays there
    dmin = 0.1
    X = I + J * dmin / 2
    d0 = dmin * (1 - 2 * KL / X)
    assert K.coube_normal_force(d0 * 1.0001, dmin, 1.0, 1.0, I, J) > 0
    assert K.coube_normal_force(d0 * 0.9999, dmin, 1.0, 1.0, I, J) == 0.0


def _pair_sim(r0, damping=0.0):
    pos = np.array([[10.0, 10.0, 10.0], [10.0 + r0, 10.0, 10.0]])
    s = frame.System(pos, frame.Box([30.0] * 3, [False] * 3), arrays={"radius": np.ones(2)}, units="dem")
    ff = frame.ForceField([frame.Term("dem_coube", params={"sigma_n": 1.0, "damping": damping})])
    return frame.Simulation(s, ff, frame.VelocityVerlet(dt=1e-3), backend=frame.NumbaBackend(skin=0.3))


def test_loading_unloading_reloading_follows_history():
    """Prescribed overlap path 0 -> 0.08 -> 0.03 -> 0.12 -> 0: the force follows
    loading, the unloading branch of delta_min = 0.08 on the way back and on
    reloading, then loading again past 0.08, unloading from 0.12. Every position
    change forces a neighbour-list rebuild (set_positions), so the history also
    survives rebuilds."""
    sim = _pair_sim(2.0)
    eng = sim.engine
    path = np.concatenate(
        [np.linspace(0, 0.08, 9), np.linspace(0.08, 0.03, 6), np.linspace(0.03, 0.12, 10), np.linspace(0.12, 0.0, 13)]
    )
    dmin = 0.0
    builds = eng.n_builds
    for d in path:
        p = eng.pos.copy()
        p[1, 0] = p[0, 0] + 2.0 - d
        eng.set_positions(p)
        eng.compute_forces()
        dmin = max(dmin, d)
        expect = coube_ref(d, dmin)
        assert eng.force[1, 0] == pytest.approx(expect, rel=1e-9, abs=1e-12), (d, dmin)
        assert eng.force[0, 0] == pytest.approx(-eng.force[1, 0], rel=1e-12, abs=1e-15)
    assert eng.n_builds - builds >= len(path)
    assert eng.terms[0].pair_history().lookup(0, 1) == pytest.approx(0.12)


def test_history_survives_separation_beyond_list():
    sim = _pair_sim(1.95)
    eng = sim.engine
    p = eng.pos.copy()
    p[1, 0] += 6.0  # far outside the list range
    eng.set_positions(p)
    eng.compute_forces()
    assert len(eng.nbrs) == 0
    p[1, 0] = p[0, 0] + 1.99  # back, inside the unloading range of delta_min 0.05
    eng.set_positions(p)
    eng.compute_forces()
    assert eng.force[1, 0] == pytest.approx(coube_ref(0.01, 0.05), rel=1e-9)


def test_damping_3_5():
    sim = _pair_sim(1.9, damping=0.7)
    eng = sim.engine
    eng.vel[1, 0] = 0.3  # separating: v_ij . e_ij = -0.3 for i = 0 (e from 1 to 0)
    eng.compute_forces()
    f0 = coube_ref(0.1, 0.1)
    assert eng.force[0, 0] == pytest.approx(-(f0 - 0.7 * 0.3), rel=1e-12)


def test_stress_hand_computed():
    """(3.8) on a fixed 3-particle configuration against forces computed by hand."""
    pos = np.array([[0.0, 0.0, 0.0], [1.9, 0.0, 0.0], [0.0, 1.2, 1.5]])
    s = frame.System(pos + 10, frame.Box([30.0] * 3, [False] * 3), arrays={"radius": np.ones(3)}, units="dem")
    ff = frame.ForceField([frame.Term("dem_coube", params={"sigma_n": 2.0, "damping": 0.0})])
    sim = frame.Simulation(s, ff, frame.VelocityVerlet(dt=1e-3))
    st = sim.engine.fetch({"per_particle_virial", "positions"})
    w = st.extra["per_particle_virial"]
    V = 123.0
    pairs, forces = [], []
    for i, j in [(0, 1), (0, 2), (1, 2)]:
        d = pos[i] - pos[j]
        r = np.linalg.norm(d)
        f = coube_ref(2.0 - r, 2.0 - r, 1.0, 2.0) * d / r
        pairs.append((i, j))
        forces.append(f)
    ref = pair_stress(pos, forces, pairs, V)
    # by hand: pair (0,1): F = k_L 2 * 0.1 along x, r = 1.9 -> sigma_xx = F r / V; pair (0,2) r = sqrt(3.69)
    r02 = np.sqrt(1.2**2 + 1.5**2)
    f02 = KL * 2.0 * (2 - r02)
    hand = np.zeros((3, 3))
    hand[0, 0] = KL * 2.0 * 0.1 * 1.9 / V
    e = np.array([0.0, -1.2, -1.5]) / r02
    hand += f02 * r02 * np.outer(e, e) / V
    assert np.allclose(ref, hand, rtol=1e-12)
    assert np.allclose(macroscopic_stress(w, V), hand, rtol=1e-10, atol=1e-14)
    # cylindrical components about the axis through particle 0: particle 1 at theta = 0,
    # particle 2 at theta = 90 deg (its rr is the yy of its own share)
    cyl = cylindrical_stress(pos, w, V, axis_xy=(0.0, 0.0))
    ww = [np.array([[x[0], x[1], x[2]], [x[1], x[3], x[4]], [x[2], x[4], x[5]]]) for x in w]
    rr = (ww[1][0, 0] + ww[2][1, 1] + ww[0][0, 0]) / V  # particle 0 sits on the axis: theta = atan2(0, 0) = 0
    assert cyl["sigma_rr"] == pytest.approx(rr, rel=1e-12)
    assert cyl["sigma_zz"] == pytest.approx(hand[2, 2], rel=1e-10)
    assert cyl["sigma_rz"] == pytest.approx((ww[1][0, 2] + ww[2][1, 2] + ww[0][0, 2]) / V, rel=1e-12)


@pytest.fixture(scope="module")
def die():
    return die_packing(150, 0.40, seed=3, n_shake=100, n_contact=0, max_block_density=0.55)


def _press(die, dt=0.02, speed=0.02, pressure=0.3, obs_every=100, **kw):
    pos, rad, r_die, h = die
    system, ff, integ = pressing_model(pos, rad, r_die, h, pressure, speed * sound_speed_reduced(), dt)
    return frame.Simulation(system, ff, integ, observables=[PressingObservable(every=obs_every)], **kw)


def test_restart_equals_uninterrupted(die, tmp_path):
    ck = str(tmp_path / "ck.h5")
    a = _press(die, checkpoint=ck, checkpoint_every=600)
    a.run(600)
    shutil.copy(ck, tmp_path / "mid.h5")
    a.run(600)
    b = _press(die, checkpoint=str(tmp_path / "mid.h5"), restart=True)
    assert b.step == 600
    b.run(600)
    assert np.array_equal(a.engine.pos, b.engine.pos)
    assert np.array_equal(a.engine.vel, b.engine.vel)
    da = [t for t in a.engine.terms if hasattr(t, "z_punch")][0]
    db = [t for t in b.engine.terms if hasattr(t, "z_punch")][0]
    assert da.z_punch == db.z_punch < die[3]
    ha, hb = a.engine.terms[0].pair_history(), b.engine.terms[0].pair_history()
    assert len(ha.keys) > 10 and np.array_equal(ha.keys, hb.keys) and np.array_equal(ha.values, hb.values)
    assert np.array_equal(a.observables[0].array("sigma_zz"), b.observables[0].array("sigma_zz"))


def test_quasi_static_equilibrium_stress_equals_punch_pressure(die):
    """Pressed to rest: the punch reaction equals P A, and (3.8) sigma_zz equals P
    (with V = A (H - 2R)); independently, the virial theorem: the pair sum equals
    minus the sum over particles of z_i F_wall,z,i (wall forces by hand)."""
    P = 0.3
    sim = _press(die, pressure=P, speed=0.02)
    eng = sim.engine
    for _ in range(60):
        sim.run(500)
        if abs(eng.integ.punch_velocity) < 1e-4 * sound_speed_reduced() * 0.02:
            break
    obs = sim.observables[0]
    assert obs.array("punch_pressure")[-1] == pytest.approx(P, rel=0.01)
    assert obs.array("sigma_zz")[-1] == pytest.approx(P, rel=0.05)  # + wall overlaps: (H - 2R + 2 delta_w)/(H - 2R)
    pos = eng.pos
    d = [t for t in eng.terms if hasattr(t, "z_punch")][0]
    R = 1.0
    top = np.clip(R - (d.z_punch - pos[:, 2]), 0, None) * 2 * KL
    bot = np.clip(R - pos[:, 2], 0, None) * 2 * KL
    boundary = -(pos[:, 2] * (bot - top)).sum()
    w_zz = obs.array("sigma_zz")[-1] * obs.array("stress_volume")[-1]
    assert w_zz == pytest.approx(-boundary, rel=0.02) if boundary < 0 else w_zz == pytest.approx(boundary, rel=0.02)
    assert obs.array("relative_density")[-1] > obs.array("relative_density")[0] + 0.1
    assert 0 < obs.array("sigma_rr")[-1] < obs.array("sigma_zz")[-1]


@pytest.mark.parametrize("what", ["dt", "speed"])
def test_too_large_dt_or_punch_speed_is_detected(die, what):
    kw = {"dt": 1.0} if what == "dt" else {"speed": 1.0, "pressure": 50.0}
    sim = _press(die, **kw)
    with pytest.raises(frame.SimulationError, match="time step or the punch speed"):
        sim.run(20000)


def test_pressing_scene(tmp_path):
    res = frame.scene(
        "dem.pressing",
        n_particles=150,
        n_contact=200,
        max_time=600.0,
        sample_every=100,
        frame_every=1000,
        punch_speed=0.02,
    ).run(out=str(tmp_path), progress=False)
    check_reanalysis(tmp_path)  # the registry's re-analysis check (smoke_slow), on this run
    for k in ("final_relative_density", "final_mean_coordination", "axial_to_radial_stress_ratio"):
        assert k in res and np.isfinite(res[k].value)
    assert res["final_relative_density"].value > 0.6
    assert res["final_punch_pressure"].value == pytest.approx(370e6, rel=0.02)
    assert (tmp_path / "pressing.png").exists() and (tmp_path / "trajectory.h5").exists()
    # staged: the comparison with (3.12) of the stored run again, rearrangement ending later
    again = frame.analyse_run(str(tmp_path), {"rearrangement_fraction": 0.2}, write=False)
    assert again["rearrangement_end_density"].value > res["rearrangement_end_density"].value + 0.02
    assert again["storakers_sigma_zz"].value != res["storakers_sigma_zz"].value
    for k in ("final_relative_density", "final_sigma_zz", "axial_to_radial_stress_ratio", "final_log_strain"):
        assert again[k].value == res[k].value, k


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads")
@pytest.mark.parametrize("term", ["dem_coube", "dem_contact"])
def test_thread_count_independent(term):
    """Newton's-third-law kernels over the colour schedule (here x-plane blocks:
    8 cells per edge): 1 and 2 threads give the same trajectory to the bit, and
    the forces sum to zero (each pair once, F_j = -F_i)."""
    a = 2 * np.sqrt(2) * (0.99 if term == "dem_coube" else 1.0006)  # fcc, nearest neighbours at 1.98 / 2.0012 R
    pos, L = frame.fcc_lattice(8, 4 / a**3)
    rng = np.random.default_rng(5)
    pos = pos + rng.normal(scale=0.002 if term == "dem_coube" else 0.0001, size=pos.shape)
    n = len(pos)
    params = {"sigma_n": 1.0, "damping": 0.5} if term == "dem_coube" else {"epsilon": 1.0}
    out = []
    for threads in (1, 2):
        s = frame.System(
            pos,
            frame.Box(L),
            arrays={"radius": np.ones(n)},
            units="dem",
            velocities=rng.normal(scale=0.01, size=(n, 3)) if threads == 1 else out[0][2],
        )
        from frame_dem.integrators import Damped

        integ = frame.VelocityVerlet(dt=0.005) if term == "dem_coube" else Damped(dt=1e-3, gamma=1.0)
        sim = frame.Simulation(
            s,
            frame.ForceField([frame.Term(term, params=params)]),
            integ,
            backend=frame.NumbaBackend(skin=0.2, threads=threads),
        )
        assert sim.engine.hlist.ncell[0] >= 8
        f = sim.engine.force
        assert np.abs(f).max() > 1e-3 and np.abs(f.sum(0)).max() < 1e-12 * np.abs(f).sum()
        v0 = s.velocities.copy()
        sim.run(40)
        out.append((sim.engine.pos.copy(), sim.engine.vel.copy(), v0))
    assert np.array_equal(out[0][0], out[1][0]) and np.array_equal(out[0][1], out[1][1])
