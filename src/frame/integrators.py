"""Integrators: what advances a System. Backends implement them.

- :class:`VelocityVerlet` — NVE, (2.5, 2.6).
- :class:`Langevin` — velocity Verlet with an Ornstein–Uhlenbeck step in the
  middle (BAOAB) on one group; particles outside the group follow plain
  velocity Verlet exactly. Friction ``gamma`` [1/time], target ``kT`` [energy].

Any integrator takes ``fixed``: the name of a group that never moves (zero
velocity, forces ignored).

Example
-------
>>> import frame
>>> integ = frame.Langevin(dt=0.005, kT=0.72, gamma=1.0, group="all", seed=1)
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .errors import ValidationError


@dataclass
class Integrator:
    dt: float
    fixed: str | None = None
    name = "integrator"
    #: quantities its implementations give through ``provide`` (frame.api)
    provides = ()

    @classmethod
    def example(cls):
        """(System, ForceField, Integrator): a small run the conformance suite puts
        through every backend implementing this integrator (restart equality,
        thread-count independence, agreement with the reference backend); None
        when the integrator declares none."""
        return None

    def validate(self, system) -> None:
        if not (isinstance(self.dt, (int, float)) and math.isfinite(self.dt) and self.dt > 0):
            raise ValidationError(f"{self.name}: time step dt must be finite and > 0, got {self.dt!r}")
        if self.fixed is not None:
            system.group(self.fixed)

    def to_dict(self) -> dict:
        return {"name": self.name, **asdict(self)}


def _lj_example():
    from .forcefield import ForceField
    from .terms import LJ_SPEC

    s, t = LJ_SPEC.example()
    return s, ForceField([t])


@dataclass
class VelocityVerlet(Integrator):
    name = "velocity_verlet"

    @classmethod
    def example(cls):
        s, ff = _lj_example()
        return s, ff, cls(dt=0.002)


@dataclass
class Langevin(Integrator):
    kT: float = 1.0
    gamma: float = 1.0
    group: str = "all"
    seed: int = 0
    name = "langevin"

    @classmethod
    def example(cls):
        s, ff = _lj_example()
        s.groups["half"] = np.arange(0, s.n, 2)
        s.groups["held"] = np.array([1, 7])
        return s, ff, cls(dt=0.002, kT=1.2, gamma=2.0, group="half", seed=5, fixed="held")

    def validate(self, system) -> None:
        super().validate(system)
        if not (self.kT >= 0 and math.isfinite(self.kT)):
            raise ValidationError(f"langevin: kT must be >= 0, got {self.kT}")
        if not (self.gamma >= 0 and math.isfinite(self.gamma)):
            raise ValidationError(f"langevin: gamma must be >= 0, got {self.gamma}")
        system.group(self.group)
