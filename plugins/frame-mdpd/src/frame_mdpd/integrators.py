"""The DPD integrator ``dpd_vv``: Groot–Warren modified velocity Verlet with
the pairwise DPD thermostat (thesis (4.3)–(4.5)):

    v_half   = v + δt F/(2m);   x(t+δt) = x + δt v_half
    ṽ        = v + λ δt F/m                       (λ = 0.5: plain velocity Verlet)
    F(t+δt)  = F_C(x) + F_D(x, ṽ) + F_R(x)
    v(t+δt)  = v_half + δt F(t+δt)/(2m)

F_D = −γ ω_C² (v_ij·e_ij) e_ij, F_R = σ ω_C ζ_ij e_ij/√δt with
σ² = 2 γ k_BT (fluctuation–dissipation) and ω_C = 1 − r/r_c of the ``mdpd``
term, which evaluates both in its pair loop (one pass). ζ_ij = ζ_ji are keyed
by (seed, step, min(i,j), max(i,j)) (frame.backends.rng): reproducible,
independent of thread count and pair order. This is LAMMPS' ``fix mvv/dpd λ``.

The thesis writes the noise amplitude as q: q² = 2γk_BT, so q = 6 gives γ = 18.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from frame import Integrator, ValidationError


@dataclass
class DPDVelocityVerlet(Integrator):
    """Parameters
    ----------
    dt : time step [r_c sqrt(m/k_BT)]
    kT : thermostat temperature [k_BT]
    gamma : friction γ [m/τ]; σ = sqrt(2 γ kT)
    seed : noise seed
    lam : Groot–Warren λ (0.5 = velocity Verlet; 0.65 was GW's choice)
    noise : 'gaussian' (Φ⁻¹(u) of one keyed uniform, Acklam, rel. error < 1.2e-9) or
        'uniform' (√3(2u−1), unit variance, the cheapest)
    """

    kT: float = 1.0
    gamma: float = 4.5
    seed: int = 0
    lam: float = 0.5
    noise: str = "gaussian"
    name = "dpd_vv"
    provides = ("dpd_drift_kinetic", "dpd_step_thermostat")

    @classmethod
    def example(cls):
        from frame import ForceField

        from .terms import MDPD_SPEC

        s, t = MDPD_SPEC.example()
        return s, ForceField([t]), cls(dt=0.005, kT=1.0, gamma=4.5, seed=3)

    def validate(self, system) -> None:
        super().validate(system)
        for k in ("kT", "gamma"):
            v = getattr(self, k)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValidationError(f"dpd_vv: {k} must be finite and >= 0, got {v!r}")
        if not (0.0 <= self.lam <= 1.0):
            raise ValidationError(f"dpd_vv: lam must be in [0, 1], got {self.lam}")
        if self.noise not in ("gaussian", "uniform"):
            raise ValidationError(f"dpd_vv: noise must be 'gaussian' or 'uniform', got {self.noise!r}")
        if int(self.seed) != self.seed or self.seed < 0:
            raise ValidationError(f"dpd_vv: seed must be a non-negative integer, got {self.seed!r}")

    @property
    def sigma(self) -> float:
        """Noise amplitude σ = sqrt(2 γ k_BT) (the thesis' q)."""
        return math.sqrt(2.0 * self.gamma * self.kT)
