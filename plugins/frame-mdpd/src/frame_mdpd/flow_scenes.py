"""Flow boundary conditions of the MDPD wall model (thesis 4.2, spec/mdpd.md
section 5), reduced units: ``mdpd.couette`` (rough walls sheared at ±U, several U)
and ``mdpd.wall_poiseuille`` (a body force g on the liquid between rough walls).

Navier slip length (4.18) at each wall: v̄_x(z_int) − U_w = L_s ∂v̄_x/∂n|_{z_int},
n the normal into the liquid, from the profile fitted inside the channel (more
than ``fit_margin`` from both interfaces) and extrapolated to z_int: positive, the
liquid slips; negative, it reaches the wall speed inside the liquid (complete
wetting: an effective narrowing of the channel). Temperatures are from the
velocity fluctuations about each bin's mean (the flow subtracted).
"""

from __future__ import annotations

import sys

import numpy as np

from frame import ForceField, Param, Result, RunData, Simulation, ValidationError
from frame.plotting import pyplot, save_figure

from .observables import Profile, drift_result, fit_parabola
from .scenes import MDPDWall
from .terms import body_force_term
from .walls import restart_clock


def _weighted_line(z, v, e):
    w = 1.0 / e**2
    A = np.vstack([np.ones_like(z), z]).T
    cov = np.linalg.inv(A.T @ (A * w[:, None]))
    return cov @ (A.T @ (w * v)), cov


def navier_slip(coef, cov, z_wall, u_wall, inward):
    """L_s (4.18) and its error from a polynomial fit v(z) = Σ c_k z^k with
    covariance ``cov`` at the wall plane ``z_wall`` moving at ``u_wall``;
    ``inward`` = +1 for the lower wall (liquid above), −1 for the upper."""
    k = np.arange(len(coef))
    g_v = z_wall**k  # ∂v(z_w)/∂c
    g_d = np.where(k > 0, k * z_wall ** np.maximum(k - 1, 0), 0.0)
    v = float(g_v @ coef)
    dv = inward * float(g_d @ coef)  # ∂v/∂n
    ls = (v - u_wall) / dv
    grad = g_v / dv - (v - u_wall) / dv**2 * inward * g_d
    return float(ls), float(np.sqrt(grad @ cov @ grad))


def blockwise_slip(z, series, core, walls, degree, blocks=8):
    """Slip lengths (4.18) from polynomial fits to ``blocks`` time-block averages of
    the velocity-profile series (samples × bins): the mean over blocks and its
    standard error, which carries every correlation between the bins (the
    liquid's centre-of-mass wander shifts the profile as a whole and moves the
    two walls' L_s in opposite directions). ``walls``: (z_w, u_w, inward) per wall.
    Returns (per-wall list of (mean, error), (mean, error) of the walls' average,
    mean coefficients)."""
    a = np.asarray(series, float)[:, core]
    nb = min(blocks, len(a))
    if nb < 2:
        raise ValidationError("blockwise_slip: needs at least two samples")
    edges = np.linspace(0, len(a), nb + 1).astype(int)
    zc = np.asarray(z)[core]
    per, coefs = [], []
    for k in range(nb):
        v = np.nanmean(a[edges[k] : edges[k + 1]], axis=0)
        ok = np.isfinite(v)
        c = np.polyfit(zc[ok], v[ok], degree)[::-1]
        coefs.append(c)
        per.append([navier_slip(c, np.zeros((degree + 1, degree + 1)), zw, uw, inward)[0] for zw, uw, inward in walls])
    per = np.asarray(per)
    se = per.std(0, ddof=1) / np.sqrt(nb)
    avg = per.mean(1)
    return (
        [(float(m), float(e)) for m, e in zip(per.mean(0), se)],
        (float(avg.mean()), float(avg.std(ddof=1) / np.sqrt(nb))),
        np.mean(coefs, 0),
    )


