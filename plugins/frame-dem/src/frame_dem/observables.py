"""DEM observables.

- :func:`macroscopic_stress` (3.8): sigma_ab = (1/V) sum_i sum_{j>i} F_ij,a r_ij,b
  (compressive positive: r_ij = r_i - r_j, F_ij the force on i from j).
- :func:`cylindrical_stress` (3.9, 3.10): sigma_zz, sigma_rr, sigma_rz of the
  per-particle contributions rotated to each particle's azimuth about the axis.
- :func:`log_strain` (3.11): eps = |ln(L / L0)|.
- :class:`ExtentObservable`: extent (3.26, 3.32, volume analogue) of the body during a run.
- :class:`PressingObservable`: die-pressing time series (stress, strain, density, Z, punch).
- :class:`SinteringObservable`: densification series of inertia-free sintering (3.21-3.23).
"""

from __future__ import annotations

import numpy as np

from frame import Observable, Result, ValidationError

from . import extent

_SYM = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


def sym6_to_full(w6):
    """(N, 6) xx xy xz yy yz zz -> (N, 3, 3)."""
    w6 = np.asarray(w6, float)
    w = np.empty(w6.shape[:-1] + (3, 3))
    for k, (a, b) in enumerate(_SYM):
        w[..., a, b] = w6[..., k]
        w[..., b, a] = w6[..., k]
    return w


def macroscopic_stress(per_particle_virial, volume) -> np.ndarray:
    """(3.8) from the per-particle virials w_i = (1/2) sum_j r_ij (x) F_ij:
    sigma = (1/V) sum_i w_i [force/length^2] (3x3)."""
    if not volume > 0:
        raise ValidationError(f"stress: volume must be > 0, got {volume}")
    return sym6_to_full(np.asarray(per_particle_virial).sum(axis=0)) / volume


def pair_stress(positions, forces_on_i, pairs, volume, box=None) -> np.ndarray:
    """(3.8) directly from a list of pairs (i, j) and the force F_ij on i (for checks)."""
    s = np.zeros((3, 3))
    for (i, j), f in zip(pairs, forces_on_i):
        d = np.asarray(positions[i]) - np.asarray(positions[j])
        if box is not None:
            d = box.minimum_image(d)
        s += np.outer(f, d)
    return s / volume


def cylindrical_stress(positions, per_particle_virial, volume, axis_xy=(0.0, 0.0)) -> dict:
    """(3.9, 3.10): sigma_zz, sigma_rr, sigma_rz (and sigma_tt) [force/length^2]:
    each particle's contribution w_i rotated to its azimuth theta_i about the z axis
    through ``axis_xy``: sigma_rr = (1/V) sum_i (c^2 w_xx + 2 c s w_xy + s^2 w_yy),
    sigma_rz = (1/V) sum_i (c w_xz + s w_yz), c = cos theta_i, s = sin theta_i."""
    p = np.asarray(positions, float)
    w = np.asarray(per_particle_virial, float)
    th = np.arctan2(p[:, 1] - axis_xy[1], p[:, 0] - axis_xy[0])
    c, s = np.cos(th), np.sin(th)
    xx, xy, xz, yy, yz, zz = (w[:, k] for k in range(6))
    return {
        "sigma_zz": float(zz.sum() / volume),
        "sigma_rr": float((c * c * xx + 2 * c * s * xy + s * s * yy).sum() / volume),
        "sigma_tt": float((s * s * xx - 2 * c * s * xy + c * c * yy).sum() / volume),
        "sigma_rz": float((c * xz + s * yz).sum() / volume),
    }


def log_strain(length, length0) -> float:
    """(3.11) eps = |ln(L / L0)|."""
    return float(abs(np.log(length / length0)))


def storakers_stress(eps_zz, d0, z, sigma_n) -> dict:
    """(3.12) Storåkers–Fleck–McMeeking with only eps_zz != 0 (compression positive):
    sigma_ab = (D0 Z / 5) ((2 + pi)/sqrt 3) sigma_N (eps_ab + 1/2 delta_ab eps_kk):
    sigma_zz = 1.5 c eps, sigma_rr = 0.5 c eps, c = (D0 Z/5)(2+pi)/sqrt3 sigma_N."""
    c = d0 * z / 5.0 * (2.0 + np.pi) / np.sqrt(3.0) * sigma_n
    e = np.asarray(eps_zz, float)
    return {"sigma_zz": 1.5 * c * e, "sigma_rr": 0.5 * c * e}


