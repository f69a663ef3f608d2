"""Scenes ``mdpd.young`` and ``mdpd.meniscus``: the static contact angle θ₀ of the
MDPD wall model two ways (thesis 4.2, spec/mdpd.md sections 3–4), reduced units.

Both start from a periodic liquid equilibrated at ρ, cut tethered (thermally
rough, k_s) walls from it (4.13), push back liquid that enters a wall beyond d
(4.14, k = B) and relax ``n_relax`` steps before sampling.

``mdpd.young`` — a liquid film on the lower wall, vapour against the upper:
three planar interfaces in one box (lower wall | liquid | vapour | upper wall).
With Γ(a, b) = ∫_a^b (p_N − p_T) dz of the binned pressure tensor (kinetic +
pair virials + the tethers' and the confinement's virial; the latter is the
external-potential term φ of (4.16)):

    γ_sl = Γ(0, z_l),   γ_lv = Γ(z_l, z_v),   γ_sv = Γ(z_v, L_z)

with z_l, z_v the middles of the liquid film and of the vapour gap. γ_sl and
γ_sv each include the tension γ₀ of the wall's outer face (against vacuum at the
box edge) and the solid's own stress; the two walls are cut alike, so γ₀ cancels
in γ_sv − γ_sl and Young (4.17) gives cos θ₀ = (γ_sv − γ_sl)/γ_lv.

``mdpd.meniscus`` — liquid between the walls (gap = 2 |z_int|), closed at x = 0 by
a piston of tethered wall particles, open to vacuum at the other end (periodic
in x and y: the vacuum reaches the piston's back). The time-averaged liquid
density in slices parallel to x, each slice's interface at half the bulk
density, a circle fitted to the interface points more than ``exclude`` from the
walls (the mixing region), θ₀ where the circle meets z_int (Fig. 4.4); the
error from the spread of the fits to block-averaged maps.
"""

from __future__ import annotations

import os
import sys

import numpy as np

from frame import ForceField, Param, Result, RunData, Simulation, ValidationError, block_average, params
from frame.plotting import pyplot, save_figure

from .constants import COEX_PRESSURE, ETA, SIGMA
from .observables import DensityMap, Profile
from .scenes import COMMON, MDPDScene
from .terms import mdpd_term
from .walls import confinement_term, cut_walls, restart_clock, select, tether_extension, tether_particles, tether_term
from .wetting import circle_contact_angle, fit_circle, interface_positions, young_angle

WALL_PARAMS = [
    Param("rho", 6.0, "r_c^-3", "liquid (and wall) number density", low=0, low_inclusive=False),
    Param("wall", 2.0, "r_c", "wall thickness", low=1.0),
    Param("A_sl", -35.0, "k_BT/r_c", "solid-liquid attraction (-40 complete wetting; -37.5, -35, -32.5 partial)"),
    Param(
        "k_s", 3.0, "k_BT/r_c^2", "tether stiffness (3.0 partial, 12.5 complete wetting)", low=0, low_inclusive=False
    ),
    Param("d", 0.25, "r_c", "depth of the liquid push-back inside the walls (4.14)", low=0),
    Param(
        "max_tether_extension",
        0.0,
        "r_c",
        "stop when a wall particle is farther than this from its tether "
        "point (k_s too small for the walls to hold), about the mean lag of its wall; 0 = 8 sqrt(kT/k_s), eight "
        "thermal widths (a driven wall also deforms by drag/k_s where the liquid touches it)",
        low=0,
    ),
    params.steps("n_equil", 1000, "steps of the periodic liquid before the cut", low=0),
    params.steps("n_relax", 1000, "steps after the cut before sampling", low=0),
]


class WettingScene(MDPDScene):
    """Shared parts of the static-wetting scenes: the wall force field, the
    relaxation with its checks, the sampling run."""

    @classmethod
    def check_walls(cls, params):
        """Refuse tethers so soft that a wall particle's thermal excursion
        √(k_BT/k_s) per direction exceeds half the wall thickness: such walls do
        not keep their particles in place."""
        lo = 4.0 * params["kT"] / params["wall"] ** 2
        if params["k_s"] < lo:
            raise ValidationError(
                f"{cls.name}: k_s = {params['k_s']:g} is too soft for walls {params['wall']:g} r_c "
                f"thick (thermal excursion sqrt(kT/k_s) = {np.sqrt(params['kT'] / params['k_s']):.2f}"
                f" r_c > half the wall): use k_s >= {lo:.3g} (3.0 partial, 12.5 complete wetting)"
            )

    term_kinds = ("mdpd", "mdpd_tether", "mdpd_wall_confinement")
    tradeoff_knobs = {"dt": "low", "skin": "low", "n_steps": "high"}

    def forcefield(self, L_z, extra=()):
        p = self.params
        lo, hi = p["wall"], L_z - p["wall"]
        return ForceField(
            [
                mdpd_term(
                    A=p["A"],
                    B=p["B"],
                    r_d=p["r_d"],
                    kernel=p["kernel"],
                    force_weight=p["force_weight"],
                    types=("A", "S"),
                    pairs={("A", "S"): p["A_sl"]},
                ),
                confinement_term(lo, hi, d=p["d"], k=p["B"], name="confinement_z"),
                tether_term(k_s=p["k_s"]),
                *extra,
            ]
        )

    def check_tethers(self, system, when):
        p = self.params
        ext = tether_extension(system)
        bound = p["max_tether_extension"] or 8.0 * np.sqrt(p["kT"] / p["k_s"])
        if ext > bound:
            raise RuntimeError(
                f"{self.name}: {when}, a wall particle is {ext:.2f} r_c from its tether point "
                f"(max_tether_extension = {bound:.3g}): k_s = {p['k_s']:g} is too "
                f"small for the walls to hold at A_sl = {p['A_sl']:g}; raise k_s (12.5 for complete "
                f"wetting)"
            )
        return ext

    def relax(self, system, ff, progress, perf):
        p = self.params
        sim = Simulation(
            system,
            ff,
            self.integrator(seed_offset=10),
            backend=self.make_backend(),
            progress=progress,
            label=f"{self.name} relax",
        )
        sim.run(p["n_relax"])
        perf["relax"] = sim.performance()
        s = restart_clock(sim.to_system())
        self.check_tethers(s, f"after the {p['n_relax']} relaxation steps")
        return s

    def sample(self, system, ff, obs, out, progress, perf):
        p = self.params
        traj = os.path.join(out, "trajectory.h5") if out else None
        sim = Simulation(
            system,
            ff,
            self.integrator(seed_offset=20),
            backend=self.make_backend(),
            observables=obs,
            trajectory=traj,
            trajectory_every=p["frame_every"],
            progress=progress,
            parameters=dict(p),
            label=f"{self.name} sample",
        )
        try:
            sim.run(p["n_steps"])
        finally:
            sim.close()
        perf["sample"] = sim.performance()
        ext = self.check_tethers(sim.to_system(), "at the end of the sampling run")
        return sim, traj, ext


