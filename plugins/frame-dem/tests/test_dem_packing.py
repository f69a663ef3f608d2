"""Packing generator: density, overlaps, connectivity, g(r), determinism, shapes,
and the singularities of (3.1) and (3.2). References are independent of the
force kernels: brute-force NumPy distances, Monte Carlo volume sampling, finite
differences of the energy."""

import numpy as np
import pytest

import frame
from frame.testing import check_reanalysis
from frame_dem import packing as P
from frame_dem.stats import connected_fraction, contact_pairs, covered_fraction, packing_statistics, rdf, rdf_peaks
from frame_dem.terms import DELTA


def brute_distances(pos, L):
    d = pos[:, None, :] - pos[None, :, :]
    d -= L * np.rint(d / L)
    r = np.sqrt((d**2).sum(-1))
    return r[np.triu_indices(len(pos), 1)]


def test_fcc_fill():
    pos, L = P.fcc_fill(500, 0.55, seed=3)
    assert len(pos) == 500
    assert 500 * 4 / 3 * np.pi / L**3 == pytest.approx(0.55, rel=1e-12)
    assert brute_distances(pos, L).min() > 1.0 + DELTA  # halved diameters fit
    with pytest.raises(frame.ValidationError):
        P.fcc_fill(100, 0.70)


@pytest.mark.parametrize("f", [0.45, 0.64])
def test_density_overlap_and_connectivity(f):
    """Steps 1-3 at small N: the Monte Carlo volume fraction (independent of N, R, L
    bookkeeping) matches the request within 0.5 % absolute; after step 2 no pair
    overlaps (tolerance 0: every gap r - 2R >= 0, checked by brute force); after
    step 3 >= 99 % of the particles are in the largest contact cluster."""
    n = 400
    pos, L = P.fcc_fill(n, f, seed=1)
    pos = P.shake(pos, L, n_steps=300, seed=1)
    grown = P.grow(pos, L, seed=1)
    r = brute_distances(grown, L)
    assert r.min() >= 2.0 - 1e-12, f"overlap {2 - r.min():.3g} R after step 2"
    box = frame.Box([L] * 3)
    final = np.mod(P.form_contacts(np.mod(grown, L), box, np.ones(n), n_steps=6000), L)
    fs, err = covered_fraction(final, np.ones(n), box, n_samples=400_000, seed=7)
    assert abs(fs - f) < 0.005, (fs, err)
    pairs = contact_pairs(final, np.ones(n), box)
    assert connected_fraction(n, pairs) >= 0.99
    assert brute_distances(final, L).min() > 2.0 - DELTA  # never inside the singularity of (3.2)


@pytest.mark.slow
@pytest.mark.parametrize("f", [0.50, 0.55, 0.60])
def test_density_more(f):
    pos, rad, box = P.generate_packing(1000, f, seed=2)
    fs, err = covered_fraction(pos, rad, box, n_samples=400_000, seed=1)
    assert abs(fs - f) < 0.005
    assert packing_statistics(pos, rad, box)["connected_fraction"] >= 0.99


def test_same_seed_same_packing():
    kw = {"n_shake": 100, "n_contact": 300, "n_contact_max": 300}  # 300 steps of step 3, connected or not
    a = P.generate_packing(150, 0.5, seed=4, **kw)
    b = P.generate_packing(150, 0.5, seed=4, **kw)
    c = P.generate_packing(150, 0.5, seed=5, **kw)
    assert np.array_equal(a[0], b[0])
    assert not np.allclose(a[0], c[0])


