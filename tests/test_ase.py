"""frame.ase.FrameCalculator: per-atom energies, triclinic cells, refusals,
the docstring example, and an ASE cell relaxation of an fcc LJ crystal
against the analytic lattice constant.

References are independent of the code under test: ASE's own LennardJones
calculator, finite differences (ase.calculators.fd) and a direct fcc
lattice sum.
"""

import doctest

import numpy as np
import pytest
from ase.build import bulk
from ase.calculators.calculator import PropertyNotImplementedError
from ase.calculators.fd import calculate_numerical_forces, calculate_numerical_stress
from ase.calculators.lj import LennardJones

import frame
import frame.ase
from frame.ase import FrameCalculator, TermNotSupportedError

SIGMA, EPS = 3.405, 0.0103  # argon [Å], [eV]
RC = 2.5  # cut-off [sigma]


def lj_calc(backend="numba"):
    ff = frame.ForceField([frame.lj_term(types=("Ar",), r_cut=RC)])
    return FrameCalculator(ff, backend=backend, length_scale=SIGMA, energy_scale=EPS)


def ase_lj():
    return LennardJones(sigma=SIGMA, epsilon=EPS, rc=RC * SIGMA, smooth=False)


def sheared_argon(seed=4, rattle=0.1):
    """Rattled fcc argon in a non-orthorhombic (rhombohedral primitive) cell, further sheared."""
    atoms = bulk("Ar", "fcc", a=5.3).repeat((4, 3, 5))
    cell = atoms.cell.array.copy()
    cell[2] += 0.3 * cell[0]
    atoms.set_cell(cell, scale_atoms=True)
    atoms.rattle(rattle, seed=seed)
    return atoms


def with_calc(atoms, calc):
    a = atoms.copy()
    a.calc = calc
    return a


# ------------------------------------------------------------ doctest
def test_module_docstring_example_runs():
    res = doctest.testmod(frame.ase, optionflags=doctest.ELLIPSIS)
    assert res.attempted >= 8
    assert res.failed == 0


# ------------------------------------------------------------ per-atom energies
@pytest.mark.parametrize("backend", ["numba", "reference"])
def test_per_atom_energies_orthorhombic_match_ase_and_sum_to_energy(backend):
    atoms = bulk("Ar", "fcc", a=5.3, cubic=True).repeat(4)
    atoms.rattle(0.15, seed=3)
    a, r = with_calc(atoms, lj_calc(backend)), with_calc(atoms, ase_lj())
    en, e = a.get_potential_energies(), a.get_potential_energy()
    assert a.calc.path == "engine"
    assert en.shape == (len(atoms),)
    assert en.sum() == pytest.approx(e, rel=1e-12)
    np.testing.assert_allclose(en, r.get_potential_energies(), rtol=0, atol=1e-12)
    assert e == pytest.approx(r.get_potential_energy(), rel=1e-10)


def test_per_atom_energies_triclinic_match_ase_and_sum_exactly():
    atoms = sheared_argon()
    a, r = with_calc(atoms, lj_calc()), with_calc(atoms, ase_lj())
    en, e = a.get_potential_energies(), a.get_potential_energy()
    assert a.calc.path == "pair_list"
    assert float(np.sum(en)) == e
    np.testing.assert_allclose(en, r.get_potential_energies(), rtol=0, atol=1e-12)
    # the per-atom split is half of each pair: atoms differ in a rattled crystal
    assert np.ptp(en) > 1e-4


