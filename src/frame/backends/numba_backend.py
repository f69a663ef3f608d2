"""The numba backend: cell lists + Verlet list with skin, threaded kernels.

Example
-------
>>> import frame
>>> scene = frame.scene("lj.fluid", n_cells=3, n_equil=10, n_steps=10)
>>> sim = scene.build(backend=frame.NumbaBackend(skin=0.3))
"""

from __future__ import annotations

import contextlib

import numba
import numpy as np

from ..errors import UnsupportedError, ValidationError
from . import numba_kernels as K
from .base import REQUIREMENTS, Backend, Engine, State, readonly, resolve_registry, sym6_to_3x3  # noqa: F401
from .neighbors import HalfList, max_displacement, max_displacement_exceeds, sorted_to_original, wrap_positions
from .pair_history import PairHistory


class NumbaBackend(Backend):
    """In-house backend.

    Parameters
    ----------
    skin : Verlet skin [length]; list radius is max cut-off + skin, rebuilt when
        a particle moved more than skin/2.
    threads : numba threads (default: numba's default, all cores).
    """

    name = "numba"

    def __init__(self, skin: float = 0.3, threads: int | None = None):
        import numbers

        if isinstance(skin, (bool, np.bool_)) or not isinstance(skin, numbers.Real) or not (0 <= skin < np.inf):
            raise ValidationError(f"numba backend: skin must be a finite number >= 0, got {skin!r}")
        if threads is not None and (isinstance(threads, (bool, np.bool_)) or not isinstance(threads, numbers.Integral)):
            raise ValidationError(f"numba backend: threads must be an integer, got {threads!r}")
        if threads is not None and not (1 <= int(threads) <= numba.config.NUMBA_NUM_THREADS):
            raise ValidationError(
                f"numba backend: threads must be in 1..{numba.config.NUMBA_NUM_THREADS}, got {threads}"
            )
        self.skin = float(skin)
        self.threads = threads
        self.options = {"skin": self.skin, "threads": threads}

    def compile(self, system, forcefield, integrator, registry=None):
        return NumbaEngine(system, forcefield, integrator, resolve_registry(registry), self)