def test_growth_backoff_and_jam_error():
    """A radius increment 10x too large forces stops and back-offs (each halves
    the time step and the increment per step) and still ends without overlap;
    an impossible target raises."""
    pos, L = P.fcc_fill(200, 0.62, seed=2)
    pos = P.shake(pos, L, n_steps=100, seed=2)
    log = P.PackingLog()
    g = P.grow(pos, L, ds=1e-3, dt=1e-3, log=log)
    assert log.backoffs > 0 and log.final_ds == pytest.approx(1e-3 * 0.5**log.backoffs)
    assert log.final_dt == pytest.approx(1e-3 * 0.5**log.backoffs)  # half the time step per back-off
    assert brute_distances(g, L).min() >= 2.0 - 1e-12
    with pytest.raises(frame.SimulationError, match="jammed|more than"):
        P.grow(pos, L, radius=1.2, ds=0.01, min_ds=1e-3, max_steps=3000)


@pytest.mark.slow
def test_rdf_peaks_060():
    """g(r) at 0.60: contact peak at 2R, split second peak near 2 sqrt(3) R and 4R (3 %).
    At 0.60 the 2 sqrt(3) part is a shoulder before a plateau: its position is the
    first local maximum (see rdf_peaks); needs the longer contact formation (Z ~ 5.4,
    the generator's default)."""
    pos, rad, box = P.generate_packing(3000, 0.60, seed=1)  # default contact formation: 30 000 steps
    r, g, c = rdf(pos, box, r_max=5.0, dr=0.02, return_counts=True)
    pk = rdf_peaks(r, g, counts=c)
    assert abs(pk["first"] - 2.0) < 0.03 * 2.0
    assert abs(pk["second_a"] - 2 * np.sqrt(3)) < 0.03 * 2 * np.sqrt(3)
    assert abs(pk["second_b"] - 4.0) < 0.03 * 4.0


def test_rdf_peaks_064_small():
    """The same g(r) features on a small dense packing (default run)."""
    pos, rad, box = P.generate_packing(800, 0.64, seed=1, n_contact=4000)
    r, g = rdf(pos, box, r_max=4.5, dr=0.02)
    pk = rdf_peaks(r, g)
    assert abs(pk["first"] - 2.0) < 0.03 * 2.0
    assert abs(pk["second_a"] - 2 * np.sqrt(3)) < 0.03 * 2 * np.sqrt(3)
    assert abs(pk["second_b"] - 4.0) < 0.03 * 4.0
    sel = (r > 2.1) & (r < 3.2)
    assert g[sel].min() < 0.8 < g[(r > 1.99) & (r < 2.03)].max()  # depletion after the contact peak


@pytest.mark.parametrize("shape", ["sphere", "cylinder", "gear"])
def test_cut_out_shapes(shape):
    pos, L = P.fcc_fill(1500, 0.6, seed=3)
    pos = np.mod(P.grow(P.shake(pos, L, n_steps=100, seed=3), L, ds=4e-4), L)
    box = frame.Box([L] * 3)
    size = 0.45 * L
    m = P.in_shape(pos, 0.5 * L, shape, size, height=0.9 * L)
    vol = {"sphere": 4 / 3 * np.pi * size**3, "cylinder": np.pi * size**2 * 0.9 * L}
    vol["gear"] = 0.5 * (1 + 0.8**2) * vol["cylinder"]
    assert m.sum() / len(pos) == pytest.approx(vol[shape] / L**3, rel=0.08)
    sp, sr = P.cut_out(pos, np.ones(len(pos)), box, shape, size, height=0.9 * L, n_bond=3000)
    assert len(sp) == m.sum()
    st = packing_statistics(sp, sr, None)
    assert st["connected_fraction"] >= 0.99
    assert st["max_overlap"] < DELTA


def _two(r, radius, kind, params):
    pos = np.array([[5.0, 5.0, 5.0], [5.0 + r, 5.0, 5.0]])
    s = frame.System(pos, frame.Box([20.0] * 3, [False] * 3), arrays={"radius": np.full(2, radius)}, units="dem")
    ff = frame.ForceField([frame.Term(kind, params=params)])
    from frame_dem.integrators import Overdamped

    return frame.Simulation(s, ff, Overdamped(dt=1e-6))


