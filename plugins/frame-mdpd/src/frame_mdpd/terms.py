"""Term kinds of the MDPD plugin.

``mdpd`` — Warren's many-body DPD conservative force (thesis (4.8)):

    F_C,ij = [A_ij ω_C(r) + B (ρ̄_i + ρ̄_j) ω_d(r)] e_ij
    ω_C = 1 − r/r_c (r < r_c),   ω_d = 1 − r/r_d (r < r_d)
    ρ̄_i = Σ_{j≠i} w_ρ(r_ij)

with the density kernel ``kernel="warren"`` (default, the thesis model)
w_ρ = 15/(2π r_d³) (1 − r/r_d)², or ``kernel="lucy"`` (LAMMPS
``mdpd/rhosum``: no self term, every neighbour weighted 1)
w_ρ = 105/(16π r_d³) (1 + 3r/r_d)(1 − r/r_d)³.

Energy (many-body, exact potential of the Warren force):

    U = Σ_i (π r_d⁴ B / 30) ρ̄_i² + Σ_pairs A_ij r_c ω_C² / 2

``force_weight="gradient"`` (default) makes the density part of the force
the exact gradient of U for either kernel: f_ij = −(π r_d⁴ B/15)(ρ̄_i+ρ̄_j)
w_ρ'(r); for the Warren kernel this is B (ρ̄_i+ρ̄_j)(1 − r/r_d) exactly. For
the Lucy kernel LAMMPS keeps the weight 1 − r/r_d, which is *not* the
gradient of any energy: ``force_weight="lammps"`` reproduces that (use it to
compare with LAMMPS ``pair_style mdpd``; U is then only reported, not the
potential of the force). The virial W = Σ_pairs r_ij ⊗ f_ij is the exact
volume derivative of U (every term depends on pair distances only).

Parameters: A_ij [k_BT/r_c] per type pair (A < 0 attractive), B [k_BT r_c⁴]
(one value: a pair-dependent B has no many-body potential), r_c, r_d [r_c].

``mdpd_body_force`` — a constant body force along ``flow_axis`` [k_BT/r_c],
+g in the lower half of the box along ``gradient_axis`` and −g in the upper
half (``profile="double"``: periodic double Poiseuille flow), +g
everywhere (``profile="uniform"``) or g cos(2π z/L_z) (``profile="cosine"``:
the periodic-perturbation flow of Hess 2002, with z the gradient axis). It does no work on average and has no
potential: energy and virial contributions are reported as zero.
"""

from __future__ import annotations

import numpy as np

from frame import Param, Term, TermSpec, ValidationError


def _mix_mean(ti: dict, tj: dict, params: dict) -> dict:
    return {"A": 0.5 * (ti["A"] + tj["A"])}


def _validate_mdpd(rt, system) -> None:
    p = rt.params
    if p["r_d"] > p["r_c"]:
        raise ValidationError(f"term {rt.label!r}: r_d ({p['r_d']}) must not exceed r_c ({p['r_c']})")


MDPD_SPEC = TermSpec(
    kind="mdpd",
    doc=__doc__.split("\n\n")[1],
    params=[
        Param("B", 25.0, "k_BT r_c^4", "many-body repulsion (one value for all pairs)", low=0),
        Param("r_c", 1.0, "r_c", "cut-off of the attraction A", low=0, low_inclusive=False),
        Param("r_d", 0.75, "r_c", "range of the density kernel and of the repulsion", low=0, low_inclusive=False),
        Param("kernel", "warren", "", "density kernel", kind=str, choices=("warren", "lucy")),
        Param(
            "force_weight",
            "gradient",
            "",
            "'gradient' (exact -grad U) or 'lammps' (1 - r/r_d, as pair_style mdpd)",
            kind=str,
            choices=("gradient", "lammps"),
        ),
    ],
    pair_params=[Param("A", unit="k_BT/r_c", doc="attraction amplitude (A < 0 attractive)")],
    type_params=[Param("A", unit="k_BT/r_c", doc="per-type A, mixed arithmetically")],
    mixing=_mix_mean,
    cutoff=lambda rt: float(max(rt.params["r_c"], rt.params["r_d"])),
    validate=_validate_mdpd,
    provides=(
        "per_particle_energy",
        "per_particle_virial",
        "mdpd_dissipative_virial",
        "mdpd_random_virial",
        "mdpd_density",
    ),
    example=lambda: _example("mdpd"),
)

AXES = {"x": 0, "y": 1, "z": 2}

