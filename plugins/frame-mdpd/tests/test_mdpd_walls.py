"""MDPD wall model (spec/mdpd.md section 3, (4.13), (4.14)): the tether and the
confinement against hand-computed forces, the wall cut, and a short channel
between tethered walls: the liquid stays in, and the walls neither heat nor cool
it (temperature of the liquid and of the wall within their errors of k_BT)."""

import numpy as np
import pytest

import frame
import frame_mdpd
from frame.testing import check_reanalysis
from frame_mdpd.walls import confinement_term, cut_walls, tether_term


def one_particle(x, tp, tv=(0, 0, 0), t=0.0, periodic=(True, True, True)):
    s = frame.System(
        np.array([x], float),
        frame.Box([4.0, 4.0, 4.0], periodic),
        units="dpd",
        groups={"wall": [0], "liquid": [0]},
        arrays={"tether_point": np.array([tp], float), "tether_velocity": np.array([tv], float)},
    )
    s.time = t
    return s


@pytest.mark.parametrize("backend", ["numba", "reference"])
def test_tether_force_follows_the_moving_point(backend):
    s = one_particle([1.0, 2.0, 3.9], [1.2, 1.9, 0.1], tv=[0.5, 0.0, -0.1], t=2.0)
    st = frame.Simulation(
        s, frame.ForceField([tether_term(k_s=3.0)]), frame.VelocityVerlet(dt=0.01), backend=backend
    ).engine.evaluate()
    r0 = np.array([1.2 + 1.0, 1.9, 0.1 - 0.2])
    d = np.array([1.0, 2.0, 3.9]) - r0
    d -= 4.0 * np.rint(d / 4.0)  # minimum image across z
    np.testing.assert_allclose(st.forces[0], -3.0 * d, rtol=1e-12, atol=1e-14)
    assert st.potential_energy == pytest.approx(1.5 * (d**2).sum(), rel=1e-12)


@pytest.mark.parametrize("backend", ["numba", "reference"])
@pytest.mark.parametrize("z,expect", [(3.4, -25.0 * (3.4 - 3.25)), (0.6, -25.0 * (0.6 - 0.75)), (2.0, 0.0), (3.2, 0.0)])
def test_confinement_pushes_back_beyond_the_planes(backend, z, expect):
    s = one_particle([1.0, 1.0, z], [0, 0, 0], periodic=(True, True, False))
    st = frame.Simulation(
        s,
        frame.ForceField([confinement_term(1.0, 3.0, d=0.25, k=25.0)]),
        frame.VelocityVerlet(dt=0.01),
        backend=backend,
    ).engine.evaluate()
    assert st.forces[0, 2] == pytest.approx(expect, abs=1e-12)
    assert st.forces[0, 0] == 0.0 and st.forces[0, 1] == 0.0
    assert st.virial[2, 2] == pytest.approx(expect * (expect / -25.0), abs=1e-12)  # (z - z_t) F_z (4.16)


def test_cut_walls_and_bad_input():
    rng = np.random.default_rng(0)
    s = frame.System(rng.random((600, 3)) * [5, 5, 8], frame.Box([5.0, 5.0, 8.0]), units="dpd")
    w = cut_walls(s, 2.0, 6.0, tether_velocity=[0.3, 0, 0])
    z = s.positions[:, 2]
    wall = (z < 2.0) | (z > 6.0)
    assert np.array_equal(np.sort(w.group("wall")), np.flatnonzero(wall))
    assert w.type_names[-1] == "S" and np.all(w.types[wall] == len(w.type_names) - 1)
    np.testing.assert_array_equal(w.arrays["tether_point"], s.positions)
    assert np.all(w.arrays["tether_velocity"][wall] == [0.3, 0, 0]) and np.all(w.arrays["tether_velocity"][~wall] == 0)
    assert w.box.periodic.tolist() == [True, True, False]
    with pytest.raises(frame.ValidationError, match="no wall"):
        cut_walls(s, -1.0, 9.0)
    with pytest.raises(frame.ValidationError, match="tether_point"):
        frame.Simulation(s, frame.ForceField([tether_term(groups=("all",))]), frame.VelocityVerlet(dt=0.01))
    with pytest.raises(frame.ValidationError, match="z_lo"):
        frame.Simulation(w, frame.ForceField([confinement_term(5.0, 3.0)]), frame.VelocityVerlet(dt=0.01))


