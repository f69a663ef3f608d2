"""Term kinds built into the core.

``lj_cut_shift`` — Lennard-Jones (2.7), cut at r_c and shifted so that U is
continuous there:

    U(r) = 4 eps [(sigma/r)^12 − (sigma/r)^6] − U_LJ(r_c),  r < r_c

Per type pair: ``epsilon`` [energy], ``sigma`` [length], optional
``r_cut`` [length]; missing pairs are mixed Lorentz–Berthelot from per-type
``epsilon``/``sigma`` (eps_ij = sqrt(eps_i eps_j), sigma_ij = (sigma_i + sigma_j)/2).
A pair without its own ``r_cut`` uses the global ``r_cut`` or, if that is
not set, ``r_cut_sigma * sigma_ij`` (default 2.5 sigma_ij).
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
    t = Term("lj_cut_shift", params={"r_cut": 1.7},
             pairs={("A", "A"): {"epsilon": 1.0, "sigma": 1.0}, ("A", "B"): {"epsilon": 0.8, "sigma": 1.05},
                    ("B", "B"): {"epsilon": 1.2, "sigma": 0.95, "r_cut": 1.5}})
    return s, t


LJ_SPEC = TermSpec(
    kind="lj_cut_shift",
    doc=__doc__.split("\n\n")[1],
    params=[Param("r_cut", None, "length", "global cut-off", low=0, low_inclusive=False),
            Param("r_cut_sigma", 2.5, "sigma", "cut-off in units of sigma_ij when r_cut is not set", low=0,
                  low_inclusive=False),
            Param("shift", True, "", "shift U to zero at the cut-off", kind=bool),
            Param("exclude_bonded", True, "", "no LJ between bonded pairs (OpenMM backend)", kind=bool)],
    pair_params=[Param("epsilon", unit="energy", low=0), Param("sigma", unit="length", low=0, low_inclusive=False),
                 Param("r_cut", None, "length", low=0, low_inclusive=False)],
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