def test_singularity_3_1():
    Rp = 0.5
    sing = 2 * Rp - DELTA
    x = 1e-4
    sim = _two(sing + x, Rp, "dem_repulsion", {"epsilon": 1.0})
    f = sim.engine.force
    assert np.all(np.isfinite(f))
    assert -f[0, 0] == pytest.approx(1.0 / x**5, rel=1e-6)  # eps / x^5, repulsive
    with pytest.raises(frame.SimulationError, match=r"singularity of \(3.1\)"):
        _two(sing - 1e-6, Rp, "dem_repulsion", {"epsilon": 1.0})


def test_singularity_3_2_and_minimum():
    sing = 2.0 - DELTA
    sim = _two(sing + 1e-5, 1.0, "dem_contact", {})
    assert np.all(np.isfinite(sim.engine.force)) and sim.engine.force[1, 0] > 0
    with pytest.raises(frame.SimulationError, match=r"singularity of \(3.2\)"):
        _two(sing - 1e-7, 1.0, "dem_contact", {})
    # force vanishes at the minimum r = Theta, attractive beyond it
    assert abs(_two(2.0007, 1.0, "dem_contact", {}).engine.force[0, 0]) < 1e-3
    assert _two(2.05, 1.0, "dem_contact", {}).engine.force[0, 0] > 0  # particle 0 pulled towards +x


@pytest.mark.parametrize(
    "kind,params,radius,f",
    [("dem_repulsion", {"epsilon": 0.7, "gap_cut": 1.5}, 0.5, 0.3), ("dem_contact", {"epsilon": 1.3}, 1.0, 0.2)],
)
def test_forces_are_minus_energy_gradient(kind, params, radius, f):
    rng = np.random.default_rng(0)
    n = 40
    pos, L = P.fcc_fill(n, f, seed=1)
    pos = pos + rng.normal(scale=0.05, size=pos.shape)
    s = frame.System(pos, frame.Box([L] * 3), arrays={"radius": np.full(n, radius)}, units="dem")
    from frame_dem.integrators import Overdamped

    sim = frame.Simulation(s, frame.ForceField([frame.Term(kind, params=params)]), Overdamped(dt=1e-6))
    eng = sim.engine
    st = eng.evaluate()
    f0 = st.forces.copy()
    assert np.abs(f0).max() > 1e-3  # the configuration interacts
    h = 1e-6
    for i, a in [(0, 0), (3, 1), (7, 2)]:
        e = []
        for sgn in (1, -1):
            p = pos.copy()
            p[i, a] += sgn * h
            eng.set_positions(p)
            e.append(eng.evaluate().potential_energy)
        assert f0[i, a] == pytest.approx(-(e[0] - e[1]) / (2 * h), rel=1e-4, abs=1e-5)


def test_packing_scene(tmp_path):
    res = frame.scene(
        "dem.packing", n_particles=300, relative_density=0.6, n_shake=200, n_contact=3000, shape="cylinder", n_bond=2000
    ).run(out=str(tmp_path), progress=False)
    check_reanalysis(tmp_path)  # the registry's re-analysis check (smoke_slow), on this run
    for k in ("relative_density", "mean_coordination", "connected_fraction"):
        assert k in res
    assert res["relative_density"].value == pytest.approx(0.6, abs=1e-9)
    assert abs(res["relative_density_sampled"].value - 0.6) < 0.005
    assert res["connected_fraction"].value >= 0.99
    txt = np.loadtxt(tmp_path / "packing.txt")
    assert txt.shape == (300, 4) and np.all(txt[:, 3] == 1.0)
    import h5py

    with h5py.File(tmp_path / "packing.h5") as fh:
        assert fh["particles/all/position/value"].shape == (1, 300, 3)
        assert fh["particles/all/radius"].shape == (300,)
    assert (tmp_path / "summary.json").exists() and (tmp_path / "packing.png").exists()
    assert res["shape_connected_fraction"].value >= 0.98  # 167-particle cylinder: 2 surface particles may stay loose


