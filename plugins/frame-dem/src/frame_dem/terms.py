"""DEM term kinds and their numba implementations.

Every particle carries a radius ``System.arrays["radius"]`` [length]. Terms
read it through ``engine.arrays["radius"]`` (the same array object for
the whole run, so a generator may grow the radii in place).

- ``dem_repulsion``  packing repulsion (3.1) ``phi = eps / (4 x^4)``, x = r - R_i - R_j + Delta
- ``dem_contact``    contact-forming potential (3.2), minimum at r = Theta R, Theta = 2.0007, Delta = 0.001
- ``dem_coube``      Coube plastic contact law with history (3.3, 3.4) and normal damping (3.5)
- ``dem_die``        cylindrical die wall and two punches as external potentials (3.6)

Pair history (``dem_coube``): the largest overlap delta_min = 2R - r_min of every
pair ever in contact, in the core's pair-history service (frame.api.PairHistory,
``combine="max"``): keyed by the pair, never by list slot, folded back from the
list slots by the engine before every rebuild and saved in checkpoints.

Capabilities (frame.api): ``singularity_gap`` (``dem_repulsion``, ``dem_contact``:
per-particle ``min_gap`` to the nearest singularity and local ``stiffness``, read by
the capped DEM integrators); ``punch`` (``dem_die``: ``z_punch``, ``area``,
``reaction``, moved by ``dem_pressing``).
"""
from __future__ import annotations

import numpy as np

from frame import Param, SimulationError, TermSpec, ValidationError
from frame.api import gather_rows, scatter_add_rows, sym6_to_3x3

from . import kernels as K

DELTA = 0.001     # shift of the singularities of (3.1) and (3.2) [R]
THETA = 2.0007    # position of the minimum of (3.2) [R]
CONTACT = 2.001   # a contact is closed when r < CONTACT * R (packing)
COUBE_I = 28.654
COUBE_J = 3010.2


def _radius(system, where):
    r = system.arrays.get("radius")
    if r is None:
        raise ValidationError(f"{where} needs per-particle radii: System(arrays={{'radius': (N,) array}})")
    r = np.asarray(r, dtype=np.float64)
    if r.shape != (system.n,) or not np.all(np.isfinite(r)) or np.any(r <= 0):
        raise ValidationError(f"{where}: radius must be (N,) finite and > 0")
    return r


def _max_radius(rt):
    return rt.params["max_radius"] if rt.params.get("max_radius") else float(np.max(rt.arrays["radius"]))


def _validate_radius(rt, system):
    _radius(system, f"term {rt.label!r} ({rt.kind})")


REPULSION_SPEC = TermSpec(
    kind="dem_repulsion",
    doc="Packing repulsion (3.1): phi(r) = eps/(4 x^4) - phi(x_c), x = r - R_i - R_j + delta, for x < gap_cut.",
    params=[Param("epsilon", 1.0, "energy", "strength", low=0, low_inclusive=False),
            Param("delta", DELTA, "length", "shift of the singularity below contact", low=0),
            Param("gap_cut", 0.5, "length", "cut-off in the gap x", low=0, low_inclusive=False),
            Param("max_radius", None, "length", "largest radius the run will reach (sizes the list)",
                  low=0, low_inclusive=False)],
    cutoff=lambda rt: 2.0 * _max_radius(rt) + rt.params["gap_cut"],
    validate=_validate_radius,
    provides=("per_particle_energy", "per_particle_virial"),
    example=lambda: _example("dem_repulsion"),
)

CONTACT_SPEC = TermSpec(
    kind="dem_contact",
    doc="Contact-forming potential (3.2), units of Rb=(R_i+R_j)/2: phi = eps[a/(4x^4) - 1/x], "
        "x = r/Rb - 2 + delta, a = (theta - 2 + delta)^3, cut at r_cut Rb.",
    params=[Param("epsilon", 1.0, "energy", "strength", low=0, low_inclusive=False),
            Param("theta", THETA, "Rb", "position of the minimum", low=2.0, low_inclusive=False),
            Param("delta", DELTA, "Rb", "shift of the singularity below contact", low=0, low_inclusive=False),
            Param("r_cut", 2.5, "Rb", "cut-off", low=2.0, low_inclusive=False)],
    cutoff=lambda rt: rt.params["r_cut"] * float(np.max(rt.arrays["radius"])),
    validate=_validate_radius,
    provides=("per_particle_energy", "per_particle_virial"),
    example=lambda: _example("dem_contact"),
)

