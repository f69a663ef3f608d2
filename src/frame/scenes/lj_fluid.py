"""Scene ``lj.fluid``: Lennard-Jones liquid, thermostatted start then NVE.

fcc lattice at reduced density ``density``, Maxwell–Boltzmann velocities at
``kT``, ``n_equil`` steps of Langevin (BAOAB, friction ``gamma``), then
``n_steps`` of velocity Verlet (NVE). Results: temperature, pressure,
potential energy per particle (block-averaged), NVE energy drift per
particle per unit time, g(r).

Reduced LJ units (sigma, epsilon, m, tau = sigma sqrt(m/epsilon)).

Trade-off (``frame tradeoff lj.fluid --knob dt=...``): see README for the
measured drift against dt.

A staged scene (:mod:`frame.rundata`): ``simulate`` keeps the observables'
samples in ``rundata.h5``; ``analyse`` reads them back; ``frame analyse OUT
--set skip_samples=50`` averages a stored run again without its first 50
samples.

Example
-------
>>> import frame
>>> sc = frame.scene("lj.fluid", n_cells=3, n_equil=20, n_steps=100, sample_every=5)
>>> data = sc.simulate(None, False)
>>> res = sc.analyse(sc.params, data)
>>> int(res["n_particles"].value), res["temperature"].unit
(108, 'epsilon/k_B')
"""

from __future__ import annotations

import os

import numpy as np

from .. import params
from ..forcefield import ForceField, Param
from ..integrators import Langevin, VelocityVerlet
from ..observables import RDF, Momentum, Result, Thermo
from ..plotting import pyplot, save_figure
from ..rundata import RunData
from ..scene import Scene
from ..simulation import Simulation
from ..system import Box, System, fcc_lattice, maxwell_boltzmann
from ..terms import lj_term


