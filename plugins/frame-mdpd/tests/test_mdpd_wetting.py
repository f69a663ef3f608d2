"""Static wetting (spec/mdpd.md section 4, (4.15)–(4.17)): the analysis routes on
synthetic data with known answers, the wall builders, the momentum balance of
the wall model, and the two scenes — Young's angle from pressure-tensor
tensions against the meniscus' circle fit on the same model."""

import numpy as np
import pytest

import frame
import frame_mdpd
from frame.testing import check_reanalysis
from frame_mdpd.walls import (
    confinement_term,
    cut_walls,
    restart_clock,
    select,
    tether_extension,
    tether_particles,
    tether_term,
)
from frame_mdpd.wetting import circle_contact_angle, fit_circle, interface_positions, young_angle


def meniscus_points(theta, h=4.0, apex=5.0, n=17, noise=0.0, seed=0):
    """Interface x(z) of a circular meniscus meeting walls z = ±h at θ (liquid at
    smaller x): R = h/|cos θ|; a wetting meniscus (θ < 90°) has its centre on the
    vacuum side."""
    c = np.cos(np.radians(theta))
    R = h / abs(c)
    z = np.linspace(-0.8 * h, 0.8 * h, n)
    if c > 0:
        x = apex + R - np.sqrt(R * R - z * z)
    else:
        x = apex - R + np.sqrt(R * R - z * z)
    return x + np.random.default_rng(seed).normal(0, noise, n), z


@pytest.mark.parametrize("theta", [20.0, 55.0, 85.0, 110.0, 150.0])
def test_circle_fit_gives_the_angle_where_the_circle_meets_the_wall(theta):
    x, z = meniscus_points(theta)
    xc, zc, R = fit_circle(x, z)
    assert R == pytest.approx(4.0 / abs(np.cos(np.radians(theta))), rel=1e-6)
    for wall in (-4.0, 4.0):
        assert circle_contact_angle(xc, zc, R, wall, x) == pytest.approx(theta, abs=1e-5)
    # liquid on the other side: the supplement
    assert circle_contact_angle(xc, zc, R, 4.0, x, liquid_side=+1) == pytest.approx(180.0 - theta, abs=1e-5)
    # noise of 0.03 r_c on 17 points moves the angle by a few degrees at most
    xn, zn = meniscus_points(theta, noise=0.03, seed=3)
    assert circle_contact_angle(*fit_circle(xn, zn), 4.0, xn) == pytest.approx(theta, abs=4.0)


def test_circle_that_does_not_reach_the_wall_is_complete_wetting():
    t = np.linspace(-1.2, 1.2, 15)
    x, z = 3.0 - 3.0 * np.cos(t), 3.0 * np.sin(t)  # R = 3 inside a gap of ±4
    xc, zc, R = fit_circle(x, z)
    assert circle_contact_angle(xc, zc, R, 4.0, x) == 0.0
    with pytest.raises(frame.ValidationError, match="3 interface points"):
        fit_circle([1.0, 2.0], [0.0, 1.0])


def test_interface_positions_of_tanh_profiles():
    xc = (np.arange(80) + 0.5) * 0.25
    x0 = np.array([8.0, 9.3, 11.1, np.nan])
    rho = 3.0 * (1 - np.tanh((xc[None, :] - np.nan_to_num(x0, nan=-5.0)[:, None]) / 0.7))
    got = interface_positions(rho, xc, 3.0, x_start=3.0)
    np.testing.assert_allclose(got[:3], x0[:3], atol=0.01)
    assert np.isnan(got[3])  # no liquid at x_start: no interface


def test_young_angle_and_its_error():
    th, e, c, ce = young_angle(12.0, 8.0, 7.5, (0.1, 0.2, 0.15))
    assert c == pytest.approx(4.0 / 7.5) and th == pytest.approx(np.degrees(np.arccos(4.0 / 7.5)))

    # error against finite differences of θ(γ_sv, γ_sl, γ_lv)
    def f(a, b, g):
        return np.degrees(np.arccos((a - b) / g))

    h = 1e-6
    grads = [
        (f(12 + h, 8, 7.5) - f(12 - h, 8, 7.5)) / (2 * h),
        (f(12, 8 + h, 7.5) - f(12, 8 - h, 7.5)) / (2 * h),
        (f(12, 8, 7.5 + h) - f(12, 8, 7.5 - h)) / (2 * h),
    ]
    assert e == pytest.approx(np.sqrt(sum((gi * ei) ** 2 for gi, ei in zip(grads, (0.1, 0.2, 0.15)))), rel=1e-5)
    assert young_angle(20.0, 8.0, 7.5)[0] == 0.0  # S = γ_sv − γ_sl − γ_lv > 0: complete wetting
    with pytest.raises(frame.ValidationError, match="gamma_lv"):
        young_angle(1.0, 0.0, 0.0)