class _Flow(MDPDWall):
    """Rough walls only; the relaxed walled channel of mdpd.wall, then flow runs."""

    term_kinds = ("mdpd", "mdpd_tether", "mdpd_wall_confinement", "mdpd_body_force")
    tradeoff_knobs = {"dt": "low", "n_steps": "high"}

    @classmethod
    def check(cls, params):
        if params["L_z"] - 2 * params["wall"] < 2 * params["fit_margin"] + 2.0:
            raise ValidationError(f"{cls.name}: the channel L_z - 2 wall must exceed 2 fit_margin + 2 r_c")

    def flow_runs(self) -> int:
        """Flow runs whose profiles the scene keeps (one per wall speed)."""
        return 1

    def memory_extras(self) -> dict:
        """The profiles across and along the channel of every flow run."""
        p = self.params
        return {"profiles": self.profile_term(p["bins"] + p["x_bins"], copies=self.flow_runs())}

    def liquid(self, progress, perf, label):
        """The periodic liquid of the whole box, equilibrated (the walls are cut from it)."""
        p = self.params
        L = np.array([p["L_x"], p["L_y"], p["L_z"]])
        n = int(round(p["rho"] * L.prod()))
        return self.equilibrate(
            self.random_system(L, n), ForceField([self.term()]), progress, perf, label, p["n_equil"]
        ), n

    def flow_run(self, liquid, label, data, progress, U=0.0, extra=()):
        """The walled channel (tethers at ±U, ``extra`` terms) relaxed, then sampled; its
        profiles across (``<label>_prof``) and along (``<label>_xprof``) go to ``data``.
        Returns their results (the simulation's stop criterion reads them)."""
        p = self.params
        s, ff, _ = self.walled(liquid, "rough", U=U, extra=extra)
        be = self.make_backend()
        relax = Simulation(
            s, ff, self.integrator(seed_offset=10), backend=be, progress=progress, label=f"{self.name} {label} relax"
        )
        relax.run(p["n_relax"])
        s = restart_clock(relax.to_system())
        obs = [
            Profile(every=p["sample_every"], axis="z", bins=p["bins"], group="liquid", name="prof"),
            Profile(every=p["sample_every"], axis="x", bins=p["x_bins"], flow_axis="x", group="liquid", name="xprof"),
        ]
        sim = Simulation(
            s,
            ff,
            self.integrator(seed_offset=20),
            backend=be,
            observables=obs,
            progress=progress,
            parameters=dict(p),
            label=f"{self.name} {label}",
        )
        sim.run(p["n_steps"])
        data.performance[label] = sim.performance()
        data.add_observable(obs[0], f"{label}_prof")
        data.add_observable(obs[1], f"{label}_xprof")
        return sim.results()

    @classmethod
    def flow_results(cls, data, label) -> dict:
        """The results of both profiles of the flow run ``label``, rebuilt from the data."""
        return {**data.observable(f"{label}_prof").results(), **data.observable(f"{label}_xprof").results()}

    @classmethod
    def temperature(cls, p, r, label):
        """Density-weighted liquid temperature (flow subtracted) inside the channel, its
        deviation from kT and the largest bin deviation; raises when it leaves kT by more
        than ``temperature_tolerance`` (the simulation checks it after each run)."""
        lo, hi = p["wall"], p["L_z"] - p["wall"]
        z, rho = r["prof_z"].value, r["prof_density"].value
        T, Te = r["prof_temperature"].value, r["prof_temperature"].error
        inside = (z > lo + 0.5) & (z < hi - 0.5) & np.isfinite(T)
        w = rho[inside]
        tl = float(np.sum(w * T[inside]) / np.sum(w))
        te = float(np.sqrt(np.sum((w * Te[inside]) ** 2)) / np.sum(w))
        dev = np.abs(T[inside] - p["kT"]) / np.where(Te[inside] > 0, Te[inside], np.inf)
        if abs(tl - p["kT"]) > p["temperature_tolerance"]:
            raise RuntimeError(
                f"{cls.name}: at {label} the liquid's temperature is {tl:.4f} against kT = "
                f"{p['kT']:g} (temperature_tolerance {p['temperature_tolerance']:g}): the DPD "
                f"thermostat does not hold the temperature at this driving; lower it"
            )
        return {
            f"{label}_liquid_temperature": Result(
                tl, te, "k_BT", "density-weighted liquid temperature, flow subtracted"
            ),
            f"{label}_wall_temperature_deviation": Result(tl - p["kT"], te, "k_BT", "liquid temperature minus kT"),
            f"{label}_temperature_max_deviation": Result(
                float(np.nanmax(dev)), None, "sigma", "largest |T(z) - kT| of a channel bin in its error"
            ),
        }

    @staticmethod
    def flux(r, label):
        """Mass flux ρ v_x through planes x = const (steady flow: the same at every x)."""
        j = r["xprof_density"].value * r["xprof_velocity"].value
        je = np.hypot(
            r["xprof_density"].error * r["xprof_velocity"].value, r["xprof_density"].value * r["xprof_velocity"].error
        )
        m = float(np.mean(j))
        return {
            f"{label}_mass_flux": Result(
                m, float(np.sqrt(np.mean(je**2) / len(j))), "1/(r_c^2 tau)", "rho v_x averaged over planes x = const"
            ),
            f"{label}_mass_flux_spread": Result(
                float(np.max(np.abs(j - m)) / abs(m)),
                None,
                "",
                "largest relative deviation of one x plane's flux from the mean "
                "(steady flow: the same through every plane)",
            ),
        }


