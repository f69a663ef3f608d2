"""Backend and Engine interfaces shared by every backend.

A :class:`Backend` compiles (system, force field, integrator) into an
:class:`Engine`, which owns the working copy of the state and advances it.
The run loop asks the engine for a :class:`State` holding exactly what the
due observables require (``positions``, ``velocities``, ``forces``,
``energy``, ``virial``, ``images``), fetched once per sampled step.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import SimulationError
from ..registry import get_registry

REQUIREMENTS = ("positions", "velocities", "forces", "energy", "virial", "images")

#: requirement -> what the force evaluation of that step must compute
FORCE_PASS = {"energy": "energy", "virial": "virial", "per_particle_energy": "energy", "per_particle_virial": "virial"}


def force_pass_needs(requires) -> frozenset:
    """The force-pass flags ('energy', 'virial', 'per_particle') that a set of
    requirements implies. 'per_particle': the pass must leave per-particle
    energies/virials (each pair split half and half), not only totals.
    Requirements not listed in FORCE_PASS that a term or integrator provides
    (see Engine.fetch) are assumed to need all three."""
    out = set()
    for r in requires:
        if r in FORCE_PASS:
            out.add(FORCE_PASS[r])
            if r.startswith("per_particle"):
                out.add("per_particle")
        elif r not in REQUIREMENTS:
            out |= {"energy", "virial", "per_particle"}
    return frozenset(out)


@dataclass
class State:
    """A snapshot of what was requested at one step. Arrays are read-only views."""

    step: int
    time: float
    box: Any
    masses: np.ndarray
    types: np.ndarray
    positions: np.ndarray | None = None
    velocities: np.ndarray | None = None
    forces: np.ndarray | None = None
    images: np.ndarray | None = None
    potential_energy: float | None = None
    term_energies: dict | None = None
    virial: np.ndarray | None = None  # (3, 3): sum over pairs of r_ij (x) F_ij [energy]
    extra: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return len(self.masses)

    @property
    def kinetic_energy(self) -> float:
        return 0.5 * float(np.sum(self.masses[:, None] * self.velocities**2))

    def kinetic_tensor(self) -> np.ndarray:
        return np.einsum("i,ia,ib->ab", self.masses, self.velocities, self.velocities)


def advance_time(t: float, dt: float, n: int) -> float:
    """``t`` advanced by ``n`` steps of ``dt``, added one step at a time.

    The sum is then independent of how a run is cut into chunks (``t + 3 dt``
    is not ``(t + dt) + 2 dt`` in floating point) and of where a checkpoint
    split it, so a resumed run has the same times to the bit (the numba
    engine adds dt per step as well)."""
    for _ in range(int(n)):
        t += dt
    return t


#: order of the six components of a symmetric tensor in per-particle arrays
SYM6 = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


def sym6_to_3x3(w6: np.ndarray) -> np.ndarray:
    """(6,) xx, xy, xz, yy, yz, zz -> symmetric (3, 3)."""
    w = np.empty((3, 3))
    for k, (a, b) in enumerate(SYM6):
        w[a, b] = w[b, a] = w6[k]
    return w


def readonly(a):
    if a is None:
        return None
    v = a.view()
    v.flags.writeable = False
    return v


def resolve_registry(registry):
    """``registry``, or the process-wide one when None (the one place a backend falls back)."""
    if registry is not None:
        return registry
    return get_registry()


class Backend:
    """Base class of backends. Subclasses set ``name`` and implement :meth:`compile`."""

    name = "backend"
    options: dict = {}
    #: splits one simulation over the ranks of an MPI launch (``mpiexec -n N``); a backend
    #: that does not is refused under a launch of several ranks (:func:`frame.mpi.check_launch`)
    distributes = False

    def compile(self, system, forcefield, integrator, registry=None) -> Engine:
        """Build an Engine; implementations are looked up in ``registry``
        (``Simulation`` passes its own; None: the process-wide one)."""
        raise NotImplementedError

    def describe(self) -> dict:
        return {"name": self.name, **self.options}


class Engine:
    """Executes one compiled simulation. Subclasses implement the hooks.

    What every engine offers a scene or helper (backend-neutral): ``step``,
    ``time``, ``advance``, ``fetch``, ``evaluate``, ``get_checkpoint`` /
    ``set_checkpoint``, ``to_system``, ``set_positions``, ``set_timestep``,
    ``provide`` and ``last_good``. Backend-specific extras (the OpenMM engine's
    ``minimize`` and ``energy_at``) are looked up with ``hasattr`` and refused
    clearly where absent."""

    backend_name = "engine"
    check_every = 50  # steps between blow-up checks inside advance()

    def __init__(self):
        self.step = 0
        self.time = 0.0
        self._last_good = None
        #: keep a full checkpoint of the last state that passed the finite check
        #: (for last_good.h5); when False only its step is kept (a checkpoint
        #: copy every ``check_every`` steps is not free for large systems)
        self.keep_last_good = True

    # -- to implement --------------------------------------------------------
    def _advance(self, n: int, need: frozenset) -> None:
        raise NotImplementedError

    def fetch(self, requires) -> State:
        raise NotImplementedError

    def evaluate(self, requires=("energy", "forces", "virial")) -> State:
        """Energies/forces/virial at the current positions (no step)."""
        raise NotImplementedError

    def get_checkpoint(self) -> dict:
        raise NotImplementedError

    def set_checkpoint(self, data: dict) -> None:
        raise NotImplementedError

    def to_system(self):
        raise NotImplementedError

    # -- the compiled implementations (frame.api) ------------------------------
    def implementations(self) -> list:
        """The compiled term implementations, then the integrator's (subclasses
        keep them in ``terms`` and ``integ_impl``)."""
        integ = getattr(self, "integ_impl", None)
        return list(getattr(self, "terms", [])) + ([integ] if integ is not None else [])

    def attach_all(self) -> None:
        """Phase 2 of the build: ``impl.attach(self)`` on every implementation that has it."""
        for impl in self.implementations():
            attach = getattr(impl, "attach", None)
            if attach is not None:
                attach(self)

    def providers(self, capability: str) -> list:
        """The compiled implementations (terms, then the integrator) declaring ``capability``."""
        return [impl for impl in self.implementations() if capability in getattr(impl, "capabilities", ())]

    def provide(self, name: str):
        """A declared quantity ``name`` from the compiled terms / integrator (summed
        over providers when several give arrays, e.g. per-particle virials)."""
        vals = [
            v
            for v in (getattr(t, "provide", lambda n, e: None)(name, self) for t in self.implementations())
            if v is not None
        ]
        if not vals:
            from ..errors import ValidationError

            raise ValidationError(f"nothing in this simulation provides {name!r} on backend {self.backend_name!r}")
        return vals[0] if len(vals) == 1 else sum(vals[1:], vals[0])

    def set_positions(self, positions) -> None:
        """Replace the positions (same particles)."""
        raise NotImplementedError

    def set_timestep(self, dt: float) -> None:
        """Change the time step between steps (integrators that allow it)."""
        raise NotImplementedError

    def _raw(self) -> tuple[np.ndarray, np.ndarray]:
        """(positions, velocities) for finite checks."""
        raise NotImplementedError

    # -- shared --------------------------------------------------------------
    def advance(self, n: int, need=frozenset()) -> None:
        """Advance ``n`` steps; the last force evaluation computes ``need``
        (``energy``, ``virial``). Checks for blow-ups every ``check_every`` steps."""
        need = frozenset(need)
        done = 0
        if self._last_good is None:
            self._remember()
        while done < n:
            k = min(self.check_every, n - done)
            self._advance(k, need if done + k == n else frozenset())
            done += k
            self.check()

    def check(self) -> None:
        """Raise :class:`SimulationError` (naming step and quantity) if the state is not finite."""
        pos, vel = self._raw()
        for name, arr in (("positions", pos), ("velocities", vel)):
            if not np.isfinite(arr).all():
                bad = np.flatnonzero(~np.isfinite(arr).all(axis=1))
                good = self._last_good["step"] if self._last_good else None
                raise SimulationError(
                    f"simulation blew up by step {self.step}: {name} of {len(bad)} particles are NaN/Inf "
                    f"(first particle {int(bad[0])}); last good frame is step {good}. Likely cause: time step "
                    f"too large for the forces, or overlapping particles. Reduce dt or relax the start.",
                    step=self.step,
                    quantity=name,
                )
        self._remember()

    def _remember(self) -> None:
        self._last_good = self.get_checkpoint() if self.keep_last_good else {"step": self.step}

    @property
    def last_good(self) -> dict | None:
        """Checkpoint of the last state that passed the finite check (only its
        ``step`` when ``keep_last_good`` is False)."""
        return self._last_good