BODY_FORCE_SPEC = TermSpec(
    kind="mdpd_body_force",
    doc=__doc__.split("\n\n")[-1],
    params=[
        Param("g", 0.02, "k_BT/r_c", "body force per particle", low=None),
        Param("flow_axis", "x", "", "direction of the force", kind=str, choices=("x", "y", "z")),
        Param("gradient_axis", "z", "", "axis split in two halves (double profile)", kind=str, choices=("x", "y", "z")),
        Param(
            "profile",
            "double",
            "",
            "'double' (+g lower half, -g upper half), 'uniform' or 'cosine' (g cos(2 pi z / L_z))",
            kind=str,
            choices=("double", "uniform", "cosine"),
        ),
    ],
    cutoff=lambda rt: 0.0,
    pairwise=False,
    conservative=False,
    example=lambda: _example("mdpd_body_force"),
)


def _example(kind):
    """A small configuration for the conformance suite: 162 particles (ρ = 6) of two
    types in a 3 r_c box, random velocities; A per type pair (Lucy kernel for mdpd)."""

    from frame import Box, System

    rng = np.random.default_rng(5)
    n = 162
    pos = rng.random((n, 3)) * 3.0
    s = System(
        pos,
        Box([3.0, 3.0, 3.0]),
        velocities=rng.normal(0, 1, (n, 3)),
        types=np.arange(n) % 2,
        type_names=["L", "S"],
        units="dpd",
    )
    if kind == "mdpd":
        t = Term(
            "mdpd",
            params={"B": 25.0, "kernel": "lucy"},
            pairs={("L", "L"): {"A": -40.0}, ("L", "S"): {"A": -30.0}, ("S", "S"): {"A": -40.0}},
        )
    else:
        t = Term("mdpd_body_force", params={"g": 0.05})
    return s, t


def mdpd_term(
    A: float = -40.0,
    B: float = 25.0,
    r_c: float = 1.0,
    r_d: float = 0.75,
    kernel: str = "warren",
    force_weight: str = "gradient",
    types=("A",),
    pairs: dict | None = None,
    name=None,
) -> Term:
    """An ``mdpd`` term: the same A for every pair of ``types`` unless ``pairs``
    ({(t1, t2): A}) overrides some (e.g. A_sl for wall-liquid pairs)."""
    pp = {}
    for i, a in enumerate(types):
        for b in types[i:]:
            pp[(a, b)] = {"A": float(A)}
    for k, v in (pairs or {}).items():
        pp[tuple(k)] = {"A": float(v)}
    return Term(
        "mdpd",
        params={"B": B, "r_c": r_c, "r_d": r_d, "kernel": kernel, "force_weight": force_weight},
        pairs=pp,
        name=name,
    )


def body_force_term(g: float, flow_axis="x", gradient_axis="z", profile="double", groups=("all",), name=None) -> Term:
    return Term(
        "mdpd_body_force",
        params={"g": g, "flow_axis": flow_axis, "gradient_axis": gradient_axis, "profile": profile},
        groups=groups,
        name=name,
    )


def warren_eos(rho, A=-40.0, B=25.0, r_d=0.75, kT=1.0, alpha=0.101, c=4.16, d=18.0):
    """Warren's empirical MDPD equation of state (Warren 2003):
    p = ρ k_BT + α A ρ² + 2 α B r_d⁴ (ρ³ − c ρ² + d)  [k_BT/r_c³];
    returns (p, dp/dρ)."""
    rho = np.asarray(rho, float)
    p = rho * kT + alpha * A * rho**2 + 2 * alpha * B * r_d**4 * (rho**3 - c * rho**2 + d)
    dp = kT + 2 * alpha * A * rho + 2 * alpha * B * r_d**4 * (3 * rho**2 - 2 * c * rho)
    return p, dp


def groot_warren_eos(rho, A, kT=1.0, alpha=0.101):
    """Pure DPD (Groot & Warren 1997): p = ρ k_BT + α A ρ² (valid for ρ > 2)."""
    rho = np.asarray(rho, float)
    return rho * kT + alpha * A * rho**2


def eos_liquid_density(p=0.0, A=-40.0, B=25.0, r_d=0.75, kT=1.0, **kw):
    """The density on the liquid branch of Warren's fit where the pressure is ``p``
    (the largest root, above the van der Waals loop): the liquid that coexists with
    a vapour of pressure ``p`` (≈ 0 for the thesis fluid). Bisection on the branch
    where ∂p/∂ρ > 0. The fit has p(0) ≠ 0, so it says nothing about the vapour."""
    rr = np.linspace(1.0, 20.0, 4000)
    pp, dp = warren_eos(rr, A, B, r_d, kT, **kw)
    ok = np.flatnonzero((pp[:-1] - p) * (pp[1:] - p) <= 0)
    if len(ok) == 0:
        return float("nan")
    k = ok[-1]
    lo, hi = rr[k], rr[k + 1]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if (warren_eos(mid, A, B, r_d, kT, **kw)[0] - p) * (warren_eos(lo, A, B, r_d, kT, **kw)[0] - p) <= 0:
            hi = mid
        else:
            lo = mid
    return float(0.5 * (lo + hi))