# ----------------------------------------------------------------------- young
class MDPDYoung(WettingScene):
    """θ₀ by Young's equation (4.17) from the tensions of three planar interfaces
    in one box: lower wall | liquid film | vapour | upper wall (see the module
    docstring for the integrals and what γ_sl, γ_sv include)."""

    name = "mdpd.young"
    description = "MDPD static contact angle by Young: gamma_sv, gamma_sl, gamma_lv from pressure-tensor profiles"
    parameters = (
        WALL_PARAMS
        + [
            Param("L_x", 6.0, "r_c", "box edge along x", low=2.0),
            Param("L_y", 6.0, "r_c", "box edge along y", low=2.0),
            Param("film", 7.0, "r_c", "liquid film thickness on the lower wall", low=3.0),
            Param("gap", 7.0, "r_c", "vapour gap between the film and the upper wall", low=3.0),
            params.steps("n_steps", 5000, "sampled steps", low=10),
            Param("bins", 144, "", "pressure-tensor bins across the box", low=8, kind=int),
        ]
        + COMMON
    )
    presets = {
        "default": {},
        "paper": {"L_x": 20.0, "L_y": 12.0, "film": 10.0, "gap": 10.0, "n_equil": 5000, "n_steps": 40000, "bins": 300},
    }
    tradeoff_metrics = ("contact_angle", "gamma_lv")
    smoke_slow = True  # its own test (the young_run fixture) runs the smoke size and checks the re-analysis
    smoke_overrides = {
        "L_x": 5.0,
        "L_y": 5.0,
        "film": 6.0,
        "gap": 6.0,
        "n_warm": 20,
        "n_equil": 150,
        "n_relax": 100,
        "n_steps": 600,
        "bins": 64,
        "frame_every": 300,
    }

    @classmethod
    def check(cls, params):
        cls.check_walls(params)

    def planned_steps(self) -> int:
        p = self.params
        return p["n_warm"] + p["n_equil"] + p["n_relax"] + p["n_steps"]

    def L_z(self):
        return young_L_z(self.params)

    size_parameters = ("L_x", "L_y", "film", "gap", "wall", "rho")

    def memory_box(self):
        p = self.params
        return [p["L_x"], p["L_y"], self.L_z()]

    def memory_extras(self) -> dict:
        """The stress and the liquid profiles."""
        return {"profiles": self.profile_term(self.params["bins"], copies=2)}

    def build(self, progress, perf):
        p = self.params
        L = np.array([p["L_x"], p["L_y"], self.L_z()])
        n = int(round(p["rho"] * L.prod()))
        liquid = self.equilibrate(
            self.random_system(L, n), ForceField([self.term()]), progress, perf, "young liquid", p["n_equil"]
        )
        s = cut_walls(liquid, p["wall"], L[2] - p["wall"])
        liq = np.zeros(s.n, bool)
        liq[s.group("liquid")] = True
        return select(s, ~(liq & (s.positions[:, 2] > p["wall"] + p["film"])))

    def simulate(self, out, progress) -> RunData:
        """Film on the lower wall, relaxed (stops when the liquid leaves the wall or a
        tether overstretches), then sampled: the stress and the liquid profiles."""
        p = self.params
        data = RunData()
        perf = data.performance
        ff = self.forcefield(self.L_z())
        s = self.relax(self.build(progress, perf), ff, progress, perf)
        self.check_film(s)
        stress = Profile(every=p["sample_every"], axis="z", bins=p["bins"], pressure=True, name="stress")
        dens = Profile(every=p["sample_every"], axis="z", bins=p["bins"], group="liquid", name="liquid")
        sim, traj, ext = self.sample(s, ff, [stress, dens], out, progress, perf)
        data.add_observable(stress, "stress")
        data.add_observable(dens, "liquid")
        data.meta.update({"max_tether_extension": ext, "n_particles": s.n})
        if traj:
            data.files["trajectory"] = traj
        return data

    @classmethod
    def profiles(cls, data) -> dict:
        """The results of the stress and the liquid profiles, rebuilt from the data."""
        return {**data.observable("stress").results(), **data.observable("liquid").results()}

    @classmethod
    def analyse(cls, params, data) -> dict:
        """γ_sl, γ_lv, γ_sv (:func:`young_tensions`), θ₀ by Young (4.17), the film's
        temperature and the normal pressure between the walls."""
        p = params
        stress = data.observable("stress")
        r = cls.profiles(data)
        z = r["stress_z"].value
        res = young_tensions(p, z, stress.array("p_normal"), stress.array("p_tangential"), r["liquid_density"].value)
        res.update(young_results(res))
        res.update(young_fluid_checks(p, r, z, res))
        res["film_pressure"] = film_pressure(p, z, stress, res["film_surface"].value)
        ext = data.meta["max_tether_extension"]
        res["max_tether_extension"] = Result(ext, None, "r_c", "largest wall-particle distance from its tether point")
        res["n_particles"] = Result(data.meta["n_particles"])
        return res

    def check_film(self, s):
        """The liquid must stay a film on the lower wall (A_sl in the partial- or
        complete-wetting range): stop when the liquid density in the first r_c
        above the wall is below half the film's."""
        p = self.params
        z = s.positions[s.group("liquid"), 2]
        area = p["L_x"] * p["L_y"]
        lo = p["wall"]
        near = np.count_nonzero((z > lo) & (z < lo + 1.0)) / area
        mid = np.count_nonzero(np.abs(z - (lo + 0.5 * p["film"])) < 1.0) / (2 * area)
        if near < 0.5 * mid:
            raise RuntimeError(
                f"mdpd.young: after the relaxation the liquid has left the lower wall (density "
                f"{near:.2f} in the first r_c against {mid:.2f} in the film): A_sl = {p['A_sl']:g} "
                f"is outside the range where the liquid stays on the wall"
            )

    @classmethod
    def plot(cls, params, data, results, out):
        plt = pyplot()

        p = params
        r = cls.profiles(data)
        z, rho = r["stress_z"].value, r["liquid_density"].value
        pn, pt = r["stress_p_normal"].value, r["stress_p_tangential"].value
        fig, ax = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
        ax[0].plot(z, rho, "-", label="liquid density")
        ax[0].set_ylabel("density [r_c^-3]")
        ax[1].plot(z, pn, "-", label="p_N")
        ax[1].plot(z, pt, "-", label="p_T")
        ax[1].plot(z, pn - pt, "-", label="p_N - p_T")
        ax[1].set_ylabel("pressure [k_BT/r_c^3]")
        ax[1].set_xlabel("z [r_c]")
        for a in ax:
            for zz in (p["wall"], young_L_z(p) - p["wall"]):
                a.axvline(zz, color="k", lw=0.8)
            for zz in young_split(p, z, rho)[:3]:
                a.axvline(zz, color="k", lw=0.5, ls=":")
            a.legend()
        th = results["contact_angle"]
        ax[0].set_title(
            f"A_sl = {p['A_sl']:g}: gamma_sv - gamma_sl = "
            f"{results['gamma_sv_minus_sl'].value:.2f} ± {results['gamma_sv_minus_sl'].error:.2f}, "
            f"gamma_lv = {results['gamma_lv'].value:.2f} ± {results['gamma_lv'].error:.2f}, "
            f"theta_0 = {th.value:.1f} ± {th.error:.1f} deg",
            fontsize=9,
        )
        path = save_figure(fig, out, "mdpd_young.png")
        return {"plot": path}


