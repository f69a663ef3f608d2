"""Velocity Verlet and Langevin: conservation laws, drift bounds and their
growth with dt, thermostat on a group only, fixed groups, thread and
backend independence."""

import numpy as np
import pytest

import frame


@pytest.fixture(scope="module")
def liquid256():
    """256-particle LJ liquid equilibrated at kT = 0.72 (melted at 1.5 first)."""
    sc = frame.scene("lj.fluid", n_cells=4)
    s = sc.make_system()
    ff = frame.ForceField([frame.lj_term()])
    sim = frame.Simulation(s, ff, frame.Langevin(dt=0.005, kT=1.5, gamma=1.0, seed=2))
    sim.run(600)
    sim = frame.Simulation(sim.to_system(), ff, frame.Langevin(dt=0.005, kT=0.72, gamma=1.0, seed=3))
    sim.run(600)
    return sim.to_system(), ff


def _nve(system, ff, dt, t_total, every_t=0.05, backend="numba"):
    th = frame.Thermo(every=max(1, int(round(every_t / dt))))
    mo = frame.Momentum(every=max(1, int(round(every_t / dt))))
    frame.Simulation(system, ff, frame.VelocityVerlet(dt=dt), observables=[th, mo], backend=backend).run(
        int(round(t_total / dt))
    )
    return th, mo


def test_nve_drift_bound_and_dt_scaling(liquid256):
    """Stated bound: at dt = 0.005 tau the total energy per particle drifts by less than
    1e-4 eps/tau and deviates by less than 1e-3 eps; the fluctuation grows ~dt^2."""
    s, ff = liquid256
    th5, mo = _nve(s, ff, 0.005, 10.0)
    th10, _ = _nve(s, ff, 0.01, 10.0)
    r5, r10 = th5.results(), th10.results()
    e5 = th5.array("total_energy") / s.n
    assert abs(r5["energy_drift"].value) < 1e-4
    assert np.abs(e5 - e5[0]).max() < 1e-3
    ratio = r10["energy_fluctuation"].value / r5["energy_fluctuation"].value
    assert 2.5 < ratio < 8.0, ratio  # O(dt^2) shadow-energy fluctuation: 4 expected
    assert mo.results()["max_momentum_change"].value < 1e-11 * s.n


def test_too_large_time_step_fails_loudly(liquid256):
    s, ff = liquid256
    sim = frame.Simulation(
        s, ff, frame.VelocityVerlet(dt=0.05), energy_drift_limit=0.5, observables=[frame.Thermo(every=5)]
    )
    with pytest.raises(frame.SimulationError) as exc:
        sim.run(2000)
    assert exc.value.step is not None and exc.value.step <= 2000
    assert exc.value.quantity in ("total energy", "positions", "velocities")
    assert f"step {exc.value.step}" in str(exc.value)


def test_thread_count_independence(liquid256):
    s, ff = liquid256
    out = []
    for threads in (1, 2):
        sim = frame.Simulation(
            s,
            ff,
            frame.Langevin(dt=0.005, kT=0.72, gamma=0.5, group="all", seed=9),
            backend=frame.NumbaBackend(threads=threads),
        )
        sim.run(300)
        out.append(sim.to_system())
    np.testing.assert_array_equal(out[0].positions, out[1].positions)
    np.testing.assert_array_equal(out[0].velocities, out[1].velocities)


def test_numba_and_reference_langevin_trajectories_agree(small_liquid, lj_ff):
    """Same keyed noise stream: the two backends follow one trajectory (short run, round-off only)."""
    g = {"hot": np.arange(0, 108, 2)}
    s = small_liquid.copy()
    s.groups = g
    res = []
    for b in ("numba", "reference"):
        sim = frame.Simulation(s, lj_ff, frame.Langevin(dt=0.004, kT=1.0, gamma=2.0, group="hot", seed=4), backend=b)
        sim.run(50)
        res.append(sim.to_system())
    np.testing.assert_allclose(res[0].unwrapped_positions(), res[1].unwrapped_positions(), atol=1e-9)


