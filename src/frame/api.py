"""The implementation contract: what the core gives a term or integrator
implementation, and what it expects back. Plugins import this module (and
``frame``), never ``frame.backends.*``. docs/plugin-api.md describes it with
examples; the conformance suite (tests/test_conformance.py) checks every
registered implementation against it.

Build (two phases, as OpenMM's force generators and HOOMD's attach)
--------------------------------------------------------------------
A backend's engine

1. resolves the force field and creates every term implementation
   ``factory(resolved_term, ctx)`` and then the integrator implementation
   ``factory(integrator_spec, ctx)``;
2. calls ``impl.attach(ctx)`` on every implementation that has it, terms
   first. Only now is the whole compiled set visible: an implementation finds
   its partners by **capability** (``ctx.providers("punch")``), never by
   attribute sniffing, and asks for core services (``ctx.pair_history``).

Capabilities are names in an implementation's ``capabilities`` tuple; what an
implementation with a capability offers is part of that capability's
documented contract (table in docs/plugin-api.md).

Quantities
----------
``ctx.provide(name)`` / ``State.extra[name]`` carry data beyond positions,
velocities, forces, energy and virial. Each such name is **declared**:
``TermSpec(provides=...)`` and ``Integrator.provides`` say what a kind gives,
``Observable.requires`` what it reads; ``Simulation`` refuses, before any
step, an observable whose requirement nothing in the run declares, and
``frame list`` shows the declarations.

Numba-family contexts
---------------------
The numba and reference backends pass the engine itself as the context
(:class:`ForceContext` / :class:`IntegratorContext`). Arrays are the engine's
own (no copies): implementations add into ``forces`` and integrators update
``positions`` / ``velocities`` in place. ``neighbors()`` is the current
cell-sorted half list (:class:`NeighborList`), valid until the next rebuild;
``version`` changes at every rebuild, so per-list tables can be cached on it.

The OpenMM backend passes an OpenMM builder instead (``system``,
``omm_system``, ``add_force``, ``periodic_method``): a term implementation
there adds OpenMM forces once and has no ``compute``.

Example: a toy pair term with history (the test plugin in
tests/test_plugin_api.py is the full version)

>>> import numpy as np
>>> from frame import api
>>> class CountContacts:
...     capabilities = ()
...     def __init__(self, rt, ctx):
...         self.label, self.cutoff = rt.label, 1.0
...     def attach(self, ctx):
...         self.history = ctx.pair_history(self.label, fields=("touched",), combine="max")
...     def compute(self, ctx, need_energy, need_virial):
...         nl = ctx.neighbors()
...         start, slots = self.history.slots(nl)
...         return 0.0, (np.zeros((3, 3)) if need_virial else None)
"""

from __future__ import annotations

__all__ = [
    "REQUIREMENTS",
    "SYM6",
    "advance_time",
    "State",
    "sym6_to_3x3",
    "build_verlet_list",
    "min_image",
    "add_pair_virial",
    "box_scalars",
    "gather_rows",
    "min_image_delta",
    "scatter_add_rows",
    "vv_first_half",
    "vv_second_half",
    "PairHistory",
    "gaussian",
    "gaussian_np",
    "uniform",
    "NeighborList",
    "ForceContext",
    "IntegratorContext",
    "TermImplementation",
    "IntegratorImplementation",
    "declared_quantities",
    "LammpsPairStyle",
    "lammps_num",
    "lammps_seed",
    "lammps_type_pairs",
    "lammps_input_file",
]

from typing import Any, Protocol, runtime_checkable

import numpy as np

from .backends.base import REQUIREMENTS, SYM6, State, advance_time, sym6_to_3x3  # noqa: F401  (public)
from .backends.neighbors import build_verlet_list, min_image  # noqa: F401
from .backends.numba_kernels import (
    add_pair_virial,
    box_scalars,
    gather_rows,
    min_image_delta,  # noqa: F401
    scatter_add_rows,
    vv_first_half,
    vv_second_half,
)
from .backends.pair_history import PairHistory  # noqa: F401
from .backends.rng import gaussian, gaussian_np, uniform  # noqa: F401
from .registry import get_registry


@runtime_checkable
class NeighborList(Protocol):
    """A cell-sorted half list (numba family): each unordered pair once, in
    sorted indices. ``order[s]`` is the particle at sorted position s and
    ``rank = order⁻¹``; the partners of sorted particle s are
    ``half[s, :counts[s]]``. ``schedule()`` is (cell_start, class_start,
    unit_start, class_cells, counts, half): the race-free colouring a parallel
    Newton's-third-law kernel loops over (see frame.backends.neighbors for the
    loop shape). ``version`` is the build counter; ``full()`` the mirrored list
    (start, nbrs) in sorted indices."""

    order: np.ndarray
    rank: np.ndarray
    counts: np.ndarray
    half: np.ndarray
    version: int
    cell_start: np.ndarray
    class_start: np.ndarray
    unit_start: np.ndarray
    class_cells: np.ndarray
    chunk_start: Any

    def schedule(self) -> tuple: ...

    def full(self) -> tuple[np.ndarray, np.ndarray]: ...