def liquid(L, seed=2, steps=300):
    rng = np.random.default_rng(seed)
    L = np.asarray(L, float)
    n = int(6 * L.prod())
    s = frame.System(rng.random((n, 3)) * L, frame.Box(L), velocities=rng.normal(0, 1, (n, 3)), units="dpd")
    ff = frame.ForceField([frame_mdpd.mdpd_term()])
    for dt, k in ((0.0025, 100), (0.01, steps)):
        sim = frame.Simulation(s, ff, frame_mdpd.DPDVelocityVerlet(dt=dt, kT=1.0, gamma=18.0, seed=k))
        sim.run(k)
        s = sim.to_system()
    return s


def test_select_tether_particles_and_restart_clock():
    rng = np.random.default_rng(1)
    s = frame.System(rng.random((300, 3)) * [4, 4, 8], frame.Box([4.0, 4.0, 8.0]), units="dpd")
    w = cut_walls(s, 2.0, 6.0, tether_velocity=lambda x: np.where(x[:, 2:3] > 4, 0.5, -0.5) * [1.0, 0, 0])
    piston = np.zeros(w.n, bool)
    piston[w.group("liquid")] = True
    piston &= w.positions[:, 0] < 1.0
    w2 = tether_particles(w, piston)
    assert set(w2.group("wall")) == set(w.group("wall")) | set(np.flatnonzero(piston))
    assert np.all(w2.arrays["tether_velocity"][piston] == 0)  # a fixed piston
    np.testing.assert_array_equal(
        w2.arrays["tether_velocity"][w.group("wall")], w.arrays["tether_velocity"][w.group("wall")]
    )
    keep = w2.positions[:, 0] < 3.0
    w3 = select(w2, keep)
    assert w3.n == keep.sum()
    np.testing.assert_array_equal(
        w3.positions[w3.group("wall")], w2.positions[np.intersect1d(w2.group("wall"), np.flatnonzero(keep))]
    )
    np.testing.assert_array_equal(w3.arrays["tether_point"], w2.arrays["tether_point"][keep])
    # restart_clock: the same forces at time t and after folding u t into the tether points
    w3.time = 3.7
    ff = frame.ForceField([tether_term(k_s=3.0)])
    f0 = frame.Simulation(w3, ff, frame.VelocityVerlet(dt=0.01)).engine.evaluate().forces
    w4 = restart_clock(w3.copy())
    assert w4.time == 0.0 and w4.step == 0
    f1 = frame.Simulation(w4, ff, frame.VelocityVerlet(dt=0.01)).engine.evaluate().forces
    np.testing.assert_allclose(f1, f0, atol=1e-12)
    assert tether_extension(w4) == pytest.approx(tether_extension(w3), rel=1e-12)


