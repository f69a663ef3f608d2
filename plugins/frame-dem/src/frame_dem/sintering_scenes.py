"""Scene ``dem.sintering``: free sintering of a green body (thesis 3.3.3).

A periodic random packing (``dem.packing``'s generator) at ``relative_density``
is cut to a cube (or sphere) whose surface is bonded by a short non-periodic
repeat of contact formation; every pair closer than 2.001 R bonds. The body
then sinters under the pair law of :mod:`frame_dem.sintering` with the
inertia-free solver (3.21, 3.22) once for every tangential viscosity in
``etas`` (the thesis compares eta = 0 and 0.1), from the same green body.

Each run is a :class:`frame.Simulation` of the ``inertia_free`` integrator
(:func:`sintering_simulation`) with the core's checkpoints, resume, signals and
H5MD; it samples after its steps (a row at step 0 and every ``sample_every``
steps, the last step included when due) and stops at ``n_steps`` or at the first
sample with rho/rho0 >= ``rho_stop`` (``Simulation.run_until``).

Writes, per eta, ``trajectory_eta<eta>.h5`` (H5MD: frames with positions and
velocities, the centres as sintered, in a free box of the body's extent plus
2 R; the series of :class:`frame_dem.observables.SinteringObservable` under
``observables/dem_sintering``), and ``sintering.png``: rho/rho0 against t, the
densification rate against rho/rho0, rho_dot_t / rho_dot_n against rho/rho0,
Z of the inner region against rho/rho0 with Arzt (3.23), and p(Z) at the
start and the end. All quantities in the reduced units of
:mod:`frame_dem.sintering` (stated in ``summary.json``).

Staged: ``simulate`` keeps, per eta, the ``dem_sintering`` observable, Z of the
inner region at the start and the end and the bond counts; ``analyse`` and
``plot`` read only those (``frame analyse OUT --set arzt_c=2`` compares a stored
run with another Arzt constant). ``dem.sintering_mass_scan`` (staged: it keeps
the positions of every run at the comparison times) compares mass-scaled DEM
with the inertia-free solver; ``dem.sintering_crack`` (staged: its crack series
and snapshots are observables of the same run) grows a crack from a notch.

Example: ``frame run dem.sintering --set etas=0.1 --set n_steps=200``.
"""

from __future__ import annotations

import math
import os
import sys
import time

import numpy as np

from frame import At, Box, Observable, Param, Result, RunData, Scene, ValidationError
from frame.plotting import pyplot, save_figure

from .memory import (
    SOLVER_SPARSE_BYTES,
    DEMMemory,
    check_green_body_size,
    declared_particles,
    green_body_datasets,
    solver_term,
)
from .packing import cut_out, generate_packing
from .sintering import ARZT_C, ARZT_Z0, BREAK_RULES, MODELS, SinteringLaw, arzt_coordination, dihedral_angle
from .stats import coordination, p_of_z


def _float_list(text, where: str, what: str, positive: bool):
    """Comma-separated finite numbers >= 0 (> 0 if ``positive``), or a ValidationError."""
    try:
        v = [float(x) for x in str(text).split(",") if x.strip()]
    except ValueError:
        v = []
    if not v or any(not (math.isfinite(x) and (x > 0 if positive else x >= 0)) for x in v):
        raise ValidationError(
            f"{where}: {what} must be a comma-separated list of {what} {'> 0' if positive else '>= 0'}, got {text!r}"
        )
    return v


def _etas(text):
    return _float_list(text, "dem.sintering", "etas", positive=False)


def green_body_bytes_per_particle() -> int:
    """Bytes per particle of sintering a green body (engine, neighbours at the densest
    packing, the sparse solver): what the declared particle count of a file is checked with."""
    nb = SinteringScene.memory_neighbours_at(0.64)
    return int(SinteringScene.memory_per_particle + SinteringScene.memory_per_neighbour * nb + SOLVER_SPARSE_BYTES)


def read_green_body(path):
    """Centres (n, 3) [R] of the first frame of the H5MD file ``path`` (particles/all), or a
    ValidationError naming what is wrong: no such file, no positions, radii other than R = 1.
    Before any data is read, the datasets must hold their own data (no soft or external
    links, no virtual datasets or external storage: they would read other files as
    positions) and their declared shapes must fit the memory available, with a sintering
    run of the particles they declare (:func:`frame_dem.memory.check_green_body_size`)."""
    import h5py

    if not os.path.isfile(path):
        raise ValidationError(f"dem.sintering: green_body {path!r}: no such file")
    try:
        with h5py.File(path, "r") as f:
            dpos, drad = green_body_datasets(f, path)
            check_green_body_size(path, dpos, drad, green_body_bytes_per_particle())
            pos = np.array(dpos[0], float)
            rad = np.array(drad[()], float) if drad is not None else None
    except ValidationError:
        raise  # the file's own refusal (a link, a size), not a reading failure
    except (OSError, RuntimeError, KeyError, IndexError) as exc:
        raise ValidationError(
            f"dem.sintering: green_body {path!r} holds no H5MD frame of particles/all ({exc})"
        ) from None
    except (ValueError, TypeError) as exc:  # strings or other non-numbers where numbers belong
        raise ValidationError(
            f"dem.sintering: green_body {path!r}: positions and radii must be numbers ({exc})"
        ) from None
    if pos.ndim != 2 or pos.shape[1] != 3 or len(pos) < 2 or not np.all(np.isfinite(pos)):
        raise ValidationError(f"dem.sintering: green_body {path!r}: need finite (n >= 2, 3) positions, got {pos.shape}")
    if rad is not None and not np.allclose(rad, 1.0, rtol=0, atol=1e-12):
        raise ValidationError(
            f"dem.sintering: green_body {path!r}: radii from {rad.min():g} to {rad.max():g}; the "
            "sintering law is in units of R = 1"
        )
    return pos


