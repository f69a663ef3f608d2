"""Atomistic scenes at T = 150 K (spec/atomistic.md §3, §4).

``atomistic.propane.slab`` — a liquid propane slab with two free surfaces
normal to z in a periodic box: Langevin preparation (after energy
minimisation), then NVE production. Results: ``liquid_density`` (central
region, block-averaged) and the tanh-fit value; the surface tension by two
routes (observables module doc): ``surface_tension`` γ = (L_z/2)[P_zz −
½(P_xx + P_yy)] from the atomic virial of pair, bond and angle forces
sampled every ``virial_every`` steps (with ``surface_tension_molecular``, the
molecular-virial form of the same samples), and ``surface_tension_test_area``
(mean of the ± perturbations, each also given) every ``test_area_every``
steps; each with its blocking table (``*_blocking_ps``, ``*_blocking_error``)
and, under performance ``surface_tension_routes``, the cost of each route and
its error per √(wall second). Also temperature, NVE ``energy_drift``, the
density profile. A run with fewer than 16 surface-tension samples is refused
(no block-averaged error possible). A staged scene (:mod:`frame.rundata`):
``simulate`` keeps the four observables' samples (thermo, pressure tensor, test
area, density profile) and the routes' costs in ``rundata.h5``; ``analyse``
(:func:`slab_results`) reads only them (``frame analyse OUT`` repeats it; no
parameter is the analysis' alone).

``atomistic.propane.viscosity`` — shear viscosity by the periodic
perturbation (cosine acceleration) method (Hess 2002): a_x = A cos(2πz/L_z)
on every site, Langevin on the y, z components only; η = ρA/(V k²) with V
the amplitude of v_x(z) = V cos(kz), V = 2 Σ m v_x cos(kz)/Σ m per sample,
block-averaged after a transient of ``n_transient`` steps; error from the
block standard error of V. The result depends weakly on the shear rate
k V (shear thinning at large A): state A with the value. A second route,
``viscosity_stress``: the local shear stress P_xz(z) (observables.LocalStress,
the virial split per site as (5.17) plus the kinetic part) projected on sin kz,
over the shear-rate amplitude Vk; its amplitude must meet the steady momentum
balance ρA/k (``shear_stress_momentum_balance``), a check of the stress itself.
A staged scene: ``simulate`` keeps both observables' samples, the density and
L_z in ``rundata.h5``; ``analyse`` (:func:`cosine_viscosity`) reads only them.
``n_transient`` stays a simulation parameter (those steps are run).

``atomistic.propane_gold.slit`` — propane filling a slit between two Au(100)
walls (4 layers each; the 2 back layers fixed, the 2 facing the liquid
Langevin-thermostatted at T; propane NVE: no thermostat), ``dry`` or
``prewet`` (one flat monolayer laid on each wall first; in a filled slit
both relax to the same equilibrium). Results: density profile across the
slit (symmetrised about the mid-plane), ``layer_spacing`` (first to second
peak) and ``first_layer_density_ratio`` (first peak over the centre's
density). A staged scene (:mod:`frame.rundata`): ``simulate`` keeps the
density profile and the surface planes in ``rundata.h5``, ``analyse``
(:func:`slit_layering`) reads only them (``frame analyse OUT`` repeats it; no
parameter is the analysis' alone).

Defaults are small and short (about a minute each on 2 cores) and NOT
converged; the ``paper`` presets hold thesis-like sizes and run lengths.
Time steps are given in fs (``dt``). Backend settings are backend options, never scene
parameters: OpenMM's CPU platform in mixed precision unless ``--backend-option
platform=Reference`` (or CUDA, ``precision=double``, ``threads=N``); ``reproducible=true``
asks for one CPU thread (:meth:`_AtomisticScene.backend_preferences`).
"""

from __future__ import annotations

import os

import numpy as np

import frame
from frame import Param, Result, ValidationError, block_average, params
from frame.plotting import pyplot, save_figure

from .builders import molecules_per_nm3, pack_propane, propane_gold_slit, slit_counts, to_system
from .dynamics import CosineShear, check_time_step, minimize
from .forcefield import propane_forcefield, propane_gold_forcefield
from .observables import (
    AMU_NM3_TO_KG_M3,
    KJMOL_NM3_TO_MPA,
    DensityProfile,
    LocalStress,
    PressureTensor,
    TestArea,
    fit_slab_profile,
)

KB = frame.units.BOLTZMANN_KJ_PER_MOL_K
AMU_NM_PS_TO_MPAS = 1.66053906660e-27 / (1e-9 * 1e-12) * 1e3  # amu/(nm ps) -> mPa s (= 1.6605e-3)

COMMON = [
    Param("temperature", 150.0, "K", "temperature of preparation and bath", low=0, low_inclusive=False),
    Param(
        "dt",
        2.0,
        "fs",
        "time step; tested 1-4 fs (trade-off, 150-molecule slab, 8 ps NVE: |drift| <= 1e-5 "
        "kJ/mol/ps per site at every dt, density differences not resolved at that length); refused above half "
        "the bond stability limit (10.9 fs)",
        low=0,
        low_inclusive=False,
    ),
    Param("gamma", 2.0, "1/ps", "Langevin friction of the preparation / bath", low=0),
    Param(
        "r_cut_sigma",
        2.5,
        "sigma",
        "LJ cut-off of each pair in units of its σ_ij (cut and shifted; the thesis' 2.5; a trade-off knob)",
        low=1.5,
        high=5.0,
    ),
    params.seed(1),
    Param(
        "reproducible",
        False,
        "",
        "bit-reproducible runs and resumes: one thread on the CPU platform unless --backend-option threads=N "
        "says otherwise (with several, OpenMM's custom and bonded force sums depend on thread timing even with "
        "DeterministicForces, and runs diverge chaotically: 5e-4 nm after 2000 steps); the Reference platform "
        "(--backend-option platform=Reference) is always reproducible",
        kind=bool,
    ),
    Param(
        "frame_every", 1000, "", "trajectory frame interval [steps] (trajectory.h5: every site, nm)", low=1, kind=int
    ),
]


