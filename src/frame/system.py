"""The state of a particle system: positions, velocities, masses, types, box,
groups, optional topology and per-particle arrays.

Example
-------
>>> import numpy as np, frame
>>> box = frame.Box([10.0, 10.0, 10.0], periodic=[True, True, False])
>>> s = frame.System(positions=np.random.rand(5, 3) * 5, box=box, units="lj")
>>> s.n
5
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .errors import ValidationError
from .units import get_units


@dataclass
class Box:
    """Orthorhombic box with edge lengths ``lengths`` [length] and a periodic flag
    per axis. Along a free (non-periodic) axis the length is only a nominal
    extent: particles may move anywhere along it.
    """

    lengths: np.ndarray
    periodic: np.ndarray = field(default_factory=lambda: np.array([True, True, True]))

    def __post_init__(self):
        self.lengths = np.asarray(self.lengths, dtype=np.float64).reshape(3)
        self.periodic = np.asarray(self.periodic, dtype=bool).reshape(3)
        if not np.all(np.isfinite(self.lengths)) or np.any(self.lengths <= 0):
            raise ValidationError(f"box lengths must be finite and > 0, got {self.lengths.tolist()}")

    @property
    def volume(self) -> float:
        return float(np.prod(self.lengths))

    def minimum_image(self, d: np.ndarray) -> np.ndarray:
        """Apply the minimum-image convention on periodic axes to displacements ``d`` (..., 3)."""
        d = np.array(d, dtype=np.float64, copy=True)
        L = self.lengths
        for a in range(3):
            if self.periodic[a]:
                d[..., a] -= L[a] * np.round(d[..., a] / L[a])
        return d

    def wrap(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Wrap positions into [0, L) along periodic axes; returns (wrapped, image shifts)."""
        x = np.array(x, dtype=np.float64, copy=True)
        shift = np.zeros(x.shape, dtype=np.int64)
        for a in range(3):
            if self.periodic[a]:
                s = np.floor(x[:, a] / self.lengths[a]).astype(np.int64)
                x[:, a] -= s * self.lengths[a]
                shift[:, a] = s
        return x, shift

    def copy(self) -> Box:
        return Box(self.lengths.copy(), self.periodic.copy())

    def to_dict(self) -> dict:
        return {"lengths": self.lengths.tolist(), "periodic": self.periodic.tolist()}


@dataclass
class Topology:
    """Bonds (M,2), angles (M,3) and molecule index per particle (N,), all optional.
    Bond and angle ``types`` are integer codes per entry."""

    bonds: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    bond_types: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    angles: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), dtype=np.int64))
    angle_types: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    molecules: np.ndarray | None = None

    def __post_init__(self):
        self.bonds = np.asarray(self.bonds, dtype=np.int64).reshape(-1, 2)
        self.angles = np.asarray(self.angles, dtype=np.int64).reshape(-1, 3)
        self.bond_types = np.asarray(self.bond_types, dtype=np.int64).reshape(-1)
        self.angle_types = np.asarray(self.angle_types, dtype=np.int64).reshape(-1)
        if self.bond_types.size == 0 and len(self.bonds):
            self.bond_types = np.zeros(len(self.bonds), dtype=np.int64)
        if self.angle_types.size == 0 and len(self.angles):
            self.angle_types = np.zeros(len(self.angles), dtype=np.int64)
        if self.molecules is not None:
            self.molecules = np.asarray(self.molecules, dtype=np.int64)