@pytest.mark.parametrize(
    "kind,params,radius,f",
    [("dem_repulsion", {"epsilon": 0.7, "gap_cut": 1.5}, 0.5, 0.3), ("dem_contact", {"epsilon": 1.3}, 1.0, 0.2)],
)
def test_gap_and_stiffness_match_brute_force(kind, params, radius, f):
    """What the capped integrators read: per particle the smallest gap to a
    singularity and the diagonal stiffness sum, from the half-list kernel
    (each pair once, written to both sides) against an O(N²) NumPy sum."""
    rng = np.random.default_rng(1)
    n = 60
    pos, L = P.fcc_fill(n, f, seed=2)
    pos = np.mod(pos + rng.normal(scale=0.05, size=pos.shape), L)
    rad = np.full(n, radius) * (1 + 0.02 * rng.random(n))
    s = frame.System(pos, frame.Box([L] * 3), arrays={"radius": rad}, units="dem")
    from frame_dem.integrators import Overdamped

    sim = frame.Simulation(s, frame.ForceField([frame.Term(kind, params=params)]), Overdamped(dt=1e-6))
    t = sim.engine.terms[0]
    d = pos[:, None, :] - pos[None, :, :]
    d -= L * np.rint(d / L)
    r = np.sqrt((d**2).sum(-1))
    np.fill_diagonal(r, np.inf)
    rs = rad[:, None] + rad[None, :]
    eps = params["epsilon"]
    if kind == "dem_repulsion":
        x, rb, xc = r - rs + DELTA, np.ones_like(r), params["gap_cut"]
        inside = x < xc
        fmag = eps / x**5
        k = 5 * fmag / x + fmag / r
        no_gap = xc
    else:
        rb = 0.5 * rs
        x, xc = r / rb - 2 + DELTA, 2.5 - 2 + DELTA  # default r_cut = 2.5 Rb
        a = (2.0007 - 2 + DELTA) ** 3
        inside = x < xc
        fmag = eps * (a / x**5 - 1 / x**2) / rb
        k = np.abs(eps * (5 * a / x**6 - 2 / x**3) / rb**2) + np.abs(fmag / r)
        no_gap = 1e300
    assert inside.sum() > 2 * n  # the configuration interacts
    gap = np.where(inside, x * rb, no_gap).min(1)
    stiff = np.where(inside, k, 0.0).sum(1)
    np.testing.assert_allclose(t.min_gap, np.minimum(gap, no_gap), rtol=1e-12)
    np.testing.assert_allclose(t.stiffness, stiff, rtol=1e-10)
    assert (t.bad == -1).all()


def test_rdf_peak_finder_resolves_a_sharp_subpeak_and_ignores_noise():
    """rdf_peaks on synthetic g(r): a narrow spike at 2 sqrt(3) R on a rising
    plateau (as in a 10^5-particle packing at 0.60) is found in the raw g when
    the bin counts make it significant, while the running mean smears it to the
    plateau; pure Poisson noise on the plateau without a spike gives no raw
    peak (the smoothed rule is used)."""
    rng = np.random.default_rng(3)
    r = np.arange(0.01, 5.0, 0.02)
    plateau = 0.6 + 0.7 / (1 + np.exp(-(r - 3.35) / 0.05)) + 0.3 * np.exp(-(((r - 3.96) / 0.03) ** 2))
    spike = 0.12 * np.exp(-(((r - 2 * np.sqrt(3)) / 0.012) ** 2))
    mean_counts = 2e5 * r**2 / 25
    for with_spike, scale, expect_raw in [(True, 1.0, True), (False, 1e-3, False)]:
        g0 = plateau + (spike if with_spike else 0.0)
        c = rng.poisson(g0 * mean_counts * scale)
        g = c / (mean_counts * scale)
        with_counts = rdf_peaks(r, g, counts=c)
        smoothed = rdf_peaks(r, g)
        if expect_raw:
            assert abs(with_counts["second_a"] - 2 * np.sqrt(3)) <= 0.021
            assert smoothed["second_a"] > 3.5  # the running mean loses it
        else:
            assert with_counts["second_a"] == smoothed["second_a"]


