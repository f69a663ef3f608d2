"""Scenes ``dem.packing`` and ``dem.pressing``.

``dem.packing`` — the three-step random packing generator (thesis 3.1, see
:mod:`frame_dem.packing`), lengths in units of the radius R. Writes the
packing (``packing.h5`` H5MD with ``/particles/all/radius``, and
``packing.txt``: x y z R per line), its statistics (``packing_stats.json``:
p(Z), g(r)) and plots. Optionally cuts a sphere, cylinder or gear out of the
periodic block and bonds its surface with a short non-periodic step 3.
Trade-off knobs: ``ds`` (radius increment per growth step; smaller = closer to
quasi-static, more steps), ``n_contact`` (contact-formation steps: Z rises
with it). ``step3``: ``damped`` (default) or ``fire`` (the FIRE minimiser
``dem_fire``, stopped on max |F_i| < ``force_tolerance`` and the Z criterion).
Measured (N = 1000, seed 1): see the plugin README.
Staged: ``simulate`` generates the packing (and the cut-out) and writes the
packing files; ``analyse`` computes every statistic from the stored positions
(``frame analyse OUT --set rdf_r_max=4`` recomputes g(r) of a stored run);
``plot`` writes the figures and ``packing_stats.json``.

``dem.pressing`` — die pressing with the Coube law (thesis 3.2), SI input,
reduced run (see :mod:`frame_dem.pressing`). Staged: ``simulate`` keeps the
pressing observable; ``analyse`` converts to SI and compares with Storåkers
(3.12) from the end of rearrangement (``frame analyse OUT --set
rearrangement_fraction=0.2`` moves that end); ``plot`` writes the figure and
``pressing_series.json``.
"""

from __future__ import annotations

import json
import os
import sys
import time

import numpy as np

from frame import Box, Param, Result, RunData, Scene, Simulation, ValidationError, params
from frame.plotting import pyplot, save_figure

from . import extent
from .memory import DEMMemory
from .packing import ContactHistory, PackingLog, cut_out, generate_packing, write_packing
from .stats import contact_statistics, covered_fraction, packing_statistics, rdf_peaks