class _AtomisticScene(frame.Scene):
    tested_ranges = {
        "dt": (
            1.0,
            4.0,
            "the trade-off table (150-molecule slab, 8 ps NVE) tested 1-4 fs: drift x500 from 1 to 4 fs, still "
            "below 1e-4 kJ/mol/ps per site; a 10 fs run gave a negative vapour density (plugin README)",
        )
    }
    units = "openmm"
    tradeoff_time_steps = ("n_equil", "n_steps")  # a dt scan keeps the simulated times
    term_kinds = ("lj_molecular", "harmonic_bond", "harmonic_angle")
    integrator_names = ("langevin", "velocity_verlet")

    @staticmethod
    def files(out):
        return {"trajectory": os.path.join(out, "trajectory.h5")} if out else {}

    def trajectory(self, out):
        """Trajectory keywords of a production Simulation (H5MD in nm, ps)."""
        if not out:
            return {}
        return {
            "trajectory": os.path.join(out, "trajectory.h5"),
            "trajectory_every": self.params["frame_every"],
            "parameters": dict(self.params),
        }

    @classmethod
    def check(cls, params):
        check_time_step(params["dt"] * 1e-3)

    default_backend = "openmm"

    # -- memory known before work (frame.memory): per site, and per neighbour within the largest
    # cut-off (frame's pair observables keep the pairs, their vectors and distances in numpy);
    # atomistic.propane.viscosity on OpenMM CPU measured 8.9 kB per site at 132 neighbours,
    # modelled 2048 + 96 x 132 = 14.7 kB (README "Memory")
    memory_per_particle = 2048
    memory_per_neighbour = 96
    memory_runtime = 128 * 1024**2

    def memory_counts(self) -> dict:
        """{"propane": sites, "gold": atoms} the scene builds, from its parameters. Override."""
        return {"propane": 0, "gold": 0}

    def estimated_particles(self) -> int:
        """Propane sites and gold atoms (:meth:`memory_counts`)."""
        c = self.memory_counts()
        return int(c["propane"] + c["gold"])

    def memory_neighbours(self) -> float:
        """Mean neighbours per particle within r_cut_sigma x 0.3905 nm + 0.1 nm: propane sites
        at the liquid density, gold atoms at fcc (4 / a^3, a = 0.408 nm)."""
        from frame.memory import neighbours

        p = self.params
        c = self.memory_counts()
        r = p["r_cut_sigma"] * 0.3905 + 0.1
        liquid = 3 * molecules_per_nm3(p.get("density", p.get("start_density", 650.0)))
        n = max(c["propane"] + c["gold"], 1)
        return (c["propane"] * neighbours(liquid, r) + c["gold"] * neighbours(4 / 0.408**3, r)) / n

    #: what the scenes ask of a backend built by name unless ``--backend-option`` says otherwise
    #: (backend settings are never scene parameters): OpenMM's CPU platform in mixed precision with
    #: DeterministicForces
    backend_defaults = {"platform": "CPU", "precision": "mixed", "deterministic": True}
    #: scene parameters before backend settings became backend options (old run.json files)
    retired_parameters = ("platform", "precision", "threads")

    def backend_preferences(self):
        """:attr:`backend_defaults`, and one thread where ``reproducible`` runs on the CPU
        platform (the explicit ``--backend-option`` platform, else CPU): with several, OpenMM's
        force sums depend on thread timing. Explicit backend options win over all of them."""
        prefs = dict(self.backend_defaults)
        platform = self.backend_options.get("platform", prefs["platform"])
        if self.params["reproducible"] and platform == "CPU":
            prefs["threads"] = 1
        return prefs

    def make_backend(self):
        if isinstance(self.backend, str) and self.backend not in ("openmm", "lammps"):
            raise frame.UnsupportedError(
                f"scene {self.name!r} runs on the OpenMM or LAMMPS backends "
                f"(EAM, molecular exclusions), not {self.backend!r}"
            )
        return super().make_backend()

    @property
    def kT(self):
        return KB * self.params["temperature"]

    def prepare(self, system, ff, n_steps, progress, label, group="all", fixed=None):
        """Minimise, then Langevin for ``n_steps``; returns (system, performance)."""
        p = self.params
        sim = frame.Simulation(
            system,
            ff,
            frame.Langevin(dt=p["dt"] * 1e-3, kT=self.kT, gamma=p["gamma"], group=group, seed=p["seed"], fixed=fixed),
            backend=self.make_backend(),
            progress=progress,
            label=label,
        )
        if not sim.restored:  # a resumed run continues from the checkpoint, minimised already
            minimize(sim)
        if n_steps:
            sim.run(n_steps)
        return sim.to_system(), sim.performance()


