"""Capillary-filling builders (slit + reservoir, dry and pre-wetted, closed start) and the
frozen-gold model of the slit scene."""

import h5py
import numpy as np
import pytest
from scipy.spatial import cKDTree

import frame
from frame.testing import check_reanalysis
from frame_atomistic.builders import FIRST_LAYER_NM, molecules_per_nm3, propane_gold_filling, to_system


def _min_distance(a, b, L):
    t = cKDTree(np.mod(b, L), boxsize=L)
    return float(t.query(np.mod(a, L))[0].min())


@pytest.mark.parametrize("prewet", [False, True])
def test_filling_assembly_geometry_density_and_groups(prewet):
    asm = propane_gold_filling(cells_y=8, b=3.0, slit_length=6.0, reservoir_length=6.5, prewet=prewet, seed=2)
    info, L = asm.info, asm.box
    x0, x1 = info["entrance_x"], info["far_end_x"]
    s_bot, s_top = info["surface_z"]
    # walls: from the entrance to the far end, surface planes b apart, centred in z
    g = asm.gold
    assert g[:, 0].min() == pytest.approx(x0) and g[:, 0].max() < x1
    surf = g[asm.gold_layer == asm.gold_layer.max()]
    assert sorted(np.unique(np.round(surf[:, 2], 6))) == pytest.approx([s_bot, s_top])
    assert s_top - s_bot == pytest.approx(3.0) and (s_bot + s_top) / 2 == pytest.approx(L[2] / 2)
    assert asm.gold_fixed.sum() == len(g) // 2  # 2 of 4 layers per wall
    # vacuum beyond both ends (x is non-periodic in the model): more than the largest cut-off
    assert x0 - info["reservoir_x"][0] == pytest.approx(6.5) and info["reservoir_x"][0] >= 2.0 - 1e-9
    assert L[0] - x1 >= 2.0 - 1e-9
    s = to_system(asm, temperature=150.0, seed=3)
    res = s.positions[s.groups["reservoir"]]
    # the closed start: every reservoir site before the entrance, over the whole height
    assert res[:, 0].max() < x0 - 0.1 and np.ptp(res[:, 2]) > 0.9 * L[2]
    vol = (info["reservoir_x"][1] - info["reservoir_x"][0]) * L[1] * L[2]
    assert info["n_reservoir"] / vol == pytest.approx(molecules_per_nm3(615.0), rel=0.02)
    # no overlaps: propane–gold at least the packing distance, intermolecular sites too
    prop = s.positions[s.groups["propane"]]
    assert _min_distance(prop, s.positions[s.groups["au"]], L) >= 0.25 - 1e-9
    mono = s.groups["monolayer"]
    assert np.intersect1d(mono, s.groups["reservoir"]).size == 0
    if prewet:
        assert info["n_monolayer"] > 0
        zm = s.positions[mono][1::3, 2]  # CH2 sites
        d = np.minimum(np.abs(zm - s_bot), np.abs(zm - s_top))
        assert np.allclose(d, FIRST_LAYER_NM, atol=0.05)
        fx = s.positions[s.groups["propane_fixed"]][1::3, 0]
        assert info["n_fixed_molecules"] > 0 and np.all(fx > x1 - 3.5)
        free_mono = np.setdiff1d(mono, s.groups["propane_fixed"])
        assert np.all(s.positions[free_mono][1::3, 0] <= x1 - 3.5 + 1e-9)
        held = s.groups["held"]
        assert np.all(s.velocities[held] == 0) and np.all(np.abs(s.velocities[s.groups["reservoir"]]).sum(1) > 0)
    else:
        assert info["n_monolayer"] == 0 and len(s.groups["propane_fixed"]) == 0


def test_filling_assembly_refuses_bad_geometry():
    with pytest.raises(frame.ValidationError, match="narrower than the first adsorbed layers"):
        propane_gold_filling(b=1.2)
    with pytest.raises(frame.ValidationError, match="pre-wetting"):
        propane_gold_filling(b=2.0, prewet=True)
    with pytest.raises(frame.ValidationError, match="too small to feed the rise"):
        propane_gold_filling(b=4.0, slit_length=20.0, reservoir_length=2.0)
    with pytest.raises(frame.ValidationError, match="fixed_end"):
        propane_gold_filling(prewet=True, slit_length=3.0, fixed_end=3.5, reservoir_length=6.0)