COUBE_SPEC = TermSpec(
    kind="dem_coube",
    doc="Coube contact law with history (3.3, 3.4), I = 28.654, J = 3010.2, plus normal damping C (3.5).",
    params=[Param("sigma_n", 1.0, "force/length^2", "yield stress sigma_N", low=0, low_inclusive=False),
            Param("damping", 1.0, "force*time/length", "normal damping constant C", low=0),
            Param("coube_i", COUBE_I, "", "I of the unloading stiffness X = I + J delta_min/(2R)", low=0),
            Param("coube_j", COUBE_J, "", "J of the unloading stiffness", low=0),
            Param("max_overlap", 0.5, "R", "stop with an error when an overlap exceeds this (dt/speed too large)",
                  low=0, low_inclusive=False)],
    cutoff=lambda rt: 2.0 * float(np.max(rt.arrays["radius"])),
    validate=_validate_radius,
    provides=("coordination", "per_particle_virial"),
    conservative=False,
    example=lambda: _example("dem_coube"),
)

DIE_SPEC = TermSpec(
    kind="dem_die",
    doc="Cylindrical die wall and two punches (3.6): F_ext = 2 k_L sigma_N R (R - n) + damping, no friction.",
    params=[Param("radius", unit="length", doc="die radius", low=0, low_inclusive=False),
            Param("center_x", 0.0, "length"), Param("center_y", 0.0, "length"),
            Param("z_bottom", 0.0, "length", "bottom punch face"),
            Param("z_punch", unit="length", doc="top punch face at the start"),
            Param("sigma_n", 1.0, "force/length^2", "yield stress sigma_N", low=0, low_inclusive=False),
            Param("damping", 0.0, "force*time/length", "normal damping at the walls", low=0)],
    pairwise=False,
    validate=_validate_radius,
    provides=("punch",),
    conservative=False,
    example=lambda: _example("dem_die"),
)