class PackingScene(DEMMemory, Scene):
    name = "dem.packing"
    description = "Random packing generator (fcc fill, Brownian gas, radius growth, contact formation)"
    units = "dem"
    parameters = [
        Param("n_particles", 4000, "", "number of particles (of the periodic block)", low=2, kind=int),
        Param("relative_density", 0.60, "", "requested relative density f", low=0.05, high=0.64),
        Param("periodic", True, "", "step 3 (contact formation) with periodic boundaries", kind=bool),
        params.seed(1, "random seed (lattice sites, random forces)"),
        params.steps("n_shake", 500, "step 1: Brownian steps of the halved-diameter gas", low=0),
        Param(
            "ds",
            1e-4,
            "R",
            "step 2: radius increment per step (halved at every stop); tested 5e-5..2.5e-4",
            low=0,
            low_inclusive=False,
            high=0.01,
        ),
        Param(
            "n_contact",
            10000,
            "",
            "step 3: contact-formation steps under (3.2) before the first convergence "
            "check; later checks after 2, 4, 8 ... times as many",
            low=1,
            kind=int,
        ),
        Param(
            "contact_tolerance",
            0.02,
            "contacts/particle",
            "step 3 has converged when the mean coordination Z "
            "(quenched) changes by at most this per doubling of the contact-formation steps",
            low=0,
            low_inclusive=False,
        ),
        Param(
            "n_contact_max",
            160000,
            "",
            "step 3: cap on its steps; a run that hits it says so (summary, stderr)",
            low=1,
            kind=int,
        ),
        Param(
            "step3",
            "damped",
            "",
            "step 3 method: damped dynamics with quenches, or the FIRE minimiser (dem_fire) of the energy of (3.2)",
            kind=str,
            choices=("damped", "fire"),
        ),
        Param(
            "force_tolerance",
            1.0,
            "eps/R",
            "step 3 with step3=fire: converged only when also max |F_i| is below this",
            low=0,
            low_inclusive=False,
        ),
        Param("shape", "block", "", "cut-out shape", kind=str, choices=("block", "sphere", "cylinder", "gear")),
        Param(
            "shape_size",
            0.9,
            "L/2",
            "radius of the cut-out (outer radius of the gear) in units of half the box",
            low=0.1,
            high=1.0,
        ),
        Param("n_bond", 1000, "", "steps of the non-periodic repeat of step 3 after a cut-out", low=0, kind=int),
        Param("rdf_r_max", 5.0, "R", "g(r) range (analysis only: frame analyse OUT --set rdf_r_max=4)", low=2.5),
    ]
    analysis_parameters = ("rdf_r_max",)
    # the scene tests' tiny run, with a cut-out so that the shape's analysis runs too
    smoke_slow = True  # its own test (test_packing_scene) runs the smoke size and checks the re-analysis
    smoke_overrides = {
        "n_particles": 300,
        "n_shake": 100,
        "n_contact": 500,
        "n_contact_max": 1000,
        "shape": "sphere",
        "n_bond": 200,
    }
    # the default preset caps step 3 at 40 000 steps (about a minute here; at f = 0.60 Z is then still rising,
    # which the summary and stderr say); paper: 10^5 particles, cap 640 000
    presets = {"default": {"n_contact_max": 40000}, "paper": {"n_particles": 100_000, "n_contact_max": 640000}}
    tradeoff_knobs = {
        "ds": "low",
        "n_contact": "high",
        "n_contact_max": "high",
        "contact_tolerance": "low",
        "n_particles": "high",
    }
    tradeoff_cost = "total_wall_seconds"  # the knobs set the work of one packing, not a rate
    term_kinds = ("dem_repulsion", "dem_contact")
    integrator_names = ("dem_overdamped", "dem_damped", "dem_grow", "dem_fire")

    def planned_steps(self) -> int:
        p = self.params  # upper bound: step 3 stops when Z has converged; growth steps not counted
        return p["n_shake"] + max(p["n_contact"], p["n_contact_max"]) + (p["n_bond"] if p["shape"] != "block" else 0)

    tradeoff_metrics = ("relative_density", "mean_coordination", "connected_fraction")

    size_parameters = ("n_particles",)

    def estimated_particles(self) -> int:
        """n_particles: the periodic block (a cut-out holds fewer)."""
        return int(self.params["n_particles"])

    def memory_extras(self) -> dict:
        """The fcc lattice the block is filled from (4 n_c^3 >= N sites: positions, the cell
        grid, the random choice's permutation, the copy; 80 B a site), and the analysis' pairs
        within rdf_r_max (indices, separation vectors and their temporaries: 96 B a pair)."""
        from frame.memory import term

        p = self.params
        n = int(p["n_particles"])
        nc = int(np.ceil((n / 4.0) ** (1.0 / 3.0) - 1e-9))
        sites = 4 * nc**3
        pairs = 0.5 * n * self.memory_neighbours_at(p["relative_density"], p["rdf_r_max"])
        return {
            "lattice": term(80 * sites, f"{sites:.3g} fcc sites x 80 B", ("n_particles",)),
            "rdf_pairs": term(96 * pairs, f"{pairs:.3g} pairs within rdf_r_max x 96 B", ("n_particles", "rdf_r_max")),
        }

    @classmethod
    def check(cls, p):
        if p["shape"] != "block" and not p["periodic"]:
            raise ValidationError("dem.packing: cut-out shapes are cut from a periodic block (set periodic=True)")

    def simulate(self, out, progress) -> RunData:
        """Steps 1-3 of the generator (thesis 3.1), then the cut-out and its bonding step;
        writes the packings (``packing.h5``/``.txt``, ``<shape>.h5``/``.txt``) and keeps
        positions, radii, box, the Z history of step 3 and the generator's log."""
        p = self.params
        log = PackingLog()
        hist = ContactHistory()
        if progress:
            hist.report = self._report_contacts
        t0 = time.perf_counter()
        pos, rad, box = generate_packing(
            p["n_particles"],
            p["relative_density"],
            seed=p["seed"],
            periodic=p["periodic"],
            n_shake=p["n_shake"],
            ds=p["ds"],
            n_contact=p["n_contact"],
            log=log,
            contact_tolerance=p["contact_tolerance"],
            n_contact_max=p["n_contact_max"],
            contact_history=hist,
            backend=self.backend,
            step3=p["step3"],
            force_tolerance=p["force_tolerance"],
        )
        wall = time.perf_counter() - t0
        if not hist.converged:
            self._warn_cap(hist)
        data = RunData(meta={"contact_converged": hist.converged})
        _keep_packing(data, "packing", pos, rad, box)
        data.arrays["contacts/steps"] = np.asarray(hist.steps, dtype=np.int64)
        data.arrays["contacts/z"] = np.asarray(hist.z, dtype=float)
        data.arrays["contacts/connected"] = np.asarray(hist.connected, dtype=float)
        if out:
            data.files.update(write_packing(out, pos, rad, box, contact_statistics(pos, rad, box, volume=box.volume)))
        if p["shape"] != "block":
            L = float(box.lengths[0])
            size = p["shape_size"] * 0.5 * L
            sp, sr = cut_out(pos, rad, box, p["shape"], size, height=0.9 * L, n_bond=p["n_bond"], backend=self.backend)
            free = Box(box.lengths, [False] * 3)
            _keep_packing(data, "shape", sp, sr, free)
            if out:
                data.files.update(write_packing(out, sp, sr, free, contact_statistics(sp, sr, None), stem=p["shape"]))
        data.meta["log"] = dict(log.__dict__)
        steps = sum(log.steps.values())
        data.performance["generation"] = {
            "wall_seconds": wall,
            "steps": steps,
            "stage_wall_seconds": log.wall,
            "backoffs": log.backoffs,
            "particle_steps_per_second": len(pos) * steps / wall if wall > 0 else None,
        }
        return data

    def _report_contacts(self, h):
        """Progress line after each convergence check of step 3."""
        dz = f", change {h.z[-1] - h.z[-2]:+.4f}" if len(h.z) > 1 else ""
        print(
            f"dem.packing step 3: {h.steps[-1]} steps, Z = {h.z[-1]:.4f}{dz} "
            f"(tolerance {self.params['contact_tolerance']:g} per doubling), connected {h.connected[-1]:.3f}",
            file=sys.stderr,
        )

    def _warn_cap(self, hist):
        """Say on stderr that the step cap, not the criterion, ended step 3."""
        p = self.params
        dz = abs(hist.z[-1] - hist.z[-2]) if len(hist.z) > 1 else float("nan")
        print(
            f"dem.packing: warning: contact formation hit its cap of {p['n_contact_max']} steps before Z "
            f"converged (last change {dz:.4f} > tolerance {p['contact_tolerance']:g}, Z = {hist.z[-1]:.3f}); "
            f"raise n_contact_max or the tolerance",
            file=sys.stderr,
        )

    @classmethod
    def analyse(cls, params, data) -> dict:
        """Relative density, Z, p(Z), connected fraction, overlap, g(r) and its peaks (up to
        ``rdf_r_max``), the Monte Carlo covered fraction and the step-3 history of the
        stored packing; the same of the cut-out shape."""
        pos, rad, box = _stored_packing(data, "packing")
        r_max = min(params["rdf_r_max"], 0.499 * float(box.lengths.min()))
        st = packing_statistics(pos, rad, box, volume=box.volume, rdf_r_max=r_max)
        res = _block_results(st)
        res.update(_contact_results(params, data))
        if box.periodic.all():
            res.update(_periodic_results(params, st, pos, rad, box))
        if "shape/positions" in data.arrays:
            sp, sr, _ = _stored_packing(data, "shape")
            res.update(_shape_results(params, sp, sr))
        return res

    @classmethod
    def plot(cls, params, data, results, out):
        """``packing.png`` (p(Z), g(r), Z of step 3), ``shape.png`` (a slice of the cut-out
        coloured by Z) and ``packing_stats.json`` (p(Z), g(r), the generator's log)."""
        plt = pyplot()

        fig, ax = plt.subplots(1, 3, figsize=(15, 4))
        pz = results["p_z"].value
        ax[0].bar(np.arange(len(pz)), pz)
        ax[0].set_xlabel("Z")
        ax[0].set_ylabel("p(Z)")
        ax[0].set_title(f"f = {results['relative_density'].value:.3f}, <Z> = {results['mean_coordination'].value:.2f}")
        if "rdf" in results:
            ax[1].plot(results["rdf_r"].value, results["rdf"].value)
            for x in (2.0, 2 * np.sqrt(3), 4.0):
                ax[1].axvline(x, color="k", lw=0.5, ls=":")
            ax[1].set_xlabel("r [R]")
            ax[1].set_ylabel("g(r)")
            ax[1].set_ylim(0, 6)
        zs, zz = results["contact_z_steps"].value, results["contact_z_history"].value
        if len(zz):
            ax[2].plot(zs, zz, "o-")
            ax[2].set_xscale("log")  # the checks are a doubling apart
        ax[2].set_xlabel("contact-formation steps")
        ax[2].set_ylabel("Z (quenched)")
        conv = "converged" if results["contact_converged"].value else "cap reached (not converged)"
        ax[2].set_title(f"step 3: {conv}, tol {params['contact_tolerance']:g}")
        path = save_figure(fig, out, "packing.png")
        files = {"plot": path, "stats": _write_stats(out, data, results)}
        if "shape/positions" in data.arrays:
            files["shape_plot"] = _plot_shape(params, data, out)
        return files


