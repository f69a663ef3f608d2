"""DEM integrators (numba backend).

- :class:`Overdamped` (``dem_overdamped``): Brownian / overdamped dynamics,
  semi-implicit in the local stiffness and capped so that no pair crosses the
  singularity of (3.1)/(3.2) in a step. Used by the three packing stages:
  step 1 with random forces (kT > 0), steps 2 and 3 without.
- :class:`Pressing` (``dem_pressing``): velocity Verlet for the powder plus the
  top punch of a ``dem_die`` term, driven by a prescribed pressure against the
  powder's reaction with a viscous speed limit:

      dz_p/dt = -v_max (1 - F_powder / (P A)),    i.e.  zeta dz_p/dt = -P A + F_powder,  zeta = P A / v_max

  so that the punch never moves faster than v_max (about two orders of
  magnitude below the powder's sound speed: quasi-static).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from frame import Integrator, ValidationError
from frame.api import vv_first_half, vv_second_half

from . import kernels as K


@dataclass
class Overdamped(Integrator):
    """dx = [dt F + sqrt(2 kT gamma dt) xi] / (gamma + 2 k dt), |dx| <= cap * gap.

    dt [time], gamma friction [force time/length], kT [energy], cap: largest step
    as a fraction of the particle's distance to its nearest singularity (<= 0.25
    guarantees no crossing), seed of the random forces.
    """

    gamma: float = 1.0
    kT: float = 0.0
    cap: float = 0.25
    seed: int = 0
    name = "dem_overdamped"

    def validate(self, system):
        super().validate(system)
        if not (self.gamma > 0 and math.isfinite(self.gamma)):
            raise ValidationError(f"dem_overdamped: gamma must be > 0, got {self.gamma}")
        if not (self.kT >= 0 and math.isfinite(self.kT)):
            raise ValidationError(f"dem_overdamped: kT must be >= 0, got {self.kT}")
        if not (0 < self.cap <= 1):
            raise ValidationError(f"dem_overdamped: cap must be in (0, 1], got {self.cap}")


class NumbaOverdamped:
    """The cap reads ``min_gap`` and ``stiffness`` of the terms with the
    capability ``singularity_gap`` (none: no cap, no stiffness)."""

    def __init__(self, integrator, engine):
        self.it = integrator
        self.dt = float(integrator.dt)
        self._big = np.full(engine.n, 1e300)
        self._zero = np.zeros(engine.n)
        self.gap_terms = []

    def attach(self, ctx):
        self.gap_terms = ctx.providers("singularity_gap")

    def set_dt(self, dt):
        self.dt = float(dt)

    def _gap_and_stiffness(self, eng):
        gap, k = None, None
        for t in self.gap_terms:
            gap = t.min_gap if gap is None else np.minimum(gap, t.min_gap)
            k = t.stiffness if k is None else k + t.stiffness
        return (self._big if gap is None else gap), (self._zero if k is None else k)

    def step(self, eng, need_energy, need_virial):
        gap, k = self._gap_and_stiffness(eng)
        it = self.it
        K.overdamped_step(eng.positions, eng.velocities, eng.forces, k, gap, eng.movable, self.dt, float(it.gamma), float(it.kT),
                          float(it.cap), int(it.seed), int(eng.step))
        eng.compute_forces(need_energy, need_virial)


@dataclass
class Damped(Integrator):
    """Damped Newtonian dynamics with a displacement cap (``dem_damped``):
    v <- [v (1 - gamma dt/2) + F dt/m + sqrt(2 gamma kT dt/m) xi] / (1 + gamma dt/2), dx = v dt,
    |dx| <= cap * gap (optional random forces at kT, keyed by (seed, step, i)).

    dt [time], gamma [1/time], cap as in :class:`Overdamped`. Used for contact
    formation (step 3): the rigid motion of bonded clusters is a soft mode that
    an overdamped Jacobi step cannot follow.
    """

    gamma: float = 1.0
    cap: float = 0.25
    kT: float = 0.0
    seed: int = 0
    name = "dem_damped"

    def validate(self, system):
        super().validate(system)
        if not (self.gamma >= 0 and math.isfinite(self.gamma)):
            raise ValidationError(f"dem_damped: gamma must be >= 0, got {self.gamma}")
        if not (0 < self.cap <= 1):
            raise ValidationError(f"dem_damped: cap must be in (0, 1], got {self.cap}")


class NumbaDamped(NumbaOverdamped):
    def step(self, eng, need_energy, need_virial):
        gap, _ = self._gap_and_stiffness(eng)
        it = self.it
        K.damped_step(eng.positions, eng.velocities, eng.forces, eng.inv_masses, gap, eng.movable, self.dt, float(it.gamma),
                      float(it.cap), float(it.kT), int(it.seed), int(eng.step))
        eng.compute_forces(need_energy, need_virial)


@dataclass
class Pressing(Integrator):
    """Velocity Verlet plus a pressure-driven punch (see module docstring).

    pressure P [force/length^2] on the punch face (area of the die), punch_speed
    v_max [length/time], die: label of the ``dem_die`` term (default: the only one).
    """

    pressure: float = 1.0
    punch_speed: float = 0.01
    die: str | None = None
    name = "dem_pressing"
    provides = ("punch_velocity",)

    def validate(self, system):
        super().validate(system)
        if not (self.pressure >= 0 and math.isfinite(self.pressure)):
            raise ValidationError(f"dem_pressing: pressure must be >= 0, got {self.pressure}")
        if not (self.punch_speed > 0 and math.isfinite(self.punch_speed)):
            raise ValidationError(f"dem_pressing: punch_speed must be > 0, got {self.punch_speed}")


class NumbaPressing:
    """The force used in the first half-kick is the integrator's own copy from the
    previous step (saved in checkpoints), so extra force evaluations for
    observables (velocity-dependent damping!) never change the trajectory."""

    def __init__(self, integrator, engine):
        self.it = integrator
        self.dt = float(integrator.dt)
        self.die = None
        self.f_prev = None
        self.reaction_prev = None
        self.punch_velocity = 0.0

    def attach(self, ctx):
        """The punch: the one term with the capability ``punch`` (or the one labelled ``die``)."""
        dies = ctx.providers("punch")
        if self.it.die is not None:
            dies = [t for t in dies if t.label == self.it.die]
        if len(dies) != 1:
            raise ValidationError(f"dem_pressing needs exactly one term with a punch (a dem_die term; "
                                  f"die={self.it.die!r}), found {len(dies)}")
        self.die = dies[0]

    def step(self, eng, need_energy, need_virial):
        if self.f_prev is None:
            self.f_prev = eng.forces.copy()
            self.reaction_prev = self.die.reaction
        die, it = self.die, self.it
        pa = it.pressure * die.area
        self.punch_velocity = -it.punch_speed * (1.0 - self.reaction_prev / pa) if pa > 0 else 0.0
        vv_first_half(eng.positions, eng.velocities, self.f_prev, eng.inv_masses, self.dt, eng.movable)
        die.z_punch += self.punch_velocity * self.dt
        eng.compute_forces(need_energy, need_virial)
        vv_second_half(eng.velocities, eng.forces, eng.inv_masses, self.dt, eng.movable)
        self.f_prev[:] = eng.forces
        self.reaction_prev = die.reaction

    def get_state(self):
        if self.f_prev is None:
            return {}
        return {"f_prev": self.f_prev.copy(), "reaction_prev": np.float64(self.reaction_prev)}

    def set_state(self, d):
        if "f_prev" in d:
            self.f_prev = np.array(d["f_prev"], dtype=np.float64)
            self.reaction_prev = float(d["reaction_prev"])

    def provide(self, name, eng):
        if name == "punch_velocity":
            return np.float64(self.punch_velocity)
        return None
