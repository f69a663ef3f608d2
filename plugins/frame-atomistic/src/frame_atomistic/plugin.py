"""frame plugin hooks of frame-atomistic: terms (harmonic_bond, harmonic_angle,
lj_molecular, eam) with OpenMM implementations, the cosine_shear integrator and
the scenes atomistic.propane.slab, atomistic.propane.viscosity,
atomistic.propane_gold.slit."""

from __future__ import annotations

from frame import hookimpl


@hookimpl
def register_terms(register):
    from .eam import EAM_SPEC
    from .forcefield import ANGLE_SPEC, BOND_SPEC, LJ_MOLECULAR_SPEC

    for spec in (BOND_SPEC, ANGLE_SPEC, LJ_MOLECULAR_SPEC, EAM_SPEC):
        register(spec)


@hookimpl
def register_term_implementations(register):
    from .openmm_impl import OpenMMEAM, OpenMMHarmonicAngle, OpenMMHarmonicBond, OpenMMLJMolecular

    register("openmm", "harmonic_bond", OpenMMHarmonicBond)
    register("openmm", "harmonic_angle", OpenMMHarmonicAngle)
    register("openmm", "lj_molecular", OpenMMLJMolecular)
    register("openmm", "eam", OpenMMEAM)
    # the lammps backend (plugin frame-lammps) runs them through the frame.api LAMMPS contract
    from .lammps_impl import LammpsEAM, LammpsHarmonicAngle, LammpsHarmonicBond, LammpsLJMolecular

    register("lammps", "harmonic_bond", LammpsHarmonicBond)
    register("lammps", "harmonic_angle", LammpsHarmonicAngle)
    register("lammps", "lj_molecular", LammpsLJMolecular)
    register("lammps", "eam", LammpsEAM)


@hookimpl
def register_integrators(register):
    from .dynamics import CosineShear

    register("cosine_shear", CosineShear)


@hookimpl
def register_integrator_implementations(register):
    from .openmm_impl import OpenMMCosineShear

    register("openmm", "cosine_shear", OpenMMCosineShear)


@hookimpl
def register_scenes(register):
    from .contact_line import AtomisticContactLine
    from .dynamic_angle import AtomisticDynamicContactAngle
    from .filling import AtomisticCapillaryFilling
    from .scenes import PropaneGoldSlit, PropaneSlab, PropaneViscosity

    register(AtomisticCapillaryFilling)
    register(AtomisticContactLine)
    register(AtomisticDynamicContactAngle)
    register(PropaneSlab)
    register(PropaneViscosity)
    register(PropaneGoldSlit)
