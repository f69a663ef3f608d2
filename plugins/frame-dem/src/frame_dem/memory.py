"""The memory model of the DEM scenes (:mod:`frame.memory`) and the checks of a green
body file before it is read.

Lengths in units of the radius R. The packing generator and the DEM runs are numba
engines with pair histories: :class:`DEMMemory` holds their constants (measured with
dem.packing, README "Memory") and the neighbour count at a relative density f (number
density f / (4/3 pi), list cut-off 3 R + skin 0.2 R of contact formation, the longest).
The inertia-free solver adds its own term (:func:`solver_term`): the sparse system of
(3.21) and its work vectors, or the dense matrix and its SVD (``svd``: M, U, V^T and a
product, 4 x (3N)^2 x 8 B), or SuperLU's factors (``splu``).
"""

from __future__ import annotations

import math

from frame.memory import check_bytes, checked_dataset, declared_bytes, human, neighbours, sci, term

#: list cut-off of contact formation (r_cut 3 R + skin 0.2 R) [R]
R_LIST = 3.2
#: bytes per body particle of the sparse solvers: the assembly's triplets and their sorted
#: copies (about 7 blocks of 3 x 3 per particle at Z = 6), M in BSR, b, v and the Krylov
#: vectors (M and the CG vectors alone: about 600 B, plugin README "Memory")
SOLVER_SPARSE_BYTES = 2048
#: SuperLU's factors per particle at 10^4 particles and their growth exponent: 1.1 kB per
#: particle at 300 to 15 kB at 10^4 measured (plugin README), i.e. ~ n^0.75 per particle
SPLU_BYTES_AT_1E4 = 16384
SPLU_GROWTH = 0.75


class DEMMemory:
    """Memory constants of the DEM scenes (a mixin of frame.Scene subclasses)."""

    #: per particle: engine arrays, sorted copies, per-particle gaps, radii, integrator buffers,
    #: the System copies between the generator's steps (dem.packing measured 3.2 kB per particle
    #: with its g(r) pairs; modelled 3072 + 48 x 20 + 3.6 kB of pairs = 7.7 kB; README "Memory")
    memory_per_particle = 3072
    #: per neighbour entry: the half-list table, the pair-history slots (a float per field per
    #: entry) and their keyed store (int64 key + values)
    memory_per_neighbour = 48

    def memory_relative_density(self) -> float:
        """The densest packing the scene builds (its relative_density parameter)."""
        return float(self.params["relative_density"])

    @staticmethod
    def memory_neighbours_at(f: float, r: float = R_LIST) -> float:
        """Neighbours within ``r`` [R] at relative density ``f`` (number density f / (4/3 pi R^3))."""
        return neighbours(float(f) / (4.0 / 3.0 * math.pi), r)

    def memory_neighbours(self) -> float:
        return self.memory_neighbours_at(self.memory_relative_density())


def solver_term(n_body: int, method: str) -> dict:
    """Bytes of the inertia-free solver on ``n_body`` particles with ``method``."""
    n = max(int(n_body), 1)
    sparse = n * SOLVER_SPARSE_BYTES
    if method == "svd":
        dense = 4 * (3 * n) ** 2 * 8  # M dense, U, V^T and the pseudo-inverse product
        return term(
            sparse + dense,
            f"dense SVD of a {3 * n} x {3 * n} matrix (4 copies x 8 B) for {sci(n)} body particles",
            ("n_particles", "method"),
            "lower n_particles or use method=cg",
        )
    if method == "splu":
        fill = n * SPLU_BYTES_AT_1E4 * max(1.0, n / 1e4) ** SPLU_GROWTH
        return term(
            sparse + fill,
            f"SuperLU factors of {sci(n)} body particles (16 kB a particle at 10^4, ~ n^0.75)",
            ("n_particles", "method"),
            "lower n_particles or use method=cg",
        )
    return term(sparse, f"sparse system of {sci(n)} body particles x {SOLVER_SPARSE_BYTES} B", ("n_particles",))


def green_body_datasets(f, path: str):
    """(positions dataset, radius dataset or None) of an open green-body file, each through
    :func:`frame.memory.checked_dataset` (no links, virtual or external data); the
    positions must be declared as (frames, n, 3). Nothing is read."""
    from frame import ValidationError

    where = f"dem.sintering: green_body {path!r}"
    pos = checked_dataset(f, "particles/all/position/value", where)
    rad = checked_dataset(f, "particles/all/radius", where) if "particles/all/radius" in f else None
    shape = tuple(pos.shape or ())
    if len(shape) != 3 or shape[0] < 1 or shape[2] != 3:
        raise ValidationError(f"{where}: particles/all/position/value must be (frames, n, 3), declared {shape}")
    return pos, rad


def check_green_body_size(path: str, pos, rad, per_particle: int) -> int:
    """Refuse, before reading, a green body whose declared sizes do not fit: the bytes its
    first frame and radii allocate (and a chunk each: a read decompresses whole chunks),
    and a sintering run of the particles it declares (``per_particle`` bytes each).
    Returns the declared particle count."""
    n = int(pos.shape[1])
    where = f"dem.sintering: green_body {path!r}"
    read = declared_bytes(pos, selection_rows=1) + (declared_bytes(rad) if rad is not None else 0)
    check_bytes(
        f"{where} declares {sci(n)} particles ({'x'.join(map(str, pos.shape))} positions; reading them takes "
        f"{human(read)})",
        read + n * per_particle,
        "use a smaller green body",
    )
    return n


def declared_particles(path: str) -> int | None:
    """The particle count a green-body file declares (metadata only), or None when it
    cannot tell (the scene's check reports what is wrong with the file)."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            pos, _ = green_body_datasets(f, path)
            return int(pos.shape[1])
    except Exception:  # noqa: BLE001  (an unreadable file is refused by read_green_body)
        return None