def test_frozen_gold_slit_keeps_gold_on_its_sites_and_layers(tmp_path):
    """gold=frozen: no EAM, every Au atom at its fcc site for the whole run, propane NVE
    against the rigid wall; the first adsorbed layer forms as with EAM gold."""
    r = frame.scene(
        "atomistic.propane_gold.slit",
        cells=7,
        width=2.4,
        n_equil=100,
        n_steps=200,
        sample_every=20,
        frame_every=100,
        gold="frozen",
    ).run(out=str(tmp_path), progress=False)
    assert r["first_layer_density_ratio"].value > 1.5
    assert 0.2 < r["first_layer_distance"].value < 0.5
    with h5py.File(tmp_path / "trajectory.h5", "r") as f:
        grp = next(iter(f["particles"].values()))
        x = grp["position"]["value"][:]
        img = grp["image"]["value"][:]
        species = grp["species"][:]
    names = ["CH3", "CH2", "Au"]
    au = species == names.index("Au")
    assert x.shape[0] >= 2 and au.sum() > 0
    assert np.array_equal(img[0][au], img[-1][au])
    assert np.abs(x[-1][au] - x[0][au]).max() < 1e-6  # frozen: not a femtometre of motion
    assert np.abs(x[-1][~au] - x[0][~au]).max() > 0.01  # the liquid moves


# ------------------------------------------------------------ the filling scene
def test_filling_builder_closes_the_channel_behind_the_walls():
    """The default reservoir height makes the two walls one plate through the periodic
    boundary (back layers one lattice constant apart); a height that leaves a channel
    the liquid could fill besides the slit is refused."""
    asm = propane_gold_filling(cells_y=7, b=3.0, slit_length=3.0, reservoir_length=5.0)
    z = np.sort(np.unique(np.round(asm.gold[:, 2], 6)))
    H = asm.box[2]
    assert (z[0] + H) - z[-1] == pytest.approx(0.408, abs=1e-6)  # the plate's missing-layer gap: a
    with pytest.raises(frame.ValidationError, match="channel behind the walls"):
        propane_gold_filling(cells_y=7, b=3.0, slit_length=3.0, reservoir_length=5.0, reservoir_height=6.5)
    with pytest.raises(frame.ValidationError, match="at least a ="):
        propane_gold_filling(cells_y=7, b=3.0, slit_length=3.0, reservoir_length=5.0, reservoir_height=4.0)


def test_meniscus_from_map_recovers_a_circular_meniscus():
    """A synthetic density map with a circular interface (θ = 50°, liquid at small x)
    and a tanh profile across it: the circle fit gives θ back within 1.5° (both
    interface definitions), x_S the centre-line crossing; with Poisson counting
    noise (50 counts per bin) the equimolar interface scatters by a few degrees
    about 50° without a bias beyond 3 standard errors."""
    from frame_atomistic.filling import meniscus_from_map

    lo, hi, x0 = 1.0, 5.0, 10.0
    b = hi - lo
    R = 0.5 * b / np.cos(np.radians(50.0))
    apex = x0 + 2.0
    xc = np.arange(0.05, 20.0, 0.1)
    zc = np.arange(0.05, 6.0, 0.1)
    xi = apex + R - np.sqrt(R**2 - (zc - 0.5 * (lo + hi)) ** 2)
    m = 300.0 * (1 - np.tanh((xc[None, :] - xi[:, None]) / 0.3))
    centre = np.abs(zc - 3.0) < 1.0
    for method in ("half_density", "equimolar"):
        xs, th, (pts, zs) = meniscus_from_map(m, xc, zc, x0, (lo, hi), 600.0, exclude=0.6, method=method)
        assert th == pytest.approx(50.0, abs=1.5), method
        assert xs == pytest.approx(np.mean(xi[centre]) - x0, abs=0.02), method
    # counting noise of 50 sites per bin (a map of ~25 samples): no bias beyond the scatter
    rng = np.random.default_rng(5)
    fits = [
        meniscus_from_map(m * rng.poisson(50.0, m.shape) / 50.0, xc, zc, x0, (lo, hi), 600.0, exclude=0.6)
        for _ in range(24)
    ]
    th = np.array([f[1] for f in fits])
    xs = np.array([f[0] for f in fits])
    assert np.isfinite(th).all() and np.std(th) < 10.0
    assert abs(np.mean(th) - 50.0) < 3 * np.std(th) / np.sqrt(len(th)) + 0.5
    assert abs(np.mean(xs) - (np.mean(xi[centre]) - x0)) < 0.03
    # a flat interface (the closed start) reads 90°
    m_flat = 300.0 * (1 - np.tanh((xc[None, :] - (x0 - 0.3)) / 0.3)) * np.ones((len(zc), 1))
    _, th_flat, _ = meniscus_from_map(m_flat, xc, zc, x0, (lo, hi), 600.0, exclude=0.6)
    assert th_flat == pytest.approx(90.0, abs=1.0)


