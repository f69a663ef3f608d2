"""frame-mdpd: many-body DPD (Warren 2003; thesis chapter 4) for frame.

Term ``mdpd`` (two-pass density, kernels ``warren`` and ``lucy``),
integrator ``dpd_vv`` (Groot–Warren velocity Verlet with the pairwise DPD
thermostat), profile/pressure observables and the scenes ``mdpd.bulk``,
``mdpd.slab`` and ``mdpd.poiseuille``.

Example
-------
>>> import frame, frame_mdpd
>>> term = frame_mdpd.mdpd_term(A=-40.0, B=25.0, r_d=0.75)
>>> integ = frame_mdpd.DPDVelocityVerlet(dt=0.01, kT=1.0, gamma=18.0, seed=1)
"""

from __future__ import annotations

from .integrators import DPDVelocityVerlet
from .terms import MDPD_SPEC, body_force_term, mdpd_term, warren_eos

__all__ = ["DPDVelocityVerlet", "MDPD_SPEC", "mdpd_term", "body_force_term", "warren_eos"]
