"""MDPD wall model (thesis 4.2, spec/mdpd.md section 3): term specs and builders.

``mdpd_tether`` — wall particles tethered to their start points (4.13):

    F_i = −k_s (r_i − r_i⁰(t)),   r_i⁰(t) = r_i⁰ + u_i t,   U = Σ_i ½ k_s |r_i − r_i⁰(t)|²

(minimum image), tether points ``arrays["tether_point"]`` (N, 3) [r_c] and
optional tether velocities ``arrays["tether_velocity"]`` (N, 3) [r_c/τ] (moving
walls: Couette, the dynamic contact angle); k_s [k_BT/r_c²] sets the thermal
roughness. Virial W = Σ_i d_i ⊗ F_i with d_i = r_i − r_i⁰(t) (the tether
points are positions: they strain with the box).

``mdpd_wall_confinement`` — liquid particles that entered a wall beyond
z_int ± d are pushed back (4.14):

    F_z = −k (z − (z_hi + d))  for z > z_hi + d,   F_z = −k (z − (z_lo − d))  for z < z_lo − d

U = Σ ½ k (z − z_t)², k = the fluid's B by default, d = 0.25 r_c; z_lo, z_hi the
nominal interfaces [r_c]. Its virial is the external-potential term of the
pressure tensor (4.16): W_zz = Σ (z − z_t) F_z.

Builders: :func:`cut_walls` turns the particles of an equilibrated liquid beyond
the interfaces into tethered wall particles (type ``S``).
"""

from __future__ import annotations

import numpy as np

from frame import Param, Term, TermSpec, ValidationError

AXES = {"x": 0, "y": 1, "z": 2}


def _need_tether_points(rt, system):
    tp = system.arrays.get("tether_point")
    if tp is None or tp.shape != (system.n, 3):
        raise ValidationError(
            f"term {rt.label!r} (mdpd_tether) needs arrays['tether_point'] of shape "
            f"({system.n}, 3): the start points of the wall particles"
        )
    tv = system.arrays.get("tether_velocity")
    if tv is not None and tv.shape != (system.n, 3):
        raise ValidationError(f"term {rt.label!r}: arrays['tether_velocity'] must have shape ({system.n}, 3)")


def _check_confinement(rt, system):
    p = rt.params
    a = AXES[p["axis"]]
    if not p["z_lo"] < p["z_hi"]:
        raise ValidationError(f"term {rt.label!r}: z_lo ({p['z_lo']}) must be below z_hi ({p['z_hi']})")
    if system.box.periodic[a] and not (0 <= p["z_lo"] - p["d"] and p["z_hi"] + p["d"] <= system.box.lengths[a]):
        raise ValidationError(
            f"term {rt.label!r}: the confinement planes must lie inside the box along "
            f"{p['axis']} (0 .. {system.box.lengths[a]:g})"
        )


TETHER_SPEC = TermSpec(
    kind="mdpd_tether",
    doc="wall particles tethered to their (moving) start points (4.13): F = -k_s (r - r0 - u t)",
    params=[Param("k_s", 3.0, "k_BT/r_c^2", "tether stiffness (3.0 partial, 12.5 complete wetting)", low=0)],
    cutoff=lambda rt: 0.0,
    pairwise=False,
    validate=_need_tether_points,
    provides=("per_particle_energy", "per_particle_virial"),
    position_arrays=("tether_point", "tether_velocity"),
    example=lambda: _example("mdpd_tether"),
)

CONFINEMENT_SPEC = TermSpec(
    kind="mdpd_wall_confinement",
    doc="harmonic push-back of liquid particles beyond z_int +- d inside the walls (4.14)",
    params=[
        Param("z_lo", unit="r_c", doc="lower nominal interface"),
        Param("z_hi", unit="r_c", doc="upper nominal interface"),
        Param("d", 0.25, "r_c", "depth inside the wall where the push-back starts", low=0),
        Param("k", 25.0, "k_BT/r_c^2", "force constant (the fluid's B)", low=0),
        Param("axis", "z", "", "wall normal", kind=str, choices=("x", "y", "z")),
    ],
    cutoff=lambda rt: 0.0,
    pairwise=False,
    validate=_check_confinement,
    provides=("per_particle_energy", "per_particle_virial"),
    example=lambda: _example("mdpd_wall_confinement"),
)


