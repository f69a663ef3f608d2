"""Scenes, observables and the trade-off report on tiny systems (smoke + sanity)."""

import json
import os

import numpy as np
import pytest

import frame
from frame.testing import check_reanalysis
from frame_mdpd.observables import fit_parabola
from frame_mdpd.scenes import viscosity_from_profile

FAST = dict(n_warm=20, sample_every=5)
#: one numba thread: a backend option, never a scene parameter
ONE = {"threads": 1}


def test_registered():
    reg = frame.get_registry()
    for name in ("mdpd.bulk", "mdpd.slab", "mdpd.poiseuille"):
        assert name in reg.scenes
    assert "dpd_vv" in reg.integrators and "mdpd" in reg.terms


def test_bulk_scene_scan(tmp_path):
    r = frame.scene("mdpd.bulk", L=4.0, scan="5.8,6.2", n_equil=150, n_steps=300, backend_options=ONE, **FAST).run(
        out=str(tmp_path), progress=False
    )
    check_reanalysis(tmp_path)  # the registry's re-analysis check (smoke_slow), on this run
    for k in ("pressure", "dp_drho", "temperature", "rdf", "warren_eos_pressure"):
        assert k in r
    assert 10 < r["dp_drho"].value < 120  # Warren's fit: 45.3
    # self-diffusion (frame.MSD): positive, resolved, and raised by the Yeh-Hummer correction
    assert 0 < r["diffusion"].error < r["diffusion"].value < r["diffusion_infinite"].value
    g = r["rdf"].value
    assert np.isfinite(g).all() and g.max() > 1.2  # short-range order of the MDPD liquid
    doc = json.load(open(tmp_path / "summary.json"))
    assert doc["results"]["dp_drho"]["unit"] == "k_BT"
    assert os.path.exists(tmp_path / "mdpd_bulk.png") and os.path.exists(tmp_path / "trajectory.h5")


def test_slab_scene(tmp_path):
    r = frame.scene(
        "mdpd.slab", L_xy=5.0, L_z=16.0, width=6.0, n_equil=150, n_steps=300, bins=32, backend_options=ONE, **FAST
    ).run(out=str(tmp_path), progress=False)
    assert 4.5 < r["liquid_density"].value < 7.0
    assert r["vapour_density"].value < 0.5
    assert r["surface_tension"].value > 0
    assert r["surface_tension_profile"].value == pytest.approx(r["surface_tension"].value, rel=1e-6)
    assert os.path.exists(tmp_path / "mdpd_slab.png")


def test_poiseuille_scene(tmp_path):
    r = frame.scene(
        "mdpd.poiseuille", L_xy=4.0, L_z=10.0, g=0.2, n_equil=300, n_steps=300, bins=20, backend_options=ONE, **FAST
    ).run(out=str(tmp_path), progress=False)
    assert np.isfinite(r["viscosity"].value) and r["viscosity"].value > 0
    v = r["profile_velocity"].value
    assert v[:10].mean() > 0 > v[10:].mean()  # +g lower half, -g upper half
    assert os.path.exists(tmp_path / "mdpd_poiseuille.png")


def test_viscosity_fit_exact_parabolas():
    L, rho, g, eta = 20.0, 6.0, 0.05, 7.0
    z = (np.arange(40) + 0.5) * 0.5
    h = L / 2
    v = np.where(z < h, rho * g / (2 * eta) * z * (h - z), -rho * g / (2 * eta) * (z - h) * (L - z))
    lo, hi, c_lo, _ = viscosity_from_profile(z, v, L, rho, g)
    assert lo == pytest.approx(eta) and hi == pytest.approx(eta)
    c, cov = fit_parabola(z, 1 + 2 * z + 3 * z**2)
    assert np.allclose(c, [1, 2, 3])


def test_profile_and_pressure_tensor_on_known_state():
    """Uniform lattice at rest, no forces: density profile = N/V, pressure = kinetic only."""
    from frame_mdpd.observables import PressureTensor, Profile

    pos, L = frame.fcc_lattice(3, 4.0)
    n = len(pos)
    rng = np.random.default_rng(0)
    v = rng.normal(size=(n, 3))
    v -= v.mean(0)
    s = frame.System(pos, frame.Box(L), velocities=v, units="dpd")
    ff = frame.ForceField([frame.Term("mdpd", params={"B": 0.0}, pairs={("A", "A"): {"A": 0.0}})])
    prof = Profile(every=1, bins=3, pressure=True)
    pt = PressureTensor(every=1, normal="z")
    sim = frame.Simulation(s, ff, frame.VelocityVerlet(dt=1e-6), observables=[prof, pt])
    sim.run(2)
    res = sim.results()
    assert np.allclose(res["profile_density"].value, 4.0)
    kin = (v**2).sum() / (3 * s.box.volume)
    assert res["pressure"].value == pytest.approx(kin, rel=1e-4)


