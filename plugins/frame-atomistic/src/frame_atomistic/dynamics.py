"""Integration helpers on the OpenMM engine.

* Walls and bath (spec §2): the core's ``frame.Langevin(dt, kT, gamma,
  group="au_thermostat", fixed="au_fixed")`` on the OpenMM backend is the
  masked BAOAB ``CustomIntegrator``: the thermostat acts only on the inner
  gold, fixed gold never moves, propane follows velocity Verlet (NVE).
* :func:`minimize` — ``openmm.LocalEnergyMinimizer`` on the engine's
  context with fixed particles held (mass 0 while minimising).
* :func:`check_time_step` — refuses a time step beyond the stability limit
  of the stiffest bond (velocity Verlet is stable for ω Δt < 2, with
  ω = √(k_V/μ), μ the CH3–CH2 reduced mass: Δt < 21.8 fs; the drift is
  acceptable only for Δt ≲ 4 fs, see the trade-off report).
* :class:`CosineShear` — periodic-perturbation (cosine acceleration)
  NEMD for the shear viscosity (Hess, J. Chem. Phys. 116, 209, 2002):
  every particle of ``group`` feels a_x(z) = A cos(2π z / L_z); the steady
  profile is v_x(z) = V cos(2π z/L_z) with

      η = ρ A / (V k²),   k = 2π/L_z,   ρ the mass density

  The Langevin thermostat acts only on the y and z velocity components
  (they carry no flow), removing the viscous heat without biasing v_x.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import frame
from frame import ValidationError

from .forcefield import PROPANE


def _engine(x):
    return getattr(x, "engine", x)


def minimize(sim, tolerance: float = 10.0, max_iterations: int = 0) -> dict:
    """Minimise the potential energy in place (the engine's ``minimize``: OpenMM's
    LocalEnergyMinimizer, fixed particles held); returns {'energy_before',
    'energy_after'} [kJ/mol]. ``tolerance`` [kJ/(mol nm)] RMS force."""
    eng = _engine(sim)
    if not hasattr(eng, "minimize"):
        raise ValidationError(
            f"minimize needs an engine with energy minimisation (the OpenMM backend), "
            f"not {getattr(eng, 'backend_name', type(eng).__name__)!r}"
        )
    return eng.minimize(tolerance, max_iterations)


def bond_stability_limit_ps(k: float = PROPANE["bond_k"]) -> float:
    """Velocity Verlet stability limit 2/ω of the CH3–CH2 bond [ps]."""
    m3, m2 = PROPANE["mass"]["CH3"], PROPANE["mass"]["CH2"]
    mu = m3 * m2 / (m3 + m2)
    return 2.0 / np.sqrt(k / mu)


def check_time_step(dt_ps: float, safety: float = 0.5) -> None:
    """ValidationError when ``dt_ps`` exceeds ``safety`` × the bond's stability limit."""
    lim = bond_stability_limit_ps()
    if dt_ps >= safety * lim:
        raise ValidationError(
            f"time step {dt_ps * 1000:g} fs is too large: the CH3–CH2 bond (k_V = {PROPANE['bond_k']:g} kJ/(mol nm²)) "
            f"has velocity Verlet stability limit 2/ω = {lim * 1000:.1f} fs; steps above {safety * lim * 1000:.1f} fs "
            "are refused (energy drift is acceptable up to about 4 fs)"
        )


# ------------------------------------------------------------- cosine NEMD
@dataclass
class CosineShear(frame.Integrator):
    """Velocity Verlet with the cosine acceleration a_x = ``amplitude`` cos(2π z/L_z)
    [nm/ps²] on ``group`` and a Langevin thermostat (``kT`` [kJ/mol], ``gamma``
    [1/ps]) on the y, z velocity components of ``group``."""

    kT: float = 1.2471
    gamma: float = 1.0
    amplitude: float = 0.1
    group: str = "all"
    seed: int = 0
    name = "cosine_shear"

    @classmethod
    def example(cls):
        from .forcefield import LJ_MOLECULAR_SPEC, propane_forcefield

        s, _ = LJ_MOLECULAR_SPEC.example()
        return s, propane_forcefield(), cls(dt=0.001, kT=1.2471, gamma=2.0, amplitude=0.5, seed=3)

    def validate(self, system) -> None:
        super().validate(system)
        system.group(self.group)
        if not system.box.periodic[2]:
            raise ValidationError("cosine_shear needs a periodic z axis")