def _check_slit(rt, system):
    p = rt.params
    if not (p["x0"] < p["x1"] and p["z_lo"] < p["z_hi"]):
        raise ValidationError(
            f"term {rt.label!r} (mdpd_slit_confinement): needs x0 < x1 and z_lo < z_hi, got "
            f"x0={p['x0']}, x1={p['x1']}, z_lo={p['z_lo']}, z_hi={p['z_hi']}"
        )
    L = system.box.lengths
    if not (0 <= p["z_lo"] and p["z_hi"] <= L[2]):
        raise ValidationError(f"term {rt.label!r}: the gap faces must lie inside the box along z (0 .. {L[2]:g})")


SLIT_CONFINEMENT_SPEC = TermSpec(
    kind="mdpd_slit_confinement",
    doc="push-back of liquid particles deeper than d inside a slit's walls (x0 < x < x1 outside z_lo < z < z_hi, "
    "periodic in z) through the nearest wall face (4.14)",
    params=[
        Param("x0", unit="r_c", doc="slit entrance (front face of the walls)"),
        Param("x1", unit="r_c", doc="slit exit (back face of the walls)"),
        Param("z_lo", unit="r_c", doc="lower gap face"),
        Param("z_hi", unit="r_c", doc="upper gap face"),
        Param("d", 0.25, "r_c", "depth inside the wall where the push-back starts", low=0),
        Param("k", 25.0, "k_BT/r_c^2", "force constant (the fluid's B)", low=0),
    ],
    cutoff=lambda rt: 0.0,
    pairwise=False,
    validate=_check_slit,
    provides=("per_particle_energy", "per_particle_virial"),
    example=lambda: _example("mdpd_slit_confinement"),
)


def slit_confinement_term(
    x0: float, x1: float, z_lo: float, z_hi: float, d: float = 0.25, k: float = 25.0, groups=("liquid",), name=None
) -> Term:
    return Term(
        "mdpd_slit_confinement",
        params={"x0": x0, "x1": x1, "z_lo": z_lo, "z_hi": z_hi, "d": d, "k": k},
        groups=groups,
        name=name,
    )


def tether_term(k_s: float = 3.0, groups=("wall",), name=None) -> Term:
    return Term("mdpd_tether", params={"k_s": k_s}, groups=groups, name=name)


def confinement_term(
    z_lo: float, z_hi: float, d: float = 0.25, k: float = 25.0, axis="z", groups=("liquid",), name=None
) -> Term:
    return Term(
        "mdpd_wall_confinement",
        params={"z_lo": z_lo, "z_hi": z_hi, "d": d, "k": k, "axis": axis},
        groups=groups,
        name=name,
    )


def tether_particles(system, mask, wall_type: str = "S", tether_velocity=None):
    """Turn the particles in ``mask`` into wall particles of type ``wall_type``
    tethered to where they are now (4.13): ``arrays["tether_point"]`` (kept for
    particles already tethered), ``arrays["tether_velocity"]`` (None, a (3,)
    velocity, or a callable (positions (M, 3) -> (M, 3)) for the new ones), groups
    ``wall`` and ``liquid`` updated. Returns a new System."""
    from frame import System

    s = system.copy()
    mask = np.asarray(mask, bool)
    names = list(s.type_names)
    if wall_type not in names:
        names.append(wall_type)
    t = s.types.copy()
    t[mask] = names.index(wall_type)
    arrays = dict(s.arrays)
    tp = arrays.get("tether_point")
    tp = s.positions.copy() if tp is None else tp.copy()
    tp[mask] = s.positions[mask]
    tv = arrays.get("tether_velocity")
    tv = np.zeros((s.n, 3)) if tv is None else tv.copy()
    tv[mask] = 0.0
    if tether_velocity is not None and mask.any():
        tv[mask] = tether_velocity(s.positions[mask]) if callable(tether_velocity) else np.asarray(tether_velocity)
    arrays["tether_point"], arrays["tether_velocity"] = tp, tv
    wall = np.zeros(s.n, bool)
    if "wall" in s.groups:
        wall[s.groups["wall"]] = True
    wall |= mask
    groups = dict(s.groups)
    groups["wall"] = np.flatnonzero(wall)
    groups["liquid"] = np.flatnonzero(~wall)
    return System(
        s.positions.copy(),
        s.box.copy(),
        velocities=s.velocities.copy(),
        masses=s.masses.copy(),
        types=t,
        type_names=names,
        groups=groups,
        arrays=arrays,
        units=s.units,
    )