@runtime_checkable
class ForceContext(Protocol):
    """What a term implementation's ``compute(ctx, need_energy, need_virial)`` sees.

    n; step, time (inside an integrator's step: the time of the new positions,
    t + δt, while ``step`` is still the old step number); positions, velocities
    (N, 3) [length], [length/time], wrapped into the box; forces (N, 3) accumulator [force]: add, never
    assign; masses, inv_masses (N,); types (N,) int; movable (N,) bool;
    lengths (3,), periodic (3,) bool; box (frame.Box); arrays: the system's
    per-particle arrays by name (e.g. ``"radius"``, the same array objects
    for the whole run); group(name) -> indices.
    """

    n: int
    step: int
    time: float
    positions: np.ndarray
    velocities: np.ndarray
    forces: np.ndarray
    masses: np.ndarray
    inv_masses: np.ndarray
    types: np.ndarray
    movable: np.ndarray
    lengths: np.ndarray
    periodic: np.ndarray
    arrays: dict

    def group(self, name: str) -> np.ndarray: ...

    def neighbors(self) -> NeighborList: ...

    def full_neighbors(self) -> tuple[np.ndarray, np.ndarray]:
        """(start, nbrs): the full list in original indices (each pair from both sides)."""

    def pair_history(self, name: str, fields=("value",), combine: str = "last") -> PairHistory:
        """The run's :class:`PairHistory` called ``name`` (created on first call;
        call it in ``attach``). The engine folds its live slots back before every
        neighbour-list rebuild and saves it in checkpoints."""

    def providers(self, capability: str) -> list:
        """The compiled implementations (terms, then the integrator) declaring ``capability``."""


@runtime_checkable
class IntegratorContext(ForceContext, Protocol):
    """What an integrator implementation's ``step(ctx, need_energy, need_virial)`` sees:
    a :class:`ForceContext` plus the force evaluation it must call once per step
    (after the positions moved; ``time`` is then already t + δt), and the time step."""

    dt: float

    def compute_forces(self, need_energy: bool = False, need_virial: bool = False) -> None: ...


@runtime_checkable
class TermImplementation(Protocol):
    """A term on one backend. ``factory(resolved_term, ctx) -> impl``.

    Must have ``label`` and ``cutoff`` [length] (0 for external fields) and
    ``compute(ctx, need_energy, need_virial) -> (energy, virial (3, 3) or None)``,
    adding its forces into ``ctx.forces``; the virial is Σ_pairs r_ij ⊗ F_ij
    [energy]. Optional: ``attach(ctx)`` (phase 2), ``capabilities`` (tuple of
    names), ``provide(name, ctx)`` (declared quantities; None when not its
    name), ``get_state() -> dict`` / ``set_state(dict)`` (arrays for checkpoints;
    a restart must continue bit-identically)."""

    label: str
    cutoff: float

    def compute(self, ctx: ForceContext, need_energy: bool, need_virial: bool) -> tuple: ...


@runtime_checkable
class IntegratorImplementation(Protocol):
    """An integrator on one backend. ``factory(integrator_spec, ctx) -> impl``.

    ``step(ctx, need_energy, need_virial)`` advances one step and calls
    ``ctx.compute_forces(need_energy, need_virial)`` exactly once; ``dt``
    [time]. Optional: ``set_dt(dt)`` (a run may change the time step between
    steps: the packing generator halves it), ``attach``, ``capabilities``,
    ``provide``, ``get_state`` / ``set_state`` as for terms."""

    dt: float

    def step(self, ctx: IntegratorContext, need_energy: bool, need_virial: bool) -> None: ...


def declared_quantities(registry=None) -> dict:
    """name -> list of 'term KIND' / 'integrator NAME' that declare providing it."""
    reg = registry or get_registry()
    out: dict[str, list] = {}
    for kind, spec in reg.terms.items():
        for q in getattr(spec, "provides", ()):
            out.setdefault(q, []).append(f"term {kind}")
    for name, cls in reg.integrators.items():
        for q in getattr(cls, "provides", ()):
            out.setdefault(q, []).append(f"integrator {name}")
    return out


