"""Term kinds built into the core.

``lj_cut_shift`` — Lennard-Jones (2.7), cut at r_c and shifted so that U is
continuous there:

    U(r) = 4 eps [(sigma/r)^12 − (sigma/r)^6] − U_LJ(r_c),  r < r_c

Per type pair: ``epsilon`` [energy], ``sigma`` [length], optional
``r_cut`` [length]; missing pairs are mixed Lorentz–Berthelot from per-type
``epsilon``/``sigma`` (eps_ij = sqrt(eps_i eps_j), sigma_ij = (sigma_i + sigma_j)/2).
A pair without its own ``r_cut`` uses the global ``r_cut`` or, if that is
not set, ``r_cut_sigma * sigma_ij`` (default 2.5 sigma_ij).

``plane_wall`` — harmonic walls normal to one axis on a group (PLANE_WALL_DOC
below; reference, OpenMM and, through frame-lammps, LAMMPS).

``body_force`` — a uniform acceleration along one axis on a group (BODY_FORCE_DOC
below: a pressure-gradient drive; reference, OpenMM, LAMMPS).
"""

from __future__ import annotations

import numpy as np

from .errors import ValidationError
from .forcefield import Param, Term, TermSpec


def _lj_mix(ti: dict, tj: dict, params: dict) -> dict:
    return {"epsilon": float(np.sqrt(ti["epsilon"] * tj["epsilon"])), "sigma": 0.5 * (ti["sigma"] + tj["sigma"])}


def lj_fill_cutoffs(rt, system) -> None:
    """``fill`` of LJ-like specs: a pair without its own ``r_cut`` gets the
    global ``r_cut`` (when the spec has one and it is set) or
    ``r_cut_sigma * sigma_ij``."""
    rc = rt.pair_tables["r_cut"]
    missing = np.isnan(rc)
    if missing.any():
        if rt.params.get("r_cut") is not None:
            rc[missing] = rt.params["r_cut"]
        else:
            rc[missing] = rt.params["r_cut_sigma"] * rt.pair_tables["sigma"][missing]


def lj_check_cutoffs(rt, system) -> None:
    """``validate`` of LJ-like specs: every pair cut-off > 0."""
    if np.any(rt.pair_tables["r_cut"] <= 0):
        raise ValidationError(f"term {rt.label!r}: r_cut must be > 0")


def _lj_example():
    from .system import Box, System

    rng = np.random.default_rng(7)
    pos = np.array([[i, j, k] for i in range(3) for j in range(3) for k in range(3)], float) * 1.2
    pos += rng.normal(0, 0.08, pos.shape)
    s = System(pos, Box([3.6, 3.6, 3.6]), types=np.arange(27) % 2, type_names=["A", "B"])
    t = Term(
        "lj_cut_shift",
        params={"r_cut": 1.7},
        pairs={
            ("A", "A"): {"epsilon": 1.0, "sigma": 1.0},
            ("A", "B"): {"epsilon": 0.8, "sigma": 1.05},
            ("B", "B"): {"epsilon": 1.2, "sigma": 0.95, "r_cut": 1.5},
        },
    )
    return s, t


LJ_SPEC = TermSpec(
    kind="lj_cut_shift",
    doc=__doc__.split("\n\n")[1],
    params=[
        Param("r_cut", None, "length", "global cut-off", low=0, low_inclusive=False),
        Param(
            "r_cut_sigma",
            2.5,
            "sigma",
            "cut-off in units of sigma_ij when r_cut is not set",
            low=0,
            low_inclusive=False,
        ),
        Param("shift", True, "", "shift U to zero at the cut-off", kind=bool),
        Param("exclude_bonded", True, "", "no LJ between bonded pairs (OpenMM backend)", kind=bool),
    ],
    pair_params=[
        Param("epsilon", unit="energy", low=0),
        Param("sigma", unit="length", low=0, low_inclusive=False),
        Param("r_cut", None, "length", low=0, low_inclusive=False),
    ],
    type_params=[Param("epsilon", unit="energy", low=0), Param("sigma", unit="length", low=0, low_inclusive=False)],
    mixing=_lj_mix,
    cutoff=lambda rt: float(np.max(rt.pair_tables["r_cut"])),
    fill=lj_fill_cutoffs,
    validate=lj_check_cutoffs,
    provides=("per_particle_energy", "per_particle_virial"),
    example=_lj_example,
)


def lj_term(epsilon: float = 1.0, sigma: float = 1.0, r_cut: float = 2.5, types=("A",), name=None) -> Term:
    """A one-type (or same-parameter multi-type) cut-and-shift LJ term."""
    pairs = {}
    for i, a in enumerate(types):
        for b in types[i:]:
            pairs[(a, b)] = {"epsilon": epsilon, "sigma": sigma}
    return Term("lj_cut_shift", params={"r_cut": r_cut}, pairs=pairs, name=name)


# ------------------------------------------------------------------ plane wall
PLANE_WALL_DOC = """``plane_wall`` — harmonic walls normal to one axis on the particles of the
term's groups (a shutter in front of a slit, a piston face):

    U = ½ k (x_a − hi)²  for x_a > hi,   ½ k (lo − x_a)²  for x_a < lo,   0 between,

with x_a the coordinate along ``axis`` [length], ``k`` [energy/length²]; ``lo``
or ``hi`` left out (None) is no wall on that side. Coordinates are absolute
(not minimum-image): the planes lie inside the box and the particles the walls
act on stay on one side of the periodic boundary along the axis. The virial is
W_aa = Σ x_a F_a (planes fixed in space: −dU/dε_aa of a strain about the
origin)."""


