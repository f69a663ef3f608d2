"""DEM integrators (backend-neutral specs; the numba implementations are in numba_impl.py).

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
- :class:`Fire` (``dem_fire``): FIRE energy minimisation with the displacement
  cap (step 3 of the packing generator, the minimum of the energy of (3.2)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from frame import Integrator, ValidationError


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

    @classmethod
    def example(cls):
        from frame import ForceField

        from .terms import REPULSION_SPEC

        s, t = REPULSION_SPEC.example()[:2]
        return s, ForceField([t]), cls(dt=1e-3, kT=0.5, seed=4)

    def validate(self, system):
        super().validate(system)
        if not (self.gamma > 0 and math.isfinite(self.gamma)):
            raise ValidationError(f"dem_overdamped: gamma must be > 0, got {self.gamma}")
        if not (self.kT >= 0 and math.isfinite(self.kT)):
            raise ValidationError(f"dem_overdamped: kT must be >= 0, got {self.kT}")
        if not (0 < self.cap <= 1):
            raise ValidationError(f"dem_overdamped: cap must be in (0, 1], got {self.cap}")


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

    @classmethod
    def example(cls):
        from frame import ForceField

        from .terms import CONTACT_SPEC

        s, t = CONTACT_SPEC.example()[:2]
        return s, ForceField([t]), cls(dt=1e-3, gamma=1.0, kT=0.2, seed=6)

    def validate(self, system):
        super().validate(system)
        if not (self.gamma >= 0 and math.isfinite(self.gamma)):
            raise ValidationError(f"dem_damped: gamma must be >= 0, got {self.gamma}")
        if not (0 < self.cap <= 1):
            raise ValidationError(f"dem_damped: cap must be in (0, 1], got {self.cap}")


@dataclass
class Fire(Integrator):
    """FIRE energy minimisation (``dem_fire``; Bitzek et al., PRL 97, 170201, 2006)
    with the displacement cap of :class:`Damped`. Per step, with P = F . v (global):

        P > 0:  v <- (1 - alpha) v + alpha |v| F/|F|;  after n_min such steps in a row
                dt <- min(f_inc dt, dt_max), alpha <- f_alpha alpha
        P <= 0: v <- 0, dt <- f_dec dt, alpha <- alpha_start
        then    v <- v + dt F/m,  dx = dt v,  |dx_i| <= cap g_i (v_i scaled with dx_i)

    (semi-implicit Euler MD step; norms over all 3N components of the movable
    particles; g_i the distance to the nearest singularity of (3.1)/(3.2); dt never
    below ``dt_min``, as in FIRE 2.0, Guenole et al., Comput. Mater. Sci. 173,
    109584, 2020; 0: no floor).
    Used for step 3 of the packing generator: the minimum of the energy of (3.2).

    dt: initial step [time]; dt_max [time] (Bitzek: about 10 MD steps); n_min,
    f_inc, f_dec, alpha_start, f_alpha: the standard parameters of Bitzek et al.;
    cap as in :class:`Overdamped`; mass_scaling s >= 0: a diagonal preconditioner,
    m_i = max(m_i, s k_i dt^2) with k_i the stiffness estimate of the gap terms (0:
    Bitzek's plain FIRE, the default). The current dt, alpha and the counters are the
    implementation's state (checkpointed).
    """

    dt_max: float = 1e-2
    n_min: int = 5
    f_inc: float = 1.1
    f_dec: float = 0.5
    alpha_start: float = 0.1
    f_alpha: float = 0.99
    cap: float = 0.25
    mass_scaling: float = 0.0
    dt_min: float = 0.0
    name = "dem_fire"

    @classmethod
    def example(cls):
        from frame import ForceField

        from .terms import CONTACT_SPEC

        s, t = CONTACT_SPEC.example()[:2]
        return s, ForceField([t]), cls(dt=1e-3, dt_max=1e-2)

    def validate(self, system):
        super().validate(system)
        if not (math.isfinite(self.dt_max) and self.dt_max >= self.dt):
            raise ValidationError(f"dem_fire: need finite dt_max >= dt, got dt_max = {self.dt_max}, dt = {self.dt}")
        if not (0 < self.cap <= 1):
            raise ValidationError(f"dem_fire: cap must be in (0, 1], got {self.cap}")
        if not (0 <= self.dt_min <= self.dt):
            raise ValidationError(f"dem_fire: need 0 <= dt_min <= dt, got dt_min = {self.dt_min}, dt = {self.dt}")
        if not (self.mass_scaling >= 0 and math.isfinite(self.mass_scaling)):
            raise ValidationError(f"dem_fire: mass_scaling must be >= 0, got {self.mass_scaling}")
        if int(self.n_min) != self.n_min or self.n_min < 0:
            raise ValidationError(f"dem_fire: n_min must be an integer >= 0, got {self.n_min}")
        if not (self.f_inc >= 1 and 0 < self.f_dec < 1 and 0 < self.f_alpha <= 1 and 0 <= self.alpha_start < 1):
            raise ValidationError(
                "dem_fire: need f_inc >= 1, 0 < f_dec < 1, 0 < f_alpha <= 1, 0 <= alpha_start < 1, got "
                f"{self.f_inc}, {self.f_dec}, {self.f_alpha}, {self.alpha_start}"
            )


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

    @classmethod
    def example(cls):
        from frame import ForceField, Term

        from .terms import DIE_SPEC

        s, die = DIE_SPEC.example()[:2]
        return (
            s,
            ForceField([Term("dem_coube", params={"damping": 0.5}), die]),
            cls(dt=0.01, pressure=0.5, punch_speed=0.05),
        )

    def validate(self, system):
        super().validate(system)
        if not (self.pressure >= 0 and math.isfinite(self.pressure)):
            raise ValidationError(f"dem_pressing: pressure must be >= 0, got {self.pressure}")
        if not (self.punch_speed > 0 and math.isfinite(self.punch_speed)):
            raise ValidationError(f"dem_pressing: punch_speed must be > 0, got {self.punch_speed}")


@dataclass
class Growth(Integrator):
    """Step 2 of the packing generator (thesis 3.1) as one integrator (``dem_grow``):
    each step sets the radii to R' + ``ds`` and takes one step of the damped
    (``dem_damped``) or overdamped (``dem_overdamped``, kT = 0) dynamics under (3.1);
    a step that brings a pair closer than allowed (gap below ``-overlap_tolerance``)
    is undone: back to the state saved every ``save_every`` growth steps, the radius
    stepped back by ``backoff`` times the growth since then, ``ds`` and ``dt`` halved.
    Once R' = ``radius``, ``relax_steps`` steps at the final radius. The radius, the
    saved state and the counters are the implementation's state (checkpointed).

    radius, start_radius [R]; ds [R per step]; gamma, cap as in :class:`Damped`
    (:class:`Overdamped` for ``dynamics="overdamped"``); min_ds: a smaller increment
    is a jam (error); max_steps: most growth steps (error beyond).
    """

    dynamics: str = "damped"
    gamma: float = 1.0
    cap: float = 0.25
    radius: float = 1.0
    start_radius: float = 0.5
    ds: float = 1e-4
    overlap_tolerance: float = 0.0
    save_every: int = 20
    backoff: float = 0.5
    min_ds: float = 1e-8
    max_steps: int = 2_000_000
    relax_steps: int = 20
    name = "dem_grow"

    @classmethod
    def example(cls):
        from frame import ForceField, Term

        from .terms import REPULSION_SPEC

        s = REPULSION_SPEC.example()[0]
        r0 = float(s.arrays["radius"].max())
        # gaps of 0.02-0.07 closed by 5 % growth: back-offs within the suite's 30 steps
        term = Term("dem_repulsion", params={"max_radius": 1.05 * r0})
        return s, ForceField([term]), cls(dt=1e-3, start_radius=r0, radius=1.05 * r0, ds=2.5e-3 * r0, save_every=5)

    def validate(self, system):
        super().validate(system)
        if self.dynamics not in ("damped", "overdamped"):
            raise ValidationError(f"dem_grow: dynamics must be damped or overdamped, got {self.dynamics!r}")
        if not (0 < self.start_radius <= self.radius and math.isfinite(self.radius)):
            raise ValidationError(f"dem_grow: need 0 < start_radius <= radius, got {self.start_radius}, {self.radius}")
        if not (self.ds > 0 and self.min_ds > 0 and 0 <= self.backoff <= 1):
            raise ValidationError(
                f"dem_grow: need ds > 0, min_ds > 0, backoff in [0, 1], got {self.ds}, {self.min_ds}, {self.backoff}"
            )
        if int(self.save_every) < 1 or int(self.relax_steps) < 0 or int(self.max_steps) < 1:
            raise ValidationError("dem_grow: need save_every >= 1, relax_steps >= 0, max_steps >= 1")
        inner = self.inner()
        inner.validate(system)

    def inner(self) -> Integrator:
        """The dynamics of one growth step at this time step (kT = 0)."""
        if self.dynamics == "overdamped":
            return Overdamped(dt=self.dt, gamma=self.gamma, kT=0.0, cap=self.cap, fixed=self.fixed)
        return Damped(dt=self.dt, gamma=self.gamma, cap=self.cap, fixed=self.fixed)


@dataclass
class InertiaFree(Integrator):
    """One Euler step r += v dt (3.22) of the inertia-free force balance (3.21) per
    engine step (``inertia_free``): bond update, assembly and sparse solve of
    :class:`frame_dem.inertia_free.InertiaFreeDynamics`, dt = min(dt_max, max_disp / max |v|),
    cut to reach ``t_end`` exactly. (3.21) is solved at the end of each step, at the
    positions it reached: the engine's velocities are those at its positions (the v the
    next step moves by), quantity ``inertia_free_step`` gives that solve; the clock
    advances by each step's dt (``dt`` here is only the spec's nominal step). The bond
    table, the warm start, the clock and the last solve are the implementation's state
    (checkpointed). Periodic axes of the system's box are those of the solver's box.

    law : :class:`frame_dem.sintering.SinteringLaw` (None: its defaults);
    method, rtol, max_iter, max_disp [R], dt_max [time], amg_reuse, warm as in
    :class:`InertiaFreeDynamics`; t_end [time] or None (steps past it have dt = 0: stop them
    with ``Simulation.run_until``).
    """

    law: object = None
    method: str = "cg"
    rtol: float = 1e-8
    max_iter: int = 20000
    max_disp: float = 2e-3
    dt_max: float = math.inf
    t_end: float | None = None
    amg_reuse: int = 10
    warm: bool = True
    name = "inertia_free"
    provides = ("inertia_free_step",)

    @classmethod
    def example(cls):
        import numpy as np

        from frame import Box, ForceField, System

        from .sintering import SinteringLaw

        g = np.stack(np.meshgrid(*[np.arange(3) * 2.0] * 3, indexing="ij"), -1).reshape(-1, 3)  # 27 touching spheres
        g = g + np.random.default_rng(5).normal(0, 0.01, g.shape) + 5.0
        s = System(g, Box([20.0] * 3, [False] * 3), units="dem")
        return s, ForceField([]), cls(dt=1e-3, law=SinteringLaw(eta=0.1), max_disp=1e-3)

    def validate(self, system):
        super().validate(system)
        from .inertia_free import METHODS

        if self.method not in METHODS:
            raise ValidationError(f"inertia_free: method must be one of {list(METHODS)}, got {self.method!r}")
        if not (self.max_disp > 0 and math.isfinite(self.max_disp)):
            raise ValidationError(f"inertia_free: max_disp must be > 0, got {self.max_disp}")
        if not self.dt_max > 0:
            raise ValidationError(f"inertia_free: dt_max must be > 0, got {self.dt_max}")
        if self.t_end is not None and not self.t_end > 0:
            raise ValidationError(f"inertia_free: t_end must be > 0, got {self.t_end}")
