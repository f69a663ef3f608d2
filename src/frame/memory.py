"""Memory known before work: a scene's peak memory estimated from its parameters,
and the guard that refuses a run which does not fit (issue 30).

The model (bytes, an upper bound within a factor of a few)::

    peak = runtime + N (per_particle + per_neighbour * n_nb) + extras

- ``runtime``: what a run adds before its first particle matters (numba
  compiling its kernels on a cold cache, the engine's and libraries' work
  space): :attr:`frame.Scene.memory_runtime`.
- ``N``: :meth:`frame.Scene.estimated_particles`, the largest system the scene
  builds, from its parameters alone.
- ``per_particle``: every per-particle array of the engine and of the scene
  (positions, velocities, forces, masses, images, the cell-sorted copies the
  kernels read, per-particle energies and virials, thermostat buffers, the
  System copies between phases, numpy temporaries of the observables), in
  bytes per particle: :attr:`frame.Scene.memory_per_particle`.
- ``n_nb``: neighbours per particle within the list cut-off (cut-off + skin) at
  the scene's density, ``4/3 pi r_list^3 rho`` (:meth:`frame.Scene.memory_neighbours`);
  ``per_neighbour``: bytes per neighbour entry (the int32 half-list table sized
  for the fullest row, the full list some terms build, the table a rebuild
  allocates while the old one is alive): :attr:`frame.Scene.memory_per_neighbour`.
- ``extras``: anything large the scene keeps (density and stress maps,
  positions kept for a comparison, a dense solver matrix):
  :meth:`frame.Scene.memory_extras`.

The constants are checked against the measured peak RSS of small runs
(``bench/bench_memory.py``; numbers in the README, "Memory"): the estimate is at
least the measured increase and at most a few times it once particles dominate.

The guard (:func:`check`) compares the estimate with the memory available:
``FRAME_MEMORY_AVAILABLE`` (bytes, or with a K/M/G/T suffix: a share of a
machine, or a deliberate override of the estimate), else ``MemAvailable`` of
/proc/meminfo (or ``os.sysconf`` where that is absent), lowered to what a
cgroup v2 memory limit leaves. A run that needs more is refused before its
output folder is created and before anything is allocated, with one line
naming the parameter that drives the estimate.

Input files are checked against their declared sizes before they are read
(:func:`checked_dataset`): an HDF5 dataset reached through a link, a virtual
dataset or one with external storage is refused (it would read other files),
and the bytes its shape and chunks declare go through the same guard.
"""

from __future__ import annotations

import math
import os

from .errors import ValidationError

KIB = 1024
MIB = 1024**2
GIB = 1024**3

#: neighbours per particle assumed by a scene that does not say (a dense liquid at a long cut-off)
DEFAULT_NEIGHBOURS = 100.0


def human(n: float) -> str:
    """``n`` bytes in binary units, two or three significant digits ("180 GiB", "1.5 MiB")."""
    n = float(n)
    for unit, size in (("TiB", 1024**4), ("GiB", GIB), ("MiB", MIB), ("KiB", KIB)):
        if n >= size:
            v = n / size
            return f"{v:.2g} {unit}" if v < 10 else f"{v:.0f} {unit}"
    return f"{n:.0f} B"


def sci(x: float) -> str:
    """``x`` as 4.0e9 (two significant digits, no '+' or leading zeros in the exponent);
    whole numbers below 10^4 as they are."""
    if abs(x) < 1e4 and float(x).is_integer():
        return str(int(x))
    m, e = f"{float(x):.1e}".split("e")
    return f"{m}e{int(e)}"