def test_per_atom_energies_of_a_term_without_split_are_refused_clearly():
    """A backend term without per-particle energies and no pair kernel: energies refused,
    naming the term kind; energy and forces still work."""
    from frame.forcefield import TermSpec

    class ConstantEnergy:
        def __init__(self, rt, engine):
            self.label, self.cutoff = rt.label, 0.0

        def compute(self, eng, need_energy, need_virial):
            return 1.0, np.zeros((3, 3))

    class P:
        @frame.hookimpl
        def register_terms(self, register):
            register(TermSpec(kind="toy_constant", pairwise=False))

        @frame.hookimpl
        def register_term_implementations(self, register):
            register("numba", "toy_constant", ConstantEnergy)

    name = frame.register_plugin(P(), name="toy-constant-term")
    try:
        ff = frame.ForceField([frame.lj_term(types=("Ar",)), frame.Term("toy_constant")])
        atoms = with_calc(
            bulk("Ar", "fcc", a=5.3, cubic=True).repeat(4), FrameCalculator(ff, length_scale=SIGMA, energy_scale=EPS)
        )
        ref = with_calc(atoms, ase_lj())
        assert atoms.get_potential_energy() == pytest.approx(ref.get_potential_energy() + EPS, rel=1e-12)
        with pytest.raises(PropertyNotImplementedError, match="toy_constant.*per-atom energies"):
            atoms.get_potential_energies()
    finally:
        frame.unregister_plugin(name)


# ------------------------------------------------------------ triclinic cells
def test_primitive_and_sheared_cells_give_the_cubic_energy_per_atom():
    a0 = 5.3
    cubic = with_calc(bulk("Ar", "fcc", a=a0, cubic=True).repeat(4), lj_calc())
    e_cubic = cubic.get_potential_energy() / len(cubic)
    assert cubic.calc.path == "engine"
    s_cubic = cubic.get_stress()
    for atoms in (
        bulk("Ar", "fcc", a=a0),  # 1 atom, 60 degree rhombohedral cell
        bulk("Ar", "fcc", a=a0).repeat((2, 3, 4)),
        bulk("Ar", "fcc", a=a0, orthorhombic=True).repeat((2, 2, 1)),
    ):  # edges < 2 r_c
        a = with_calc(atoms, lj_calc())
        assert a.get_potential_energy() / len(a) == pytest.approx(e_cubic, rel=1e-12)
        assert a.calc.path == "pair_list"
        # the crystal is the same: the same hydrostatic stress, no shear
        np.testing.assert_allclose(a.get_stress(), s_cubic, rtol=0, atol=1e-14)


def test_triclinic_forces_and_stress_match_finite_differences():
    atoms = with_calc(sheared_argon(), lj_calc())
    f = atoms.get_forces()
    s = atoms.get_stress()
    assert atoms.calc.path == "pair_list"
    assert np.abs(f).max() > 1e-2 and np.abs(s[3:]).max() > 1e-6  # not trivially zero
    f_num = calculate_numerical_forces(atoms, eps=1e-5)
    np.testing.assert_allclose(f, f_num, rtol=0, atol=1e-7)
    s_num = calculate_numerical_stress(atoms, eps=1e-6)
    np.testing.assert_allclose(s, s_num, rtol=0, atol=1e-9)
    # and ASE's own LJ on the same sheared cell
    ref = with_calc(atoms, ase_lj())
    np.testing.assert_allclose(f, ref.get_forces(), rtol=0, atol=1e-12)
    np.testing.assert_allclose(s, ref.get_stress(), rtol=0, atol=1e-14)


@pytest.mark.parametrize("backend", ["numba", "reference"])
def test_numerical_stress_of_a_cubic_cell_works(backend):
    """ASE's numerical stress shears the cell: it used to be refused."""
    atoms = bulk("Ar", "fcc", a=5.3, cubic=True).repeat(4)
    atoms.rattle(0.1, seed=9)
    atoms.calc = lj_calc(backend)
    s = atoms.get_stress()
    assert atoms.calc.path == "engine"
    np.testing.assert_allclose(s, calculate_numerical_stress(atoms, eps=1e-6), rtol=0, atol=1e-9)


