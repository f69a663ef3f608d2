"""Integration on walls and bath: thermostat mask, fixed gold, bath temperature,
minimisation of overlapping starts, too-large time steps, precision drift, and
the cosine-shear integrator."""

import numpy as np
import pytest

import frame
import frame_atomistic as fa
from frame_atomistic.builders import propane_molecule
from frame_atomistic.dynamics import CosineShear, bond_stability_limit_ps

KT150 = frame.units.BOLTZMANN_KJ_PER_MOL_K * 150.0
REF = frame.OpenMMBackend("Reference")
CPU = frame.OpenMMBackend("CPU", threads=2)


def gold_and_far_propane():
    """A 4-layer Au(100) slab (back 2 layers fixed) and a propane droplet beyond every cut-off of it."""
    slab = fa.gold_slab(size=(7, 7), layers=4)
    g = slab.positions / 10.0
    g[:, 2] -= g[:, 2].min() - 0.3
    L = np.array(np.diag(slab.cell.array)[:2] / 10.0).tolist() + [5.0]
    L = np.array(L)
    x = fa.pack_propane([0, 0, 2.3], [L[0], L[1], 3.3], L, n_molecules=30, seed=3)
    tags = slab.get_tags()
    s = fa.to_system(
        gold=g, propane=x, box=L, gold_fixed=tags >= 3, gold_layer=tags.max() - tags, temperature=150.0, seed=2
    )
    return s


def run(system, integ, n, backend=CPU):
    sim = frame.Simulation(system, fa.propane_gold_forcefield(), integ, backend=backend)
    sim.run(n)
    return sim.to_system()


def test_thermostat_mask_propane_untouched_fixed_gold_still():
    s = gold_and_far_propane()
    a = run(s, frame.Langevin(dt=0.002, kT=KT150, gamma=5.0, group="au_thermostat", fixed="au_fixed", seed=7), 300)
    b = run(s, frame.VelocityVerlet(dt=0.002, fixed="au_fixed"), 300)
    p, fx, th = s.group("propane"), s.group("au_fixed"), s.group("au_thermostat")
    # propane feels no thermostat: identical trajectory with and without the gold bath
    assert np.allclose(a.unwrapped_positions()[p], b.unwrapped_positions()[p], atol=1e-6, rtol=0)
    assert np.allclose(a.velocities[p], b.velocities[p], atol=1e-5, rtol=0)
    # the bath acted on the inner gold
    assert np.abs(a.velocities[th] - b.velocities[th]).max() > 1e-2
    # fixed gold did not move
    for r in (a, b):
        assert np.array_equal(r.unwrapped_positions()[fx], s.unwrapped_positions()[fx])
        assert np.all(r.velocities[fx] == 0)


def test_inner_gold_reaches_bath_temperature():
    slab = fa.gold_slab(size=(7, 7), layers=4)
    g = slab.positions / 10.0
    g[:, 2] += 1.0
    L = np.array(list(np.diag(slab.cell.array)[:2] / 10.0) + [3.0])
    tags = slab.get_tags()
    s = fa.to_system(gold=g, box=L, gold_fixed=tags >= 3)  # starts at 0 K
    th = s.group("au_thermostat")
    integ = frame.Langevin(dt=0.004, kT=KT150, gamma=10.0, group="au_thermostat", fixed="au_fixed", seed=3)
    sim = frame.Simulation(s, frame.ForceField([fa.eam_term(group="au")]), integ, backend=CPU)
    sim.run(400)
    T = []
    for _ in range(30):
        sim.run(20)
        v = sim.engine.fetch({"velocities"}).velocities[th]
        T.append((s.masses[th][:, None] * v**2).sum() / (3 * len(th) * frame.units.BOLTZMANN_KJ_PER_MOL_K))
    assert abs(np.mean(T) - 150.0) < 15.0, np.mean(T)


def test_overlapping_start_is_minimised_then_runs():
    m = propane_molecule()
    x = np.vstack([m + 1.5, m + 1.5 + np.array([0.05, 0.02, 0.0])])  # two molecules almost on top of each other
    s = fa.to_system(propane=x, box=np.array([3.0, 3.0, 3.0]))
    sim = frame.Simulation(s, fa.propane_forcefield(), frame.VelocityVerlet(dt=0.002), backend=CPU)
    out = fa.minimize(sim)
    assert out["energy_before"] > 1e6 and out["energy_after"] < 1.0
    sim.run(200)
    assert np.isfinite(sim.to_system().positions).all()