def _keep_packing(data, key, pos, rad, box):
    """Positions, radii and box of a packing in the run data under ``key/``."""
    data.arrays[f"{key}/positions"] = np.asarray(pos, float)
    data.arrays[f"{key}/radius"] = np.asarray(rad, float)
    data.arrays[f"{key}/box_lengths"] = np.asarray(box.lengths, float)
    data.arrays[f"{key}/box_periodic"] = np.asarray(box.periodic, bool)


def _stored_packing(data, key):
    """(positions, radii, Box) kept by :func:`_keep_packing`."""
    g = data.group(key)
    return g["positions"], g["radius"], Box(g["box_lengths"], g["box_periodic"])


def _block_results(st) -> dict:
    """Density, Z, p(Z), connectivity and overlap of the block (contacts r < 2.001 R)
    from :func:`frame_dem.stats.packing_statistics`."""
    return {
        "n_particles": Result(st["n_particles"]),
        "relative_density": Result(st["relative_density"], None, "", "N 4/3 pi R^3 / V"),
        "mean_coordination": Result(st["mean_coordination"], None, "", "contacts r < 2.001 R"),
        "connected_fraction": Result(st["connected_fraction"], None, "", "largest contact cluster / N"),
        "p_z": Result(st["p_z"], None, "", "p(Z), Z = 0..14"),
        "max_overlap": Result(st["max_overlap"], None, "R", "2R - min r"),
    }


