"""The atomistic force field on the lammps backend (frame-lammps) against the
OpenMM backend on the same configurations: propane (bonds, angles, LJ with
every intramolecular pair excluded) to round-off, EAM gold to the tables'
interpolation error, and the propane–gold slit with both."""

import numpy as np
import pytest

import frame
from frame_atomistic.builders import propane_gold_slit, to_system
from frame_atomistic.eam import _eam_example
from frame_atomistic.forcefield import _propane_example, propane_forcefield, propane_gold_forcefield

REG = frame.get_registry()
pytestmark = [pytest.mark.lammps, pytest.mark.skipif("lammps" not in REG.backends, reason="frame-lammps not installed")]
if "lammps" in REG.backends:
    from frame_lammps.runtime import available

    _ok, _why = available()
    if not _ok:
        pytestmark.append(pytest.mark.skip(reason=f"LAMMPS unavailable: {_why}"))


def _pair(system, ff, integ=None):
    integ = integ or frame.VelocityVerlet(dt=0.001)
    a = frame.make_backend("lammps").compile(system, ff, integ)
    b = frame.make_backend("openmm", platform="Reference").compile(system, ff, integ)
    return a, b


def test_propane_force_field_equals_openmm():
    s, _ = _propane_example("lj_molecular")
    a, b = _pair(s, propane_forcefield())
    sa, sb = a.evaluate(), b.evaluate()
    for k, e in sb.term_energies.items():
        assert sa.term_energies[k] == pytest.approx(e, rel=1e-12, abs=1e-9), k
    scale = np.abs(sb.forces).max()
    np.testing.assert_allclose(sa.forces, sb.forces, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(sa.virial, sb.virial, rtol=0, atol=1e-9 * np.abs(sb.virial).max())


def test_eam_gold_equals_openmm_to_table_interpolation():
    s, t = _eam_example()
    a, b = _pair(s, frame.ForceField([t]))
    sa, sb = a.evaluate(), b.evaluate()
    assert sa.potential_energy == pytest.approx(sb.potential_energy, rel=1e-10)
    scale = np.abs(sb.forces).max()
    np.testing.assert_allclose(sa.forces, sb.forces, rtol=0, atol=1e-7 * scale)
    np.testing.assert_allclose(sa.virial, sb.virial, rtol=0, atol=1e-6 * np.abs(sb.virial).max())


def test_propane_gold_slit_equals_openmm_and_runs():
    """Both pair styles (lj/cut with ε = 0 Au–Au left out, eam/alloy on the gold
    types, NULL elsewhere), bonds, angles, a fixed gold back layer and a Langevin
    bath on part of the gold; then 100 steps of dynamics on both, close."""
    asm = propane_gold_slit(size=(7, 7), b=2.0, seed=3)
    s = to_system(asm, temperature=150.0, seed=3)
    ff = propane_gold_forcefield()
    a, b = _pair(s, ff, frame.VelocityVerlet(dt=0.002, fixed="au_fixed"))
    sa, sb = a.evaluate(), b.evaluate()
    for k, e in sb.term_energies.items():
        assert sa.term_energies[k] == pytest.approx(e, rel=1e-9, abs=1e-6), k
    mov = np.ones(s.n, bool)
    mov[s.group("au_fixed")] = False  # frame reports zero force on fixed particles (OpenMM reports theirs)
    scale = np.abs(sb.forces[mov]).max()
    np.testing.assert_allclose(sa.forces[mov], sb.forces[mov], rtol=0, atol=1e-7 * scale)
    assert np.all(sa.forces[~mov] == 0)
    a.advance(100)
    b.advance(100)
    d = s.box.minimum_image(a.to_system().positions - b.to_system().positions)
    assert np.abs(d).max() < 1e-6
    fixed = s.group("au_fixed")
    assert np.array_equal(a.to_system().positions[fixed] % s.box.lengths, s.positions[fixed] % s.box.lengths)


def test_minimize_and_energy_at():
    s, _ = _propane_example("lj_molecular")
    ff = propane_forcefield()
    a, b = _pair(s, ff)
    e_b = b.energy_at(s.positions * 1.01, s.box.lengths * 1.01)
    assert a.energy_at(s.positions * 1.01, s.box.lengths * 1.01) == pytest.approx(e_b, rel=1e-10)
    before = a.evaluate(("energy", "forces"))
    out = a.minimize(tolerance=50.0)
    after = a.evaluate(("energy", "forces"))
    assert out["energy_after"] < out["energy_before"] and after.potential_energy == pytest.approx(out["energy_after"])
    assert np.sqrt((after.forces**2).mean()) < np.sqrt((before.forces**2).mean())


def test_langevin_propane_temperature_and_energy_agree_with_openmm():
    """Liquid propane under Langevin at 150 K on both backends (each its own
    thermostat discretisation and noise): ⟨T⟩ and ⟨U⟩ within combined errors."""
    from frame.units import BOLTZMANN_KJ_PER_MOL_K as KB

    s, _ = _propane_example("lj_molecular")
    ff = propane_forcefield()
    out = {}
    for b in ("lammps", "openmm"):
        sim = frame.Simulation(
            s,
            ff,
            frame.Langevin(dt=0.002, kT=KB * 150, gamma=5.0, seed=2),
            backend=b,
            observables=[frame.Thermo(every=20, skip=50)],
        )
        sim.engine.minimize(50.0)
        sim.run(4000)
        out[b] = sim.results()
    for k in ("temperature", "potential_energy"):
        x, y = out["lammps"][k], out["openmm"][k]
        assert abs(x.value - y.value) < 4 * np.hypot(x.error, y.error), (k, x, y)
    dof = 3 * s.n  # Thermo counts 3N - 3 degrees of freedom; the thermostat acts on all 3N
    assert out["lammps"]["temperature"].value == pytest.approx(150.0 * dof / (dof - 3), abs=4.0)
