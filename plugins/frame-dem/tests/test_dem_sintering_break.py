"""The force rule of bond breaking (frame_dem.sintering, next to the gap rule): a bond breaks
when its tension T = f_s + f_v (e . v_ij) (3.14, 3.20) exceeds sigma_c pi c^2.

References: a clamped ring of three bonds (periodic along x), whose common tension follows
from the force balance by hand, T = sum_k (f_s/f_v)_k / sum_k (1/f_v)_k; a pair with a
prescribed opening rate u, T = f_s + f_v u; the law's formulas written out."""

import math

import numpy as np
import pytest

import frame
from frame import ValidationError
from frame_dem.inertia_free import InertiaFreeDynamics
from frame_dem.sintering import Bonds, SinteringLaw


def hand_law(d, law):
    """(f_s, f_v, c) of bonds at centre distance d from the formulas (3.14, 3.20), reduced units."""
    c = np.sqrt(np.maximum(2.0 * (2.0 - np.asarray(d, float)), law.c_min**2))
    fs = math.pi * (4.0 * (1.0 - math.cos(law.phi)) + c * math.sin(law.phi))
    return fs, math.pi * c**4 / 8.0, c


def ring(lengths):
    """Three particles on x, bonded in a ring through the periodic x axis: bond lengths
    ``lengths`` (0-1, 1-2, 2-0 through the image); returns (positions, box)."""
    d1, d2, d3 = lengths
    pos = np.array([[1.0, 5.0, 5.0], [1.0 + d1, 5.0, 5.0], [1.0 + d1 + d2, 5.0, 5.0]])
    return pos, frame.Box([d1 + d2 + d3, 10.0, 10.0], [True, False, False])


def ring_tension(lengths, law):
    """The clamped ring's common tension: every particle balances its two bonds (T equal),
    the opening rates u_k = (T - f_s,k)/f_v,k sum to zero (the box holds the ring's length)."""
    fs, fv, _ = hand_law(np.array(lengths), law)
    return float(np.sum(fs / fv) / np.sum(1.0 / fv))


@pytest.mark.parametrize("side", [-1, 1])
def test_clamped_ring_breaks_its_weakest_bond_exactly_past_its_strength(side):
    """Bonds 1.96, 1.96, 1.98 R (c^2 = 0.08, 0.08, 0.04): one tension T, the weakest neck is
    the 2-0 bond. sigma_c = T / (pi c_3^2) (1 + side 1e-9): just below T the 2-0 bond breaks, the
    solve is repeated, the open chain carries no tension and the other two survive; just
    above, nothing breaks and the solved tension is the hand T."""
    law0 = SinteringLaw(eta=0.1)
    lengths = (1.96, 1.96, 1.98)
    T = ring_tension(lengths, law0)
    c3 = hand_law(1.98, law0)[2]
    law = SinteringLaw(eta=0.1, break_rule="force", sigma_c=T / (math.pi * c3**2) * (1.0 - side * 1e-9))
    pos, box = ring(lengths)
    bonds = Bonds(3)
    dyn = InertiaFreeDynamics(law, rtol=1e-12, box=box)
    v, pairs, rij, r, info = dyn.velocities(pos, bonds)
    if side > 0:  # the strength just below T
        assert info.extra["force_broken"] == 1 and bonds.broken == 1
        assert [tuple(p) for p in pairs] == [(0, 1), (1, 2)]
        assert np.abs(law.tension(rij, v[pairs[:, 0]] - v[pairs[:, 1]])).max() < 1e-9 * T
        np.testing.assert_array_equal(bonds.barred, [2])  # key 0 * 3 + 2
    else:
        assert info.extra["force_broken"] == 0 and len(pairs) == 3
        np.testing.assert_allclose(law.tension(rij, v[pairs[:, 0]] - v[pairs[:, 1]]), T, rtol=1e-9)


def test_prescribed_opening_breaks_at_the_hand_threshold():
    """A pair at 1.95 R opening at u: T = f_s + f_v u; with sigma_c = 50 it breaks for
    u = u* (1 + 1e-9) and not for u* (1 - 1e-9), u* = (sigma_c pi c^2 - f_s) / f_v."""
    law = SinteringLaw(break_rule="force", sigma_c=50.0)
    fs, fv, c = hand_law(1.95, law)
    u_star = (50.0 * math.pi * c**2 - fs) / fv
    assert u_star > 0
    pos = np.array([[0.0, 0.0, 0.0], [1.95, 0.0, 0.0]])
    for factor, broken in ((1.0 - 1e-9, 0), (1.0 + 1e-9, 1)):
        bonds = Bonds(2)
        _, rij, _ = bonds.update(pos, law)
        h = 0.5 * factor * u_star  # e_01 = -x: the pair opens at 2h
        v = np.array([[-h, 3.0 * u_star, 0.0], [h, 3.0 * u_star, 0.0]])  # plus a common sideways motion
        assert bonds.break_overloaded(rij, v, law) == broken


