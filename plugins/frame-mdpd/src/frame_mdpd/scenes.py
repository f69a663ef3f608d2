"""Scenes ``mdpd.bulk``, ``mdpd.slab`` and ``mdpd.poiseuille`` (thesis 4.1,
spec mdpd.md sections 1–2), reduced units m = r_c = k_BT = 1.

Thesis parameters (Table 4.1): ρ = 6, r_d = 0.75, q = 6 (γ = q²/2k_BT = 18),
A = −40, B = 25, k_BT = 1, δt = 0.01; kernel ``warren``.

Start: uniform random positions (MDPD forces are soft: no overlap check
needed), Maxwell–Boltzmann velocities, ``n_warm`` steps at δt/4, then
``n_equil`` steps and the sampled production run of ``n_steps``; all with
``dpd_vv``.

Time step (``frame tradeoff mdpd.slab --knob dt=0.005,0.01,0.02,0.03,0.04``):
DPD velocity Verlet heats the fluid as δt grows (measured T − k_BT and σ
error are in the README of this plugin); 0.01 is the default.
"""

from __future__ import annotations

import os

import numpy as np

from frame import (
    MSD,
    RDF,
    Box,
    ForceField,
    Param,
    Result,
    RunData,
    Scene,
    Simulation,
    System,
    Thermo,
    ValidationError,
    block_average,
    maxwell_boltzmann,
    params,
    yeh_hummer,
)
from frame.memory import neighbours, term
from frame.plotting import pyplot, save_figure

from .constants import ETA
from .integrators import DPDVelocityVerlet
from .observables import IKProfile, PressureTensor, Profile, TestArea, drift_result, fit_parabola
from .terms import body_force_term, eos_liquid_density, mdpd_term, warren_eos
from .walls import restart_clock

COMMON = [
    Param("A", -40.0, "k_BT/r_c", "attraction amplitude"),
    Param("B", 25.0, "k_BT r_c^4", "many-body repulsion", low=0),
    Param("r_d", 0.75, "r_c", "density kernel range", low=0, low_inclusive=False, high=1.0),
    Param("kernel", "warren", "", "density kernel", kind=str, choices=("warren", "lucy")),
    Param(
        "force_weight", "gradient", "", "'gradient' or 'lammps' (Lucy only)", kind=str, choices=("gradient", "lammps")
    ),
    Param("gamma", 18.0, "m/tau", "DPD friction (thesis q = 6: gamma = q^2/2 kT = 18)", low=0),
    Param("kT", 1.0, "k_BT", "temperature", low=0, low_inclusive=False),
    Param(
        "dt", 0.01, "tau", "time step (tested 0.005..0.04; DPD-VV heats with dt)", low=0, low_inclusive=False, high=0.2
    ),
    Param("lam", 0.5, "", "Groot-Warren lambda (0.5 = velocity Verlet)", low=0, high=1),
    Param("noise", "uniform", "", "pair noise distribution (unit variance)", kind=str, choices=("uniform", "gaussian")),
    params.steps("n_warm", 100, "steps at dt/4 after the random start", low=0),
    params.sample_every(10, "observable interval [steps]"),
    params.frame_every(1000, "trajectory frame interval [steps]"),
    Param("skin", 0.3, "r_c", "Verlet skin", low=0),
    params.seed(1),
    Param(
        "virial",
        "conservative",
        "",
        "pair forces in the reported pressure tensor: 'conservative' (F_C, kinetic "
        "at t+dt) or 'all' (F_C+F_D+F_R, drift kinetic at the same level); the other form is reported too",
        kind=str,
        choices=("conservative", "all"),
    ),
]

VIRIAL_REASON = {
    "conservative": "conservative virial (F_C, many-body term included) and kinetic m v v at t+dt: the equilibrium "
    "estimator of (4.15); the thermostat's random virial has zero mean but noise ~ 1/sqrt(dt)",
    "all": "all pair forces of the step (F_C + F_D + F_R) with the drift kinetic tensor at the same time level: "
    "the momentum flux of the discrete dynamics (p_zz uniform at every dt), noisier by the random virial",
}


class MDPDScene(Scene):
    units = "dpd"
    tradeoff_knobs = {"dt": "low", "lam": "low", "skin": "low", "n_steps": "high"}
    tested_ranges = {
        "dt": (
            0.005,
            0.04,
            "the slab trade-off table: DPD-VV heats by 0.5, 1.3, 4.7, 36 % at dt = 0.01-0.04, the liquid density "
            "falls by 10 % at 0.04 (plugin README)",
        )
    }
    tradeoff_statistical_knobs = ("n_steps",)
    tradeoff_time_steps = ("n_warm", "n_equil", "n_relax", "n_steps")  # a dt scan keeps the simulated times
    # DPD-VV samples k_BT exactly only as dt -> 0 (it heats at large dt)
    tradeoff_references = {"temperature": "kT"}
    term_kinds = ("mdpd",)
    integrator_names = ("dpd_vv",)

    def term(self):
        p = self.params
        return mdpd_term(A=p["A"], B=p["B"], r_d=p["r_d"], kernel=p["kernel"], force_weight=p["force_weight"])

    def integrator(self, dt=None, seed_offset=0):
        p = self.params
        return DPDVelocityVerlet(
            dt=dt or p["dt"], kT=p["kT"], gamma=p["gamma"], seed=p["seed"] + seed_offset, lam=p["lam"], noise=p["noise"]
        )

    #: the registry's smoke runs on one numba thread (threads are a backend option:
    #: ``--backend-option threads=N``, never a scene parameter)
    smoke_backend_options = {"threads": 1}
    #: a scene parameter before backend settings became backend options (old run.json files)
    retired_parameters = ("threads",)

    def backend_preferences(self):
        """The Verlet ``skin`` [r_c] (a scene parameter: a trade-off knob of the physics' cost)."""
        return {"skin": self.params["skin"]}

    # -- memory known before work (frame.memory): per particle and per neighbour entry; mdpd.bulk
    # measured 3.7 kB per particle at 55 neighbours, modelled 3072 + 32 x 55 = 4.8 kB (README "Memory")
    memory_per_particle = 3072
    memory_per_neighbour = 32

    def memory_density(self) -> float:
        """The highest number density the scene builds [r_c^-3] (liquid and walls)."""
        return float(self.params["rho"])

    def memory_box(self):
        """Edges [r_c] of the periodic liquid the scene starts from (the largest system:
        walls and slits are cut out of it); None: the scene overrides estimated_particles."""
        return None

    def estimated_particles(self) -> int | None:
        """round(rho V) of the start liquid in :meth:`memory_box` (as ``random_system`` gets it)."""
        L = self.memory_box()
        if L is None:
            return None
        return int(round(self.memory_density() * float(np.prod(np.asarray(L, float)))))

    def memory_neighbours(self) -> float:
        """Neighbours within r_c + skin (r_c = 1) at the highest density."""
        return neighbours(self.memory_density(), 1.0 + self.params["skin"])

    def profile_term(self, bins: int, copies: int = 1, fields: int = 8) -> dict:
        """The samples of ``copies`` binned profiles kept in memory: n_steps / sample_every rows
        of ``fields`` arrays of ``bins`` bins (8 B each and 128 B per numpy array; a Profile
        keeps up to 5 a row, the analysis stacks them once more)."""
        p = self.params
        rows = p["n_steps"] // p["sample_every"] + 1
        return term(
            copies * rows * fields * (8 * bins + 128),
            f"{copies} x {rows} samples x {fields} profiles of {bins} bins (8 B each, 128 B per array)",
            ("bins", "n_steps"),
            "lower bins or n_steps, or raise sample_every",
        )

    def random_system(self, lengths, n, lo=None, hi=None, periodic=(True, True, True)) -> System:
        p = self.params
        rng = np.random.default_rng(p["seed"])
        L = np.asarray(lengths, float)
        lo = np.zeros(3) if lo is None else np.asarray(lo, float)
        hi = L if hi is None else np.asarray(hi, float)
        pos = lo + rng.random((n, 3)) * (hi - lo)
        m = np.ones(n)
        return System(pos, Box(L, periodic), velocities=maxwell_boltzmann(m, p["kT"], p["seed"]), masses=m, units="dpd")

    def equilibrate(self, system, ff, progress, perf, label, n_equil):
        p = self.params
        be = self.make_backend()
        if p["n_warm"] > 0:
            sim = Simulation(
                system, ff, self.integrator(dt=0.25 * p["dt"], seed_offset=1), backend=be, label=f"{label} warm-up"
            )
            sim.run(p["n_warm"])
            system = sim.to_system()
        if n_equil > 0:
            sim = Simulation(
                system, ff, self.integrator(seed_offset=2), backend=be, progress=progress, label=f"{label} equilibrate"
            )
            sim.run(n_equil)
            perf[f"{label} equilibrate"] = sim.performance()
            system = sim.to_system()
        system.step, system.time = 0, 0.0
        return system

    def production(self, system, ff, obs, out, progress, label, n_steps, name="trajectory"):
        p = self.params
        traj = os.path.join(out, f"{name}.h5") if out else None
        sim = Simulation(
            system,
            ff,
            self.integrator(seed_offset=3),
            backend=self.make_backend(),
            observables=obs,
            trajectory=traj,
            trajectory_every=p["frame_every"],
            progress=progress,
            parameters=dict(p),
            label=label,
        )
        try:
            sim.run(n_steps)
        finally:
            sim.close()
        return sim, traj


