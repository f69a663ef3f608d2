"""Hook implementations of the frame-mdpd plugin."""

from __future__ import annotations

import frame


@frame.hookimpl
def register_terms(register):
    from .terms import BODY_FORCE_SPEC, MDPD_SPEC
    from .walls import CONFINEMENT_SPEC, SLIT_CONFINEMENT_SPEC, TETHER_SPEC

    for spec in (MDPD_SPEC, BODY_FORCE_SPEC, TETHER_SPEC, CONFINEMENT_SPEC, SLIT_CONFINEMENT_SPEC):
        register(spec)


@frame.hookimpl
def register_term_implementations(register):
    from .numba_impl import NumbaBodyForce, NumbaConfinement, NumbaMDPD, NumbaSlitConfinement, NumbaTether
    from .reference import ReferenceConfinement, ReferenceMDPD, ReferenceSlitConfinement, ReferenceTether

    register("numba", "mdpd", NumbaMDPD)
    register("numba", "mdpd_body_force", NumbaBodyForce)
    register("numba", "mdpd_tether", NumbaTether)
    register("numba", "mdpd_wall_confinement", NumbaConfinement)
    register("numba", "mdpd_slit_confinement", NumbaSlitConfinement)
    register("reference", "mdpd", ReferenceMDPD)
    register("reference", "mdpd_tether", ReferenceTether)
    register("reference", "mdpd_wall_confinement", ReferenceConfinement)
    register("reference", "mdpd_slit_confinement", ReferenceSlitConfinement)
    # the lammps backend (plugin frame-lammps): the wall terms as native fix addforce variables
    from .lammps_impl import LammpsConfinement, LammpsSlitConfinement, LammpsTether

    register("lammps", "mdpd_tether", LammpsTether)
    register("lammps", "mdpd_wall_confinement", LammpsConfinement)
    register("lammps", "mdpd_slit_confinement", LammpsSlitConfinement)


@frame.hookimpl
def register_integrators(register):
    from .integrators import DPDVelocityVerlet

    register("dpd_vv", DPDVelocityVerlet)


@frame.hookimpl
def register_integrator_implementations(register):
    from .numba_impl import NumbaDPDVV

    register("numba", "dpd_vv", NumbaDPDVV)


@frame.hookimpl
def register_observables(register):
    from .observables import DensityMap, IKProfile, PressureTensor, Profile

    register("mdpd_density_map", DensityMap)
    register("mdpd_pressure", PressureTensor)
    register("mdpd_profile", Profile)
    register("mdpd_ik_profile", IKProfile)


@frame.hookimpl
def register_scenes(register):
    from .scenes import MDPDBulk, MDPDCosineViscosity, MDPDPoiseuille, MDPDSlab, MDPDWall

    register(MDPDBulk)
    register(MDPDSlab)
    register(MDPDPoiseuille)
    register(MDPDCosineViscosity)
    register(MDPDWall)
    from .wetting_scenes import MDPDDynamicContactAngle, MDPDMeniscus, MDPDYoung

    register(MDPDYoung)
    register(MDPDMeniscus)
    register(MDPDDynamicContactAngle)
    from .flow_scenes import MDPDCouette, MDPDWallPoiseuille

    register(MDPDCouette)
    register(MDPDWallPoiseuille)
    from .filling import MDPDCapillaryFilling

    register(MDPDCapillaryFilling)