@pytest.mark.parametrize("backend", ["numba", "openmm"])
def test_langevin_group_only_and_fixed_group(backend):
    """Two non-interacting halves (LJ only within each half): the thermostatted half
    reaches kT, the other half conserves its energy exactly as NVE would, and a
    fixed group never moves."""
    pos, L = frame.fcc_lattice(4, 0.7)
    n = len(pos)
    rng = np.random.default_rng(0)
    v = rng.normal(scale=np.sqrt(0.3), size=(n, 3))
    half = np.zeros(n, int)
    half[n // 2 :] = 1
    s = frame.System(
        pos,
        frame.Box(L),
        velocities=v,
        types=half,
        type_names=["hot", "nve"],
        groups={
            "hot": np.flatnonzero(half == 0),
            "nve": np.flatnonzero(half == 1),
            "fixed": np.flatnonzero(half == 1)[:8],
        },
    )
    ff = frame.ForceField(
        [
            frame.Term(
                "lj_cut_shift",
                params={"r_cut": 2.0},
                pairs={
                    ("hot", "hot"): {"epsilon": 1.0, "sigma": 1.0},
                    ("nve", "nve"): {"epsilon": 1.0, "sigma": 1.0},
                    ("hot", "nve"): {"epsilon": 0.0, "sigma": 1.0},
                },
            )
        ]
    )
    kT = 1.2
    eng = (frame.OpenMMBackend(platform="CPU") if backend == "openmm" else frame.NumbaBackend()).compile(
        s, ff, frame.Langevin(dt=0.004, kT=kT, gamma=5.0, group="hot", seed=11, fixed="fixed")
    )
    x_fixed = eng.fetch({"positions"}).positions[s.groups["fixed"]].copy()
    nve = s.groups["nve"]

    # energy of the nve half: total LJ energy minus the hot half's, via a separate engine
    ff_half = frame.ForceField(
        [
            frame.Term(
                "lj_cut_shift",
                params={"r_cut": 2.0},
                pairs={
                    ("hot", "hot"): {"epsilon": 0.0, "sigma": 1.0},
                    ("nve", "nve"): {"epsilon": 1.0, "sigma": 1.0},
                    ("hot", "nve"): {"epsilon": 0.0, "sigma": 1.0},
                },
            )
        ]
    )

    def e_nve(eng):
        st = eng.fetch({"positions", "velocities"})
        s2 = s.copy()
        s2.positions = np.array(st.positions)
        u = frame.NumbaBackend().compile(s2, ff_half, frame.VelocityVerlet(dt=1)).evaluate().potential_energy
        return u + 0.5 * (st.velocities[nve] ** 2).sum()

    e0 = e_nve(eng)
    temps = []
    for _k in range(24):
        eng.advance(80)
        st = eng.fetch({"velocities", "positions"})
        temps.append((st.velocities[s.groups["hot"]] ** 2).mean())
        np.testing.assert_array_equal(st.positions[s.groups["fixed"]], x_fixed)
        assert np.all(st.velocities[s.groups["fixed"]] == 0)
    assert np.mean(temps[4:]) == pytest.approx(kT, rel=0.06), np.mean(temps[4:])
    drift_tol = 2e-3 if backend == "numba" else 2e-2  # OpenMM CPU: mixed precision
    assert abs(e_nve(eng) - e0) / len(nve) < drift_tol


def test_invalid_integrator_input(small_liquid, lj_ff):
    for bad in (0.0, -0.01, float("nan")):
        with pytest.raises(frame.ValidationError, match="time step"):
            frame.Simulation(small_liquid, lj_ff, frame.VelocityVerlet(dt=bad))
    with pytest.raises(frame.ValidationError, match="unknown group"):
        frame.Simulation(small_liquid, lj_ff, frame.Langevin(dt=0.005, group="hto"))