def _contact_results(p, data) -> dict:
    """Convergence of step 3: Z after each check, steps, whether the criterion was met."""
    converged = bool(data.meta["contact_converged"])
    c = data.group("contacts")
    return {
        "contact_converged": Result(
            converged,
            None,
            "",
            f"Z changed by <= {p['contact_tolerance']:g} between the last two checks"
            if converged
            else "the step cap ended contact formation",
        ),
        "contact_steps": Result(
            int(data.meta["log"]["steps"].get("contacts", 0)), None, "steps", "step 3, phase A in all"
        ),
        "contact_z_history": Result(np.asarray(c["z"]), None, "", "Z of the quenched packing at each check"),
        "contact_z_steps": Result(np.asarray(c["steps"]), None, "steps", "phase-A steps before each check"),
    }


def _periodic_results(p, st, pos, rad, box) -> dict:
    """Monte Carlo covered fraction, g(r) and its peaks (periodic block only)."""
    f, e = covered_fraction(pos, rad, box, seed=p["seed"])
    res = {
        "relative_density_sampled": Result(f, e, "", "Monte Carlo covered fraction"),
        "rdf_r": Result(st["rdf_r"], None, "R"),
        "rdf": Result(st["rdf"], None, ""),
    }
    pk = rdf_peaks(st["rdf_r"], st["rdf"], counts=st["rdf_counts"])
    for k, v in pk.items():
        res[f"rdf_peak_{k}"] = Result(v, None, "R")
    return res