class ExtentObservable(Observable):
    """Extent of the body (positions unwrapped): ``shape`` = ``rod`` (3.26 along
    ``axis``), ``disc`` (3.32 across ``axis``), ``sphere`` (3D analogue) or a
    ``volume`` (box/cylinder/sphere from :func:`frame_dem.extent.volume`)."""

    name = "dem_extent"

    def __init__(self, every=100, shape: str = "rod", axis: int = 2, volume_shape: str = "box", name=None):
        super().__init__(every, name)
        if shape not in ("rod", "disc", "sphere", "volume"):
            raise ValidationError(f"dem_extent: unknown shape {shape!r}")
        self.shape, self.axis, self.volume_shape = shape, int(axis), volume_shape
        self.requires = frozenset({"positions", "images"})

    def setup(self, sim):
        self.lengths = sim.system.box.lengths.copy()

    def sample(self, st):
        p = st.positions + st.images * self.lengths
        if self.shape == "rod":
            v = extent.rod_length(p[:, self.axis])
        elif self.shape == "disc":
            v = extent.disc_radius(p[:, [a for a in range(3) if a != self.axis]])
        elif self.shape == "sphere":
            v = extent.sphere_radius(p)
        else:
            v = extent.volume(p, self.volume_shape, self.axis)
        return {"extent": v}

    def results(self):
        e = self.array("extent")
        if len(e) == 0:
            return {}
        n = self.name
        return {
            f"{n}_initial": Result(float(e[0])),
            f"{n}_final": Result(float(e[-1])),
            f"{n}_log_strain": Result(log_strain(e[-1], e[0]), None, "", "(3.11)"),
        }


class PressingObservable(Observable):
    """Die pressing: punch position and reaction, relative density
    N (4/3 pi R^3) / (pi R_d^2 H) (H the punch distance), stress (3.8) with
    V = pi R_d^2 (H - 2R): the die volume less the layer of one radius at each
    punch face that no centre can enter, so that at quasi-static equilibrium
    sigma_zz equals the punch pressure exactly (virial theorem: the pair sum
    equals the punch force times the distance between the centres of the
    particles touching the two faces, H - 2R + wall overlaps). The radial
    components carry the analogous wall layer (sigma_rr ~ p_wall (1 - R/R_d)).
    Cylindrical components (3.9, 3.10), logarithmic strain (3.11) from the
    powder's axial extent (3.26), mean Z. All in the run's (reduced) units."""

    name = "dem_pressing"

    def __init__(self, every=100, name=None):
        super().__init__(every, name)
        self.requires = frozenset({"positions", "per_particle_virial", "coordination", "punch"})
        self.last_z = None
        self.last_positions = None

    def setup(self, sim):
        die = [t for t in sim.forcefield.terms if t.kind == "dem_die"]
        if len(die) != 1:
            raise ValidationError("dem_pressing observable needs exactly one dem_die term")
        p = die[0].params
        self.r_die = float(p["radius"])
        self.axis_xy = (float(p.get("center_x", 0.0)), float(p.get("center_y", 0.0)))
        self.z_bottom = float(p.get("z_bottom", 0.0))
        self.solid_volume = float(4.0 / 3.0 * np.pi * np.sum(sim.system.arrays["radius"] ** 3))
        self.area = np.pi * self.r_die**2
        self.mean_radius = float(np.mean(sim.system.arrays["radius"]))

    def sample(self, st):
        z_p, reaction, wall = st.extra["punch"]
        h = z_p - self.z_bottom
        v = self.area * h
        v_stress = self.area * (h - 2.0 * self.mean_radius)
        w = st.extra["per_particle_virial"]
        sig = macroscopic_stress(w, v_stress)
        cyl = cylindrical_stress(st.positions, w, v_stress, self.axis_xy)
        zc = st.extra["coordination"]
        self.last_z = np.asarray(zc).copy()
        self.last_positions = np.asarray(st.positions).copy()
        return {
            "z_punch": z_p,
            "height": h,
            "punch_reaction": reaction,
            "punch_pressure": reaction / self.area,
            "wall_force": wall,
            "relative_density": self.solid_volume / v,
            "stress_volume": v_stress,
            "extent_z": extent.rod_length(st.positions[:, 2]),
            "sigma": sig,
            **cyl,
            "mean_coordination": float(np.mean(zc)),
        }

    def results(self):
        if not self.steps:
            return {}
        a = self.array
        out = {
            "final_relative_density": Result(float(a("relative_density")[-1]), None, ""),
            "final_mean_coordination": Result(float(a("mean_coordination")[-1]), None, ""),
            "final_sigma_zz": Result(float(a("sigma_zz")[-1])),
            "final_sigma_rr": Result(float(a("sigma_rr")[-1])),
            "final_sigma_rz": Result(float(a("sigma_rz")[-1])),
            "final_punch_pressure": Result(float(a("punch_pressure")[-1])),
        }
        srr = float(a("sigma_rr")[-1])
        out["axial_to_radial_stress_ratio"] = Result(
            float(a("sigma_zz")[-1]) / srr if srr > 0 else float("nan"), None, "", "sigma_zz / sigma_rr at the end"
        )
        return out

    def context(self):
        return {
            **super().context(),
            "r_die": self.r_die,
            "axis_xy": list(self.axis_xy),
            "z_bottom": self.z_bottom,
            "solid_volume": self.solid_volume,
            "area": self.area,
            "mean_radius": self.mean_radius,
        }

    def restore_context(self, ctx):
        super().restore_context(ctx)
        for k in ("r_die", "z_bottom", "solid_volume", "area", "mean_radius"):
            setattr(self, k, float(ctx[k]))
        self.axis_xy = tuple(float(x) for x in ctx["axis_xy"])

    def get_state(self):
        """The samples and the last sampled configuration (positions, Z per particle)."""
        d = super().get_state()
        if self.last_positions is not None:
            d["last_positions"] = self.last_positions
            d["last_z"] = self.last_z
        return d

    def set_state(self, d):
        super().set_state(d)
        has = "last_positions" in d
        self.last_positions = np.asarray(d["last_positions"], float).copy() if has else None
        self.last_z = np.asarray(d["last_z"]).copy() if has else None