def cut_walls(system, z_lo: float, z_hi: float, axis: str = "z", wall_type: str = "S", tether_velocity=None):
    """The wall model's start (spec section 3): every particle of ``system`` (an
    equilibrated liquid) below ``z_lo`` or above ``z_hi`` along ``axis`` becomes a
    wall particle of type ``wall_type`` tethered to where it is now
    (``arrays["tether_point"]``); groups ``wall`` and ``liquid``; the box becomes
    non-periodic along ``axis``. ``tether_velocity``: None, a (3,) velocity of every
    wall particle's tether point, or a callable (wall positions (M, 3) -> (M, 3))
    (walls sheared in opposite directions, a fixed piston...)."""
    from frame import Box

    a = AXES[axis]
    z = system.positions[:, a]
    wall = (z < z_lo) | (z > z_hi)
    if not wall.any() or wall.all():
        raise ValidationError(f"cut_walls: the planes {z_lo}, {z_hi} leave no wall or no liquid")
    s = tether_particles(system, wall, wall_type, tether_velocity)
    per = s.box.periodic.copy()
    per[a] = False
    s.box = Box(s.box.lengths.copy(), per)
    return s


def select(system, keep):
    """A new System with only the particles in the boolean mask ``keep`` (groups
    re-indexed, per-particle arrays sliced; no topology)."""
    from frame import System

    keep = np.asarray(keep, bool)
    if system.topology is not None:
        raise ValidationError("select: systems with a topology are not supported")
    new = -np.ones(system.n, np.int64)
    new[keep] = np.arange(int(keep.sum()))
    groups = {k: new[v][new[v] >= 0] for k, v in system.groups.items()}
    arrays = {k: v[keep] for k, v in system.arrays.items()}
    s = System(
        system.positions[keep],
        system.box.copy(),
        velocities=system.velocities[keep],
        masses=system.masses[keep],
        types=system.types[keep],
        type_names=list(system.type_names),
        groups=groups,
        arrays=arrays,
        units=system.units,
        images=system.images[keep],
    )
    s.step, s.time = system.step, system.time
    return s


def restart_clock(system):
    """Set ``system``'s step and time to zero (a new sampling phase) without moving
    its tethers: the distance the moving tether points travelled, u·t, is folded
    into ``arrays["tether_point"]`` first. In place; returns the system."""
    if "tether_point" in system.arrays and "tether_velocity" in system.arrays and system.time:
        system.arrays["tether_point"] = system.arrays["tether_point"] + system.arrays["tether_velocity"] * system.time
    system.step, system.time = 0, 0.0
    return system


def tether_extension(system, about_mean: bool = True) -> float:
    """Largest distance [r_c] of a wall particle from its (moving) tether point;
    ``about_mean``: after subtracting the mean offset of the wall particles that
    share its tether velocity (a driven wall lags its tether points as a whole by
    drag/k_s; what must stay bounded is each particle's excursion about that)."""
    w = system.group("wall")
    if not len(w):
        return 0.0
    tv = system.arrays["tether_velocity"][w]
    d = system.positions[w] - system.arrays["tether_point"][w] - tv * system.time
    d = system.box.minimum_image(d)
    if about_mean:
        _, inv = np.unique(tv, axis=0, return_inverse=True)
        inv = np.asarray(inv).reshape(-1)
        for k in range(inv.max() + 1):
            sel = inv == k
            d[sel] -= d[sel].mean(0)
    return float(np.sqrt((d**2).sum(1)).max())


def _example(kind):
    """Conformance configurations: 162 particles in a 3 r_c box, a third of them
    wall particles displaced from (moving) tether points; for the confinement, the
    liquid straddling both push-back planes."""
    from frame import Box, System

    rng = np.random.default_rng(11)
    n = 162
    pos = rng.random((n, 3)) * 3.0
    if kind == "mdpd_tether":
        tp = pos + rng.normal(0, 0.2, (n, 3))
        tv = rng.normal(0, 0.5, (n, 3))
        s = System(
            pos,
            Box([3.0, 3.0, 3.0]),
            velocities=rng.normal(0, 1, (n, 3)),
            units="dpd",
            groups={"wall": np.arange(0, n, 3)},
            arrays={"tether_point": tp, "tether_velocity": tv},
        )
        s.time = 0.7
        return s, tether_term(k_s=3.0)
    if kind == "mdpd_slit_confinement":
        # an external field (fixed planes): the box is not periodic along x, where the walls end
        s = System(
            pos,
            Box([3.0, 3.0, 3.0], [False, True, True]),
            velocities=rng.normal(0, 1, (n, 3)),
            units="dpd",
            groups={"liquid": np.arange(n)},
        )
        return s, slit_confinement_term(0.8, 2.6, 1.1, 2.0, d=0.2, k=25.0)
    s = System(
        pos,
        Box([3.0, 3.0, 3.0], [True, True, False]),
        velocities=rng.normal(0, 1, (n, 3)),
        units="dpd",
        groups={"liquid": np.arange(n)},
    )
    return s, confinement_term(z_lo=0.9, z_hi=2.1, d=0.25, k=25.0)