class SinteringScene(DEMMemory, Scene):
    name = "dem.sintering"
    description = "Free sintering of a green body cut from a random packing (inertia-free solver, thesis 3.3)"
    units = "dem"
    parameters = [
        Param("n_particles", 1200, "", "particles of the periodic packing the body is cut from", low=20, kind=int),
        Param("relative_density", 0.60, "", "relative density rho0 of the packing", low=0.05, high=0.64),
        Param("seed", 1, "", "random seed of the packing", low=0, kind=int),
        Param("n_contact", 10000, "", "packing step 3: steps before the first convergence check", low=1, kind=int),
        Param(
            "contact_tolerance",
            0.05,
            "contacts/particle",
            "packing step 3 convergence tolerance",
            low=0,
            low_inclusive=False,
        ),
        Param("n_contact_max", 20000, "", "packing step 3: cap on its steps", low=1, kind=int),
        Param("shape", "cube", "", "green body cut out of the packing", kind=str, choices=("cube", "sphere")),
        Param(
            "shape_size", 0.8, "L/2", "half edge (cube) or radius (sphere) in units of half the box", low=0.2, high=1.0
        ),
        Param(
            "n_bond",
            1000,
            "",
            "steps of the non-periodic contact formation that bonds the cut surface",
            low=0,
            kind=int,
        ),
        Param(
            "model",
            "parhami_mcmeeking",
            "",
            "driving force f_s (riedel needs a Y_s: Python API only)",
            kind=str,
            choices=MODELS,
        ),
        Param(
            "gamma_b",
            0.5,
            "gamma_s",
            "grain-boundary energy; dihedral angle cos(phi) = gamma_b/(2 gamma_s)",
            low=0,
            high=2.0,
        ),
        Param(
            "etas",
            "0.0,0.1",
            "k_B T R^2/(8 Omega delta D_b)",
            "tangential viscosities eta to compare (comma separated)",
            kind=str,
        ),
        Param("c_min", 0.05, "R", "smallest neck radius of a bond", low=0, low_inclusive=False, high=1.0),
        Param("break_gap", 0.1, "R", "a bond breaks when r > 2R + break_gap", low=0),
        Param(
            "method",
            "cg",
            "",
            "inertia-free solver",
            kind=str,
            choices=("cg", "jacobi", "minres", "amg", "splu", "svd"),
        ),
        Param("rtol", 1e-8, "", "relative residual of the iterative solvers", low=0, low_inclusive=False),
        Param(
            "max_disp",
            2e-3,
            "R",
            "step control: largest displacement of a particle per Euler step",
            low=0,
            low_inclusive=False,
            high=0.1,
        ),
        Param("n_steps", 400, "", "Euler steps at most (per eta)", low=1, kind=int),
        Param("rho_stop", 1.15, "rho0", "stop when rho/rho0 reaches this", low=1.0, low_inclusive=False),
        Param(
            "inner_fraction",
            0.5,
            "",
            "share of the particles (nearest the centre) in the inner region",
            low=0.01,
            high=1.0,
        ),
        Param(
            "arzt_c",
            ARZT_C,
            "",
            "C of Arzt's Z(rho) = Z0 + C ((rho/rho0)^(1/3) - 1) (Z0 = 7.3) (analysis only)",
            low=0,
        ),
        Param("sample_every", 5, "", "observable interval [steps]", low=1, kind=int),
        Param("frame_every", 50, "", "trajectory interval [steps]", low=1, kind=int),
        Param(
            "green_body",
            "",
            "",
            "H5MD file whose first frame is the green body to sinter, radii R = 1 (a "
            "trajectory_eta*.h5 of dem.sintering: another eta on the same body; dem.packing's packing.h5 of a "
            "shape); empty: generate it from the packing parameters above",
            kind=str,
        ),
    ]
    presets = {
        "default": {},
        # the contact formation capped at 40 000 steps: the paper-size run of the README (160 000
        # would cost over an hour more on one core; Z of the inner half is 5.61 at the cap)
        "paper": {
            "n_particles": 34000,
            "shape_size": 0.85,
            "n_contact_max": 40000,
            "n_steps": 4000,
            "rho_stop": 1.3,
            "sample_every": 10,
            "frame_every": 200,
        },
    }
    analysis_parameters = ("arzt_c",)
    # the scene test's run: a 160-particle packing, 40 steps per eta
    smoke_slow = (
        True  # its own test (test_scene_runs_and_resumes_exactly) runs the smoke size and checks the re-analysis
    )
    smoke_overrides = {
        "n_particles": 160,
        "n_contact": 1000,
        "n_contact_max": 2000,
        "n_bond": 200,
        "n_steps": 40,
        "etas": "0,0.1",
        "sample_every": 2,
        "frame_every": 10,
        "shape_size": 0.9,
    }
    tradeoff_knobs = {"max_disp": "low", "rtol": "low", "n_contact": "high"}
    tradeoff_metrics = ("final_rho_ratio", "time_to_rho_common")
    term_kinds = ("dem_repulsion", "dem_contact")
    integrator_names = ("dem_overdamped", "dem_damped", "dem_grow", "inertia_free")

    @classmethod
    def check(cls, p):
        _etas(p["etas"])
        dihedral_angle(p["gamma_b"])
        if p.get("green_body"):
            read_green_body(p["green_body"])
        if p["model"] == "riedel":
            raise ValidationError(
                "dem.sintering: model 'riedel' needs a user-supplied Y_s(f, phi) (frame ships no "
                "Svoboda-Riedel-Zipse coefficients): use the Python API "
                "(frame_dem.sintering.SinteringLaw(model='riedel', y_s=...)) or "
                "model=parhami_mcmeeking"
            )

    def planned_steps(self) -> int:
        p = self.params
        sintering = p["n_steps"] * len(_etas(p["etas"]))
        return sintering if p.get("green_body") else p["n_contact_max"] + p["n_bond"] + sintering

    size_parameters = ("n_particles",)

    def estimated_particles(self) -> int | None:
        """The packing's n_particles (the green body is cut from it), or the particle count
        a green_body file declares."""
        p = self.params
        if p.get("green_body"):
            return declared_particles(p["green_body"])
        return int(p["n_particles"])

    def body_particles(self) -> int:
        """Particles of the green body: a green_body file's, or the packing's share inside the
        cut-out (cube of half edge s L/2: s^3; sphere of radius s L/2: pi/6 s^3)."""
        p = self.params
        if p.get("green_body"):
            return declared_particles(p["green_body"]) or 0
        s = p["shape_size"]
        share = s**3 if p["shape"] == "cube" else math.pi / 6.0 * s**3
        return int(math.ceil(share * p["n_particles"]))

    def memory_extras(self) -> dict:
        """The inertia-free solver on the green body."""
        return {"solver": solver_term(self.body_particles(), self.params["method"])}

    def laws(self):
        return _laws(self.params)

    def green_body(self):
        p = self.params
        if p.get("green_body"):  # dem.sintering only (the mass scan cuts its own body)
            return read_green_body(p["green_body"])
        pos, rad, box = generate_packing(
            p["n_particles"],
            p["relative_density"],
            seed=p["seed"],
            n_contact=p["n_contact"],
            contact_tolerance=p["contact_tolerance"],
            n_contact_max=p["n_contact_max"],
            backend=self.backend,
        )
        size = p["shape_size"] * 0.5 * float(box.lengths[0])
        body, _ = cut_out(pos, rad, box, p["shape"], size, height=2 * size, n_bond=p["n_bond"], backend=self.backend)
        return body

    def simulate(self, out, progress) -> RunData:
        """The green body, then one inertia-free run (3.21, 3.22) per eta: a
        :class:`frame.Simulation` of the ``inertia_free`` integrator with the
        ``dem_sintering`` observable, to ``n_steps`` or rho/rho0 >= ``rho_stop``; keeps each
        run's densification series, the inner region's Z at the start and the end, and its
        bond counts."""
        p = self.params
        t0 = time.perf_counter()
        body = self.green_body()
        t_pack = time.perf_counter() - t0
        vshape = "box" if p["shape"] == "cube" else "sphere"
        data = RunData(meta={"n_particles_body": int(len(body)), "runs": []})
        data.performance["packing_wall_seconds"] = t_pack
        for law in self.laws():
            tag = f"{law.eta:g}"
            traj = os.path.join(out, f"trajectory_eta{tag}.h5") if out else None
            sim, obs = sintering_simulation(
                self, body, law, _free_box(body), vshape, f"dem.sintering eta={tag}", traj, progress
            )
            tw = time.perf_counter()
            try:
                _run_to_rho_stop(sim, obs, p)
            finally:
                sim.close()
            if traj:
                data.files[f"trajectory_eta{tag}"] = traj
            _keep_run(data, tag, sim, obs, body)
            data.performance[f"sintering_eta{tag}"] = _run_performance(sim, time.perf_counter() - tw)
        return data

    @classmethod
    def analyse(cls, params, data) -> dict:
        """Per eta: final rho/rho0, time, rho_dot_t / rho_dot_n, Z of the inner region against
        Arzt (3.23), bonds, solver cost; the times to a common rho/rho0; the law."""
        p = params
        res = {}
        runs = _stored_runs(data)
        for r in runs:
            res.update(_run_results(p, r))
        # densification compared at a common rho/rho0 (the smallest final one)
        common = min(float(r["h"]["rho_ratio"][-1]) for r in runs)
        for r in runs:
            h = r["h"]
            t = (
                float(np.interp(common, h["rho_ratio"], h["time"]))
                if np.all(np.diff(h["rho_ratio"]) > -1e-3)
                else float(h["time"][np.argmax(h["rho_ratio"] >= common - 1e-12)])
            )
            res[f"time_to_rho_common_eta{r['tag']}"] = Result(t, None, "t0", f"time to rho/rho0 = {common:.4f}")
        res["rho_common"] = Result(common, None, "rho0", "common rho/rho0 of the time comparison")
        res["n_particles_body"] = Result(int(data.meta["n_particles_body"]))
        vshape = "box" if p["shape"] == "cube" else "sphere"
        res["rho0"] = Result(
            float(runs[0]["h"]["rho"][0]), None, "", f"relative density of the green body ({vshape} extent measure)"
        )
        law = _laws(p)[0]
        res["phi_deg"] = Result(math.degrees(law.phi), None, "deg", "dihedral angle (3.13)")
        res["units"] = Result(str(law.units()), None, "", "reduced units of the sintering law")
        res["law"] = Result(str({k: v for k, v in law.describe().items() if k != "eta"}))
        return res

    @classmethod
    def plot(cls, params, data, results, out):
        """``sintering.png``: rho/rho0(t), the densification rate, rho_dot_t / rho_dot_n and Z
        of the inner region (with Arzt (3.23)) against rho/rho0, p(Z) at the start and the end."""
        plt = pyplot()

        p = params
        runs = _stored_runs(data)
        fig, ax = plt.subplots(2, 3, figsize=(15, 8.5))
        ax = ax.ravel()
        for r in runs:
            h = r["h"]
            lab = f"eta = {r['eta']:g}"
            x = h["rho_ratio"]
            ax[0].plot(h["time"], x, label=lab)
            ax[1].semilogy(x, np.clip(h["rho_dot_over_rho"], 1e-3, None), label=lab)
            ax[2].plot(x, h["rate_t"] / h["rate_n"], label=lab)
            ax[3].plot(x, h["z_inner"], label=lab)
            pz1 = p_of_z(r["z_inner_end"])
            k = np.arange(len(pz1))
            ax[4].plot(k, pz1, "o-", label=f"{lab}, end (rho/rho0 = {x[-1]:.3f})")
        ax[4].plot(k, p_of_z(runs[0]["z_inner_start"]), "k--", label="green body")
        xs = np.linspace(1.0, max(r["h"]["rho_ratio"].max() for r in runs), 50)
        ax[3].plot(xs, arzt_coordination(xs, ARZT_Z0, p["arzt_c"]), "k--", label=f"Arzt (3.23), C = {p['arzt_c']:g}")
        ax[0].set_xlabel("t [k_B T R^4/(gamma_s Omega delta D_b)]")
        ax[0].set_ylabel("rho / rho0")
        ax[1].set_xlabel("rho / rho0")
        ax[1].set_ylabel("densification rate rho_dot/rho [1/t0]")
        ax[2].set_xlabel("rho / rho0")
        ax[2].set_ylabel("rho_dot_t / rho_dot_n")
        ax[3].set_xlabel("rho / rho0")
        ax[3].set_ylabel("Z, inner region")
        ax[4].set_xlabel("Z")
        ax[4].set_ylabel("p(Z), inner region")
        for a in ax[:5]:
            a.legend(fontsize=8)
        ax[5].axis("off")
        ax[5].text(
            0.0,
            0.95,
            f"dem.sintering: N = {int(results['n_particles_body'].value)}, "
            f"rho0 = {results['rho0'].value:.3f}\nphi = {results['phi_deg'].value:.1f} deg, "
            f"{p['model']}, c_min = {p['c_min']} R\nsolver {p['method']}, max_disp = {p['max_disp']} R",
            va="top",
            fontsize=10,
        )
        path = save_figure(fig, out, "sintering.png")
        return {"plot": path}