def young_L_z(p) -> float:
    """The box edge across the walls of ``mdpd.young``: two walls, the film and the gap."""
    return 2 * p["wall"] + p["film"] + p["gap"]


def young_split(p, z, rho_l):
    """(z_l, z_lv, z_v, half): the middle of the film, its surface (where the mean
    liquid profile falls to half its density), the middle of the vapour gap, and that
    half density."""
    lo, hi = p["wall"], young_L_z(p) - p["wall"]
    film = (z > lo + 1.0) & (z < lo + 0.5 * p["film"])
    half = 0.5 * float(np.mean(rho_l[film]))
    above = np.flatnonzero((z > lo + 1.0) & (rho_l < half))
    z_lv = float(z[above[0]]) if len(above) else lo + p["film"]
    return 0.5 * (lo + z_lv), z_lv, 0.5 * (z_lv + hi), half


def young_tensions(p, z, pn, pt, rho_l) -> dict:
    """γ_sl, γ_lv, γ_sv per sample from the anisotropy series (samples × bins of p_N,
    p_T), integrated Γ(a, b) = ∫ (p_N − p_T) dz split at the middles of the film and
    the vapour (:func:`young_split`), block-averaged."""
    dz = z[1] - z[0]
    z_l, z_lv, z_v, half = young_split(p, z, rho_l)
    a = (pn - pt) * dz
    g_sl = a[:, z < z_l].sum(1)
    g_lv = a[:, (z >= z_l) & (z < z_v)].sum(1)
    g_sv = a[:, z >= z_v].sum(1)
    out = {}
    for key, series, doc in (
        ("gamma_sl", g_sl, "int_0^z_l (p_N - p_T) dz: solid-liquid, with the outer face"),
        ("gamma_lv", g_lv, "int_z_l^z_v (p_N - p_T) dz: the film's free surface"),
        ("gamma_sv", g_sv, "int_z_v^L_z (p_N - p_T) dz: solid-vapour, with the outer face"),
        ("gamma_sv_minus_sl", g_sv - g_sl, "gamma_sv - gamma_sl (the outer faces cancel)"),
    ):
        m, e = block_average(series)
        if not e > 0:
            raise RuntimeError(f"mdpd.young: {key} has no error bar from {len(series)} samples; run more n_steps")
        out[key] = Result(float(m), float(e), "k_BT/r_c^2", doc)
    out["film_surface"] = Result(z_lv, dz, "r_c", "z where the liquid density falls to half the film's")
    out["liquid_density"] = Result(2 * half, None, "r_c^-3", "film density (lower half of the film)")
    return out


def young_fluid_checks(p, r, z, res) -> dict:
    """The film's density-weighted temperature and its deviation from kT, and the
    mean normal pressure between the walls (mechanical balance)."""
    lo, hi = p["wall"], young_L_z(p) - p["wall"]
    T, Te = r["liquid_temperature"].value, r["liquid_temperature"].error
    rho = r["liquid_density"].value
    inside = (z > lo + 0.5) & (z < res["film_surface"].value - 1.0) & np.isfinite(T)
    w = rho[inside]
    tl = float(np.sum(w * T[inside]) / np.sum(w))
    te = float(np.sqrt(np.sum((w * Te[inside]) ** 2)) / np.sum(w))
    pn, pne = r["stress_p_normal"].value, r["stress_p_normal"].error
    fluid = (z > lo + 1.0) & (z < hi - 1.0)
    return {
        "liquid_temperature": Result(tl, te, "k_BT", "density-weighted liquid temperature in the film"),
        "wall_temperature_deviation": Result(tl - p["kT"], te, "k_BT", "film temperature minus kT"),
        "normal_pressure_fluid": Result(
            float(np.mean(pn[fluid])),
            float(np.sqrt(np.mean(pne[fluid] ** 2) / fluid.sum())),
            "k_BT/r_c^3",
            "mean p_N between the walls (mechanical balance: uniform, about the vapour pressure)",
        ),
    }


def data_after(obs, p, skip_blocks) -> np.ndarray:
    """Mask of an observable's samples after the discarded block maps."""
    n = len(obs.steps)
    first = skip_blocks * p["block"]
    return np.arange(n) >= first


def angle_drift(thetas, per) -> Result:
    """Second half minus first half of a block series of angles [deg] (frame.stats'
    sign), its doc naming the steady start that frame.stats.steady_start finds
    (Chodera's rule, in sampled steps of ``per`` steps per block map): what to
    ``discard`` when the meniscus was still relaxing."""
    from frame.stats import drift_result, steady_start

    out = drift_result(thetas, "deg", "theta_0 by block map")
    k = steady_start(thetas)
    where = f"{k * per} sampled steps" if k < len(thetas) else "not steady within the run"
    out.doc += f"; steady from {where} (frame.stats.steady_start)"
    return out