class _GoldWallScene(_AtomisticScene):
    """A scene with gold walls and the parameter ``gold`` = frozen | eam: frozen holds
    every gold atom (group ``frozen_held`` = au ∪ propane_fixed, see
    :meth:`add_frozen_group`) and drops the EAM term and the bath; eam runs the spec's
    walls (``held`` fixed, ``au_thermostat`` Langevin)."""

    @property
    def held(self) -> str:
        return "frozen_held" if self.params["gold"] == "frozen" else "held"

    @staticmethod
    def add_frozen_group(system) -> None:
        system.groups["frozen_held"] = np.union1d(system.group("au"), system.group("propane_fixed")).astype(int)

    def gold_forcefield(self):
        """Propane, Au–CH_x LJ and (gold=eam) EAM gold."""
        p = self.params
        if p["gold"] == "frozen":
            return propane_forcefield(gold=True, r_cut_sigma=p["r_cut_sigma"])
        return propane_gold_forcefield(eam_mode=p["eam_mode"], r_cut_sigma=p["r_cut_sigma"])

    def cost_model(self, n_particles, steps, n_ranks, peak_bytes):
        """On the lammps backend, the measured cost model of the propane–gold slit
        (frame_atomistic.cost: hours on the launched ranks, ranks for 24 h and 2 h).
        The constants were measured with EAM gold; frozen gold costs less."""
        if self.backend != "lammps":
            return None
        from .cost import SLIT_COST

        return SLIT_COST.plan(n_particles, steps, n_ranks, peak_bytes)

    def production_integrator(self):
        """Propane NVE; frozen gold held, or EAM gold's Langevin layers (the bath)."""
        p = self.params
        dt = p["dt"] * 1e-3
        if p["gold"] == "frozen":
            return frame.VelocityVerlet(dt=dt, fixed="frozen_held")
        return frame.Langevin(
            dt=dt, kT=self.kT, gamma=p["gamma"], group="au_thermostat", fixed="held", seed=p["seed"] + 2
        )