class LJFluid(Scene):
    name = "lj.fluid"
    description = "Lennard-Jones liquid (rho*=0.8442, T*=0.72): Langevin start, then NVE"
    units = "lj"
    parameters = [
        Param("n_cells", 6, "", "fcc cells per edge (N = 4 n_cells^3)", low=2, kind=int),
        Param("density", 0.8442, "sigma^-3", "number density", low=0, low_inclusive=False, high=1.5),
        Param("kT", 0.72, "epsilon", "temperature of the start and thermostat", low=0, low_inclusive=False),
        Param(
            "kT_melt",
            1.5,
            "epsilon",
            "thermostat temperature of the first half of the start (melts the lattice)",
            low=0,
            low_inclusive=False,
        ),
        Param("r_cut", 2.5, "sigma", "cut-off (cut and shifted)", low=0.5),
        Param("dt", 0.005, "tau", "time step; drift grows ~dt^2 (tested 0.001..0.01)", low=0, low_inclusive=False),
        Param("gamma", 1.0, "1/tau", "Langevin friction of the start", low=0),
        params.steps("n_equil", 2000, "thermostatted steps", low=0),
        params.steps("n_steps", 4000, "NVE steps", low=1),
        params.sample_every(20, "observable sampling interval [steps]"),
        params.frame_every(500, "trajectory frame interval [steps]"),
        Param("skin", 0.3, "sigma", "Verlet skin (numba backend)", low=0),
        params.seed(1),
        Param(
            "skip_samples",
            0,
            "",
            "production samples dropped before the thermodynamic averages and the drift (analysis only: "
            "frame analyse OUT --set skip_samples=N)",
            low=0,
            kind=int,
        ),
    ]
    analysis_parameters = ("skip_samples",)
    smoke_overrides = {"n_cells": 3, "n_equil": 20, "n_steps": 100, "sample_every": 5}
    presets = {"default": {}, "paper": {"n_cells": 20, "n_equil": 10000, "n_steps": 50000}}
    # n_cells: system size (finite-size effects); n_steps: the statistics themselves
    tradeoff_knobs = {"dt": "low", "skin": "low", "r_cut": "high", "n_cells": "high", "n_steps": "high"}
    tradeoff_statistical_knobs = ("n_steps",)
    tradeoff_time_steps = ("n_equil", "n_steps")  # a dt scan keeps the simulated times
    # an exact integration conserves the energy: drift and fluctuation are errors themselves
    tradeoff_references = {"energy_drift": 0.0, "energy_fluctuation": 0.0}
    tested_ranges = {
        "dt": (
            0.001,
            0.01,
            "at dt = 0.01 the pressure is 8 % and T 2 % low (README, trade-off tables: N = 2048, 4 seeds); "
            "the energy fluctuation grows as dt^2",
        )
    }
    term_kinds = ("lj_cut_shift",)
    integrator_names = ("langevin", "velocity_verlet")
    tradeoff_metrics = ("energy_drift", "energy_fluctuation", "pressure", "potential_energy", "temperature")

    size_parameters = ("n_cells",)

    def estimated_particles(self) -> int:
        """4 n_cells^3: the fcc lattice of the start."""
        return 4 * int(self.params["n_cells"]) ** 3

    def memory_neighbours(self) -> float:
        """Neighbours within r_cut + skin at the density (reduced units)."""
        from ..memory import neighbours

        p = self.params
        return neighbours(p["density"], p["r_cut"] + p["skin"])

    def make_system(self) -> System:
        p = self.params
        pos, L = fcc_lattice(p["n_cells"], p["density"])
        m = np.ones(len(pos))
        vel = maxwell_boltzmann(m, p["kT"], p["seed"])
        return System(pos, Box(L), velocities=vel, masses=m, units="lj")

    def backend_preferences(self):
        return {"skin": self.params["skin"]}

    def build(self, backend=None, **kw) -> Simulation:
        """An NVE Simulation of the lattice start (no equilibration), for tests."""
        p = self.params
        if backend is not None:
            self.backend = backend
        return Simulation(
            self.make_system(),
            ForceField([lj_term(r_cut=p["r_cut"])]),
            VelocityVerlet(dt=p["dt"]),
            backend=self.make_backend(),
            **kw,
        )

    def simulate(self, out, progress) -> RunData:
        """Melt and equilibrate with Langevin, then NVE with the observables; keep their samples."""
        p = self.params
        system = self.make_system()
        ff = ForceField([lj_term(r_cut=p["r_cut"])])
        backend = self.make_backend()
        data = RunData(meta={"backend": backend.name})
        n_melt = p["n_equil"] // 2
        for label, kT, n in (("melt", p["kT_melt"], n_melt), ("equilibrate", p["kT"], p["n_equil"] - n_melt)):
            if n == 0:
                continue
            eq = Simulation(
                system,
                ff,
                Langevin(dt=p["dt"], kT=kT, gamma=p["gamma"], seed=p["seed"]),
                backend=backend,
                progress=progress,
                label=f"lj.fluid {label}",
            )
            eq.run(n)
            system = eq.to_system()
            data.performance[label] = eq.performance()
        traj = os.path.join(out, "trajectory.h5") if out else None
        r_max = min(3.0, 0.5 * float(system.box.lengths.min()) * 0.999)
        obs = [
            Thermo(every=p["sample_every"], pressure=True),
            Momentum(every=p["sample_every"]),
            RDF(every=max(p["sample_every"], p["n_steps"] // 20), r_max=r_max),
        ]
        nve = Simulation(
            system,
            ff,
            VelocityVerlet(dt=p["dt"]),
            backend=backend,
            observables=obs,
            trajectory=traj,
            trajectory_every=p["frame_every"],
            progress=progress,
            parameters=dict(p),
            label="lj.fluid NVE",
        )
        try:
            nve.run(p["n_steps"])
        finally:
            nve.close()
        for o in obs:
            data.add_observable(o)
        data.meta["n_particles"] = system.n
        data.performance["production"] = nve.performance()
        if traj:
            data.files["trajectory"] = traj
        return data

    @classmethod
    def analyse(cls, params, data) -> dict:
        """Block-averaged T, p, U/N, the NVE energy drift (least-squares slope) and g(r)."""
        thermo = data.observable("thermo")
        thermo.skip = params["skip_samples"]
        res = thermo.results()
        for name in ("momentum", "rdf"):
            res.update(data.observable(name).results())
        res["particle_steps_per_second"] = Result(
            data.performance["production"]["particle_steps_per_second"],
            None,
            "particle-steps/s",
            f"backend {data.meta['backend']}",
        )
        res["n_particles"] = Result(data.meta["n_particles"], None, "")
        return res

    @classmethod
    def plot(cls, params, data, results, out):
        plt = pyplot()

        th = data.observable("thermo")
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        t = np.asarray(th.times)
        n = results["n_particles"].value
        ax[0].plot(t, th.array("total_energy") / n, label="total")
        ax[0].plot(t, th.array("potential_energy") / n, label="potential")
        ax[0].set_xlabel("t [tau]")
        ax[0].set_ylabel("energy per particle [epsilon]")
        ax[0].legend()
        d = results.get("energy_drift")
        if d is not None and d.error is not None:
            ax[0].set_title(f"NVE, drift {d.value:.2e} ± {d.error:.1e} eps/tau")
        else:
            ax[0].set_title("NVE (too short for a drift estimate)")
        if "rdf" in results:
            ax[1].plot(results["rdf_r"].value, results["rdf"].value)
            ax[1].axhline(1, color="k", lw=0.5)
            ax[1].set_xlabel("r [sigma]")
            ax[1].set_ylabel("g(r)")
            if "temperature" in results and "pressure" in results:
                ax[1].set_title(f"T*={results['temperature'].value:.3f}, p*={results['pressure'].value:.3f}")
        path = save_figure(fig, out, "lj_fluid.png")
        return {"plot": path}
