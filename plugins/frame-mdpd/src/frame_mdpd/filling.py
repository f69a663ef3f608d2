"""Scene ``mdpd.capillary_filling`` (thesis 4.4, spec/mdpd.md section 7 and
spec/continuum.md): MDPD liquid rising into a slit from a reservoir, against the
Lucas–Washburn law (4.37) and the inertial model (4.35) integrated with the
measured reservoir momentum and dynamic angle. Reduced units.

Geometry (periodic in x, y, z; x along the slit):

    | vacuum | reservoir (liquid, full height) | slit: walls z < w, z > w + b | vacuum |
    0        x_R                               x_0 (entrance)                x_1

The walls (thickness w each side of the gap; with z periodic they form one
2w-thick plate between periodic images of the gap) are cut from the
equilibrated liquid and tethered (4.13, k_s); liquid inside them deeper than d
is pushed back through the nearest face (``mdpd_slit_confinement``, 4.14). The
slit starts empty and closed: the reservoir relaxes ``n_relax`` steps held at
x < x_0, its centre-of-mass momentum is zeroed, and at t = 0 the slit opens.

Measured every ``sample_every`` steps: the liquid in the slit and in the
reservoir (mass balance), the reservoir momentum p_R = Σ_{x<x_0} m v_x and the
slit momentum p_S; from block-averaged density maps (``block`` samples): the
meniscus position x_S (half-density crossing on the slit's centre line,
measured from the entrance) and the apparent θ_D (circle fit, as mdpd.meniscus).

Models (η, σ from the calibration scenes, ρ the bulk density): Lucas–Washburn
x_S = √(σ b t/(3η)) (4.37, θ = 0) and the inertial model (4.35) d(p_S + p_R)/dt =
2lσ cos θ_D − 12η(l/b)x_S v_S, p_S = ρ b l x_S v_S, l = L_y, with the measured
p_R(t) and θ_D(t); Ohnesorge Oh = η/√(bρσ), τ_Men, τ_vis.

A staged scene (:mod:`frame.rundata`): ``simulate`` keeps the probe's samples and
block maps; ``analyse`` (:func:`filling_results`) reads only them, so ``frame
analyse OUT --set eta=... --set sigma=... --set exclude=...`` compares a stored
run with other model parameters or another circle-fit margin.
"""

from __future__ import annotations

import os
import sys

import numpy as np

from frame import BlockMaps, ForceField, MapObservable, Param, Result, RunData, Simulation, ValidationError, params
from frame.plotting import pyplot, save_figure
from frame.stats import block_average

from .constants import ETA, SIGMA
from .scenes import COMMON, MDPDScene
from .terms import mdpd_term
from .walls import confinement_term, restart_clock, select, slit_confinement_term, tether_particles, tether_term
from .wetting import circle_contact_angle, fit_circle, interface_positions


class FillingProbe(MapObservable):
    """Per sample: liquid particles in the slit (x ≥ x_0), in the reservoir
    (x_R − 2 ≤ x < x_0) and elsewhere; x-momenta p_S, p_R; the x-forces on the
    liquid in each (the liquid's internal pair forces cancel in their sum: what
    remains is the walls' pull and friction, the momentum budget); and, accumulated in
    blocks of ``block`` samples, the liquid density map in (x, z) [r_c⁻³]."""

    name = "filling"

    def __init__(self, every, x_res, x0, lengths, bins, block):
        super().__init__(every)
        self.x_res, self.x0, self.L = float(x_res), float(x0), np.asarray(lengths, float)
        self.bins, self.block = (int(bins[0]), int(bins[1])), int(block)
        self.requires = frozenset({"positions", "velocities", "forces"})
        self.blocks = BlockMaps(
            (self.bins[1], self.bins[0]),
            block,
            scale=1.0 / (self.L[0] / self.bins[0] * self.L[2] / self.bins[1] * self.L[1]),
        )

    def setup(self, sim):
        self.idx = sim.system.group("liquid")

    def context(self):
        """The geometry and map layout (constructor arguments): what rebuilds the probe
        from stored data (:meth:`frame.Observable.from_data`)."""
        return {
            **super().context(),
            "every": self.trigger.period,
            "x_res": self.x_res,
            "x0": self.x0,
            "lengths": self.L.tolist(),
            "bins": list(self.bins),
            "block": self.block,
        }

    def restore_context(self, ctx):
        every = ctx["every"]
        FillingProbe.__init__(self, every, ctx["x_res"], ctx["x0"], ctx["lengths"], ctx["bins"], ctx["block"])
        super().restore_context(ctx)

    def sample(self, st):
        p = np.asarray(st.positions)[self.idx]
        v = np.asarray(st.velocities)[self.idx]
        m = np.asarray(st.masses)[self.idx]
        x = p[:, 0]
        slit = x >= self.x0
        res = (x < self.x0) & (x >= self.x_res - 2.0)
        u = np.minimum((x / self.L[0] * self.bins[0]).astype(np.int64), self.bins[0] - 1)
        w = np.minimum((p[:, 2] / self.L[2] * self.bins[1]).astype(np.int64), self.bins[1] - 1)
        self.blocks.add(
            np.bincount(w * self.bins[0] + u, minlength=self.bins[0] * self.bins[1]).reshape(
                self.bins[1], self.bins[0]
            ),
            st.step,
        )
        f = np.asarray(st.forces)[self.idx, 0]
        return {
            "n_slit": int(slit.sum()),
            "n_reservoir": int(res.sum()),
            "n_else": int((~slit & ~res).sum()),
            "f_slit": float(f[slit].sum()),
            "f_reservoir": float(f[res].sum()),
            "p_slit": float((m * v[:, 0])[slit].sum()),
            "p_reservoir": float((m * v[:, 0])[res].sum()),
        }


