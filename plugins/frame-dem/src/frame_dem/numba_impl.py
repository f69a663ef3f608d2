"""numba implementations of the DEM terms and integrators (frame.api contract).
Orchestration only; the loops are in kernels.py. Specs: terms.py, integrators.py."""

from __future__ import annotations

import math

import numpy as np

from frame import SimulationError, ValidationError
from frame.api import gather_rows, scatter_add_rows, sym6_to_3x3, vv_first_half, vv_second_half

from . import kernels as K
from .terms import DELTA, _max_radius


class _Base:
    def __init__(self, rt, engine):
        self.label = rt.label
        self.mask = rt.mask.copy()
        self.radius = engine.arrays["radius"]
        n = engine.n
        self._e = np.zeros(n)
        self._w = np.zeros((n, 6))
        self._have = (False, False)

    def provide(self, name, eng):
        if name == "per_particle_energy" and self._have[0]:
            return self._e.copy()
        if name == "per_particle_virial" and self._have[1]:
            return self._w.copy()
        return None


class _GapTerm(_Base):
    """Shared by (3.1) and (3.2): the half-list kernel, the singularity check and
    the gap/stiffness arrays read by the ``dem_overdamped`` / ``dem_damped``
    integrators (original order; capability ``singularity_gap``)."""

    capabilities = ("singularity_gap",)

    equation = ""
    kind = K.REPULSION
    no_gap = 1e300
    #: compute ``stiffness`` (an integrator that does not read it switches it off at attach)
    need_stiffness = True

    def __init__(self, rt, engine):
        super().__init__(rt, engine)
        n = engine.n
        self.all_in = bool(self.mask.all())
        self.min_gap = np.zeros(n)
        self.stiffness = np.zeros(n)
        self.bad = np.full(n, -1, dtype=np.int64)
        self._built = None
        self._pos_s = np.zeros((n, 3))
        self._f_s = np.zeros((n, 3))
        self._e_s = np.zeros(n)
        self._w_s = np.zeros((n, 6))
        self._g_s = np.zeros(n)
        self._k_s = np.zeros(n)
        self._b_s = np.full(n, -1, dtype=np.int64)
        self._radius_s = np.zeros(n)

    def _check(self, eng):
        if np.any(self.bad >= 0):
            i = int(np.flatnonzero(self.bad >= 0)[0])
            j = int(self.bad[i])
            d = eng.system.box.minimum_image(eng.positions[i] - eng.positions[j])
            r = float(np.sqrt((d**2).sum()))
            raise SimulationError(
                f"term {self.label!r}: particles {i} and {j} at r = {r:.6g} are at or inside the singularity of "
                f"{self.equation} (R_i + R_j = {self.radius[i] + self.radius[j]:.6g}, minus delta); "
                f"overlapping start or time step too large",
                step=eng.step,
                quantity="pair distance",
            )

    def compute(self, eng, need_energy, need_virial):
        h = eng.neighbors()
        order = h.order
        if self._built is not h:
            self._mask_s = np.ascontiguousarray(self.mask[order])
            self._built = h
        np.take(self.radius, order, out=self._radius_s)  # radii may change between steps (growth)
        gather_rows(eng.positions, order, self._pos_s)
        self._f_s[:] = 0.0
        self._e_s[:] = 0.0
        self._w_s[:] = 0.0
        self._g_s[:] = self.no_gap
        self._k_s[:] = 0.0
        self._b_s[:] = -1
        K.gap_forces_half(
            self.kind,
            self._pos_s,
            self._radius_s,
            eng.lengths,
            eng.periodic,
            h.cell_start,
            h.class_start,
            h.unit_start,
            h.class_cells,
            h.counts,
            h.half,
            self.eps,
            getattr(self, "theta", 0.0),
            self.delta,
            self.gap_cut,
            self._mask_s,
            self.all_in,
            self._f_s,
            self._e_s,
            self._w_s,
            self._g_s,
            self._k_s,
            self._b_s,
            need_energy,
            need_virial,
            self.need_stiffness,
        )
        scatter_add_rows(self._f_s, order, eng.forces)
        self.min_gap[order] = self._g_s
        if self.need_stiffness:
            self.stiffness[order] = self._k_s
        self.bad[order] = np.where(self._b_s >= 0, order[np.maximum(self._b_s, 0)], -1)
        if need_energy:
            self._e[order] = self._e_s
        if need_virial:
            self._w[order] = self._w_s
        self._check(eng)
        self._have = (need_energy, need_virial)
        e = float(self._e_s.sum()) if need_energy else 0.0
        w = sym6_to_3x3(self._w_s.sum(axis=0)) if need_virial else None
        return e, w