# ------------------------------------------------------------- LAMMPS contract
# A ``lammps`` implementation ``Impl(rt, ctx)`` (ctx: the LAMMPS engine being
# built, before LAMMPS exists) describes LAMMPS input instead of computing:
# ``pair_styles(ctx, seed_step) -> [LammpsPairStyle]``, ``fix_commands(ctx, k)``,
# ``bond_style(ctx)`` / ``angle_style(ctx)`` -> (style, coefficients) for the
# topology's bonds / angles, ``setup_commands(ctx)`` (e.g. neighbour exclusions),
# ``energy(ctx)`` where its energy is not a LAMMPS ``compute pair``, ``mask``,
# ``atom_style`` ("atomic", "mdpd", "molecular"). Numbers in the LAMMPS unit
# style: ``ctx.units`` multiplies frame values into it (``length``, ``energy``,
# ``force``, ``time``, ``temperature(kT)``). ``ctx.ltypes_in(mask)`` /
# ``lammps_type_pairs(ctx, mask)`` give the LAMMPS types. See frame_lammps.
from dataclasses import dataclass as _dataclass  # noqa: E402


@_dataclass
class LammpsPairStyle:
    """One LAMMPS pair (sub-)style of a term: ``pair_style style args``, coefficients
    per LAMMPS type pair (1-based I <= J; a missing pair does not interact in this
    style) or one ``pair_coeff * *`` line (``global_coeff``, many-body styles such as
    ``eam/alloy``: ``file Au NULL ...``), and ``pair_modify`` settings."""

    style: str
    args: str
    coeffs: dict
    modify: tuple = ()
    #: the term's energy is this style's ``compute pair`` (False: the term computes it)
    energy: bool = True
    #: coefficients of a pair that does not interact, when this is the only style
    zero: str = ""
    global_coeff: str | None = None


def lammps_num(x) -> str:
    """A number as LAMMPS reads it back to the bit (repr of a Python float)."""
    return repr(float(x))


def lammps_coordinate(ctx, axis: int) -> str:
    """An atom-style expression of the coordinate along ``axis`` in LAMMPS units,
    wrapped into the box on a periodic axis as frame keeps it (LAMMPS' own
    coordinate may stand a little outside the box between neighbour-list builds).

    >>> from types import SimpleNamespace
    >>> lammps_coordinate(SimpleNamespace(periodic=[True, True, False]), 0)
    '(x-lx*floor((x-xlo)/lx))'
    >>> lammps_coordinate(SimpleNamespace(periodic=[True, True, False]), 2)
    'z'
    """
    c = "xyz"[axis]
    return f"({c}-l{c}*floor(({c}-{c}lo)/l{c}))" if ctx.periodic[axis] else c


#: fix IDs of native per-atom forces (lammps_addforce): the backend counts their
#: energy in LAMMPS' own only while it minimises
LAMMPS_ADDFORCE_PREFIX = "naf"


def lammps_addforce(ctx, k: int, group: str, components, energy: str) -> list:
    """Commands of a native per-atom force: one atom-style variable per component
    (an expression in LAMMPS units, or None for no force along that axis), the
    per-atom energy ``energy`` (an expression consistent with the force, for
    LAMMPS' minimiser) and a ``fix addforce`` on ``group``. It runs inside LAMMPS
    on any number of ranks; frame does not read LAMMPS' tally of it, so the term
    reports energy and virial itself (``energy(ctx)``, ``virial_correction(ctx)``)."""
    p = f"{LAMMPS_ADDFORCE_PREFIX}{k}"
    cmds, names = [], []
    for a, expr in enumerate(components):
        if expr is None:
            names.append("0.0")
            continue
        cmds.append(f"variable {p}{'xyz'[a]} atom {expr}")
        names.append(f"v_{p}{'xyz'[a]}")
    cmds.append(f"variable {p}e atom {energy}")
    return cmds + [f"fix {p} {group} addforce {' '.join(names)} energy v_{p}e"]


def lammps_seed(seed: int, step: int) -> int:
    """A LAMMPS random seed (1 .. 9e8) from a frame seed and a step: the stream a
    restart continues with."""
    return (int(seed) * 1000003 + int(step) * 7919 + 12345) % 899_999_999 + 1


def lammps_input_file(text: str, suffix: str) -> str:
    """Write ``text`` once to a file named by its SHA-1 in the temporary folder and
    return the path: the same name on every MPI rank (LAMMPS' rank 0 reads data
    and potential files), written atomically, reused when it exists."""
    import hashlib
    import os
    import tempfile

    path = os.path.join(tempfile.gettempdir(), f"frame-{hashlib.sha1(text.encode()).hexdigest()}{suffix}")
    if not os.path.exists(path):
        tmp = f"{path}.{os.getpid()}"
        with open(tmp, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    return path


def lammps_type_pairs(ctx, mask):
    """(I, J, frame type of I, frame type of J) for LAMMPS types I <= J inside ``mask``."""
    inside = ctx.ltypes_in(mask)
    for x, i in enumerate(inside):
        for j in inside[x:]:
            yield i, j, int(ctx.ltype_ftype[i - 1]), int(ctx.ltype_ftype[j - 1])