class MDPDCapillaryFilling(MDPDScene):
    """Capillary filling of a slit from a reservoir, complete wetting (see the
    module docstring)."""

    name = "mdpd.capillary_filling"
    description = (
        "MDPD capillary filling of a slit: x_S(t), theta_D(t), p_R(t) against Lucas-Washburn and the inertial model"
    )
    term_kinds = ("mdpd", "mdpd_tether", "mdpd_slit_confinement", "mdpd_wall_confinement")
    tradeoff_knobs = {"dt": "low", "skin": "low"}
    parameters = [
        Param("rho", 6.0, "r_c^-3", "liquid (and wall) number density", low=0, low_inclusive=False),
        Param("b", 10.0, "r_c", "slit width (gap between the walls)", low=4.0),
        Param("wall", 2.0, "r_c", "wall thickness on each side of the gap", low=1.0),
        Param("L_y", 6.0, "r_c", "box edge along y (translation invariant)", low=2.0),
        Param("reservoir", 14.0, "r_c", "reservoir length along x", low=4.0),
        Param("slit", 16.0, "r_c", "slit length along x", low=4.0),
        Param("buffer", 4.0, "r_c", "vacuum at each end along x", low=2.0),
        Param("A_sl", -40.0, "k_BT/r_c", "solid-liquid attraction (-40: complete wetting)"),
        Param("k_s", 12.5, "k_BT/r_c^2", "tether stiffness (12.5 for complete wetting)", low=0, low_inclusive=False),
        Param("d", 0.25, "r_c", "depth of the liquid push-back inside the walls (4.14)", low=0),
        Param(
            "eta",
            ETA.value,
            ETA.unit,
            "viscosity for the models (measured: frame_mdpd.constants.ETA)",
            low=0,
            low_inclusive=False,
        ),
        Param(
            "sigma",
            SIGMA.value,
            SIGMA.unit,
            "surface tension for the models (measured: frame_mdpd.constants.SIGMA)",
            low=0,
            low_inclusive=False,
        ),
        params.steps("n_equil", 1000, "steps of the periodic liquid before the cut", low=0),
        params.steps("n_relax", 1000, "steps of the closed slit (reservoir held at x < x_0)", low=0),
        params.steps("n_steps", 6000, "filling steps after the slit opens", low=100),
        Param("block", 20, "", "samples per density map (x_S and theta_D resolution in time)", low=1, kind=int),
        Param("dx", 0.5, "r_c", "density-map bin along x", low=0.1),
        Param("dz", 0.5, "r_c", "density-map bin across the slit", low=0.1),
        Param("exclude", 1.0, "r_c", "mixing region next to each wall left out of the circle fit", low=0),
    ] + COMMON
    presets = {
        "default": {},
        "paper": {
            "b": 20.0,
            "L_y": 12.0,
            "reservoir": 40.0,
            "slit": 40.0,
            "n_equil": 2000,
            "n_relax": 2000,
            "n_steps": 40000,
            "block": 40,
        },
    }
    tradeoff_metrics = ("rise_height",)
    #: read only by the analysis: the models' viscosity and surface tension, the circle fit's wall margin
    analysis_parameters = ("eta", "sigma", "exclude")
    smoke_slow = True  # its own test (test_small_filling_run) runs the smoke size and checks the re-analysis
    smoke_overrides = {
        "b": 6.0,
        "L_y": 4.0,
        "reservoir": 10.0,
        "slit": 8.0,
        "buffer": 3.0,
        "n_warm": 20,
        "n_equil": 100,
        "n_relax": 100,
        "n_steps": 600,
        "block": 10,
        "frame_every": 500,
    }

    @classmethod
    def check(cls, params):
        p = params
        Lz = p["b"] + 2 * p["wall"]
        if p["reservoir"] * Lz <= 1.1 * p["slit"] * p["b"]:
            raise ValidationError(
                f"mdpd.capillary_filling: the reservoir ({p['reservoir']:g} x {Lz:g} r_c^2 per y) "
                f"is too small to feed the rise: it must hold more than the slit "
                f"({p['slit']:g} x {p['b']:g}); raise reservoir"
            )
        if p["b"] <= 2 * p["exclude"] + 2.0:
            raise ValidationError("mdpd.capillary_filling: the slit must be wider than 2 exclude + 2 r_c")
        if p["k_s"] < 4.0 * p["kT"] / p["wall"] ** 2:
            raise ValidationError(
                f"mdpd.capillary_filling: k_s = {p['k_s']:g} is too soft for walls {p['wall']:g} r_c thick"
            )

    def geometry(self):
        """(x_R, x_0, x_1, box edges) of this scene's parameters (:func:`geometry`)."""
        return geometry(self.params)

    size_parameters = ("reservoir", "slit", "buffer", "b", "wall", "L_y", "rho")

    def memory_box(self):
        return self.geometry()[3]

    def memory_extras(self) -> dict:
        """The probe's block density maps of the filling run."""
        from frame.memory import map_term

        p = self.params
        L = self.geometry()[3]
        cells = int(round(L[0] / p["dx"])) * int(round(L[2] / p["dz"]))
        maps = p["n_steps"] // p["sample_every"] // p["block"]
        return {"maps": map_term(cells, maps, 1, ("dx", "dz", "block"), "raise dx, dz or block")}

    def planned_steps(self) -> int:
        p = self.params
        return p["n_warm"] + p["n_equil"] + p["n_relax"] + p["n_steps"]

    def build(self, progress, perf):
        p = self.params
        x_res, x0, x1, L = self.geometry()
        n = int(round(p["rho"] * L.prod()))
        liquid = self.equilibrate(
            self.random_system(L, n), ForceField([self.term()]), progress, perf, "filling liquid", p["n_equil"]
        )
        x, z = liquid.positions[:, 0], liquid.positions[:, 2]
        gap = (z > p["wall"]) & (z < p["wall"] + p["b"])
        in_slit = (x > x0) & (x < x1)
        s = tether_particles(liquid, in_slit & ~gap)
        liq = np.zeros(s.n, bool)
        liq[s.group("liquid")] = True
        x = s.positions[:, 0]
        return select(s, ~(liq & ((x < x_res) | (x >= x0))))

    def forcefield(self, hold):
        p = self.params
        x_res, x0, x1, L = self.geometry()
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
            slit_confinement_term(x0, x1, p["wall"], p["wall"] + p["b"], d=p["d"], k=p["B"]),
            tether_term(k_s=p["k_s"]),
        ]
        if hold:
            terms.append(confinement_term(p["d"], x0 - p["d"], d=p["d"], k=p["B"], axis="x", name="closed_slit"))
        return ForceField(terms)

    def simulate(self, out, progress) -> RunData:
        """The closed slit relaxes, the reservoir is set at rest, the slit opens and
        fills; keeps the probe's samples and block maps."""
        p = self.params
        x_res, x0, x1, L = self.geometry()
        perf = {}
        s = self.build(progress, perf)
        be = self.make_backend()
        relax = Simulation(
            s,
            self.forcefield(hold=True),
            self.integrator(seed_offset=10),
            backend=be,
            progress=progress,
            label="capillary filling: closed slit",
        )
        relax.run(p["n_relax"])
        s = restart_clock(relax.to_system())
        liq = s.group("liquid")
        s.velocities[liq] -= s.velocities[liq].mean(0)  # the reservoir at rest as a whole
        nb = (int(round(L[0] / p["dx"])), int(round(L[2] / p["dz"])))
        probe = FillingProbe(p["sample_every"], x_res, x0, L, nb, p["block"])
        traj = os.path.join(out, "trajectory.h5") if out else None
        sim = Simulation(
            s,
            self.forcefield(hold=False),
            self.integrator(seed_offset=20),
            backend=be,
            observables=[probe],
            trajectory=traj,
            trajectory_every=p["frame_every"],
            progress=progress,
            parameters=dict(p),
            label="capillary filling",
        )
        try:
            sim.run(p["n_steps"])
        finally:
            sim.close()
        perf["filling"] = sim.performance()
        data = RunData(meta={"n_liquid": len(liq), "n_particles": s.n}, performance=perf)
        data.add_observable(probe, "filling")
        if traj:
            data.files["trajectory"] = traj
        return data

    @classmethod
    def analyse(cls, params, data) -> dict:
        """x_S(t), θ_D(t) of the block maps against (4.37) and (4.35): :func:`filling_results`."""
        res = filling_results(params, data.observable("filling"), data.meta["n_liquid"])
        res["n_particles"] = Result(data.meta["n_particles"])
        return res

    @classmethod
    def plot(cls, params, data, results, out):
        """x_S(t) with both models, θ_D(t), p_R and p_S; an image strip of five block maps."""
        plt = pyplot()

        probe = data.observable("filling")
        tb = results["rise_height_t"].value
        fig, ax = plt.subplots(1, 3, figsize=(16, 4.3))
        ax[0].plot(tb, results["rise_height_series"].value, "o", ms=3, label="MDPD x_S(t)")
        ax[0].plot(tb, results["lucas_washburn_series"].value, "-", label="Lucas-Washburn (4.37)")
        ax[0].plot(
            tb, results["inertial_model_series"].value, "-", label="inertial model (4.35), measured p_R, theta_D"
        )
        ax[0].set_xlabel("t [tau]")
        ax[0].set_ylabel("x_S [r_c]")
        oh = results["ohnesorge"].value
        ax[0].set_title(f"b = {params['b']:g}, Oh = {oh:.3f}", fontsize=10)
        ax[0].legend(fontsize=8)
        ax[1].plot(tb, results["contact_angle_dynamic_series"].value, "o-", ms=3)
        ax[1].set_xlabel("t [tau]")
        ax[1].set_ylabel("theta_D [deg]")
        t = np.asarray(probe.times)
        ax[2].plot(t, probe.array("p_reservoir"), "-", lw=0.8, label="reservoir p_R")
        ax[2].plot(t, probe.array("p_slit"), "-", lw=0.8, label="slit p_S")
        ax[2].set_xlabel("t [tau]")
        ax[2].set_ylabel("x-momentum [m r_c/tau]")
        ax[2].legend(fontsize=8)
        path = save_figure(fig, out, "mdpd_capillary_filling.png")
        files = {"plot": path}
        pick = np.unique(np.linspace(0, len(probe.maps) - 1, 5).astype(int))
        if len(probe.maps):
            files["frames"] = plot_frames(params, [(tb[i], probe.maps[i]) for i in pick], out)
        return files