#: the densification series of :class:`SinteringObservable` (one row a sample)
SINTERING_SERIES = (
    "dt",
    "rho",
    "rho_ratio",
    "rho_dot_over_rho",
    "rate_n",
    "rate_t",
    "z_inner",
    "z_all",
    "n_bonds",
    "bonds_formed",
    "bonds_broken",
    "iterations",
    "residual",
    "n_components",
)
SINTERING_UNITS = {"dt": "t0", "rho_dot_over_rho": "1/t0", "rate_n": "1/t0", "rate_t": "1/t0"}


def inner_region(pos, fraction: float) -> np.ndarray:
    """Indices (sorted) of the ``fraction`` of the particles nearest the centre of mass
    of ``pos`` (at least one): the inner region whose Z is compared with Arzt (3.23)."""
    if not (0 < fraction <= 1):
        raise ValidationError(f"sintering: inner_fraction must be in (0, 1], got {fraction}")
    d = np.sqrt(((pos - pos.mean(0)) ** 2).sum(1))
    k = max(1, int(round(fraction * len(pos))))
    return np.sort(np.argsort(d, kind="stable")[:k])


class SinteringObservable(Observable):
    """Densification of a body under the ``inertia_free`` integrator (spec section 4,
    thesis 3.3), reduced units of :mod:`frame_dem.sintering`, one row per sample
    (:data:`SINTERING_SERIES`; positions unwrapped across periodic axes):

    - ``rho`` = N (4/3) pi R^3 / V, V the extent volume measure of ``shape`` (``box``:
      3.26 per axis; ``sphere``), ``rho_ratio`` = rho / rho0 (rho0: the initial system's);
    - ``rho_dot_over_rho``: -(dV/dt)/V for the velocities of the solve (3.21) at the
      sampled positions [1/t0] (:func:`frame_dem.sintering.densification_rate`);
    - ``rate_n``, ``rate_t``: radial and tangential motion about the centre of mass [1/t0];
    - ``z_inner``, ``z_all``: mean coordination (bonds) of the inner region (the
      ``inner_fraction`` of the particles nearest the initial centre of mass) and of all;
    - ``n_bonds``, ``bonds_formed``, ``bonds_broken``; ``dt`` of the next Euler step (3.22)
      [t0]; the solver's ``iterations``, ``residual``, ``n_components``.

    The solver's wall seconds per sample (assembly + setup + solve) are kept apart
    (:attr:`solve_seconds`, checkpointed and stored with the samples, not written to the
    trajectory): a resumed run's file stays bit-identical.

    >>> import frame
    >>> from frame_dem.integrators import InertiaFree
    >>> s, ff, integ = InertiaFree.example()           # 27 touching spheres
    >>> obs = SinteringObservable(every=5)
    >>> _ = frame.Simulation(s, ff, integ, observables=[obs]).run(20)
    >>> obs.steps                                       # before the first step and after every 5th
    [0, 5, 10, 15, 20]
    >>> bool(obs.array("rho_ratio")[-1] > 1.0)        # it densifies
    True
    """

    name = "dem_sintering"

    def __init__(self, every=1, shape: str = "box", inner_fraction: float = 0.5, name=None):
        super().__init__(every, name)
        if shape not in ("box", "sphere"):
            raise ValidationError(f"dem_sintering: shape must be box or sphere, got {shape!r}")
        self.shape = shape
        self.inner_fraction = float(inner_fraction)
        self.requires = frozenset({"positions", "images", "inertia_free_step"})
        self.solve_seconds: list = []

    def setup(self, sim):
        from .sintering import SinteringLaw, relative_density

        s = sim.system
        law = getattr(sim.integrator, "law", None) or SinteringLaw()
        self.lengths = np.asarray(s.box.lengths, float).copy()
        pos = s.positions + s.images * self.lengths
        self.n = int(s.n)
        self.radius = float(law.radius)
        self.inner = inner_region(pos, self.inner_fraction)
        self.rho0 = relative_density(pos, self.shape, self.radius)
        self.units = dict(SINTERING_UNITS)

    def record(self, state) -> dict:
        row = super().record(state)
        self.solve_seconds.append(float(state.extra["inertia_free_step"]["solve_seconds"]))
        return row

    def sample(self, st):
        from .sintering import densification_rate, radial_tangential_rates, relative_density
        from .stats import coordination

        step = st.extra["inertia_free_step"]
        pos = st.positions + st.images * self.lengths
        v = step["v"]
        z = coordination(self.n, step["pairs"])
        rho = relative_density(pos, self.shape, self.radius)
        rn, rt = radial_tangential_rates(pos, v)
        return {
            "dt": step["dt"],
            "rho": rho,
            "rho_ratio": rho / self.rho0,
            "rho_dot_over_rho": densification_rate(pos, v, self.shape),
            "rate_n": rn,
            "rate_t": rt,
            "z_inner": float(z[self.inner].mean()),
            "z_all": float(z.mean()),
            "n_bonds": len(step["pairs"]),
            "bonds_formed": step["bonds_formed"],
            "bonds_broken": step["bonds_broken"],
            "iterations": step["iterations"],
            "residual": step["residual"],
            "n_components": step["n_components"],
        }

    def results(self):
        if not self.steps:
            return {}
        a = self.array
        return {
            "final_rho_ratio": Result(float(a("rho_ratio")[-1]), None, "rho0", "rho/rho0 at the last sample"),
            "final_z_inner": Result(float(a("z_inner")[-1]), None, "", "mean Z of the inner region"),
        }

    def context(self):
        return {
            **super().context(),
            "shape": self.shape,
            "inner_fraction": self.inner_fraction,
            "n": self.n,
            "radius": self.radius,
            "rho0": self.rho0,
        }

    def restore_context(self, ctx):
        super().restore_context(ctx)
        self.shape = str(ctx["shape"])
        self.inner_fraction = float(ctx["inner_fraction"])
        self.n = int(ctx["n"])
        self.radius, self.rho0 = float(ctx["radius"]), float(ctx["rho0"])

    def get_state(self):
        """The samples and the solver's wall seconds of each."""
        return {**super().get_state(), "solve_seconds": np.asarray(self.solve_seconds, float)}

    def set_state(self, d):
        super().set_state(d)
        self.solve_seconds = [float(x) for x in np.asarray(d.get("solve_seconds", []), float)]


class PositionsAtTimes(Observable):
    """The positions [length] (unwrapped) at the first sample where the clock has reached
    each of ``times`` [time], in order: for runs whose steps are cut to reach given times
    (the ``inertia_free`` integrator's ``t_end``). Samples every step, keeps a row only
    there; its rows are checkpointed, so a resumed run keeps those it had."""

    name = "dem_positions_at"

    def __init__(self, times, name=None):
        super().__init__(1, name)
        self.targets = [float(t) for t in times]
        if any(b <= a for a, b in zip(self.targets, self.targets[1:])):
            raise ValidationError(f"dem_positions_at: times must increase, got {self.targets}")
        self.requires = frozenset({"positions", "images"})

    def setup(self, sim):
        self.lengths = np.asarray(sim.system.box.lengths, float).copy()

    def record(self, state) -> dict:
        k = len(self.steps)
        if k >= len(self.targets) or state.time < self.targets[k]:
            return {}
        return super().record(state)

    def sample(self, st):
        return {"positions": np.array(st.positions + st.images * self.lengths, float)}

    def context(self):
        return {**super().context(), "targets": list(self.targets)}

    def restore_context(self, ctx):
        super().restore_context(ctx)
        self.targets = [float(t) for t in ctx["targets"]]