def _shape_results(p, sp, sr) -> dict:
    """Size, Z and connectivity of the cut-out, and the volume measure of its centres."""
    sst = contact_statistics(sp, sr, None)
    vshape = "sphere" if p["shape"] == "sphere" else "cylinder"
    return {
        "shape_n_particles": Result(len(sp)),
        "shape_mean_coordination": Result(sst["mean_coordination"]),
        "shape_connected_fraction": Result(sst["connected_fraction"]),
        "shape_volume_extent": Result(
            extent.volume(sp, vshape), None, "R^3", f"{vshape} volume measure of the centres"
        ),
    }


def _write_stats(out, data, results) -> str:
    """``packing_stats.json``: p(Z), g(r) (empty for a non-periodic block) and the generator's log."""
    path = os.path.join(out, "packing_stats.json")
    with open(path, "w") as fh:
        json.dump(
            {
                "p_z": np.asarray(results["p_z"].value).tolist(),
                "rdf_r": np.asarray(results["rdf_r"].value if "rdf" in results else []).tolist(),
                "rdf": np.asarray(results["rdf"].value if "rdf" in results else []).tolist(),
                "log": data.meta["log"],
            },
            fh,
            indent=1,
        )
    return path


def _plot_shape(p, data, out) -> str:
    """``shape.png``: the slice |z| < 2R through the cut-out, coloured by Z."""
    plt = pyplot()

    sp, sr, _ = _stored_packing(data, "shape")
    z = contact_statistics(sp, sr, None)["z"]
    fig, ax = plt.subplots(figsize=(5, 5))
    c = sp.mean(0)
    sl = np.abs(sp[:, 2] - c[2]) < 2.0
    sc = ax.scatter(sp[sl, 0], sp[sl, 1], c=z[sl], s=12, cmap="viridis", vmin=0, vmax=10)
    fig.colorbar(sc, label="Z")
    ax.set_aspect("equal")
    ax.set_title(f"{p['shape']}: slice |z|<2R")
    path = save_figure(fig, out, "shape.png", tight=False)
    return path


