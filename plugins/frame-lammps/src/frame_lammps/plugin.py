"""pluggy hooks of frame-lammps: the ``lammps`` backend and its mappings."""

from __future__ import annotations

import frame


@frame.hookimpl
def register_backends(register):
    from .backend import LammpsBackend

    register("lammps", LammpsBackend)


@frame.hookimpl
def register_term_implementations(register):
    from . import mapping as m

    register("lammps", "lj_cut_shift", m.LammpsLJ)
    register("lammps", "mdpd", m.LammpsMDPD)
    register("lammps", "mdpd_body_force", m.LammpsBodyForce)
    register("lammps", "plane_wall", m.LammpsPlaneWall)
    register("lammps", "body_force", m.LammpsUniformBodyForce)


@frame.hookimpl
def register_integrator_implementations(register):
    from . import mapping as m

    register("lammps", "velocity_verlet", m.LammpsVelocityVerlet)
    register("lammps", "langevin", m.LammpsLangevin)
    register("lammps", "dpd_vv", m.LammpsDPDVV)