def _laws(p) -> list:
    """The sintering law of every eta in ``etas`` (dem.sintering, dem.sintering_crack)."""
    rule = p.get("break_rule", "gap")  # dem.sintering_crack's parameters: the others keep the gap rule
    sigma_c = p.get("sigma_c", 0.0) or None  # 0: the law's default strength
    return [
        SinteringLaw(
            phi=dihedral_angle(p["gamma_b"]),
            eta=eta,
            model=p["model"],
            c_min=p["c_min"],
            break_gap=p["break_gap"],
            break_rule=rule,
            sigma_c=sigma_c if rule == "force" else None,
        )
        for eta in _etas(p["etas"])
    ]


def _free_box(body):
    """The non-periodic box of a free green body's frames: its extent plus 2 R on every
    side (the centres are not shifted: the sintered positions stay those of the body)."""
    from frame import Box

    return Box(body.max(0) - body.min(0) + 4.0, [False] * 3)


def sintering_simulation(scene, body, law, box, shape, label, trajectory, progress, observables=()):
    """(Simulation, its :class:`frame_dem.observables.SinteringObservable`) of one inertia-free
    run (3.21, 3.22) of ``body`` [R] under ``law`` in ``box`` (its periodic axes are the
    solver's): the ``inertia_free`` integrator with the scene's solver parameters, samples
    every ``sample_every`` steps, frames every ``frame_every`` (H5MD ``trajectory`` or None)."""
    from frame import ForceField, Simulation, System

    from .integrators import InertiaFree
    from .observables import SinteringObservable

    p = scene.params
    integ = InertiaFree(dt=p["max_disp"], law=law, method=p["method"], rtol=p["rtol"], max_disp=p["max_disp"])
    obs = SinteringObservable(every=p["sample_every"], shape=shape, inner_fraction=p.get("inner_fraction", 0.5))
    sim = Simulation(
        System(body, box, units="dem"),
        ForceField([]),
        integ,
        backend=scene.make_backend(),
        observables=[obs, *observables],
        trajectory=trajectory,
        trajectory_every=p["frame_every"],
        progress=progress,
        parameters={**dict(p), "eta": law.eta},
        label=label,
    )
    return sim, obs


def _run_to_rho_stop(sim, obs, p) -> None:
    """``n_steps`` Euler steps, or fewer: the run stops at the first sample (every
    ``sample_every`` steps) with rho/rho0 >= ``rho_stop``."""

    def dense(_sim):
        rho = obs.series.get("rho_ratio", [])
        return bool(rho) and obs.steps[-1] == _sim.step and rho[-1] >= p["rho_stop"]

    sim.run_until(dense, p["n_steps"], every=p["sample_every"])


def _run_performance(sim, wall) -> dict:
    """Wall seconds, steps, the solver's seconds and its peak memory of one run."""
    impl = sim.engine.providers("inertia_free")[0]
    return {
        "wall_seconds": wall,
        "steps": int(sim.step),
        "solver_seconds": impl.solver_seconds,
        "memory_bytes_peak": impl.memory_bytes,
        "memory_bytes_per_particle": impl.memory_bytes / sim.system.n,
    }


def _keep_run(data, tag, sim, obs, body) -> None:
    """One sintering run in the run data: its ``dem_sintering`` observable (under
    ``sintering_eta<tag>``), Z of the inner region at the start (the green body's bonds)
    and the end, and (meta) eta, bonds, steps and time at the end."""
    from .sintering import Bonds

    impl = sim.engine.providers("inertia_free")[0]
    bonds0 = Bonds(len(body))
    bonds0.update(body, impl.law, impl.box)
    g = f"sintering/eta{tag}"
    data.add_observable(obs, key=f"sintering_eta{tag}")
    data.arrays[f"{g}/z_inner_start"] = coordination(len(body), bonds0.pairs())[obs.inner]
    data.arrays[f"{g}/z_inner_end"] = coordination(len(body), impl.bonds.pairs())[obs.inner]
    data.meta["runs"].append(
        {
            "tag": tag,
            "eta": impl.law.eta,
            "steps": int(sim.step),
            "time": float(sim.engine.time),
            "bonds_formed": int(impl.bonds.formed),
            "bonds_broken": int(impl.bonds.broken),
        }
    )


def _series(obs) -> dict:
    """The densification series of a ``dem_sintering`` observable as arrays, with ``step``,
    ``time`` and ``solve_seconds``."""
    h = {k: obs.array(k) for k in obs.series}
    h["step"] = np.asarray(obs.steps, np.int64)
    h["time"] = np.asarray(obs.times, float)
    h["solve_seconds"] = np.asarray(obs.solve_seconds, float)
    return h


def _stored_runs(data) -> list:
    """The runs kept by :func:`_keep_run`, in order: their meta with ``h`` (the series)
    and the arrays of the run added."""
    out = []
    for m in data.meta["runs"]:
        g = data.group(f"sintering/eta{m['tag']}")
        h = _series(data.observable(f"sintering_eta{m['tag']}"))
        out.append({**m, **g, "h": h})
    return out