def test_channel_between_tethered_walls_keeps_liquid_in_and_temperature():
    """6 × 6 × 10 box, ρ = 6 liquid equilibrated periodic, walls cut at z < 2 and
        z > 8 (k_s = 3, A_sl = −35, confinement d = 0.25, k = B), 1000 relaxation steps
        then 1500 sampled: no liquid particle deeper than 1 r_c into a wall (the push-back
    starts at 0.25 r_c; thermal excursions beyond it reach ~0.6 r_c), ⟨T⟩ of
        liquid and wall within 3 standard errors of k_BT = 1."""
    rng = np.random.default_rng(4)
    L = np.array([6.0, 6.0, 10.0])
    n = int(6 * L.prod())
    s = frame.System(rng.random((n, 3)) * L, frame.Box(L), velocities=rng.normal(0, 1, (n, 3)), units="dpd")
    ff = frame.ForceField([frame_mdpd.mdpd_term()])
    for dt, k in ((0.0025, 200), (0.01, 600)):
        sim = frame.Simulation(s, ff, frame_mdpd.DPDVelocityVerlet(dt=dt, kT=1.0, gamma=18.0, seed=k))
        sim.run(k)
        s = sim.to_system()
    w = cut_walls(s, 2.0, 8.0)
    ff = frame.ForceField(
        [
            frame_mdpd.mdpd_term(types=("A", "S"), pairs={("A", "S"): -35.0}),
            tether_term(k_s=3.0),
            confinement_term(2.0, 8.0, d=0.25, k=25.0),
        ]
    )
    sim = frame.Simulation(w, ff, frame_mdpd.DPDVelocityVerlet(dt=0.01, kT=1.0, gamma=18.0, seed=9))
    sim.run(1000)
    liq, wall = w.group("liquid"), w.group("wall")
    tl, tw, zmin, zmax = [], [], [], []
    for _ in range(30):
        sim.run(50)
        st = sim.engine.fetch({"positions", "velocities"})
        v = st.velocities
        tl.append((v[liq] ** 2).sum() / (3 * len(liq)))
        tw.append((v[wall] ** 2).sum() / (3 * len(wall)))
        zmin.append(st.positions[liq, 2].min())
        zmax.append(st.positions[liq, 2].max())
    assert min(zmin) > 2.0 - 1.0 and max(zmax) < 8.0 + 1.0  # none through half the 2 r_c wall
    for t in (np.array(tl), np.array(tw)):
        m, e = frame.block_average(t)
        assert abs(m - 1.0) < max(3 * e, 0.01), (m, e)


WALL_KW = dict(
    L_x=5.0,
    L_y=5.0,
    L_z=10.0,
    n_warm=50,
    n_equil=300,
    n_relax=300,
    n_steps=800,
    kinds="rough,fcc",
    bins=50,
    frame_every=200,
)


@pytest.fixture(scope="module")
def wall_run(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("wall") / "a")
    res = frame.scene("mdpd.wall", **WALL_KW).run(out=out, progress=False)
    check_reanalysis(out)  # the registry's re-analysis check (smoke_slow), on this run
    return res, out


def test_wall_kinds_layer_the_liquid_as_the_thesis_says(wall_run):
    """Frozen fcc(100) walls layer the liquid (density peaks far above the centre
    density), rough tethered walls do not; the liquid's temperature is k_BT within
    the δt = 0.01 offset of the bulk (1.004) at both."""
    res, out = wall_run
    fcc, rough = res["fcc_density_overshoot"], res["rough_density_overshoot"]
    assert fcc.value > 0.3 and fcc.value - rough.value > 5 * np.hypot(fcc.error, rough.error)
    assert rough.value < 0.1
    for kind in ("rough", "fcc"):
        t = res[f"{kind}_liquid_temperature"]
        assert abs(t.value - 1.0) < 0.012 + 3 * t.error, (kind, t)
        assert abs(res[f"{kind}_centre_density"].value - 6.05) < 0.15


def test_wall_scene_resumes_exactly(wall_run, tmp_path):
    from frame.testing import assert_resumes_exactly

    assert_resumes_exactly("mdpd.wall", WALL_KW, "mdpd.wall fcc", 500, tmp_path, reference=wall_run)


def test_wall_scene_refuses_bad_kinds():
    with pytest.raises(frame.ValidationError, match="kinds"):
        frame.scene("mdpd.wall", kinds="rough,glass")
    with pytest.raises(frame.ValidationError, match="channel"):
        frame.scene("mdpd.wall", L_z=6.0, wall=2.0)


def test_couette_between_moving_rough_walls(tmp_path):
    """Tether points moving at ±U = ±1 (4.13 with u): a linear v_x(z) through zero
    at the channel centre, the liquid at k_BT under shear, and Navier slip lengths
    (4.18) of a fraction of r_c, positive for partial wetting (A_sl = −35) as the
    thesis reports (negative only for complete wetting)."""
    kw = dict(
        L_x=5.0,
        L_y=5.0,
        L_z=10.0,
        n_warm=50,
        n_equil=300,
        n_relax=400,
        n_steps=1500,
        kinds="rough",
        shear_velocity=1.0,
        bins=50,
    )
    res = frame.scene("mdpd.wall", **kw).run(out=str(tmp_path / "c"), progress=False)
    b = res["rough_shear_rate"]
    assert b.value == pytest.approx(2.0 / 6.0, rel=0.5) and b.error < 0.1 * b.value  # walls 6 r_c apart, with slip
    for side in ("lower", "upper"):
        ls = res[f"rough_slip_length_{side}"]
        assert 0 < ls.value < 1.0 and ls.error < 0.5, (side, ls)
    t = res["rough_liquid_temperature"]
    assert abs(t.value - 1.0) < 0.015 + 3 * t.error
    with pytest.raises(frame.ValidationError, match="only rough"):
        frame.scene("mdpd.wall", kinds="rough,fcc", shear_velocity=0.5)
