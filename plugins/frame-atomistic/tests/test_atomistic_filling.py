"""Capillary-filling builders (slit + reservoir, dry and pre-wetted, closed start) and the
frozen-gold model of the slit scene."""
import h5py
import numpy as np
import pytest
from scipy.spatial import cKDTree

import frame
from frame_atomistic.builders import (FIRST_LAYER_NM, molecules_per_nm3, propane_gold_filling, to_system)


def _min_distance(a, b, L):
    t = cKDTree(np.mod(b, L), boxsize=L)
    return float(t.query(np.mod(a, L))[0].min())


@pytest.mark.parametrize("prewet", [False, True])
def test_filling_assembly_geometry_density_and_groups(prewet):
    asm = propane_gold_filling(cells_y=8, b=3.0, slit_length=6.0, reservoir_length=5.0, prewet=prewet, seed=2)
    info, L = asm.info, asm.box
    x0, x1 = info["entrance_x"], info["far_end_x"]
    s_bot, s_top = info["surface_z"]
    # walls: from the entrance to the far end, surface planes b apart, centred in z
    g = asm.gold
    assert g[:, 0].min() == pytest.approx(x0) and g[:, 0].max() < x1
    surf = g[asm.gold_layer == asm.gold_layer.max()]
    assert sorted(np.unique(np.round(surf[:, 2], 6))) == pytest.approx([s_bot, s_top])
    assert s_top - s_bot == pytest.approx(3.0) and (s_bot + s_top) / 2 == pytest.approx(L[2] / 2)
    assert asm.gold_fixed.sum() == len(g) // 2           # 2 of 4 layers per wall
    # vacuum beyond both ends (x is non-periodic in the model): more than the largest cut-off
    assert x0 - info["reservoir_x"][0] == pytest.approx(5.0) and info["reservoir_x"][0] >= 2.0 - 1e-9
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
        zm = s.positions[mono][1::3, 2]        # CH2 sites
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
    r = frame.scene("atomistic.propane_gold.slit", cells=7, width=2.4, n_equil=100, n_steps=200,
                    sample_every=20, frame_every=100, gold="frozen").run(out=str(tmp_path), progress=False)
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
    assert np.abs(x[-1][au] - x[0][au]).max() < 1e-6          # frozen: not a femtometre of motion
    assert np.abs(x[-1][~au] - x[0][~au]).max() > 0.01        # the liquid moves