# ------------------------------------------------------------------ analysis
def geometry(p):
    """(x_R, x_0, x_1, box edges): reservoir start, slit entrance and exit along x,
    and the box (see the module docstring) of the parameters ``p``."""
    x_res = p["buffer"]
    x0 = x_res + p["reservoir"]
    x1 = x0 + p["slit"]
    L = np.array([x1 + p["buffer"], p["L_y"], p["b"] + 2 * p["wall"]])
    return x_res, x0, x1, L


def meniscus(p, m):
    """(x_S − x_0, θ_D [deg], interface points) of one block map (θ_D NaN while
    the meniscus' centre is still outside the slit)."""
    x_res, x0, x1, L = geometry(p)
    x = (np.arange(m.shape[1]) + 0.5) * L[0] / m.shape[1]
    z = (np.arange(m.shape[0]) + 0.5) * L[2] / m.shape[0]
    lo, hi = p["wall"], p["wall"] + p["b"]
    res_cols = (x > x_res + 2.0) & (x < x0 - 2.0)
    bulk = float(np.mean(m[:, res_cols]))
    rows = (z > lo + p["exclude"]) & (z < hi - p["exclude"])
    xi = interface_positions(m[rows], x, 0.5 * bulk, x0 - 1.0)
    zi = z[rows]
    centre = np.abs(zi - 0.5 * (lo + hi)) < 0.25 * p["b"]
    xs = float(np.nanmean(xi[centre])) - x0 if np.isfinite(xi[centre]).any() else np.nan
    th = np.nan
    ok = np.isfinite(xi)
    if np.isfinite(xs) and xs > 0.0 and ok.sum() >= 3:
        xc, zc, R = fit_circle(xi[ok], zi[ok])
        th = 0.5 * (circle_contact_angle(xc, zc, R, lo, xi[ok]) + circle_contact_angle(xc, zc, R, hi, xi[ok]))
    return xs, th, (xi, zi)


