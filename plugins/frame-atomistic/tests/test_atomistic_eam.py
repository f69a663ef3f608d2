"""EAM gold on OpenMM (CustomGBForce) against independent references:
ASE's EAM calculator on the same tables, LAMMPS pair_style eam, and the
ZJW model's published lattice constant / cohesive energy / bulk modulus."""

import numpy as np
import pytest
from ase.build import bulk, fcc100
from ase.calculators.eam import EAM

import frame
import frame_atomistic as fa
from frame.ase import FrameCalculator
from frame_atomistic.eam import EAMTables
from frame_atomistic.lammps_ref import lammps_available, lammps_eam, lammps_potential

REL = 1e-5


def omm_calc(potential="zjw", mode="auto", platform="Reference", **kw):
    ff = frame.ForceField([fa.eam_term(potential, group="all", mode=mode, **kw)])
    return FrameCalculator(ff, backend=frame.OpenMMBackend(platform), units="openmm", masses=196.96654)


def configs():
    rng = np.random.default_rng(42)
    b = bulk("Au", "fcc", a=4.08, cubic=True).repeat(4)  # 256 atoms, 1.63 nm > 2 r_c
    s = fcc100("Au", size=(6, 6, 4), a=4.08, vacuum=8.0, orthogonal=True, periodic=True)  # (100) slab
    p1 = s.copy()
    p1.positions += rng.normal(scale=0.08, size=p1.positions.shape)
    p2 = b.copy()
    p2.positions += rng.normal(scale=0.15, size=p2.positions.shape)
    return {"bulk": b, "slab100": s, "slab_perturbed": p1, "bulk_perturbed": p2}


def check_same(atoms, calc, ref, rel=REL):
    a1, a2 = atoms.copy(), atoms.copy()
    a1.calc, a2.calc = calc, ref
    e, er = a1.get_potential_energy(), a2.get_potential_energy()
    f, fr = a1.get_forces(), a2.get_forces()
    assert abs(e - er) <= rel * abs(er), (e, er)
    scale = max(np.abs(fr).max(), 1e-2)  # perfect lattices: forces ~ 0, compare to 0.01 eV/Å
    assert np.abs(f - fr).max() <= rel * scale, np.abs(f - fr).max()
    return abs(e - er) / abs(er), np.abs(f - fr).max() / scale


@pytest.mark.parametrize("mode", ["analytic", "table"])
def test_zjw_openmm_equals_ase(mode):
    ref = EAMTables.zjw_au().ase_calculator()
    calc = omm_calc("zjw", mode)
    for _name, atoms in configs().items():
        check_same(atoms, calc, ref)


def test_zjw_setfl_file_through_ase(tmp_path):
    """A setfl file written from the ZJW functions (coarse: 1000 points), read by ASE
    itself as the reference and by the plugin through ASE for OpenMM. (funcfl cannot
    hold ZJW: it stores φ as r φ = c Z², i.e. φ ≥ 0, and ZJW's φ is attractive.)"""
    path = str(tmp_path / "Au_zjw.eam.alloy")
    EAMTables.zjw_au(nr=1000, nrho=1000).write_setfl(path)
    ref = EAM(potential=path)
    calc = omm_calc(path)
    cf = configs()
    for name in ("slab100", "slab_perturbed", "bulk_perturbed"):
        check_same(cf[name], calc, ref)


def au_u3():
    p = lammps_potential("Au_u3.eam")
    if p is None:
        pytest.skip("Au_u3.eam (lammps wheel) not installed")
    return p


def test_au_u3_funcfl_equals_ase(tmp_path):
    pot = au_u3()
    ref = EAM(potential=pot)
    calc = omm_calc(pot)
    cf = configs()
    for name in ("bulk", "slab_perturbed", "bulk_perturbed"):
        check_same(cf[name], calc, ref)
    # a funcfl written by ASE from those tables reads back to the same model
    path = str(tmp_path / "Au_copy.eam")
    ref.write_potential(path)
    check_same(cf["slab_perturbed"], omm_calc(path), ref)


