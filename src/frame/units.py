"""Unit systems known to frame.

``lj`` and ``dpd`` and ``dem`` are reduced unit systems (k_B = 1, energies in
units of epsilon or k_BT). ``openmm`` is OpenMM's: nm, ps, amu (g/mol),
kJ/mol, K, with k_B = 0.0083144626 kJ/(mol K).
"""

from __future__ import annotations

from dataclasses import dataclass

from .errors import ValidationError

BOLTZMANN_KJ_PER_MOL_K = 0.00831446261815324  # k_B * N_A [kJ/(mol K)]
KJ_PER_MOL_PER_EV = 96.48533212331002  # [kJ/mol per eV] (CODATA e * N_A / 1000)
EV_PER_KJ_PER_MOL = 1.0 / KJ_PER_MOL_PER_EV  # [eV per kJ/mol]


@dataclass(frozen=True)
class UnitSystem:
    name: str
    length: str
    time: str
    mass: str
    energy: str
    temperature: str
    kB: float  # Boltzmann constant in energy/temperature


UNIT_SYSTEMS = {
    "lj": UnitSystem("lj", "sigma", "tau", "m", "epsilon", "epsilon/k_B", 1.0),
    "dpd": UnitSystem("dpd", "r_c", "tau", "m", "k_BT", "k_BT/k_B", 1.0),
    "dem": UnitSystem("dem", "R", "t0", "m", "E0", "E0/k_B", 1.0),
    "openmm": UnitSystem("openmm", "nm", "ps", "amu", "kJ/mol", "K", BOLTZMANN_KJ_PER_MOL_K),
}


def get_units(name: str) -> UnitSystem:
    """Look up a unit system by name, with a clear error."""
    try:
        return UNIT_SYSTEMS[name]
    except KeyError:
        from .errors import suggest

        raise ValidationError(f"unknown unit system {name!r}{suggest(name, UNIT_SYSTEMS)}") from None
