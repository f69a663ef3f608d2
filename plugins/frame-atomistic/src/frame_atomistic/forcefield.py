"""United-atom propane and propane–gold force field (spec/atomistic.md §1).

Terms (OpenMM units: nm, kJ/mol, rad):

* ``harmonic_bond`` (5.1):  U = ½ k_V (r − r₀)²  over every topology bond,
  k_V = 60 786 kJ/(mol nm²), r₀ = 0.154 nm.
* ``harmonic_angle`` (5.2): U = ½ k_W (φ − φ₀)²  over every topology angle,
  k_W = 520.558 kJ/(mol rad²), φ₀ = 112.4°.
* ``lj_molecular``: 4ε_ij[(σ_ij/r)¹² − (σ_ij/r)⁶] − U_ij(r_c,ij) for r < r_c,ij = 2.5 σ_ij,
  cut and shifted per type pair, **no LJ between sites of the same molecule**
  (every intramolecular pair is excluded, not only bonded ones). Missing
  pairs are mixed Lorentz–Berthelot (ε_ij = √(ε_i ε_j), σ_ij = (σ_i + σ_j)/2);
  a pair with ε = 0 (Au–Au: gold interacts with gold through EAM only) is
  left out of the OpenMM interaction groups.

Parameters (CH3 15.035 amu, CH2 14.027 amu):

| pair      | ε [kJ/mol] | σ [nm] |
| CH3–CH3   | 0.733      | 0.3905 |
| CH2–CH2   | 0.494      | 0.3905 |
| CH3–CH2   | √(0.733·0.494) | 0.3905 |
| Au–CH3/2  | 1.795      | 0.328  |
"""

from __future__ import annotations

import numpy as np

from frame import ForceField, Param, Term, TermSpec, ValidationError
from frame.terms import lj_check_cutoffs, lj_fill_cutoffs

PROPANE = {
    "mass": {"CH3": 15.035, "CH2": 14.027},
    "bond_k": 60786.0,
    "bond_r0": 0.154,
    "angle_k": 520.558,
    "angle_theta0_deg": 112.4,
    "lj": {("CH3", "CH3"): (0.733, 0.3905), ("CH2", "CH2"): (0.494, 0.3905)},
    "au_ch": (1.795, 0.328),
    "r_cut_sigma": 2.5,
}


# ----------------------------------------------------------------- specs
def _need_topology(what):
    def validate(rt, system):
        topo = system.topology
        arr = getattr(topo, what) if topo is not None else np.zeros((0,))
        if len(arr) == 0:
            raise ValidationError(f"term {rt.label!r}: the system has no {what} in its topology")

    return validate


BOND_SPEC = TermSpec(
    kind="harmonic_bond",
    doc="U = ½ k (r − r0)² over every topology bond (5.1)",
    params=[
        Param("k", PROPANE["bond_k"], "kJ/(mol nm^2)", "force constant k_V", low=0),
        Param("r0", PROPANE["bond_r0"], "nm", "equilibrium length", low=0, low_inclusive=False),
    ],
    needs_topology=True,
    validate=_need_topology("bonds"),
    pairwise=False,
    example=lambda: _propane_example("harmonic_bond"),
)

ANGLE_SPEC = TermSpec(
    kind="harmonic_angle",
    doc="U = ½ k (θ − θ0)² over every topology angle (5.2)",
    params=[
        Param("k", PROPANE["angle_k"], "kJ/(mol rad^2)", "force constant k_W", low=0),
        Param("theta0", PROPANE["angle_theta0_deg"], "deg", "equilibrium angle", low=0, high=180),
    ],
    needs_topology=True,
    validate=_need_topology("angles"),
    pairwise=False,
    example=lambda: _propane_example("harmonic_angle"),
)


def _lj_mix(ti, tj, params):
    return {"epsilon": float(np.sqrt(ti["epsilon"] * tj["epsilon"])), "sigma": 0.5 * (ti["sigma"] + tj["sigma"])}