# --------------------------------------------------------------------- bulk
class MDPDBulk(MDPDScene):
    """Periodic bulk MDPD fluid: pressure, temperature, g(r), self-diffusion D (:class:`frame.MSD`); with ``scan`` (a
    comma-separated list of densities) the pressure at each and ∂p/∂ρ at
    ``rho`` from a quadratic fit p(ρ), compared with Warren's empirical EOS."""

    name = "mdpd.bulk"
    description = "bulk MDPD fluid: pressure, EOS scan and dp/drho, g(r)"
    parameters = [
        Param("rho", 6.0, "r_c^-3", "number density", low=0, low_inclusive=False),
        Param("L", 5.0, "r_c", "cubic box edge", low=2.0),
        Param("scan", "5.6,6.0,6.4", "r_c^-3", "densities of the EOS scan ('' = none)", kind=str),
        params.steps("n_equil", 500, "equilibration steps", low=0),
        params.steps("n_steps", 2000, "production steps per density", low=10),
    ] + COMMON
    presets = {"default": {}, "paper": {"L": 10.0, "n_equil": 2000, "n_steps": 20000, "scan": "5.0,5.5,6.0,6.5,7.0"}}
    tradeoff_metrics = ("pressure", "temperature")
    smoke_slow = True  # its own test (test_bulk_scene_scan) runs the smoke size and checks the re-analysis
    smoke_overrides = {
        "L": 4.0,
        "scan": "5.8,6.2",
        "n_equil": 150,
        "n_steps": 300,
        "n_warm": 20,
        "sample_every": 5,
    }

    size_parameters = ("L", "rho", "scan")

    def memory_density(self) -> float:
        """The highest of rho and the scan's densities (the runs follow one another)."""
        return max([float(self.params["rho"])] + scan_densities(self.params))

    def memory_box(self):
        return [self.params["L"]] * 3

    def planned_steps(self) -> int:
        p = self.params
        dens = [float(x) for x in p["scan"].split(",") if x.strip()]
        n_runs = len(dens) + (0 if any(abs(d - p["rho"]) < 1e-12 for d in dens) else 1)
        return n_runs * (p["n_warm"] + p["n_equil"] + p["n_steps"])

    @classmethod
    def check(cls, p):
        try:
            dens = [float(x) for x in p["scan"].split(",") if x.strip()]
        except ValueError:
            raise ValidationError(f"mdpd.bulk: scan must be comma-separated densities, got {p['scan']!r}") from None
        if len(dens) == 1 or any(d <= 0 for d in dens):
            raise ValidationError("mdpd.bulk: scan needs at least two positive densities (or '' for none)")

    def run_density(self, rho, out, progress, perf, with_rdf, data, key):
        """Equilibrate and sample the fluid at density ``rho``; its observables go to
        ``data`` under ``thermo_<key>``, ``pressure_tensor_<key>`` (and ``rdf``)."""
        p = self.params
        L = p["L"]
        n = int(round(rho * L**3))
        ff = ForceField([self.term()])
        system = self.equilibrate(self.random_system([L] * 3, n), ff, progress, perf, f"rho={rho:g}", p["n_equil"])
        obs = [
            Thermo(every=p["sample_every"], pressure=True),
            PressureTensor(every=p["sample_every"], virial=p["virial"]),
        ]
        if with_rdf:
            obs.append(RDF(every=max(p["sample_every"], p["n_steps"] // 50), r_max=min(2.5, 0.499 * L)))
            obs.append(MSD(every=p["sample_every"]))
        sim, traj = self.production(
            system,
            ff,
            obs,
            out,
            progress,
            f"mdpd.bulk rho={rho:g}",
            p["n_steps"],
            name="trajectory" if with_rdf else f"trajectory_rho{rho:g}",
        )
        perf[f"rho={rho:g} production"] = sim.performance()
        data.add_observable(obs[0], f"thermo_{key}")
        data.add_observable(obs[1], f"pressure_tensor_{key}")
        if with_rdf:
            data.add_observable(obs[2], "rdf")
            data.add_observable(obs[3], "msd")
        return sim, traj

    def simulate(self, out, progress) -> RunData:
        """The fluid at ``rho`` (with g(r) and the trajectory), then each other density
        of the scan in order; keeps every run's observables."""
        p = self.params
        data = RunData()
        perf = data.performance
        sim, traj = self.run_density(p["rho"], out, progress, perf, True, data, "main")
        perf["production"] = sim.performance()
        if traj:
            data.files["trajectory"] = traj
        keys = []
        for i, rho in enumerate(scan_densities(p)):
            if abs(rho - p["rho"]) < 1e-12:
                keys.append("main")
            else:
                self.run_density(rho, None, progress, perf, False, data, f"scan{i}")
                keys.append(f"scan{i}")
        data.meta["scan_keys"] = keys
        return data

    @classmethod
    def analyse(cls, params, data) -> dict:
        """Pressure (tensor route), temperature and g(r) at ``rho``, Warren's EOS, and the
        scan's p(ρ) with the local slope ∂p/∂ρ (:func:`bulk_scan_results`)."""
        p = params
        res = bulk_density_results(data, "main")
        n = int(round(p["rho"] * p["L"] ** 3))
        other = "all" if p["virial"] == "conservative" else "conservative"
        keys = (
            "pressure",
            f"pressure_{other}",
            "pressure_drift",
            "temperature",
            "p_xx",
            "p_yy",
            "p_zz",
            "rdf",
            "rdf_r",
            "rdf_first_peak",
        )
        out = {k: res[k] for k in keys if k in res}
        out["pressure"].doc = VIRIAL_REASON[p["virial"]]
        out["n_particles"] = Result(n, None, "")
        if "msd" in data.meta.get("observables", {}):
            d = data.observable("msd").results()["diffusion"]
            out["diffusion"] = d
            out["diffusion_infinite"] = Result(
                yeh_hummer(d.value, p["L"], ETA.value, p["kT"]),
                d.error,
                d.unit,
                f"Yeh-Hummer: D(L) + 2.837 k_BT / (6 pi eta L), eta = {ETA.value} (frame_mdpd.constants.ETA)",
            )
        pe, dpe = warren_eos(p["rho"], p["A"], p["B"], p["r_d"], p["kT"])
        out["warren_eos_pressure"] = Result(float(pe), None, "k_BT/r_c^3", "Warren 2003 empirical fit")
        out["eos_deviation"] = Result(
            res["pressure"].value - float(pe), res["pressure"].error, "k_BT/r_c^3", "measured minus Warren's fit"
        )
        if data.meta["scan_keys"]:
            scan = [bulk_density_results(data, k) for k in data.meta["scan_keys"]]
            out.update(bulk_scan_results(p, scan_densities(p), scan))
            out["warren_eos_dp_drho"] = Result(float(dpe), None, "k_BT", "Warren 2003 empirical fit")
        out["particle_steps_per_second"] = Result(
            data.performance["production"]["particle_steps_per_second"], None, "particle-steps/s"
        )
        return out

    @classmethod
    def plot(cls, params, data, results, out):
        plt = pyplot()

        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        if "rdf" in results:
            ax[0].plot(results["rdf_r"].value, results["rdf"].value)
            ax[0].axhline(1, color="k", lw=0.5)
            ax[0].set_xlabel("r [r_c]")
            ax[0].set_ylabel("g(r)")
        if "scan_rho" in results:
            p = params
            r = np.asarray(results["scan_rho"].value)
            ax[1].errorbar(r, results["scan_pressure"].value, results["scan_pressure"].error, fmt="o", label="frame")
            rr = np.linspace(r.min() - 0.2, r.max() + 0.2, 100)
            ax[1].plot(rr, warren_eos(rr, p["A"], p["B"], p["r_d"], p["kT"])[0], label="Warren 2003 fit")
            d = results["dp_drho"]
            ax[1].set_title(f"dp/drho = {d.value:.2f} ± {d.error:.2f}")
            ax[1].set_xlabel("rho [r_c^-3]")
            ax[1].set_ylabel("p [k_BT/r_c^3]")
            ax[1].legend()
        path = save_figure(fig, out, "mdpd_bulk.png")
        return {"plot": path}


def scan_densities(p) -> list:
    """The densities of ``mdpd.bulk``'s EOS scan (empty: none)."""
    return [float(x) for x in p["scan"].split(",") if x.strip()]


def bulk_density_results(data, key) -> dict:
    """Thermo's, then the pressure tensor's results (its pressure, not Thermo's), g(r)
    where stored, and the pressure's drift, of the run stored under ``key``."""
    res = data.observable(f"thermo_{key}").results()
    pt = data.observable(f"pressure_tensor_{key}")
    if key == "main" and "rdf" in data.meta.get("observables", {}):
        res.update(data.observable("rdf").results())
    res.update(pt.results())
    res["pressure_drift"] = drift_result(pt.array("pressure"), "k_BT/r_c^3", "pressure")
    return res


def bulk_scan_results(p, dens, scan) -> dict:
    """The pressure at each scan density and ∂p/∂ρ at ``rho`` in both virial forms:
    the slope of a weighted straight line through the three densities nearest to
    ``rho`` (far points may sit in the van der Waals loop and cavitate, which a
    global fit would feel)."""
    other = "all" if p["virial"] == "conservative" else "conservative"
    out = {}
    ps, es, ps_o, es_o = [], [], [], []
    for rho, r in zip(dens, scan):
        ps.append(r["pressure"].value)
        es.append(max(r["pressure"].error or 0.0, 1e-6))
        ps_o.append(r[f"pressure_{other}"].value)
        es_o.append(max(r[f"pressure_{other}"].error or 0.0, 1e-6))
        out[f"pressure_at_rho_{rho:g}"] = Result(
            r["pressure"].value,
            r["pressure"].error,
            "k_BT/r_c^3",
            f"Warren fit: {float(warren_eos(rho, p['A'], p['B'], p['r_d'], p['kT'])[0]):.3f}",
        )
    dens, ps, es = np.array(dens), np.array(ps), np.array(es)
    near = np.argsort(np.abs(dens - p["rho"]))[:3]
    x = dens[near] - p["rho"]
    X = np.vander(x, 2, increasing=True)
    used = ", ".join(f"{d:g}" for d in sorted(dens[near]))
    for key, yy, ee in (("dp_drho", ps, es), (f"dp_drho_{other}", np.array(ps_o), np.array(es_o))):
        Wt = 1.0 / ee[near] ** 2
        cov = np.linalg.inv(X.T @ (X * Wt[:, None]))
        coef = cov @ (X.T @ (Wt * yy[near]))
        out[key] = Result(
            float(coef[1]),
            float(np.sqrt(cov[1, 1])),
            "k_BT",
            f"slope at rho={p['rho']:g} of a weighted line through rho = {used}; virial: "
            + (p["virial"] if key == "dp_drho" else other),
        )
    out["scan_rho"] = Result(dens, None, "r_c^-3")
    out["scan_pressure"] = Result(ps, es, "k_BT/r_c^3")
    return out


# --------------------------------------------------------------------- slab
class MDPDSlab(MDPDScene):
    """Liquid slab with two free surfaces normal to z in a periodic box.
    Surface tension σ = ½ L_z ⟨P_zz − ½(P_xx + P_yy)⟩ (4.15) from the full
    many-body virial, and ½ ∫(p_N − p_T)dz from the binned pressure tensor;
    density profile (centred on the slab), liquid density (central quarter of
    the slab) and vapour density (farther than 3 r_c from both surfaces).
    ``ik_surface_tension``: the same from a true Irving–Kirkwood profile with
    the conservative virial only (sampled every 5 sample_every; smaller
    errors, since the random-force virial is pure noise)."""

    name = "mdpd.slab"
    description = "MDPD liquid slab: surface tension, density profile, liquid/vapour density"
    parameters = [
        Param("rho", 6.0, "r_c^-3", "density of the initial slab", low=0, low_inclusive=False),
        Param("L_xy", 8.0, "r_c", "box edge in x and y", low=2.0),
        Param("L_z", 24.0, "r_c", "box edge normal to the slab", low=4.0),
        Param("width", 10.0, "r_c", "initial slab width", low=1.0),
        Param("bins", 60, "", "profile bins along z", low=4, kind=int),
        params.steps("n_equil", 1000, "equilibration steps", low=0),
        params.steps("n_steps", 3000, "production steps", low=10),
    ] + COMMON
    presets = {
        "default": {},
        "paper": {"L_xy": 10.0, "L_z": 40.0, "width": 20.0, "bins": 100, "n_equil": 5000, "n_steps": 50000},
    }
    tradeoff_knobs = {**MDPDScene.tradeoff_knobs, "L_xy": "high"}  # L_xy: finite-size effects
    smoke_slow = False
    smoke_overrides = {
        "L_xy": 5.0,
        "L_z": 16.0,
        "width": 6.0,
        "n_equil": 150,
        "n_steps": 300,
        "bins": 32,
        "n_warm": 20,
        "sample_every": 5,
    }
    tradeoff_metrics = (
        "surface_tension",
        "surface_tension_all",
        "surface_tension_conservative",
        "test_area_surface_tension",
        "p_zz_minus_vapour",
        "p_zz_minus_vapour_all",
        "p_zz_minus_vapour_conservative",
        "temperature",
        "liquid_density",
        "pressure",
    )

    size_parameters = ("L_xy", "width", "rho")

    def estimated_particles(self) -> int:
        """round(rho L_xy^2 width): the initial slab."""
        p = self.params
        return int(round(p["rho"] * p["L_xy"] ** 2 * p["width"]))

    def memory_extras(self) -> dict:
        """The binned and the Irving-Kirkwood profiles."""
        return {"profiles": self.profile_term(self.params["bins"], copies=2)}

    @classmethod
    def check(cls, p):
        if p["width"] >= p["L_z"] - 2.0:
            raise ValidationError(f"mdpd.slab: width {p['width']} leaves no vapour gap in L_z={p['L_z']}")
        if p["n_steps"] < 5 * p["sample_every"]:
            raise ValidationError(
                f"mdpd.slab: n_steps = {p['n_steps']} gives no sample of the Irving-Kirkwood profile and "
                f"the test area (every 5 x sample_every = {5 * p['sample_every']} steps): "
                f"n_steps >= {5 * p['sample_every']}"
            )

    def simulate(self, out, progress) -> RunData:
        """Random slab, equilibration, production with Thermo, the pressure tensor, the
        binned and the Irving–Kirkwood profiles and the test-area probe; keeps their samples."""
        p = self.params
        L = np.array([p["L_xy"], p["L_xy"], p["L_z"]])
        n = int(round(p["rho"] * p["L_xy"] ** 2 * p["width"]))
        zc = 0.5 * p["L_z"]
        system = self.random_system(L, n, lo=[0, 0, zc - 0.5 * p["width"]], hi=[L[0], L[1], zc + 0.5 * p["width"]])
        ff = ForceField([self.term()])
        perf = {}
        system = self.equilibrate(system, ff, progress, perf, "slab", p["n_equil"])
        se = p["sample_every"]
        vir = p["virial"]
        obs = [
            Thermo(every=se, pressure=True),
            PressureTensor(every=se, normal="z", virial=vir),
            Profile(every=se, axis="z", bins=p["bins"], pressure=True, center=True, virial=vir),
            IKProfile(every=5 * se, bins=p["bins"], virial=vir),
            TestArea(every=5 * se, normal="z", kT=p["kT"]),
        ]
        sim, traj = self.production(system, ff, obs, out, progress, "mdpd.slab", p["n_steps"])
        perf["production"] = sim.performance()
        data = RunData(meta={"n_particles": n}, performance=perf)
        for o in obs:
            data.add_observable(o)
        if traj:
            data.files["trajectory"] = traj
        return data

    @classmethod
    def analyse(cls, params, data) -> dict:
        """Surface tension by (4.15) from the pressure tensor, the binned and the IK
        profiles and the test area; liquid and vapour densities (:func:`slab_results`)."""
        keys = ("thermo", "pressure_tensor", "profile", "ik", "test_area")
        return slab_results(params, {k: data.observable(k) for k in keys}, data.meta["n_particles"], data.performance)

    @classmethod
    def plot(cls, params, data, results, out):
        plt = pyplot()

        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        z = results["profile_z"].value
        ax[0].errorbar(z, results["profile_density"].value, results["profile_density"].error, lw=1)
        ax[0].set_xlabel("z [r_c]")
        ax[0].set_ylabel("rho [r_c^-3]")
        ld = results["liquid_density"]
        ax[0].set_title(f"rho_l = {ld.value:.3f} ± {ld.error:.3f}")
        ax[1].plot(z, results["profile_p_normal"].value, lw=0.8, label="p_N (per particle)")
        ax[1].plot(z, results["profile_p_tangential"].value, lw=0.8, label="p_T (per particle)")
        if "ik_p_normal" in results:
            ax[1].plot(results["ik_z"].value, results["ik_p_normal"].value, "k-", label="p_N (Irving-Kirkwood)")
            ax[1].plot(results["ik_z"].value, results["ik_p_tangential"].value, "k--", label="p_T (Irving-Kirkwood)")
        s = results["surface_tension"]
        ax[1].set_title(f"sigma = {s.value:.2f} ± {s.error:.2f} (virial)")
        ax[1].set_xlabel("z [r_c]")
        ax[1].set_ylabel("p [k_BT/r_c^3]")
        ax[1].legend()
        path = save_figure(fig, out, "mdpd_slab.png")
        return {"plot": path}


# ----------------------------------------------------------- slab analysis
SLAB_KEYS = (
    "surface_tension",
    "surface_tension_{other}",
    "surface_tension_drift",
    "pressure",
    "temperature",
    "p_xx",
    "p_yy",
    "p_zz",
    "p_zz_{other}",
    "virial_dissipative_zz",
    "virial_random_zz",
    "kinetic_drift_minus_step_zz",
    "profile_z",
    "profile_density",
    "profile_temperature",
    "profile_p_normal",
    "profile_p_tangential",
    "test_area_surface_tension",
)


def slab_results(p, obs, n, perf) -> dict:
    """The results of ``mdpd.slab`` from its observables (``obs``: thermo,
    pressure_tensor, profile, ik, test_area, rebuilt from the run data), the number
    of particles and the performance: σ by (4.15) from the pressure tensor (its
    pressure, not Thermo's), from the binned and the IK profiles and by the test
    area; liquid and vapour densities, mechanical equilibrium, Warren's liquid branch."""
    res = {}
    for o in obs.values():
        res.update(o.results())
    res.update(obs["pressure_tensor"].results())
    vir = p["virial"]
    other = "all" if vir == "conservative" else "conservative"
    out = {k.format(other=other): res[k.format(other=other)] for k in SLAB_KEYS if k.format(other=other) in res}
    out["surface_tension"].doc = f"virial anisotropy (4.15), two interfaces; {VIRIAL_REASON[vir]}"
    out["surface_tension_profile"] = res["profile_surface_tension"]
    for k in (
        "ik_surface_tension",
        f"ik_surface_tension_{other}",
        "ik_z",
        "ik_p_normal",
        "ik_p_tangential",
        f"ik_p_normal_{other}",
    ):
        if k in res:
            out[k] = res[k]
    half = slab_half_width(p, res, n)
    rho_v = slab_density_results(p, obs, res, half, out)
    # mechanical equilibrium: p_zz = vapour pressure (ideal gas at this density) and flat across z
    pv = rho_v * p["kT"]
    for sfx in ("", f"_{other}"):
        r = res[f"p_zz{sfx}"]
        out[f"p_zz_minus_vapour{sfx}"] = Result(
            r.value - pv, r.error, "k_BT/r_c^3", "p_zz - rho_v kT; zero at mechanical equilibrium"
        )
    out.update(ik_liquid_vapour(p, obs["ik"], res["ik_z"].value, half))
    out["eos_liquid_density"] = Result(
        eos_liquid_density(pv, p["A"], p["B"], p["r_d"], p["kT"]),
        None,
        "r_c^-3",
        "liquid branch of Warren's fit at the vapour pressure (p = rho_v kT): the coexisting liquid it predicts",
    )
    out["slab_half_width"] = Result(half, None, "r_c")
    out["n_particles"] = Result(n, None, "")
    out["particle_steps_per_second"] = Result(perf["production"]["particle_steps_per_second"], None, "particle-steps/s")
    return out


def slab_half_width(p, res, n) -> float:
    """The slab's half-width from its mass, N / (2 ρ_l A), with ρ_l the mean profile
    density within a quarter of the initial width of the centre."""
    z = res["profile_z"].value
    rho_z = res["profile_density"].value
    core = np.abs(z - 0.5 * p["L_z"]) < 0.25 * p["width"]
    return 0.5 * n / (max(rho_z[core].mean(), 1e-9) * p["L_xy"] * p["L_xy"])


def slab_density_results(p, obs, res, half, out) -> float:
    """Liquid density (central half of the slab) and its drift, the temperature
    drift and the vapour density (farther than 3 r_c from the surfaces) into
    ``out``; returns the vapour density (0 when the box has no vapour region)."""
    d = np.abs(res["profile_z"].value - 0.5 * p["L_z"])
    dens_series = obs["profile"].array("density")
    core = d < 0.5 * half
    vap = d > half + 3.0
    out["liquid_density"] = Result(
        *block_average(dens_series[:, core].mean(axis=1)), "r_c^-3", "mean density of the central half of the slab"
    )
    out["liquid_density_drift"] = drift_result(dens_series[:, core].mean(axis=1), "r_c^-3", "liquid density")
    out["temperature_drift"] = drift_result(obs["thermo"].array("temperature"), "k_BT", "temperature")
    if not vap.any():
        return 0.0
    out["vapour_density"] = Result(
        *block_average(dens_series[:, vap].mean(axis=1)),
        "r_c^-3",
        "mean density farther than 3 r_c from the surfaces",
    )
    return out["vapour_density"].value


def ik_liquid_vapour(p, ik, zi, half) -> dict:
    """The Irving–Kirkwood p_N inside the liquid and in the vapour, both forms (bins
    fixed in the box: the slab's centre of mass does not move, total momentum being
    conserved)."""
    vir = p["virial"]
    other = "all" if vir == "conservative" else "conservative"
    zc = 0.5 * p["L_z"]
    ci = np.abs(zi - zc) < 0.5 * half
    vi = np.abs(zi - zc) > half + 3.0
    out = {}
    for sfx, form in (("", vir), (f"_{other}", other)):
        a = np.asarray(ik.array("p_normal_all" if form == "all" else "p_normal"))
        if ci.any():
            out[f"ik_p_normal_liquid{sfx}"] = Result(
                *block_average(a[:, ci].mean(1)), "k_BT/r_c^3", f"IK p_N in the central half of the slab ({form})"
            )
        if vi.any():
            out[f"ik_p_normal_vapour{sfx}"] = Result(
                *block_average(a[:, vi].mean(1)),
                "k_BT/r_c^3",
                f"IK p_N farther than 3 r_c from the surfaces ({form})",
            )
    return out


# ---------------------------------------------------------------- poiseuille
def viscosity_from_profile(z, v, L_z, rho, g, exclude=1.0):
    """Fit v = c0 + c1 z + c2 z² in each half of a double Poiseuille profile
    (body force +g for z < L_z/2, −g above), leaving out ``exclude`` [r_c]
    next to the half boundaries; η = ∓ρ g/(2 c2) [m/(r_c τ)] per half.
    Returns (eta_lower, eta_upper, coef_lower, coef_upper)."""
    z = np.asarray(z)
    v = np.asarray(v)
    h = 0.5 * L_z
    lo = (z > exclude) & (z < h - exclude)
    hi = (z > h + exclude) & (z < L_z - exclude)
    c_lo, _ = fit_parabola(z[lo], v[lo])
    c_hi, _ = fit_parabola(z[hi], v[hi])
    return -rho * g / (2 * c_lo[2]), rho * g / (2 * c_hi[2]), c_lo, c_hi


def flow_box(l_z_doc: str) -> list:
    """The box parameters of the periodic flow scenes (``mdpd.poiseuille``,
    ``mdpd.cosine_viscosity``): density, edge in x and y, edge along z."""
    return [
        Param("rho", 6.0, "r_c^-3", "number density", low=0, low_inclusive=False),
        Param("L_xy", 6.0, "r_c", "box edge in x and y", low=2.0),
        Param("L_z", 16.0, "r_c", l_z_doc, low=4.0),
    ]


class MDPDPoiseuille(MDPDScene):
    """Periodic double Poiseuille flow: body force +g along x for z < L_z/2
    and −g above; the shear viscosity from parabola fits to each half,
    η = ρ g / (2 |c₂|), with errors from fits to ``blocks`` block-averaged
    profiles."""

    term_kinds = ("mdpd", "mdpd_body_force")
    name = "mdpd.poiseuille"
    description = "MDPD double Poiseuille flow: shear viscosity"
    parameters = [
        *flow_box("box edge across the flow"),
        Param("g", 0.05, "k_BT/r_c", "body force per particle", low=0, low_inclusive=False),
        Param(
            "g2",
            0.1,
            "k_BT/r_c",
            "second body force (a second run: eta must not depend on g in linear response; 0 = none)",
            low=0,
        ),
        Param("bins", 32, "", "profile bins along z", low=8, kind=int),
        Param("blocks", 8, "", "blocks for the error of eta", low=2, kind=int),
        params.steps("n_equil", 2000, "steps to establish the flow (> 2 viscous times)", low=0),
        params.steps("n_steps", 4000, "production steps", low=10),
    ] + COMMON
    presets = {
        "default": {},
        "paper": {"L_xy": 10.0, "L_z": 40.0, "g": 0.02, "bins": 80, "n_equil": 10000, "n_steps": 100000},
    }
    tradeoff_metrics = ("viscosity", "temperature")
    #: read only by the analysis: the number of blocks for the error and the drift of eta
    analysis_parameters = ("blocks",)
    smoke_slow = False
    smoke_overrides = {
        "L_xy": 4.0,
        "L_z": 10.0,
        "g": 0.2,
        "n_equil": 300,
        "n_steps": 300,
        "bins": 20,
        "n_warm": 20,
        "sample_every": 5,
    }

    size_parameters = ("L_xy", "L_z", "rho")

    def memory_box(self):
        return poiseuille_box(self.params)

    def memory_extras(self) -> dict:
        return {"profiles": self.profile_term(self.params["bins"], copies=2)}

    def planned_steps(self) -> int:
        p = self.params
        return (2 if p["g2"] > 0 else 1) * (p["n_warm"] + p["n_equil"] + p["n_steps"])

    def flow_run(self, g, out, progress, perf, label, traj_name, data, key):
        """Equilibrate and sample the flow under body force ±g; its Thermo and Profile go
        to ``data`` under ``thermo_<key>``, ``profile_<key>``."""
        p = self.params
        L = poiseuille_box(p)
        n = int(round(p["rho"] * L.prod()))
        ff = ForceField([self.term(), body_force_term(g)])
        system = self.equilibrate(self.random_system(L, n), ff, progress, perf, label, p["n_equil"])
        se = p["sample_every"]
        obs = [Thermo(every=se), Profile(every=se, axis="z", bins=p["bins"], flow_axis="x")]
        sim, traj = self.production(system, ff, obs, out, progress, f"mdpd.{label}", p["n_steps"], name=traj_name)
        data.add_observable(obs[0], f"thermo_{key}")
        data.add_observable(obs[1], f"profile_{key}")
        return sim, traj

    def simulate(self, out, progress) -> RunData:
        """The flow at g (with the trajectory), then, with g2 > 0, a second one at g2."""
        p = self.params
        data = RunData(meta={"n_particles": int(round(p["rho"] * poiseuille_box(p).prod()))})
        perf = data.performance
        sim, traj = self.flow_run(p["g"], out, progress, perf, "poiseuille", "trajectory", data, "g")
        perf["production"] = sim.performance()
        if traj:
            data.files["trajectory"] = traj
        if p["g2"] > 0:
            self.flow_run(p["g2"], None, progress, perf, "poiseuille g2", "trajectory_g2", data, "g2")
        return data

    @classmethod
    def analyse(cls, params, data) -> dict:
        """η from parabola fits to both halves, its error from ``blocks`` block profiles
        (:func:`poiseuille_viscosity`); the temperature with the flow removed."""
        p = params
        n = data.meta["n_particles"]
        res = data.observable("thermo_g").results()
        prof = data.observable("profile_g")
        res.update(prof.results())
        eta, err, eta_lo, eta_hi, c_lo, c_hi, drift = poiseuille_viscosity(p, prof, n, p["g"])
        out = {
            "viscosity": Result(
                float(eta), err, "m/(r_c tau)", f"mean of both halves; error from {p['blocks']} blocks; g = {p['g']:g}"
            ),
            "viscosity_drift": drift,
            "viscosity_lower": Result(float(eta_lo), None, "m/(r_c tau)"),
            "viscosity_upper": Result(float(eta_hi), None, "m/(r_c tau)"),
            "temperature": Result(
                *block_average(np.nanmean(prof.array("temperature"), axis=1)),
                "k_BT",
                "from velocity fluctuations about each bin's mean (flow removed)",
            ),
            "temperature_with_flow": res["temperature"],
            "profile_z": res["profile_z"],
            "profile_velocity": res["profile_velocity"],
            "profile_density": res["profile_density"],
            "profile_temperature": res["profile_temperature"],
            "fit_lower": Result(c_lo, None, "c0, c1, c2"),
            "fit_upper": Result(c_hi, None, "c0, c1, c2"),
            "n_particles": Result(n, None, ""),
            "particle_steps_per_second": Result(
                data.performance["production"]["particle_steps_per_second"], None, "particle-steps/s"
            ),
        }
        if p["g2"] > 0:
            eta2, err2, _, _, _, _, drift2 = poiseuille_viscosity(p, data.observable("profile_g2"), n, p["g2"])
            out["viscosity_g2"] = Result(float(eta2), err2, "m/(r_c tau)", f"the same at g = {p['g2']:g}")
            out["viscosity_g2_drift"] = drift2
            out["viscosity_g2_minus_g"] = Result(
                float(eta2 - eta), float(np.hypot(err, err2)), "m/(r_c tau)", "zero within errors in linear response"
            )
        return out

    @classmethod
    def plot(cls, params, data, results, out):
        plt = pyplot()

        p = params
        fig, ax = plt.subplots(figsize=(6, 4))
        z = results["profile_z"].value
        ax.errorbar(
            z, results["profile_velocity"].value, results["profile_velocity"].error, fmt="o", ms=3, label="v_x(z)"
        )
        h = 0.5 * p["L_z"]
        for key, zz in (("fit_lower", np.linspace(0, h, 50)), ("fit_upper", np.linspace(h, p["L_z"], 50))):
            c = results[key].value
            ax.plot(zz, c[0] + c[1] * zz + c[2] * zz**2, "-", label=key.replace("_", " "))
        e = results["viscosity"]
        ax.set_title(f"eta = {e.value:.2f} ± {e.error:.2f}")
        ax.set_xlabel("z [r_c]")
        ax.set_ylabel("v_x [r_c/tau]")
        ax.legend()
        path = save_figure(fig, out, "mdpd_poiseuille.png")
        return {"plot": path}


class MDPDCosineViscosity(MDPDScene):
    """Shear viscosity by the periodic perturbation (cosine acceleration) method
    (Hess, J. Chem. Phys. 116, 209, 2002), the second route beside the double
    Poiseuille flow of ``mdpd.poiseuille`` (spec mdpd.md section 2): a body force
    g cos(kz) along x, k = 2π/L_z, drives the steady flow v_x(z) = V cos kz of

        η ∂²v_x/∂z² + ρ g cos kz = 0    ->    η = ρ g / (V k²)     [m/(r_c τ)]

    V from each sample's velocity profile projected on cos kz (V = 2 ⟨v_x(z_b) cos kz_b⟩
    over the bins), block-averaged after ``n_equil`` steps under the force; the
    profile's sin kz part (zero in the steady state) as a check. The DPD thermostat is
    pairwise and Galilean invariant, so it leaves the flow alone.

    >>> import frame
    >>> s = frame.scene("mdpd.cosine_viscosity")
    >>> s.params["g"], s.params["L_z"]
    (0.05, 16.0)
    """

    term_kinds = ("mdpd", "mdpd_body_force")
    name = "mdpd.cosine_viscosity"
    description = "MDPD shear viscosity by cosine-acceleration NEMD (second route)"
    parameters = [
        *flow_box("box edge along the cosine"),
        Param("g", 0.05, "k_BT/r_c", "amplitude of the body force per particle", low=0, low_inclusive=False),
        Param("bins", 32, "", "profile bins along z", low=8, kind=int),
        params.steps("n_equil", 3000, "steps to establish the flow (> 5 viscous times rho L_z^2/(4 pi^2 eta))", low=0),
        params.steps("n_steps", 4000, "production steps", low=10),
    ] + COMMON
    presets = {"default": {}, "paper": {"L_xy": 10.0, "L_z": 40.0, "g": 0.02, "bins": 80, "n_steps": 100000}}
    tradeoff_metrics = ("viscosity", "temperature")
    #: 6 viscous times of equilibration at L_z = 8 (a shorter one leaves V short of its steady value)
    smoke_overrides = {"L_xy": 4.0, "L_z": 8.0, "g": 0.3, "n_equil": 800, "n_steps": 600, "bins": 16, "n_warm": 20}
    smoke_slow = True  # its own test (test_cosine_viscosity_scene) runs the smoke size and checks the re-analysis
    size_parameters = ("L_xy", "L_z", "rho")

    def memory_box(self):
        return poiseuille_box(self.params)

    def memory_extras(self) -> dict:
        return {"profiles": self.profile_term(self.params["bins"])}

    def planned_steps(self) -> int:
        p = self.params
        return p["n_warm"] + p["n_equil"] + p["n_steps"]

    def simulate(self, out, progress) -> RunData:
        """Equilibrate under the cosine force, then sample Thermo and the v_x(z) profile."""
        p = self.params
        L = poiseuille_box(p)
        n = int(round(p["rho"] * L.prod()))
        data = RunData(meta={"n_particles": n})
        ff = ForceField([self.term(), body_force_term(p["g"], profile="cosine")])
        system = self.equilibrate(self.random_system(L, n), ff, progress, data.performance, "cosine", p["n_equil"])
        se = p["sample_every"]
        obs = [Thermo(every=se), Profile(every=se, axis="z", bins=p["bins"], flow_axis="x")]
        sim, traj = self.production(system, ff, obs, out, progress, "mdpd.cosine_viscosity", p["n_steps"])
        data.performance["production"] = sim.performance()
        if traj:
            data.files["trajectory"] = traj
        data.add_observable(obs[0], "thermo")
        data.add_observable(obs[1], "profile")
        return data

    @classmethod
    def analyse(cls, params, data) -> dict:
        """η = ρ g/(V k²) (:func:`cosine_amplitudes`), the temperature with the flow removed."""
        p = params
        n = data.meta["n_particles"]
        prof = data.observable("profile")
        mean = prof.results()
        V, S = cosine_amplitudes(mean["profile_z"].value, prof.array("velocity"), p["L_z"])
        (v, dv), (sv, dsv) = block_average(V), block_average(S)
        k = 2 * np.pi / p["L_z"]
        rho = n / poiseuille_box(p).prod()
        eta = rho * p["g"] / (v * k * k)
        return {
            "viscosity": Result(
                float(eta), float(abs(eta * dv / v)), "m/(r_c tau)", f"rho g / (V k^2), g = {p['g']:g}, blocked V"
            ),
            "viscosity_drift": drift_result(rho * p["g"] / (V * k * k), "m/(r_c tau)", "viscosity"),
            "velocity_amplitude": Result(float(v), float(dv), "r_c/tau", "V of v_x(z) = V cos kz"),
            "sine_amplitude": Result(float(sv), float(dsv), "r_c/tau", "the sin kz part: zero in the steady state"),
            "max_shear_rate": Result(float(k * v), None, "1/tau"),
            "temperature": Result(
                *block_average(np.nanmean(prof.array("temperature"), axis=1)),
                "k_BT",
                "from velocity fluctuations about each bin's mean (flow removed)",
            ),
            "profile_z": mean["profile_z"],
            "profile_velocity": mean["profile_velocity"],
            "n_particles": Result(n, None, ""),
            "particle_steps_per_second": Result(
                data.performance["production"]["particle_steps_per_second"], None, "particle-steps/s"
            ),
        }

    @classmethod
    def plot(cls, params, data, results, out):
        plt = pyplot()

        fig, ax = plt.subplots(figsize=(6, 4))
        z = results["profile_z"].value
        ax.errorbar(
            z, results["profile_velocity"].value, results["profile_velocity"].error, fmt="o", ms=3, label="v_x(z)"
        )
        zz = np.linspace(0, params["L_z"], 200)
        V = results["velocity_amplitude"].value
        ax.plot(zz, V * np.cos(2 * np.pi * zz / params["L_z"]), "-", label="V cos kz")
        e = results["viscosity"]
        ax.set_title(f"cosine NEMD: eta = {e.value:.2f} ± {e.error:.2f}")
        ax.set_xlabel("z [r_c]")
        ax.set_ylabel("v_x [r_c/tau]")
        ax.legend()
        return {"plot": save_figure(fig, out, "mdpd_cosine_viscosity.png")}


def cosine_amplitudes(z, velocity, L_z):
    """Per sample, the cos kz and sin kz amplitudes (V, S) of a binned profile v_x(z_b):
    V = 2 ⟨v_x(z_b) cos kz_b⟩_b, S = 2 ⟨v_x(z_b) sin kz_b⟩_b (exact for equal bins).

    >>> z = (np.arange(16) + 0.5) / 16 * 8.0
    >>> V, S = cosine_amplitudes(z, np.array([0.3 * np.cos(2 * np.pi * z / 8.0)]), 8.0)
    >>> round(float(V[0]), 12), round(float(S[0]), 12)
    (0.3, 0.0)
    """
    kz = 2 * np.pi * np.asarray(z, float) / L_z
    v = np.nan_to_num(np.asarray(velocity, float))
    return 2.0 * (v * np.cos(kz)).mean(axis=1), 2.0 * (v * np.sin(kz)).mean(axis=1)


def poiseuille_box(p):
    """The box edges of ``mdpd.poiseuille``."""
    return np.array([p["L_xy"], p["L_xy"], p["L_z"]])


def poiseuille_viscosity(p, prof, n, g):
    """(η, its error, η of the lower and upper halves, both fits' coefficients, the
    drift Result) of a double Poiseuille profile under ±g: parabola fits to the mean
    profile (:func:`viscosity_from_profile`); the error from fits to ``blocks``
    block-averaged profiles, the drift from their second half minus the first."""
    mean = prof.results()
    z = mean["profile_z"].value
    vser = prof.array("velocity")
    rho = n / poiseuille_box(p).prod()
    eta_lo, eta_hi, c_lo, c_hi = viscosity_from_profile(z, mean["profile_velocity"].value, p["L_z"], rho, g)
    nb = p["blocks"]
    edges = np.linspace(0, len(vser), nb + 1).astype(int)
    etas = []
    for k in range(nb):
        vb = vser[edges[k] : edges[k + 1]].mean(axis=0)
        a, b, _, _ = viscosity_from_profile(z, vb, p["L_z"], rho, g)
        etas.append(0.5 * (a + b))
    etas = np.array(etas)
    eta = 0.5 * (eta_lo + eta_hi)
    err = float(etas.std(ddof=1) / np.sqrt(nb))
    h = nb // 2
    d = float(etas[h : 2 * h].mean() - etas[:h].mean())
    de = (
        float(np.hypot(etas[:h].std(ddof=1) / np.sqrt(h), etas[h : 2 * h].std(ddof=1) / np.sqrt(h)))
        if h > 1
        else float("nan")
    )
    drift = Result(
        d,
        de,
        "m/(r_c tau)",
        f"viscosity: second half of the production run minus the first "
        f"({abs(d) / de if de > 0 else float('nan'):.1f} standard errors)",
    )
    return eta, err, eta_lo, eta_hi, c_lo, c_hi, drift


# --------------------------------------------------------------------- walls
WALL_KINDS = ("rough", "amorphous", "fcc")


def fcc100_wall(lengths, z0, z1, rho):
    """Sites of an fcc crystal at number density ``rho`` with (100) planes normal to
    z filling z0 <= z < z1 (periodic in x and y: the cell edge is adjusted to fit
    the box, a = (4/ρ)^(1/3) nominal; planes a/2 apart, alternating in-plane offsets)."""
    a = (4.0 / rho) ** (1.0 / 3.0)
    nx = max(1, int(round(lengths[0] / a)))
    ny = max(1, int(round(lengths[1] / a)))
    ax, ay = lengths[0] / nx, lengths[1] / ny
    az = 4.0 / (rho * ax * ay)  # keep the density exact with the fitted in-plane edges
    pts = []
    k = 0
    z = z0 + 0.25 * az
    while z < z1:
        off = 0.5 * (k % 2)
        for i in range(nx):
            for j in range(ny):
                pts.append(((i + off) * ax, (j + off) * ay, z))
                pts.append(((i + off + 0.5) % nx * ax, (j + off + 0.5) % ny * ay, z))
        k += 1
        z += 0.5 * az
    return np.array(pts, float)


class MDPDWall(MDPDScene):
    """The wall model of thesis 4.2 (spec/mdpd.md section 3) for three wall kinds:
    ``rough`` (particles of the equilibrated liquid beyond the interfaces tethered
    to their start points, k_s; (4.13)), ``amorphous`` (the same particles frozen),
    ``fcc`` (a frozen fcc crystal with a (100) face at the liquid's density). Liquid
    particles that enter a wall beyond d are pushed back (4.14) with k = B; the
    solid–liquid attraction is A_sl; the DPD thermostat acts on every pair.
    Liquid density and temperature profiles across the channel; the density
    overshoot near the walls (expected: strong at fcc, none at rough walls) and
    the liquid temperature (walls must neither heat nor cool it)."""

    name = "mdpd.wall"
    description = "MDPD liquid between walls: density and temperature profiles for rough, amorphous and fcc walls"
    term_kinds = ("mdpd", "mdpd_tether", "mdpd_wall_confinement")
    parameters = [
        Param("rho", 6.0, "r_c^-3", "liquid (and wall) number density", low=0, low_inclusive=False),
        Param("L_x", 8.0, "r_c", "box edge along x", low=2.0),
        Param("L_y", 8.0, "r_c", "box edge along y", low=2.0),
        Param("L_z", 14.0, "r_c", "box edge across the channel (walls included)", low=5.0),
        Param("wall", 2.0, "r_c", "wall thickness at each side", low=1.0),
        Param("kinds", "rough,amorphous,fcc", "", "wall kinds to run (comma separated)", kind=str),
        Param("A_sl", -35.0, "k_BT/r_c", "solid-liquid attraction (-40 complete wetting)"),
        Param("k_s", 3.0, "k_BT/r_c^2", "tether stiffness of rough walls (12.5 for A_sl = -40)", low=0),
        Param("d", 0.25, "r_c", "depth of the liquid push-back inside the walls", low=0),
        params.steps("n_equil", 1000, "steps of the periodic liquid before the cut", low=0),
        params.steps("n_relax", 1000, "steps after the cut before sampling", low=0),
        params.steps("n_steps", 2000, "sampled steps per wall kind", low=10),
        Param("bins", 70, "", "profile bins across the box", low=8, kind=int),
        Param(
            "shear_velocity",
            0.0,
            "r_c/tau",
            "Couette: the tether points of the upper wall move at "
            "+U and of the lower at -U along x (rough walls only); slip lengths (4.18)",
            low=0,
        ),
    ] + COMMON
    presets = {
        "default": {},
        "paper": {"L_x": 20.0, "L_y": 12.0, "L_z": 24.0, "n_equil": 5000, "n_steps": 20000, "bins": 240},
    }
    tradeoff_metrics = ("rough_liquid_temperature", "rough_density_overshoot")
    smoke_slow = True  # its own test (the wall_run fixture) runs the smoke size and checks the re-analysis
    smoke_overrides = {
        "L_x": 5.0,
        "L_y": 5.0,
        "L_z": 10.0,
        "n_warm": 20,
        "n_equil": 150,
        "n_relax": 100,
        "n_steps": 300,
        "bins": 40,
        "frame_every": 200,
        "sample_every": 5,
    }

    @classmethod
    def check(cls, params):
        kinds = [k.strip() for k in str(params["kinds"]).split(",") if k.strip()]
        bad = [k for k in kinds if k not in WALL_KINDS]
        if not kinds or bad:
            from frame import ValidationError

            raise ValidationError(
                f"mdpd.wall: kinds must be a comma-separated subset of {', '.join(WALL_KINDS)}, got {params['kinds']!r}"
            )
        if params["L_z"] - 2 * params["wall"] < 3.0:
            from frame import ValidationError

            raise ValidationError("mdpd.wall: the channel L_z - 2 wall must be at least 3 r_c")
        if params["shear_velocity"] > 0 and any(k != "rough" for k in kinds):
            from frame import ValidationError

            raise ValidationError(
                "mdpd.wall: only rough (tethered) walls move; with shear_velocity > 0 use kinds=rough"
            )

    size_parameters = ("L_x", "L_y", "L_z", "rho")

    def memory_box(self):
        p = self.params
        return [p["L_x"], p["L_y"], p["L_z"]]

    def memory_extras(self) -> dict:
        return {"profiles": self.profile_term(self.params["bins"], copies=len(self.kinds()))}

    def kinds(self):
        return self.wall_kinds(self.params)

    def planned_steps(self) -> int:
        p = self.params
        return p["n_warm"] + p["n_equil"] + len(self.kinds()) * (p["n_relax"] + p["n_steps"])

    def walled(self, liquid, kind, U=None, extra=()):
        """(system, force field, fixed group) of one wall kind from the equilibrated
        liquid; ``U``: tether velocity ±U of the upper/lower wall (default the
        ``shear_velocity`` parameter); ``extra``: more terms (a body force)."""
        from .walls import confinement_term, cut_walls, tether_term

        p = self.params
        lo, hi = p["wall"], p["L_z"] - p["wall"]
        if kind == "fcc":
            keep = (liquid.positions[:, 2] >= lo) & (liquid.positions[:, 2] <= hi)
            L = liquid.box.lengths
            sites = np.vstack([fcc100_wall(L, 0.0, lo, p["rho"]), fcc100_wall(L, hi, L[2], p["rho"])])
            pos = np.vstack([liquid.positions[keep], sites])
            n_l = int(keep.sum())
            vel = np.vstack([liquid.velocities[keep], np.zeros_like(sites)])
            types = np.concatenate([np.zeros(n_l, int), np.ones(len(sites), int)])
            s = System(
                pos,
                Box(L, [True, True, False]),
                velocities=vel,
                masses=np.ones(len(pos)),
                types=types,
                type_names=["A", "S"],
                groups={"wall": np.arange(n_l, len(pos)), "liquid": np.arange(n_l)},
                units="dpd",
            )
        else:
            U = p["shear_velocity"] if U is None else U
            mid = 0.5 * p["L_z"]
            s = cut_walls(
                liquid,
                lo,
                hi,
                tether_velocity=(lambda x: np.where(x[:, 2:3] > mid, 1.0, -1.0) * np.array([U, 0.0, 0.0]))
                if U > 0
                else None,
            )
        terms = [
            mdpd_term(
                A=p["A"],
                B=p["B"],
                r_d=p["r_d"],
                kernel=p["kernel"],
                force_weight=p["force_weight"],
                types=("A", "S"),
                pairs={("A", "S"): p["A_sl"]},
            ),
            confinement_term(lo, hi, d=p["d"], k=p["B"]),
            *extra,
        ]
        if kind == "rough":
            terms.append(tether_term(k_s=p["k_s"]))
        return s, ForceField(terms), (None if kind == "rough" else "wall")

    def simulate(self, out, progress) -> RunData:
        """The periodic liquid, then for each wall kind in order: the cut, relaxation and
        the sampled run; keeps each kind's liquid profile (``<kind>_profile``)."""
        p = self.params
        L = np.array([p["L_x"], p["L_y"], p["L_z"]])
        n = int(round(p["rho"] * L.prod()))
        data = RunData(meta={"n_particles": n})
        perf = data.performance
        liquid = self.equilibrate(
            self.random_system(L, n), ForceField([self.term()]), progress, perf, "wall liquid", p["n_equil"]
        )
        for kind in self.kinds():
            s, ff, fixed = self.walled(liquid, kind)
            be = self.make_backend()
            relax = Simulation(
                s, ff, self.wall_integrator(10, fixed), backend=be, progress=progress, label=f"mdpd.wall {kind} relax"
            )
            relax.run(p["n_relax"])
            s = restart_clock(relax.to_system())  # the moving tethers keep their place
            prof = Profile(every=p["sample_every"], axis="z", bins=p["bins"], group="liquid", name=f"{kind}_profile")
            traj = os.path.join(out, f"trajectory_{kind}.h5") if out else None
            sim = Simulation(
                s,
                ff,
                self.wall_integrator(20, fixed),
                backend=be,
                observables=[prof],
                trajectory=traj,
                trajectory_every=p["frame_every"],
                progress=progress,
                parameters=dict(p),
                label=f"mdpd.wall {kind}",
            )
            try:
                sim.run(p["n_steps"])
            finally:
                sim.close()
            perf[kind] = sim.performance()
            data.add_observable(prof, f"{kind}_profile")
            if traj:
                data.files[f"trajectory_{kind}"] = traj
        return data

    def wall_integrator(self, seed_offset, fixed):
        """DPD velocity Verlet with the wall particles of a frozen wall ``fixed``."""
        p = self.params
        return DPDVelocityVerlet(
            dt=p["dt"],
            kT=p["kT"],
            gamma=p["gamma"],
            seed=p["seed"] + seed_offset,
            lam=p["lam"],
            noise=p["noise"],
            fixed=fixed,
        )

    @classmethod
    def wall_kinds(cls, params):
        """The wall kinds of ``params`` in the order they run."""
        return [k.strip() for k in str(params["kinds"]).split(",") if k.strip()]

    @classmethod
    def analyse(cls, params, data) -> dict:
        """Per wall kind: centre density, overshoot next to the walls, liquid temperature
        and its largest deviation (:func:`wall_profile_results`); with shear, the slip
        lengths (4.18) (:func:`wall_slip`)."""
        p = params
        lo, hi = p["wall"], p["L_z"] - p["wall"]
        res = {}
        for kind in cls.wall_kinds(p):
            r = data.observable(f"{kind}_profile").results()
            res.update(wall_profile_results(p, kind, r))
            if p["shear_velocity"] > 0:
                res.update(wall_slip(kind, r, lo, hi, p["shear_velocity"]))
        res["n_particles"] = Result(data.meta["n_particles"])
        return res

    @classmethod
    def plot(cls, params, data, results, out):
        plt = pyplot()

        p = params
        shear = p["shear_velocity"] > 0
        fig, ax = plt.subplots(1, 3 if shear else 2, figsize=(16 if shear else 11, 4))
        for kind in cls.wall_kinds(p):
            r = data.observable(f"{kind}_profile").results()
            z = r[f"{kind}_profile_z"].value
            rho, T = r[f"{kind}_profile_density"], r[f"{kind}_profile_temperature"]
            ax[0].errorbar(z, rho.value, rho.error, ms=2, fmt="-o", label=kind)
            ax[1].errorbar(z, T.value, T.error, ms=2, fmt="-o", label=kind)
            if shear:
                v = r[f"{kind}_profile_velocity"]
                ax[2].errorbar(z, v.value, v.error, ms=2, fmt="o", label=f"{kind}: v_x(z)")
        if shear:
            ax[2].axhline(p["shear_velocity"], color="k", lw=0.5)
            ax[2].axhline(-p["shear_velocity"], color="k", lw=0.5)
            ax[2].set_ylabel("v_x [r_c/tau]")
        for a in ax:
            for zz in (p["wall"], p["L_z"] - p["wall"]):
                a.axvline(zz, color="k", lw=0.5, ls="--")
            a.set_xlabel("z [r_c]")
            a.legend()
        ax[0].set_ylabel("liquid density [r_c^-3]")
        ax[1].set_ylabel("liquid temperature [k_BT]")
        ax[1].axhline(p["kT"], color="k", lw=0.5)
        ax[0].set_title(f"A_sl = {p['A_sl']:g}, k_s = {p['k_s']:g}; walls beyond the dashed lines")
        path = save_figure(fig, out, "mdpd_wall.png")
        return {"plot": path}


def wall_profile_results(p, kind, r) -> dict:
    """Of one wall kind's liquid profile ``r`` (its Profile's results): the centre
    density (middle half of the channel), the overshoot within 1.5 r_c of an
    interface, the density-weighted liquid temperature inside the channel and the
    largest deviation of a bin's temperature from kT in its error."""
    lo, hi = p["wall"], p["L_z"] - p["wall"]
    z, rho, rho_e = (
        r[f"{kind}_profile_z"].value,
        r[f"{kind}_profile_density"].value,
        r[f"{kind}_profile_density"].error,
    )
    T, T_e = r[f"{kind}_profile_temperature"].value, r[f"{kind}_profile_temperature"].error
    inside = (z > lo + 0.5) & (z < hi - 0.5)
    centre = np.abs(z - 0.5 * p["L_z"]) < 0.25 * (hi - lo)
    near = ((z > lo) & (z < lo + 1.5)) | ((z < hi) & (z > hi - 1.5))
    rc = float(np.mean(rho[centre]))
    k = np.flatnonzero(near)[np.argmax(rho[near])]
    w = np.where(inside & np.isfinite(T), rho, 0.0)
    tl = float(np.sum(w * np.nan_to_num(T)) / np.sum(w))
    te = float(np.sqrt(np.sum((w * np.nan_to_num(T_e)) ** 2)) / np.sum(w))
    dev = np.abs(T[inside] - p["kT"]) / np.where(T_e[inside] > 0, T_e[inside], np.inf)
    return {
        f"{kind}_centre_density": Result(
            rc,
            float(np.sqrt(np.mean(rho_e[centre] ** 2) / centre.sum())),
            "r_c^-3",
            "liquid density in the middle half of the channel",
        ),
        f"{kind}_density_overshoot": Result(
            float(rho[k] / rc - 1.0),
            float(rho_e[k] / rc),
            "",
            "largest liquid density within 1.5 r_c of an interface, relative to the centre, minus 1",
        ),
        f"{kind}_liquid_temperature": Result(
            tl, te, "k_BT", "density-weighted mean of the liquid's temperature profile inside the channel"
        ),
        f"{kind}_temperature_max_deviation": Result(
            float(np.nanmax(dev)), None, "sigma", "largest |T(z) - kT| of a channel bin in its error"
        ),
    }


def wall_slip(kind, r, lo, hi, U) -> dict:
    """Couette: a straight line fitted (weighted) to the liquid's v_x(z) more than
    1 r_c from both interfaces; Navier slip lengths (4.18) at each wall,
    v(z_int) − U_w = L_s ∂v/∂z with the outward sign at each wall (positive: the
    liquid slips; negative: it reaches the wall speed inside the liquid)."""
    z = r[f"{kind}_profile_z"].value
    v, ve = r[f"{kind}_profile_velocity"].value, r[f"{kind}_profile_velocity"].error
    core = (z > lo + 1.0) & (z < hi - 1.0) & np.isfinite(v) & (ve > 0)
    w = 1.0 / ve[core] ** 2
    A = np.vstack([np.ones(core.sum()), z[core]]).T
    cov = np.linalg.inv(A.T @ (A * w[:, None]))
    a, b = cov @ (A.T @ (w * v[core]))
    out = {
        f"{kind}_shear_rate": Result(
            float(b),
            float(np.sqrt(cov[1, 1])),
            "1/tau",
            f"dv_x/dz of the linear fit inside the channel (walls at +-{U:g})",
        )
    }
    for side, zw, uw, sgn in (("lower", lo, -U, 1.0), ("upper", hi, U, -1.0)):
        vz = a + b * zw
        ls = sgn * (vz - uw) / b
        g = np.array([1.0, zw])
        dvz = float(np.sqrt(g @ cov @ g))
        err = float(abs(ls) * np.hypot(dvz / max(abs(vz - uw), 1e-12), np.sqrt(cov[1, 1]) / abs(b)))
        out[f"{kind}_slip_length_{side}"] = Result(float(ls), err, "r_c", "Navier slip length (4.18)")
    return out
