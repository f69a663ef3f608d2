"""LJ energies, forces and virials: finite differences, backends against each
other, and against ASE's own LennardJones calculator."""

import numpy as np
import pytest
from conftest import random_gas

import frame


def _eval(backend, system, ff):
    return backend.compile(system, ff, frame.VelocityVerlet(dt=0.001)).evaluate()


def _energy(system, ff, pos, backend=None):
    s = system.copy()
    s.positions = pos
    return _eval(backend or frame.ReferenceBackend(), s, ff).potential_energy


@pytest.mark.parametrize("periodic", [(True, True, True), (True, False, True), (False, False, False)])
def test_forces_are_minus_gradient(periodic):
    s = random_gas(40, 5.0, periodic, seed=1, min_dist=0.9, types=2)
    ff = frame.ForceField(
        [
            frame.Term(
                "lj_cut_shift",
                params={"r_cut": 2.2},
                types={"A": {"epsilon": 1.0, "sigma": 1.0}, "B": {"epsilon": 0.5, "sigma": 0.9}},
            )
        ]
    )
    st = _eval(frame.NumbaBackend(skin=0.2), s, ff)
    h = 1e-6
    rng = np.random.default_rng(0)
    for i in rng.choice(s.n, 6, replace=False):
        for a in range(3):
            p1 = s.positions.copy()
            p1[i, a] += h
            p2 = s.positions.copy()
            p2[i, a] -= h
            fd = -(_energy(s, ff, p1) - _energy(s, ff, p2)) / (2 * h)
            assert fd == pytest.approx(st.forces[i, a], rel=1e-6, abs=1e-6)


def test_virial_equals_volume_derivative(small_liquid, lj_ff):
    """W_aa = -dU/d(eps_aa) under affine scaling of box and positions along a."""
    st = _eval(frame.NumbaBackend(), small_liquid, lj_ff)
    h = 1e-6
    for a in range(3):
        e = []
        for sgn in (1, -1):
            s = small_liquid.copy()
            f = np.ones(3)
            f[a] += sgn * h
            s.positions = s.positions * f
            s.box = frame.Box(s.box.lengths * f)
            e.append(_eval(frame.NumbaBackend(), s, lj_ff).potential_energy)
        assert -(e[0] - e[1]) / (2 * h) == pytest.approx(st.virial[a, a], rel=1e-6)


def test_shift_makes_energy_continuous_at_cutoff():
    box = frame.Box([20.0, 20.0, 20.0])
    ff = frame.ForceField([frame.lj_term(r_cut=2.5)])
    es = []
    for r in (2.5 - 1e-7, 2.5 + 1e-7):
        s = frame.System([[5, 5, 5], [5 + r, 5, 5]], box)
        es.append(_eval(frame.NumbaBackend(), s, ff).potential_energy)
    assert abs(es[0]) < 1e-8 and es[1] == 0.0
    # analytic value at r = 1.5
    s = frame.System([[5, 5, 5], [6.5, 5, 5]], box)
    u = lambda r: 4 * (r**-12 - r**-6)
    assert _eval(frame.NumbaBackend(), s, ff).potential_energy == pytest.approx(u(1.5) - u(2.5), rel=1e-14)