@pytest.mark.lammps
def test_au_u3_equals_lammps():
    pot = au_u3()
    if not lammps_available():
        pytest.skip("lammps does not import")
    atoms = configs()["slab_perturbed"]
    out = lammps_eam(atoms.positions, np.diag(atoms.cell.array), pot)
    # LAMMPS converts funcfl charges with 27.2*0.529 eV Å (ASE: CODATA Hartree*Bohr)
    ff = frame.ForceField([fa.eam_term(pot, group="all")])
    from frame_atomistic import eam as eam_mod

    t = EAMTables.from_file(pot, z2r="lammps")
    eam_mod._TABLE_CACHE[(pot, 4000)] = t
    try:
        a = atoms.copy()
        a.calc = FrameCalculator(ff, backend=frame.OpenMMBackend("Reference"), units="openmm", masses=196.97)
        e, f = a.get_potential_energy(), a.get_forces()
    finally:
        eam_mod._TABLE_CACHE.pop((pot, 4000))
    assert abs(e - out["energy"]) < 1e-6 * abs(e)
    # LAMMPS interpolates the tables with its own cubic (not scipy's not-a-knot spline): ~2e-5
    assert np.abs(f - out["forces"]).max() < 5e-5 * np.abs(f).max()


def test_cpu_platform_agrees_with_reference():
    atoms = configs()["slab_perturbed"]
    a1, a2 = atoms.copy(), atoms.copy()
    a1.calc, a2.calc = omm_calc(platform="CPU"), omm_calc(platform="Reference")
    assert np.abs(a1.get_forces() - a2.get_forces()).max() < 1e-4 * np.abs(a2.get_forces()).max()
    assert abs(a1.get_potential_energy() - a2.get_potential_energy()) < 1e-6 * abs(a2.get_potential_energy())


def test_zjw_lattice_constant_cohesive_energy_bulk_modulus():
    """ZJW 2004 Au: a = 4.08 Å, E_c = 3.93 eV; B: ZJW fit 1.67 Mbar class (expt. 1.67-1.80 Mbar)."""
    calc = omm_calc("zjw", "analytic")
    a_s = np.linspace(4.04, 4.12, 9)
    E = []
    for a in a_s:
        at = bulk("Au", "fcc", a=a, cubic=True).repeat(4)
        at.calc = calc
        E.append(at.get_potential_energy() / len(at))
    V = a_s**3 / 4
    c = np.polyfit(V, E, 3)
    roots = np.roots(np.polyder(c))
    V0 = float(np.real(roots[np.argmin(np.abs(roots - 4.08**3 / 4))]))
    a0 = (4 * V0) ** (1 / 3)
    E0 = float(np.polyval(c, V0))
    B = V0 * np.polyval(np.polyder(c, 2), V0) * 160.21766  # GPa
    assert abs(a0 - 4.08) < 2e-3, a0
    assert abs(E0 + 3.93) < 2e-3, E0
    assert 150 < B < 200, B


def test_density_outside_table_refused_or_extrapolated():
    at = bulk("Au", "fcc", a=2.6, cubic=True).repeat(7)  # compressed: ρ beyond the 3 ρ_e table
    at.calc = omm_calc("zjw", "table")
    with pytest.raises(frame.ValidationError, match="exceeds the embedding table"):
        at.get_potential_energy()
    at.calc = omm_calc("zjw", "table", out_of_range="extrapolate")
    e = at.get_potential_energy()
    assert np.isfinite(e) and np.isfinite(at.get_forces()).all()


def test_missing_file_clear_error():
    at = bulk("Au", "fcc", a=4.08, cubic=True).repeat(4)
    at.calc = omm_calc("/nonexistent/Au.eam")
    with pytest.raises(frame.ValidationError, match="not found"):
        at.get_potential_energy()


def test_ase_optimisation_and_dynamics_of_gold_cluster():
    """FrameCalculator + EAM drives ASE: BFGS relaxes a perturbed Au55 cluster, then NVE conserves energy."""
    from ase import units
    from ase.cluster import Icosahedron
    from ase.md.verlet import VelocityVerlet
    from ase.optimize import BFGS

    at = Icosahedron("Au", 3)
    at.positions += np.random.default_rng(3).normal(scale=0.05, size=at.positions.shape)
    at.center(vacuum=8.0)
    at.pbc = False
    at.calc = omm_calc(platform="CPU")
    f0 = np.abs(at.get_forces()).max()
    BFGS(at, logfile=None).run(fmax=0.01, steps=200)
    assert np.abs(at.get_forces()).max() < 0.011 < f0
    assert -3.5 < at.get_potential_energy() / len(at) < -3.0
    at.set_momenta(
        np.random.default_rng(1).normal(size=(len(at), 3)) * np.sqrt(at.get_masses()[:, None] * units.kB * 150.0)
    )
    e0 = at.get_total_energy()
    VelocityVerlet(at, timestep=2 * units.fs).run(100)
    assert abs(at.get_total_energy() - e0) < 1.5e-3  # eV over 0.2 ps for 55 atoms (kT(150 K) = 12.9 meV)