def meniscus_series(p, probe):
    """(map times, x_S, θ_D [deg]) of every block map of the probe; refuses a run
    whose liquid never entered the slit and warns when the meniscus nears its end."""
    tb = np.asarray(probe.map_steps) * p["dt"]
    fits = [meniscus(p, m) for m in probe.maps]
    xs = np.array([f[0] for f in fits])
    th = np.array([f[1] for f in fits])
    if not np.isfinite(xs).sum() >= 3:
        raise RuntimeError("mdpd.capillary_filling: no meniscus found in the slit (did the liquid enter?)")
    if np.nanmax(xs) > 0.9 * p["slit"]:
        print(
            f"mdpd.capillary_filling: warning: the meniscus reached {np.nanmax(xs):.1f} of the slit's "
            f"{p['slit']:g} r_c: the end of the slit is near; the late points feel it",
            file=sys.stderr,
        )
    return tb, xs, th


def inertial_model(p, tb, th, t, p_r):
    """The inertial model (4.35) at the map times ``tb`` with the measured θ_D(t)
    [deg] and reservoir momentum p_R(t) (sample times ``t``); before the first valid
    angle it uses the first measured one (complete wetting: about 0)."""
    from frame.continuum import inertial_imbibition

    th_valid = np.isfinite(th)
    th_series = (tb[th_valid], np.radians(th[th_valid])) if th_valid.sum() >= 2 else 0.0
    if isinstance(th_series, tuple) and th_series[0][0] > 0:
        th_series = (np.concatenate([[0.0], th_series[0]]), np.concatenate([[th_series[1][0]], th_series[1]]))
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # reported as inertial_model_clipped instead
        return inertial_imbibition(
            np.concatenate([[0.0], tb]),
            p["sigma"],
            p["b"],
            p["eta"],
            p["rho"],
            theta_d=th_series,
            p_r=(t, p_r) if t[0] <= 0 else (np.concatenate([[0.0], t]), np.concatenate([[0.0], p_r])),
            length=p["L_y"],
        )