LJ_MOLECULAR_SPEC = TermSpec(
    kind="lj_molecular",
    doc="cut-and-shifted LJ per type pair (own cut-off r_c = r_cut_sigma·σ_ij), no intramolecular pairs",
    params=[
        Param(
            "r_cut_sigma",
            PROPANE["r_cut_sigma"],
            "sigma",
            "cut-off per pair in units of its σ_ij",
            low=0,
            low_inclusive=False,
        ),
        Param("shift", True, "", "shift each pair's U to zero at its cut-off", kind=bool),
        Param(
            "native",
            True,
            "",
            "OpenMM NonbondedForce for the Lorentz–Berthelot pairs when they share one "
            "cut-off (shift as an energy-only force); False: CustomNonbondedForce",
            kind=bool,
        ),
    ],
    pair_params=[
        Param("epsilon", unit="kJ/mol", low=0),
        Param("sigma", unit="nm", low=0, low_inclusive=False),
        Param("r_cut", None, "nm", low=0, low_inclusive=False),
    ],
    type_params=[Param("epsilon", unit="kJ/mol", low=0), Param("sigma", unit="nm", low=0, low_inclusive=False)],
    mixing=_lj_mix,
    cutoff=lambda rt: float(np.max(np.where(rt.pair_tables["epsilon"] > 0, rt.pair_tables["r_cut"], 0.0))),
    fill=lj_fill_cutoffs,
    validate=lj_check_cutoffs,
    example=lambda: _propane_example("lj_molecular"),
)


def _propane_example(kind):
    """Conformance configuration: liquid propane, 2.2 nm box at 600 kg/m³ (about 87
    molecules), bonds and angles strained by the packing's random placement."""
    from .builders import pack_propane, to_system

    L = np.array([2.2, 2.2, 2.2])
    x = pack_propane([0, 0, 0], L, L, density=600.0, seed=3)
    x = x + np.random.default_rng(4).normal(0, 0.005, x.shape)
    s = to_system(propane=x, box=L, temperature=200.0)
    term = {"harmonic_bond": bond_term, "harmonic_angle": angle_term}.get(kind, lj_term_molecular)()
    return s, term


def bond_term(k: float = PROPANE["bond_k"], r0: float = PROPANE["bond_r0"]) -> Term:
    return Term("harmonic_bond", params={"k": k, "r0": r0})


def angle_term(k: float = PROPANE["angle_k"], theta0: float = PROPANE["angle_theta0_deg"]) -> Term:
    return Term("harmonic_angle", params={"k": k, "theta0": theta0})


def lj_term_molecular(
    gold: bool = False, r_cut_sigma: float = 2.5, shift: bool = True, native: bool = True, name=None
) -> Term:
    """LJ of propane (CH3, CH2) and, with ``gold``, Au–CH_x (Au–Au ε = 0: EAM only)."""
    pairs = {k: {"epsilon": e, "sigma": s} for k, (e, s) in PROPANE["lj"].items()}
    e3, s3 = PROPANE["lj"][("CH3", "CH3")]
    e2, s2 = PROPANE["lj"][("CH2", "CH2")]
    pairs[("CH3", "CH2")] = {"epsilon": float(np.sqrt(e3 * e2)), "sigma": 0.5 * (s3 + s2)}  # Lorentz–Berthelot
    if gold:
        e, s = PROPANE["au_ch"]
        pairs[("Au", "CH3")] = {"epsilon": e, "sigma": s}
        pairs[("Au", "CH2")] = {"epsilon": e, "sigma": s}
        pairs[("Au", "Au")] = {"epsilon": 0.0, "sigma": s}
    return Term(
        "lj_molecular", params={"r_cut_sigma": r_cut_sigma, "shift": shift, "native": native}, pairs=pairs, name=name
    )


def propane_forcefield(**lj) -> ForceField:
    """Bonds, angles and intermolecular LJ of united-atom propane."""
    return ForceField([bond_term(), angle_term(), lj_term_molecular(**lj)])


def propane_gold_forcefield(eam_potential: str = "zjw", eam_mode: str = "auto", r_cut_sigma: float = 2.5) -> ForceField:
    """Propane + Au–CH_x LJ + EAM gold (group ``au``)."""
    from .eam import eam_term

    return ForceField(
        [
            bond_term(),
            angle_term(),
            lj_term_molecular(gold=True, r_cut_sigma=r_cut_sigma),
            eam_term(eam_potential, group="au", mode=eam_mode),
        ]
    )
