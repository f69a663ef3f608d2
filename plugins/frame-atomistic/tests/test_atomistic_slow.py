"""Long validations (``-m slow``): the trade-off report over the time step and the
default scenes end to end."""

import json

import numpy as np
import pytest

import frame


@pytest.mark.slow
def test_tradeoff_dt_slab(tmp_path):
    from frame.tradeoff import run_tradeoff

    doc = run_tradeoff(
        "atomistic.propane.slab",
        "dt",
        [1.0, 2.0, 4.0],
        out=str(tmp_path),
        overrides={"n_molecules": 150, "lateral": 2.4, "n_equil": 2000, "n_steps": 3000},
    )
    rows = {r["value"]: r for r in doc["rows"]}
    assert abs(rows[4.0]["energy_drift"]) < 1e-3
    assert abs(rows[2.0]["deviation_liquid_density"]) < 40
    json.dumps(doc, default=float)


@pytest.mark.slow
@pytest.mark.parametrize(
    "name", ["atomistic.propane.slab", "atomistic.propane.viscosity", "atomistic.propane_gold.slit"]
)
def test_default_scenes_run(name, tmp_path):
    r = frame.scene(name).run(out=str(tmp_path), progress=False)
    assert (tmp_path / "summary.json").exists()
    for k in ("liquid_density", "surface_tension", "viscosity", "layer_spacing", "first_layer_density_ratio"):
        if k in r:
            assert r[k].value == r[k].value  # not NaN


@pytest.mark.slow
def test_surface_tension_two_routes_agree_default_preset():
    """Virial (atomic, pair forces) and test-area surface tension of the default preset
    agree within 2 combined standard errors; both carry a block-averaged error."""
    r = frame.scene("atomistic.propane.slab").run(out=None, progress=False)
    g, ta = r["surface_tension"], r["surface_tension_test_area"]
    assert g.error is not None and ta.error is not None and g.error > 0 and ta.error > 0
    assert abs(g.value - ta.value) < 2 * (g.error**2 + ta.error**2) ** 0.5, (g, ta)
    # the two signs of the test area agree with each other too
    tp, tm = r["surface_tension_test_area_plus"], r["surface_tension_test_area_minus"]
    assert abs(tp.value - tm.value) < 2 * (tp.error**2 + tm.error**2) ** 0.5, (tp, tm)


@pytest.mark.slow
def test_capillary_filling_default_dry(tmp_path):
    """The default preset on dry gold (8 minutes): the meniscus starts flat (θ_D near
    90°) and relaxes below 60° within τ_Men + τ_vis; the liquid rises by more than a
    nanometre at a steady early speed below the inertial bound (5.6) at θ_D = 0 (five
    default runs gave 30–65 % of it: b = 4 nm is viscous, Oh = 1.7);
    nothing leaves slit and reservoir; NVE energy conserved; the closed start leaves
    zero momentum."""
    r = frame.scene("atomistic.capillary_filling").run(out=str(tmp_path), progress=False)
    th = r["contact_angle_dynamic_series"].value
    t = r["rise_height_t"].value
    assert 70 < r["contact_angle_dynamic_first"].value < 115
    tau = r["tau_relaxation"].value
    assert np.nanmin(th[t < tau]) < 60
    xs = r["rise_height_series"].value
    assert xs[-1] - np.nanmin(xs) > 1.0
    c, c56 = r["early_speed"], r["early_speed_56_theta0"].value
    assert 0.2 * c56 < c.value < c56 and c.error < 0.2 * c.value
    assert r["mass_balance_error"].value < 5
    assert abs(r["energy_drift"].value) < 1e-5
    assert r["momentum_at_opening_relative"].value < 1e-12


@pytest.mark.slow
def test_contact_line_default_dry(tmp_path):
    """The default driven slug on dry gold (10 minutes): it moves at the speed the
    slip-corrected Poiseuille estimate gives within a factor 2.5 (the slip guess is
    0.5 nm), stays whole, its y-thermostat holds 150 K within 10 K, the layers sit one
    spacing (0.35–0.5 nm) apart, both menisci are found, and on dry gold the first
    layer runs ahead of the slug (U_M < U: the precursor film)."""
    r = frame.scene("atomistic.contact_line").run(out=str(tmp_path), progress=False)
    u_target = 0.2 * 15e-3 / 0.32e-3
    assert 0.4 * u_target < r["wall_speed"].value < 2.5 * u_target
    assert not any("broken" in f for f in r["flags"].value)
    assert abs(r["liquid_temperature"].value - 150.0) < 10.0
    assert 0.35 < r["layer_spacing"].value < 0.5
    assert np.isfinite(r["contact_angle_advancing"].value) and np.isfinite(r["contact_angle_receding"].value)
    assert r["monolayer_speed"].value < r["wall_speed"].value


@pytest.mark.slow
def test_dynamic_contact_angle_default_dry(tmp_path):
    """The default Ca sweep (three Ca, 8 minutes): the measured Ca grows with the
    drive, every Ca gives an advancing angle, and (5.18) is fitted with errors."""
    r = frame.scene("atomistic.dynamic_contact_angle").run(out=str(tmp_path), progress=False)
    ca = r["capillary_numbers"].value
    assert np.all(np.diff(ca) > 0)
    assert np.all(np.isfinite(r["contact_angle_advancing"].value))
    assert np.isfinite(r["eggers_generalized_beta"].value) and r["eggers_generalized_beta"].error > 0
    assert (tmp_path / "dynamic_contact_angle.json").exists() and (tmp_path / "dynamic_contact_angle.png").exists()