def filling_results(p, probe, n_liquid) -> dict:
    """The results of a filling run from its probe (samples and block maps) alone:
    x_S(t) and θ_D(t) (:func:`meniscus_series`), Lucas–Washburn (4.37) and the
    inertial model (4.35), their early rms errors, the late exponent, the momentum
    budget, the time scales and the mass balance."""
    from frame.continuum import lucas_washburn

    t = np.asarray(probe.times)
    n_slit, n_res, n_else = (probe.array(k) for k in ("n_slit", "n_reservoir", "n_else"))
    p_r = probe.array("p_reservoir")
    f_tot = probe.array("f_slit") + probe.array("f_reservoir")
    tb, xs, th = meniscus_series(p, probe)
    good = np.isfinite(xs)
    x_lw = lucas_washburn(np.maximum(tb, 0.0), p["sigma"], p["b"], p["eta"])
    inert = inertial_model(p, tb, th, t, p_r)
    x_in = inert.x[1:]
    early = good & (tb <= 0.5 * tb[-1])
    late = good & (tb > 0.5 * tb[-1])
    slope = (
        float(np.polyfit(np.log(tb[late]), np.log(np.maximum(xs[late], 1e-9)), 1)[0])
        if late.sum() >= 3 and np.all(xs[late] > 0)
        else np.nan
    )
    th_valid = np.isfinite(th)
    out = {
        "rise_height": Result(
            float(xs[good][-1]),
            float(p["dx"]),
            "r_c",
            f"x_S at t = {tb[good][-1]:g} tau (centre-line half-density crossing, from the entrance)",
        ),
        "rise_height_t": Result(tb, None, "tau", "times of the density maps"),
        "rise_height_series": Result(xs, None, "r_c", "x_S(t) from each block map"),
        "contact_angle_dynamic_series": Result(
            th,
            None,
            "deg",
            "theta_D(t) by the circle fit (NaN while the meniscus' centre is still outside the slit)",
        ),
        "contact_angle_dynamic_mean": Result(
            float(np.nanmean(th)) if th_valid.any() else float("nan"),
            float(np.nanstd(th) / np.sqrt(th_valid.sum())) if th_valid.sum() > 1 else None,
            "deg",
            "mean theta_D over the rise",
        ),
        "reservoir_momentum_series": Result(p_r, None, "m r_c/tau", "p_R(t), x-momentum of the reservoir"),
        "lucas_washburn_series": Result(x_lw, None, "r_c", "(4.37) at the map times"),
        "inertial_model_series": Result(x_in, None, "r_c", "(4.35) with the measured p_R(t), theta_D(t)"),
        "rms_lucas_washburn_early": Result(
            float(np.sqrt(np.mean((xs[early] - x_lw[early]) ** 2))),
            None,
            "r_c",
            "rms of x_S - LW over the first half of the run",
        ),
        "rms_inertial_early": Result(
            float(np.sqrt(np.mean((xs[early] - x_in[early]) ** 2))),
            None,
            "r_c",
            "rms of x_S - inertial model over the first half",
        ),
        "late_exponent": Result(slope, None, "", "d ln x_S / d ln t over the second half (LW: 0.5; inertial start: 1)"),
        **budget_results(p, f_tot, inert),
        **clip_results(p, t, f_tot, p_r, inert),
        **time_scale_results(p),
        **mass_balance_results(n_slit, n_res, n_else, n_liquid),
    }
    return out