def test_default_strength_is_the_stress_of_the_smallest_neck_at_rest():
    """sigma_c (None) = [4 (1 - cos phi) + c_min sin phi] / c_min^2, and a clamped ring of
    equal bonds (v = 0, T = f_s) breaks at no neck c >= c_min under it; at 90 % of it the
    young necks (f_s/(pi c^2) falls with c) break and the grown ones do not."""
    law = SinteringLaw(break_rule="force")
    hand = (4.0 * (1.0 - math.cos(law.phi)) + law.c_min * math.sin(law.phi)) / law.c_min**2
    assert law.strength_stress() == pytest.approx(hand, rel=1e-12)
    assert law.strength_stress() == pytest.approx(1219.4, abs=0.1)
    weak = SinteringLaw(break_rule="force", sigma_c=0.9 * hand)
    for d in (1.999, 1.99, 1.9):  # c = c_min at 1.999 (overlap below c_min^2 / 2), 0.14, 0.45
        for lw, breaks in ((law, False), (weak, d == 1.999)):
            if lw is law and d == 1.999:
                continue  # T = f_s = the strength to round-off: the border itself
            bonds = Bonds(3)
            pos, box = ring((d, d, d))
            v, pairs = InertiaFreeDynamics(lw, box=box).velocities(pos, bonds)[:2]
            assert np.abs(v).max() == 0.0  # the fixed box holds the symmetric ring at rest
            assert (len(pairs) == 0) == breaks, (d, lw.sigma_c)


def test_broken_pair_in_contact_bonds_again_only_after_parting():
    """A pair broken by the force rule at r < r_bond is barred while in contact, freed once
    apart (r > r_bond) and bonds on the next contact."""
    law = SinteringLaw(break_rule="force", sigma_c=0.0)
    near, far = np.array([[0.0, 0, 0], [1.99, 0, 0]]), np.array([[0.0, 0, 0], [2.05, 0, 0]])
    bonds = Bonds(2)
    _, rij, _ = bonds.update(near, law)
    assert bonds.break_overloaded(rij, np.zeros((2, 3)), law) == 1  # T = f_s > 0 = strength
    assert len(bonds.update(near, law)[0]) == 0 and list(bonds.barred) == [1]
    assert len(bonds.update(far, law)[0]) == 0 and len(bonds.barred) == 0
    assert len(bonds.update(near, law)[0]) == 1 and bonds.formed == 2


def test_gap_rule_stays_the_default_and_bad_input_is_refused():
    from frame_dem.mass_scaling import mass_scaled_model

    law = SinteringLaw()
    assert law.break_rule == "gap" and "break_rule" not in law.describe()
    pos = np.array([[0.0, 0, 0], [1.99, 0, 0]])
    bonds = Bonds(2)
    InertiaFreeDynamics(law).velocities(pos, bonds)
    assert len(bonds.keys) == 1  # at rest the gap rule keeps the pair
    for kw in ({"break_rule": "stress"}, {"sigma_c": -1.0}, {"sigma_c": math.nan}, {"sigma_c": "1"}):
        with pytest.raises(ValidationError, match="sintering law: (break_rule|sigma_c)"):
            SinteringLaw(**kw)
    with pytest.raises(ValidationError, match="break_rule='gap' only"):
        mass_scaled_model(pos, SinteringLaw(break_rule="force"), 1e-9, 1e-9)
    with pytest.raises(ValidationError):
        frame.scene("dem.sintering_crack", break_rule="tension")


def test_force_rule_run_resumes_from_a_checkpoint_bit_for_bit(tmp_path):
    """The clamped ring under frame.Simulation: its 2-0 bond breaks at the first solve and the
    pair stays barred (still in contact) while the open chain sinters; a run checkpointed after
    4 steps and resumed in a new Simulation equals 8 uninterrupted steps bit for bit (the barred
    pair restored: without it the pair would bond again at once)."""
    from frame_dem.integrators import InertiaFree

    law0 = SinteringLaw(eta=0.1)
    lengths = (1.96, 1.96, 1.98)
    c3 = hand_law(1.98, law0)[2]
    law = SinteringLaw(eta=0.1, break_rule="force", sigma_c=0.99 * ring_tension(lengths, law0) / (math.pi * c3**2))
    pos, box = ring(lengths)

    def simulation():
        s = frame.System(pos, box, units="dem")
        return frame.Simulation(s, frame.ForceField([]), InertiaFree(dt=1e-3, law=law, max_disp=1e-3))

    a = simulation()
    a.run(8)
    b = simulation()
    b.run(4)
    impl = b.engine.providers("inertia_free")[0]
    assert impl.bonds.broken == 1 and list(impl.bonds.barred) == [2]
    path = b.save_checkpoint(str(tmp_path / "ring.h5"))
    c = simulation()
    c.load_checkpoint(path)
    c.run(4)
    np.testing.assert_array_equal(c.engine.positions, a.engine.positions)
    ia, ic = (s.engine.providers("inertia_free")[0] for s in (a, c))
    np.testing.assert_array_equal(ic.bonds.keys, ia.bonds.keys)
    np.testing.assert_array_equal(ic.bonds.barred, ia.bonds.barred)
    assert ic.bonds.broken == ia.bonds.broken == 1 and c.engine.time == a.engine.time