def parse_bytes(text: str) -> int:
    """Bytes of ``text``: a number with an optional K, M, G or T suffix (binary: 8G = 8 GiB)."""
    s = str(text).strip().upper().removesuffix("IB").removesuffix("B")
    scale = {"K": KIB, "M": MIB, "G": GIB, "T": 1024**4}.get(s[-1:], 1)
    try:
        v = float(s[:-1] if scale > 1 else s)
    except ValueError:
        raise ValidationError(f"FRAME_MEMORY_AVAILABLE must be bytes (e.g. 8G, 512M), got {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise ValidationError(f"FRAME_MEMORY_AVAILABLE must be > 0, got {text!r}")
    return int(v * scale)


def _meminfo_available() -> int | None:
    """MemAvailable of /proc/meminfo [bytes], or None where there is none."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * KIB
    except (OSError, ValueError, IndexError):
        return None
    return None


def _cgroup_headroom() -> int | None:
    """memory.max − memory.current of this process' cgroup v2 [bytes]; None without a limit."""
    try:
        with open("/sys/fs/cgroup/memory.max") as fh:
            limit = fh.read().strip()
        if limit == "max":
            return None
        with open("/sys/fs/cgroup/memory.current") as fh:
            used = int(fh.read().strip())
        return max(int(limit) - used, 0)
    except (OSError, ValueError):
        return None


def available() -> tuple[int, str]:
    """(bytes available to a run, where the number comes from)."""
    env = os.environ.get("FRAME_MEMORY_AVAILABLE", "").strip()
    if env:
        return parse_bytes(env), "FRAME_MEMORY_AVAILABLE"
    avail, source = _meminfo_available(), "MemAvailable"
    if avail is None:
        avail, source = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"), "sysconf"
    room = _cgroup_headroom()
    if room is not None and room < avail:
        return room, "cgroup memory.max"
    return int(avail), source


def term(nbytes: float, why: str, parameters=(), advice: str | None = None) -> dict:
    """One term of an estimate: its bytes, what they are, the parameters that set them and
    what to change to lower it (default: "lower P or Q")."""
    names = list(parameters)
    return {
        "bytes": int(max(nbytes, 0)),
        "why": why,
        "parameters": names,
        "advice": advice or (f"lower {' or '.join(names)}" if names else None),
    }


def map_term(cells: int, maps: int, fields: int = 1, parameters=(), advice: str | None = None) -> dict:
    """Block maps kept in memory: ``maps`` finished maps, the open block and one sample's
    grid, each ``cells`` cells x ``fields`` fields x 8 B."""
    return term(
        (int(maps) + 2) * int(cells) * int(fields) * 8,
        f"{int(maps)} maps x {int(cells)} cells x {int(fields)} fields x 8 B",
        parameters,
        advice,
    )


def neighbours(density: float, r_list: float) -> float:
    """Neighbours within ``r_list`` of a particle at number ``density`` (4/3 pi r^3 rho)."""
    return 4.0 / 3.0 * math.pi * float(r_list) ** 3 * float(density)


def changed(scene, names) -> list:
    """The parameters of ``names`` whose value differs from their declared default (what
    the user raised), or all of them when none does."""
    defaults = {p.name: p.default for p in scene.parameters}
    moved = [k for k in names if k in scene.params and scene.params[k] != defaults.get(k)]
    return moved or [k for k in names if k in scene.params]


def estimate(scene) -> dict:
    """The estimate of ``scene`` (see the module doc): peak bytes, the terms by name, the
    particles and neighbours it assumed, and the term that drives it with its parameters."""
    n = scene.estimated_particles()
    terms = {"runtime": term(scene.memory_runtime, "run start-up: JIT compilation, engine and library work space")}
    nb = None
    if n is not None:
        nb = float(scene.memory_neighbours())
        size = changed(scene, scene.size_parameters)
        terms["particles"] = term(
            n * scene.memory_per_particle,
            f"{n:.3g} particles x {scene.memory_per_particle} B (per-particle arrays of engine and scene)",
            size,
        )
        terms["neighbour_list"] = term(
            n * nb * scene.memory_per_neighbour,
            f"{n:.3g} particles x {nb:.0f} neighbours x {scene.memory_per_neighbour} B",
            size,
        )
    terms.update(scene.memory_extras())
    peak = sum(t["bytes"] for t in terms.values())
    driver = max(terms, key=lambda k: _weight(terms, k))
    doc = {
        "peak_bytes": int(peak),
        "peak": human(peak),
        "particles": None if n is None else int(n),
        "neighbours_per_particle": nb,
        "driver": driver,
        "parameters": list(terms[driver]["parameters"]),
        "terms": terms,
    }
    if n is None:
        doc["note"] = "the scene does not say how many particles it builds: only its other terms are counted"
    return doc


def _weight(terms: dict, name: str) -> int:
    """How much a term drives the estimate: its bytes; the particles with their neighbour
    list (both set by the particle count); never the start-up."""
    if name in ("runtime", "neighbour_list"):
        return -1
    if name == "particles":
        return terms["particles"]["bytes"] + terms["neighbour_list"]["bytes"]
    return terms[name]["bytes"]


def refusal(scene, est: dict, avail: int, source: str) -> str:
    """The one-line refusal: scene, bytes needed and what drives them, bytes available, advice."""
    t = est["terms"][est["driver"]]
    given = ", ".join(f"{k}={scene.params[k]}" for k in t["parameters"])
    if est["driver"] == "particles":
        n = sci(est["particles"])
        drives = f"{given} → {n} particles" if given else f"{n} particles"
    else:
        drives = f"{given} → {t['why']}" if given else t["why"]
    src = "" if source == "MemAvailable" else f" ({source})"
    advice = f": {t['advice']}" if t["advice"] else ""
    return f"{scene.name}: about {human(est['peak_bytes'])} needed ({drives}), {human(avail)} available{src}{advice}"


def check(scene) -> dict:
    """The estimate of ``scene`` with the memory available (``available_bytes``,
    ``available_source``); a :class:`frame.ValidationError` (one line, see :func:`refusal`)
    when the estimate exceeds it."""
    est = scene.estimated_memory()
    avail, source = available()
    est = {**est, "available_bytes": int(avail), "available": human(avail), "available_source": source}
    if est["peak_bytes"] > avail:
        raise ValidationError(refusal(scene, est, avail, source))
    return est


def check_bytes(what: str, nbytes: float, advice: str) -> None:
    """Refuse (ValidationError) ``nbytes`` of ``what`` when they exceed the memory available."""
    avail, source = available()
    if nbytes > avail:
        src = "" if source == "MemAvailable" else f" ({source})"
        raise ValidationError(f"{what}: about {human(nbytes)} needed, {human(avail)} available{src}: {advice}")


def checked_dataset(f, path: str, where: str):
    """The dataset ``path`` of the open h5py file ``f``, refused (ValidationError naming
    ``where``) when any component of its path is a soft or external link, when it is a
    virtual dataset or keeps its data in external files: each of these reads other data
    than the file's own (other local files, as positions). Returns the h5py Dataset;
    nothing is read."""
    import h5py

    parts = [q for q in path.strip("/").split("/") if q]
    for k in range(1, len(parts) + 1):
        sub = "/".join(parts[:k])
        link = f.get(sub, getlink=True)
        if link is None:
            raise KeyError(f"no {sub!r} in the file")
        if isinstance(link, (h5py.ExternalLink, h5py.SoftLink)):
            kind = "an external link" if isinstance(link, h5py.ExternalLink) else "a soft link"
            raise ValidationError(
                f"{where}: {sub} is {kind}; frame reads only data held in the file itself (a link may read other files)"
            )
    ds = f[path]
    if not isinstance(ds, h5py.Dataset):
        raise KeyError(f"{path!r} is not a dataset")
    if ds.is_virtual:
        raise ValidationError(f"{where}: {path} is a virtual dataset (it maps other files); store the data itself")
    if ds.id.get_create_plist().get_external_count() > 0:
        raise ValidationError(f"{where}: {path} keeps its data in external files; store the data itself")
    return ds


def declared_bytes(ds, selection_rows: int | None = None) -> int:
    """Bytes that reading ``ds`` (or its first ``selection_rows`` entries along axis 0)
    allocates by its declared shape, and at least one chunk's (a read decompresses whole
    chunks, whatever their declared size)."""
    shape = list(ds.shape or ())
    if selection_rows is not None and shape:
        shape[0] = min(shape[0], selection_rows)
    item = int(ds.dtype.itemsize)
    data = math.prod(shape) * item
    chunk = math.prod(ds.chunks) * item if ds.chunks else 0
    return int(data + chunk)