# ------------------------------------------------------------------- slab
class PropaneSlab(_AtomisticScene):
    name = "atomistic.propane.slab"
    description = "liquid propane slab at 150 K: coexistence density and surface tension (pressure-tensor anisotropy)"
    parameters = COMMON + [
        Param("n_molecules", 300, "", "propane molecules", low=10, kind=int),
        Param("lateral", 3.2, "nm", "box edge along x and y (>= 2 r_c = 1.95 nm)", low=2.0),
        Param("vacuum", 3.0, "nm", "vacuum on each side of the initial slab", low=1.0),
        Param("start_density", 620.0, "kg/m^3", "density of the packed start", low=100, high=800),
        params.steps("n_equil", 4000, "Langevin preparation steps", low=0),
        Param(
            "n_steps",
            20000,
            "",
            "NVE production steps (the statistical trade-off knob: `frame tradeoff "
            "atomistic.propane.slab --knob n_steps=...` shows error against cost)",
            low=10,
            kind=int,
        ),
        params.sample_every(100, "density profile and thermo sampling interval [steps]"),
        Param(
            "virial_every",
            20,
            "",
            "pressure-tensor sampling interval [steps] (atomic pair virial, one neighbour search per sample)",
            low=1,
            kind=int,
        ),
        Param(
            "test_area_every",
            40,
            "",
            "test-area sampling interval [steps] (3 OpenMM energies per sample)",
            low=1,
            kind=int,
        ),
        Param(
            "test_area_strain",
            5e-4,
            "",
            "test-area perturbation ε: A → A(1 ± ε), L_z → L_z/(1 ± ε)",
            low=0,
            high=0.05,
            low_inclusive=False,
        ),
    ]
    # paper: sized for a surface-tension error <= 1 mN/m with margin. Measured (2 cores, loaded):
    # σ·√t_sim = 10–14 mN/m √ps at 300 molecules / 3.2 nm, 8.0 at 1200 / 5.0 nm, >= 7.2 (virial) and
    # >= 6.8 (test area; 20 ps, no plateau yet) at 2000 / 7.0 nm: allowing 10, 300 ps give <= 0.6
    # mN/m per route (README, "Surface tension"); about 40 min on 2 cores.
    presets = {
        "default": {},
        "paper": {"n_molecules": 2000, "lateral": 7.0, "n_equil": 50000, "n_steps": 150000, "sample_every": 250},
    }
    # n_steps is statistical: the report plots the error bar against the production wall time.
    tradeoff_knobs = {"dt": "low", "r_cut_sigma": "high", "n_molecules": "high", "n_steps": "high"}
    # backend options, named by their most accurate value (`frame tradeoff ... --knob
    # precision=mixed,double`; on CPU-only machines `--knob platform=CPU,Reference` for double)
    tradeoff_backend_knobs = {"precision": "double", "platform": "Reference"}
    tradeoff_statistical_knobs = ("n_steps",)
    tradeoff_metrics = ("energy_drift", "liquid_density", "surface_tension", "surface_tension_test_area")
    tradeoff_references = {"energy_drift": 0.0}
    MIN_SAMPLES = 16  # blocking needs >= 2 levels of >= 8 blocks
    #: the plugin tests' tiny slab (120 molecules, 600 steps)
    smoke_overrides = {
        "n_molecules": 120,
        "lateral": 2.2,
        "n_equil": 200,
        "n_steps": 400,
        "sample_every": 20,
        "virial_every": 10,
        "test_area_every": 10,
        "frame_every": 200,
    }

    @classmethod
    def check(cls, params):
        super().check(params)
        for every in ("virial_every", "test_area_every"):
            n = params["n_steps"] // params[every]
            if n < cls.MIN_SAMPLES:
                raise ValidationError(
                    f"n_steps = {params['n_steps']} with {every} = {params[every]} gives {n} surface-tension "
                    f"samples: too short for one block of the block-averaged error (needs >= {cls.MIN_SAMPLES} "
                    f"samples, and >= 8 blocks of about a picosecond for a converged error bar); run longer"
                )

    size_parameters = ("n_molecules",)

    def memory_counts(self) -> dict:
        return {"propane": 3 * int(self.params["n_molecules"]), "gold": 0}

    def build_system(self):
        p = self.params
        A = p["lateral"] ** 2
        h = p["n_molecules"] / (molecules_per_nm3(p["start_density"]) * A)
        Lz = h + 2 * p["vacuum"]
        box = np.array([p["lateral"], p["lateral"], Lz])
        x = pack_propane(
            [0, 0, p["vacuum"]],
            [p["lateral"], p["lateral"], p["vacuum"] + h],
            box,
            n_molecules=p["n_molecules"],
            seed=p["seed"],
        )
        return to_system(propane=x, box=box, temperature=p["temperature"], seed=p["seed"])

    def central_halfwidth(self) -> float:
        """Half the width [nm] of the central region whose density is the liquid's: a
        quarter of the packed slab's thickness h = N / (n(ρ_start) L_x L_y)."""
        return 0.25 * slab_thickness(self.params)

    def simulate(self, out, progress) -> frame.RunData:
        """Langevin preparation, then NVE with thermo, pressure tensor, test area and
        density profile; keep the four observables, the site count and the cost of
        each surface-tension route (:meth:`route_costs`)."""
        p = self.params
        ff = propane_forcefield(r_cut_sigma=self.params["r_cut_sigma"])
        system, perf_eq = self.prepare(self.build_system(), ff, p["n_equil"], progress, "propane slab prep")
        Lz = float(system.box.lengths[2])
        dprof = DensityProfile(
            every=p["sample_every"],
            group="propane",
            bins=int(Lz / 0.1),
            center=True,
            central_halfwidth=self.central_halfwidth(),
        )
        ptens = PressureTensor(every=p["virial_every"], method="pairs")
        tarea = TestArea(every=p["test_area_every"], strain=p["test_area_strain"], kT=self.kT)
        thermo = frame.Thermo(every=p["sample_every"], skip=0)
        sim = frame.Simulation(
            system,
            ff,
            frame.VelocityVerlet(dt=p["dt"] * 1e-3),
            backend=self.make_backend(),
            observables=[thermo, ptens, tarea, dprof],
            progress=progress,
            label="propane slab NVE",
            **self.trajectory(out),
        )
        sim.run(p["n_steps"])
        sim.close()
        perf = {"preparation": perf_eq, "production": sim.performance()}
        # the routes' errors per √(wall second) are a cost of this run: from the same samples
        # (and the same blocking) as the analysis' surface tensions
        perf["surface_tension_routes"] = self.route_costs(
            perf["production"], ptens, tarea, {**ptens.results(), **tarea.results()}
        )
        data = frame.RunData(meta={"n_sites": int(system.n)}, performance=perf, files=self.files(out))
        for obs in (thermo, ptens, tarea, dprof):
            data.add_observable(obs)
        return data

    @classmethod
    def analyse(cls, params, data) -> dict:
        """:func:`slab_results` of the stored observables."""
        obs = {k: data.observable(k) for k in ("thermo", "pressure_tensor", "test_area", "density_profile")}
        res, _ = slab_results(params, obs, data.meta["n_sites"])
        return res

    @staticmethod
    def route_costs(prod, ptens, tarea, res):
        """Cost of each surface-tension route (in ``summary.json`` under performance):
        ``md_wall_seconds`` (production less all surface-tension sampling; trajectory,
        density and thermo included), per route its ``sampling_wall_seconds``,
        ``route_wall_seconds`` (MD + own sampling) and ``error_sqrt_wall_seconds``
        σ·√t [mN/m s^0.5], the error one wall second of the route would give
        (σ after t seconds = σ·√t / √t)."""
        md = max(0.0, prod["wall_seconds"] - ptens.wall_seconds - tarea.wall_seconds)
        out = {"md_wall_seconds": md, "unit_error_sqrt_wall_seconds": "mN/m s^0.5"}
        for key, obs in (("virial", ptens), ("test_area", tarea)):
            t = md + obs.wall_seconds
            e = res["surface_tension" if key == "virial" else "surface_tension_test_area"].error
            out[key] = {
                "samples": len(obs.steps),
                "sample_interval_ps": obs.sample_interval(),
                "sampling_wall_seconds": obs.wall_seconds,
                "route_wall_seconds": t,
                "error": e,
                "error_sqrt_wall_seconds": float(e * np.sqrt(t)) if e is not None else None,
            }
        return out

    @classmethod
    def plot(cls, params, data, results, out):
        """propane_slab.png: the density profile, and each route's blocking curve."""
        plt = pyplot()

        obs = {k: data.observable(k) for k in ("thermo", "pressure_tensor", "test_area", "density_profile")}
        _, (z, rho, tables) = slab_results(params, obs, data.meta["n_sites"])
        fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4))
        ax.plot(z, rho, label="propane")
        ax.axhline(results["liquid_density"].value, color="k", lw=0.5)
        ax.set_xlabel("z − z_COM [nm]")
        ax.set_ylabel("ρ [kg/m³]")
        g, ta = results["surface_tension"], results["surface_tension_test_area"]
        fmt = lambda r: f"{r.value:.1f} ± {r.error:.1f}" if r.error is not None else f"{r.value:.1f} (no error)"  # noqa: E731
        ax.set_title(
            f"ρ_l = {results['liquid_density'].value:.0f} kg/m³\nγ virial {fmt(g)}, test area {fmt(ta)} mN/m",
            fontsize=9,
        )
        _plot_blocking(bx, tables)
        path = save_figure(fig, out, "propane_slab.png")
        return {"plot": path}