def pressure_trace(prof, rows, bins):
    """Per sample, trace/3 of a Profile's pressure tensor averaged over ``bins`` (mask),
    for the samples ``rows`` (mask or slice)."""
    pn, pt = prof.array("p_normal")[rows][:, bins], prof.array("p_tangential")[rows][:, bins]
    return (pn.mean(1) + 2.0 * pt.mean(1)) / 3.0


def film_pressure(p, z, stress, surface) -> Result:
    """The liquid's pressure at coexistence: the trace of the pressure tensor in the
    film's interior (2 r_c from the wall and from the free surface), block-averaged
    over the samples; with the conservative virial it carries the thermostat's
    δt-dependent offset (the vapour's is 0)."""
    inside = (z > p["wall"] + 2.0) & (z < surface - 2.0)
    if inside.sum() < 1:
        return Result(float("nan"), None, "k_BT/r_c^3", "film too thin for an interior")
    return Result(
        *block_average(pressure_trace(stress, slice(None), inside)),
        "k_BT/r_c^3",
        "trace/3 of the pressure tensor in the film's interior (coexistence, this virial)",
    )


def young_results(res):
    g, gl = res["gamma_sv_minus_sl"], res["gamma_lv"]
    th, the, c, ce = young_angle(g.value, 0.0, gl.value, (g.error, 0.0, gl.error))
    return {
        "contact_angle": Result(
            th,
            the,
            "deg",
            "Young (4.17): cos theta_0 = (gamma_sv - gamma_sl)/gamma_lv; "
            "0 when the spreading coefficient is >= 0 (complete wetting)",
        ),
        "cos_contact_angle": Result(c, ce, "", "(gamma_sv - gamma_sl)/gamma_lv"),
        "spreading_coefficient": Result(
            g.value - gl.value,
            float(np.hypot(g.error, gl.error)),
            "k_BT/r_c^2",
            "gamma_sv - gamma_sl - gamma_lv (>= 0: complete wetting)",
        ),
    }