def budget_results(p, f_tot, inert) -> dict:
    """The momentum budget of (4.35): the walls' mean x-force on the liquid over
    2 l σ, and whether the inertial model had to clip x_S² < 0."""
    scale = 2 * p["L_y"] * p["sigma"]
    return {
        "liquid_force_over_capillary": Result(
            float(np.mean(f_tot) / scale),
            float(np.std(f_tot) / np.sqrt(len(f_tot)) / scale),
            "",
            "mean x-force of the walls on all liquid (pull, confinement, "
            "friction; the thermostat's pair forces included) over 2 l sigma: "
            "the momentum budget of (4.35) (error without correlation)",
        ),
        "inertial_model_clipped": Result(
            int(inert.clipped),
            None,
            "",
            "1: the measured p_R exceeded the model's total momentum at some time (x_S^2 < 0 "
            "clipped to 0): see clipped_wall_force_over_model_drive",
        ),
    }


def clip_results(p, t, f_tot, p_r, inert) -> dict:
    """Why the inertial model clips: over the start it keeps x_S at 0 (``t`` the
    sample times, ``inert`` the model at the map times), the walls' measured
    x-force on the liquid against the model's driving 2 l σ cos θ_D(t). At complete
    wetting the walls pull with their adhesion (σ cos θ₀, θ₀ = 0) from the first
    step, while θ_D(t) is the apparent angle of a meniscus still entering: a ratio
    above 1 is a driving the model does not have, so the measured p_R outruns the
    model's total momentum (x_S² < 0). NaN where the model never clips."""
    tm, xm = inert.t[1:], inert.x[1:]
    stuck = np.flatnonzero(xm <= 0.0)
    until, ratio, err, ratio_p = 0.0, float("nan"), None, float("nan")
    if inert.clipped and len(stuck):
        until = float(tm[stuck[-1]])
        ts = np.asarray(t, float)
        sel = ts <= until
        th = np.interp(ts[sel], inert.t, inert.theta_d)
        drive = 2.0 * p["L_y"] * p["sigma"] * np.cos(th)
        f = np.asarray(f_tot)[sel]
        m, e = block_average(f, min_blocks=4) if sel.sum() >= 16 else (float(np.mean(f)), None)
        ratio = m / float(np.mean(drive))
        err = None if e is None else e / float(np.mean(drive))
        # the model's impulse ∫ 2 l σ cos θ_D dt bounds its total momentum from above (dissipation lowers it)
        imp = np.concatenate([[0.0], np.cumsum(0.5 * (drive[1:] + drive[:-1]) * np.diff(ts[sel]))])
        ratio_p = float(np.mean(np.asarray(p_r)[sel]) / np.mean(imp)) if np.mean(imp) > 0 else float("nan")
    return {
        "inertial_model_clipped_until": Result(
            until, None, "tau", "last map time at which the inertial model's x_S is 0 (clipped or not yet moving)"
        ),
        "clipped_wall_force_over_model_drive": Result(
            ratio,
            err,
            "",
            "mean x-force of the walls on the liquid over the model's 2 l sigma cos theta_D(t) while "
            "the model is clipped: above 1, the walls drive the entering liquid harder than the model "
            "(adhesion at complete wetting against the apparent angle of a meniscus still entering)",
        ),
        "clipped_reservoir_momentum_over_model_impulse": Result(
            ratio_p,
            None,
            "",
            "mean measured p_R over the mean of the model's driving impulse int 2 l sigma cos theta_D dt "
            "while the model is clipped (the impulse bounds the model's total momentum): above 1, p_R "
            "alone exceeds what the model's driving can have given the liquid",
        ),
    }


