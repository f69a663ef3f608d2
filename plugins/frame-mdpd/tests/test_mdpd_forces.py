"""Conservative MDPD forces: −∇U by finite differences, virial = −dU/dε by
finite box strains, numba vs the NumPy reference, both kernels."""

import numpy as np
import pytest

import frame
from frame_mdpd import mdpd_term
from frame_mdpd import reference as R

PER = np.array([True, True, True])


def config(n=80, L=3.3, seed=0, types=1):
    rng = np.random.default_rng(seed)
    Ls = np.array([L, L * 1.1, L * 0.95])
    pos = rng.random((n, 3)) * Ls
    t = rng.integers(0, types, n) if types > 1 else None
    names = [chr(65 + i) for i in range(types)]
    return frame.System(pos, frame.Box(Ls), types=t, type_names=names, units="dpd")


def engine(system, term, threads=None):
    ff = frame.ForceField([term])
    return frame.Simulation(
        system, ff, frame.VelocityVerlet(dt=0.01), backend=frame.NumbaBackend(skin=0.3, threads=threads)
    ).engine


def A_table(system, A, pairs):
    nt = system.n_types
    tab = np.full((nt, nt), A)
    for (a, b), v in pairs.items():
        i, j = system.type_index(a), system.type_index(b)
        tab[i, j] = tab[j, i] = v
    return tab


@pytest.mark.parametrize("kernel", ["warren", "lucy"])
def test_force_is_minus_gradient_of_energy(kernel):
    s = config(types=2)
    pairs = {("A", "B"): -30.0}
    eng = engine(s, mdpd_term(A=-40.0, B=25.0, r_d=0.75, kernel=kernel, types=("A", "B"), pairs=pairs))
    st = eng.evaluate()
    At = A_table(s, -40.0, pairs)
    pos = np.array(s.positions)
    L = s.box.lengths

    def U(p):
        return R.energy(p, L, PER, At, 25.0, 1.0, 0.75, kernel, s.types)

    assert st.potential_energy == pytest.approx(U(pos), rel=1e-12)
    h = 1e-5
    rng = np.random.default_rng(1)
    worst = 0.0
    for i in rng.choice(len(pos), 8, replace=False):
        for a in range(3):
            p1 = pos.copy()
            p1[i, a] += h
            p2 = pos.copy()
            p2[i, a] -= h
            fd = -(U(p1) - U(p2)) / (2 * h)
            worst = max(worst, abs(fd - st.forces[i, a]) / (np.abs(st.forces).max()))
    assert worst < 1e-7, worst


@pytest.mark.parametrize("kernel,weight", [("warren", "gradient"), ("lucy", "gradient"), ("lucy", "lammps")])
def test_numba_matches_numpy_reference(kernel, weight):
    s = config(n=120, seed=3)
    eng = engine(s, mdpd_term(kernel=kernel, force_weight=weight))
    st = eng.evaluate()
    F, W, rho = R.forces(np.array(s.positions), s.box.lengths, PER, -40.0, 25.0, 1.0, 0.75, kernel, weight)
    assert np.abs(st.forces - F).max() <= 1e-12 * np.abs(F).max()
    assert np.abs(st.virial - W).max() <= 1e-11 * np.abs(W).max()
    assert np.allclose(eng.provide("mdpd_density"), rho, rtol=1e-13)
    assert np.allclose(eng.provide("per_particle_virial").sum(0)[[0, 3, 5]], np.diag(W), rtol=1e-12)


def test_lammps_weight_is_not_conservative_for_lucy():
    """The LAMMPS force (Lucy density, weight 1 − r/r_d) is not −∇U: it differs from the gradient weight."""
    s = config(n=120, seed=3)
    F1 = engine(s, mdpd_term(kernel="lucy", force_weight="lammps")).evaluate().forces
    F2 = engine(s, mdpd_term(kernel="lucy", force_weight="gradient")).evaluate().forces
    assert np.abs(F1 - F2).max() > 1e-3 * np.abs(F2).max()