# ------------------------------------------------- step 3 to convergence
def test_convergence_criterion_stops_a_plateau_and_not_a_rise():
    from frame_dem.packing import z_converged

    t = np.arange(1, 30)
    plateau = 6.0 - 2.0 * np.exp(-t / 3.0)  # saturates: increments shrink geometrically
    rising = 4.0 + 0.05 * t  # still rising by 0.05 per check
    creeping = 5.0 + 0.06 * np.log(2.0**t)  # logarithmic creep: +0.042 per doubling
    stop = [k for k in range(1, len(t) + 1) if z_converged(list(plateau[:k]), 0.01)]
    assert stop and stop[0] == int(np.argmax(np.abs(np.diff(plateau)) <= 0.01)) + 2
    assert not any(z_converged(list(rising[:k]), 0.01) for k in range(1, len(t) + 1))
    assert not any(z_converged(list(creeping[:k]), 0.02) for k in range(1, len(t) + 1))
    assert not z_converged([5.0], 0.01)  # one check is not a convergence
    with pytest.raises(frame.ValidationError, match="tolerance"):
        z_converged([1.0, 1.0], 0.0)


def test_contact_formation_runs_until_converged_or_says_it_hit_the_cap():
    from frame_dem.packing import ContactHistory, generate_packing

    h = ContactHistory()
    generate_packing(
        300, 0.64, seed=3, n_shake=100, n_contact=1000, contact_tolerance=0.05, n_contact_max=30000, contact_history=h
    )
    assert h.converged and len(h.z) >= 2 and abs(h.z[-1] - h.z[-2]) <= 0.05
    assert h.steps[:3] == [1000, 2000, 4000]  # geometric checks
    assert all(abs(a - b) > 0.05 for a, b in zip(h.z[:-2], h.z[1:-1]))  # it did not stop earlier
    assert h.steps == sorted(h.steps) and h.steps[-1] <= 30000
    h2 = ContactHistory()
    generate_packing(
        300, 0.6, seed=3, n_shake=100, n_contact=1000, contact_tolerance=1e-9, n_contact_max=3000, contact_history=h2
    )
    assert h2.converged is False and h2.steps == [1000, 2000, 3000]
    assert h2.z[-1] > h2.z[0]


@pytest.mark.parametrize(
    "kw,msg",
    [
        ({"contact_tolerance": 0.0}, "contact_tolerance"),
        ({"contact_tolerance": -1.0}, "contact_tolerance"),
        ({"n_contact_max": 0}, "n_contact_max"),
    ],
)
def test_bad_convergence_settings_are_refused(kw, msg):
    with pytest.raises(frame.ValidationError, match=msg):
        frame.scene("dem.packing", **kw)


def test_scene_reports_cap_on_stderr_and_in_summary(tmp_path, capsys):
    res = frame.scene(
        "dem.packing", n_particles=300, n_shake=100, n_contact=500, contact_tolerance=1e-9, n_contact_max=1000
    ).run(out=str(tmp_path / "p"), progress=False)
    assert res["contact_converged"].value is False
    assert "hit its cap of 1000 steps" in capsys.readouterr().err
    import json

    s = json.load(open(tmp_path / "p" / "summary.json"))
    assert s["results"]["contact_converged"]["value"] is False and s["results"]["contact_steps"]["value"] == 1000
    assert len(res["contact_z_history"].value) == 2