class MDPDCouette(_Flow):
    """Couette flow between rough tethered walls whose tether points move at +U
    (upper) and −U (lower) along x, for each U of ``velocities``: v_x(z), the shear
    rate, L_s at both walls, the liquid temperature under shear. The summary's
    ``slip_length`` is the weighted mean over all U and both walls with the
    χ² of its scatter (L_s must not depend on U up to twice the thermal velocity)."""

    name = "mdpd.couette"
    description = "MDPD Couette flow between rough walls at +-U: Navier slip length against U"
    parameters = [p for p in MDPDWall.parameters if p.name not in ("kinds", "shear_velocity")] + [
        Param(
            "velocities",
            "0.5,1.0,2.0",
            "r_c/tau",
            "wall speeds U (comma separated; the thermal velocity is sqrt(kT/m) = 1)",
            kind=str,
        ),
        Param("fit_margin", 1.0, "r_c", "profile points this close to an interface are left out of the fit", low=0),
        Param("x_bins", 8, "", "bins along x for the mass-flux check", low=2, kind=int),
        Param("blocks", 8, "", "time blocks for the errors of the slip lengths", low=2, kind=int),
        Param(
            "temperature_tolerance",
            0.05,
            "k_BT",
            "stop when the sheared liquid's temperature leaves kT by more",
            low=0,
            low_inclusive=False,
        ),
    ]
    presets = {
        "default": {"n_relax": 3000, "n_steps": 3000},
        "paper": {"L_x": 20.0, "L_y": 12.0, "L_z": 24.0, "n_equil": 5000, "n_steps": 20000, "bins": 240},
    }
    tradeoff_metrics = ("slip_length",)
    #: read only by the analysis: the fit's distance from the interfaces, the time blocks of the errors
    analysis_parameters = ("fit_margin", "blocks")
    smoke_slow = False
    smoke_overrides = {
        "L_x": 4.0,
        "L_y": 4.0,
        "L_z": 9.0,
        "n_warm": 20,
        "n_equil": 100,
        "n_relax": 100,
        "n_steps": 300,
        "bins": 36,
        "velocities": "1,6",
        "sample_every": 5,
    }

    @classmethod
    def check(cls, params):
        super().check(params)
        cls.speeds(params)

    @staticmethod
    def speeds(params):
        try:
            u = [float(x) for x in str(params["velocities"]).split(",") if x.strip()]
        except ValueError:
            u = []
        if not u or any(not x > 0 for x in u):
            raise ValidationError(
                f"mdpd.couette: velocities must be a comma-separated list of positive speeds, got "
                f"{params['velocities']!r}"
            )
        return u

    def kinds(self):
        return ["rough"]

    def flow_runs(self) -> int:
        return len(self.speeds(self.params))

    @staticmethod
    def _block_slopes(z, series, core, blocks):
        a = np.asarray(series, float)[:, core]
        edges = np.linspace(0, len(a), min(blocks, len(a)) + 1).astype(int)
        return [np.polyfit(np.asarray(z)[core], np.nanmean(a[e0:e1], 0), 1)[0] for e0, e1 in zip(edges, edges[1:])]

    def planned_steps(self) -> int:
        p = self.params
        return p["n_warm"] + p["n_equil"] + len(self.speeds(p)) * (p["n_relax"] + p["n_steps"])

    def simulate(self, out, progress) -> RunData:
        """The liquid, then a sheared channel at each U in order (stopped when its liquid
        leaves kT by more than ``temperature_tolerance``)."""
        p = self.params
        data = RunData()
        liquid, n = self.liquid(progress, data.performance, "couette liquid")
        data.meta["n_particles"] = n
        for U in self.speeds(p):
            r = self.flow_run(liquid, f"U{U:g}", data, progress, U=U)
            self.temperature(p, r, f"U{U:g}")
        return data

    @classmethod
    def analyse(cls, params, data) -> dict:
        """Per U the shear rate, slip lengths (4.18) from ``blocks`` time blocks
        (:meth:`speed_results`) and temperatures; the weighted mean slip length over U
        with the χ² of its scatter."""
        p = params
        res, ls_all = {}, []
        for U in cls.speeds(p):
            r = cls.flow_results(data, f"U{U:g}")
            res.update(cls.speed_results(p, U, r, data.observable(f"U{U:g}_prof").array("velocity")))
            ls_all.append((res[f"U{U:g}_slip_length"].value, res[f"U{U:g}_slip_length"].error))
            res.update(cls.temperature(p, r, f"U{U:g}"))
        a = np.array(ls_all)
        w = 1 / a[:, 1] ** 2
        m = float(np.sum(w * a[:, 0]) / np.sum(w))
        res["slip_length"] = Result(
            m,
            float(1 / np.sqrt(np.sum(w))),
            "r_c",
            f"weighted mean over U = {p['velocities']} of the walls' mean slip length",
        )
        res["slip_length_chi2"] = Result(
            float(np.sum(w * (a[:, 0] - m) ** 2) / max(len(a) - 1, 1)),
            None,
            "",
            "chi^2 per degree of freedom of the slip lengths at the U about their mean (about 1: independent of U)",
        )
        res["shear_rates"] = Result(
            np.array([res[f"U{U:g}_shear_rate"].value for U in cls.speeds(p)]), None, "1/tau", "shear rate at each U"
        )
        res["n_particles"] = Result(data.meta["n_particles"])
        return res

    @classmethod
    def speed_results(cls, p, U, r, vseries) -> dict:
        """Shear rate, slip lengths at both walls and their mean, and the wall coupling
        of the run at wall speed U (``r``: its profiles' results; ``vseries``: the
        velocity profile's samples), with a warning when the liquid no longer follows."""
        label = f"U{U:g}"
        lo, hi = p["wall"], p["L_z"] - p["wall"]
        z = r["prof_z"].value
        core, walls, (per, avg, _) = cls.couette_fit(p, U, r, vseries)
        slopes = cls._block_slopes(z, vseries, core, p["blocks"])
        res = {
            f"{label}_shear_rate": Result(
                float(np.mean(slopes)),
                float(np.std(slopes, ddof=1) / np.sqrt(len(slopes))),
                "1/tau",
                f"dv_x/dz inside the channel (walls at +-{U:g})",
            )
        }
        for (side, *_), (ls, le) in zip(walls, per):
            res[f"{label}_slip_length_{side}"] = Result(
                ls, le, "r_c", f"Navier slip length (4.18), error from {p['blocks']} time blocks"
            )
        res[f"{label}_slip_length"] = Result(
            *avg, "r_c", "mean of the two walls (the liquid's centre-of-mass wander cancels)"
        )
        coupling = res[f"{label}_shear_rate"].value * (hi - lo) / (2 * U)
        res[f"{label}_wall_coupling"] = Result(
            float(coupling),
            None,
            "",
            "shear rate x channel / 2U (1: no slip; << 1: the liquid no longer follows the walls)",
        )
        if coupling < 0.5:
            print(
                f"{cls.name}: warning: at U = {U:g} the liquid follows the walls only to {coupling:.2f} "
                f"(shear rate {res[f'{label}_shear_rate'].value:.3g}): beyond the range where the wall model "
                f"drags the liquid; its slip length is not a Navier slip length",
                file=sys.stderr,
            )
        return res

    @staticmethod
    def couette_fit(p, U, r, vseries):
        """(fitted bins, walls, blockwise_slip's result) of the run at wall speed U: a
        straight line in each time block, more than ``fit_margin`` from both interfaces."""
        lo, hi = p["wall"], p["L_z"] - p["wall"]
        z, v, ve = r["prof_z"].value, r["prof_velocity"].value, r["prof_velocity"].error
        core = (z > lo + p["fit_margin"]) & (z < hi - p["fit_margin"]) & np.isfinite(v) & (ve > 0)
        walls = (("lower", lo, -U, 1.0), ("upper", hi, U, -1.0))
        return core, walls, blockwise_slip(z, vseries, core, [w[1:] for w in walls], 1, p["blocks"])

    @classmethod
    def plot(cls, params, data, results, out):
        plt = pyplot()

        p = params
        lo, hi = p["wall"], p["L_z"] - p["wall"]
        fig, ax = plt.subplots(1, 2, figsize=(12, 4))
        for k, U in enumerate(cls.speeds(p)):
            r = cls.flow_results(data, f"U{U:g}")
            z, v, T = r["prof_z"].value, r["prof_velocity"], r["prof_temperature"]
            coef = cls.couette_fit(p, U, r, data.observable(f"U{U:g}_prof").array("velocity"))[2][2]
            ax[0].errorbar(z, v.value, v.error, fmt="o", ms=2, color=f"C{k}", label=f"U = {U:g}")
            zz = np.linspace(lo, hi, 50)
            ax[0].plot(zz, coef[0] + coef[1] * zz, "-", color=f"C{k}", lw=0.8)
            ax[1].errorbar(z, T.value, T.error, fmt="-o", ms=2, color=f"C{k}", label=f"U = {U:g}")
        for a in ax:
            for zz in (lo, hi):
                a.axvline(zz, color="k", lw=0.5, ls="--")
            a.set_xlabel("z [r_c]")
            a.legend(fontsize=8)
        ax[0].set_ylabel("v_x [r_c/tau]")
        ax[1].set_ylabel("temperature, flow subtracted [k_BT]")
        ax[1].axhline(p["kT"], color="k", lw=0.5)
        ls = results["slip_length"]
        ax[0].set_title(
            f"A_sl = {p['A_sl']:g}: L_s = {ls.value:.2f} ± {ls.error:.2f} r_c "
            f"(chi2/dof {results['slip_length_chi2'].value:.2f})",
            fontsize=10,
        )
        path = save_figure(fig, out, "mdpd_couette.png")
        return {"plot": path}