def test_momentum_balance_of_the_wall_model():
    """The pair forces (conservative, dissipative, random) are pairwise and cancel;
    the tethers (springs to prescribed points) and the confinement are external.
    So per DPD velocity-Verlet step the total momentum of liquid + walls changes
    by exactly ½ δt (F_ext(t) + F_ext(t + δt)), to round-off (moving tethers)."""
    s = liquid([4.0, 4.0, 7.0], steps=200)
    w = cut_walls(s, 1.5, 5.5, tether_velocity=lambda x: np.where(x[:, 2:3] > 3.5, 0.7, -0.7) * [1.0, 0, 0])
    ext = frame.ForceField([tether_term(k_s=3.0), confinement_term(1.5, 5.5, d=0.25, k=25.0)])
    ff = frame.ForceField([frame_mdpd.mdpd_term(types=("A", "S"), pairs={("A", "S"): -35.0}), *ext.terms])
    dt = 0.01
    sim = frame.Simulation(w, ff, frame_mdpd.DPDVelocityVerlet(dt=dt, kT=1.0, gamma=18.0, seed=5))
    sim.run(50)

    def state():
        s2 = sim.to_system()
        f = frame.Simulation(s2, ext, frame.VelocityVerlet(dt=dt)).engine.evaluate().forces.sum(0)
        return (s2.masses[:, None] * s2.velocities).sum(0), f

    p0, f0 = state()
    worst = 0.0
    for _ in range(10):
        sim.run(1)
        p1, f1 = state()
        worst = max(worst, float(np.abs(p1 - p0 - 0.5 * dt * (f0 + f1)).max()))
        assert np.abs(f0).max() > 1.0  # the external forces are not negligible
        p0, f0 = p1, f1
    assert worst < 1e-9, worst


def test_wetting_scenes_refuse_bad_input():
    with pytest.raises(frame.ValidationError, match="k_s"):
        frame.scene("mdpd.young", k_s=0.5)
    with pytest.raises(frame.ValidationError, match="k_s"):
        frame.scene("mdpd.meniscus", k_s=0.5)
    with pytest.raises(frame.ValidationError, match="blocks"):
        frame.scene("mdpd.meniscus", n_steps=500, block=50)
    with pytest.raises(frame.ValidationError, match="discard"):
        frame.scene("mdpd.meniscus", n_steps=4000, discard=3600)
    with pytest.raises(frame.ValidationError, match="discard"):
        frame.scene("mdpd.dynamic_contact_angle", n_steps=4000, discard=4000)


YOUNG_KW = dict(
    L_x=5.0, L_y=5.0, film=6.0, gap=6.0, n_warm=50, n_equil=300, n_relax=300, n_steps=2500, bins=128, frame_every=500
)
MEN_KW = dict(
    L_y=3.0,
    gap=7.0,
    liquid=7.0,
    vacuum=6.0,
    n_warm=50,
    n_equil=300,
    n_relax=1000,
    n_steps=2500,
    block=25,
    frame_every=500,
)


@pytest.fixture(scope="module")
def young_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("young") / "y"
    res = frame.scene("mdpd.young", **YOUNG_KW).run(out=str(out), progress=False)
    check_reanalysis(out)  # the registry's re-analysis check (smoke_slow), on this run
    return res


def test_young_gamma_lv_is_the_slab_surface_tension(young_run):
    """The film's free surface is a liquid–vapour interface: γ_lv equals mdpd.slab's
    σ (README: paper preset 7.56 ± 0.06, test-area 7.62 ± 0.09) within its error and
    the thin film's finite size; the liquid stays at k_BT."""
    g = young_run["gamma_lv"]
    assert abs(g.value - 7.56) < 3 * g.error + 0.3, g
    t = young_run["liquid_temperature"]
    assert abs(t.value - 1.0) < 0.012 + 3 * t.error


@pytest.fixture(scope="module")
def meniscus_pair(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("men") / "m")
    res = frame.scene("mdpd.meniscus", **MEN_KW).run(out=out, progress=False)
    check_reanalysis(out)  # the registry's re-analysis check (smoke_slow), on this run
    return res, out


@pytest.fixture(scope="module")
def meniscus_run(meniscus_pair):
    return meniscus_pair[0]


def test_meniscus_resumes_exactly(meniscus_pair, tmp_path):
    """Interrupted in the sampling phase (the block density maps are checkpointed
    with the run) and resumed: every result and the trajectory equal to the bit."""
    from frame.testing import assert_resumes_exactly

    assert_resumes_exactly("mdpd.meniscus", MEN_KW, "mdpd.meniscus sample", 1030, tmp_path, reference=meniscus_pair)


def test_young_and_meniscus_agree_at_partial_wetting(young_run, meniscus_run):
    """A_sl = −35, k_s = 3 (small boxes, short runs): both routes give a partial-
    wetting angle and agree within 3 combined errors; the piston holds."""
    m = meniscus_run
    ty, tm = young_run["contact_angle"], m["contact_angle"]
    assert 15 < ty.value < 85 and 15 < tm.value < 85, (ty, tm)
    assert abs(ty.value - tm.value) < 3 * np.hypot(ty.error, tm.error), (ty, tm)
    assert m["piston_leak"].value == 0