@pytest.mark.parametrize("periodic", [(True, True, True), (False, False, False), (True, True, False)])
def test_numba_equals_reference(periodic):
    s = random_gas(120, 6.0, periodic, seed=4, types=2)
    ff = frame.ForceField(
        [
            frame.Term(
                "lj_cut_shift",
                params={"r_cut": 2.5},
                types={"A": {"epsilon": 1.0, "sigma": 1.0}, "B": {"epsilon": 0.7, "sigma": 1.1}},
            )
        ]
    )
    ref = _eval(frame.ReferenceBackend(), s, ff)
    for threads in (1, 2):
        nb = _eval(frame.NumbaBackend(skin=0.3, threads=threads), s, ff)
        assert nb.potential_energy == pytest.approx(ref.potential_energy, rel=1e-8)
        np.testing.assert_allclose(nb.forces, ref.forces, rtol=1e-8, atol=1e-8 * np.abs(ref.forces).max())
        np.testing.assert_allclose(nb.virial, ref.virial, rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize("platform,rtol", [("Reference", 1e-10), ("CPU", 1e-5)])
@pytest.mark.parametrize("periodic", [(True, True, True), (False, False, False)])
def test_openmm_equals_reference(platform, rtol, periodic):
    s = random_gas(100, 6.0, periodic, seed=7, types=2)
    ff = frame.ForceField(
        [
            frame.Term(
                "lj_cut_shift",
                pairs={
                    ("A", "A"): {"epsilon": 1.0, "sigma": 1.0},
                    ("A", "B"): {"epsilon": 0.8, "sigma": 1.05, "r_cut": 2.0},
                    ("B", "B"): {"epsilon": 0.6, "sigma": 1.1},
                },
            )
        ]
    )
    ref = _eval(frame.ReferenceBackend(), s, ff)
    om = _eval(frame.OpenMMBackend(platform=platform), s, ff)
    assert om.potential_energy == pytest.approx(ref.potential_energy, rel=rtol)
    scale = np.abs(ref.forces).max()
    np.testing.assert_allclose(om.forces, ref.forces, rtol=0, atol=rtol * 10 * scale)
    np.testing.assert_allclose(om.virial, ref.virial, rtol=0, atol=max(rtol, 1e-6) * 100 * np.abs(ref.virial).max())


def test_openmm_refuses_mixed_boundaries(lj_ff):
    s = random_gas(20, 6.0, (True, True, False), seed=1)
    with pytest.raises(frame.UnsupportedError, match="mixed periodic"):
        frame.OpenMMBackend(platform="Reference").compile(s, lj_ff, frame.VelocityVerlet(dt=0.001))


def test_frame_calculator_matches_ase_lennard_jones():
    from ase.build import bulk
    from ase.calculators.lj import LennardJones

    from frame.ase import FrameCalculator

    sigma, eps = 3.405, 0.0103
    atoms = bulk("Ar", "fcc", a=5.3, cubic=True).repeat(4)
    atoms.rattle(0.15, seed=3)
    ref = atoms.copy()
    ref.calc = LennardJones(sigma=sigma, epsilon=eps, rc=2.5 * sigma, smooth=False)
    for backend in ("numba", "reference", frame.OpenMMBackend(platform="Reference")):
        atoms.calc = FrameCalculator(
            frame.ForceField([frame.lj_term(types=("Ar",))]), backend=backend, length_scale=sigma, energy_scale=eps
        )
        assert atoms.get_potential_energy() == pytest.approx(ref.get_potential_energy(), rel=1e-10)
        np.testing.assert_allclose(atoms.get_forces(), ref.get_forces(), atol=1e-10)
        tol = 1e-12 if isinstance(backend, str) else 1e-9  # OpenMM: virial by finite strains
        np.testing.assert_allclose(atoms.get_stress(), ref.get_stress(), atol=tol)


def test_frame_calculator_drives_ase_optimizer():
    """FIRE on an LJ cluster through FrameCalculator reaches a force-free minimum."""
    from ase import Atoms
    from ase.optimize import FIRE

    from frame.ase import FrameCalculator

    rng = np.random.default_rng(1)
    pos = np.array([[0, 0, 0], [1.1, 0, 0], [0.55, 0.95, 0], [0.55, 0.32, 0.9]]) + rng.normal(0, 0.05, (4, 3))
    atoms = Atoms("Ar4", positions=pos, pbc=False)
    atoms.calc = FrameCalculator(frame.ForceField([frame.lj_term(types=("Ar",), r_cut=4.0)]))
    FIRE(atoms, logfile=None).run(fmax=1e-6, steps=2000)
    # tetrahedron of side 2^(1/6): energy 6 * (-1 - U(4.0))
    u = lambda r: 4 * (r**-12 - r**-6)
    assert atoms.get_potential_energy() == pytest.approx(6 * (-1 - u(4.0)), rel=1e-8)
    d = atoms.get_all_distances()[np.triu_indices(4, 1)]
    np.testing.assert_allclose(d, 2 ** (1 / 6), rtol=1e-5)


@pytest.mark.parametrize("platform,rtol", [("Reference", 1e-10), ("CPU", 1e-5)])
@pytest.mark.parametrize("periodic", [(True, True, True), (False, False, False)])
def test_openmm_fast_path_equals_reference(platform, rtol, periodic):
    """Lorentz–Berthelot tables, one cut-off: NonbondedForce + energy-only shift."""
    s = random_gas(100, 6.0, periodic, seed=8, types=2)
    ff = frame.ForceField(
        [
            frame.Term(
                "lj_cut_shift",
                params={"r_cut": 2.4},
                types={"A": {"epsilon": 1.0, "sigma": 1.0}, "B": {"epsilon": 0.6, "sigma": 1.1}},
            )
        ]
    )
    ref = _eval(frame.ReferenceBackend(), s, ff)
    eng = frame.OpenMMBackend(platform=platform).compile(s, ff, frame.VelocityVerlet(dt=0.001))
    assert eng.terms[0].path == "NonbondedForce"
    om = eng.evaluate()
    assert om.potential_energy == pytest.approx(ref.potential_energy, rel=rtol)
    np.testing.assert_allclose(om.forces, ref.forces, rtol=0, atol=rtol * 10 * np.abs(ref.forces).max())
    # the energy-only shift group is not integrated: NVE on both backends agrees over a short run
    st0 = eng.fetch({"velocities", "energy"})
    eng.advance(200)
    st1 = eng.fetch({"velocities", "energy"})
    e0 = st0.kinetic_energy + st0.potential_energy
    e1 = st1.kinetic_energy + st1.potential_energy
    assert abs(e1 - e0) / s.n < 5e-3


def test_openmm_zero_epsilon_pairs_may_overlap():
    """A pair type with epsilon = 0 contributes exactly nothing even at r -> 0
    (OpenMM CPU evaluates in mixed precision, where 0/r^12 would be NaN)."""
    s = frame.System([[5, 5, 5], [5 + 1e-4, 5, 5]], frame.Box([10, 10, 10]), types=[0, 1], type_names=["A", "B"])
    ff = frame.ForceField(
        [
            frame.Term(
                "lj_cut_shift",
                params={"r_cut": 2.0},
                pairs={
                    ("A", "A"): {"epsilon": 1.0, "sigma": 1.0},
                    ("B", "B"): {"epsilon": 1.0, "sigma": 1.0},
                    ("A", "B"): {"epsilon": 0.0, "sigma": 1.0},
                },
            )
        ]
    )
    for platform in ("Reference", "CPU"):
        st = _eval(frame.OpenMMBackend(platform=platform), s, ff)
        assert st.potential_energy == 0.0 and np.all(st.forces == 0.0)


@pytest.mark.parametrize("ncell,types", [(6, 1), (8, 1), (8, 2)])
def test_numba_schedules_equal_reference(ncell, types):
    """The three numba LJ paths: one parameter set on a grid too small to colour
    (5 cells per edge: cell chunks into private buffers), one parameter set on a
    coloured grid (7 cells per edge), and per-type tables. Each equals the O(N²)
    reference, and 1 and 2 threads agree to the bit."""
    pos, L = frame.fcc_lattice(ncell, 0.8442)
    pos = pos + np.random.default_rng(ncell).normal(scale=0.05, size=pos.shape)
    t = np.arange(len(pos)) % types if types > 1 else None
    s = frame.System(pos, frame.Box(L), types=t, type_names=["A", "B"][:types])
    spec = {"A": {"epsilon": 1.0, "sigma": 1.0}, "B": {"epsilon": 0.7, "sigma": 1.05}}
    ff = frame.ForceField(
        [frame.Term("lj_cut_shift", params={"r_cut": 1.5}, types={k: spec[k] for k in ["A", "B"][:types]})]
    )
    ref = _eval(frame.ReferenceBackend(), s, ff)
    out = []
    for threads in (1, 2):
        eng = frame.NumbaBackend(skin=0.3, threads=threads).compile(s, ff, frame.VelocityVerlet(dt=0.001))
        term, h = eng.terms[0], eng.hlist
        assert (term.uniform is not None) == (types == 1)
        assert (h.chunk_start is not None) == (ncell == 6), h.ncell
        nb = eng.evaluate()
        assert nb.potential_energy == pytest.approx(ref.potential_energy, rel=1e-10)
        np.testing.assert_allclose(nb.forces, ref.forces, rtol=1e-9, atol=1e-10 * np.abs(ref.forces).max())
        np.testing.assert_allclose(nb.virial, ref.virial, rtol=1e-9, atol=1e-9)
        eng.compute_forces()  # forces-only kernel: same forces
        np.testing.assert_allclose(eng.force, nb.forces, rtol=1e-12, atol=1e-12 * np.abs(ref.forces).max())
        out.append((nb.forces.copy(), eng.force.copy()))
    assert np.array_equal(out[0][0], out[1][0]) and np.array_equal(out[0][1], out[1][1])