class MDPDWallPoiseuille(_Flow):
    """Poiseuille flow between rough tethered walls: a body force g along x on the
    liquid only; a parabola fitted to v_x(z) inside the channel gives the
    viscosity from its curvature, η = ρ g / (2 |c₂|) (a cross-check against the
    bulk η of mdpd.poiseuille), and L_s at both walls (4.18) from its extrapolation
    to z_int; the mass flux through planes x = const is checked to be uniform."""

    name = "mdpd.wall_poiseuille"
    description = "MDPD Poiseuille flow between rough walls (body force on the liquid): slip length, viscosity"
    parameters = [p for p in MDPDWall.parameters if p.name not in ("kinds", "shear_velocity")] + [
        Param("g", 0.02, "k_BT/r_c", "body force per liquid particle along x", low=0, low_inclusive=False),
        # n_relax must cover ~5 viscous times rho (L_z - 2 wall)^2 / (pi^2 eta) for a developed parabola
        Param("fit_margin", 1.0, "r_c", "profile points this close to an interface are left out of the fit", low=0),
        Param("x_bins", 8, "", "bins along x for the mass-flux check", low=2, kind=int),
        Param("blocks", 8, "", "time blocks for the errors of the slip lengths and eta", low=2, kind=int),
        Param(
            "temperature_tolerance",
            0.05,
            "k_BT",
            "stop when the liquid's temperature leaves kT by more",
            low=0,
            low_inclusive=False,
        ),
    ]
    presets = {
        "default": {"g": 0.1, "n_relax": 4000, "n_steps": 6000},
        "paper": {
            "L_x": 20.0,
            "L_y": 12.0,
            "L_z": 24.0,
            "n_equil": 5000,
            "n_relax": 10000,
            "n_steps": 40000,
            "bins": 240,
        },
    }
    tradeoff_metrics = ("slip_length", "viscosity")
    #: read only by the analysis: the fit's distance from the interfaces, the time blocks of the errors
    analysis_parameters = ("fit_margin", "blocks")
    smoke_slow = True  # its own test (test_wall_poiseuille_flux_viscosity_and_slip) runs the smoke size and checks the re-analysis
    smoke_overrides = {
        "L_x": 5.0,
        "L_y": 5.0,
        "L_z": 10.0,
        "n_warm": 20,
        "n_equil": 100,
        "n_relax": 200,
        "n_steps": 300,
        "bins": 50,
        "g": 0.1,
        "sample_every": 5,
    }

    def kinds(self):
        return ["rough"]

    def planned_steps(self) -> int:
        p = self.params
        return p["n_warm"] + p["n_equil"] + p["n_relax"] + p["n_steps"]

    def simulate(self, out, progress) -> RunData:
        """The liquid, then the channel driven by g on the liquid (stopped when its liquid
        leaves kT by more than ``temperature_tolerance``)."""
        p = self.params
        data = RunData()
        liquid, n = self.liquid(progress, data.performance, "wall poiseuille liquid")
        data.meta["n_particles"] = n
        force = body_force_term(p["g"], profile="uniform", groups=("liquid",))
        r = self.flow_run(liquid, "flow", data, progress, extra=[force])
        self.temperature(p, r, "flow")
        return data

    @staticmethod
    def parabola(p, r):
        """(fitted bins, coefficients, covariance) of the weighted parabola fitted to
        v_x(z) more than ``fit_margin`` from both interfaces."""
        lo, hi = p["wall"], p["L_z"] - p["wall"]
        z, v, ve = r["prof_z"].value, r["prof_velocity"].value, r["prof_velocity"].error
        core = (z > lo + p["fit_margin"]) & (z < hi - p["fit_margin"]) & np.isfinite(v) & (ve > 0)
        coef, cov = fit_parabola(z[core], v[core], ve[core])
        return core, coef, cov

    @classmethod
    def analyse(cls, params, data) -> dict:
        """η = ρ g/(2|c₂|) of the parabola with errors from ``blocks`` time blocks, slip
        lengths (4.18) at both walls, steadiness, temperature and the mass flux."""
        p = params
        lo, hi = p["wall"], p["L_z"] - p["wall"]
        r = cls.flow_results(data, "flow")
        vseries = data.observable("flow_prof").array("velocity")
        z, v = r["prof_z"].value, r["prof_velocity"].value
        rho = r["prof_density"].value
        core, coef, cov = cls.parabola(p, r)
        rho_c = float(np.mean(rho[core]))
        a = np.asarray(vseries, float)[:, core]
        edges = np.linspace(0, len(a), min(p["blocks"], len(a)) + 1).astype(int)
        etas = [
            rho_c * p["g"] / (2 * abs(np.polyfit(z[core], np.nanmean(a[e0:e1], 0), 2)[0]))
            for e0, e1 in zip(edges, edges[1:])
        ]
        res = {
            "viscosity": Result(
                float(rho_c * p["g"] / (2 * abs(coef[2]))),
                float(np.std(etas, ddof=1) / np.sqrt(len(etas))),
                "m/(r_c tau)",
                f"eta = rho g / (2 |c2|) of the parabola inside the channel (error from {len(etas)} time blocks)",
            ),
            "peak_velocity": Result(float(np.nanmax(v)), None, "r_c/tau", "largest bin velocity"),
            "flow_velocity_drift": drift_result(
                np.nanmean(vseries[:, core], axis=1),
                "r_c/tau",
                "mean liquid velocity in the channel (steady flow)",
            ),
        }
        walls = (("lower", lo, 0.0, 1.0), ("upper", hi, 0.0, -1.0))
        per, avg, _ = blockwise_slip(z, vseries, core, [w[1:] for w in walls], 2, p["blocks"])
        for (side, *_), (ls, e) in zip(walls, per):
            res[f"slip_length_{side}"] = Result(
                ls,
                e,
                "r_c",
                f"Navier slip length (4.18) from the parabola at z_int, error from {p['blocks']} time blocks",
            )
        res["slip_length"] = Result(*avg, "r_c", f"mean of both walls (g = {p['g']:g})")
        res.update(cls.temperature(p, r, "flow"))
        res.update(cls.flux(r, "flow"))
        res["n_particles"] = Result(data.meta["n_particles"])
        return res

    @classmethod
    def plot(cls, params, data, results, out):
        plt = pyplot()

        p = params
        lo, hi = p["wall"], p["L_z"] - p["wall"]
        r = cls.flow_results(data, "flow")
        z, v, T = r["prof_z"].value, r["prof_velocity"], r["prof_temperature"]
        c = cls.parabola(p, r)[1]
        fig, ax = plt.subplots(1, 2, figsize=(12, 4))
        ax[0].errorbar(z, v.value, v.error, fmt="o", ms=2, label="v_x(z), liquid")
        zz = np.linspace(lo - 1, hi + 1, 100)
        ax[0].plot(zz, c[0] + c[1] * zz + c[2] * zz**2, "-", label="parabola (fit inside)")
        ax[0].axhline(0, color="k", lw=0.5)
        ax[1].errorbar(z, T.value, T.error, fmt="-o", ms=2)
        ax[1].axhline(p["kT"], color="k", lw=0.5)
        for a in ax:
            for q in (lo, hi):
                a.axvline(q, color="k", lw=0.5, ls="--")
            a.set_xlabel("z [r_c]")
        ax[0].legend(fontsize=8)
        ax[0].set_ylabel("v_x [r_c/tau]")
        ax[1].set_ylabel("temperature, flow subtracted [k_BT]")
        ls, eta = results["slip_length"], results["viscosity"]
        ax[0].set_title(
            f"g = {p['g']:g}, A_sl = {p['A_sl']:g}: L_s = {ls.value:.2f} ± {ls.error:.2f} r_c, "
            f"eta = {eta.value:.2f} ± {eta.error:.2f}",
            fontsize=10,
        )
        path = save_figure(fig, out, "mdpd_wall_poiseuille.png")
        return {"plot": path}