class PressingScene(DEMMemory, Scene):
    name = "dem.pressing"
    description = "Die pressing of a random packing: Coube contact law with history, pressure-driven punch"
    units = "dem"
    parameters = [
        Param("n_particles", 3000, "", "about this many particles in the die", low=20, kind=int),
        Param("relative_density", 0.45, "", "initial relative density of the packing", low=0.05, high=0.64),
        Param("radius", 50e-6, "m", "particle radius R", low=0, low_inclusive=False),
        Param("sigma_n", 600e6, "Pa", "yield stress sigma_N of the Coube law", low=0, low_inclusive=False),
        Param("pressure", 370e6, "Pa", "pressure on the top punch", low=0, low_inclusive=False),
        Param("solid_density", 7800.0, "kg/m^3", "density of the particle material", low=0, low_inclusive=False),
        Param("damping", 1.0, "sqrt(m sigma_N R)", "normal damping C (3.5), also at the walls", low=0),
        Param(
            "dt", 0.02, "t0", "time step in t0 = sqrt(m/(sigma_N R)); tested 0.005..0.05", low=0, low_inclusive=False
        ),
        Param(
            "punch_speed",
            0.01,
            "c",
            "punch speed limit in units of the sound speed c = 2 sqrt(k_L) R/t0",
            low=0,
            low_inclusive=False,
            high=1.0,
        ),
        Param("max_time", 3000.0, "t0", "longest simulated time", low=0, low_inclusive=False),
        Param("equilibrium_tolerance", 2e-3, "", "stop when |v_punch| < tol v_max (quasi-static equilibrium)", low=0),
        params.sample_every(100, "observable interval [steps]"),
        params.frame_every(2000, "trajectory interval [steps]"),
        params.steps("n_contact", 2000, "contact-formation steps of the initial packing", low=0),
        params.seed(1, "random seed of the packing"),
        Param(
            "rearrangement_fraction",
            0.05,
            "",
            "rearrangement ends at the first sample with relative density >= 0.64 or sigma_zz >= this "
            "fraction of the punch pressure: D0, Z and the strain origin of (3.12) (analysis only)",
            low=0,
            low_inclusive=False,
            high=1.0,
        ),
    ]
    analysis_parameters = ("rearrangement_fraction",)
    # the resume test's run (150 particles, 30 t0)
    smoke_slow = True  # its own test (test_pressing_scene) runs the smoke size and checks the re-analysis
    smoke_overrides = {"n_particles": 150, "n_contact": 200, "max_time": 30.0, "sample_every": 20, "frame_every": 200}
    presets = {"default": {}, "paper": {"n_particles": 38000}}
    tradeoff_knobs = {"dt": "low", "damping": "high", "punch_speed": "low"}
    term_kinds = ("dem_repulsion", "dem_contact", "dem_coube", "dem_die")
    integrator_names = ("dem_overdamped", "dem_damped", "dem_grow", "dem_pressing")

    size_parameters = ("n_particles",)

    def estimated_particles(self) -> int:
        """The periodic block the die is cut from (:func:`frame_dem.pressing.die_block`)."""
        from .pressing import die_block

        p = self.params
        return die_block(p["n_particles"], p["relative_density"])[0]

    def memory_relative_density(self) -> float:
        """Pressing compacts the die towards full density: neighbours counted at 0.9."""
        return 0.9

    def planned_steps(self) -> int:
        p = self.params
        return int(np.ceil(p["max_time"] / p["dt"]))  # upper bound: the run stops at equilibrium

    tradeoff_metrics = ("final_relative_density", "final_mean_coordination", "axial_to_radial_stress_ratio")

    def simulate(self, out, progress) -> RunData:
        """The die packing, then pressing under the Coube law (3.3-3.5) until the punch is
        at quasi-static equilibrium; keeps the pressing observable (its time series and
        last configuration), the particle count and the simulated time."""
        from .observables import PressingObservable
        from .pressing import die_packing, pressing_model, sound_speed_reduced

        p = self.params
        t0 = time.perf_counter()
        pos, rad, r_die, h0 = die_packing(
            p["n_particles"], p["relative_density"], seed=p["seed"], n_contact=p["n_contact"], backend=self.backend
        )
        t_pack = time.perf_counter() - t0
        v_max = p["punch_speed"] * sound_speed_reduced()
        system, ff, integ = pressing_model(
            pos, rad, r_die, h0, p["pressure"] / p["sigma_n"], v_max, p["dt"], damping=p["damping"]
        )
        obs = PressingObservable(every=p["sample_every"])
        traj = os.path.join(out, "trajectory.h5") if out else None
        sim = Simulation(
            system,
            ff,
            integ,
            backend=self.make_backend(),
            observables=[obs],
            trajectory=traj,
            trajectory_every=p["frame_every"],
            progress=progress,
            parameters=dict(p),
            label="dem.pressing",
        )
        n_max = int(np.ceil(p["max_time"] / p["dt"]))

        def settled(s):  # quasi-static equilibrium of the punch, checked every 20 samples
            v = abs(float(s.engine.provide("punch_velocity")))
            return v < p["equilibrium_tolerance"] * v_max and obs.array("relative_density")[-1] > 0.64

        try:
            sim.run_until(settled, n_max, every=20 * p["sample_every"])
        finally:
            sim.close()
        data = RunData(meta={"n_particles": system.n, "reduced_time": sim.engine.time, "die_radius": r_die})
        data.add_observable(obs)
        data.performance = {"packing_wall_seconds": t_pack, "production": sim.performance()}
        if traj:
            data.files["trajectory"] = traj
        return data

    @classmethod
    def analyse(cls, params, data) -> dict:
        """Final density, Z and stresses (3.8-3.10) in Pa, their ratio, and the comparison
        with Storåkers (3.12) from the end of rearrangement (``rearrangement_fraction``)."""
        from .pressing import ReducedUnits

        p = params
        units = ReducedUnits(p["radius"], p["sigma_n"], p["solid_density"])
        S = units.stress
        res = data.observable("dem_pressing").results()
        c = _compaction(p, data)
        for k in ("final_sigma_zz", "final_sigma_rr", "final_sigma_rz", "final_punch_pressure"):
            res[k] = Result(res[k].value * S, None, "Pa")
        res["storakers_sigma_zz"] = Result(float(c["sigma_zz"][-1]) * S, None, "Pa", "(3.12) at the end")
        res["storakers_sigma_rr"] = Result(float(c["sigma_rr"][-1]) * S, None, "Pa", "(3.12) at the end")
        res["storakers_axial_to_radial_ratio"] = Result(3.0, None, "", "(3.12) with only eps_zz != 0")
        res["rearrangement_end_density"] = Result(c["d0"], None, "", "D0 of (3.12)")
        res["rearrangement_end_coordination"] = Result(c["z0"], None, "", "Z of (3.12)")
        res["final_log_strain"] = Result(float(c["eps_total"][-1]), None, "", "(3.11) from extent (3.26)")
        res["n_particles"] = Result(data.meta["n_particles"])
        res["simulated_time"] = Result(data.meta["reduced_time"] * units.time, None, "s")
        res["time_unit"] = Result(units.time, None, "s", "t0 = sqrt(m/(sigma_N R))")
        res["applied_pressure"] = Result(p["pressure"], None, "Pa")
        return res

    @classmethod
    def plot(cls, params, data, results, out):
        """``pressing.png`` (stress-strain against (3.12), density; the final slice coloured
        by Z) and ``pressing_series.json`` (the series and the Storåkers curves)."""
        plt = pyplot()

        from .pressing import ReducedUnits

        obs = data.observable("dem_pressing")
        c = _compaction(params, data)
        S = ReducedUnits(params["radius"], params["sigma_n"], params["solid_density"]).stress / 1e6
        fig, ax = plt.subplots(1, 2, figsize=(11, 4))
        e = c["eps_total"]
        ax[0].plot(e, obs.array("sigma_zz") * S, label="sim sigma_zz")
        ax[0].plot(e, obs.array("sigma_rr") * S, label="sim sigma_rr")
        ax[0].plot(e, c["sigma_zz"] * S, "--", label="Storakers sigma_zz")
        ax[0].plot(e, c["sigma_rr"] * S, "--", label="Storakers sigma_rr")
        ax[0].set_xlabel("log strain |ln(L/L0)| (3.11)")
        ax[0].set_ylabel("stress [MPa]")
        ax[0].legend()
        ax2 = ax[0].twinx()
        ax2.plot(e, obs.array("relative_density"), "k:", lw=1)
        ax2.set_ylabel("relative density")
        pos, z = obs.last_positions, obs.last_z
        sl = np.abs(pos[:, 1]) < 2.0
        sc = ax[1].scatter(pos[sl, 0], pos[sl, 2], c=z[sl], s=10, cmap="viridis", vmin=0, vmax=12)
        fig.colorbar(sc, ax=ax[1], label="Z")
        ax[1].set_aspect("equal")
        ax[1].set_xlabel("x [R]")
        ax[1].set_ylabel("z [R]")
        ax[1].set_title(
            f"final slice |y| < 2R, ratio sigma_zz/sigma_rr = {results['axial_to_radial_stress_ratio'].value:.2f}"
        )
        path = save_figure(fig, out, "pressing.png")
        return {"plot": path, "series": _write_series(out, obs, c)}