def slab_thickness(params) -> float:
    """Thickness h [nm] of the packed start: N molecules at ``start_density`` over L_x L_y."""
    return params["n_molecules"] / (molecules_per_nm3(params["start_density"]) * params["lateral"] ** 2)


def slab_results(params, obs, n_sites):
    """The slab's results from its observables ``obs`` (thermo, pressure_tensor,
    test_area, density_profile; live or rebuilt from run data): the central and
    tanh-fit liquid densities [kg/m³], the vapour density and interface width of the
    tanh fit, the surface tension by the atomic and molecular virial and by the test
    area [mN/m] with their blocking tables, temperature [K], NVE energy drift
    [kJ/mol/ps per site], the density profile. Returns (results, (z, ρ, tables)). Pure."""
    res = {}
    for key in ("thermo", "pressure_tensor", "test_area", "density_profile"):
        res.update(obs[key].results())
    z, rho = obs["density_profile"].profile()
    fit = fit_slab_profile(z, rho)
    c = res.get("central_density")
    hw = 0.25 * slab_thickness(params)
    out = {
        "liquid_density": Result(
            c.value, c.error, "kg/m^3", f"central region |z| < {hw:.2f} nm, block-averaged, N={params['n_molecules']}"
        ),
        "liquid_density_tanh_fit": Result(float(fit["rho_l"]), float(fit["rho_l_err"]), "kg/m^3"),
        "vapour_density": Result(float(fit["rho_v"]), None, "kg/m^3"),
        "interface_width": Result(float(fit["d"]), None, "nm", "tanh width d"),
    }
    for key in ("", "_molecular", "_test_area", "_test_area_plus", "_test_area_minus"):
        out["surface_tension" + key] = res["surface_tension" + key]
    tables = {**obs["pressure_tensor"].tables, **obs["test_area"].tables}
    for key in ("surface_tension", "surface_tension_molecular", "surface_tension_test_area"):
        t = tables[key]
        if t["too_short"]:
            continue
        out[key + "_blocking_ps"] = Result(
            np.asarray(t["block_length_ps"]), None, "ps", "block length of the blocking analysis"
        )
        out[key + "_blocking_error"] = Result(
            np.asarray(t["errors"]),
            np.asarray(t["uncertainties"]),
            "mN/m",
            f"block-average error at each block length (plateau: {'yes' if t['plateau'] else 'NO'})",
        )
    drift = res["energy_drift"]
    out["temperature"] = res["temperature"]
    out["energy_drift"] = Result(drift.value, drift.error, "kJ/mol/ps", "NVE slope of the total energy per site")
    out["density_profile_z"] = res["density_profile_z"]
    out["density_profile"] = res["density_profile"]
    out["n_sites"] = Result(n_sites, None, "")
    return out, (z, rho, tables)


def _plot_blocking(bx, tables):
    """Each surface-tension route's blocking curve: error against block length."""
    labels = {
        "surface_tension": "virial (atomic)",
        "surface_tension_molecular": "virial (molecular)",
        "surface_tension_test_area": "test area (mean ±)",
    }
    for key, lab in labels.items():
        t = tables.get(key)
        if t and not t["too_short"]:
            bx.errorbar(
                t["block_length_ps"],
                t["errors"],
                yerr=t["uncertainties"],
                marker="o",
                ms=3,
                capsize=2,
                label=lab + ("" if t["plateau"] else " (no plateau)"),
            )
    bx.set_xscale("log")
    bx.set_xlabel("block length [ps]")
    bx.set_ylabel("block-average error of γ [mN/m]")
    bx.set_title("blocking: error against block length (plateau = error bar)", fontsize=9)
    bx.legend(fontsize=8)


# -------------------------------------------------------------- viscosity
class VelocityAmplitude(frame.Observable):
    """V = 2 Σ m v_x cos(k z) / Σ m over ``group`` [nm/ps] and the y,z temperature [K]."""

    name = "velocity_amplitude"
    requires = frozenset({"positions", "velocities"})

    def __init__(self, every=20, group="propane", name=None):
        super().__init__(every, name)
        self.group = group

    def setup(self, sim):
        s = sim.system
        self.idx = s.group(self.group)
        self.m = s.masses[self.idx]
        self.k = 2 * np.pi / s.box.lengths[2]

    def sample(self, st):
        x, v = st.positions[self.idx], st.velocities[self.idx]
        c = np.cos(self.k * x[:, 2])
        V = 2 * float((self.m * v[:, 0] * c).sum() / self.m.sum())
        Tyz = float((self.m[:, None] * v[:, 1:] ** 2).sum() / (2 * len(self.m) * KB))
        return {"amplitude": V, "temperature_yz": Tyz}


