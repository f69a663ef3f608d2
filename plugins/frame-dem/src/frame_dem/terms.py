"""DEM term kinds (backend-neutral specs; the numba implementations are in numba_impl.py).

Every particle carries a radius ``System.arrays["radius"]`` [length]. Terms
read it through ``engine.arrays["radius"]`` (the same array object for
the whole run, so a generator may grow the radii in place).

- ``dem_repulsion``  packing repulsion (3.1) ``phi = eps / (4 x^4)``, x = r - R_i - R_j + Delta
- ``dem_contact``    contact-forming potential (3.2), minimum at r = Theta R, Theta = 2.0007, Delta = 0.001
- ``dem_coube``      Coube plastic contact law with history (3.3, 3.4) and normal damping (3.5)
- ``dem_die``        cylindrical die wall and two punches as external potentials (3.6)
- ``dem_sintering``  sintering pair law (3.14, 3.20) between bonded pairs, bonds with history
  (mass-scaled DEM; the inertia-free solver is frame_dem.inertia_free)

Pair history (``dem_coube``): the largest overlap delta_min = 2R - r_min of every
pair ever in contact, in the core's pair-history service (frame.api.PairHistory,
``combine="max"``): keyed by the pair, never by list slot, folded back from the
list slots by the engine before every rebuild and saved in checkpoints.

Pair history (``dem_sintering``): ``bonded`` (0/1) per pair, ``combine="last"``: a pair
bonds when r < r_bond R and the bond breaks when r > (2 + break_gap) R.

Capabilities (frame.api): ``singularity_gap`` (``dem_repulsion``, ``dem_contact``:
per-particle ``min_gap`` to the nearest singularity and local ``stiffness``, read by
the capped DEM integrators); ``punch`` (``dem_die``: ``z_punch``, ``area``,
``reaction``, moved by ``dem_pressing``).
"""

from __future__ import annotations

import numpy as np

from frame import Param, TermSpec, ValidationError

DELTA = 0.001  # shift of the singularities of (3.1) and (3.2) [R]
THETA = 2.0007  # position of the minimum of (3.2) [R]
CONTACT = 2.001  # a contact is closed when r < CONTACT * R (packing)
COUBE_I = 28.654
COUBE_J = 3010.2


def _radius(system, where):
    r = system.arrays.get("radius")
    if r is None:
        raise ValidationError(f"{where} needs per-particle radii: System(arrays={{'radius': (N,) array}})")
    r = np.asarray(r, dtype=np.float64)
    if r.shape != (system.n,) or not np.all(np.isfinite(r)) or np.any(r <= 0):
        raise ValidationError(f"{where}: radius must be (N,) finite and > 0")
    return r


def _max_radius(rt):
    return rt.params["max_radius"] if rt.params.get("max_radius") else float(np.max(rt.arrays["radius"]))


def _validate_radius(rt, system):
    _radius(system, f"term {rt.label!r} ({rt.kind})")


REPULSION_SPEC = TermSpec(
    kind="dem_repulsion",
    doc="Packing repulsion (3.1): phi(r) = eps/(4 x^4) - phi(x_c), x = r - R_i - R_j + delta, for x < gap_cut.",
    params=[
        Param("epsilon", 1.0, "energy", "strength", low=0, low_inclusive=False),
        Param("delta", DELTA, "length", "shift of the singularity below contact", low=0),
        Param("gap_cut", 0.5, "length", "cut-off in the gap x", low=0, low_inclusive=False),
        Param(
            "max_radius",
            None,
            "length",
            "largest radius the run will reach (sizes the list)",
            low=0,
            low_inclusive=False,
        ),
    ],
    cutoff=lambda rt: 2.0 * _max_radius(rt) + rt.params["gap_cut"],
    validate=_validate_radius,
    provides=("per_particle_energy", "per_particle_virial"),
    example=lambda: _example("dem_repulsion"),
)

CONTACT_SPEC = TermSpec(
    kind="dem_contact",
    doc="Contact-forming potential (3.2), units of Rb=(R_i+R_j)/2: phi = eps[a/(4x^4) - 1/x], "
    "x = r/Rb - 2 + delta, a = (theta - 2 + delta)^3, cut at r_cut Rb.",
    params=[
        Param("epsilon", 1.0, "energy", "strength", low=0, low_inclusive=False),
        Param("theta", THETA, "Rb", "position of the minimum", low=2.0, low_inclusive=False),
        Param("delta", DELTA, "Rb", "shift of the singularity below contact", low=0, low_inclusive=False),
        Param("r_cut", 2.5, "Rb", "cut-off", low=2.0, low_inclusive=False),
    ],
    cutoff=lambda rt: rt.params["r_cut"] * float(np.max(rt.arrays["radius"])),
    validate=_validate_radius,
    provides=("per_particle_energy", "per_particle_virial"),
    example=lambda: _example("dem_contact"),
)

COUBE_SPEC = TermSpec(
    kind="dem_coube",
    doc="Coube contact law with history (3.3, 3.4), I = 28.654, J = 3010.2, plus normal damping C (3.5).",
    params=[
        Param("sigma_n", 1.0, "force/length^2", "yield stress sigma_N", low=0, low_inclusive=False),
        Param("damping", 1.0, "force*time/length", "normal damping constant C", low=0),
        Param("coube_i", COUBE_I, "", "I of the unloading stiffness X = I + J delta_min/(2R)", low=0),
        Param("coube_j", COUBE_J, "", "J of the unloading stiffness", low=0),
        Param(
            "max_overlap",
            0.5,
            "R",
            "stop with an error when an overlap exceeds this (dt/speed too large)",
            low=0,
            low_inclusive=False,
        ),
    ],
    cutoff=lambda rt: 2.0 * float(np.max(rt.arrays["radius"])),
    validate=_validate_radius,
    provides=("coordination", "per_particle_virial"),
    conservative=False,
    example=lambda: _example("dem_coube"),
)

