"""frame-atomistic: united-atom propane and EAM gold on the OpenMM backend
(spec/atomistic.md, thesis chapter 5).

Units inside are OpenMM's (nm, ps, amu, kJ/mol, K); eV and Å appear only at
the ASE boundary (EAM tables, builders, :class:`frame.ase.FrameCalculator`).

Example
-------
>>> import frame, frame_atomistic as fa
>>> slab = fa.gold_slab(size=(4, 4), layers=4)
>>> system = fa.to_system(slab)
>>> ff = frame.ForceField([fa.eam_term()])
"""

from .builders import (
    PROPANE_ANGLE_DEG,
    PROPANE_BOND_NM,
    gold_slab,
    pack_propane,
    propane_gold_slit,
    propane_molecule,
    to_system,
)
from .dynamics import check_time_step, minimize
from .eam import EAMTables, eam_term, zjw_au_functions
from .forcefield import PROPANE, angle_term, bond_term, lj_term_molecular, propane_forcefield, propane_gold_forcefield

__all__ = [
    "gold_slab",
    "pack_propane",
    "propane_molecule",
    "propane_gold_slit",
    "to_system",
    "EAMTables",
    "eam_term",
    "zjw_au_functions",
    "propane_forcefield",
    "propane_gold_forcefield",
    "bond_term",
    "angle_term",
    "lj_term_molecular",
    "PROPANE",
    "minimize",
    "check_time_step",
    "PROPANE_BOND_NM",
    "PROPANE_ANGLE_DEG",
]
