"""The driven slug of atomistic.contact_line: builder, drive, y-thermostat, the
Au–CH_x virial, the meniscus and layer analysis, and a tiny run."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

import frame
from frame.testing import check_reanalysis
from frame_atomistic.builders import FIRST_LAYER_NM, propane_gold_slug, to_system
from frame_atomistic.contact_line import find_layers, rescale_velocities_y, slug_integrity, slug_menisci


@pytest.mark.parametrize("prewet", [False, True])
def test_slug_assembly_geometry_and_groups(prewet):
    asm = propane_gold_slug(
        cells_y=8, b=3.5, wall_length=10.0, slug_length=5.0, prewet=prewet, fixed_length=2.0, seed=3
    )
    info, L = asm.info, asm.box
    lo, hi = info["surface_z"]
    assert hi - lo == pytest.approx(3.5)
    # walls periodic along x: whole cells, spanning the box (spacing a/√2 through the boundary)
    surf = asm.gold[asm.gold_layer == asm.gold_layer.max()]
    xs = np.unique(np.round(np.mod(surf[:, 0], L[0]), 6))
    step = 0.408 / np.sqrt(2)
    assert np.allclose(np.diff(xs), step, atol=1e-6) and L[0] - (xs[-1] - xs[0]) == pytest.approx(step, abs=1e-6)
    s = to_system(asm, temperature=150.0, seed=4)
    slug = s.positions[s.groups["slug"]]
    x0, x1 = info["slug_x"]
    assert slug[:, 0].min() >= x0 - 1e-9 and slug[:, 0].max() <= x1 + 1e-9
    assert slug[:, 2].min() > lo + 0.25 and slug[:, 2].max() < hi - 0.25
    # no overlaps with the gold
    t = cKDTree(np.mod(s.positions[s.groups["au"]], L), boxsize=L)
    assert t.query(np.mod(s.positions[s.groups["propane"]], L))[0].min() >= 0.25 - 1e-9
    if prewet:
        mono = s.positions[s.groups["monolayer"]][1::3]
        d = np.minimum(np.abs(mono[:, 2] - lo), np.abs(mono[:, 2] - hi))
        assert np.allclose(d, FIRST_LAYER_NM, atol=0.05)
        fx = s.positions[s.groups["propane_fixed"]][1::3, 0]
        dist0 = np.abs(np.mod(fx + L[0] / 2, L[0]) - L[0] / 2)  # from x = 0 through the boundary
        assert info["n_fixed_molecules"] > 0 and np.all(dist0 < 1.0 + 1e-9)
        assert np.all(s.velocities[s.groups["propane_fixed"]] == 0)
    else:
        assert len(s.groups["monolayer"]) == 0


def test_slug_assembly_refuses_bad_geometry():
    with pytest.raises(frame.ValidationError, match="narrower than the first adsorbed layers"):
        propane_gold_slug(b=1.6)
    with pytest.raises(frame.ValidationError, match="menisci do not"):
        propane_gold_slug(wall_length=8.0, slug_length=6.0)
    with pytest.raises(frame.ValidationError, match="fixed_length"):
        propane_gold_slug(wall_length=10.0, slug_length=5.0, prewet=True, fixed_length=4.5)


def test_rescale_velocities_y_sets_the_y_temperature_only_and_is_idempotent():
    from frame.terms import _lj_example

    s, term = _lj_example()
    s.velocities[:] = np.random.default_rng(2).normal(0, 1.3, s.velocities.shape)
    sim = frame.Simulation(s, frame.ForceField([term]), frame.VelocityVerlet(dt=0.002), backend="reference")
    idx = np.arange(0, 27, 2)
    v0 = np.array(sim.engine.get_checkpoint()["velocities"])
    f1 = rescale_velocities_y(sim.engine, idx, s.masses, 0.8)
    v1 = np.array(sim.engine.get_checkpoint()["velocities"])
    m = s.masses[idx]
    vy = v1[idx, 1]
    mean = (m * vy).sum() / m.sum()
    assert (m * (vy - mean) ** 2).sum() / len(idx) == pytest.approx(0.8, rel=1e-12)
    assert mean == pytest.approx((m * v0[idx, 1]).sum() / m.sum(), abs=1e-12)  # momentum kept
    assert np.array_equal(v1[:, [0, 2]], v0[:, [0, 2]])  # x, z untouched
    others = np.setdiff1d(np.arange(27), idx)
    assert np.array_equal(v1[others], v0[others])
    assert f1 != pytest.approx(1.0)
    assert rescale_velocities_y(sim.engine, idx, s.masses, 0.8) == pytest.approx(1.0, abs=1e-12)
    sim.close()


def test_au_ch_site_virial_against_brute_force():
    """PropaneVirial(gold=True): the Au–CH_x pairs' share of Σ_i w_i,xz equals a
    brute-force double loop over every Au–CH_x pair (minimum image, r < 2.5 σ)."""
    from frame_atomistic.builders import propane_gold_slit
    from frame_atomistic.forcefield import PROPANE
    from frame_atomistic.observables import PropaneVirial

    asm = propane_gold_slit(size=(4, 4), b=2.2, density=600.0, seed=5)
    s = to_system(asm)
    x = s.positions + np.random.default_rng(1).normal(0, 0.01, s.positions.shape)
    L = s.box.lengths
    with_gold = PropaneVirial(s, gold=True).site_virial(x, L, 0, 2).sum()
    sub = to_system(propane=s.positions[s.group("propane")], box=L)
    only = PropaneVirial(sub).site_virial(x[s.group("propane")], L, 0, 2).sum()
    e, sg = PROPANE["au_ch"]
    xp, xg = x[s.group("propane")], x[s.group("au")]
    d = xp[:, None, :] - xg[None, :, :]
    d -= L * np.rint(d / L)
    r2 = (d**2).sum(-1)
    inside = r2 < (2.5 * sg) ** 2
    s6 = (sg**2 / r2) ** 3
    fr = np.where(inside, 24 * e * (2 * s6**2 - s6) / r2, 0.0)
    brute = float((fr * d[..., 0] * d[..., 2]).sum())
    assert inside.sum() > 200
    assert with_gold - only == pytest.approx(brute, rel=1e-10, abs=1e-8)
    with pytest.raises(frame.ValidationError, match="Au with gold=True"):
        PropaneVirial(s)


def _slug_map(theta_a, theta_r, lo=1.0, hi=5.0, xa=3.0, xr=-3.0, w=0.25, level=600.0):
    xi = np.arange(-7.95, 8.0, 0.1)
    z = np.arange(0.0125, 6.0, 0.025)
    zc = 0.5 * (lo + hi)

    def front(th):
        R = 0.5 * (hi - lo) / np.cos(np.radians(th))
        return R - np.sqrt(np.maximum(R**2 - (z - zc) ** 2, 0.0))

    ea = xa + front(theta_a)  # the wall points ahead of the centre line (wetting)
    er = xr - front(theta_r)
    m = 0.25 * level * (1 - np.tanh((xi[None, :] - ea[:, None]) / w)) * (1 + np.tanh((xi[None, :] - er[:, None]) / w))
    m[(z < lo) | (z > hi)] = 0.0
    return m, xi, z


def test_slug_menisci_recover_advancing_and_receding_angles():
    m, xi, z = _slug_map(65.0, 40.0)
    th_a, th_r, (pa, pr) = slug_menisci(m, xi, z, (1.0, 5.0), 0.5, 6.0)
    assert th_a == pytest.approx(65.0, abs=1.5) and th_r == pytest.approx(40.0, abs=1.5)
    assert np.nanmean(pa[0]) > 2.5 and np.nanmean(pr[0]) < -2.5
    # layered rows (each row its own density) read the same angles
    z_mod = 1 + 0.6 * np.cos(2 * np.pi * z / 0.45)
    th_a2, th_r2, _ = slug_menisci(m * z_mod[:, None], xi, z, (1.0, 5.0), 0.5, 6.0)
    assert th_a2 == pytest.approx(65.0, abs=2.0) and th_r2 == pytest.approx(40.0, abs=2.0)


def test_find_layers_and_integrity_flags():
    d = np.linspace(0.0, 2.0, 801)
    r = np.where(d > 0.25, 600 * (1 + 0.8 * np.cos(2 * np.pi * (d - 0.4) / 0.42) * np.exp(-d / 0.8)), 0.0)
    r += np.random.default_rng(3).normal(0, 10, r.shape)
    pk, bounds = find_layers(d, r)
    assert pk == pytest.approx([0.4, 0.82, 1.24], abs=0.03)
    assert bounds[1] == pytest.approx(0.61, abs=0.04) and bounds[2] == pytest.approx(1.03, abs=0.04)
    with pytest.raises(ValueError, match="layer peaks"):
        find_layers(d, np.where(d > 0.25, 600.0, 0.0))
    m, xi, z = _slug_map(60.0, 60.0)
    assert slug_integrity(m, xi, z, (1.0, 5.0), 6.0)[1] > 0.9
    m[:, np.abs(xi - 0.5) < 0.3] *= 0.2  # a cavity across the gap
    assert slug_integrity(m, xi, z, (1.0, 5.0), 6.0)[1] < 0.5


TINY = dict(
    width=3.5,
    wall_length=9.0,
    slug_length=5.0,
    n_relax=300,
    n_spinup=700,
    n_steps=1600,
    blocks=4,
    ca=1.0,
    stress_every=40,
    frame_every=1000,
)


def test_contact_line_tiny(tmp_path):
    """A tiny driven slug (frozen gold, ~3 500 particles, 5.2 ps, Ca = 1): it moves in
    the drive's direction at the speed the slip-corrected Poiseuille estimate predicts
    within a factor 3, its y-thermostat holds T, the first three layers sit at the
    Au–CH distance and one layer spacing apart, both menisci are found, and the
    first layer runs ahead of the slug on dry gold."""
    r = frame.scene("atomistic.contact_line", **TINY).run(out=str(tmp_path), progress=False)
    U = r["wall_speed"].value
    # a strong drive (Ca = 1, U ≈ 47 m/s): the 200-molecule slug's centre-of-mass velocity scatters by
    # ~10 m/s over these 3.2 ps (one run read −6.5 m/s at Ca = 0.3)
    u_target = 1.0 * 15e-3 / 0.32e-3
    assert 0.3 * u_target < U < 2.5 * u_target
    assert 135 < r["liquid_temperature"].value < 165
    d = r["layer_distances"].value
    # the first two layers at the Au–CH distance and one spacing apart; the third, weaker, is found beyond
    # them (in 5.2 ps its peak may still read one bin pair off: 1.15 or 1.38 nm in two CI runs)
    assert 0.25 < d[0] < 0.45 and 0.3 < d[1] - d[0] < 0.6 and 0.3 < d[2] - d[1] < 0.8
    assert np.isfinite(r["contact_angle_advancing"].value) and np.isfinite(r["contact_angle_receding"].value)
    assert r["contact_line_position"].value > 1.5
    # U_M = U − u_1 on dry gold: the first layer spreads ahead of the slug (thesis Table 5.2: Ca_M < 0)
    assert r["monolayer_speed"].value < U
    # P_xz with the Au–CH_x pairs: finite in the liquid; at this size the momentum balance ρ g (≈ 2 MPa/nm)
    # is below the noise (the study-size runs in the README resolve it)
    assert np.isfinite(r["shear_stress_slope"].value) and r["shear_stress_slope_momentum_balance"].value > 0
    for f in (
        "summary.json",
        "trajectory.h5",
        "contact_line_fields.png",
        "contact_line_layers.png",
        "contact_line_maps.npz",
    ):
        assert (tmp_path / f).exists(), f
    check_reanalysis(tmp_path)  # the registry's re-analysis check, on this run (smoke_slow)


def test_contact_line_refuses_bad_input():
    with pytest.raises(frame.ValidationError, match="no rows for the circle fits"):
        frame.scene("atomistic.contact_line", width=2.0, exclude=1.0)
    with pytest.raises(frame.ValidationError, match="blocks"):
        frame.scene("atomistic.contact_line", n_steps=200, sample_every=10, blocks=12)
    with pytest.raises(frame.ValidationError, match="menisci do not"):
        frame.scene("atomistic.contact_line", wall_length=8.0, slug_length=6.0).build_system()


def _arc_contour(theta, b, n=40):
    """Contour (x, h) [nm] of a static circular meniscus of contact angle θ in a slit
    of width b: x from the contact line into the liquid, h from the wall."""
    R = 0.5 * b / np.cos(np.radians(theta))
    h = np.linspace(0.2, 0.5 * b - 0.05, n)
    return np.sqrt(R**2 - (0.5 * b - h) ** 2) - R * np.sin(np.radians(theta)), h


def test_lubrication_angles_on_a_static_circular_meniscus():
    """A static meniscus (Ca = 0, no monolayer, no slip): (5.20) shot from the
    contour's (h_SP, m_SP) returns the circle's contact angle; smoothing the layered
    region by lines keeps it within 1°."""
    from frame_atomistic.dynamic_angle import lubrication_angles, smooth_contour

    x, h = _arc_contour(50.0, 4.0)
    xs, hs = smooth_contour(x, h, [0.0, 0.6, 1.0], 4.0, 0.05)
    assert np.all(np.diff(xs) > 0) and hs[-1] == pytest.approx(1.98)
    sel = hs > 1.2
    assert np.interp(hs[sel], h, x) == pytest.approx(xs[sel], abs=0.02)  # the arc kept above the layers
    r = lubrication_angles(x, h, [0.0, 0.6, 1.0], 4.0, 0.0, 0.0, 0.0, 0.0, 0.015, 1.5, 1.0)
    assert r["theta_no_pi"] == pytest.approx(50.0, abs=1.0)
    assert np.isfinite(r["theta_pi"])
    # a contour that runs backwards (θ > 90°) is refused
    xb, hb = -x, h
    with pytest.raises(ValueError, match="not increasing"):
        smooth_contour(xb, hb, [0.0, 0.6, 1.0], 4.0, 0.05)


def test_dynamic_angle_sweep_fits_the_generalized_eggers_law():
    """sweep_results on angles made by (5.18) with α = 40, β = 0.4 and 1° errors: the
    fit returns α and β within two standard errors and Ca_min = α^(−1/β)."""
    from frame.continuum.contact_angle import generalized_eggers_theta_cubed
    from frame_atomistic.dynamic_angle import sweep_results

    sc = frame.scene("atomistic.dynamic_contact_angle", lubrication=False)
    ca = np.array([0.03, 0.06, 0.1, 0.2, 0.35])
    th = np.degrees(np.cbrt(generalized_eggers_theta_cubed(ca, 40.0, 0.4)))
    th_noisy = th + np.random.default_rng(4).normal(0, 1.0, len(th))
    lay = {"profile": (np.array([1.0, 1.1]), np.array([1.0, 2.0])), "xi_cl": 2.0}
    rows = [
        {
            "target": c,
            "ca": c,
            "ca_err": 0.0,
            "theta": t,
            "theta_err": 1.0,
            "theta_steady": 0.0,
            "theta_r": 0.0,
            "ca_m": 0.0,
            "ls0": 0.0,
            "m_l": 0.0,
            "U": 0.0,
            "flags": [],
            "lay": lay,
            "surf": (0.0, 4.0),
        }
        for c, t in zip(ca, th_noisy)
    ]
    r, _ = sweep_results(sc.params, rows)  # pure: the parameters and the rows alone
    b, db = r["eggers_generalized_beta"].value, r["eggers_generalized_beta"].error
    la, dla = r["eggers_generalized_ln_alpha"].value, r["eggers_generalized_ln_alpha"].error
    assert abs(b - 0.4) < 2 * db and abs(la - np.log(40.0)) < 2 * dla
    assert r["eggers_generalized_ca_min"].value == pytest.approx(np.exp(-la / b), rel=1e-9)
    assert r["contact_angle_advancing_ca0.1"].value == pytest.approx(th_noisy[2])
    with pytest.raises(frame.ValidationError, match="at least 3"):
        frame.scene("atomistic.dynamic_contact_angle", ca_values="0.1,0.2")
    with pytest.raises(frame.ValidationError, match="> 0"):
        frame.scene("atomistic.dynamic_contact_angle", ca_values="0,0.1,0.2")


@pytest.mark.slow  # 1-2 min: three drives of the slug; the contact line itself is checked by test_contact_line_tiny
def test_dynamic_contact_angle_tiny(tmp_path):
    """The staged Ca sweep at its smoke size (three strong drives on the tiny slug): every
    Ca keeps its probe in rundata.h5 and gets its trajectory and maps; the measured Ca is
    ηU/σ of the stored centre-of-mass series; ``frame analyse`` reproduces the summary
    bit for bit, and a changed analysis parameter (``exclude``: the rows of the arcs)
    changes at most the angles and the fits to them, never the measured capillary numbers."""
    import json

    from frame.rundata import RunData
    from frame_atomistic.contact_line import AtomisticContactLine
    from frame_atomistic.filling import NM_PER_PS

    cls = frame.get_registry().scene("atomistic.dynamic_contact_angle")
    r = frame.scene(cls.name, **cls.smoke_overrides).run(out=str(tmp_path), progress=False)
    cas = [0.5, 1.0, 1.5]
    assert list(r["capillary_numbers_target"].value) == cas
    data = RunData.load(str(tmp_path))
    p = r.parameters
    for ca in cas:
        for f in (f"trajectory_ca{ca:g}.h5", f"maps_ca{ca:g}.npz"):
            assert (tmp_path / f).exists(), f
        # U: the mean over the production's blocks (one per stored map) of the slug's velocity
        probe = data.observable(f"slug_ca{ca:g}")
        blocks = np.array_split(probe.array("v_cm"), len(probe.maps))
        U = float(np.mean([b.mean() for b in blocks])) * NM_PER_PS  # m/s
        assert r[f"capillary_number_ca{ca:g}"].value == pytest.approx(p["eta"] * U / p["sigma"], rel=1e-12)
    for f in ("dynamic_contact_angle.json", "dynamic_contact_angle.png", "rundata.h5"):
        assert (tmp_path / f).exists(), f
    assert len(json.load(open(tmp_path / "dynamic_contact_angle.json"))["rows"]) == 3
    assert set(cls.analysis_parameters) >= set(AtomisticContactLine.analysis_parameters) | {"h_cut", "lubrication"}
    check_reanalysis(tmp_path)  # the registry's re-analysis check, on this run (smoke_slow)
    again = frame.analyse_run(str(tmp_path), {"exclude": 1.0})
    assert (tmp_path / "analyses" / "exclude=1.0" / "dynamic_contact_angle.json").exists()
    old = json.load(open(tmp_path / "summary.json"))["results"]
    new = json.load(open(again.files["summary"]))["results"]
    assert set(new) == set(old)
    angles = {f"contact_angle_advancing_ca{ca:g}" for ca in cas}
    fits = {k for k in old if k.startswith("eggers_")}  # fitted to the angles (with >= 3 usable ones)
    assert {k for k in old if old[k] != new[k]} <= angles | fits
    for ca in cas:
        assert new[f"capillary_number_ca{ca:g}"] == old[f"capillary_number_ca{ca:g}"]


def test_contact_line_docstring_examples():
    """The runnable examples of the contact-line helpers (find_layers, slug_integrity,
    run_flags: the flags for a broken slug, an angle beyond theta_max, an unsteady one)."""
    import doctest

    import frame_atomistic.contact_line as mod

    res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert res.attempted >= 5 and res.failed == 0