def plane_wall_field(positions, mask, axis: int, lo: float | None, hi: float | None, k: float):
    """The ``plane_wall`` law on ``positions`` (N, 3): (F along ``axis`` (N,),
    energy, W_aa = Σ x_a F_a) for the particles in ``mask``; the one formula the
    reference and LAMMPS implementations evaluate."""
    x = np.asarray(positions, float)[:, axis]
    lo = -np.inf if lo is None else float(lo)
    hi = np.inf if hi is None else float(hi)
    d = np.where(x > hi, x - hi, np.where(x < lo, x - lo, 0.0)) * np.asarray(mask, bool)
    f = -float(k) * d
    return f, 0.5 * float(k) * float((d**2).sum()), float((x * f).sum())


def _plane_wall_validate(rt, system) -> None:
    p = rt.params
    if p["lo"] is None and p["hi"] is None:
        raise ValidationError(f"term {rt.label!r}: give lo, hi or both (a wall needs a plane)")
    if p["lo"] is not None and p["hi"] is not None and not p["lo"] < p["hi"]:
        raise ValidationError(f"term {rt.label!r}: lo = {p['lo']} must be below hi = {p['hi']}")
    a = "xyz".index(p["axis"])
    L = float(system.box.lengths[a])
    for side in ("lo", "hi"):
        v = p[side]
        if v is not None and system.box.periodic[a] and not 0.0 <= v <= L:
            raise ValidationError(
                f"term {rt.label!r}: {side} = {v} lies outside the periodic box along "
                f"{p['axis']} [0, {L}]: absolute walls need planes inside the box"
            )


def _plane_wall_example():
    from .system import Box, System

    rng = np.random.default_rng(11)
    pos = rng.uniform(0.0, 4.0, (40, 3))
    s = System(
        pos, Box([4.0, 4.0, 4.0]), types=np.zeros(40, int), type_names=["A"], groups={"held": np.arange(0, 40, 2)}
    )
    return s, Term("plane_wall", params={"axis": "y", "lo": 1.0, "hi": 2.5, "k": 30.0}, groups=("held",))


PLANE_WALL_SPEC = TermSpec(
    kind="plane_wall",
    doc=PLANE_WALL_DOC,
    params=[
        Param("axis", "x", "", "axis normal to the walls", kind=str, choices=("x", "y", "z")),
        Param("lo", None, "length", "lower wall plane (None: none)"),
        Param("hi", None, "length", "upper wall plane (None: none)"),
        Param("k", 100.0, "energy/length^2", "wall stiffness", low=0, low_inclusive=False),
    ],
    cutoff=lambda rt: 0.0,
    pairwise=False,
    validate=_plane_wall_validate,
    example=_plane_wall_example,
)


def plane_wall_term(
    axis: str = "x", lo: float | None = None, hi: float | None = None, k: float = 100.0, groups=("all",), name=None
) -> Term:
    """A :data:`PLANE_WALL_SPEC` term: particles of ``groups`` kept at lo ≤ x_axis ≤ hi.

    >>> plane_wall_term("x", hi=3.0, k=500.0, groups=("reservoir",)).params["hi"]
    3.0
    """
    return Term("plane_wall", params={"axis": axis, "lo": lo, "hi": hi, "k": k}, groups=tuple(groups), name=name)


# ------------------------------------------------------------------ body force
BODY_FORCE_DOC = """``body_force`` — a uniform acceleration ``g`` [length/time²] along one axis
on the particles of the term's groups (a pressure-gradient drive: in a channel it
acts as the uniform pressure gradient −dp/dx = ρ g of Poiseuille flow):

    F_i = m_i g ê_axis,   U = −Σ_i m_i g x_a,i,

with x_a the coordinate as the backend stores it (unwrapped on OpenMM; along a
periodic axis U is a bookkeeping quantity, the force is exact). The virial is
W_aa = Σ x_a F_a (as ``plane_wall``)."""


def body_force_field(positions, masses, mask, axis: int, g: float):
    """The ``body_force`` law: (F along ``axis`` (N,), energy, W_aa) for the
    particles in ``mask``; the one formula the reference and LAMMPS
    implementations evaluate."""
    x = np.asarray(positions, float)[:, axis]
    f = float(g) * np.asarray(masses, float) * np.asarray(mask, bool)
    return f, -float((f * x).sum()), float((x * f).sum())


def _body_force_example():
    from .system import Box, System

    rng = np.random.default_rng(13)
    pos = rng.uniform(0.0, 4.0, (30, 3))
    s = System(
        pos,
        Box([4.0, 4.0, 4.0]),
        types=np.zeros(30, int),
        type_names=["A"],
        masses=rng.uniform(0.5, 2.0, 30),
        groups={"driven": np.arange(1, 30, 3)},
    )
    return s, Term("body_force", params={"axis": "x", "g": 0.7}, groups=("driven",))


BODY_FORCE_SPEC = TermSpec(
    kind="body_force",
    doc=BODY_FORCE_DOC,
    params=[
        Param("axis", "x", "", "axis of the acceleration", kind=str, choices=("x", "y", "z")),
        Param("g", 0.0, "length/time^2", "acceleration (either sign)"),
    ],
    cutoff=lambda rt: 0.0,
    pairwise=False,
    example=_body_force_example,
)


def body_force_term(axis: str = "x", g: float = 0.0, groups=("all",), name=None) -> Term:
    """A :data:`BODY_FORCE_SPEC` term: every particle of ``groups`` accelerated by ``g`` along ``axis``.

    >>> body_force_term("x", g=2.5e-3, groups=("liquid",)).params["g"]
    0.0025
    """
    return Term("body_force", params={"axis": axis, "g": g}, groups=tuple(groups), name=name)