class NumbaEngine(Engine):
    """The numba engine; it is itself the context (frame.api.ForceContext /
    IntegratorContext) its implementations receive."""

    backend_name = "numba"
    #: the registry key under which this engine looks up implementations
    impl_backend = "numba"

    def __init__(self, system, forcefield, integrator, registry, backend: NumbaBackend):
        super().__init__()
        self.backend = backend
        self.system = system.copy()
        s = self.system
        self.n = s.n
        self.pos = np.ascontiguousarray(s.positions)
        self.vel = np.ascontiguousarray(s.velocities)
        self.images = s.images.copy()
        self.masses = s.masses
        self.invm = 1.0 / s.masses
        self.types = s.types
        self.lengths = s.box.lengths.copy()
        self.periodic = s.box.periodic.copy()
        self.force = np.zeros((self.n, 3))
        self.step, self.time = s.step, s.time
        self.integrator = integrator
        self.movable = np.ones(self.n, dtype=np.bool_)
        if integrator.fixed is not None:
            self.movable[s.group(integrator.fixed)] = False
            self.vel[~self.movable] = 0.0
        self._histories: dict[str, PairHistory] = {}
        self.hlist = None
        # phase 1: create every implementation
        resolved = forcefield.resolve(s, registry)
        self.terms = []
        for rt in resolved:
            factory = registry.term_impl(self.impl_backend, rt.kind)
            self.terms.append(factory(rt, self))
        self.r_cut = max([t.cutoff for t in self.terms] + [0.0])
        self.skin = backend.skin
        self.r_list = self.r_cut + self.skin
        self._check_box()
        self.integ = registry.integrator_impl(self.impl_backend, integrator.name)(integrator, self)
        self.attach_all()  # phase 2: each implementation sees the whole compiled set
        self.ref_pos = None
        self._orig_list = None
        self.n_builds = 0
        wrap_positions(self.pos, self.images, self.lengths, self.periodic)
        self.energy = None
        self.term_energies = None
        self.virial = None
        self.compute_forces(need_energy=True, need_virial=True)

    # -------------------------------------------- public context (frame.api)
    @property
    def positions(self) -> np.ndarray:
        return self.pos

    @property
    def velocities(self) -> np.ndarray:
        return self.vel

    @property
    def forces(self) -> np.ndarray:
        return self.force

    @property
    def inv_masses(self) -> np.ndarray:
        return self.invm

    @property
    def arrays(self) -> dict:
        return self.system.arrays

    @property
    def box(self):
        return self.system.box

    @property
    def dt(self) -> float:
        return float(self.integ.dt)

    def group(self, name: str) -> np.ndarray:
        return self.system.group(name)

    def neighbors(self):
        """The current cell-sorted half list (frame.api.NeighborList)."""
        if self.hlist is None:
            self.ensure_neighbors()
        return self.hlist

    def full_neighbors(self):
        """(start, nbrs): full list in original particle indices."""
        return self._original_list()

    def pair_history(self, name: str, fields=("value",), combine: str = "last") -> PairHistory:
        h = self._histories.get(name)
        if h is None:
            h = self._histories[name] = PairHistory(name, self.n, fields, combine)
        elif h.fields != tuple(fields) or h.combine != combine:
            raise ValidationError(
                f"pair history {name!r} exists with fields {h.fields} / {h.combine!r}; "
                f"asked for {tuple(fields)} / {combine!r}"
            )
        return h

    @property
    def integ_impl(self):
        """The integrator implementation (frame.backends.base.Engine.implementations)."""
        return self.__dict__.get("integ")

    def set_timestep(self, dt: float) -> None:
        """Change the time step between steps (the integrator implementation's ``set_dt``)."""
        if not (np.isfinite(dt) and dt > 0):
            raise ValidationError(f"time step must be finite and > 0, got {dt!r}")
        set_dt = getattr(self.integ, "set_dt", None)
        if set_dt is None:
            raise UnsupportedError(
                f"integrator {self.integrator.name!r} on backend {self.backend_name!r} "
                "cannot change its time step during a run"
            )
        set_dt(float(dt))
        self.integrator.dt = float(dt)

    def thread_count(self) -> int:
        """Explicit ``threads``, or automatically one thread per ~2000 particles
        (thread launches cost more than they save on small systems). Results do
        not depend on the choice (race-free kernels, the same cell order for any thread count)."""
        if self.backend.threads is not None:
            return int(self.backend.threads)
        return max(1, min(numba.config.NUMBA_NUM_THREADS, self.n // 2000))

    @contextlib.contextmanager
    def _threads(self):
        """numba's thread count set to :meth:`thread_count` for this engine's work and put
        back afterwards: the choice of a small engine must not leave later numba work in
        the process (another engine, the inertia-free solver) on one thread."""
        prev = numba.get_num_threads()
        numba.set_num_threads(self.thread_count())
        try:
            yield
        finally:
            numba.set_num_threads(prev)

    def _check_box(self):
        for a in range(3):
            if self.periodic[a] and self.r_cut > 0 and self.r_cut > 0.5 * self.lengths[a]:
                raise ValidationError(
                    f"cut-off {self.r_cut:g} is larger than half the periodic box edge "
                    f"{self.lengths[a]:g} along axis {'xyz'[a]}: enlarge the box or shorten the cut-off"
                )

    # ----------------------------------------------------------- neighbours
    def ensure_neighbors(self) -> bool:
        """Rebuild the Verlet list if needed; returns True when rebuilt."""
        if self.ref_pos is not None:
            if not max_displacement_exceeds(self.pos, self.ref_pos, 0.5 * self.skin):
                return False
            d, i = max_displacement(self.pos, self.ref_pos)
            if not (d <= max(self.r_list, 1e-300)):
                from ..errors import SimulationError

                raise SimulationError(
                    f"simulation blew up at step {self.step + 1}: particle {i} moved {d:.3g} since the last neighbour-list "
                    f"build ({self.r_list:g} allowed). Likely cause: time step too large for the forces, or "
                    f"overlapping particles. Reduce dt or relax the start.",
                    step=self.step + 1,
                    quantity="positions",
                )
        wrap_positions(self.pos, self.images, self.lengths, self.periodic)
        self._build(self.pos)
        return True

    def _build(self, ref):
        self.ref_pos = ref.copy()
        # pair histories fold their live slots back while the old list is intact
        for h in self._histories.values():
            h.release()
        # row capacity from the last build (+ margin): an overflow costs a second scan
        old = self.hlist
        cap = int(1.1 * old.max_count) + 4 if old is not None else 0
        self.hlist = HalfList(
            self.ref_pos, self.lengths, self.periodic, self.r_list, cap_hint=cap, out=None if old is None else old.half
        )
        self.n_builds += 1
        self.hlist.version = self.n_builds
        self.order, self.rank = self.hlist.order, self.hlist.rank
        self._orig_list = None

    # Full lists (each pair from both sides) for terms that loop per particle:
    # in cell-sorted indices (``s_start``, ``s_nbrs``) and in original particle
    # indices (``nbr_start``, ``nbrs``), both derived lazily from the half list.
    @property
    def s_start(self):
        return self.hlist.full()[0]

    @property
    def s_nbrs(self):
        return self.hlist.full()[1]

    @property
    def nbr_start(self):
        return self._original_list()[0]

    @property
    def nbrs(self):
        return self._original_list()[1]

    def _original_list(self):
        if self._orig_list is None:
            start, nbrs = self.hlist.full()
            self._orig_list = sorted_to_original(self.order, self.rank, start, nbrs)
        return self._orig_list

    # ---------------------------------------------------------------- forces
    #: terms that can, skip per-particle energies/virials when False (totals only)
    per_particle = True

    def compute_forces(self, need_energy=False, need_virial=False):
        with self._threads():
            self._compute_forces(need_energy, need_virial)

    def _compute_forces(self, need_energy, need_virial):
        self._totals_only = not self.per_particle and (need_energy or need_virial)
        self.ensure_neighbors()
        self.force[:] = 0.0
        e_tot = 0.0
        w = np.zeros((3, 3))
        energies = {}
        for t in self.terms:
            e, wt = t.compute(self, need_energy, need_virial)
            if need_energy:
                energies[t.label] = e
                e_tot += e
            if need_virial:
                w += wt
        self.energy = e_tot if need_energy else None
        self.term_energies = energies if need_energy else None
        self.virial = w if need_virial else None
        if self.integrator.fixed is not None:
            self.force[~self.movable] = 0.0

    # ------------------------------------------------------------------ run
    def _advance(self, n, need):
        with self._threads():
            self._advance_steps(n, need)

    def _advance_steps(self, n, need):
        try:
            for k in range(n):
                nd = need if k == n - 1 else frozenset()
                # a sampling pass that needs only totals may skip the per-particle split
                self.per_particle = "per_particle" in nd
                # every integrator evaluates the forces once per step, at the new
                # positions: time-dependent terms (moving tethers) must see their time
                t0 = self.time
                self.time = t0 + self.integrator.dt
                try:
                    self.integ.step(self, "energy" in nd, "virial" in nd)
                except BaseException:
                    self.time = t0
                    raise
                self.step += 1
        finally:
            self.per_particle = True

    def _raw(self):
        return self.pos, self.vel

    def fetch(self, requires) -> State:
        requires = set(requires)
        extra_names = requires - set(REQUIREMENTS)
        if (
            ("energy" in requires and self.energy is None)
            or ("virial" in requires and self.virial is None)
            or (extra_names and (self.energy is None or self.virial is None or getattr(self, "_totals_only", False)))
        ):
            self.compute_forces(need_energy=True, need_virial=True)
        extra = {k: self.provide(k) for k in extra_names}
        return State(
            extra=extra,
            step=self.step,
            time=self.time,
            box=self.system.box,
            masses=self.masses,
            types=self.types,
            positions=readonly(self.pos) if "positions" in requires else None,
            velocities=readonly(self.vel) if "velocities" in requires else None,
            forces=readonly(self.force) if "forces" in requires else None,
            images=readonly(self.images) if "images" in requires else None,
            potential_energy=self.energy if "energy" in requires else None,
            term_energies=dict(self.term_energies) if "energy" in requires and self.term_energies is not None else None,
            virial=self.virial.copy() if "virial" in requires else None,
        )

    def evaluate(self, requires=("energy", "forces", "virial")) -> State:
        self.compute_forces(need_energy=True, need_virial=True)
        return self.fetch(set(requires) | {"positions", "velocities"})

    def set_positions(self, positions) -> None:
        """Replace positions (same particles); the list is rebuilt on next use."""
        self.pos[:] = positions
        self.images[:] = 0
        self.ref_pos = None
        self.energy = self.virial = None

    # ------------------------------------------------------------ checkpoint
    def get_checkpoint(self) -> dict:
        d = {
            "step": self.step,
            "time": self.time,
            "positions": self.pos.copy(),
            "velocities": self.vel.copy(),
            "images": self.images.copy(),
            "ref_positions": None if self.ref_pos is None else self.ref_pos.copy(),
            "forces": self.force.copy(),
        }
        for k, t in enumerate(self.terms):
            if hasattr(t, "get_state"):
                for key, val in t.get_state().items():
                    d[f"term{k}/{key}"] = val
        if hasattr(self.integ, "get_state"):
            for key, val in self.integ.get_state().items():
                d[f"integrator/{key}"] = val
        for name, h in self._histories.items():
            for key, val in h.get_state().items():
                d[f"history/{name}/{key}"] = val
        return d

    def set_checkpoint(self, d: dict) -> None:
        self.step, self.time = int(d["step"]), float(d["time"])
        self.pos[:] = d["positions"]
        self.vel[:] = d["velocities"]
        self.images[:] = d["images"]
        for k, t in enumerate(self.terms):
            if hasattr(t, "set_state"):
                pre = f"term{k}/"
                t.set_state({key[len(pre) :]: v for key, v in d.items() if key.startswith(pre)})
        if hasattr(self.integ, "set_state"):
            self.integ.set_state({key[11:]: v for key, v in d.items() if key.startswith("integrator/")})
        for name, h in self._histories.items():
            pre = f"history/{name}/"
            h.set_state({key[len(pre) :]: v for key, v in d.items() if key.startswith(pre)})
        # rebuild the list exactly as it was (same reference positions -> same pair order)
        if d.get("ref_positions") is not None:
            self._build(np.asarray(d["ref_positions"]))
        else:
            self.ref_pos = None
        self.compute_forces(need_energy=True, need_virial=True)
        if d.get("forces") is not None:
            # the forces the run went on with, to the bit (a forces-only kernel may
            # round differently from the one that also gives energy and virial)
            self.force[:] = d["forces"]
        self._last_good = None

    def to_system(self):
        s = self.system.copy()
        s.positions = self.pos.copy()
        s.velocities = self.vel.copy()
        s.images = self.images.copy()
        s.step, s.time = self.step, self.time
        return s


# ---------------------------------------------------------------- terms
class NumbaLJ:
    """numba implementation of ``lj_cut_shift``."""

    def __init__(self, rt, engine):
        eps, sig, rc = rt.pair_tables["epsilon"], rt.pair_tables["sigma"], rt.pair_tables["r_cut"]
        self.label = rt.label
        self.c12 = 4 * eps * sig**12
        self.c6 = 4 * eps * sig**6
        self.rc2 = rc**2
        self.shift = (self.c12 / rc**12 - self.c6 / rc**6) if rt.params["shift"] else np.zeros_like(rc)
        self.cutoff = float(np.max(rc))
        self.mask = rt.mask
        self.maskf = rt.mask.astype(np.float64)
        # one parameter set for all pairs present and every particle in the term: the scalar kernel
        present = np.unique(engine.types)
        sub = [tab[np.ix_(present, present)] for tab in (self.c12, self.c6, self.rc2, self.shift)]
        same = all(np.all(t == t.flat[0]) for t in sub) and bool(rt.mask.all())
        self.uniform = tuple(float(t.flat[0]) for t in sub) if same else None
        self._e = np.zeros(engine.n)
        self._w = np.zeros((engine.n, 6))
        self._have = (False, False)
        self._built = -1
        n = engine.n
        self._pos_s = np.zeros((n, 3))
        self._f_s = np.zeros((n, 3))
        self._e_s = np.zeros(n)
        self._w_s = np.zeros((n, 6))
        self._dummy_e = np.zeros(1)
        self._dummy_w = np.zeros((1, 6))
        self._fbuf = None

    def compute(self, eng, need_energy, need_virial):
        if self._built != eng.n_builds:  # list rebuilt: re-sort the per-particle tables
            self._types_s = eng.types[eng.order].copy()
            self._maskf_s = self.maskf[eng.order].copy()
            self._built = eng.n_builds
        K.gather_rows(eng.pos, eng.order, self._pos_s)
        self._f_s[:] = 0.0
        e_s = self._e_s if need_energy else self._dummy_e
        w_s = self._w_s if need_virial else self._dummy_w
        if need_energy:
            e_s[:] = 0.0
        if need_virial:
            w_s[:] = 0.0
        h = eng.hlist
        serial = numba.get_num_threads() == 1
        sched = (
            self._pos_s,
            eng.lengths,
            eng.periodic,
            h.cell_start,
            h.class_start,
            h.unit_start,
            h.class_cells,
            h.counts,
            h.half,
        )
        if self.uniform is not None and h.chunk_start is not None:
            self._chunked(eng, h, need_energy, need_virial, e_s, w_s)
        elif self.uniform is not None:
            c12, c6, rc2, shift = self.uniform
            if not (need_energy or need_virial):
                kernel = K.lj_uniform_half_forces_serial if serial else K.lj_uniform_half_forces
                kernel(*sched, c12, c6, rc2, self._f_s, e_s, w_s)
            elif not eng.per_particle:
                # totals only: each pair's whole energy and virial on its row particle (no writes to j)
                kernel = K.lj_uniform_half_totals_serial if serial else K.lj_uniform_half_totals
                kernel(*sched, c12, c6, rc2, shift, self._f_s, e_s, w_s, need_energy, need_virial)
            else:
                kernel = K.lj_uniform_half_serial if serial else K.lj_uniform_half
                kernel(*sched, c12, c6, rc2, shift, self._f_s, e_s, w_s, need_energy, need_virial)
        else:
            kernel = K.lj_forces_half_serial if serial else K.lj_forces_half
            kernel(
                self._pos_s,
                self._types_s,
                *sched[1:],
                self.c12,
                self.c6,
                self.rc2,
                self.shift,
                self._maskf_s,
                self._f_s,
                e_s,
                w_s,
                need_energy,
                need_virial,
            )
        K.scatter_add_rows(self._f_s, eng.order, eng.force)
        e = float(np.sum(e_s)) if need_energy else 0.0
        w = sym6_to_3x3(w_s.sum(axis=0)) if need_virial else None
        split = eng.per_particle or self.uniform is None or h.chunk_start is not None
        if need_energy and split:
            self._e[eng.order] = e_s
        if need_virial and split:
            self._w[eng.order] = w_s
        self._have = (need_energy and split, need_virial and split)
        return e, w

    def _chunked(self, eng, h, need_energy, need_virial, e_s, w_s):
        """Small grids: cell chunks into private buffers, summed in chunk order."""
        p = len(h.chunk_start) - 1
        n = eng.n
        if self._fbuf is None or self._fbuf.shape[0] != p:
            self._fbuf = np.zeros((p, n, 3))
        self._fbuf[:] = 0.0
        ebuf = np.zeros((p, n, 1)) if need_energy else np.zeros((p, 1, 1))
        wbuf = np.zeros((p, n, 6)) if need_virial else np.zeros((p, 1, 6))
        c12, c6, rc2, shift = self.uniform
        K.lj_uniform_chunks(
            self._pos_s,
            eng.lengths,
            eng.periodic,
            h.cell_start,
            h.chunk_start,
            h.class_cells,
            h.counts,
            h.half,
            c12,
            c6,
            rc2,
            shift,
            self._fbuf,
            ebuf[:, :, 0],
            wbuf,
            need_energy,
            need_virial,
        )
        K.reduce_chunks(self._fbuf, self._f_s)
        if need_energy:
            K.reduce_chunks(ebuf, e_s.reshape(n, 1))
        if need_virial:
            K.reduce_chunks(wbuf, w_s)

    def provide(self, name, eng):
        """``per_particle_energy`` (N,) and ``per_particle_virial`` (N, 6: xx xy xz yy yz zz),
        each pair split half and half, of the last force evaluation that computed them."""
        if name == "per_particle_energy" and self._have[0]:
            return self._e.copy()
        if name == "per_particle_virial" and self._have[1]:
            return self._w.copy()
        return None


# ----------------------------------------------------------- integrators
class NumbaVelocityVerlet:
    def __init__(self, integrator, engine):
        self.dt = float(integrator.dt)

    def step(self, eng, need_energy, need_virial):
        K.vv_first_half(eng.pos, eng.vel, eng.force, eng.invm, self.dt, eng.movable)
        eng.compute_forces(need_energy, need_virial)
        K.vv_second_half(eng.vel, eng.force, eng.invm, self.dt, eng.movable)


class NumbaLangevin:
    def __init__(self, integrator, engine):
        self.dt = float(integrator.dt)
        self.c1 = float(np.exp(-integrator.gamma * integrator.dt))
        self.c2 = float(np.sqrt(max(0.0, 1.0 - self.c1**2)))
        self.kT = float(integrator.kT)
        self.seed = int(integrator.seed)
        self.thermo = np.zeros(engine.n, dtype=np.bool_)
        self.thermo[engine.system.group(integrator.group)] = True

    def step(self, eng, need_energy, need_virial):
        K.baoab_first_half(
            eng.pos,
            eng.vel,
            eng.force,
            eng.invm,
            self.dt,
            eng.movable,
            self.thermo,
            self.c1,
            self.c2,
            self.kT,
            self.seed,
            eng.step,
        )
        eng.compute_forces(need_energy, need_virial)
        K.vv_second_half(eng.vel, eng.force, eng.invm, self.dt, eng.movable)