def cosine_viscosity(params, amp, stress, meta):
    """η by the periodic perturbation method (Hess 2002): η = ρA/(V k²) from the
    block-averaged amplitude V of v_x(z) = V cos kz after ``n_transient`` steps, and
    the second route, the local shear stress P_xz = A_p sin kz over the shear-rate
    amplitude V k, with the steady momentum balance ρA/k its amplitude must meet.
    ``amp``: a :class:`VelocityAmplitude`, ``stress``: a LocalStress (live or rebuilt
    from run data); ``meta``: the density [amu/nm³], L_z [nm], the site count."""
    p = params
    steps = np.asarray(amp.steps)
    sel = steps > steps[0] + p["n_transient"]
    V, dV = block_average(amp.array("amplitude")[sel])
    rho = meta["density_amu_nm3"]  # amu/nm³
    k = 2 * np.pi / meta["box_z"]
    eta = rho * p["amplitude"] / (V * k * k)  # amu/(nm ps)
    eta_mpas = eta * AMU_NM_PS_TO_MPAS
    T = block_average(amp.array("temperature_yz")[sel])
    st_sel = np.asarray(stress.steps) > steps[0] + p["n_transient"]
    Ap, dAp = block_average(stress.array("sin_amplitude")[st_sel])  # MPa
    balance = rho * p["amplitude"] / k * KJMOL_NM3_TO_MPA  # ρA/k [MPa]
    eta_s = Ap / KJMOL_NM3_TO_MPA / (V * k) * AMU_NM_PS_TO_MPAS  # mPa s
    return {
        "viscosity": Result(
            eta_mpas,
            abs(eta_mpas * dV / V),
            "mPa s",
            f"cosine NEMD, A = {p['amplitude']} nm/ps², max shear rate kV = {k * V:.3g} 1/ps, "
            f"N = {p['n_molecules']} molecules",
        ),
        "viscosity_stress": Result(
            eta_s,
            abs(eta_s) * np.hypot(dAp / Ap, dV / V) if Ap else None,
            "mPa s",
            "second route: the local shear stress P_xz(z) (virial + kinetic, LocalStress) "
            "projected on sin kz, over the shear-rate amplitude V k",
        ),
        "shear_stress_amplitude": Result(Ap, dAp, "MPa", "P_xz = A_p sin kz from the local stress"),
        "shear_stress_momentum_balance": Result(
            balance,
            None,
            "MPa",
            "ρA/k: the amplitude the steady-state momentum balance ∂P_xz/∂z = ρ A cos kz requires",
        ),
        "velocity_amplitude": Result(V, dV, "nm/ps"),
        "max_shear_rate": Result(float(k * V), None, "1/ps"),
        "temperature": Result(*T, "K", "from the y, z velocity components"),
        "density": Result(rho * AMU_NM3_TO_KG_M3, None, "kg/m^3"),
        "n_sites": Result(meta["n_sites"], None, ""),
    }


class PropaneViscosity(_AtomisticScene):
    name = "atomistic.propane.viscosity"
    integrator_names = ("langevin", "cosine_shear")
    description = "shear viscosity of liquid propane at 150 K, periodic perturbation (cosine acceleration) NEMD"
    parameters = COMMON + [
        Param("n_molecules", 300, "", "propane molecules", low=10, kind=int),
        Param("density", 615.0, "kg/m^3", "liquid density (the slab scene's coexistence value)", low=100, high=800),
        Param("aspect", 2.0, "", "L_z / L_x (cosine along z)", low=1.0),
        Param("amplitude", 0.05, "nm/ps^2", "cosine acceleration amplitude A", low=0, low_inclusive=False),
        params.steps("n_equil", 2000, "Langevin preparation steps", low=0),
        Param(
            "n_transient", 1500, "", "driven steps discarded (profile build-up, τ = ρ/(η k²) ~ 1 ps)", low=0, kind=int
        ),
        params.steps("n_steps", 24000, "driven production steps", low=10),
        params.sample_every(20, "sampling interval [steps]"),
        Param(
            "stress_every",
            40,
            "",
            "local shear stress sampling interval [steps] (one neighbour search each)",
            low=1,
            kind=int,
        ),
        Param("stress_bins", 16, "", "cells of the local stress along z", low=4, kind=int),
    ]
    presets = {
        "default": {},
        "paper": {"n_molecules": 3000, "n_equil": 50000, "n_transient": 20000, "n_steps": 1000000, "amplitude": 0.04},
    }
    tradeoff_knobs = {"dt": "low", "amplitude": "low", "r_cut_sigma": "high", "n_steps": "high"}
    tradeoff_statistical_knobs = ("n_steps",)
    tradeoff_metrics = ("viscosity",)
    #: the plugin tests' tiny box (150 molecules, 1 500 steps)
    smoke_overrides = {"n_molecules": 150, "n_equil": 300, "n_transient": 300, "n_steps": 900, "amplitude": 0.15}

    size_parameters = ("n_molecules",)

    def memory_counts(self) -> dict:
        return {"propane": 3 * int(self.params["n_molecules"]), "gold": 0}

    def build_system(self):
        p = self.params
        V = p["n_molecules"] / molecules_per_nm3(p["density"])
        Lx = (V / p["aspect"]) ** (1 / 3)
        box = np.array([Lx, Lx, p["aspect"] * Lx])
        if Lx < 2 * 0.977:
            raise ValidationError(f"viscosity box edge {Lx:.2f} nm is below twice the cut-off: more molecules")
        x = pack_propane([0, 0, 0], box, box, n_molecules=p["n_molecules"], seed=p["seed"], min_distance=0.26)
        return to_system(propane=x, box=box, temperature=p["temperature"], seed=p["seed"])

    def simulate(self, out, progress) -> frame.RunData:
        """Langevin preparation, then the cosine-shear run with the velocity amplitude and
        the local shear stress; keep both, the density and L_z."""
        p = self.params
        ff = propane_forcefield(r_cut_sigma=self.params["r_cut_sigma"])
        system, perf_eq = self.prepare(self.build_system(), ff, p["n_equil"], progress, "propane viscosity prep")
        integ = CosineShear(
            dt=p["dt"] * 1e-3,
            kT=self.kT,
            gamma=p["gamma"],
            amplitude=p["amplitude"],
            group="propane",
            seed=p["seed"] + 1,
        )
        amp = VelocityAmplitude(every=p["sample_every"])
        stress = LocalStress(
            every=p["stress_every"], bins=(1, p["stress_bins"]), component=(0, 2), r_cut_sigma=p["r_cut_sigma"]
        )
        sim = frame.Simulation(
            system,
            ff,
            integ,
            backend=self.make_backend(),
            observables=[amp, stress],
            progress=progress,
            label="propane cosine NEMD",
            **self.trajectory(out),
        )
        sim.run(p["n_transient"] + p["n_steps"])
        sim.close()
        meta = {
            "density_amu_nm3": float(system.masses.sum() / system.box.volume),
            "box_z": float(system.box.lengths[2]),
            "n_sites": int(system.n),
        }
        perf = {"preparation": perf_eq, "production": sim.performance()}
        data = frame.RunData(meta=meta, performance=perf, files=self.files(out))
        data.add_observable(amp, "velocity_amplitude")
        data.add_observable(stress, "local_stress")
        return data

    @classmethod
    def analyse(cls, params, data) -> dict:
        """:func:`cosine_viscosity` of the stored velocity amplitude and shear stress."""
        amp, stress = data.observable("velocity_amplitude"), data.observable("local_stress")
        return cosine_viscosity(params, amp, stress, data.meta)

    @classmethod
    def plot(cls, params, data, results, out):
        plt = pyplot()

        amp = data.observable("velocity_amplitude")
        t, V = np.asarray(amp.times), amp.array("amplitude")
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot(t, V)
        ax.axhline(results["velocity_amplitude"].value, color="k", lw=0.5)
        ax.set_xlabel("t [ps]")
        ax.set_ylabel("V [nm/ps]")
        r = results["viscosity"]
        ax.set_title(f"η = {r.value:.3f} ± {r.error:.3f} mPa s")
        path = save_figure(fig, out, "propane_viscosity.png")
        return {"plot": path}