def test_discard_leaves_out_the_start_of_a_stored_run(meniscus_pair):
    """``discard`` (an analysis parameter) drops the first block maps: the re-analysed
    angle is the blocked mean of the remaining block fits, the drift of a steady series
    is within its error, and a discard that leaves fewer than two maps is refused."""
    from frame.scene import analyse_run
    from frame_mdpd.wetting_scenes import MDPDMeniscus, angle_drift

    res, out = meniscus_pair
    per = MEN_KW["block"] * MEN_KW.get("sample_every", 10)
    later = analyse_run(out, {"discard": per}, write=False)
    assert later["contact_angle"].value != res["contact_angle"].value
    assert later["contact_angle"].doc.startswith("circle fit")
    n_maps = MEN_KW["n_steps"] // per
    assert f"mean of {n_maps - 1} block maps" in later["contact_angle"].doc or not np.isfinite(
        later["contact_angle"].value
    )
    with pytest.raises(frame.ValidationError, match="discard"):
        analyse_run(out, {"discard": MEN_KW["n_steps"]}, write=False)
    assert MDPDMeniscus.discarded_blocks({"block": 5, "sample_every": 10, "discard": 51}, 10) == 2
    rng = np.random.default_rng(3)
    flat = angle_drift(40 + rng.normal(0, 2, 64), 500)
    assert abs(flat.value) < 3 * flat.error and "steady from 0 sampled steps" in flat.doc
    ramp = angle_drift(np.concatenate([np.linspace(60, 40, 24), 40 + rng.normal(0, 0.5, 40)]), 500)
    assert ramp.value < -2 * ramp.error, ramp
    assert "steady from" in ramp.doc and "steady from 0 " not in ramp.doc


def test_a_parameter_added_after_the_run_takes_its_default(meniscus_pair, tmp_path):
    """A run folder written before ``discard`` existed (its run.json lacks it) is analysed
    with discard's default, 0, not with the value today's preset gives it (the paper
    preset: 25 000, which would leave no block map of this short run): the results are
    the run's own."""
    import json
    import shutil

    from frame.scene import analyse_run

    res, out = meniscus_pair
    old = tmp_path / "old"
    shutil.copytree(out, old)
    rec = json.load(open(old / "run.json"))
    del rec["parameters"]["discard"]
    rec["preset"] = "paper"
    (old / "run.json").write_text(json.dumps(rec))
    again = analyse_run(str(old), write=False)
    assert again["contact_angle"].value == res["contact_angle"].value
    assert again["contact_angle"].error == res["contact_angle"].error


def test_navier_slip_of_known_profiles():
    """(4.18) on exact profiles: a line v = a + b z between walls at ±U that meets
    each wall's speed L_s beyond the interface; a parabola with slip."""
    from frame_mdpd.flow_scenes import navier_slip

    lo, hi, U, Ls = 2.0, 8.0, 1.0, 0.4
    b = 2 * U / (hi - lo + 2 * Ls)
    a = -U - b * (lo - Ls)  # v(lo − L_s) = −U
    cov = np.diag([1e-6, 1e-8])
    assert navier_slip(np.array([a, b]), cov, lo, -U, 1.0)[0] == pytest.approx(Ls, rel=1e-12)
    assert navier_slip(np.array([a, b]), cov, hi, U, -1.0)[0] == pytest.approx(Ls, rel=1e-12)
    # Poiseuille v = c (z − lo + L_s)(hi + L_s − z), zero L_s beyond each wall: (4.18)
    # takes the slope at the wall, v(lo) = L v'(lo), so L = L_s (H + L_s)/H, H = hi − lo
    c = 0.05
    coef = c * np.array([(-lo + Ls) * (hi + Ls), (hi + Ls) - (-lo + Ls), -1.0])
    for zw, inward in ((lo, 1.0), (hi, -1.0)):
        ls, err = navier_slip(coef, np.eye(3) * 1e-10, zw, 0.0, inward)
        assert ls == pytest.approx(Ls * (hi - lo + Ls) / (hi - lo), rel=1e-10) and err > 0