def test_windowed_profiles_add_up_to_the_whole():
    """Two complementary windows across the profile's axis (z < 3.5 and z >= 3.5) hold
    every particle once: their volume-weighted density and pressure profiles add up to
    the whole box's, sample by sample, and a window that leaves the box is refused."""
    from frame_mdpd import mdpd_term
    from frame_mdpd.observables import Profile

    rng = np.random.default_rng(7)
    L = np.array([6.0, 4.0, 8.0])
    n = int(6 * L.prod())
    s = frame.System(rng.random((n, 3)) * L, frame.Box(L), velocities=rng.normal(size=(n, 3)), units="dpd")
    kw = dict(every=1, axis="x", bins=6, pressure=True)
    full = Profile(name="full", **kw)
    low = Profile(window=("z", 0.0, 3.5), name="low", **kw)
    high = Profile(window=("z", 3.5, 8.0), name="high", **kw)
    sim = frame.Simulation(
        s, frame.ForceField([mdpd_term()]), frame.VelocityVerlet(dt=0.001), observables=[full, low, high]
    )
    sim.run(3)
    for key in ("density", "p_normal", "p_tangential"):
        whole = np.array(full.series[key]) * 8.0
        parts = np.array(low.series[key]) * 3.5 + np.array(high.series[key]) * 4.5
        assert np.allclose(whole, parts, rtol=1e-10, atol=1e-12), key
    assert np.array(low.series["density"]).mean() == pytest.approx(6.0, rel=0.15)
    with pytest.raises(frame.ValidationError, match="window"):
        Profile(axis="x", window=("x", 0.0, 1.0))
    bad = Profile(every=1, axis="x", window=("z", 0.0, 9.0))
    with pytest.raises(frame.ValidationError, match="leaves the box"):
        frame.Simulation(s, frame.ForceField([mdpd_term()]), frame.VelocityVerlet(dt=0.001), observables=[bad])


def test_tradeoff_dt(tmp_path):
    from frame.tradeoff import run_tradeoff

    doc = run_tradeoff(
        "mdpd.slab",
        "dt",
        ["0.01", "0.02", "0.2"],
        # sample_every 2: dt = 0.2 keeps 10 steps, one Irving-Kirkwood sample (fewer are refused)
        overrides=dict(L_xy=5.0, L_z=16.0, width=6.0, n_equil=60, n_steps=100, bins=16, **{**FAST, "sample_every": 2}),
        backend_options=ONE,
        out=str(tmp_path),
    )
    assert len(doc["rows"]) == 3 and "deviation_temperature" in doc["rows"][1]
    assert "blew up" in doc["rows"][2]["failed"] and doc["rows"][2]["failed_step"] > 0  # dt = 0.2: loud, not NaN
    assert os.path.exists(tmp_path / "tradeoff.png")
    # the backend option reached every run (its summary) and the report
    assert doc["backend_options"] == ONE
    for dt in ("0.01", "0.02"):
        assert json.load(open(tmp_path / f"dt={dt}" / "summary.json"))["backend"]["threads"] == 1


def test_scene_validation():
    with pytest.raises(frame.ValidationError):
        frame.scene("mdpd.slab", width=30.0, L_z=24.0)
    with pytest.raises(frame.ValidationError):
        frame.scene("mdpd.bulk", scan="6")
    with pytest.raises(frame.ValidationError, match="n_steps >= 50"):  # no Irving-Kirkwood sample (was a KeyError)
        frame.scene("mdpd.slab", n_steps=30)
    frame.scene("mdpd.slab", n_steps=50)  # one sample: accepted


def test_irving_kirkwood_profile_sum_rule():
    """Without thermostat the IK profile integrates to the virial-route pressure
    tensor exactly: Σ_bins p_N V_bin = V P_zz, and σ_IK = σ_virial."""
    from frame_mdpd import mdpd_term
    from frame_mdpd.observables import IKProfile, PressureTensor

    rng = np.random.default_rng(4)
    L = np.array([5.0, 5.0, 14.0])
    n = int(6 * 25 * 6)
    pos = np.column_stack([rng.random(n) * 5, rng.random(n) * 5, 4 + rng.random(n) * 6])
    s = frame.System(pos, frame.Box(L), velocities=rng.normal(size=(n, 3)), units="dpd")
    ik, pt = IKProfile(every=1, bins=28), PressureTensor(every=1, normal="z")
    sim = frame.Simulation(s, frame.ForceField([mdpd_term()]), frame.VelocityVerlet(dt=0.001), observables=[ik, pt])
    sim.run(3)
    pn = np.array(ik.series["p_normal"])
    pzz = np.array(pt.series["p"])[:, 5]
    assert np.allclose(pn.sum(1) / 28, pzz, rtol=1e-10)
    r = sim.results()
    assert r["ik_surface_tension"].value == pytest.approx(r["surface_tension"].value, rel=1e-9)


@pytest.mark.parametrize("name", ["mdpd.bulk", "mdpd.slab", "mdpd.capillary_filling"])
def test_threads_are_a_backend_option_not_a_scene_parameter(name, capsys, tmp_path):
    """``--set threads=2`` gets the one-line unknown-parameter error before any work; the
    thread count goes through ``--backend-option threads=N`` (the registry's smoke runs
    on one thread that way)."""
    from frame.cli import main

    assert main(["run", name, "--set", "threads=2", "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert "unknown parameter 'threads'" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "run").exists()  # refused before the folder
    sc = frame.scene(name, backend_options={"threads": 1})
    assert sc.make_backend().options["threads"] == 1
    assert type(sc).smoke_backend_options == {"threads": 1}


def test_a_stored_run_with_the_retired_threads_parameter_is_analysed_again(tmp_path):
    """A run folder written while ``threads`` was a scene parameter (its run.json lists
    it) is still analysed by ``frame analyse``, to the same results: the retired
    parameter never reached the analysis."""
    cls = frame.get_registry().scene("mdpd.poiseuille")
    assert "threads" in cls.retired_parameters
    out = tmp_path / "old"
    frame.scene(cls.name, backend_options=ONE, **cls.smoke_overrides).run(out=str(out), progress=False)
    rec = json.load(open(out / "run.json"))
    rec["parameters"]["threads"] = 1  # as an earlier version wrote it
    (out / "run.json").write_text(json.dumps(rec))
    check_reanalysis(out)