# ------------------------------------------------------------------- slit
def layer_analysis(z, rho, surface_z, min_separation: float = 0.2):
    """Peaks of ρ(z) beyond a wall surface: (distances from ``surface_z`` [nm], peak densities).
    Peaks need a prominence of 5 % of the maximum and ``min_separation`` [nm] between them."""
    from scipy.signal import find_peaks

    dz = float(z[1] - z[0]) if len(z) > 1 else 1.0
    pk, _ = find_peaks(rho, prominence=0.05 * np.max(rho), distance=max(1, int(min_separation / dz)))
    d = z[pk] - surface_z
    keep = d > 0
    return d[keep], rho[pk][keep]


def slit_layering(z, rho, surface_z, bin_width):
    """The layering of a slit's density profile ρ(z) [kg/m³] between the surface atom
    planes ``surface_z`` [nm]: symmetrised about the mid-plane (distance from the
    nearer wall), its peaks (:func:`layer_analysis`), the first peak's distance and its
    density over the centre's (|z − mid| < b/4), the first-to-second peak spacing;
    ``bin_width`` is their error. Results with the profile itself."""
    s_bot, s_top = surface_z
    mid = 0.5 * (s_bot + s_top)
    # symmetrise: distance from the nearest wall surface
    zb = z - s_bot
    rho_sym = 0.5 * (rho + np.interp(s_top - zb, z, rho))
    inside = (zb > 0) & (zb < 0.5 * (s_top - s_bot))
    zz, rr = zb[inside], rho_sym[inside]
    centre = np.abs(z - mid) < 0.25 * (s_top - s_bot) - 0.0
    rho_c = float(np.mean(rho[centre])) if centre.any() else np.nan
    d, rp = layer_analysis(zz, rr, 0.0)
    spacing = float(d[1] - d[0]) if len(d) >= 2 else np.nan
    ratio = float(rp[0] / rho_c) if len(rp) and rho_c > 0 else np.nan
    return {
        "layer_spacing": Result(spacing, float(bin_width), "nm", "first to second peak of ρ(z)"),
        "first_layer_distance": Result(
            float(d[0]) if len(d) else np.nan, float(bin_width), "nm", "first peak from the Au surface plane"
        ),
        "first_layer_density_ratio": Result(ratio, None, "", "first peak over the centre density"),
        "centre_density": Result(rho_c, None, "kg/m^3", "|z − mid| < b/4"),
        "density_profile_z": Result(z, None, "nm"),
        "density_profile": Result(rho, None, "kg/m^3"),
    }