def test_couette_slip_length_does_not_depend_on_U(tmp_path):
    """Rough walls (A_sl = −35, k_s = 3) sheared at U = 0.5 and 2 (twice the thermal
    velocity): each slip length a positive fraction of r_c, the set consistent with
    one L_s (χ²/dof small), the liquid at k_BT within 1.5 % under shear."""
    kw = dict(
        L_x=5.0, L_y=5.0, L_z=10.0, n_warm=50, n_equil=300, n_relax=1500, n_steps=2000, bins=50, velocities="0.5,2.0"
    )
    res = frame.scene("mdpd.couette", **kw).run(out=str(tmp_path / "c"), progress=False)
    for U in ("0.5", "2"):
        for side in ("lower", "upper"):
            ls = res[f"U{U}_slip_length_{side}"]
            assert 0 < ls.value < 1.0, (U, side, ls)
        t = res[f"U{U}_liquid_temperature"]
        assert abs(t.value - 1.0) < 0.015 + 3 * t.error, (U, t)
    assert res["slip_length_chi2"].value < 4.0, res["slip_length_chi2"]
    sr = res["shear_rates"].value
    assert sr[1] / sr[0] == pytest.approx(4.0, rel=0.1)  # linear response in U


def test_wall_poiseuille_flux_viscosity_and_slip(tmp_path):
    """Body force g = 0.1 on the liquid between rough walls: steady (no drift
    between halves), the mass flux the same through every x plane, the
    viscosity from the parabola's curvature equal to the bulk double-Poiseuille
    η (README: 7.63 ± 0.07) within 10 %, positive slip at partial wetting."""
    kw = dict(L_x=5.0, L_y=5.0, L_z=10.0, n_warm=50, n_equil=300, n_relax=3000, n_steps=3000, bins=50, g=0.1)
    res = frame.scene("mdpd.wall_poiseuille", **kw).run(out=str(tmp_path / "p"), progress=False)
    check_reanalysis(tmp_path / "p")  # the registry's re-analysis check (smoke_slow), on this run
    d = res["flow_velocity_drift"]
    assert abs(d.value) < 4 * d.error + 0.01, d
    assert res["flow_mass_flux_spread"].value < 0.05
    assert res["viscosity"].value == pytest.approx(7.63, rel=0.1), res["viscosity"]
    assert 0 < res["slip_length"].value < 1.0, res["slip_length"]
    t = res["flow_liquid_temperature"]
    assert abs(t.value - 1.0) < 0.015 + 3 * t.error


def test_driven_walls_raise_the_contact_angle(meniscus_run, tmp_path):
    """Walls driven at U = 0.4 under the same meniscus (Ca ≈ 0.4): the contact line
    advances over dry wall, θ_D exceeds the static θ₀ by more than 3 combined
    errors (Cox: θ_D³ − θ₀³ ∝ Ca > 0); the liquid rolls (the mean liquid velocity
    next to the walls points along the walls' motion, −x, and along +x in the
    middle of the channel); Ca = ηU/σ as stated."""
    kw = {**MEN_KW, "U": 0.4, "n_relax": 800, "segment": 500, "max_relax": 2000, "n_steps": 2000}
    sc = frame.scene("mdpd.dynamic_contact_angle", **kw)
    d = sc.run(out=str(tmp_path / "d"), progress=False)
    check_reanalysis(tmp_path / "d")  # the registry's re-analysis check (smoke_slow), on this run
    td, t0 = d["contact_angle_dynamic"], meniscus_run["contact_angle"]
    assert td.value - t0.value > 3 * np.hypot(td.error, t0.error), (td, t0)
    assert d["capillary_number"].value == pytest.approx(7.63 * 0.4 / 7.56)
    vx = frame.RunData.load(str(tmp_path / "d")).observable("map").velocity_map()[0]  # the stored run's flow
    z = (np.arange(vx.shape[0]) + 0.5) * sc.lengths()[2] / vx.shape[0]
    x = (np.arange(vx.shape[1]) + 0.5) * sc.lengths()[0] / vx.shape[1]
    col = (x > 3.0) & (x < 6.0)
    lo, hi = 2.0, sc.lengths()[2] - 2.0
    near = ((z > lo) & (z < lo + 1.0)) | ((z < hi) & (z > hi - 1.0))
    mid = np.abs(z - 0.5 * sc.lengths()[2]) < 1.0
    assert np.nanmean(vx[np.ix_(near, col)]) < -0.05 and np.nanmean(vx[np.ix_(mid, col)]) > 0.02


