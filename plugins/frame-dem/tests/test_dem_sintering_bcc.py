"""An exact check of the inertia-free solver (3.21, 3.22) and the pair law (3.14, 3.20):
a bcc crystal body shrinks affinely at the rate the law gives for one unit cell.

Derivation. Let every bond of a body have the same length d (a bcc block cut from the
lattice, lattice constant a, nearest neighbours at d = a sqrt(3)/2: 8 bonds per inner
particle; the second neighbours, at a = 1.155 d, are beyond r_bond = 2.001 R) and try the
isotropic affine velocity field about the centre of mass

    v_i = edot (r_i - r_cm),    so    v_ij = v_i - v_j = edot r_ij = edot d e_ij.

The relative velocity of every bond is normal (e_ij . v_ij = edot d, no tangential part),
so the force (3.14, 3.20) of every bond is, by itself,

    F_ij = -f_s e_ij - f_v (edot d) e_ij - f_t * 0 = 0     if     edot = -f_s(d) / (f_v(d) d).

Every bond is balanced by itself, so the force balance (3.21), sum_j F_ij = 0, holds at
every particle, the surface ones included: the surface does not break the affine solution,
a finite block shrinks exactly as an infinite crystal free to shrink would. It is the
solution: with eta > 0 the solution of (3.21) is unique up to a translation (removed by
frame), with eta = 0 (f_t = 0) the equations fix only the bond stretch rates
B v = -f_s/f_v, and frame selects the minimum-norm v; the affine v is that one iff it is
orthogonal to every floppy mode (B u = 0). The homogeneous traceless diagonal strains
u = D r are floppy modes of nearest-neighbour bcc (a <111> bond's stretch rate is
e . D e = tr(D)/3 = 0: the vanishing C11 - C12 of a central-force bcc lattice) and
<D r, r> = sum_a D_aa sum_i x_ia^2, which vanishes for a cube (equal second moments) and not
for a 2 x 3 x 4 cell block: there the minimum-norm solution is not affine (checked below;
every bond still approaches at f_s/f_v). For the cube it is (against the SVD pseudo-inverse).

So the lattice constant, a = (2/sqrt 3) d, obeys

    d(d)/dt = -f_s(d) / f_v(d),     da/dt = (2/sqrt 3) d(d)/dt,     (da/dt)/a = edot,

and the Euler step (3.22) keeps the lattice perfect: r_i + v_i dt = r_cm + (1 + edot dt)(r_i -
r_cm), so a_{k+1} - a_k = dt_k (da/dt)(a_k) exactly. The box measure of the extent (3.26),
L_x = 4 <|x - <x>|>, scales with a in each axis, V ~ a^3 and rho_dot/rho = -(dV/dt)/V =
-3 (da/dt)/a = -3 edot.

A periodic crystal in frame's fixed periodic box is the other limit: every particle is
equivalent, b_i = -sum_j f_s e_ij = 0 (the 8 bond vectors cancel) and v = 0: the box
holds the crystal at its size (constrained sintering), every bond carrying the tension f_s
of a state of self-stress. frame has no box that deforms with the body, so the free block
is the test of the shrink rate.
"""

import math

import numpy as np
import pytest

import frame
from frame_dem.inertia_free import assemble, solve_velocities
from frame_dem.sintering import Bonds, SinteringLaw

SQ3 = math.sqrt(3.0)


def bcc_block(cells, d):
    """Corner and body-centre sites of a block of ``cells`` (nx, ny, nz) bcc cells with
    nearest-neighbour distance d [R]; returns (positions (n, 3), lattice constant a)."""
    a = 2.0 * d / SQ3
    corners = np.stack(np.meshgrid(*[np.arange(k + 1) for k in cells], indexing="ij"), -1).reshape(-1, 3)
    centres = np.stack(np.meshgrid(*[np.arange(k) for k in cells], indexing="ij"), -1).reshape(-1, 3) + 0.5
    return np.concatenate([corners, centres]).astype(float) * a + 3.0, a


def approach_rate(d, law):
    """f_s(d) / f_v(d) [R/t0] written out from the law's formulas (3.14, 3.20) in reduced units
    (R = gamma_s = Omega delta D_b/(k_B T) = 1): c^2 = max(2 (2 - d), c_min^2),
    f_s = pi (4 (1 - cos phi) + c sin phi), f_v = pi c^4 / 8."""
    c = np.sqrt(np.maximum(2.0 * (2.0 - np.asarray(d, float)), law.c_min**2))
    fs = math.pi * (4.0 * (1.0 - math.cos(law.phi)) + c * math.sin(law.phi))
    return fs / (math.pi * c**4 / 8.0)


def strain_rate(d, law):
    """edot = (da/dt)/a = -f_s(d) / (f_v(d) d) of the derivation [1/t0]."""
    return -float(approach_rate(d, law)) / d


def affine_fit(x, y):
    """Least-squares y_i = L x_i + t (x, y: (n, 3)); returns (L (3, 3), max |residual| / max |y - <y>|)."""
    xc, yc = x - x.mean(0), y - y.mean(0)
    L = np.linalg.lstsq(xc, yc, rcond=None)[0].T
    return L, float(np.abs(yc - xc @ L.T).max() / np.abs(yc).max())


def solve(pos, law, method="cg", box=None):
    """The velocities (3.21) of ``pos`` and the bonds (pairs, r)."""
    bonds = Bonds(len(pos))
    pairs, rij, r = bonds.update(pos, law, box)
    M, b = assemble(len(pos), pairs, rij, r, law)
    v, info = solve_velocities(M, b, pos, pairs, law, method, rtol=1e-12, rij=rij)
    return v, pairs, r, b, info


