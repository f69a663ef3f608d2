"""Die pressing (thesis 3.2): a powder in a cylindrical die compacted by a
punch driven by a prescribed pressure.

Units. The scene takes SI input (radius R [m], yield stress sigma_N [Pa],
punch pressure P [Pa], solid density rho_s [kg/m^3]) and runs in reduced
units: length R, force sigma_N R^2, mass m = rho_s 4/3 pi R^3, hence time
t0 = sqrt(m / (sigma_N R)) [s], stress sigma_N, damping C in sqrt(m sigma_N R).
In reduced form the Coube law (3.3) reads F = k_L delta, the pressure is
P / sigma_N, and the sound speed of the powder is about
c = 2 sqrt(k_L) R/t0 (contact stiffness k_L sigma_N R, particle mass m).
Results are converted back to SI (stress [Pa], time [s]).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from frame import Box, ForceField, System, Term

from .integrators import Pressing
from .kernels import K_L
from .packing import fcc_fill, form_contacts, grow, shake


def sound_speed_reduced() -> float:
    """c ~ 2 R sqrt(k_L sigma_N R / m) in units of R/t0."""
    return 2.0 * np.sqrt(K_L)


@dataclass
class ReducedUnits:
    radius: float  # R [m]
    sigma_n: float  # [Pa]
    density: float  # rho_s [kg/m^3]

    @property
    def mass(self) -> float:  # [kg]
        return self.density * 4.0 / 3.0 * np.pi * self.radius**3

    @property
    def time(self) -> float:  # t0 [s]
        return float(np.sqrt(self.mass / (self.sigma_n * self.radius)))

    @property
    def stress(self) -> float:  # [Pa]
        return self.sigma_n


def die_packing(
    n_target: int,
    relative_density: float,
    seed: int = 0,
    n_shake: int = 300,
    ds: float = 1e-4,
    n_contact: int = 2000,
    max_block_density: float = 0.62,
    backend=None,
):
    """A cylinder (height = diameter) of about ``n_target`` particles cut out of a
    periodic block packing made by the generator (steps 1-3), in reduced units.

    Centres are kept at least R from the die wall and the punch faces, which
    leaves a depleted layer: the block is made denser, f_block = f / (1 - 2R/L)^3
    (at most ``max_block_density``), so that the density in the die is close
    to the requested f. Returns (positions with the die axis at x = y = 0 and
    the bottom punch at z = 0, radii, die radius, initial punch height)."""
    n_block, f_block = die_block(n_target, relative_density, max_block_density)
    pos, L = fcc_fill(n_block, f_block, seed)
    pos = shake(pos, L, n_steps=n_shake, seed=seed, backend=backend)
    pos = grow(pos, L, ds=ds, backend=backend, seed=seed)
    box = Box([L, L, L])
    pos = np.mod(pos, L)
    rad = np.ones(len(pos))
    if n_contact > 0:
        pos = np.mod(form_contacts(pos, box, rad, n_steps=n_contact, target_connected=0.0, backend=backend), L)
    r_die = 0.5 * L
    d = pos - 0.5 * L
    keep = (np.hypot(d[:, 0], d[:, 1]) < r_die - 1.0) & (pos[:, 2] > 1.0) & (pos[:, 2] < L - 1.0)
    p = d[keep]
    p[:, 2] += 0.5 * L
    return p, rad[keep], r_die, L


def die_block(n_target: int, relative_density: float, max_block_density: float = 0.62) -> tuple[int, float]:
    """(particles, relative density) of the periodic block :func:`die_packing` cuts the die
    from: the cylinder of height = diameter holds pi/4 of the block, less the depleted layer."""
    f_block = relative_density
    for _ in range(3):
        n_block = int(np.ceil(n_target * 4.0 / np.pi / (1.0 - 2.0 * _edge(n_target, f_block)) ** 2))
        L = (n_block * 4.0 / 3.0 * np.pi / f_block) ** (1.0 / 3.0)
        f_block = min(max_block_density, relative_density / (1.0 - 2.0 / L) ** 3)
    return n_block, f_block


def _edge(n, f):
    """1/L of a cube holding n spheres at density f (units of R)."""
    return 1.0 / (n * 4.0 / np.pi * 4.0 / 3.0 * np.pi / f) ** (1.0 / 3.0)


def pressing_model(pos, radius, r_die, height, pressure, punch_speed, dt, damping=1.0, max_overlap=0.5):
    """(System, ForceField, Integrator) of the die in reduced units."""
    L = 2.0 * max(2 * r_die, height) + 4.0
    system = System(pos, Box([L, L, L], [False] * 3), arrays={"radius": np.asarray(radius, float)}, units="dem")
    ff = ForceField(
        [
            Term("dem_coube", params={"sigma_n": 1.0, "damping": damping, "max_overlap": max_overlap}),
            Term(
                "dem_die",
                params={"radius": r_die, "z_bottom": 0.0, "z_punch": height, "sigma_n": 1.0, "damping": damping},
            ),
        ]
    )
    integ = Pressing(dt=dt, pressure=pressure, punch_speed=punch_speed)
    return system, ff, integ


def rearrangement_end(relative_density, sigma_zz, pressure, rcp=0.64, fraction=0.05) -> int:
    """Index of the first sample where the rearrangement phase has ended: the
    density reached random close packing ``rcp`` or the axial stress exceeds
    ``fraction`` of the applied pressure."""
    rd = np.asarray(relative_density)
    sz = np.asarray(sigma_zz)
    idx = np.flatnonzero((rd >= rcp) | (sz >= fraction * pressure))
    return int(idx[0]) if len(idx) else len(rd) - 1


def storakers_comparison(relative_density, sigma_zz, mean_coordination, extent_z, pressure, fraction=0.05) -> dict:
    """The simulated compaction against (3.12), from the pressing time series (reduced
    units, ``pressure`` = P / sigma_N): ``k_end`` (:func:`rearrangement_end` with
    ``fraction``), D0 and Z there (``d0``, ``z0``), the logarithmic strain (3.11) of
    the axial extent (3.26) after rearrangement (``eps``, zero before ``k_end``), that
    from the start (``eps_total``) and the Storåkers stresses of ``eps`` with
    sigma_N = 1 (``sigma_zz``, ``sigma_rr``)."""
    from .observables import storakers_stress

    k_end = rearrangement_end(relative_density, sigma_zz, pressure, fraction=fraction)
    d0 = float(np.asarray(relative_density)[k_end])
    z0 = float(np.asarray(mean_coordination)[k_end])
    lz = np.asarray(extent_z, float)
    eps = np.log(lz[k_end] / lz)  # compression positive after rearrangement
    eps[:k_end] = 0.0
    sto = storakers_stress(eps, d0, z0, 1.0)
    return {
        "k_end": k_end,
        "d0": d0,
        "z0": z0,
        "eps": eps,
        "eps_total": np.log(lz[0] / lz),
        "sigma_zz": sto["sigma_zz"],
        "sigma_rr": sto["sigma_rr"],
    }