def test_theta_ca_fits_recover_synthetic_laws():
    from frame_mdpd.dynamics import fit_theta_ca

    ca = np.array([0.05, 0.1, 0.2, 0.4])
    th = np.degrees(np.cbrt(np.radians(40.0) ** 3 + 9 * 1.2 * ca))
    f = fit_theta_ca(ca, th, np.full(4, 0.5), law="cox")
    assert f.derived["ln_r_over_s"][0] == pytest.approx(1.2, rel=1e-8)
    assert np.degrees(f.derived["theta0"][0]) == pytest.approx(40.0, rel=1e-8)
    from frame.continuum import eggers_theta

    the = np.degrees(eggers_theta(ca, 30.0))
    g = fit_theta_ca(ca, the, np.full(4, 0.5), law="eggers")
    assert g.derived["r_over_lambda"][0] == pytest.approx(30.0, rel=1e-8)
    with pytest.raises(frame.ValidationError, match="law"):
        fit_theta_ca(ca, th, law="blake")


def test_theta_ca_sweep_reuses_finished_runs_and_combines_seeds(tmp_path, monkeypatch):
    """The multi-seed sweep reads completed runs from their summary.json (no
    simulation: the scene factory is made to fail), averages θ_D over seeds with the
    larger of the seed scatter's and the block errors' standard error, and recovers a
    synthetic Cox law (θ₀ = 55°, ln(R/s) = 1.4) with θ₀ free and fixed."""
    import json

    import frame_mdpd.dynamics as dyn

    rng = np.random.default_rng(7)
    us = [0.025, 0.05, 0.1, 0.2]
    truth = {u: float(np.degrees(np.cbrt(np.radians(55.0) ** 3 + 9 * 1.4 * 7.63 * u / 7.56))) for u in us}
    seen = {}
    for u in us:
        for seed in (1, 2, 3):
            th = truth[u] + rng.normal(0, 0.3)
            seen.setdefault(u, []).append(th)
            d = tmp_path / "A_sl=-35" / f"U={u:g}" / f"seed={seed}"
            d.mkdir(parents=True)
            res = {
                "contact_angle_dynamic": {"value": th, "error": 0.1},
                "capillary_number": {"value": 7.63 * u / 7.56, "error": None},
                "contact_angle_dynamic_drift": {"value": 0.0, "error": 0.2},
                "steady": {"value": 1, "error": None},
            }
            (d / "summary.json").write_text(json.dumps({"status": "complete", "results": res}))
            # the run record of that set-up: what frame.batch compares before it reuses a run
            sc = frame.scene("mdpd.dynamic_contact_angle", A_sl=-35.0, k_s=3.0, U=u, seed=seed)
            rec = {"scene": sc.name, "preset": "default", "parameters": sc.params, "backend": None}
            (d / "run.json").write_text(json.dumps(rec, default=str))

    def no_runs(*a, **k):
        raise AssertionError("a finished run was run again")

    monkeypatch.setattr(frame.Scene, "run", no_runs)
    doc = dyn.theta_ca_sweep(us, A_sl=(-35.0,), theta0={-35.0: 55.0}, seeds=(1, 2, 3), out=str(tmp_path))
    s = doc["series"][0]
    for row, u in zip(s["rows"], us):
        th = np.array(seen[u])
        assert row["theta"] == pytest.approx(th.mean())
        assert row["theta_error"] == pytest.approx(max(th.std(ddof=1) / np.sqrt(3), np.sqrt(3 * 0.01) / 3))
    ln, ln_e = s["derived"]["ln_r_over_s"]
    assert abs(ln - 1.4) < 3 * ln_e and ln_e < 0.2
    assert abs(s["theta0_fitted_deg"][0] - 55.0) < 3 * s["theta0_fitted_deg"][1]
    fx = s["fixed_theta0"]["derived"]["ln_r_over_s"]
    assert abs(fx[0] - 1.4) < 3 * fx[1]
    assert (tmp_path / "theta_ca.png").exists()


