"""The core's own plugin: built-in backends, the LJ term, integrators,
observables and the ``lj.fluid`` scene."""

from __future__ import annotations

from .hookspecs import hookimpl


@hookimpl
def register_backends(register):
    from .backends.numba_backend import NumbaBackend
    from .backends.openmm_backend import OpenMMBackend
    from .backends.reference import ReferenceBackend

    register("numba", NumbaBackend)
    register("reference", ReferenceBackend)
    register("openmm", OpenMMBackend)


@hookimpl
def register_terms(register):
    from .terms import BODY_FORCE_SPEC, LJ_SPEC, PLANE_WALL_SPEC

    register(LJ_SPEC)
    register(PLANE_WALL_SPEC)
    register(BODY_FORCE_SPEC)


@hookimpl
def register_term_implementations(register):
    from .backends.numba_backend import NumbaLJ
    from .backends.openmm_backend import OpenMMBodyForce, OpenMMLJ, OpenMMPlaneWall
    from .backends.reference import ReferenceBodyForce, ReferenceLJ, ReferencePlaneWall

    register("numba", "lj_cut_shift", NumbaLJ)
    register("reference", "lj_cut_shift", ReferenceLJ)
    register("openmm", "lj_cut_shift", OpenMMLJ)
    register("reference", "plane_wall", ReferencePlaneWall)
    register("openmm", "plane_wall", OpenMMPlaneWall)
    register("reference", "body_force", ReferenceBodyForce)
    register("openmm", "body_force", OpenMMBodyForce)


@hookimpl
def register_integrators(register):
    from .integrators import Langevin, VelocityVerlet

    register("velocity_verlet", VelocityVerlet)
    register("langevin", Langevin)


@hookimpl
def register_integrator_implementations(register):
    from .backends.numba_backend import NumbaLangevin, NumbaVelocityVerlet
    from .backends.openmm_backend import OpenMMVerletLangevin
    from .backends.reference import ReferenceLangevin, ReferenceVelocityVerlet

    register("numba", "velocity_verlet", NumbaVelocityVerlet)
    register("numba", "langevin", NumbaLangevin)
    register("reference", "velocity_verlet", ReferenceVelocityVerlet)
    register("reference", "langevin", ReferenceLangevin)
    register("openmm", "velocity_verlet", OpenMMVerletLangevin)
    register("openmm", "langevin", OpenMMVerletLangevin)


@hookimpl
def register_observables(register):
    from .observables import MSD, RDF, Momentum, Thermo

    register("thermo", Thermo)
    register("momentum", Momentum)
    register("rdf", RDF)
    register("msd", MSD)


@hookimpl
def register_scenes(register):
    from .scenes.lj_fluid import LJFluid

    register(LJFluid)