def _run_results(p, r) -> dict:
    """The results of one eta (suffix ``_eta<tag>``) from its stored series."""
    h = r["h"]
    late = h["rho_ratio"] > 1.0 + 0.1 * (h["rho_ratio"][-1] - 1.0)
    ratio = h["rate_t"][late] / h["rate_n"][late]
    sfx = f"_eta{r['tag']}"
    return {
        f"final_rho_ratio{sfx}": Result(
            float(h["rho_ratio"][-1]), None, "rho0", f"rho/rho0 at the last sample, step {int(h['step'][-1])}"
        ),
        f"final_time{sfx}": Result(float(h["time"][-1]), None, "t0", "sintering time of the last sample"),
        f"tangential_over_radial{sfx}": Result(
            float(np.mean(ratio)),
            float(np.std(ratio) / math.sqrt(len(ratio))),
            "",
            "mean rho_dot_t / rho_dot_n after the first 10 % of the "
            "densification (error: standard error of the samples)",
        ),
        f"z_inner_final{sfx}": Result(float(h["z_inner"][-1]), None, "", "mean Z of the inner region"),
        f"z_arzt_final{sfx}": Result(
            float(arzt_coordination(h["rho_ratio"][-1], ARZT_Z0, p["arzt_c"])),
            None,
            "",
            "Arzt (3.23) at the final rho/rho0",
        ),
        f"bonds_formed{sfx}": Result(int(r["bonds_formed"])),
        f"bonds_broken{sfx}": Result(int(r["bonds_broken"])),
        f"solver_iterations_mean{sfx}": Result(
            float(np.mean(h["iterations"])), None, "", f"{p['method']} iterations per solve"
        ),
        f"solver_seconds_per_step{sfx}": Result(
            float(np.mean(h["solve_seconds"])), None, "s", "assembly + setup + solve per Euler step"
        ),
        f"steps{sfx}": Result(int(r["steps"])),
    }


def _masses(text):
    return sorted(set(_float_list(text, "dem.sintering_mass_scan", "masses", positive=True)), reverse=True)


class SinteringMassScanScene(SinteringScene):
    name = "dem.sintering_mass_scan"
    # none of its parameters is read by the analysis alone
    analysis_parameters = ()
    # the scene test's run: three masses to 2e-6 t0
    smoke_slow = True  # its own test (test_mass_scan_scene_deviation_shrinks_with_mass) runs the smoke size and checks the re-analysis
    smoke_overrides = {
        "n_particles": 160,
        "n_contact": 1000,
        "n_contact_max": 2000,
        "n_bond": 200,
        "masses": "1e-8,1e-9,1e-10",
        "t_end": 2e-6,
        "n_samples": 4,
    }
    description = "Mass-scaled DEM against the inertia-free solver on the same green body (thesis 3.3.2)"
    parameters = [
        q
        for q in SinteringScene.parameters
        if q.name
        not in (
            "etas",
            "n_steps",
            "rho_stop",
            "sample_every",
            "frame_every",
            "inner_fraction",
            "arzt_c",
            "shape",
            "shape_size",
            "green_body",
            "max_disp",
        )
    ] + [
        Param("shape", "sphere", "", "green body cut out of the packing", kind=str, choices=("cube", "sphere")),
        Param(
            "shape_size", 0.8, "L/2", "half edge (cube) or radius (sphere) in units of half the box", low=0.2, high=1.0
        ),
        Param("eta", 0.1, "k_B T R^2/(8 Omega delta D_b)", "tangential viscosity", low=0),
        Param(
            "masses",
            "1e-8,1e-9,1e-10,3e-11",
            "(k_B T)^2 R^8/(gamma_s Omega^2 delta^2 D_b^2)",
            "artificial masses (comma separated)",
            kind=str,
        ),
        Param("t_end", 4e-6, "t0", "sintering time compared", low=0, low_inclusive=False),
        Param("n_samples", 8, "", "comparison times (evenly spaced up to t_end)", low=2, kind=int),
        Param(
            "dt_safety",
            0.5,
            "",
            "velocity Verlet step as a fraction of the dashpot stability limit",
            low=0,
            low_inclusive=False,
            high=1.0,
        ),
        Param("c_max", 0.6, "R", "largest neck the stability limit assumes", low=0, low_inclusive=False),
        Param("max_disp", 5e-4, "R", "inertia-free step control", low=0, low_inclusive=False, high=0.1),
        Param("skin", 0.2, "R", "Verlet skin of the DEM runs", low=0, low_inclusive=False),
    ]
    presets = {
        "default": {},
        "paper": {"n_particles": 1200, "masses": "1e-8,1e-9,1e-10,3e-11,1e-11", "t_end": 2e-5, "n_samples": 16},
    }
    tradeoff_knobs = {"dt_safety": "low"}
    tradeoff_metrics = ()
    term_kinds = ("dem_repulsion", "dem_contact", "dem_sintering")
    integrator_names = ("dem_overdamped", "dem_damped", "dem_grow", "inertia_free", "velocity_verlet")

    @classmethod
    def check(cls, p):
        _masses(p["masses"])
        dihedral_angle(p["gamma_b"])
        if p["model"] != "parhami_mcmeeking":
            raise ValidationError("dem.sintering_mass_scan: the dem_sintering term implements parhami_mcmeeking")

    def backend_preferences(self) -> dict:
        return {"skin": self.params["skin"]}

    def memory_extras(self) -> dict:
        """The solver, and the positions (and velocities) of every run at every comparison time."""
        from frame.memory import term

        p = self.params
        n = self.body_particles()
        runs = 1 + 2 * len(_masses(p["masses"]))
        kept = term(
            p["n_samples"] * runs * n * 24,
            f"{p['n_samples']} times x {runs} position sets x {n} body particles x 24 B",
            ("n_samples", "masses", "n_particles"),
        )
        return {**super().memory_extras(), "kept_positions": kept}

    def planned_steps(self) -> int:
        p = self.params
        law = SinteringLaw(eta=p["eta"], c_min=p["c_min"])
        from .mass_scaling import mass_dt

        steps = sum(
            int(math.ceil(p["t_end"] / mass_dt(m, law, p["t_end"], p["c_max"], p["dt_safety"])))
            for m in _masses(p["masses"])
        )
        return p["n_contact_max"] + p["n_bond"] + steps

    def simulate(self, out, progress) -> RunData:
        """The green body, the inertia-free reference (3.21) to each comparison time, then
        mass-scaled DEM for every mass; keeps the body and the positions of every run at
        the comparison times, each DEM run's time step and step count."""
        from .mass_scaling import run_mass_scaled

        p = self.params
        body = self.green_body()
        law = SinteringLaw(phi=dihedral_angle(p["gamma_b"]), eta=p["eta"], c_min=p["c_min"], break_gap=p["break_gap"])
        ts = np.linspace(0.0, p["t_end"], p["n_samples"] + 1)
        tw = time.perf_counter()
        ref, steps = self._inertia_free_reference(body, law, ts[1:], progress)
        data = RunData(meta={"mass_runs": {}})
        data.performance["inertia_free"] = {"steps": steps, "wall_seconds": time.perf_counter() - tw}
        data.arrays["body/positions"] = np.asarray(body, float)
        data.arrays["inertia_free/positions"] = np.asarray(ref)
        for m in _masses(p["masses"]):
            tw = time.perf_counter()
            dt, done, states = run_mass_scaled(
                body,
                law,
                m,
                ts[1:],
                backend=self.make_backend(),
                c_max=p["c_max"],
                safety=p["dt_safety"],
                label=f"dem.sintering_mass_scan m={m:g}",
                progress=progress,
            )
            data.arrays[f"mass_scaled/m{m:g}/positions"] = np.asarray([q for q, _ in states])
            data.meta["mass_runs"][f"{m:g}"] = {"dt": dt, "steps": done}
            data.performance[f"m{m:g}"] = {"steps": done, "dt": dt, "wall_seconds": time.perf_counter() - tw}
        return data

    def _inertia_free_reference(self, body, law, times, progress):
        """(positions at each of ``times``, steps): the ``inertia_free`` integrator (3.21,
        3.22) under one :class:`frame.Simulation`, its steps cut to reach each time exactly
        (the integrator's ``t_end`` moved on between the runs; a step past it has dt = 0);
        the positions kept by a :class:`frame_dem.observables.PositionsAtTimes`."""
        from frame import ForceField, Simulation, System

        from .integrators import InertiaFree
        from .observables import PositionsAtTimes

        p = self.params
        integ = InertiaFree(dt=p["max_disp"], law=law, method=p["method"], rtol=p["rtol"], max_disp=p["max_disp"])
        at = PositionsAtTimes(times)
        sim = Simulation(
            System(body, _free_box(body), units="dem"),
            ForceField([]),
            integ,
            backend=self.make_backend(),
            observables=[at],
            progress=progress,
            label="dem.sintering_mass_scan inertia-free",
        )
        impl = sim.engine.providers("inertia_free")[0]
        for t in times:
            impl.t_end = float(t)
            sim.run_until(lambda s, t=t: s.engine.time >= t, 10**7, every=1)
        sim.close()
        return list(at.series["positions"]), int(sim.step)

    @classmethod
    def analyse(cls, params, data) -> dict:
        """Per mass the largest and the final deviation of rho/rho0 from the inertia-free run;
        whether it shrinks with the mass; the body's size and the proposed mass."""
        from .mass_scaling import body_size, propose_mass

        p = params
        ts, ref, curves = _mass_scan_curves(p, data)
        masses = _masses(p["masses"])
        devs, res = [], {}
        for m in masses:
            rho = curves[m]
            run = data.meta["mass_runs"][f"{m:g}"]
            dev = float(np.max(np.abs(rho - ref)))
            devs.append(dev)
            res[f"deviation_m{m:g}"] = Result(
                dev,
                None,
                "rho0",
                f"max |rho_m - rho_IF| / rho0 over t <= {p['t_end']:g} (dt = {run['dt']:.3g}, {run['steps']} steps)",
            )
            res[f"deviation_end_m{m:g}"] = Result(
                float(abs(rho[-1] - ref[-1])), None, "rho0", "|rho_m - rho_IF| / rho0 at t_end"
            )
        body = data.arrays["body/positions"]
        res["masses"] = Result(np.array(masses), None, "mass unit")
        res["deviations"] = Result(np.array(devs), None, "rho0")
        res["deviation_monotone"] = Result(
            bool(np.all(np.diff(devs) < 0)), None, "", "the deviation shrinks with every smaller mass"
        )
        res["densification_inertia_free"] = Result(
            float(ref[-1] - 1.0), None, "rho0", "rho/rho0 - 1 of the inertia-free run at t_end"
        )
        res["proposed_mass"] = Result(
            propose_mass(body), None, "mass unit", "m ~ 1/L^2 from the thesis' 8.6e-11 for its 381-particle body"
        )
        res["n_particles_body"] = Result(int(len(body)))
        res["body_size"] = Result(body_size(body), None, "R", "largest edge of the box extent measure")
        return res

    @classmethod
    def plot(cls, params, data, results, out):
        """``mass_scan.png``: rho/rho0(t) of every run, and the deviation against the mass."""
        plt = pyplot()

        ts, ref, curves = _mass_scan_curves(params, data)
        masses, devs = results["masses"].value, results["deviations"].value
        fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
        ax[0].plot(ts, ref, "k-", lw=2, label="inertia-free (3.21)")
        for m in masses:
            ax[0].plot(ts, curves[m], "o-", ms=3, label=f"m = {m:g}")
        ax[0].set_xlabel("t [t0]")
        ax[0].set_ylabel("rho / rho0")
        ax[0].legend(fontsize=8)
        ax[1].loglog(masses, devs, "o-")
        ax[1].set_xlabel("mass m")
        ax[1].set_ylabel("max |rho_m - rho_IF| / rho0")
        ax[1].set_title(f"N = {int(results['n_particles_body'].value)}, L = {results['body_size'].value:.1f} R")
        path = save_figure(fig, out, "mass_scan.png")
        return {"plot": path}


