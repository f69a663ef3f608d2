"""The plugin through the registry, and each scene on a tiny system (a real run of
every model: slab, cosine-shear viscosity, gold slit with EAM + bath)."""

import numpy as np
import pytest

import frame


def test_plugin_registered_through_entry_point():
    reg = frame.get_registry()
    for s in ("atomistic.propane.slab", "atomistic.propane.viscosity", "atomistic.propane_gold.slit"):
        assert s in reg.scenes
    for k in ("eam", "lj_molecular", "harmonic_bond", "harmonic_angle"):
        reg.term_spec(k)
    assert reg.integrator_impl("openmm", "cosine_shear") is not None


def test_slab_scene_tiny():
    r = frame.scene(
        "atomistic.propane.slab",
        n_molecules=120,
        lateral=2.2,
        n_equil=800,
        n_steps=600,
        sample_every=50,
        test_area_every=20,
    ).run(out=None, progress=False)
    assert 450 < r["liquid_density"].value < 800
    assert np.isfinite(r["surface_tension"].value) and np.isfinite(r["surface_tension"].error)
    for k in (
        "surface_tension_molecular",
        "surface_tension_test_area",
        "surface_tension_test_area_plus",
        "surface_tension_test_area_minus",
    ):
        assert np.isfinite(r[k].value) and r[k].error > 0 and r[k].unit == "mN/m", k
    assert r["surface_tension_blocking_error"].value.shape == r["surface_tension_blocking_ps"].value.shape
    routes = r.performance["surface_tension_routes"]
    assert routes["virial"]["sampling_wall_seconds"] > 0 and routes["test_area"]["error_sqrt_wall_seconds"] > 0
    assert r["vapour_density"].value < 50
    assert 100 < r["temperature"].value < 200


def test_viscosity_scene_tiny():
    r = frame.scene(
        "atomistic.propane.viscosity", n_molecules=150, n_equil=300, n_transient=300, n_steps=900, amplitude=0.15
    ).run(out=None, progress=False)
    assert 0.05 < r["viscosity"].value < 3.0, r["viscosity"]
    assert r["viscosity"].error > 0


def test_slit_scene_tiny_shows_layering(tmp_path):
    r = frame.scene("atomistic.propane_gold.slit", cells=7, width=2.4, n_equil=300, n_steps=400, sample_every=20).run(
        out=str(tmp_path), progress=False
    )
    assert r["first_layer_density_ratio"].value > 1.5
    assert 0.2 < r["first_layer_distance"].value < 0.5
    assert 0.25 < r["layer_spacing"].value < 0.6
    assert (tmp_path / "summary.json").exists()


def test_scene_parameter_errors_are_clear():
    with pytest.raises(frame.ValidationError, match="unknown parameter"):
        frame.scene("atomistic.propane.slab", n_molecule=10)
    with pytest.raises(frame.ValidationError, match="surface"):
        frame.scene("atomistic.propane_gold.slit", surface="wet")


def test_local_shear_stress_meets_the_momentum_balance_and_gives_the_viscosity():
    """Cosine-shear NEMD: the local stress P_xz(z) (LocalStress: virial split per
    site as (5.17) plus the kinetic part) has the amplitude ρA/k that the steady
    momentum balance ∂P_xz/∂z = ρA cos kz requires, and P_xz / shear rate is the
    viscosity of the velocity route, within errors."""
    r = frame.scene(
        "atomistic.propane.viscosity",
        n_molecules=150,
        n_equil=600,
        n_transient=1500,
        n_steps=4500,
        amplitude=0.15,
        seed=2,
    ).run(out=None, progress=False)
    a, da = r["shear_stress_amplitude"].value, r["shear_stress_amplitude"].error
    assert abs(a - r["shear_stress_momentum_balance"].value) < 3 * da + 0.03 * a, (a, da)
    e1, e2 = r["viscosity"], r["viscosity_stress"]
    assert abs(e1.value - e2.value) < 3 * np.hypot(e1.error, e2.error), (e1, e2)


def test_site_virial_sums_to_the_engine_virial():
    from frame_atomistic.forcefield import LJ_MOLECULAR_SPEC, propane_forcefield
    from frame_atomistic.observables import PropaneVirial

    s, _ = LJ_MOLECULAR_SPEC.example()
    pv = PropaneVirial(s)
    w_engine = (
        frame.Simulation(s, propane_forcefield(), frame.VelocityVerlet(dt=0.001), backend="openmm")
        .engine.evaluate(("virial",))
        .virial
    )
    for a, b in ((0, 2), (0, 1), (1, 1)):
        assert pv.site_virial(s.positions, s.box.lengths, a, b).sum() == pytest.approx(
            w_engine[a, b], rel=2e-3, abs=0.5
        )


@pytest.mark.parametrize("key", ["threads=2", "platform=Reference", "precision=double"])
def test_backend_settings_are_backend_options_not_scene_parameters(key, capsys, tmp_path):
    """``--set threads=2`` (or platform, precision) gets the one-line unknown-parameter
    error; the settings go through ``--backend-option`` and win over the scenes' defaults
    (CPU, mixed; one thread where reproducible on CPU)."""
    from frame.cli import main

    assert main(["run", "atomistic.propane.slab", "--set", key, "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert f"unknown parameter {key.split('=')[0]!r}" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_backend_defaults_and_the_reproducible_rule():
    """Default: OpenMM CPU, mixed, no thread count; reproducible on CPU: one thread unless
    --backend-option threads says otherwise; reproducible on Reference: no thread count."""

    def opts(**kw):
        return frame.scene("atomistic.propane.slab", **kw).make_backend().options

    d = opts()
    assert (d["platform"], d["precision"], d["threads"]) == ("CPU", "mixed", None)
    assert opts(reproducible=True)["threads"] == 1
    assert opts(reproducible=True, backend_options={"threads": 2})["threads"] == 2
    ref = opts(reproducible=True, backend_options={"platform": "Reference"})
    assert (ref["platform"], ref["threads"]) == ("Reference", None)
    assert opts(backend_options={"precision": "double", "platform": "Reference"})["precision"] == "double"