class NumbaRepulsion(_GapTerm):
    equation = "(3.1)"
    kind = K.REPULSION

    def __init__(self, rt, engine):
        super().__init__(rt, engine)
        p = rt.params
        self.eps, self.delta, self.gap_cut = float(p["epsilon"]), float(p["delta"]), float(p["gap_cut"])
        self.no_gap = self.gap_cut
        self.cutoff = 2.0 * _max_radius(rt) + self.gap_cut


class NumbaContact(_GapTerm):
    equation = "(3.2)"
    kind = K.CONTACT_POTENTIAL

    def __init__(self, rt, engine):
        super().__init__(rt, engine)
        p = rt.params
        self.eps, self.theta, self.delta, self.r_cut = (
            float(p["epsilon"]),
            float(p["theta"]),
            float(p["delta"]),
            float(p["r_cut"]),
        )
        self.gap_cut = self.r_cut
        self.cutoff = self.r_cut * float(np.max(self.radius))


class NumbaCoube(_Base):
    """numba ``dem_coube``: the engine's cell-sorted half list (each pair once,
    Newton's third law); delta_min per pair slot of the live list from the
    core's pair history (``ctx.pair_history``, combine ``max``)."""

    def __init__(self, rt, engine):
        super().__init__(rt, engine)
        p = rt.params
        self.sigma_n, self.damping = float(p["sigma_n"]), float(p["damping"])
        self.big_i, self.big_j = float(p["coube_i"]), float(p["coube_j"])
        self.max_overlap_limit = float(p["max_overlap"])
        self.cutoff = 2.0 * float(np.max(self.radius))
        self._init = rt.term.state.get("history") if rt.term.state else None
        n = engine.n
        self.all_in = bool(self.mask.all())
        self.history = None
        self._slots_of = None  # the list the slot arrays belong to
        self._counted = None
        self._lengths = engine.lengths
        self._periodic = engine.periodic
        self._pos_s = np.zeros((n, 3))
        self._vel_s = np.zeros((n, 3))
        self._f_s = np.zeros((n, 3))
        self._w_s = np.zeros((n, 6))
        self._row_max = np.zeros(n)
        self._radius_s = np.zeros(n)
        self._dummy_w = np.zeros((1, 6))

    def attach(self, ctx):
        """The pair history of this term (delta_min per pair), seeded from ``Term.state["history"]``
        ({"keys": min(i,j) N + max(i,j), "values": delta_min}) when given."""
        self.history = ctx.pair_history(self.label, fields=("delta_min",), combine="max")
        if self._init is not None and len(self.history) == 0:
            keys = np.asarray(self._init["keys"], np.int64)
            n = ctx.n
            self.history.merge(np.stack([keys // n, keys % n], axis=1), {"delta_min": self._init["values"]})

    def compute(self, eng, need_energy, need_virial):
        h = eng.neighbors()
        order = h.order
        slot_start, views = self.history.slots(h)
        if self._slots_of is not h:
            self._mask_s = np.ascontiguousarray(self.mask[order])
            self._slots_of = h
        np.take(self.radius, order, out=self._radius_s)  # radii may change between steps
        gather_rows(eng.positions, order, self._pos_s)
        if self.damping != 0.0:  # the kernel reads velocities only for the damping (3.5)
            gather_rows(eng.velocities, order, self._vel_s)
        self._f_s[:] = 0.0
        w_s = self._w_s if need_virial else self._dummy_w
        if need_virial:
            w_s[:] = 0.0
        K.coube_half_par(
            self._pos_s,
            self._vel_s,
            self._radius_s,
            eng.lengths,
            eng.periodic,
            h.cell_start,
            h.class_start,
            h.unit_start,
            h.class_cells,
            h.counts,
            h.half,
            self.sigma_n,
            self.big_i,
            self.big_j,
            self.damping,
            self._mask_s,
            self.all_in,
            slot_start,
            views["delta_min"],
            self._f_s,
            w_s,
            self._row_max,
            need_virial,
        )
        scatter_add_rows(self._f_s, order, eng.forces)
        self._counted = None  # contacts per particle: counted on demand from these positions
        if need_virial:
            self._w[order] = w_s
        self._have = (False, need_virial)
        mo = float(self._row_max.max()) if eng.n else 0.0
        if mo > self.max_overlap_limit:
            i = int(np.argmax(self.max_overlap))
            raise SimulationError(
                f"term {self.label!r}: overlap {mo:.3g} R at particle {i} exceeds max_overlap = "
                f"{self.max_overlap_limit:g} R at step {eng.step}: the time step or the punch speed is too large "
                f"for the Coube law (3.3) (reduce dt or punch_speed)",
                step=eng.step,
                quantity="overlap",
            )
        w = sym6_to_3x3(self._w.sum(axis=0)) if need_virial else None
        return 0.0, w

    def _count(self):
        """(ncontact, max_overlap) in original order at the positions of the last evaluation."""
        if self._counted is None:
            h = self._slots_of
            nc = np.zeros(len(h.order), dtype=np.int64)
            mo = np.zeros(len(h.order))
            K.contact_counts(
                self._pos_s,
                self._radius_s,
                self._lengths,
                self._periodic,
                h.counts,
                h.half,
                self._mask_s,
                self.all_in,
                nc,
                mo,
            )
            a, b = np.empty_like(nc), np.empty_like(mo)
            a[h.order] = nc
            b[h.order] = mo
            self._counted = (a, b)
        return self._counted

    @property
    def ncontact(self) -> np.ndarray:
        """Contacts per particle (original order) at the last evaluation."""
        return self._count()[0].copy()

    @property
    def max_overlap(self) -> np.ndarray:
        """Largest overlap per particle [R] (original order) at the last evaluation."""
        return self._count()[1].copy()

    def pair_history(self):
        """The keyed history (frame.api.PairHistory; live slots folded in on access)."""
        return self.history

    def provide(self, name, eng):
        if name == "coordination":
            return self.ncontact.astype(np.float64)
        return super().provide(name, eng)


class NumbaSintering(_Base):
    """numba ``dem_sintering``: the sintering pair law over the engine's cell-sorted half
    list; ``bonded`` (0/1) per pair slot from the core's pair history
    (``ctx.pair_history``, combine ``last``), seeded from ``Term.state["bonds"]``
    ({"keys": min(i,j) N + max(i,j)}) when given, else by the bond criterion
    r < r_bond R at the first evaluation."""

    def __init__(self, rt, engine):
        super().__init__(rt, engine)
        p = rt.params
        self.phi, self.eta, self.c_min = float(p["phi"]), float(p["eta"]), float(p["c_min"])
        self.gamma_s, self.diffusion = float(p["gamma_s"]), float(p["diffusion"])
        R = float(np.max(self.radius))
        self.R = R
        self.r_bond, self.r_break = float(p["r_bond"]) * R, (2.0 + float(p["break_gap"])) * R
        self.min_distance = float(p["min_distance"]) * R
        self.cutoff = max(self.r_bond, self.r_break)
        self._init = rt.term.state.get("bonds") if rt.term.state else None
        n = engine.n
        self.all_in = bool(self.mask.all())
        self.history = None
        self._slots_of = None
        self._pos_s = np.zeros((n, 3))
        self._vel_s = np.zeros((n, 3))
        self._f_s = np.zeros((n, 3))
        self._w_s = np.zeros((n, 6))
        self._dummy_w = np.zeros((1, 6))
        self._nb_s = np.zeros(n, dtype=np.int64)
        self._minr_s = np.zeros(n)
        self.nbond = np.zeros(n, dtype=np.int64)

    def attach(self, ctx):
        self.history = ctx.pair_history(self.label, fields=("bonded",), combine="last")
        if self._init is not None and len(self.history) == 0:
            keys = np.asarray(self._init["keys"], np.int64)
            n = ctx.n
            self.history.merge(np.stack([keys // n, keys % n], axis=1), {"bonded": np.ones(len(keys))})

    def compute(self, eng, need_energy, need_virial):
        h = eng.neighbors()
        order = h.order
        slot_start, views = self.history.slots(h)
        if self._slots_of is not h:
            self._mask_s = np.ascontiguousarray(self.mask[order])
            self._slots_of = h
        gather_rows(eng.positions, order, self._pos_s)
        gather_rows(eng.velocities, order, self._vel_s)
        self._f_s[:] = 0.0
        w_s = self._w_s if need_virial else self._dummy_w
        if need_virial:
            w_s[:] = 0.0
        self._minr_s[:] = 1e300
        K.sinter_half_par(
            self._pos_s,
            self._vel_s,
            self.R,
            eng.lengths,
            eng.periodic,
            h.cell_start,
            h.class_start,
            h.unit_start,
            h.class_cells,
            h.counts,
            h.half,
            self.phi,
            self.eta,
            self.c_min,
            self.gamma_s,
            self.diffusion,
            self.r_bond,
            self.r_break,
            self._mask_s,
            self.all_in,
            slot_start,
            views["bonded"],
            self._f_s,
            w_s,
            self._nb_s,
            self._minr_s,
            need_virial,
        )
        scatter_add_rows(self._f_s, order, eng.forces)
        self.nbond[order] = self._nb_s
        if need_virial:
            self._w[order] = w_s
        self._have = (False, need_virial)
        rmin = float(self._minr_s.min()) if eng.n else 1e300
        if rmin < self.min_distance:
            i = int(order[int(np.argmin(self._minr_s))])
            raise SimulationError(
                f"term {self.label!r}: bonded particle {i} at centre distance {rmin:.4g} from a neighbour (below "
                f"min_distance = {self.min_distance:g}) at step {eng.step}: the time step lets pairs pass through "
                f"each other (reduce dt or raise the mass)",
                step=eng.step,
                quantity="bond distance",
            )
        w = sym6_to_3x3(self._w.sum(axis=0)) if need_virial else None
        return 0.0, w

    def pair_history(self):
        return self.history

    def provide(self, name, eng):
        if name == "coordination":
            return self.nbond.astype(np.float64)
        return super().provide(name, eng)


class NumbaDie:
    """numba ``dem_die``: walls as external potentials; holds the top punch position ``z_punch``
    (moved by the ``dem_pressing`` integrator) and the powder's reaction on it
    (capability ``punch``: ``z_punch`` [length], ``area`` [length²], ``reaction`` [force])."""

    capabilities = ("punch",)

    def __init__(self, rt, engine):
        p = rt.params
        self.label = rt.label
        self.mask = rt.mask.copy()
        self.radius = engine.arrays["radius"]
        self.r_die = float(p["radius"])
        self.cx, self.cy = float(p["center_x"]), float(p["center_y"])
        self.z_bottom = float(p["z_bottom"])
        self.z_punch = float(p["z_punch"])
        self.sigma_n = float(p["sigma_n"])
        self.damping = float(p["damping"])
        self.cutoff = 0.0
        self.area = np.pi * self.r_die**2
        self.wall_force = np.zeros(engine.n)
        self.punch_force = np.zeros(engine.n)
        self.reaction = 0.0

    def compute(self, eng, need_energy, need_virial):
        K.die_wall_forces(
            eng.positions,
            eng.velocities,
            self.radius,
            self.cx,
            self.cy,
            self.r_die,
            self.z_bottom,
            self.z_punch,
            self.sigma_n,
            self.damping,
            self.mask,
            eng.forces,
            self.wall_force,
            self.punch_force,
        )
        self.reaction = float(self.punch_force.sum())
        return 0.0, (np.zeros((3, 3)) if need_virial else None)

    def get_state(self):
        return {"z_punch": np.float64(self.z_punch)}

    def set_state(self, d):
        if "z_punch" in d:
            self.z_punch = float(d["z_punch"])

    def provide(self, name, eng):
        if name == "punch":
            return np.array([self.z_punch, self.reaction, float(self.wall_force.sum())])
        return None


# ----------------------------------------------------------- integrators
class NumbaOverdamped:
    """The cap reads ``min_gap`` and ``stiffness`` of the terms with the
    capability ``singularity_gap`` (none: no cap, no stiffness)."""

    def __init__(self, integrator, engine):
        self.it = integrator
        self.dt = float(integrator.dt)
        self._big = np.full(engine.n, 1e300)
        self._zero = np.zeros(engine.n)
        self.gap_terms = []

    #: reads ``stiffness`` of the gap terms (False: they skip it)
    reads_stiffness = True

    def attach(self, ctx):
        self.gap_terms = ctx.providers("singularity_gap")
        for t in self.gap_terms:
            t.need_stiffness = self.reads_stiffness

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
        K.overdamped_step(
            eng.positions,
            eng.velocities,
            eng.forces,
            k,
            gap,
            eng.movable,
            self.dt,
            float(it.gamma),
            float(it.kT),
            float(it.cap),
            int(it.seed),
            int(eng.step),
        )
        eng.compute_forces(need_energy, need_virial)


class NumbaDamped(NumbaOverdamped):
    #: reads only ``min_gap`` of the gap terms
    reads_stiffness = False

    def step(self, eng, need_energy, need_virial):
        gap, _ = self._gap_and_stiffness(eng)
        it = self.it
        K.damped_step(
            eng.positions,
            eng.velocities,
            eng.forces,
            eng.inv_masses,
            gap,
            eng.movable,
            self.dt,
            float(it.gamma),
            float(it.cap),
            float(it.kT),
            int(it.seed),
            int(eng.step),
        )
        eng.compute_forces(need_energy, need_virial)


class NumbaFire(NumbaOverdamped):
    """``dem_fire`` (FIRE with the displacement cap, :class:`frame_dem.integrators.Fire`):
    the global sums (:func:`kernels.fire_power`) and the decisions on dt and alpha
    here, the per-particle update in :func:`kernels.fire_step`. Capability ``fire``:
    ``max_force`` (max_i |F_i| at the current positions [force]), ``alpha``,
    ``uphill`` (steps with P <= 0), ``checks`` (rows the driver appends, e.g.
    (steps, Z); kept in checkpoints so that a stop criterion over them resumes)."""

    capabilities = ("fire",)

    def __init__(self, integrator, engine):
        super().__init__(integrator, engine)
        self.alpha = float(integrator.alpha_start)
        self.n_pos = 0
        self.uphill = 0
        self.checks = []
        self._eng = engine
        self.reads_stiffness = float(integrator.mass_scaling) > 0.0

    @property
    def max_force(self) -> float:
        """max_i |F_i| over the movable particles at the last force evaluation [force]."""
        eng = self._eng
        return float(np.sqrt(K.fire_power(eng.forces, eng.velocities, eng.movable)[3]))

    def _decide(self, p, f2, v2):
        """FIRE's rules (Bitzek et al. 2006): the mixing coefficients (c_v, c_f) of this
        step; dt and alpha for the next."""
        it = self.it
        if p <= 0.0:
            self.n_pos = 0
            self.uphill += 1
            self.alpha = float(it.alpha_start)
            self.set_dt(max(self.dt * float(it.f_dec), float(it.dt_min)))
            return 0.0, 0.0
        a = self.alpha
        c_f = a * np.sqrt(v2 / f2) if f2 > 0.0 else 0.0
        self.n_pos += 1
        if self.n_pos > int(it.n_min):
            self.set_dt(min(self.dt * float(it.f_inc), float(it.dt_max)))
            self.alpha = a * float(it.f_alpha)
        return 1.0 - a, c_f

    def step(self, eng, need_energy, need_virial):
        gap, k = self._gap_and_stiffness(eng)
        p, f2, v2, _ = K.fire_power(eng.forces, eng.velocities, eng.movable)
        dt = self.dt  # this step's dt: the rules set the next one
        c_v, c_f = self._decide(p, f2, v2)
        it = self.it
        K.fire_step(
            eng.positions,
            eng.velocities,
            eng.forces,
            eng.inv_masses,
            k,
            gap,
            eng.movable,
            dt,
            c_v,
            c_f,
            float(it.cap),
            float(it.mass_scaling),
        )
        eng.compute_forces(need_energy, need_virial)

    def set_dt(self, dt):
        self.dt = float(dt)
        self.it.dt = float(dt)  # the engine's clock follows (as Engine.set_timestep)

    def get_state(self):
        return {
            "dt": np.float64(self.dt),
            "alpha": np.float64(self.alpha),
            "counters": np.array([self.n_pos, self.uphill], np.int64),
            "checks": np.array(self.checks, np.float64) if self.checks else np.zeros((0, 0)),
        }

    def set_state(self, d):
        if "dt" not in d:
            return
        self.set_dt(float(d["dt"]))
        self.alpha = float(d["alpha"])
        self.n_pos, self.uphill = (int(x) for x in np.asarray(d["counters"]))
        self.checks = [tuple(float(x) for x in row) for row in np.asarray(d["checks"])]

    def provide(self, name, eng):
        if name == "fire":
            return np.array([self.max_force, self.alpha, float(self.uphill)])
        return None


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
            raise ValidationError(
                f"dem_pressing needs exactly one term with a punch (a dem_die term; "
                f"die={self.it.die!r}), found {len(dies)}"
            )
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


class NumbaGrowth:
    """``dem_grow`` (step 2 of the packing generator, thesis 3.1): one growth step
    per engine step, the inner ``dem_damped`` / ``dem_overdamped`` step doing the
    dynamics. Capability ``radius_growth``: ``s`` (current radius), ``done``,
    ``steps``, ``backoffs``, ``ds``, ``dt``, ``gap_term`` (the term whose
    ``min_gap`` is checked)."""

    capabilities = ("radius_growth",)

    def __init__(self, integrator, engine):
        self.it = integrator
        self.dt = float(integrator.dt)
        self.ds = float(integrator.ds)
        self.s = float(integrator.start_radius)
        inner = integrator.inner()
        impl = NumbaOverdamped if integrator.dynamics == "overdamped" else NumbaDamped
        self.inner = impl(inner, engine)
        self.rad = engine.arrays["radius"]  # the array the terms read
        self.steps = 0
        self.backoffs = 0
        self.relaxed = 0
        self.saved = None
        self.gap_term = None

    def attach(self, ctx):
        self.inner.attach(ctx)
        terms = ctx.providers("singularity_gap")
        if not terms:
            raise ValidationError("dem_grow needs a term with the capability singularity_gap (dem_repulsion)")
        self.gap_term = terms[0]

    @property
    def done(self) -> bool:
        """Grown to the final radius and relaxed there."""
        return self.s >= self.it.radius and self.relaxed >= int(self.it.relax_steps)

    def _save(self, eng):
        self.saved = (eng.positions.copy(), eng.images.copy(), eng.velocities.copy(), self.s)

    def step(self, eng, need_energy, need_virial):
        it = self.it
        if self.s >= it.radius:  # relaxation at the final radius
            self.inner.step(eng, need_energy, need_virial)
            self.relaxed += 1
            return
        if self.saved is None:
            self._save(eng)
        s_try = min(it.radius, self.s + self.ds)
        self.rad[:] = s_try
        try:
            self.inner.step(eng, need_energy, need_virial)
            self.steps += 1
            ok = float(self.gap_term.min_gap.min()) >= DELTA - it.overlap_tolerance
        except SimulationError:
            ok = False
        if not ok:
            self._back_off(eng, need_energy, need_virial)
            return
        self.s = s_try
        if self.steps % int(it.save_every) == 0:
            self._save(eng)
        if self.steps > it.max_steps:
            raise SimulationError(
                f"packing growth needed more than {it.max_steps} steps (R' = {self.s:.5f})",
                step=eng.step,
                quantity="radius",
            )

    def _back_off(self, eng, need_energy, need_virial):
        """Back to the saved state, the radius stepped back, ds and dt halved (module doc of packing.py)."""
        it = self.it
        p0, im0, v0, s0 = self.saved
        self.s = max(it.start_radius, s0 - it.backoff * max(self.s - s0, self.ds))
        self.rad[:] = self.s
        eng.set_positions(p0)
        eng.images[:] = im0
        eng.velocities[:] = v0
        eng.compute_forces(need_energy, need_virial)
        self.ds *= 0.5
        self.set_dt(0.5 * self.dt)  # half the time step, the same growth per unit time
        self.backoffs += 1
        if self.ds < it.min_ds:
            n = eng.n
            vol = float(np.prod(eng.lengths))
            raise SimulationError(
                f"packing growth jammed at R' = {self.s:.6f} R (relative density "
                f"{n * 4 / 3 * np.pi * self.s**3 / vol:.4f}): the radius increment fell below {it.min_ds:g}",
                step=eng.step,
                quantity="radius",
            )
        self._save(eng)

    def set_dt(self, dt):
        self.dt = float(dt)
        self.inner.set_dt(dt)
        self.it.dt = float(dt)  # the engine's clock follows (as Engine.set_timestep)

    def get_state(self):
        d = {
            "s": np.float64(self.s),
            "ds": np.float64(self.ds),
            "dt": np.float64(self.dt),
            "counters": np.array([self.steps, self.backoffs, self.relaxed], np.int64),
        }
        if self.saved is not None:
            p0, im0, v0, s0 = self.saved
            d.update({"saved_positions": p0, "saved_images": im0, "saved_velocities": v0, "saved_s": np.float64(s0)})
        return d

    def set_state(self, d):
        if "s" not in d:
            return
        self.s, self.ds = float(d["s"]), float(d["ds"])
        self.set_dt(float(d["dt"]))
        self.steps, self.backoffs, self.relaxed = (int(x) for x in np.asarray(d["counters"]))
        self.rad[:] = self.s
        self.saved = None
        if "saved_positions" in d:
            self.saved = (
                np.array(d["saved_positions"], np.float64),
                np.array(d["saved_images"], np.int64),
                np.array(d["saved_velocities"], np.float64),
                float(d["saved_s"]),
            )


class NumbaInertiaFree:
    """``inertia_free``: one Euler step r += v dt (3.22) of
    :class:`frame_dem.inertia_free.InertiaFreeDynamics` per engine step. The force
    balance (3.21) is solved at the end of a step, at the positions it reached (bond
    update, assembly, solve on numba's threads): after every step the engine's
    velocities are those at its positions (the v the next step moves by), and the
    sample after step s holds positions, v and dt of the same state, as the old loop's
    row s did before its step s. The first solve is at the first step or the first
    :meth:`provide`. State: the bond table and its counters, the warm start, the clock
    and that solve (``v``, dt, solver counters; checkpointed). Capability
    ``inertia_free``: ``bonds``, ``dyn``, ``law``, ``box``, ``t_end`` (settable between
    runs), ``solver_seconds``, ``memory_bytes``;
    quantity ``inertia_free_step`` (:meth:`provide`)."""

    capabilities = ("inertia_free",)
    #: the AMG hierarchy (method ``amg``) is rebuilt after a restart from what built it
    exact_restart = True

    def __init__(self, integrator, engine):
        from frame import Box

        from .inertia_free import InertiaFreeDynamics
        from .sintering import Bonds, SinteringLaw

        it = integrator
        self.it = it
        self.dt = float(it.dt)
        self.law = it.law if it.law is not None else SinteringLaw()
        periodic = np.asarray(engine.periodic, bool)
        self.box = Box(np.asarray(engine.lengths, float), periodic) if periodic.any() else None
        self.dyn = InertiaFreeDynamics(
            self.law,
            method=it.method,
            rtol=it.rtol,
            max_iter=it.max_iter,
            max_disp=it.max_disp,
            dt_max=it.dt_max,
            box=self.box,
            amg_reuse=it.amg_reuse,
            warm=it.warm,
        )
        self.bonds = Bonds(engine.n)
        self.bonds.update(engine.positions, self.law, self.box)
        if len(self.bonds.keys) == 0:
            raise ValidationError(
                f"sintering: no bonded pairs (no centre distance below r_bond = {self.law.r_bond} R): nothing sinters"
            )
        self.v = None  # warm start of the next solve
        self.solved = None  # (v, dt, info) of the solve at the engine's positions
        self.time = float(engine.time)
        #: the time steps are cut to reach (the integrator's; a caller may move it between runs)
        self.t_end = it.t_end
        self.solver_seconds = 0.0
        self.memory_bytes = 0

    def set_dt(self, dt):
        self.dt = float(dt)

    def _solve(self, eng, step: int):
        """(3.21) at the engine's positions: bond update, assembly, solve; dt of (3.22) =
        min(dt_max, max_disp / max |v|) (inf: nothing moves and no dt_max)."""
        n_before = len(self.bonds.keys)
        v, _, _, _, info = self.dyn.velocities(eng.positions, self.bonds, self.v)
        vmax = float(np.sqrt((v**2).sum(1)).max()) if len(v) else 0.0
        dt = self.dyn.dt_max if vmax == 0 else min(self.dyn.dt_max, self.dyn.max_disp / vmax)
        self.solver_seconds += info.seconds_setup + info.seconds_solve + info.seconds_assembly
        self.memory_bytes = max(self.memory_bytes, info.memory_bytes)
        self.v = v if n_before == len(self.bonds.keys) else None  # warm start while the bonds stay
        self.solved = (v, dt, info)
        eng.velocities[:] = v

    def step(self, eng, need_energy, need_virial):
        from .inertia_free import check_passage

        step = int(eng.step)
        if self.solved is None:
            self._solve(eng, step)
        v, dt, _ = self.solved
        if not math.isfinite(dt):
            raise SimulationError(
                f"inertia-free dynamics, step {step}: no motion and no dt_max to advance by", step=step
            )
        pos = eng.positions
        new = pos + v * dt
        check_passage(pos, new, self.bonds.pairs(), self.box, step)
        t_end = self.t_end
        if t_end is not None and self.time + dt > t_end:
            dt = t_end - self.time
            new = pos + v * dt
        if not np.all(np.isfinite(new)):
            raise SimulationError(f"sintering step {step}: non-finite positions", step=step)
        pos[:] = new
        self.time += dt
        eng.time = self.time  # the clock advances by this step's dt
        self._solve(eng, step + 1)
        eng.compute_forces(need_energy, need_virial)

    def provide(self, name, eng):
        """``inertia_free_step``: the solve at the current positions (made here before the
        first step) as a dict: ``v`` (n, 3), ``dt`` (the next step's, cut at ``t_end``),
        ``iterations``, ``residual``, ``solve_seconds`` (assembly + setup + solve [s]),
        ``n_components``, ``pairs`` (bonded, (m, 2)), ``bonds_formed``, ``bonds_broken``."""
        if name != "inertia_free_step":
            return None
        if self.solved is None:
            self._solve(eng, int(eng.step))
        v, dt, info = self.solved
        t_end = self.t_end
        if t_end is not None and self.time + dt > t_end:
            dt = t_end - self.time
        return {
            "v": v,
            "dt": float(dt),
            "iterations": int(info.iterations),
            "residual": float(info.residual),
            "solve_seconds": info.seconds_setup + info.seconds_solve + info.seconds_assembly,
            "n_components": int(info.n_components),
            "pairs": self.bonds.pairs(),
            "bonds_formed": int(self.bonds.formed),
            "bonds_broken": int(self.bonds.broken),
        }

    def get_state(self):
        d = {
            "bonds": self.bonds.keys.copy(),
            "bond_counts": np.array([self.bonds.formed, self.bonds.broken], np.int64),
            "time": np.float64(self.time),
            "solver_seconds": np.float64(self.solver_seconds),
            "memory_bytes": np.int64(self.memory_bytes),
        }
        if len(self.bonds.barred):  # the force rule's broken pairs still in contact
            d["bonds_barred"] = self.bonds.barred.copy()
        if self.v is not None:
            d["v"] = self.v.copy()
        if self.solved is not None:
            v, dt, info = self.solved
            d["solved_v"] = v.copy()
            d["solved_dt"] = np.float64(dt)
            d["solved_counts"] = np.array([info.iterations, info.n_components, info.memory_bytes], np.int64)
            d["solved_floats"] = np.array(
                [info.residual, info.seconds_assembly, info.seconds_setup, info.seconds_solve], np.float64
            )
        d.update(self.dyn.amg_state())
        return d

    def set_state(self, d):
        from .inertia_free import SolverState

        if "bonds" not in d:
            return
        self.bonds.keys = np.asarray(d["bonds"], np.int64).copy()
        self.bonds.formed, self.bonds.broken = (int(x) for x in np.asarray(d["bond_counts"]))
        self.bonds.barred = np.asarray(d.get("bonds_barred", np.zeros(0, np.int64)), np.int64).copy()
        self.time = float(d["time"])
        self.solver_seconds = float(d["solver_seconds"])
        self.memory_bytes = int(d["memory_bytes"])
        self.v = np.array(d["v"], np.float64) if "v" in d else None
        self.dyn.restore_amg(d)
        self.solved = None
        if "solved_v" in d:
            iters, ncomp, mem = (int(x) for x in np.asarray(d["solved_counts"]))
            res, t_asm, t_setup, t_solve = (float(x) for x in np.asarray(d["solved_floats"]))
            info = SolverState(
                method=self.it.method,
                iterations=iters,
                residual=res,
                seconds_assembly=t_asm,
                seconds_setup=t_setup,
                seconds_solve=t_solve,
                n_components=ncomp,
                memory_bytes=mem,
            )
            self.solved = (np.array(d["solved_v"], np.float64), float(d["solved_dt"]), info)