DIE_SPEC = TermSpec(
    kind="dem_die",
    doc="Cylindrical die wall and two punches (3.6): F_ext = 2 k_L sigma_N R (R - n) + damping, no friction.",
    params=[
        Param("radius", unit="length", doc="die radius", low=0, low_inclusive=False),
        Param("center_x", 0.0, "length"),
        Param("center_y", 0.0, "length"),
        Param("z_bottom", 0.0, "length", "bottom punch face"),
        Param("z_punch", unit="length", doc="top punch face at the start"),
        Param("sigma_n", 1.0, "force/length^2", "yield stress sigma_N", low=0, low_inclusive=False),
        Param("damping", 0.0, "force*time/length", "normal damping at the walls", low=0),
    ],
    pairwise=False,
    validate=_validate_radius,
    provides=("punch",),
    conservative=False,
    example=lambda: _example("dem_die"),
)


def _validate_sintering(rt, system):
    r = _radius(system, f"term {rt.label!r} (dem_sintering)")
    if np.ptp(r) > 1e-12 * r.max():
        raise ValidationError(
            f"term {rt.label!r} (dem_sintering): the sintering law is for monodisperse spheres; "
            f"radii range over [{r.min():g}, {r.max():g}]"
        )
    p = rt.params
    if not 0.0 < p["phi"] < np.pi:
        raise ValidationError(
            f"term {rt.label!r} (dem_sintering): dihedral angle phi = {p['phi']} rad is outside (0, pi)"
        )
    if p["r_bond"] > 2.0 + p["break_gap"]:
        raise ValidationError(
            f"term {rt.label!r} (dem_sintering): r_bond = {p['r_bond']} R lies beyond the break "
            f"distance 2 + break_gap = {2.0 + p['break_gap']} R"
        )


SINTERING_SPEC = TermSpec(
    kind="dem_sintering",
    doc="Sintering pair law (3.14, 3.20) between bonded pairs (Parhami-McMeeking driving force, c^2 = 2R delta "
    ">= c_min^2): F_ij = -f_s e - f_v (e.v_ij) e - f_t (v_ij - (e.v_ij) e); reduced units R = gamma_s = 1, "
    "Omega delta D_b/(k_B T) = diffusion.",
    params=[
        Param(
            "phi",
            float(np.arccos(0.25)),
            "rad",
            "dihedral angle (3.13), cos(phi) = gamma_b/(2 gamma_s)",
            low=0,
            low_inclusive=False,
            high=float(np.pi),
        ),
        Param("eta", 0.0, "k_B T R^2/(8 Omega delta D_b)", "tangential viscosity", low=0),
        Param("c_min", 0.05, "R", "smallest neck radius of a bond", low=0, low_inclusive=False),
        Param("gamma_s", 1.0, "gamma_s", "surface energy", low=0, low_inclusive=False),
        Param("diffusion", 1.0, "R^4/(gamma_s t0)", "Omega delta D_b / (k_B T)", low=0, low_inclusive=False),
        Param("r_bond", CONTACT, "R", "a pair bonds below this centre distance", low=0, low_inclusive=False),
        Param("break_gap", 0.1, "R", "a bond breaks when r > (2 + break_gap) R", low=0),
        Param("min_distance", 1.0, "R", "stop with an error when a bonded pair comes closer (dt too large)", low=0),
    ],
    cutoff=lambda rt: float(np.max(rt.arrays["radius"])) * max(rt.params["r_bond"], 2.0 + rt.params["break_gap"]),
    validate=_validate_sintering,
    provides=("coordination", "per_particle_virial"),
    conservative=False,
    example=lambda: _example("dem_sintering"),
)


def _example(kind):
    """A small configuration for the conformance suite: 64 spheres of radius
    0.5 ± 2 % on a jittered cubic grid: gaps of 0.02–0.07 (overlaps of about
    0.02–0.05 for the Coube law), inside a die for ``dem_die``."""
    from frame import Box, System, Term

    rng = np.random.default_rng(3)
    g = np.array([[i, j, k] for i in range(4) for j in range(4) for k in range(4)], float)
    radius = 0.5 * (1 + 0.02 * rng.uniform(-1, 1, len(g)))
    if kind == "dem_sintering":
        radius = np.full(len(g), 0.5)
    spacing = {"dem_coube": 0.98, "dem_die": 1.0, "dem_sintering": 0.99}.get(kind, 1.05)
    pos = g * spacing + rng.normal(0, 0.004, g.shape)
    if kind == "dem_die":
        pos = pos - pos.mean(axis=0) + [0, 0, 2.0]
        box = Box([20.0, 20.0, 20.0], periodic=[False, False, False])
        term = Term(kind, params={"radius": 2.4, "z_bottom": 0.3, "z_punch": 3.7, "sigma_n": 1.0, "damping": 0.5})
    else:
        box = Box([4 * spacing] * 3)
        term = Term(
            kind, params={"damping": 0.5} if kind == "dem_coube" else {"eta": 0.1} if kind == "dem_sintering" else {}
        )
    vel = rng.normal(0, 0.01, g.shape)
    system = System(pos, box, velocities=vel, arrays={"radius": radius}, units="dem")
    if kind in ("dem_repulsion", "dem_contact"):  # singular potentials: the capped damped dynamics
        from .integrators import Damped

        return system, term, Damped(dt=1e-3, gamma=1.0, cap=0.25)
    return system, term