@pytest.mark.parametrize("eta", [0.1, 0.0])
def test_bcc_block_shrinks_affinely_at_the_pair_law_rate(eta):
    """A 3 x 3 x 3 cell bcc cube (91 particles, 216 bonds, from contact d = 2R) under
    frame.Simulation: the solved velocities are the affine field edot (r - r_cm) with
    edot = -f_s/(f_v d) (module doc) to 1e-6, the lattice stays perfect, each Euler step
    changes a by dt (da/dt)(a) with da/dt = -(2/sqrt 3) f_s/f_v to 1e-6, and the
    dem_sintering rows have rho/rho0 = (a0/a)^3 and rho_dot/rho = -3 (da/dt)/a."""
    from frame_dem.integrators import InertiaFree
    from frame_dem.observables import SinteringObservable

    law = SinteringLaw(eta=eta)
    pos0, a0 = bcc_block((3, 3, 3), 2.0)
    obs = SinteringObservable(every=1, shape="box")
    s = frame.System(pos0, frame.Box([30.0] * 3, [False] * 3), units="dem")
    integ = InertiaFree(dt=1e-3, law=law, rtol=1e-12, max_disp=5e-3)
    sim = frame.Simulation(s, frame.ForceField([]), integ, observables=[obs])
    a, pos = [a0], [pos0]
    for _ in range(12):
        sim.run(1)
        p = sim.engine.positions.copy()
        L, nonaffine = affine_fit(pos0, p)
        assert nonaffine < 1e-9 and np.abs(L - L[0, 0] * np.eye(3)).max() < 1e-9 * L[0, 0]
        a.append(a0 * L[0, 0])
        pos.append(p)
    a, dt = np.array(a), obs.array("dt")
    assert a[-1] < 0.995 * a[0]  # the neck grew past c_min: f_s/f_v changed along the run
    dadt = -(2.0 / SQ3) * approach_rate(SQ3 * a / 2.0, law)  # the bonds d = a sqrt(3)/2 of each sample
    np.testing.assert_allclose(np.diff(a) / dt[:-1], dadt[:-1], rtol=1e-6)
    v = sim.engine.velocities  # the solve at the last positions
    L, nonaffine = affine_fit(pos[-1], v)
    assert nonaffine < 1e-6
    np.testing.assert_allclose(L, strain_rate(SQ3 * a[-1] / 2.0, law) * np.eye(3), atol=1e-6 * abs(L[0, 0]))
    np.testing.assert_allclose(obs.array("rho_ratio"), (a0 / a) ** 3, rtol=1e-9)
    np.testing.assert_allclose(obs.array("rho_dot_over_rho"), -3.0 * dadt / a, rtol=1e-6)
    assert (obs.array("n_bonds") == 216).all() and obs.array("bonds_broken")[-1] == 0


def test_bcc_cube_at_eta0_affine_is_the_minimum_norm_solution():
    """eta = 0: the dense SVD pseudo-inverse (the thesis' minimum-norm solution) of the cube
    at a sintered neck (d = 1.9 R) is the affine field of the module doc, as frame's CG is."""
    law = SinteringLaw(eta=0.0)
    pos, _ = bcc_block((3, 3, 3), 1.9)
    target = strain_rate(1.9, law) * (pos - pos.mean(0))
    for method in ("svd", "cg"):
        v = solve(pos, law, method)[0]
        assert np.abs(v - target).max() < 1e-9 * np.abs(target).max(), method


def test_non_cubic_bcc_block_at_eta0_is_not_affine_but_every_bond_approaches_at_fs_over_fv():
    """A 2 x 3 x 4 cell block: with eta = 0.1 the affine field (unique solution); with eta = 0
    the minimum-norm one differs from it by tens of percent (the floppy traceless diagonal
    strains overlap r when the second moments differ, module doc), while every bond still
    approaches at f_s/f_v and the trace of its affine part is not 3 edot."""
    pos, _ = bcc_block((2, 3, 4), 2.0)
    for eta in (0.1, 0.0):
        law = SinteringLaw(eta=eta)
        v, pairs, r, _, _ = solve(pos, law, "svd")
        target = strain_rate(2.0, law) * (pos - pos.mean(0))
        err = np.abs(v - target).max() / np.abs(target).max()
        e = (pos[pairs[:, 0]] - pos[pairs[:, 1]]) / r[:, None]
        approach = (e * (v[pairs[:, 0]] - v[pairs[:, 1]])).sum(1)
        np.testing.assert_allclose(approach, -approach_rate(r, law), rtol=1e-9)
        if eta > 0:
            assert err < 1e-9
        else:
            assert err > 0.1
            L = affine_fit(pos, v)[0]
            assert abs(np.trace(L) / (3.0 * strain_rate(2.0, law)) - 1.0) > 0.01


def test_periodic_bcc_crystal_is_held_at_rest_by_the_fixed_box():
    """A 3 x 3 x 3 cell periodic crystal (54 particles, 8 bonds each): b = 0 to round-off and
    v = 0 (module doc), every bond at the tension f_s."""
    law = SinteringLaw(eta=0.1)
    pos, a = bcc_block((3, 3, 3), 2.0)
    inside = np.all(pos < 3.0 + 3 * a - 1e-9, 1)
    box = frame.Box([3 * a] * 3, [True] * 3)
    v, pairs, r, b, _ = solve(pos[inside], law, "cg", box)
    assert len(pos[inside]) == 54 and len(pairs) == 4 * 54
    assert np.abs(b).max() < 1e-12 * law.coefficients(r)[0].max()
    assert np.abs(v).max() == 0.0
