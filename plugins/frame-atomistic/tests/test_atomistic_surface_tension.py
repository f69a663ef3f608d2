"""Surface tension of the propane slab by two routes (observables.PressureTensor with
the analytic pair virial, observables.TestArea): fast checks of the estimators on a
tiny system (Reference platform, double precision) and of the bad inputs."""

import numpy as np
import pytest

import frame
from frame_atomistic.builders import pack_propane, to_system
from frame_atomistic.forcefield import propane_forcefield
from frame_atomistic.observables import KJMOL_NM2_TO_MN_M, PropaneVirial, TestArea, area_perturbed_positions, blocking


@pytest.fixture(scope="module")
def tiny():
    """40 molecules in a 2.2 × 2.2 nm slab, thermalised 200 steps (bonds and angles off
    their minima), on the Reference platform."""
    box = np.array([2.2, 2.2, 5.0])
    x = pack_propane([0, 0, 1.5], [2.2, 2.2, 3.3], box, n_molecules=40, seed=3)
    s = to_system(propane=x, box=box, temperature=150.0, seed=3)
    ff = propane_forcefield()
    sim = frame.Simulation(
        s,
        ff,
        frame.Langevin(dt=0.002, kT=frame.units.BOLTZMANN_KJ_PER_MOL_K * 150, gamma=5.0, seed=3),
        backend=frame.OpenMMBackend(platform="Reference"),
        progress=False,
    )
    from frame_atomistic.dynamics import minimize

    minimize(sim)
    sim.run(200)
    return sim


def test_pair_virial_equals_finite_strain_virial(tiny):
    eng = tiny.engine
    st = eng.fetch({"positions"})
    w_fd = eng.virial_fd(h=1e-6)
    w, _ = PropaneVirial(tiny.system).compute(st.positions, tiny.system.box.lengths)
    for a in range(3):
        assert w[a, a] == pytest.approx(w_fd[a, a], rel=1e-6, abs=1e-6 * np.abs(np.diag(w_fd)).max())
    # the surface-tension combination, the quantity used
    an = lambda m: m[2, 2] - 0.5 * (m[0, 0] + m[1, 1])  # noqa: E731
    assert an(w) == pytest.approx(an(w_fd), rel=1e-6, abs=1e-6 * np.abs(np.diag(w_fd)).max())


def _energy_of(system, x, box):
    s = system.copy()
    s.box = frame.Box(np.asarray(box, float), [True, True, True])
    s.positions, s.images = s.box.wrap(x)
    eng = frame.OpenMMBackend(platform="Reference").compile(s, propane_forcefield(), frame.VelocityVerlet(dt=0.001))
    return eng.context.getState(getEnergy=True).getPotentialEnergy()._value


def test_test_area_delta_u_equals_energy_difference(tiny):
    ta = TestArea(every=1, strain=1e-3, kT=1.247)
    ta.setup(tiny)
    st = tiny.engine.fetch({"positions"})
    dp, dm = ta.delta_u(st.positions)
    s = tiny.system
    v = PropaneVirial(s)
    x = v.whole(np.asarray(st.positions), s.box.lengths)
    u0 = _energy_of(s, x, s.box.lengths)
    for eps, du in ((1e-3, dp), (-1e-3, dm)):
        xp, bp = area_perturbed_positions(x, v.mol, v.masses, s.box.lengths, eps)
        ref = _energy_of(s, xp, bp) - u0
        assert du == pytest.approx(ref, rel=1e-6, abs=1e-9)
    # bonds and angles unchanged: rigid translation of molecules
    assert np.allclose(
        np.linalg.norm(xp[1::3] - xp[0::3], axis=1), np.linalg.norm(x[1::3] - x[0::3], axis=1), rtol=1e-12
    )


def test_test_area_derivative_equals_molecular_virial(tiny):
    """(ΔU+ − ΔU−)/(2ΔA) → dU/dA = [W_zz − (W_xx+W_yy)/2]_molecular / (2 L_x L_y)."""
    ta = TestArea(every=1, strain=1e-6, kT=1.247)
    ta.setup(tiny)
    st = tiny.engine.fetch({"positions"})
    dp, dm = ta.delta_u(st.positions)
    L = tiny.system.box.lengths
    dA = 1e-6 * 2 * L[0] * L[1]
    dudA = (dp - dm) / (2 * dA)
    _, wm = PropaneVirial(tiny.system).compute(st.positions, L)
    ref = (wm[2, 2] - 0.5 * (wm[0, 0] + wm[1, 1])) / (2 * L[0] * L[1])
    assert dudA == pytest.approx(ref, rel=1e-5)


def test_test_area_overlap_refused(tiny):
    with pytest.raises(frame.ValidationError, match="overlap"):
        TestArea(strain=0.3, kT=1.247)
    ta = TestArea(strain=0.05, kT=1.247, overlap_kT=5.0)
    ta.setup(tiny)
    with pytest.raises(frame.ValidationError, match="overlap"):
        ta.delta_u(tiny.engine.fetch({"positions"}).positions)


def test_blocking_plateau_and_too_short():
    rng = np.random.default_rng(0)
    x = np.repeat(rng.normal(size=512), 8)  # correlated over 8 samples
    b = blocking(x)
    assert b["plateau"] and b["block_length"][0] == 1
    assert b["error"] == pytest.approx(np.sqrt(1 / 512), rel=0.3)
    assert b["errors"][0] < 0.5 * b["error"]  # the naive error underestimates
    short = blocking(x[:10])
    assert short["too_short"] and np.isnan(short["error"])


def test_slab_too_short_for_a_block_is_refused():
    with pytest.raises(frame.ValidationError, match="too short"):
        frame.scene("atomistic.propane.slab", n_steps=100, virial_every=10)


def test_test_area_estimator_units_and_signs():
    """Constant ΔU± = ±γ ΔA gives back γ for both signs, in mN/m."""
    ta = TestArea(every=1, strain=1e-3, kT=1.247)
    ta.area2 = 2 * 3.2**2
    gamma = 8.0  # kJ/(mol nm²)
    dA = 1e-3 * ta.area2
    ta.series = {"dU_plus": [gamma * dA] * 20, "dU_minus": [-gamma * dA] * 20}
    ta.steps = list(range(0, 400, 20))
    ta.dt = 0.002
    g = ta.gammas()
    for k in ("plus", "minus", "mean"):
        assert g[k][0] == pytest.approx(gamma * KJMOL_NM2_TO_MN_M, rel=1e-12)
    r = ta.results()
    assert r["surface_tension_test_area"].unit == "mN/m"
    assert r["surface_tension_test_area"].error == pytest.approx(0.0, abs=1e-9)
    ta.series = {k: v[:5] for k, v in ta.series.items()}
    ta.steps = ta.steps[:5]
    r = ta.results()
    assert r["surface_tension_test_area"].error is None and "too short" in r["surface_tension_test_area"].doc