#: the pressing series written to ``pressing_series.json``
PRESSING_SERIES = (
    "relative_density",
    "sigma_zz",
    "sigma_rr",
    "sigma_rz",
    "mean_coordination",
    "extent_z",
    "punch_pressure",
)


def _compaction(p, data) -> dict:
    """:func:`frame_dem.pressing.storakers_comparison` of the stored pressing series."""
    from .pressing import storakers_comparison

    a = data.observable("dem_pressing").array
    return storakers_comparison(
        a("relative_density"),
        a("sigma_zz"),
        a("mean_coordination"),
        a("extent_z"),
        p["pressure"] / p["sigma_n"],
        fraction=p["rearrangement_fraction"],
    )


def _write_series(out, obs, c) -> str:
    """``pressing_series.json``: the series (reduced units), the strain from the start and
    the Storåkers stresses (3.12) with sigma_N = 1, the index where rearrangement ends."""
    series = {k: obs.array(k) for k in PRESSING_SERIES}
    series["eps"] = c["eps_total"]
    series["storakers_zz"] = c["sigma_zz"]
    series["storakers_rr"] = c["sigma_rr"]
    series["k_end"] = c["k_end"]
    path = os.path.join(out, "pressing_series.json")
    with open(path, "w") as fh:
        json.dump({k: np.asarray(v).tolist() for k, v in series.items()}, fh)
    return path