# ------------------------------------------------------------- slow: study size
@pytest.mark.slow
@pytest.mark.parametrize("A_sl", [-35.0, -32.5])
def test_young_and_meniscus_agree_at_default_size(A_sl, tmp_path):
    """Default presets (Young: 6 × 6 × 18, 5000 sampled steps; meniscus: gap 8,
    5000 relaxation + 4000 sampled steps), k_s = 3: the two routes agree within 2
    combined standard errors at two partial-wetting A_sl; γ_lv of the film is the
    slab's σ."""
    y = frame.scene("mdpd.young", A_sl=A_sl).run(out=str(tmp_path / "y"), progress=False)
    m = frame.scene("mdpd.meniscus", A_sl=A_sl).run(out=str(tmp_path / "m"), progress=False)
    ty, tm = y["contact_angle"], m["contact_angle"]
    assert abs(ty.value - tm.value) < 2 * np.hypot(ty.error, tm.error), (ty, tm)
    assert 30 < ty.value < 85 and ty.error < 6
    assert abs(y["gamma_lv"].value - 7.56) < 3 * y["gamma_lv"].error + 0.2


@pytest.mark.slow
def test_laplace_route_agrees_with_the_circle_fit(tmp_path):
    """mdpd.meniscus at gap 8, A_sl = −32.5, a 16 r_c column, 15 000 sampled steps: the
    liquid's pressure in the column gives R_L = γ_lv/(p_coex − p_l) (the Laplace route,
    mechanics only) and the circle fit its own radius and angle (geometry only); the
    two angles agree within 2.5 combined standard errors (bench/results: 71.8 ± 0.9°
    against 71.9 ± 1.4° at 40 000 steps), and the liquid is under tension."""
    m = frame.scene("mdpd.meniscus", A_sl=-32.5, liquid=16.0, n_steps=15000, backend_options={"threads": 1}).run(
        out=str(tmp_path / "m"), progress=False
    )
    tc, tl = m["contact_angle"], m["contact_angle_laplace"]
    assert abs(tc.value - tl.value) < 2.5 * np.hypot(tc.error, tl.error), (tc, tl)
    assert 55 < tl.value < 85 and tl.error < 5, tl
    assert m["liquid_pressure"].value < frame_mdpd.constants.COEX_PRESSURE.value - 3 * m["liquid_pressure"].error


@pytest.mark.slow
def test_complete_wetting_by_both_routes(tmp_path):
    """A_sl = −40, k_s = 12.5: the spreading coefficient γ_sv − γ_sl − γ_lv is
    positive beyond 3 standard errors (Young: θ₀ = 0), and the meniscus' circle
    is tangent to the walls within its error (θ₀ < 3 σ above zero, and < 15°)."""
    y = frame.scene("mdpd.young", A_sl=-40.0, k_s=12.5).run(out=str(tmp_path / "y"), progress=False)
    m = frame.scene("mdpd.meniscus", A_sl=-40.0, k_s=12.5).run(out=str(tmp_path / "m"), progress=False)
    s = y["spreading_coefficient"]
    assert s.value > 3 * s.error and y["contact_angle"].value == 0.0, s
    tm = m["contact_angle"]
    assert tm.value < 15.0 and tm.value < 3 * tm.error + 5.0, tm


def test_couette_far_beyond_the_thermal_velocity(tmp_path, capsys):
    """Walls at ±6 (six thermal velocities, a 5 r_c channel): the liquid no longer
    follows the walls (shear rate far below 2U/gap — the scene says so on stderr
    and in ``wall_coupling``), and the DPD thermostat still holds its temperature
    within the 5 % tolerance; at ±1 the coupling is near 1."""
    kw = dict(L_x=4.0, L_y=4.0, L_z=9.0, n_warm=50, n_equil=200, n_relax=300, n_steps=400, bins=36, velocities="1,6")
    r = frame.scene("mdpd.couette", **kw).run(out=str(tmp_path / "c"), progress=False)
    assert r["U6_wall_coupling"].value < 0.3 and r["U1_wall_coupling"].value > 0.7
    assert "U = 6" in capsys.readouterr().err
    t = r["U6_liquid_temperature"]
    assert abs(t.value - 1.0) < 0.05


