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

from .errors import ValidationError


@dataclass
class Integrator:
    dt: float
    fixed: str | None = None
    name = "integrator"
    #: quantities its implementations give through ``provide`` (frame.api)
    provides = ()

    def validate(self, system) -> None:
        if not (isinstance(self.dt, (int, float)) and math.isfinite(self.dt) and self.dt > 0):
            raise ValidationError(f"{self.name}: time step dt must be finite and > 0, got {self.dt!r}")
        if self.fixed is not None:
            system.group(self.fixed)

    def to_dict(self) -> dict:
        return {"name": self.name, **asdict(self)}


@dataclass
class VelocityVerlet(Integrator):
    name = "velocity_verlet"


@dataclass
class Langevin(Integrator):
    kT: float = 1.0
    gamma: float = 1.0
    group: str = "all"
    seed: int = 0
    name = "langevin"

    def validate(self, system) -> None:
        super().validate(system)
        if not (self.kT >= 0 and math.isfinite(self.kT)):
            raise ValidationError(f"langevin: kT must be >= 0, got {self.kT}")
        if not (self.gamma >= 0 and math.isfinite(self.gamma)):
            raise ValidationError(f"langevin: gamma must be >= 0, got {self.gamma}")
        system.group(self.group)