def test_fit_washburn_recovers_the_slip_modified_law():
    """x_S(t) from the closed form of (5.15) with linear slip (frame.continuum): the fit
    t = t0 + (α/2)x² + α X0 x gives α = 6η/(σb) and X0 = I − L_s(0)/m_L."""
    from frame.continuum.imbibition import modified_lucas_washburn_linear, slip_constant_i
    from frame_atomistic.filling import fit_washburn

    sigma, b, eta, ls0, m_l = 0.015, 3e-9, 3e-4, 2e-9, 1.0
    t = np.linspace(40e-12, 200e-12, 60)
    x = modified_lucas_washburn_linear(t, sigma, b, eta, ls0=ls0, m_l=m_l)
    assert x.min() > ls0 / m_l  # beyond the slip zone: (5.15) applies
    alpha, da, X0, dX0 = fit_washburn(t, x)
    assert alpha == pytest.approx(6 * eta / (sigma * b), rel=1e-6)
    assert X0 == pytest.approx(slip_constant_i(b, ls0, m_l) - ls0 / m_l, rel=1e-5)
    # no slip: plain Lucas–Washburn, X0 = 0
    alpha0, _, X00, _ = fit_washburn(t, np.sqrt(sigma * b * t / (3 * eta)))
    assert alpha0 == pytest.approx(6 * eta / (sigma * b), rel=1e-6) and abs(X00) < 1e-15


def test_plane_wall_refuses_bad_planes():
    from frame.terms import plane_wall_term

    s = to_system(propane=np.array([[1.0, 1.0, 1.0], [1.1, 1.0, 1.0], [1.2, 1.0, 1.0]]), box=[3.0, 3.0, 3.0])
    for term, msg in (
        (plane_wall_term("x"), "give lo, hi or both"),
        (plane_wall_term("x", lo=2.0, hi=1.0), "must be below"),
        (plane_wall_term("z", hi=4.0), "outside the periodic box"),
    ):
        with pytest.raises(frame.ValidationError, match=msg):
            frame.Simulation(s, frame.ForceField([term]), frame.VelocityVerlet(dt=0.001), backend="reference")


TINY_FILLING = dict(
    width=2.6,
    cells_y=7,
    slit_length=2.5,
    reservoir_length=4.0,
    dt=4.0,
    n_relax=1000,
    n_steps=5000,
    sample_every=10,
    block=25,
    frame_every=1000,
)


def _lammps_ok() -> bool:
    from frame_lammps.runtime import available

    return available()[0]


def test_capillary_filling_tiny(tmp_path):
    """A tiny dry slit (frozen gold, 1 300 particles): the closed start leaves every
    reservoir site before the entrance and zero momentum; after the opening the
    liquid enters (the slit gains what the reservoir loses, nothing goes elsewhere)
    and the NVE run conserves energy. (θ_D needs a wider slit than this one's: at
    b = 2.6 nm the fitted rows span 1 nm of the 2.6; the θ_D checks run at the
    default size, `-m slow`.) On the lammps backend where it is installed (a quarter of
    OpenMM CPU's time here; the OpenMM path of the gold-wall scenes runs in
    test_contact_line_tiny, and the forces of both backends in the conformance suite)."""
    backend = "lammps" if "lammps" in frame.get_registry().backends and _lammps_ok() else None
    r = frame.scene("atomistic.capillary_filling", backend=backend, **TINY_FILLING).run(
        out=str(tmp_path), progress=False
    )
    assert r["momentum_at_opening_relative"].value < 1e-12
    # molecules gone elsewhere (vapour): at most a few, against what the slit took up (the default
    # runs lose 1-3 of 67-160; multithreaded OpenMM runs differ, so one run may lose one here)
    assert r["mass_balance_error"].value <= 3.0 and r["mass_balance_error"].value < 0.2 * r["slit_gain"].value
    assert r["slit_gain"].value > 10.0  # molecules taken up in 20 ps
    xs = r["rise_height_series"].value
    assert np.nanmax(xs[len(xs) // 2 :]) > np.nanmin(xs[: len(xs) // 4]) + 0.2
    assert abs(r["energy_drift"].value) < 2e-4  # kJ/mol/ps per mobile site (NVE)
    assert 120 < r["liquid_temperature_start"].value < 180
    for f in (
        "summary.json",
        "trajectory.h5",
        "atomistic_capillary_filling.png",
        "atomistic_capillary_filling_frames.png",
    ):
        assert (tmp_path / f).exists(), f
    check_reanalysis(tmp_path)  # the registry's re-analysis check, on this run (smoke_slow)


def test_capillary_filling_refuses_bad_input():
    with pytest.raises(frame.ValidationError, match="no circle fit"):
        frame.scene("atomistic.capillary_filling", width=2.0, exclude=0.8)
    with pytest.raises(frame.ValidationError, match="narrower than the first adsorbed layers"):
        frame.scene("atomistic.capillary_filling", width=1.6, exclude=0.2, dz=0.05).build_system()
    with pytest.raises(frame.ValidationError, match="too small to feed the rise"):
        frame.scene("atomistic.capillary_filling", slit_length=20.0, reservoir_length=3.0).build_system()