def test_non_pair_term_in_triclinic_cell_is_refused_before_any_backend_call():
    from frame.forcefield import TermSpec

    class Forbidden:
        def __init__(self, *a, **k):
            raise AssertionError("a backend was asked to build the term")

    class NoCompile(frame.Backend):
        name = "no-compile"

        def compile(self, *a, **k):
            raise AssertionError("the backend was compiled")

    class P:
        @frame.hookimpl
        def register_terms(self, register):
            register(TermSpec(kind="toy_manybody", pairwise=False))

        @frame.hookimpl
        def register_term_implementations(self, register):
            register("numba", "toy_manybody", Forbidden)

    name = frame.register_plugin(P(), name="toy-manybody-term")
    try:
        ff = frame.ForceField([frame.lj_term(types=("Ar",)), frame.Term("toy_manybody")])
        for backend in ("numba", NoCompile()):
            atoms = with_calc(
                sheared_argon(), FrameCalculator(ff, backend=backend, length_scale=SIGMA, energy_scale=EPS)
            )
            with pytest.raises(TermNotSupportedError) as exc:
                atoms.get_potential_energy()
            msg = str(exc.value)
            assert "toy_manybody" in msg and "not orthorhombic" in msg and "lj_cut_shift" in msg
            assert isinstance(exc.value, PropertyNotImplementedError)
            assert isinstance(exc.value, frame.UnsupportedError)
    finally:
        frame.unregister_plugin(name)


# ------------------------------------------------------------ cell relaxation
def fcc_lattice_sum(a, rc=RC):
    """Energy per atom [epsilon] and its derivative d/da of the fcc crystal with cubic
    lattice constant ``a`` [sigma] under the cut-and-shifted LJ, by a direct sum
    over lattice vectors R = (a/2)(i, j, k), i + j + k even, 0 < |R| < rc."""
    m = int(np.ceil(2 * rc / a)) + 1
    g = np.arange(-m, m + 1)
    ijk = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    ijk = ijk[(ijk.sum(1) % 2 == 0) & (np.abs(ijk).sum(1) > 0)]
    r = 0.5 * a * np.linalg.norm(ijk, axis=1)
    r = r[r < rc]
    phi = 4 * (r**-12 - r**-6) - 4 * (rc**-12 - rc**-6)
    dphi = -24 * (2 * r**-13 - r**-7)
    return 0.5 * phi.sum(), 0.5 * (dphi * r / a).sum()


def analytic_lattice_constant():
    from scipy.optimize import brentq

    # no shell crosses the cut-off for a in [1.50, 1.58] sigma: the sum is smooth there
    return brentq(lambda a: fcc_lattice_sum(a)[1], 1.50, 1.58, xtol=1e-14, rtol=1e-15)


def test_lattice_sum_reference_is_sane():
    a0 = analytic_lattice_constant()
    e0, de = fcc_lattice_sum(a0)
    assert abs(de) < 1e-10
    assert fcc_lattice_sum(a0 * 1.01)[0] > e0 and fcc_lattice_sum(a0 * 0.99)[0] > e0
    # with the full LJ the lattice sum must approach the classic -8.61 epsilon per atom at 1.5416 sigma
    # (here truncated at 2.5 sigma and shifted: a shallower, slightly larger minimum)
    assert -8.61 < e0 < -6.0 and 1.5416 < a0 < 1.57


def test_frechet_cell_filter_relaxes_fcc_to_the_analytic_lattice_constant():
    from ase.filters import FrechetCellFilter
    from ase.optimize import FIRE

    a0 = analytic_lattice_constant() * SIGMA  # [Å]
    e0 = fcc_lattice_sum(a0 / SIGMA)[0] * EPS  # [eV per atom]
    atoms = bulk("Ar", "fcc", a=5.45, cubic=True).repeat(4)  # 3 % too large
    atoms.rattle(0.02, seed=2)
    atoms.calc = lj_calc()
    # FIRE: no dense Hessian of the 3N + 9 degrees of freedom to diagonalise every step
    opt = FIRE(FrechetCellFilter(atoms), logfile=None)
    assert opt.run(fmax=1e-6, steps=2000)  # [eV/Å]
    n = len(atoms)
    a = (4 * atoms.get_volume() / n) ** (1 / 3)
    assert a == pytest.approx(a0, rel=1e-5)
    # a cubic crystal again: equal edges, right angles, no stress, the lattice-sum energy
    np.testing.assert_allclose(atoms.cell.cellpar(), [4 * a0] * 3 + [90] * 3, rtol=1e-5)
    assert np.abs(atoms.get_stress()).max() < 1e-7  # [eV/Å^3]; bulk modulus ~ 0.02 eV/Å^3
    assert atoms.get_potential_energy() / n == pytest.approx(e0, rel=1e-8)