@pytest.mark.slow
def test_slip_length_orders_with_wetting(tmp_path):
    """Default Couette (8 × 8 × 14, U = 0.5, 1, 2): L_s is independent of U at each
    A_sl (χ²/dof < 3), larger at the less hydrophilic wall (−32.5 above −37.5 by 3
    combined errors) and negative at complete wetting (−40, k_s = 12.5): the wall
    velocity is reached inside the liquid."""
    out = {}
    for a, k in ((-40.0, 12.5), (-37.5, 3.0), (-32.5, 3.0)):
        out[a] = frame.scene("mdpd.couette", A_sl=a, k_s=k).run(out=str(tmp_path / f"c{a}"), progress=False)
        assert out[a]["slip_length_chi2"].value < 3.0, (a, out[a]["slip_length_chi2"])
    hi, lo = out[-32.5]["slip_length"], out[-37.5]["slip_length"]
    assert hi.value - lo.value > 3 * np.hypot(hi.error, lo.error), (hi, lo)
    c = out[-40.0]["slip_length"]
    assert c.value < -2 * c.error, c


@pytest.fixture(scope="module")
def static_35(tmp_path_factory):
    """mdpd.meniscus at A_sl = −35, k_s = 3, 12 000 sampled steps (U = 0 of the dynamic set-up)."""
    return frame.scene("mdpd.meniscus", A_sl=-35.0, k_s=3.0, n_steps=12000).run(
        out=str(tmp_path_factory.mktemp("static35")), progress=False
    )


@pytest.mark.slow
def test_dynamic_angle_independent_of_piston_position(tmp_path):
    """Steady θ_D at fixed Ca (A_sl = −35, U = 0.1, 8 000 sampled steps) is the same with
    the piston 8 or 12 r_c behind the meniscus (within 3 combined standard errors),
    each run's second half agrees with its first (drift within 3 errors), and both
    are steady."""
    kw = dict(A_sl=-35.0, k_s=3.0, U=0.1, n_steps=8000)
    a = frame.scene("mdpd.dynamic_contact_angle", **kw).run(out=str(tmp_path / "l8"), progress=False)
    b = frame.scene("mdpd.dynamic_contact_angle", liquid=12.0, **kw).run(out=str(tmp_path / "l12"), progress=False)
    assert b["meniscus_position"].value - a["meniscus_position"].value > 1.5  # the meniscus sits further out
    for r in (a, b):
        d = r["contact_angle_dynamic_drift"]
        assert r["steady"].value == 1 and abs(d.value) < 3 * d.error, d
    ta, tb = a["contact_angle_dynamic"], b["contact_angle_dynamic"]
    assert abs(ta.value - tb.value) < 3 * np.hypot(ta.error, tb.error), (ta, tb)


@pytest.mark.slow
def test_dynamic_angle_approaches_the_static_angle_as_ca_falls(static_35, tmp_path):
    """A_sl = −35, k_s = 3, 12 000 sampled steps: at Ca = 0.0126 θ_D lies within 3
    combined errors plus Cox's own rise at R/s = 4 (θ³ − θ₀³ = 9 Ca ln 4, about 3°
    here) of the static θ₀ of the same set-up, while at Ca = 0.1 it stands clearly
    above it (by more than 3 combined errors)."""
    t0 = static_35["contact_angle"]
    lo = frame.scene("mdpd.dynamic_contact_angle", A_sl=-35.0, k_s=3.0, U=0.0125, n_steps=12000).run(
        out=str(tmp_path / "lo"), progress=False
    )
    hi = frame.scene("mdpd.dynamic_contact_angle", A_sl=-35.0, k_s=3.0, U=0.1, n_steps=12000).run(
        out=str(tmp_path / "hi"), progress=False
    )
    ca = lo["capillary_number"].value
    cox = np.degrees(np.cbrt(np.radians(t0.value) ** 3 + 9 * ca * np.log(4.0))) - t0.value
    tl, th = lo["contact_angle_dynamic"], hi["contact_angle_dynamic"]
    assert abs(tl.value - t0.value) < 3 * np.hypot(tl.error, t0.error) + cox, (tl, t0, cox)
    assert th.value - t0.value > 3 * np.hypot(th.error, t0.error), (th, t0)