@pytest.mark.slow
def test_z_converges_at_064():
    """Step 3 at f = 0.64 (N = 1000) stops on the criterion, not the cap: the
    last two checks (a doubling of the steps apart) within the tolerance, and
    every earlier pair of checks further apart. (At f = 0.60 Z still rises by
    ~0.3 per doubling at 10^5 steps; see the plugin README.)"""
    from frame_dem.packing import ContactHistory, generate_packing

    h = ContactHistory()
    pos, rad, box = generate_packing(
        1000, 0.64, seed=1, n_contact=5000, contact_tolerance=0.02, n_contact_max=320000, contact_history=h
    )
    assert h.converged, (h.steps, h.z)
    assert abs(h.z[-1] - h.z[-2]) <= 0.02 and all(abs(b - a) > 0.02 for a, b in zip(h.z[:-2], h.z[1:-1]))
    st = packing_statistics(pos, rad, box, volume=box.volume)
    assert st["mean_coordination"] == pytest.approx(h.z[-1])  # the criterion's Z is the packing's
    assert st["mean_coordination"] > 6.0 and st["connected_fraction"] > 0.99


@pytest.mark.slow
def test_z_at_060_creeps_less_than_003_per_doubling():
    """At f = 0.60 (N = 1000) Z does not converge to the default tolerance: it creeps
    up logarithmically, Z = 4.53, 5.11, 5.55, 5.82, 5.90, 5.97, 6.00, 6.02 at 10 k ...
    1.28 M steps (changes 0.070, 0.026, 0.024 over the last three doublings; at
    N = 10^4: 0.031, 0.030 from 160 k to 640 k). What holds and is checked here: by
    640 k steps the change per doubling is within 0.03, Z of the packing the
    criterion's, above 5.95, fully connected. About 4 min on one core."""
    from frame_dem.packing import ContactHistory, generate_packing

    h = ContactHistory()
    pos, rad, box = generate_packing(
        1000, 0.60, seed=1, n_contact=10000, contact_tolerance=0.03, n_contact_max=640000, contact_history=h
    )
    assert h.converged, (h.steps, h.z)
    assert abs(h.z[-1] - h.z[-2]) <= 0.03 and h.steps[-1] >= 320000  # not before the creep regime
    st = packing_statistics(pos, rad, box, volume=box.volume)
    assert st["mean_coordination"] == pytest.approx(h.z[-1])
    assert st["mean_coordination"] > 5.95 and st["connected_fraction"] > 0.99


def test_a_block_cut_short_by_the_cap_is_not_a_convergence():
    """The criterion compares checks a doubling apart; the last block before the
    cap is shorter, so a small change there does not count as converged."""
    from frame_dem.packing import ContactHistory, generate_packing

    h = ContactHistory()
    generate_packing(
        300, 0.64, seed=3, n_shake=100, n_contact=1000, contact_tolerance=0.1, n_contact_max=2100, contact_history=h
    )  # checks at 1000, 2000, 2100
    assert h.steps == [1000, 2000, 2100] and abs(h.z[1] - h.z[0]) > 0.1 and abs(h.z[-1] - h.z[-2]) <= 0.1
    assert h.converged is False


def test_a_stored_packing_is_analysed_again_with_another_rdf_range(tmp_path):
    """dem.packing is staged: g(r) of a stored run is recomputed to another range
    from rundata.h5 (the bins they share are the same), and nothing else changes."""
    out = str(tmp_path / "p")
    smoke = frame.registry.get_registry().scene("dem.packing").smoke_overrides
    frame.scene("dem.packing", **smoke).run(out=out, progress=False)
    a = frame.analyse_run(out, write=False)
    b = frame.analyse_run(out, {"rdf_r_max": 4.5}, write=False)
    assert a["rdf_r"].value[-1] > 4.9 and b["rdf_r"].value[-1] < 4.5
    n = len(b["rdf"].value) - 1  # the last bin of a histogram is closed on the right
    np.testing.assert_array_equal(b["rdf"].value[:n], a["rdf"].value[:n])
    for k in ("mean_coordination", "relative_density_sampled", "shape_mean_coordination", "contact_steps"):
        assert b[k].value == a[k].value, k