def time_scale_results(p) -> dict:
    """Ohnesorge number, the inertial-to-viscous crossover Oh⁻², τ_Men and τ_vis
    of the model parameters η, σ, ρ, b."""
    from frame.continuum import ohnesorge, tau_meniscus, tau_viscous

    rho, b, eta, sig = p["rho"], p["b"], p["eta"], p["sigma"]
    oh = ohnesorge(eta, b, rho, sig)
    return {
        "ohnesorge": Result(oh, None, "", "Oh = eta / sqrt(b rho sigma)"),
        "crossover_oh_minus_2": Result(
            oh**-2,
            None,
            "sqrt(rho b^3/sigma)",
            f"inertial-to-viscous crossover time scale Oh^-2 (= {oh**-2 * np.sqrt(rho * b**3 / sig):.1f} tau)",
        ),
        "tau_meniscus": Result(tau_meniscus(rho, b, sig), None, "tau", "sqrt(rho b^3 / (8 sigma))"),
        "tau_viscous": Result(tau_viscous(rho, b, eta), None, "tau", "rho b^2 / (4 eta)"),
    }


def mass_balance_results(n_slit, n_res, n_else, n_liquid) -> dict:
    """Every liquid particle accounted for at every sample, the liquid outside slit
    and reservoir, and the liquid in the slit at the end."""
    drift = n_else.max() - n_else.min()
    balance = np.abs((n_slit + n_res + n_else) - n_liquid).max()
    return {
        "mass_balance_error": Result(
            int(balance),
            None,
            "particles",
            "largest |N_slit + N_reservoir + N_else - N_liquid| over the samples (0: every particle accounted for)",
        ),
        "liquid_elsewhere_change": Result(
            int(drift),
            None,
            "particles",
            "range of the liquid outside slit and reservoir (evaporation, wrap-around): small against N_slit",
        ),
        "liquid_in_slit": Result(int(n_slit[-1]), None, "particles", "at the end"),
    }


def plot_frames(p, maps, out) -> str:
    """An image strip of the density maps ``[(t, map), ...]`` as the liquid rises."""
    plt = pyplot()

    x_res, x0, x1, L = geometry(p)
    fig, axs = plt.subplots(len(maps), 1, figsize=(9, 1.4 * len(maps)), sharex=True)
    for a, (tt, m) in zip(np.atleast_1d(axs), maps):
        a.imshow(
            m,
            origin="lower",
            extent=(0, L[0], 0, L[2]),
            aspect="equal",
            cmap="Blues",
            vmin=0,
            vmax=1.2 * p["rho"],
        )
        a.axvline(x0, color="k", lw=0.6)
        a.set_ylabel(f"t = {tt:.0f}")
    np.atleast_1d(axs)[-1].set_xlabel("x [r_c]")
    path = save_figure(fig, out, "mdpd_capillary_filling_frames.png", dpi=90)
    return path
