"""DEM observables.

- :func:`macroscopic_stress` (3.8): sigma_ab = (1/V) sum_i sum_{j>i} F_ij,a r_ij,b
  (compressive positive: r_ij = r_i - r_j, F_ij the force on i from j).
- :func:`cylindrical_stress` (3.9, 3.10): sigma_zz, sigma_rr, sigma_rz of the
  per-particle contributions rotated to each particle's azimuth about the axis.
- :func:`log_strain` (3.11): eps = |ln(L / L0)|.
- :class:`ExtentObservable`: extent (3.26, 3.32, volume analogue) of the body during a run.
- :class:`PressingObservable`: die-pressing time series (stress, strain, density, Z, punch).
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
