"""Observables (block averaging, g(r), triggers, the fetch-once run loop) and the CLI."""

import json

import numpy as np
import pytest

import frame
from frame.cli import main


def test_block_average_error_matches_ar1_theory():
    """AR(1) x_t = a x_{t-1} + e_t: the standard error of the mean is
    sigma_x sqrt((1+a)/(1-a) / n). Check the estimate over many series."""
    a, n = 0.9, 2**14
    rng = np.random.default_rng(0)
    ratios, cover = [], 0
    for _k in range(40):
        e = rng.normal(size=n)
        x = np.empty(n)
        x[0] = e[0] / np.sqrt(1 - a * a)
        for t in range(1, n):
            x[t] = a * x[t - 1] + e[t]
        m, err = frame.block_average(x)
        true = np.sqrt(1 / (1 - a * a) * (1 + a) / (1 - a) / n)
        ratios.append(err / true)
        cover += abs(m) < 2 * true
    assert 0.8 < np.mean(ratios) < 1.25
    assert cover >= 34  # ~95 % within 2 sigma


def test_rdf_of_ideal_gas_is_one():
    rng = np.random.default_rng(1)
    L = 10.0
    s = frame.System(rng.random((2000, 3)) * L, frame.Box([L, L, L]))
    rdf = frame.RDF(every=1, r_max=4.0, bins=20)

    class Sim:
        system = s

    rdf.setup(Sim)
    st = frame.State(step=0, time=0.0, box=s.box, masses=s.masses, types=s.types, positions=s.positions)
    rdf.record(st)
    r, g = rdf.g()
    assert np.all(np.abs(g[5:] - 1) < 0.08)


def test_triggers():
    t = frame.Periodic(10, start=5)
    assert [s for s in range(40) if t.due(s)] == [5, 15, 25, 35]
    assert t.next(5) == 15 and t.next(0) == 5
    with pytest.raises(frame.ValidationError):
        frame.Periodic(0)


def test_run_loop_fetches_union_once_per_step(small_liquid, lj_ff):
    calls = []

    class Spy(frame.Observable):
        name = "spy"
        requires = frozenset({"forces"})

        def sample(self, st):
            calls.append((st.step, st.forces is not None, st.potential_energy is not None))
            return {}

    sim = frame.Simulation(
        small_liquid, lj_ff, frame.VelocityVerlet(dt=0.005), observables=[Spy(every=7), frame.Thermo(every=14)]
    )
    fetches = []
    orig = sim.engine.fetch
    sim.engine.fetch = lambda req: (fetches.append((sim.engine.step, frozenset(req))), orig(req))[1]
    sim.run(28)
    assert [f[0] for f in fetches] == [0, 7, 14, 21, 28]  # one fetch per sampled step
    assert fetches[2][1] == {"forces", "velocities", "energy"}
    assert fetches[1][1] == {"forces"}
    assert [c[0] for c in calls] == [0, 7, 14, 21, 28]
    # energy at step 14 is the energy of the positions at step 14 (computed by the force call)
    th = sim.observables[1]
    st = sim.engine.evaluate()
    assert th.array("potential_energy")[-1] == pytest.approx(st.potential_energy, rel=1e-12)


def test_cli_list_run_and_errors(tmp_path, capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for word in ("backends:", "numba", "openmm", "reference", "lj_cut_shift", "langevin", "thermo", "lj.fluid"):
        assert word in out
    assert (
        main(
            [
                "run",
                "lj.fluid",
                "--set",
                "n_cells=3",
                "--set",
                "n_equil=50",
                "--set",
                "n_steps=100",
                "--out",
                str(tmp_path / "r"),
                "--quiet",
            ]
        )
        == 0
    )
    doc = json.loads(capsys.readouterr().out)
    assert doc["results"]["temperature"]["unit"] == "epsilon/k_B"
    assert (tmp_path / "r" / "summary.json").exists() and (tmp_path / "r" / "trajectory.h5").exists()
    assert main(["run", "lj.fluidd"]) == 2
    assert "did you mean: lj.fluid" in capsys.readouterr().err
    assert main(["run", "lj.fluid", "--set", "dt=abc"]) == 2


def test_cli_tradeoff_dt(tmp_path, capsys):
    out = tmp_path / "to"
    assert (
        main(
            [
                "tradeoff",
                "lj.fluid",
                "--knob",
                "dt=0.0025,0.005,0.01",
                "--set",
                "n_cells=3",
                "--set",
                "n_equil=200",
                "--set",
                "n_steps=400",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    doc = json.loads((out / "tradeoff.json").read_text())
    rows = {r["value"]: r for r in doc["rows"]}
    assert doc["most_accurate"] == 0.0025
    assert rows[0.0025]["deviation_pressure"] == 0.0
    # the price of a larger step: the NVE energy fluctuation grows ~dt^2 (16x expected here)
    assert rows[0.01]["abs_energy_fluctuation"] > 4 * rows[0.0025]["abs_energy_fluctuation"]
    for r in rows.values():  # cost is reported per simulated time unit
        assert r["wall_seconds_per_time_unit"] > 0 and r["particle_steps_per_second"] > 0
    assert (out / "tradeoff.png").stat().st_size > 1000 and (out / "tradeoff.csv").exists()


def test_cli_sweep_tabulates_each_value_as_a_direct_run(tmp_path, capsys):
    """frame sweep: one row per value with every scalar result and its error; the
    swept thermostat temperature shows in the measured temperature (NVE after a
    Langevin start at kT), a row equals a direct run with the same settings, and
    the zipped --with parameter travels along."""
    import frame

    out = tmp_path / "sw"
    small = ["--set", "n_cells=3", "--set", "n_equil=300", "--set", "n_steps=300"]
    assert (
        main(
            [
                "sweep",
                "lj.fluid",
                "--param",
                "kT=0.72,1.2",
                "--with",
                "kT_melt=1.5,2.0",
                "--metric",
                "temperature",
                *small,
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    doc = json.loads((out / "sweep.json").read_text())
    rows = {r["kT"]: r for r in doc["rows"]}
    assert rows[1.2]["kT_melt"] == 2.0
    assert rows[1.2]["temperature"] - rows[0.72]["temperature"] > 0.15  # hotter start, hotter NVE run
    assert all(r["temperature_error"] > 0 for r in rows.values())
    direct = frame.scene("lj.fluid", n_cells=3, n_equil=300, n_steps=300, kT=1.2, kT_melt=2.0).run(
        out=str(tmp_path / "d"), progress=False
    )
    assert rows[1.2]["temperature"] == pytest.approx(direct["temperature"].value, rel=1e-12)
    assert (out / "sweep.png").stat().st_size > 1000 and "temperature_error" in (out / "sweep.csv").read_text()
    capsys.readouterr()
    assert (
        main(
            [
                "sweep",
                "lj.fluid",
                "--param",
                "kT=0.72,1.2",
                "--with",
                "kT_melt=1.5",
                *small,
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 2
    )
    assert "kT_melt" in capsys.readouterr().err