def test_minimize_holds_fixed_gold():
    s = gold_and_far_propane()
    sim = frame.Simulation(
        s, fa.propane_gold_forcefield(), frame.VelocityVerlet(dt=0.002, fixed="au_fixed"), backend=CPU
    )
    fa.minimize(sim, max_iterations=50)
    r = sim.to_system()
    fx = s.group("au_fixed")
    assert np.allclose(r.unwrapped_positions()[fx], s.unwrapped_positions()[fx], atol=1e-6)
    sim.run(20)  # masses restored: dynamics still works
    assert np.isfinite(sim.to_system().velocities).all()


def test_too_large_time_step_refused_and_detected():
    with pytest.raises(frame.ValidationError, match="too large"):
        fa.check_time_step(0.012)
    with pytest.raises(frame.ValidationError, match="fs is too large"):
        frame.scene("atomistic.propane.slab", dt=12.0)
    fa.check_time_step(0.004)
    # beyond the stability limit the run stops loudly (blow-up or drift limit), naming step and quantity
    L = np.array([2.6, 2.6, 2.6])
    x = fa.pack_propane([0, 0, 0], L, L, density=600.0, seed=4)
    s = fa.to_system(propane=x, box=L, temperature=150.0)
    dt = 1.2 * bond_stability_limit_ps()
    sim = frame.Simulation(
        s,
        fa.propane_forcefield(),
        frame.VelocityVerlet(dt=dt),
        backend=CPU,
        observables=[frame.Thermo(every=10)],
        energy_drift_limit=10.0,
    )
    with pytest.raises(frame.SimulationError) as exc:
        sim.run(2000)
    assert exc.value.step is not None and exc.value.quantity


def test_precision_drift_reference_double_vs_cpu_mixed():
    """Measured NVE drift per site, Reference (double) vs CPU (mixed); single precision needs
    CUDA/OpenCL, absent here (skipped unless present)."""
    L = np.array([2.2, 2.2, 2.2])
    x = fa.pack_propane([0, 0, 0], L, L, density=600.0, seed=6)
    s0 = fa.to_system(propane=x, box=L, temperature=150.0)
    prep = frame.Simulation(
        s0, fa.propane_forcefield(), frame.Langevin(dt=0.002, kT=KT150, gamma=5.0, seed=2), backend=CPU
    )
    fa.minimize(prep)
    prep.run(500)
    s = prep.to_system()
    drift = {}
    plats = [("Reference", "double"), ("CPU", "mixed")]
    plats += [
        (p, pr)
        for p in ("CUDA", "OpenCL")
        if p in frame.backends.openmm_backend.available_platforms()
        for pr in ("single", "mixed", "double")
    ]
    for plat, prec in plats:
        th = frame.Thermo(every=10)
        sim = frame.Simulation(
            s,
            fa.propane_forcefield(),
            frame.VelocityVerlet(dt=0.002),
            backend=frame.OpenMMBackend(plat, precision=prec),
            observables=[th],
        )
        sim.run(600)
        drift[(plat, prec)] = sim.results()["energy_drift"]
    for k, d in drift.items():
        assert abs(d.value) < 5e-4, (k, d)
    print({f"{p}/{q}": f"{d.value:.2e}±{d.error:.1e}" for (p, q), d in drift.items()})


def test_cosine_shear_builds_the_cosine_profile():
    L = np.array([2.2, 2.2, 4.4])
    x = fa.pack_propane([0, 0, 0], L, L, density=600.0, seed=8, min_distance=0.27)
    s = fa.to_system(propane=x, box=L, temperature=150.0)
    prep = frame.Simulation(
        s, fa.propane_forcefield(), frame.Langevin(dt=0.002, kT=KT150, gamma=5.0, seed=2), backend=CPU
    )
    fa.minimize(prep)
    prep.run(200)
    s = prep.to_system()
    integ = CosineShear(dt=0.002, kT=KT150, gamma=2.0, amplitude=0.2, group="propane", seed=4)
    sim = frame.Simulation(s, fa.propane_forcefield(), integ, backend=CPU)
    sim.run(1500)
    st = sim.engine.fetch({"positions", "velocities"})
    k = 2 * np.pi / L[2]
    c, sn = np.cos(k * st.positions[:, 2]), np.sin(k * st.positions[:, 2])
    V = 2 * np.mean(st.velocities[:, 0] * c)
    Vs = 2 * np.mean(st.velocities[:, 0] * sn)
    assert V > 0.05 and abs(Vs) < 0.5 * V  # flow along +x where cos > 0, no sine component
    # y, z thermostatted at 150 K
    T_yz = (s.masses[:, None] * st.velocities[:, 1:] ** 2).sum() / (2 * s.n * frame.units.BOLTZMANN_KJ_PER_MOL_K)
    assert 110 < T_yz < 190