def _mass_scan_curves(p, data):
    """(comparison times, rho/rho0 of the inertia-free run, {mass: rho/rho0 of its DEM run})
    from the stored positions, with the extent volume measure of the body's shape."""
    from .sintering import relative_density

    vshape = "box" if p["shape"] == "cube" else "sphere"
    rho0 = relative_density(data.arrays["body/positions"], vshape)
    ts = np.linspace(0.0, p["t_end"], p["n_samples"] + 1)

    def curve(positions):
        return np.array([1.0] + [relative_density(q, vshape) / rho0 for q in positions])

    ref = curve(data.arrays["inertia_free/positions"])
    curves = {m: curve(data.arrays[f"mass_scaled/m{m:g}/positions"]) for m in _masses(p["masses"])}
    return ts, ref, curves


class SinteringCrackScene(SinteringScene):
    """``dem.sintering_crack`` (thesis 3.3.4): a notched green body, periodic (clamped)
    along x, free in y and z, sintered with the inertia-free solver for each eta.

    Body: the slab |y - c| < width/2, |z - c| < height/2 of a periodic packing (the full
    box along x, which stays periodic at the box length: the clamp), its free surfaces
    bonded by a short contact formation periodic in x only; notch: the particles with
    |x - x_c| < notch_width/2 and z above the top minus ``notch_depth`` removed.
    Observables: crack length (the depth below the top surface down to which no bond
    crosses the notch plane x = x_c, in slices of 1 R), the bonds of t = 0 broken within
    ``crack_band`` of the notch plane and elsewhere (damage off the plane, which the
    crack length does not see), bonds across every section x = const at the start and the end (where
    the body tears; stderr warns when a section away from the notch is the weakest), local stress (3.24) with
    V_loc = V_z V(t)/V(0), V_z = (4/3) pi R^3 / rho0, V = L_x L_y L_z (extent measures in y
    and z), its norm (3.25) in units of pi^(2/3) gamma_s / (3^(1/6) R); frames; side views
    (x-z) coloured by ||sigma_i|| and by Z at the start, the middle and the end."""

    name = "dem.sintering_crack"
    analysis_parameters = ()
    # the scene test's run: a 600-particle packing, 20 steps per eta
    smoke_slow = True  # its own test (test_crack_scene_runs_and_stress_vanishes_at_eta0) checks the re-analysis
    smoke_overrides = {
        "n_particles": 600,
        "n_contact": 1000,
        "n_contact_max": 2000,
        "n_bond": 200,
        "n_steps": 20,
        "sample_every": 5,
        "frame_every": 10,
    }
    description = "Crack growth from a notch in a green body clamped along x (inertia-free sintering, thesis 3.3.4)"
    parameters = [
        q
        for q in SinteringScene.parameters
        if q.name
        not in (
            "shape",
            "shape_size",
            "inner_fraction",
            "arzt_c",
            "rho_stop",
            "relative_density",
            "n_particles",
            "green_body",
        )
    ] + [
        Param("n_particles", 3000, "", "particles of the periodic packing the slab is cut from", low=50, kind=int),
        Param("relative_density", 0.48, "", "relative density of the packing", low=0.05, high=0.64),
        Param("width", 0.7, "L", "slab width along y in units of the box edge L", low=0.1, high=1.0),
        Param("height", 0.8, "L", "slab height along z in units of the box edge L", low=0.1, high=1.0),
        Param(
            "notch_depth",
            0.5,
            "height",
            "notch depth from the top in units of the slab height (at 0.3 the "
            "default slab tears at a random weak section instead)",
            low=0.0,
            high=0.9,
        ),
        Param("notch_width", 2.5, "R", "notch width along x", low=0.0),
        Param(
            "crack_band",
            3.0,
            "R",
            "half-width of the band about the notch plane whose broken bonds count "
            "as the crack's (bonds_broken_near_notch)",
            low=0.0,
        ),
        Param("rho_stop", 10.0, "rho0", "stop when rho/rho0 reaches this", low=1.0, low_inclusive=False),
        Param(
            "break_rule",
            "gap",
            "",
            "gap: a bond breaks when r > 2R + break_gap; force: also when its tension exceeds sigma_c pi c^2",
            kind=str,
            choices=BREAK_RULES,
        ),
        Param(
            "sigma_c",
            0.0,
            "gamma_s/R",
            "tensile strength of break_rule=force; 0: f_s/(pi c_min^2), the stress of the smallest neck at "
            "rest (frame_dem.sintering)",
            low=0,
        ),
    ]
    presets = {
        "default": {},
        # the contact formation capped at 20 000 steps as in the default: the README's paper-size run
        "paper": {
            "n_particles": 60000,
            "n_contact_max": 20000,
            "n_steps": 4000,
            "sample_every": 20,
            "frame_every": 200,
        },
    }
    tradeoff_knobs = {"max_disp": "low"}
    tradeoff_metrics = ()

    @classmethod
    def check(cls, p):
        _etas(p["etas"])
        dihedral_angle(p["gamma_b"])
        if p["model"] == "riedel":
            raise ValidationError("dem.sintering_crack: model 'riedel' needs a user-supplied Y_s (Python API)")

    def planned_steps(self) -> int:
        p = self.params
        return p["n_contact_max"] + p["n_bond"] + p["n_steps"] * len(_etas(p["etas"]))

    def body_particles(self) -> int:
        """The packing's share inside the slab |y - c| < width L/2, |z - c| < height L/2."""
        p = self.params
        return int(math.ceil(p["width"] * p["height"] * p["n_particles"]))

    def notched_body(self):
        from frame import Box

        from .packing import form_contacts

        p = self.params
        pos, rad, box = generate_packing(
            p["n_particles"],
            p["relative_density"],
            seed=p["seed"],
            n_contact=p["n_contact"],
            contact_tolerance=p["contact_tolerance"],
            n_contact_max=p["n_contact_max"],
            backend=self.backend,
        )
        L = float(box.lengths[0])
        pos = np.mod(pos, L)
        c = 0.5 * L
        keep = (np.abs(pos[:, 1] - c) < 0.5 * p["width"] * L) & (np.abs(pos[:, 2] - c) < 0.5 * p["height"] * L)
        pos = pos[keep]
        top = pos[:, 2].max()
        depth = p["notch_depth"] * (top - pos[:, 2].min())
        notch = (np.abs(pos[:, 0] - c) < 0.5 * p["notch_width"]) & (pos[:, 2] > top - depth)
        pos = pos[~notch]
        slab_box = Box([L, L, L], [True, False, False])
        if p["n_bond"] > 0:
            pos = form_contacts(
                pos,
                slab_box,
                np.ones(len(pos)),
                n_steps=p["n_bond"],
                max_steps=4 * p["n_bond"],
                target_connected=0.99,
                backend=self.backend,
            )
            pos[:, 0] = np.mod(pos[:, 0], L)
        return pos, slab_box, c, top - depth

    def simulate(self, out, progress) -> RunData:
        """The notched slab, then one inertia-free run (3.21, 3.22) per eta through
        :func:`sintering_simulation` (periodic along x) with the crack observable every
        sample and the snapshot observable at the start and the middle; keeps their
        series, the snapshot at the end, the bonds across every section x = const at the
        start and the end, and the geometry."""
        p = self.params
        t0 = time.perf_counter()
        body, box, xc, z_tip0 = self.notched_body()
        geo = _crack_geometry(body, box, xc, p["crack_band"])
        data = RunData(meta={**geo, "n_particles_body": int(len(body)), "notch_tip_z": float(z_tip0), "runs": []})
        data.performance["packing_wall_seconds"] = time.perf_counter() - t0
        frame_box = Box([geo["L"], geo["hi"][1] - geo["lo"][1], geo["hi"][2] - geo["lo"][2]], [True, False, False])
        middle = max(p["sample_every"], (p["n_steps"] // 2) // p["sample_every"] * p["sample_every"])
        for law in self.laws():
            tag = f"{law.eta:g}"
            traj = os.path.join(out, f"trajectory_eta{tag}.h5") if out else None
            crack = NotchCrack(geo, every=p["sample_every"])
            snaps = CrackSnapshots(geo, every=At((0, middle)))
            sim, obs = sintering_simulation(
                self, body, law, frame_box, "box", f"dem.sintering_crack eta={tag}", traj, progress, (crack, snaps)
            )
            tw = time.perf_counter()
            try:
                _run_to_rho_stop(sim, obs, p)
            finally:
                sim.close()
            if traj:
                data.files[f"trajectory_eta{tag}"] = traj
            _keep_crack_run(data, tag, sim, obs, crack, snaps, geo, body)
            _warn_weakest_section(data, tag, geo)
            data.performance[f"crack_eta{tag}"] = _run_performance(sim, time.perf_counter() - tw)
        return data

    @classmethod
    def analyse(cls, params, data) -> dict:
        """Per eta: bonds across the notch plane and the weakest other plane, the crack
        length (start, end, growth), final rho/rho0, the bonds of t = 0 broken near the
        notch and elsewhere, ||sigma_i|| (3.25) at the end; the body and the notch."""
        p = params
        m = data.meta
        res = {}
        for r in m["runs"]:
            res.update(_crack_results(p, data, r))
        res["n_particles_body"] = Result(int(m["n_particles_body"]))
        res["rho0"] = Result(float(m["rho0"]), None, "", "L_x L_y L_z extent volume")
        res["notch_tip_depth"] = Result(float(m["top"] - m["notch_tip_z"]), None, "R")
        return res

    @classmethod
    def plot(cls, params, data, results, out):
        """``crack_length.png`` (crack length and broken bonds against t, bonds across the
        sections at the start and the end) and ``crack_stress.png``, ``crack_coordination.png``
        (x-z and x-y views coloured by ||sigma_i|| and by Z at the start, middle and end)."""
        runs = [_stored_crack_run(data, r) for r in data.meta["runs"]]
        files = {"crack_length_plot": _plot_crack_length(runs, data.meta, out)}
        for what, key, cmap in (("stress", "stress_norm", "viridis"), ("coordination", "z", "plasma")):
            files[f"crack_{what}_plot"] = _plot_crack_views(runs, what, key, cmap, out)
        return files


_STRESS_UNIT = math.pi ** (2 / 3) / 3 ** (1 / 6)  # pi^(2/3) gamma_s / (3^(1/6) R) in gamma_s / R


def _crack_geometry(body, box, xc, band) -> dict:
    """The numbers of the notched slab the crack analysis reads (JSON): box edge ``L``
    along x [R], notch plane ``xc``, top and bottom of the body at t = 0, the frame offset
    ``lo``/``hi`` (extent plus 2 R), ``v0`` = L_x L_y L_z (extent measures in y, z),
    ``rho0`` and V_z = (4/3) pi R^3 / rho0 of (3.24), ``band`` (crack_band)."""
    from . import extent

    L = float(box.lengths[0])
    v0 = L * extent.rod_length(body[:, 1]) * extent.rod_length(body[:, 2])
    rho0 = len(body) * 4.0 / 3.0 * math.pi / v0
    return {
        "L": L,
        "xc": float(xc),
        "top": float(body[:, 2].max()),
        "bottom": float(body[:, 2].min()),
        "lo": (body.min(0) - 2.0).tolist(),
        "hi": (body.max(0) + 2.0).tolist(),
        "v0": float(v0),
        "rho0": float(rho0),
        "vz": float(4.0 / 3.0 * math.pi / rho0),
        "band": float(band),
    }


def _crack_volume(q, L) -> float:
    """V = L_x L_y L_z: the clamped box edge along x, extent measures (3.26) in y and z."""
    from . import extent

    return L * extent.rod_length(q[:, 1]) * extent.rod_length(q[:, 2])


def _crossing(q, pairs, xp, L):
    """Which bonds cross the plane x = xp (periodic along x)."""
    d = q[pairs[:, 0]] - q[pairs[:, 1]]
    d[:, 0] -= L * np.round(d[:, 0] / L)
    x0 = q[pairs[:, 1], 0]
    x1 = x0 + d[:, 0]
    return ((x0 - xp) * (x1 - xp) < 0) | ((x0 - xp - L) * (x1 - xp - L) < 0) | ((x0 - xp + L) * (x1 - xp + L) < 0)


def _section_planes(L):
    """Section planes x = const about 1 R apart."""
    return (np.arange(int(L)) + 0.5) * L / int(L)


def _sections(q, pairs, L):
    """Bonds crossing each section plane: where the body can tear."""
    return np.array([int(_crossing(q, pairs, xp, L).sum()) for xp in _section_planes(L)])


def _crack_length(q, pairs, geo) -> float:
    """Depth below the top (at t = 0) to which no bond crosses the notch plane x = xc,
    in slices of 1 R [R]."""
    cross = _crossing(q, pairs, geo["xc"], geo["L"])
    zc = 0.5 * (q[pairs[:, 0], 2] + q[pairs[:, 1], 2])[cross]
    zs = np.arange(geo["top"], geo["bottom"], -1.0)
    for k, z in enumerate(zs):
        if np.any((zc <= z) & (zc > z - 1.0)):
            return float(k * 1.0)
    return float(geo["top"] - geo["bottom"])


def _near_notch(pos0, pairs0, geo):
    """Which bonds (of ``pairs0`` at the positions ``pos0``) have their midpoint within
    ``band`` of the notch plane (periodic along x)."""
    L = geo["L"]
    d0 = pos0[pairs0[:, 1], 0] - pos0[pairs0[:, 0], 0]
    mid0 = pos0[pairs0[:, 0], 0] + 0.5 * (d0 - L * np.round(d0 / L))
    return np.abs((mid0 - geo["xc"] + 0.5 * L) % L - 0.5 * L) <= geo["band"]


def _initial_bonds(sim):
    """The bonds of a sintering simulation's initial system (as its integrator forms
    them: law and periodic box of the system), and the unwrapped initial positions."""
    from .sintering import Bonds, SinteringLaw

    s = sim.system
    pos = s.positions + s.images * s.box.lengths
    law = sim.integrator.law or SinteringLaw()
    bonds = Bonds(s.n)
    bonds.update(pos, law, s.box if s.box.periodic.any() else None)
    return bonds, pos


class _CrackObservable(Observable):
    """What the crack observables share: the notch geometry (kept in the context for the
    re-analysis), the unwrapped positions and the ``inertia_free`` step's solve."""

    def __init__(self, geometry: dict, every=1, name=None):
        super().__init__(every, name)
        self.geo = dict(geometry)
        self.requires = frozenset({"positions", "images", "inertia_free_step"})

    def context(self):
        return {**super().context(), "geometry": self.geo}

    def restore_context(self, ctx):
        super().restore_context(ctx)
        self.geo = dict(ctx["geometry"])


class NotchCrack(_CrackObservable):
    """Crack growth from the notch of ``dem.sintering_crack`` (thesis 3.3.4), per sample:
    ``crack_length`` [R] (:func:`_crack_length`), ``broken_near_notch`` and
    ``broken_elsewhere``: the bonds of t = 0 within ``band`` of the notch plane, and the
    others, that are gone (stateless: a resumed run counts the same). Needs the
    ``inertia_free`` integrator (quantity ``inertia_free_step``)."""

    name = "dem_crack"

    def setup(self, sim):
        bonds, pos0 = _initial_bonds(sim)
        near = _near_notch(pos0, bonds.pairs(), self.geo)
        self.n = int(sim.system.n)
        self.lengths = np.asarray(sim.system.box.lengths, float).copy()
        self.near0, self.far0 = bonds.keys[near], bonds.keys[~near]

    def sample(self, st):
        step = st.extra["inertia_free_step"]
        q = st.positions + st.images * self.lengths
        pairs = step["pairs"]
        keys = pairs[:, 0] * self.n + pairs[:, 1]
        return {
            "crack_length": _crack_length(q, pairs, self.geo),
            "broken_near_notch": len(self.near0) - int(np.isin(self.near0, keys).sum()),
            "broken_elsewhere": len(self.far0) - int(np.isin(self.far0, keys).sum()),
        }


def _crack_snapshot(q, v, pairs, law, box, geo) -> dict:
    """Positions in the frame box (x wrapped, y and z from ``lo``), ||sigma_i|| (3.24,
    3.25) with V_loc = V_z V(t)/V(0) in units of pi^(2/3) gamma_s / (3^(1/6) R), and Z of
    the state ``q`` (unwrapped), ``v`` (the solve (3.21) there), ``pairs`` (bonded)."""
    from .sintering import local_stress, separation

    n = len(q)
    rij = separation(q, pairs, box)
    F = law.pair_forces(rij, v[pairs[:, 0]] - v[pairs[:, 1]])
    _, norm = local_stress(pairs, F, rij, geo["vz"] * _crack_volume(q, geo["L"]) / geo["v0"], n)
    lo = geo["lo"]
    wrapped = np.column_stack([np.mod(q[:, 0], geo["L"]), q[:, 1] - lo[1], q[:, 2] - lo[2]])
    return {"positions": wrapped, "stress_norm": norm / _STRESS_UNIT, "z": coordination(n, pairs)}


class CrackSnapshots(_CrackObservable):
    """Snapshots of ``dem.sintering_crack`` at the steps of its trigger (the start and the
    middle): :func:`_crack_snapshot` of the sampled state (positions, ||sigma_i||, Z)."""

    name = "dem_crack_snapshots"

    def setup(self, sim):
        from .sintering import SinteringLaw

        box = sim.system.box
        self.law = sim.integrator.law or SinteringLaw()
        self.box = box if box.periodic.any() else None
        self.lengths = np.asarray(box.lengths, float).copy()

    def sample(self, st):
        step = st.extra["inertia_free_step"]
        q = st.positions + st.images * self.lengths
        return _crack_snapshot(q, step["v"], step["pairs"], self.law, self.box, self.geo)


def _keep_crack_run(data, tag, sim, obs, crack, snaps, geo, body) -> None:
    """One crack run in the run data: its observables (``sintering_eta<tag>``,
    ``crack_eta<tag>``, ``snapshots_eta<tag>``), the snapshot at the end (unless the middle
    one is at the last step), the section bonds at the start and the end, and (meta) the
    run's eta, steps, time, bonds broken and the t = 0 bond counts near the notch and elsewhere."""
    impl = sim.engine.providers("inertia_free")[0]
    g = f"crack/eta{tag}"
    data.add_observable(obs, key=f"sintering_eta{tag}")
    data.add_observable(crack, key=f"crack_eta{tag}")
    data.add_observable(snaps, key=f"snapshots_eta{tag}")
    bonds0, pos0 = _initial_bonds(sim)
    near = _near_notch(pos0, bonds0.pairs(), geo)
    st = sim.engine.fetch({"positions", "images", "inertia_free_step"})
    q = st.positions + st.images * np.asarray(sim.system.box.lengths, float)
    step = st.extra["inertia_free_step"]
    if snaps.steps[-1] != sim.step:
        end = _crack_snapshot(q, step["v"], step["pairs"], impl.law, impl.box, geo)
        for k, v in end.items():
            data.arrays[f"{g}/end/{k}"] = v
    data.arrays[f"{g}/sections_start"] = _sections(pos0, bonds0.pairs(), geo["L"])
    data.arrays[f"{g}/sections_end"] = _sections(q, step["pairs"], geo["L"])
    data.meta["runs"].append(
        {
            "tag": tag,
            "eta": impl.law.eta,
            "steps": int(sim.step),
            "time": float(sim.engine.time),
            "bonds_broken": int(impl.bonds.broken),
            "bonds_near_notch": int(near.sum()),
            "bonds_elsewhere": int((~near).sum()),
        }
    )


def _stored_crack_run(data, r) -> dict:
    """One run kept by :func:`_keep_crack_run`: its meta with ``h`` (the sintering and
    crack series), ``snaps`` (step, time, snapshot dict: start, middle, end) and the
    section bonds ``sec0``, ``sec1``."""
    tag = r["tag"]
    h = _series(data.observable(f"sintering_eta{tag}"))
    crack = data.observable(f"crack_eta{tag}")
    h.update({k: crack.array(k) for k in crack.series})
    so = data.observable(f"snapshots_eta{tag}")
    keys = ("positions", "stress_norm", "z")
    snaps = [(s, t, {k: so.array(k)[i] for k in keys}) for i, (s, t) in enumerate(zip(so.steps, so.times))]
    g = data.group(f"crack/eta{tag}")
    if "end/positions" in g:
        snaps.append((r["steps"], r["time"], {k: g[f"end/{k}"] for k in keys}))
    return {**r, "h": h, "snaps": snaps, "sec0": g["sections_start"], "sec1": g["sections_end"]}


def _notch_sections(geo, sec1) -> tuple:
    """(index of the notch plane, index of the weakest plane more than 3 R from it) at the end."""
    planes = _section_planes(geo["L"])
    xc, L = geo["xc"], geo["L"]
    far = np.abs((planes - xc + 0.5 * L) % L - 0.5 * L) > 3.0  # sections away from the notch
    k_notch = int(np.argmin(np.abs(planes - xc)))
    k_weak = int(np.flatnonzero(far)[np.argmin(sec1[far])])
    return k_notch, k_weak


def _warn_weakest_section(data, tag, geo) -> None:
    """Warn on stderr when a section away from the notch ends with fewer bonds across it."""
    sec1 = data.arrays[f"crack/eta{tag}/sections_end"]
    k_notch, k_weak = _notch_sections(geo, sec1)
    if sec1[k_weak] < sec1[k_notch]:
        planes = _section_planes(geo["L"])
        print(
            f"dem.sintering_crack eta={tag}: warning: the body is weakest away from the notch: "
            f"{sec1[k_weak]} bonds cross x = {planes[k_weak]:.1f} against {sec1[k_notch]} at the notch "
            f"(x = {geo['xc']:.1f}); it tears there (a larger body or a deeper notch)",
            file=sys.stderr,
        )


def _crack_results(p, data, r) -> dict:
    """The results of one eta of dem.sintering_crack (suffix ``_eta<tag>``)."""
    run = _stored_crack_run(data, r)
    h, sec0, sec1 = run["h"], run["sec0"], run["sec1"]
    geo = data.meta
    k_notch, k_weak = _notch_sections(geo, sec1)
    x_weak = _section_planes(geo["L"])[k_weak]
    cl = h["crack_length"]
    end = run["snaps"][-1][2]
    sfx = f"_eta{r['tag']}"
    return {
        f"notch_section_bonds_start{sfx}": Result(
            int(sec0[k_notch]), None, "bonds", "bonds across the notch plane at t = 0"
        ),
        f"notch_section_bonds_end{sfx}": Result(
            int(sec1[k_notch]), None, "bonds", "bonds across the notch plane at the end"
        ),
        f"weakest_other_section_bonds_end{sfx}": Result(
            int(sec1[k_weak]),
            None,
            "bonds",
            f"bonds across the weakest plane more than 3 R from the notch (x = {x_weak:.1f}) at the end",
        ),
        f"section_bonds_end{sfx}": Result(
            sec1, None, "bonds", "bonds across each plane x = const (1 R apart) at the end"
        ),
        f"crack_length_start{sfx}": Result(float(cl[0]), None, "R", "depth of the notch plane without bonds across"),
        f"crack_length_end{sfx}": Result(
            float(cl[-1]), None, "R", f"at the last sample, step {int(h['step'][-1])}, t = {h['time'][-1]:.3g}"
        ),
        f"crack_growth{sfx}": Result(float(cl[-1] - cl[0]), None, "R", "crack length end - start"),
        f"final_rho_ratio{sfx}": Result(
            float(h["rho_ratio"][-1]), None, "rho0", "box extent measure at the last sample"
        ),
        f"bonds_broken{sfx}": Result(int(r["bonds_broken"])),
        f"bonds_broken_near_notch{sfx}": Result(
            int(h["broken_near_notch"][-1]),
            None,
            "bonds",
            f"bonds of t = 0 within {p['crack_band']:g} R of the notch plane that are gone (of {r['bonds_near_notch']})",
        ),
        f"bonds_broken_elsewhere{sfx}": Result(
            int(h["broken_elsewhere"][-1]),
            None,
            "bonds",
            f"the other bonds of t = 0 that are gone (of {r['bonds_elsewhere']})",
        ),
        f"bonds_near_notch_start{sfx}": Result(
            int(r["bonds_near_notch"]), None, "bonds", "bonds at t = 0 within crack_band of the notch plane"
        ),
        f"bonds_elsewhere_start{sfx}": Result(int(r["bonds_elsewhere"]), None, "bonds", "the other bonds at t = 0"),
        f"stress_norm_max_end{sfx}": Result(
            float(end["stress_norm"].max()),
            None,
            "pi^(2/3) gamma_s/(3^(1/6) R)",
            "largest ||sigma_i|| (3.25) at the end",
        ),
        f"stress_norm_mean_end{sfx}": Result(float(end["stress_norm"].mean()), None, "pi^(2/3) gamma_s/(3^(1/6) R)"),
    }


def _plot_crack_length(runs, geo, out) -> str:
    """``crack_length.png``: crack length and broken bonds against t; section bonds against x."""
    plt = pyplot()

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    axb = ax.twinx()
    for k, r in enumerate(runs):
        h, eta = r["h"], r["eta"]
        ax.plot(h["time"], h["crack_length"], color=f"C{k}", label=f"eta = {eta:g}: crack length")
        axb.plot(h["time"], h["broken_near_notch"], "--", color=f"C{k}", label=f"eta = {eta:g}: broken near notch")
        axb.plot(h["time"], h["broken_elsewhere"], ":", color=f"C{k}", label=f"eta = {eta:g}: broken elsewhere")
        xs = _section_planes(geo["L"])
        ax2.plot(xs, r["sec0"], ":", color=f"C{k}", label=f"eta = {eta:g}, start")
        ax2.plot(xs, r["sec1"], "-", color=f"C{k}", label=f"eta = {eta:g}, end")
    ax.set_xlabel("t [t0]")
    ax.set_ylabel("crack length [R] (solid)")
    ax.legend(loc="upper left", fontsize=7)
    axb.set_ylabel("bonds of t = 0 broken (dashed: near the notch, dotted: elsewhere)", fontsize=8)
    axb.legend(loc="lower right", fontsize=7)
    ax2.axvline(geo["xc"], color="k", lw=0.8)
    ax2.set_xlabel("x [R] (notch: vertical line)")
    ax2.set_ylabel("bonds across the plane x")
    ax2.legend(fontsize=7)
    return save_figure(fig, out, "crack_length.png")


def _plot_crack_views(runs, what, key, cmap, out) -> str:
    """``crack_<what>.png``: x-z and x-y views of every snapshot coloured by ``key``."""
    plt = pyplot()

    nrow = len(runs)
    ncol = max(len(r["snaps"]) for r in runs)
    fig, axs = plt.subplots(2 * nrow, ncol, figsize=(4.2 * ncol, 3.2 * 2 * nrow), squeeze=False)
    vmax = max(float(np.percentile(s[2][key], 99)) for r in runs for s in r["snaps"]) if key == "stress_norm" else 10
    sc = None
    for i, r in enumerate(runs):
        for c_, (step, _t, snap) in enumerate(r["snaps"]):
            q, val = snap["positions"], snap[key]
            for k, (a, b, lab) in enumerate(((0, 2, "x-z"), (0, 1, "x-y"))):
                axx = axs[2 * i + k, c_]
                order = np.argsort(q[:, 1 if b == 2 else 2])
                sc = axx.scatter(q[order, a], q[order, b], c=val[order], s=6, cmap=cmap, vmin=0, vmax=vmax)
                axx.set_aspect("equal")
                axx.set_title(f"eta = {r['eta']:g}, step {step}, {lab}", fontsize=8)
                axx.set_xticks([])
                axx.set_yticks([])
    label = "||sigma_i|| [pi^(2/3) gamma_s/(3^(1/6) R)]" if key == "stress_norm" else "Z"
    fig.colorbar(sc, ax=axs.ravel().tolist(), shrink=0.6, label=label)
    return save_figure(fig, out, f"crack_{what}.png", dpi=90, tight=False)