# -------------------------------------------------------------------- meniscus
class MDPDMeniscus(WettingScene):
    """θ₀ from the shape of a static meniscus (Fig. 4.4): liquid between two
    walls, closed by a piston at x = 0, open to vacuum (see the module docstring)."""

    name = "mdpd.meniscus"
    description = "MDPD static contact angle from a circle fit to a meniscus between two walls"
    parameters = (
        WALL_PARAMS
        + [
            Param("L_y", 4.0, "r_c", "box edge along y (translation invariant)", low=2.0),
            Param("gap", 8.0, "r_c", "distance between the nominal interfaces (2 |z_int|)", low=4.0),
            Param("piston", 2.0, "r_c", "piston thickness along x", low=1.0),
            Param("liquid", 8.0, "r_c", "length of the liquid column at the start", low=3.0),
            Param("vacuum", 8.0, "r_c", "length of the empty channel beyond the liquid", low=3.0),
            Param("dx", 0.25, "r_c", "density-map bin along x", low=0.05),
            Param("dz", 0.5, "r_c", "slice thickness across the channel", low=0.05),
            Param("exclude", 1.0, "r_c", "mixing region next to each wall left out of the circle fit", low=0),
            Param(
                "discard",
                0,
                "",
                "sampled steps left out of the averages at the start (the meniscus still relaxing: at b = 20 the "
                "viscous time b^2 rho/eta is about 30 000 steps); an analysis parameter",
                low=0,
                kind=int,
            ),
            Param(
                "block",
                50,
                "",
                "samples per block map (the error of theta_0 is the spread of block fits)",
                low=1,
                kind=int,
            ),
            params.steps("n_steps", 4000, "sampled steps", low=10),
        ]
        + COMMON
    )
    presets = {
        "default": {"n_relax": 5000},
        # the thesis' slit; its 5000 relaxation steps are far below the viscous time
        # b^2 rho/eta = 315 tau (31 500 steps) at b = 20: the angle still falls by 7-13 deg
        # over the next 25 000 steps, so the run samples 50 000 and the analysis
        # discards the first 25 000 (README, issue 33 item 1)
        "paper": {
            "L_y": 12.0,
            "gap": 20.0,
            "liquid": 20.0,
            "vacuum": 20.0,
            "n_equil": 5000,
            "n_relax": 5000,
            "n_steps": 50000,
            "discard": 25000,
        },
    }
    tradeoff_metrics = ("contact_angle",)
    #: read only by the analysis: the wall margin of the circle fit, the discarded start
    analysis_parameters = ("exclude", "discard")
    smoke_slow = True  # its own test (the meniscus_pair fixture) runs the smoke size and checks the re-analysis
    smoke_overrides = {
        "L_y": 3.0,
        "gap": 7.0,
        "liquid": 7.0,
        "vacuum": 6.0,
        "n_warm": 20,
        "n_equil": 150,
        "n_relax": 200,
        "n_steps": 1000,
        "block": 25,
        "frame_every": 500,
    }

    @classmethod
    def check(cls, params):
        cls.check_walls(params)
        if params["n_steps"] // params["sample_every"] < 2 * params["block"]:
            raise ValidationError(
                f"mdpd.meniscus: n_steps / sample_every = {params['n_steps'] // params['sample_every']}"
                f" samples make fewer than two blocks of {params['block']}: no error bar for "
                f"theta_0; raise n_steps or lower block"
            )
        if params["gap"] <= 2 * params["exclude"] + 1.0:
            raise ValidationError("mdpd.meniscus: the gap must exceed 2 exclude + 1 r_c (slices left to fit)")
        cls.check_discard(params)

    @classmethod
    def check_discard(cls, params):
        """``discard`` must leave at least two block maps of the planned run (before work)."""
        cls.discarded_blocks(params, params["n_steps"] // (params["block"] * params["sample_every"]))

    def planned_steps(self) -> int:
        p = self.params
        return p["n_warm"] + p["n_equil"] + p["n_relax"] + p["n_steps"]

    def lengths(self):
        return self.box(self.params)

    size_parameters = ("piston", "liquid", "vacuum", "gap", "wall", "L_y", "rho")
    #: fields of the density map: 1 (density), 3 with the velocity field
    map_fields = 1
    #: distance [r_c] from each wall of the column whose pressure the Laplace route reads
    column_margin = 2.0

    def memory_box(self):
        return self.lengths()

    def memory_extras(self) -> dict:
        """The block density maps of the sampled run."""
        from frame.memory import map_term

        p = self.params
        L = self.lengths()
        cells = int(round(L[0] / p["dx"])) * int(round(L[2] / p["dz"]))
        maps = p["n_steps"] // p["sample_every"] // p["block"]
        return {"maps": map_term(cells, maps, self.map_fields, ("dx", "dz", "block"), "raise dx, dz or block")}

    @classmethod
    def box(cls, p):
        """The box edges: piston, liquid column and vacuum along x; the gap and both walls along z."""
        return np.array([p["piston"] + p["liquid"] + p["vacuum"], p["L_y"], p["gap"] + 2 * p["wall"]])

    def wall_velocity(self):
        """Tether velocity of the channel walls (the piston never moves): static here."""
        return None

    def build(self, progress, perf):
        p = self.params
        L = self.lengths()
        n = int(round(p["rho"] * L.prod()))
        liquid = self.equilibrate(
            self.random_system(L, n), ForceField([self.term()]), progress, perf, "meniscus liquid", p["n_equil"]
        )
        s = cut_walls(liquid, p["wall"], L[2] - p["wall"], tether_velocity=self.wall_velocity())
        liq = np.zeros(s.n, bool)
        liq[s.group("liquid")] = True
        x = s.positions[:, 0]
        s = tether_particles(s, liq & (x < p["piston"]))
        liq = np.zeros(s.n, bool)
        liq[s.group("liquid")] = True
        return select(s, ~(liq & (s.positions[:, 0] >= p["piston"] + p["liquid"])))

    def simulate(self, out, progress) -> RunData:
        """Liquid column against the piston, relaxed, then sampled: block density maps."""
        p = self.params
        L = self.lengths()
        data = RunData()
        perf = data.performance
        piston = confinement_term(p["piston"], L[0] - p["d"], d=p["d"], k=p["B"], axis="x", name="confinement_x")
        ff = self.forcefield(L[2], extra=[piston])
        s = self.relax(self.build(progress, perf), ff, progress, perf)
        nx, nz = int(round(L[0] / p["dx"])), int(round(L[2] / p["dz"]))
        dmap = DensityMap(
            every=p["sample_every"],
            axes=("x", "z"),
            bins=(nx, nz),
            group="liquid",
            block=p["block"],
            region=(0.0, 0.5 * p["piston"]),
            name="map",
        )
        column = self.column_profile(p, L)
        sim, traj, ext = self.sample(s, ff, [dmap, column], out, progress, perf)
        data.add_observable(dmap, "map")
        data.add_observable(column, "column")
        data.meta.update({"max_tether_extension": ext, "n_particles": s.n, "n_liquid": len(s.group("liquid"))})
        if traj:
            data.files["trajectory"] = traj
        return data

    @classmethod
    def analyse(cls, params, data) -> dict:
        """θ₀ from circle fits to the block maps (mean ± standard error), the fit to
        the mean map, the meniscus' radius and position, and the piston's leak."""
        p = params
        dmap = data.observable("map")
        r = dmap.results()
        x, z = r["map_x"].value, r["map_z"].value
        maps = dmap.block_maps()
        skip = cls.discarded_blocks(p, len(maps))
        fits = [cls.fit(p, x, z, m) for m in maps[skip:]]
        thetas = np.asarray([f[0] for f in fits])
        ok = np.isfinite(thetas)
        if ok.sum() < 2:
            raise RuntimeError(
                f"mdpd.meniscus: the circle fit failed in {int((~ok).sum())} of {len(thetas)} block "
                f"maps (no interface inside the channel: has the liquid left it?)"
            )
        th_mean, fit_mean = cls.fit(p, x, z, np.mean(maps[skip:], axis=0))
        keep = data_after(dmap, p, skip)
        res = {
            **cls.laplace(p, data, fit_mean[3], skip * p["block"] * p["sample_every"]),
            "contact_angle": Result(
                *block_average(thetas[ok]),
                "deg",
                f"circle fit where it meets z_int, mean of {int(ok.sum())} block maps "
                f"of {p['block'] * p['sample_every']} steps (error by blocking: the angle is correlated over "
                f"thousands of steps)",
            ),
            "contact_angle_drift": angle_drift(thetas[ok], p["block"] * p["sample_every"]),
            "contact_angle_of_mean_map": Result(th_mean, None, "deg", "the same fit to the mean of those maps"),
            "meniscus_radius": Result(
                fit_mean[2],
                block_average([f[1][2] for f in fits if np.isfinite(f[1][2])])[1],
                "r_c",
                "radius of the fitted circle",
            ),
            "meniscus_position": Result(
                *block_average(np.asarray(dmap.array("centre"))[keep]), "r_c", "centre of the liquid along x"
            ),
        }
        d = res["contact_angle_drift"]
        if np.isfinite(d.value) and d.error and abs(d.value) > 3 * d.error:
            print(
                f"mdpd.meniscus: warning: theta_0 drifts by {d.value:+.1f} +- {d.error:.1f} deg between the halves of "
                f"the averaged maps: the meniscus is still relaxing (raise discard, or n_steps)",
                file=sys.stderr,
            )
        leak = int(np.max(dmap.array("in_region")))
        res["piston_leak"] = Result(
            leak, None, "", "most liquid particles seen in the piston's back half in one sample (0: it holds)"
        )
        if leak > max(2, 0.002 * data.meta["n_liquid"]):
            print(
                f"mdpd.meniscus: warning: up to {leak} liquid particles inside the piston: it leaks (raise k_s, "
                f"B or d)",
                file=sys.stderr,
            )
        ext = data.meta["max_tether_extension"]
        res["max_tether_extension"] = Result(ext, None, "r_c", "largest wall-particle distance from its tether point")
        res["n_particles"] = Result(data.meta["n_particles"])
        return res

    @classmethod
    def discarded_blocks(cls, p, n_maps) -> int:
        """Block maps left out at the start for ``discard`` sampled steps; refuses to
        leave fewer than two (of the stored maps, or of the planned ones in :meth:`check`)."""
        per = p["block"] * p["sample_every"]
        k = int(np.ceil(p["discard"] / per)) if p["discard"] > 0 else 0
        if n_maps - k < 2:
            raise ValidationError(
                f"{cls.name}: discard = {p['discard']} leaves {max(n_maps - k, 0)} of {n_maps} block maps "
                f"of {per} steps: lower discard or raise n_steps"
            )
        return k

    @classmethod
    def column_profile(cls, p, L):
        """The liquid's pressure tensor along x in 1 r_c bins, from the particles of the
        channel's interior (``column_margin`` from each wall): the Laplace route."""
        m = min(cls.column_margin, 0.25 * p["gap"])
        return Profile(
            every=p["sample_every"],
            axis="x",
            bins=max(int(round(L[0])), 4),
            pressure=True,
            group="liquid",
            window=("z", p["wall"] + m, L[2] - p["wall"] - m),
            name="column",
        )

    @classmethod
    def laplace(cls, p, data, xi, discard=0) -> dict:
        """The Laplace route (spec section 4, a check of the circle fit by mechanics):
        the liquid's pressure p_l in the column between the piston and the meniscus
        (``column_margin`` from the walls, 2 r_c from the piston and from the
        meniscus' nearest point), the radius R_L = γ_lv / (p_coex − p_l) with γ_lv =
        SIGMA and p_coex = COEX_PRESSURE (the same virial at coexistence), and
        cos θ = b / (2 R_L) for a circle meeting z_int. Empty for runs without the
        column profile. ``discard``: sampled steps left out at the start."""
        if "column" not in data.meta.get("observables", {}):
            return {}
        col = data.observable("column")
        steps = np.asarray(col.steps)
        later = steps >= steps[0] + discard
        x = col.z
        tip = float(np.nanmin(xi)) if np.isfinite(xi).any() else np.nan
        sel = (x > p["piston"] + 2.0) & (x < tip - 2.0)
        if sel.sum() < 1 or p["virial"] != "conservative":
            return {}
        pl, ple = block_average(pressure_trace(col, later, sel))
        dp = COEX_PRESSURE.value - pl
        dpe = float(np.hypot(COEX_PRESSURE.error, ple))
        out = {
            "liquid_pressure": Result(
                pl, ple, "k_BT/r_c^3", f"trace/3 in the column, x = {x[sel][0]:.1f}..{x[sel][-1]:.1f} r_c"
            )
        }
        if not dp > 0:
            return out
        R = SIGMA.value / dp
        Re = R * float(np.hypot(SIGMA.error / SIGMA.value, dpe / dp))
        c = 0.5 * p["gap"] / R
        ce = c * Re / R
        th = 0.0 if c >= 1 else float(np.degrees(np.arccos(c)))
        the = float(np.degrees(ce / np.sqrt(max(1 - c * c, 1e-12))))
        out["laplace_radius"] = Result(R, Re, "r_c", "gamma_lv / (p_coex - p_liquid)")
        out["contact_angle_laplace"] = Result(th, the, "deg", "arccos(gap / (2 R_L)); 0 when R_L <= gap/2")
        return out

    @classmethod
    def fit(cls, p, x, z, m):
        """(θ₀ [deg], (x_c, z_c, R, x_i, z_i)) from one density map (rows = z slices)."""
        lo, hi = p["wall"], cls.box(p)[2] - p["wall"]
        x0 = p["piston"] + 1.0
        chan = (z > lo + 1.5) & (z < hi - 1.5)
        col = (x > x0) & (x < x0 + 0.5 * p["liquid"])
        bulk = float(np.mean(m[np.ix_(chan, col)]))
        rows = (z > lo + p["exclude"]) & (z < hi - p["exclude"])
        xi = interface_positions(m[rows], x, 0.5 * bulk, x0)
        zi = z[rows]
        ok = np.isfinite(xi)
        if ok.sum() < 3:
            return float("nan"), (np.nan, np.nan, np.nan, xi, zi)
        xc, zc, R = fit_circle(xi[ok], zi[ok])
        th = 0.5 * (circle_contact_angle(xc, zc, R, lo, xi[ok]) + circle_contact_angle(xc, zc, R, hi, xi[ok]))
        return th, (xc, zc, R, xi, zi)

    @classmethod
    def mean_map(cls, p, data):
        """(x, z, mean density map, circle fit to it) of the stored block maps."""
        r = data.observable("map").results()
        x, z, m = r["map_x"].value, r["map_z"].value, r["map_density"].value
        return x, z, m, cls.fit(p, x, z, m)[1]

    @classmethod
    def plot(cls, params, data, results, out):
        plt = pyplot()

        p = params
        L = cls.box(p)
        x, z, m, (xc, zc, R, xi, zi) = cls.mean_map(p, data)
        fig, ax = plt.subplots(figsize=(9, 4.5))
        im = ax.imshow(
            m,
            origin="lower",
            extent=(0, x[-1] + 0.5 * (x[1] - x[0]), 0, z[-1] + 0.5 * (z[1] - z[0])),
            aspect="equal",
            cmap="Blues",
        )
        fig.colorbar(im, ax=ax, label="liquid density [r_c^-3]")
        ax.plot(xi, zi, "o", color="C3", ms=3, label="interface (half density)")
        if np.isfinite(R):
            t = np.linspace(0, 2 * np.pi, 400)
            cx, cz = xc + R * np.cos(t), zc + R * np.sin(t)
            side = np.sign(np.nanmean(xi) - xc)
            keep = (cz >= p["wall"]) & (cz <= L[2] - p["wall"]) & (np.sign(cx - xc) == side)
            ax.plot(np.where(keep, cx, np.nan), cz, "-", color="C1", label="circle fit")
        ax.set_xlim(0, L[0])
        ax.set_ylim(0, L[2])
        for zz in (p["wall"], L[2] - p["wall"]):
            ax.axhline(zz, color="k", lw=0.8)
        ax.axvline(p["piston"], color="k", lw=0.8)
        th = results["contact_angle"]
        ax.set_title(f"A_sl = {p['A_sl']:g}: theta_0 = {th.value:.1f} ± {th.error:.1f} deg", fontsize=10)
        ax.set_xlabel("x [r_c]")
        ax.set_ylabel("z [r_c]")
        ax.legend(loc="upper right", fontsize=8)
        path = save_figure(fig, out, "mdpd_meniscus.png")
        return {"plot": path}


# ------------------------------------------------------- dynamic contact angle
class MDPDDynamicContactAngle(MDPDMeniscus):
    """The dynamic contact angle (thesis 4.3, spec/mdpd.md section 6): the meniscus
    set-up with both channel walls driven at U in −x (their tether points move;
    the piston's do not), so that the walls run under the liquid towards the
    piston and the contact line advances over dry wall. In the lab frame the
    meniscus is at rest once steady.

    Steady state is detected, not assumed: after ``n_relax`` steps the run goes on
    in segments of ``segment`` steps, each giving θ_D from the circle fit to its
    density map, until a straight line through the last four segments changes by
    less than ``steady_tolerance`` over them (or ``max_relax`` steps: the summary
    says ``steady`` = 0 and stderr warns). Then ``n_steps`` are sampled: θ_D from
    block maps (mean ± standard error; first half against second half), the
    density and the velocity field (lab = meniscus rest frame: the convection
    roll, slip at the contact line) and Ca = η U / σ with η, σ of the
    calibration scenes (parameters)."""

    name = "mdpd.dynamic_contact_angle"
    description = "MDPD dynamic contact angle: walls driven at U under a meniscus held by a piston"
    parameters = MDPDMeniscus.parameters + [
        Param("U", 0.2, "r_c/tau", "speed of both channel walls along -x", low=0, low_inclusive=False),
        Param(
            "eta",
            ETA.value,
            ETA.unit,
            "liquid viscosity for Ca (measured: frame_mdpd.constants.ETA)",
            low=0,
            low_inclusive=False,
        ),
        Param(
            "sigma",
            SIGMA.value,
            SIGMA.unit,
            "liquid-vapour surface tension for Ca (measured: frame_mdpd.constants.SIGMA)",
            low=0,
            low_inclusive=False,
        ),
        Param("segment", 1000, "", "steps per segment of the steady-state detection", low=100, kind=int),
        Param(
            "steady_tolerance",
            3.0,
            "deg",
            "steady when theta_D changes less than this over four segments",
            low=0,
            low_inclusive=False,
        ),
        Param("max_relax", 20000, "", "cap on the steps spent reaching steady state (after n_relax)", low=0, kind=int),
        Param("cell", 1.0, "r_c", "cell of the velocity-field plot", low=0.25),
    ]
    presets = {
        "default": {"n_relax": 3000, "n_steps": 4000},
        "paper": {
            "L_y": 12.0,
            "gap": 20.0,
            "liquid": 20.0,
            "vacuum": 20.0,
            "n_equil": 5000,
            "n_relax": 5000,
            "n_steps": 20000,
            "segment": 2000,
        },
    }
    tradeoff_metrics = ("contact_angle_dynamic",)
    #: read only by the analysis: eta and sigma of Ca, the cell of the velocity plot (exclude is not:
    #: the steady-state detection fits circles during the run)
    analysis_parameters = ("eta", "sigma", "cell", "discard")
    smoke_slow = (
        True  # its own test (test_driven_walls_raise_the_contact_angle) runs the smoke size and checks the re-analysis
    )
    smoke_overrides = {
        **MDPDMeniscus.smoke_overrides,
        "U": 0.4,
        "segment": 200,
        "max_relax": 800,
    }
    map_fields = 3  # density and the velocity field (x, z)

    @classmethod
    def check(cls, params):
        super().check(params)
        if params["segment"] // params["sample_every"] < 1:
            raise ValidationError("mdpd.dynamic_contact_angle: segment must hold at least one sample")

    def planned_steps(self) -> int:
        return super().planned_steps() + 4 * self.params["segment"]

    def wall_velocity(self):
        return np.array([-self.params["U"], 0.0, 0.0])

    def no_trend(self, last):
        """True when a straight line through the last segments' θ_D changes by less
        than ``steady_tolerance`` over them, or by less than twice its own standard
        error (no trend detectable at this noise)."""
        t = np.arange(len(last), dtype=float)
        (slope, icpt), cov = np.polyfit(t, last, 1, cov="unscaled")
        res = np.asarray(last) - (icpt + slope * t)
        se = float(np.sqrt(cov[0, 0] * (res @ res) / max(len(last) - 2, 1)))
        change = abs(slope) * (len(last) - 1)
        return change < self.params["steady_tolerance"] or change < 2 * se * (len(last) - 1)

    def reach_steady(self, s, ff, progress, perf):
        p = self.params
        L = self.lengths()
        nx, nz = int(round(L[0] / p["dx"])), int(round(L[2] / p["dz"]))
        x = (np.arange(nx) + 0.5) * L[0] / nx
        z = (np.arange(nz) + 0.5) * L[2] / nz
        history, done, steady = [], 0, False
        while done < p["max_relax"] or len(history) < 4:
            m = DensityMap(
                every=p["sample_every"],
                axes=("x", "z"),
                bins=(nx, nz),
                group="liquid",
                block=p["segment"] // p["sample_every"],
                name="seg",
            )
            sim = Simulation(
                s,
                ff,
                self.integrator(seed_offset=30 + len(history)),
                backend=self.make_backend(),
                observables=[m],
                label=f"{self.name} steady? segment {len(history) + 1}",
            )
            sim.run(p["segment"])
            done += p["segment"]
            s = restart_clock(sim.to_system())
            history.append(self.fit(p, x, z, m.block_maps()[-1])[0])
            if len(history) >= 4 and np.all(np.isfinite(history[-4:])):
                if self.no_trend(history[-4:]):
                    steady = True
                    break
            if done >= p["max_relax"] and len(history) >= 4:
                break
        self.check_tethers(s, "after reaching steady state")
        return s, steady, done, history

    def simulate(self, out, progress) -> RunData:
        """Relaxation, the steady-state detection in segments, then the sampled run:
        block density maps with the velocity field."""
        p = self.params
        L = self.lengths()
        data = RunData()
        perf = data.performance
        piston = confinement_term(p["piston"], L[0] - p["d"], d=p["d"], k=p["B"], axis="x", name="confinement_x")
        ff = self.forcefield(L[2], extra=[piston])
        s = self.relax(self.build(progress, perf), ff, progress, perf)
        s, steady, spent, history = self.reach_steady(s, ff, progress, perf)
        if not steady:
            print(
                f"{self.name}: warning: no steady state within max_relax = {p['max_relax']} steps (theta_D of the "
                f"last segments: {', '.join(f'{h:.1f}' for h in history[-4:])}); the result is flagged",
                file=sys.stderr,
            )
        nx, nz = int(round(L[0] / p["dx"])), int(round(L[2] / p["dz"]))
        dmap = DensityMap(
            every=p["sample_every"],
            axes=("x", "z"),
            bins=(nx, nz),
            group="liquid",
            block=p["block"],
            region=(0.0, 0.5 * p["piston"]),
            velocities=True,
            name="map",
        )
        sim, traj, ext = self.sample(s, ff, [dmap], out, progress, perf)
        data.add_observable(dmap, "map")
        data.arrays["theta_history"] = np.asarray(history, float)
        data.meta.update(
            {"steady": bool(steady), "steps_to_steady": spent, "max_tether_extension": ext, "n_particles": s.n}
        )
        if traj:
            data.files["trajectory"] = traj
        return data

    @classmethod
    def analyse(cls, params, data) -> dict:
        """θ_D from circle fits to the block maps (mean ± standard error, second half
        minus first), Ca = η U/σ, the steady-state detection, the meniscus and piston."""
        p = params
        dmap = data.observable("map")
        x, z, mean, fit_mean = cls.mean_map(p, data)
        cls.check_piston(p, x, z, mean)
        maps = dmap.block_maps()
        skip = cls.discarded_blocks(p, len(maps))
        thetas = np.array([cls.fit(p, x, z, m)[0] for m in maps[skip:]])
        ok = np.isfinite(thetas)
        if ok.sum() < 4:
            raise RuntimeError(
                f"{cls.name}: the circle fit failed in {int((~ok).sum())} of {len(thetas)} block maps "
                f"at U = {p['U']:g}: the meniscus has detached or left the channel; lower U"
            )
        th = thetas[ok]
        th_mean = cls.fit(p, x, z, mean)[0]
        drift = angle_drift(th, p["block"] * p["sample_every"])
        m = data.meta
        return {
            "contact_angle_dynamic": Result(
                *block_average(th),
                "deg",
                f"apparent theta_D: circle fit to {len(th)} block maps of {p['block'] * p['sample_every']} steps "
                f"(error by blocking)",
            ),
            "contact_angle_dynamic_of_mean_map": Result(th_mean, None, "deg", "the same fit to the mean map"),
            "contact_angle_dynamic_drift": drift,
            "capillary_number": Result(
                p["eta"] * p["U"] / p["sigma"],
                None,
                "",
                f"Ca = eta U / sigma with eta = {p['eta']:g}, sigma = {p['sigma']:g}",
            ),
            "steady": Result(int(m["steady"]), None, "", "1: steady state detected before sampling"),
            "steps_to_steady": Result(p["n_relax"] + m["steps_to_steady"], None, "", "relaxation + detection steps"),
            "meniscus_radius": Result(fit_mean[2], None, "r_c", "radius of the circle fitted to the mean map"),
            "meniscus_position": Result(*block_average(dmap.array("centre")), "r_c", "centre of the liquid along x"),
            "piston_leak": Result(
                int(np.max(dmap.array("in_region"))),
                None,
                "",
                "most liquid particles seen in the piston's back half in one sample",
            ),
            "max_tether_extension": Result(
                m["max_tether_extension"], None, "r_c", "largest wall-particle distance from its tether point"
            ),
            "n_particles": Result(m["n_particles"]),
            "theta_history": Result(data.arrays["theta_history"], None, "deg", "theta_D of each detection segment"),
        }

    @classmethod
    def check_piston(cls, p, x, z, m):
        """The liquid must stay at the piston: stop when the density next to it
        falls below half the bulk's (U too high: the walls pull the liquid off)."""
        lo, hi = p["wall"], cls.box(p)[2] - p["wall"]
        chan = (z > lo + 1.5) & (z < hi - 1.5)
        near = (x > p["piston"]) & (x < p["piston"] + 1.0)
        bulk = (x > p["piston"] + 1.5) & (x < p["piston"] + 0.5 * p["liquid"])
        a, b = float(np.mean(m[np.ix_(chan, near)])), float(np.mean(m[np.ix_(chan, bulk)]))
        if a < 0.5 * b:
            raise RuntimeError(
                f"{cls.name}: the liquid has left the piston (density {a:.2f} next to it against "
                f"{b:.2f} in the column) at U = {p['U']:g}; lower U"
            )

    @classmethod
    def plot(cls, params, data, results, out):
        files = super().plot(params, data, {"contact_angle": results["contact_angle_dynamic"]}, out)
        plt = pyplot()

        p = params
        x, z, m, _ = cls.mean_map(p, data)
        flow = data.observable("map").velocity_map()
        L = cls.box(p)
        f = max(1, int(round(p["cell"] / p["dx"]))), max(1, int(round(p["cell"] / p["dz"])))
        ny, nx = (m.shape[0] // f[1]) * f[1], (m.shape[1] // f[0]) * f[0]

        def coarse(a):
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                return np.nanmean(a[:ny, :nx].reshape(ny // f[1], f[1], nx // f[0], f[0]), axis=(1, 3))

        w = coarse(m)
        vx, vz = coarse(flow[0] * m) / w, coarse(flow[1] * m) / w
        X, Z = coarse(np.broadcast_to(x, m.shape)), coarse(np.broadcast_to(z[:, None], m.shape))
        show = w > 0.5 * np.nanmax(w) * 0.5
        fig, ax = plt.subplots(figsize=(9, 4.5))
        ax.imshow(m, origin="lower", extent=(0, L[0], 0, L[2]), aspect="equal", cmap="Blues", alpha=0.6)
        ax.quiver(
            X[show],
            Z[show],
            vx[show],
            vz[show],
            angles="xy",
            scale_units="xy",
            scale=max(float(np.nanmax(np.hypot(vx[show], vz[show]))), 1e-9) / p["cell"],
            width=0.003,
        )
        for zz in (p["wall"], L[2] - p["wall"]):
            ax.axhline(zz, color="k", lw=0.8)
        ax.axvline(p["piston"], color="k", lw=0.8)
        ax.set_xlim(0, L[0])
        ax.set_ylim(0, L[2])
        ax.set_xlabel("x [r_c]")
        ax.set_ylabel("z [r_c]")
        ax.set_title(
            f"liquid velocity in the meniscus' rest frame (walls at -{p['U']:g} along x), "
            f"Ca = {results['capillary_number'].value:.3f}",
            fontsize=9,
        )
        path = save_figure(fig, out, "mdpd_contact_line_flow.png")
        files["flow_plot"] = path
        return files