class System:
    """Particle state, float64 throughout.

    Parameters
    ----------
    positions : (N, 3) [length]
    velocities : (N, 3) [length/time], default zeros
    masses : (N,) or scalar [mass], default 1
    types : (N,) integer type codes, default 0
    type_names : names of the type codes, default ``["A", "B", ...]``
    box : :class:`Box`
    groups : name -> index array
    topology : :class:`Topology` or None
    arrays : extra per-particle arrays a term needs (``radius``, ...)
    units : ``lj``, ``dpd``, ``dem`` or ``openmm``
    """

    def __init__(
        self,
        positions,
        box: Box,
        velocities=None,
        masses=1.0,
        types=None,
        type_names: Sequence[str] | None = None,
        groups: dict | None = None,
        topology: Topology | None = None,
        arrays: dict | None = None,
        units: str = "lj",
        images=None,
    ):
        self.positions = np.array(positions, dtype=np.float64).reshape(-1, 3)
        n = len(self.positions)
        self.velocities = (
            np.zeros((n, 3)) if velocities is None else np.array(velocities, dtype=np.float64).reshape(n, 3)
        )
        self.masses = np.broadcast_to(np.asarray(masses, dtype=np.float64), (n,)).copy()
        self.types = (
            np.zeros(n, dtype=np.int32) if types is None else np.asarray(types, dtype=np.int32).reshape(n).copy()
        )
        ntypes = int(self.types.max()) + 1 if n else 1
        if type_names is None:
            type_names = [chr(ord("A") + i) if i < 26 else f"T{i}" for i in range(ntypes)]
        self.type_names = list(type_names)
        self.box = box
        self.groups = {k: np.asarray(v, dtype=np.int64).reshape(-1) for k, v in (groups or {}).items()}
        self.topology = topology
        self.arrays = {k: np.asarray(v, dtype=np.float64) for k, v in (arrays or {}).items()}
        self.units = units
        self.images = np.zeros((n, 3), dtype=np.int64) if images is None else np.asarray(images, dtype=np.int64)
        self.step = 0
        self.time = 0.0

    # ------------------------------------------------------------------ basics
    @property
    def n(self) -> int:
        return len(self.positions)

    @property
    def n_types(self) -> int:
        return len(self.type_names)

    @property
    def unit_system(self):
        return get_units(self.units)

    def group(self, name: str) -> np.ndarray:
        """Index array of group ``name``; ``all`` is every particle."""
        if name == "all":
            return np.arange(self.n)
        if name not in self.groups:
            from .errors import suggest

            raise ValidationError(f"unknown group {name!r}{suggest(name, list(self.groups) + ['all'])}")
        return self.groups[name]

    def type_index(self, name: str) -> int:
        if name not in self.type_names:
            from .errors import suggest

            raise ValidationError(f"unknown particle type {name!r}{suggest(name, self.type_names)}")
        return self.type_names.index(name)

    def kinetic_energy(self) -> float:
        return 0.5 * float(np.sum(self.masses[:, None] * self.velocities**2))

    def unwrapped_positions(self) -> np.ndarray:
        return self.positions + self.images * self.box.lengths

    def copy(self) -> System:
        s = System(
            self.positions.copy(),
            self.box.copy(),
            self.velocities.copy(),
            self.masses.copy(),
            self.types.copy(),
            list(self.type_names),
            {k: v.copy() for k, v in self.groups.items()},
            self.topology,
            {k: v.copy() for k, v in self.arrays.items()},
            self.units,
            self.images.copy(),
        )
        s.step, s.time = self.step, self.time
        return s

    # -------------------------------------------------------------- validation
    def validate(self) -> None:
        """Raise :class:`ValidationError` on inconsistent or unphysical state."""
        n = self.n
        if n == 0:
            raise ValidationError("system has no particles")
        get_units(self.units)
        for name, arr in (("positions", self.positions), ("velocities", self.velocities)):
            bad = ~np.isfinite(arr).all(axis=1)
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                raise ValidationError(f"{name} contain NaN or Inf ({int(bad.sum())} particles, first index {i})")
        if self.masses.shape != (n,) or np.any(~np.isfinite(self.masses)) or np.any(self.masses <= 0):
            i = int(np.flatnonzero(~(self.masses > 0))[0]) if np.any(~(self.masses > 0)) else -1
            raise ValidationError(
                f"masses must be finite and > 0 (particle {i} has {self.masses[i] if i >= 0 else '?'})"
            )
        if np.any(self.types < 0) or np.any(self.types >= self.n_types):
            raise ValidationError(f"type codes must lie in 0..{self.n_types - 1} (type_names={self.type_names})")
        for g, idx in self.groups.items():
            if idx.size and (idx.min() < 0 or idx.max() >= n):
                raise ValidationError(f"group {g!r} has indices outside 0..{n - 1}")
        for k, arr in self.arrays.items():
            if arr.shape[0] != n:
                raise ValidationError(f"per-particle array {k!r} has length {arr.shape[0]}, expected {n}")
            if not np.all(np.isfinite(arr)):
                raise ValidationError(f"per-particle array {k!r} contains NaN or Inf")
        if self.topology is not None:
            for name, arr in (("bonds", self.topology.bonds), ("angles", self.topology.angles)):
                if arr.size and (arr.min() < 0 or arr.max() >= n):
                    raise ValidationError(f"topology {name} reference particles outside 0..{n - 1}")

    def __repr__(self) -> str:
        return (
            f"System(n={self.n}, types={self.type_names}, box={self.box.lengths.tolist()}, "
            f"periodic={self.box.periodic.tolist()}, groups={list(self.groups)}, units={self.units!r})"
        )


def fcc_lattice(n_cells: int | Sequence[int], density: float) -> tuple[np.ndarray, np.ndarray]:
    """Positions of an fcc lattice with 4 sites per cubic cell at number ``density``.

    Returns (positions (4*nx*ny*nz, 3), box lengths (3,)).
    """
    nc = np.broadcast_to(np.asarray(n_cells, dtype=int), (3,))
    a = (4.0 / density) ** (1.0 / 3.0)
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]]) + 0.25
    grid = np.stack(np.meshgrid(*[np.arange(k) for k in nc], indexing="ij"), -1).reshape(-1, 1, 3)
    pos = ((grid + basis[None]) * a).reshape(-1, 3)
    return pos, nc * a


def maxwell_boltzmann(masses: np.ndarray, kT: float, seed: int, remove_drift: bool = True) -> np.ndarray:
    """Velocities drawn from the Maxwell–Boltzmann distribution at ``kT`` [energy]."""
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(len(masses), 3)) * np.sqrt(kT / masses)[:, None]
    if remove_drift and len(masses) > 1:
        p = (masses[:, None] * v).sum(0) / masses.sum()
        v -= p
    return v