def _example(kind):
    """A small configuration for the conformance suite: 64 spheres of radius
    0.5 ± 2 % on a jittered cubic grid: gaps of 0.02–0.07 (overlaps of about
    0.02–0.05 for the Coube law), inside a die for ``dem_die``."""
    from frame import Box, System, Term
    rng = np.random.default_rng(3)
    g = np.array([[i, j, k] for i in range(4) for j in range(4) for k in range(4)], float)
    radius = 0.5 * (1 + 0.02 * rng.uniform(-1, 1, len(g)))
    spacing = {"dem_coube": 0.98, "dem_die": 1.0}.get(kind, 1.05)
    pos = g * spacing + rng.normal(0, 0.004, g.shape)
    if kind == "dem_die":
        pos = pos - pos.mean(axis=0) + [0, 0, 2.0]
        box = Box([20.0, 20.0, 20.0], periodic=[False, False, False])
        term = Term(kind, params={"radius": 2.4, "z_bottom": 0.3, "z_punch": 3.7, "sigma_n": 1.0, "damping": 0.5})
    else:
        box = Box([4 * spacing] * 3)
        term = Term(kind, params={"damping": 0.5} if kind == "dem_coube" else {})
    vel = rng.normal(0, 0.01, g.shape)
    system = System(pos, box, velocities=vel, arrays={"radius": radius}, units="dem")
    if kind in ("dem_repulsion", "dem_contact"):   # singular potentials: the capped damped dynamics
        from .integrators import Damped
        return system, term, Damped(dt=1e-3, gamma=1.0, cap=0.25)
    return system, term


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

    def __init__(self, rt, engine):
        super().__init__(rt, engine)
        n = engine.n
        self.all_in = bool(self.mask.all())
        self.min_gap = np.zeros(n)
        self.stiffness = np.zeros(n)
        self.bad = np.full(n, -1, dtype=np.int64)
        self._built = None
        self._pos_s = np.zeros((n, 3)); self._f_s = np.zeros((n, 3))
        self._e_s = np.zeros(n); self._w_s = np.zeros((n, 6))
        self._g_s = np.zeros(n); self._k_s = np.zeros(n); self._b_s = np.full(n, -1, dtype=np.int64)
        self._radius_s = np.zeros(n)

    def _check(self, eng):
        if np.any(self.bad >= 0):
            i = int(np.flatnonzero(self.bad >= 0)[0])
            j = int(self.bad[i])
            d = eng.system.box.minimum_image(eng.positions[i] - eng.positions[j])
            r = float(np.sqrt((d ** 2).sum()))
            raise SimulationError(
                f"term {self.label!r}: particles {i} and {j} at r = {r:.6g} are at or inside the singularity of "
                f"{self.equation} (R_i + R_j = {self.radius[i] + self.radius[j]:.6g}, minus delta); "
                f"overlapping start or time step too large", step=eng.step, quantity="pair distance")

    def compute(self, eng, need_energy, need_virial):
        h = eng.neighbors()
        order = h.order
        if self._built is not h:
            self._mask_s = np.ascontiguousarray(self.mask[order])
            self._built = h
        np.take(self.radius, order, out=self._radius_s)   # radii may change between steps (growth)
        gather_rows(eng.positions, order, self._pos_s)
        self._f_s[:] = 0.0
        self._e_s[:] = 0.0
        self._w_s[:] = 0.0
        self._g_s[:] = self.no_gap
        self._k_s[:] = 0.0
        self._b_s[:] = -1
        K.gap_forces_half(self.kind, self._pos_s, self._radius_s, eng.lengths, eng.periodic, h.cell_start,
                          h.class_start, h.unit_start, h.class_cells, h.counts, h.half, self.eps,
                          getattr(self, "theta", 0.0), self.delta, self.gap_cut, self._mask_s, self.all_in,
                          self._f_s, self._e_s, self._w_s, self._g_s, self._k_s, self._b_s, need_energy,
                          need_virial)
        scatter_add_rows(self._f_s, order, eng.forces)
        self.min_gap[order] = self._g_s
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
        self.eps, self.theta, self.delta, self.r_cut = (float(p["epsilon"]), float(p["theta"]), float(p["delta"]),
                                                        float(p["r_cut"]))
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
        self._slots_of = None       # the list the slot arrays belong to
        self._counted = None
        self._lengths = engine.lengths
        self._periodic = engine.periodic
        self._pos_s = np.zeros((n, 3)); self._vel_s = np.zeros((n, 3)); self._f_s = np.zeros((n, 3))
        self._w_s = np.zeros((n, 6)); self._row_max = np.zeros(n); self._radius_s = np.zeros(n)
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
        np.take(self.radius, order, out=self._radius_s)   # radii may change between steps
        gather_rows(eng.positions, order, self._pos_s)
        if self.damping != 0.0:   # the kernel reads velocities only for the damping (3.5)
            gather_rows(eng.velocities, order, self._vel_s)
        self._f_s[:] = 0.0
        w_s = self._w_s if need_virial else self._dummy_w
        if need_virial:
            w_s[:] = 0.0
        K.coube_half_par(self._pos_s, self._vel_s, self._radius_s, eng.lengths, eng.periodic, h.cell_start,
                         h.class_start, h.unit_start, h.class_cells, h.counts, h.half, self.sigma_n, self.big_i,
                         self.big_j, self.damping, self._mask_s, self.all_in, slot_start, views["delta_min"],
                         self._f_s, w_s, self._row_max, need_virial)
        scatter_add_rows(self._f_s, order, eng.forces)
        self._counted = None   # contacts per particle: counted on demand from these positions
        if need_virial:
            self._w[order] = w_s
        self._have = (False, need_virial)
        mo = float(self._row_max.max()) if eng.n else 0.0
        if mo > self.max_overlap_limit:
            i = int(np.argmax(self.max_overlap))
            raise SimulationError(
                f"term {self.label!r}: overlap {mo:.3g} R at particle {i} exceeds max_overlap = "
                f"{self.max_overlap_limit:g} R at step {eng.step}: the time step or the punch speed is too large "
                f"for the Coube law (3.3) (reduce dt or punch_speed)", step=eng.step, quantity="overlap")
        w = sym6_to_3x3(self._w.sum(axis=0)) if need_virial else None
        return 0.0, w

    def _count(self):
        """(ncontact, max_overlap) in original order at the positions of the last evaluation."""
        if self._counted is None:
            h = self._slots_of
            nc = np.zeros(len(h.order), dtype=np.int64)
            mo = np.zeros(len(h.order))
            K.contact_counts(self._pos_s, self._radius_s, self._lengths, self._periodic, h.counts, h.half,
                             self._mask_s, self.all_in, nc, mo)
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
        self.area = np.pi * self.r_die ** 2
        self.wall_force = np.zeros(engine.n)
        self.punch_force = np.zeros(engine.n)
        self.reaction = 0.0

    def compute(self, eng, need_energy, need_virial):
        K.die_wall_forces(eng.positions, eng.velocities, self.radius, self.cx, self.cy, self.r_die, self.z_bottom, self.z_punch,
                          self.sigma_n, self.damping, self.mask, eng.forces, self.wall_force, self.punch_force)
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