class PropaneGoldSlit(_AtomisticScene):
    name = "atomistic.propane_gold.slit"
    term_kinds = ("lj_molecular", "harmonic_bond", "harmonic_angle", "eam")
    description = "propane in a Au(100) slit at 150 K: layering of the density profile"
    parameters = COMMON + [
        Param(
            "cells",
            8,
            "",
            "Au(100) surface cells along x and y (a/√2 = 0.2885 nm each; paper: 42 = 12.1 nm, the thesis' 30 a)",
            low=7,
            kind=int,
        ),
        Param("width", 4.0, "nm", "slit width b between the surface atom planes", low=1.5),
        Param(
            "density",
            615.0,
            "kg/m^3",
            "propane density of the packed start (slab coexistence value)",
            low=100,
            high=800,
        ),
        Param(
            "surface",
            "dry",
            "",
            "dry gold, or prewet with one flat propane monolayer",
            kind=str,
            choices=("dry", "prewet"),
        ),
        Param(
            "eam_mode",
            "auto",
            "",
            "EAM as analytic ZJW expressions or tables",
            kind=str,
            choices=("auto", "analytic", "table"),
        ),
        Param(
            "gold",
            "eam",
            "",
            "eam: dynamic EAM gold, inner layers a Langevin heat bath (spec); frozen: every "
            "gold atom fixed at its fcc site, no EAM, the propane–gold LJ kept and no heat bath (the cheap "
            "model: `frame tradeoff ... --knob gold=eam,frozen` measures what it changes)",
            kind=str,
            choices=("eam", "frozen"),
        ),
        params.steps("n_equil", 2000, "Langevin preparation steps (all movable particles)", low=0),
        params.steps("n_steps", 4000, "production steps (gold bath only, propane NVE)", low=10),
        params.sample_every(50, "sampling interval [steps]"),
        Param("bin_width", 0.02, "nm", "density profile bin width", low=0.001),
    ]
    presets = {
        "default": {},
        "paper": {"cells": 42, "width": 20.4, "n_equil": 100000, "n_steps": 1000000, "bin_width": 0.025},
    }
    tradeoff_knobs = {"dt": "low", "r_cut_sigma": "high", "gold": "eam"}
    tradeoff_metrics = ("layer_spacing", "first_layer_distance", "first_layer_density_ratio", "centre_density")
    #: the plugin tests' tiny frozen-gold slit (7 x 7 cells, b = 2.4 nm, 300 steps)
    smoke_overrides = {
        "cells": 7,
        "width": 2.4,
        "n_equil": 100,
        "n_steps": 200,
        "sample_every": 20,
        "frame_every": 100,
        "gold": "frozen",
    }

    size_parameters = ("cells", "width")

    def memory_counts(self) -> dict:
        """The walls (4 layers) and the propane of :func:`propane_gold_slit` (:func:`slit_counts`)."""
        p = self.params
        return slit_counts((p["cells"], p["cells"]), p["width"], 4, p["density"], p["surface"] == "prewet")

    def memory_extras(self) -> dict:
        """The density profile's samples (bins of bin_width across the box)."""
        from frame.memory import term

        p = self.params
        Lz = p["width"] + 2 * 3 * 0.204 + 1.2
        bins = int(round(Lz / p["bin_width"]))
        rows = p["n_steps"] // p["sample_every"] + 1
        return {
            "profile": term(
                2 * rows * bins * 8, f"{rows} samples x {bins} bins x 16 B", ("bin_width",), "raise bin_width"
            )
        }

    def build_system(self):
        p = self.params
        asm = propane_gold_slit(
            size=(p["cells"], p["cells"]),
            b=p["width"],
            density=p["density"],
            prewet=p["surface"] == "prewet",
            seed=p["seed"],
        )
        self._asm = asm
        return to_system(asm, temperature=p["temperature"], seed=p["seed"])

    def simulate(self, out, progress) -> frame.RunData:
        """Langevin preparation (gold held as the model asks), then the production with the
        density profile; keep it, the surface planes and the counts."""
        p = self.params
        frozen = p["gold"] == "frozen"
        if frozen:  # no EAM: gold is a fixed lattice that only the propane–gold LJ sees
            ff = propane_forcefield(gold=True, r_cut_sigma=p["r_cut_sigma"])
        else:
            ff = propane_gold_forcefield(eam_mode=p["eam_mode"], r_cut_sigma=p["r_cut_sigma"])
        held = "au" if frozen else "au_fixed"
        system, perf_eq = self.prepare(
            self.build_system(), ff, p["n_equil"], progress, "slit prep", group="all", fixed=held
        )
        Lz = float(system.box.lengths[2])
        prof = DensityProfile(every=p["sample_every"], group="propane", bins=int(round(Lz / p["bin_width"])))
        if frozen:  # propane NVE against a rigid wall: no heat bath at all
            bath = frame.VelocityVerlet(dt=p["dt"] * 1e-3, fixed="au")
        else:
            bath = frame.Langevin(
                dt=p["dt"] * 1e-3,
                kT=self.kT,
                gamma=p["gamma"],
                group="au_thermostat",
                fixed="au_fixed",
                seed=p["seed"] + 2,
            )
        sim = frame.Simulation(
            system,
            ff,
            bath,
            backend=self.make_backend(),
            observables=[prof],
            progress=progress,
            label="slit production",
            **self.trajectory(out),
        )
        sim.run(p["n_steps"])
        sim.close()
        meta = {
            "surface_z": [float(v) for v in self._asm.info["surface_z"]],
            "n_gold": int(len(system.group("au"))),
            "n_sites": int(len(system.group("propane"))),
        }
        perf = {"preparation": perf_eq, "production": sim.performance()}
        data = frame.RunData(meta=meta, performance=perf, files=self.files(out))
        data.add_observable(prof, "density_profile")
        return data

    @classmethod
    def analyse(cls, params, data) -> dict:
        """:func:`slit_layering` of the stored density profile, and the counts."""
        z, rho = data.observable("density_profile").profile()
        res = slit_layering(z, rho, data.meta["surface_z"], params["bin_width"])
        res["n_gold"] = Result(data.meta["n_gold"], None, "")
        res["n_sites"] = Result(data.meta["n_sites"], None, "")
        return res

    @classmethod
    def plot(cls, params, data, results, out):
        plt = pyplot()

        z, rho = results["density_profile_z"].value, results["density_profile"].value
        a, b = data.meta["surface_z"]
        fig, ax = plt.subplots(figsize=(7, 4))
        ax.plot(z - a, rho)
        ax.axvline(0, color="goldenrod")
        ax.axvline(b - a, color="goldenrod")
        ax.set_xlabel("z − z_surface [nm]")
        ax.set_ylabel("ρ_propane [kg/m³]")
        ax.set_title(
            f"layer spacing {results['layer_spacing'].value:.3f} nm, first-layer ratio "
            f"{results['first_layer_density_ratio'].value:.2f}"
        )
        path = save_figure(fig, out, "propane_gold_slit.png")
        return {"plot": path}