@pytest.mark.parametrize("kernel", ["warren", "lucy"])
def test_virial_is_volume_derivative(kernel):
    """W_aa = −dU/dε_a under x_a → (1+ε_a) x_a (box scaled too); W_xy = −dU/dγ under x += γ y."""
    s = config(n=100, seed=5)
    st = engine(s, mdpd_term(kernel=kernel)).evaluate()
    pos = np.array(s.positions)
    L = s.box.lengths.copy()
    h = 1e-6
    for a in range(3):
        S = np.ones(3)
        S[a] += h
        up = R.energy(pos * S, L * S, PER, -40.0, 25.0, 1.0, 0.75, kernel)
        S[a] -= 2 * h
        dn = R.energy(pos * S, L * S, PER, -40.0, 25.0, 1.0, 0.75, kernel)
        assert -(up - dn) / (2 * h) == pytest.approx(st.virial[a, a], rel=1e-6, abs=1e-6 * abs(st.virial).max())
    # shear: affine x += g*y of the minimum-image pair vectors (U depends on pair distances only)
    d, r = R.pair_geometry(pos, L, PER)

    def U_sheared(g):
        dd = d.copy()
        dd[..., 0] += g * dd[..., 1]
        rr = np.sqrt((dd**2).sum(-1))
        np.fill_diagonal(rr, 1e30)
        rho = R.kernel_w(rr, 0.75, kernel).sum(1)
        wc = np.clip(1 - rr, 0, None)
        return np.pi * 0.75**4 * 25.0 / 30 * (rho**2).sum() + 0.25 * (-40.0 * wc**2).sum()

    shear = -(U_sheared(h) - U_sheared(-h)) / (2 * h)
    assert shear == pytest.approx(st.virial[0, 1], rel=1e-5, abs=1e-6 * abs(st.virial).max())


def test_energy_force_pure_dpd_pairwise():
    """B = 0: U = Σ A r_c ω²/2 and F = A ω e (Groot–Warren soft repulsion), checked on two particles."""
    s = frame.System(np.array([[1.0, 1.0, 1.0], [1.6, 1.0, 1.0]]), frame.Box([4.0, 4.0, 4.0]), units="dpd")
    st = engine(s, mdpd_term(A=25.0, B=0.0)).evaluate()
    assert st.potential_energy == pytest.approx(25.0 * 0.4**2 / 2)
    assert st.forces[0, 0] == pytest.approx(-25.0 * 0.4)
    assert st.forces[1, 0] == pytest.approx(25.0 * 0.4)


def test_validation():
    s = config(n=10)
    with pytest.raises(frame.ValidationError, match="r_d"):
        engine(s, mdpd_term(r_d=1.2))
    with pytest.raises(frame.ValidationError, match="kernel"):
        engine(s, mdpd_term(kernel="gauss"))


@pytest.mark.parametrize("thermo", [False, True])
def test_half_list_and_full_list_paths_agree(thermo):
    """Production path: the engine's cell-sorted half list, each pair once with
    Newton's third law. Cross-check path: a full list in original indices, each
    pair from both sides. Same forces (conservative, and with the DPD thermostat:
    dissipative + random with the same keyed noise), energies and virial."""
    s = config(n=150, seed=8)
    s.velocities[:] = np.random.default_rng(3).normal(size=(s.n, 3))
    eng = engine(s, mdpd_term(kernel="lucy"))
    t = eng.terms[0]
    th = (4.5, 3.0, 11, 5, True) if thermo else (0.0, 0.0, 0, 0, True)
    eng.force[:] = 0.0
    t._compute_original(eng, thermo, th, True, True)
    f1, w1, e1, r1 = eng.force.copy(), t._w.copy(), t._e.copy(), t.rho.copy()
    eng.force[:] = 0.0
    t._compute_sorted(eng, thermo, th, True, True)
    assert np.allclose(eng.force, f1, rtol=1e-12, atol=1e-12 * np.abs(f1).max())
    assert np.allclose(t._w, w1, rtol=1e-12, atol=1e-12 * np.abs(w1).max())
    assert np.allclose(t._e, e1, rtol=1e-12, atol=1e-12 * np.abs(e1).max())
    assert np.allclose(t.rho, r1, rtol=1e-12, atol=0)
    assert np.abs(eng.force.sum(0)).max() < 1e-12 * np.abs(eng.force).sum()
    if not thermo:
        F, W, _ = R.forces(np.array(s.positions), s.box.lengths, PER, -40.0, 25.0, 1.0, 0.75, "lucy")
        assert np.abs(f1 - F).max() <= 1e-12 * np.abs(F).max()
