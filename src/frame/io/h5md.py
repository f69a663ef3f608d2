"""H5MD output (https://www.nongnu.org/h5md/, version 1.1) through h5py, and checkpoints.

Layout written by :class:`H5MDWriter`::

    /h5md                         version [1, 1]; author/name; creator/{name, version}
    /h5md/modules/units           version [1, 0]; system ("SI" or the reduced system's name);
                                  length, time, mass, energy, temperature (frame's unit names)
    /particles/<group>            units (frame's unit system name), type_names (JSON)
        box                       dimension = 3, boundary ["periodic" | "none"] x 3
            edges                 {step, time, value (frames, 3)}    one entry per frame
        position                  {step, time, value (frames, N, 3)}
        image                     {step, time, value (frames, N, 3)} int32
        velocity                  {step, time, value (frames, N, 3)} (optional)
        species, mass             (N,) fixed
    /observables/<obs>/<field>    {step, time, value (rows, ...)}    scalars: (rows,), arrays: (rows, ...)
    /parameters                   json (attribute): the run's parameters

Units (H5MD units module). ``unit`` attributes use the module's notation: unit
factors separated by spaces with signed integer powers (``nm ps-1``,
``kJ mol-1 nm-3``); :func:`h5md_unit` converts frame's ``a/b^3`` strings.

* SI-based unit system (``openmm``: nm, ps, u, kJ mol-1, K): every
  dimensionful dataset carries ``unit``, also the ``time`` datasets
  (``ps``), and MDAnalysis converts them (``convert_units=True``).
* Reduced unit systems (``lj``, ``dpd``, ``dem``): their symbols (sigma, tau,
  r_c, R, t0, and ``m`` for mass, which a reader would take for metres) are no
  H5MD/SI units. ``/h5md/modules/units`` names the system and its scales, the
  observables carry their units in those symbols (value and time), and the
  particle elements (position, velocity, box/edges and their time) carry no
  ``unit``: readers that only know physical units, e.g. MDAnalysis (which
  raises on unknown unit strings even with ``convert_units=False``), read
  them as plain numbers. Open such files with ``convert_units=False``.

MDAnalysis: ``MDAnalysis.Universe(path, format="H5MD", topology_format="MINIMAL",
n_atoms=N, convert_units=...)`` (the files end in ``.h5``, and MDAnalysis'
``parse_n_atoms`` looks only in a particle group named ``trajectory``).

``box/edges`` is a time-dependent element written at every frame from the
frame's box, so a box that changes during a run is recorded (MDAnalysis reads
``box/edges/value[frame]`` as the frame's dimensions). MDAnalysis maps row
``i`` of every observable to trajectory frame ``i`` (``ts.data``); the
observables' own ``step`` datasets give the true sampling steps.

Every write is followed by a flush, so a killed run leaves a readable file
that loses at most the last interval. ``mode='a'`` continues a file (also one
written by older versions of this writer, with a fixed ``box/edges``
dataset, which is converted).

Checkpoints are separate small HDF5 files written to a temporary name and
renamed atomically, so a checkpoint on disk is never half-written.
"""

from __future__ import annotations

import json
import os
import re

import h5py
import numpy as np

from ..errors import ValidationError

#: unit systems whose symbols are SI(-accepted) units that H5MD readers know
SI_SYSTEMS = ("openmm",)
_SI_SYMBOLS = {"amu": "u"}  # frame name -> H5MD/SI symbol


def _versions() -> dict:
    from .. import versions

    return versions()


_TOKEN = re.compile(r"\s*(?:([A-Za-z_][A-Za-z0-9_]*)|(\d+(?:\.\d+)?(?:[eE][+-]?\d+)?)|(\^|\*\*)|([-+]?\d+)|(.))")


def h5md_unit(unit: str | None) -> str:
    """``unit`` in the H5MD units-module notation: ``'kJ/(mol nm^3)'`` ->
    ``'kJ mol-1 nm-3'``, ``'nm/ps'`` -> ``'nm ps-1'``. Products are written
    with spaces or ``*``, powers with ``^`` (or a trailing signed integer),
    ``/`` divides by the next factor or parenthesised group. A string it
    cannot parse is returned unchanged (stripped)."""
    if not unit:
        return ""
    s = str(unit).strip()
    toks = []
    pos = 0
    while pos < len(s):
        m = _TOKEN.match(s, pos)
        if m is None or m.end() == pos:
            break
        sym, num, pw, sint, ch = m.groups()
        if sym:
            toks.append(("sym", sym))
        elif num:
            toks.append(("num", num))
        elif pw:
            toks.append(("pow", pw))
        elif sint:
            toks.append(("int", sint))
        elif ch in "/()":
            toks.append((ch, ch))
        elif ch != "*":
            return s
        pos = m.end()

    i = 0

    def factor():  # -> list of (symbol, power), numeric factor
        nonlocal i
        if i >= len(toks):
            raise ValueError
        kind, v = toks[i]
        if kind == "(":
            i += 1
            fs, num = product()
            if i >= len(toks) or toks[i][0] != ")":
                raise ValueError
            i += 1
        elif kind == "sym":
            i += 1
            if i < len(toks) and toks[i][0] == "(":  # a function such as sqrt(...)
                raise ValueError
            fs, num = [(v, 1)], 1.0
        elif kind == "num":
            i += 1
            return [], float(v)
        else:
            raise ValueError
        p = 1
        if i < len(toks) and toks[i][0] == "pow":
            i += 1
            if i < len(toks) and toks[i][0] in ("num", "int"):
                p = int(toks[i][1])
                i += 1
            else:
                raise ValueError
        elif i < len(toks) and toks[i][0] == "int":
            p = int(toks[i][1])
            i += 1
        return [(a, e * p) for a, e in fs], num**p

    def product():
        nonlocal i
        fs, num = factor()
        while i < len(toks) and toks[i][0] != ")":
            inv = toks[i][0] == "/"
            if inv:
                i += 1
            f2, n2 = factor()
            fs += [(a, -e) for a, e in f2] if inv else f2
            num = num / n2 if inv else num * n2
        return fs, num

    try:
        fs, num = product()
        if i != len(toks):
            raise ValueError
    except (ValueError, ZeroDivisionError):
        return s
    powers: dict[str, int] = {}
    for a, e in fs:
        powers[a] = powers.get(a, 0) + e
    parts = [f"{num:g}"] if num != 1.0 else []
    parts += [a if e == 1 else f"{a}{e}" for a, e in powers.items() if e != 0]
    return " ".join(parts) if parts else "1"


class H5MDWriter:
    """Append-only H5MD writer. ``mode='w'`` starts a new file; ``mode='a'``
    continues an existing one, first dropping entries after ``truncate_step``.

    Observable samples are kept in memory and written ``observable_batch`` at a time
    (one resize and one slice write per dataset instead of one per sample: the
    per-sample writes cost a scene about a tenth of its run), and at every
    :meth:`flush` and :meth:`close`; a Simulation flushes before each checkpoint and
    at the end of each run call, so the file holds every sample up to the last
    checkpoint, which is where a resume truncates it anyway. Frames are written at once.
    """

    #: observable samples held in memory per element before they are written
    observable_batch = 64

    def __init__(
        self,
        path,
        system,
        group="all",
        mode="w",
        truncate_step=None,
        parameters=None,
        write_velocities=True,
        author="frame",
    ):
        self.path = str(path)
        self.group_name = group
        self.write_velocities = write_velocities
        self.box = system.box
        u = system.unit_system
        self.si = system.units in SI_SYSTEMS
        self.time_unit = self._sym(u.time)
        # units of the particle elements: only physical units (see the module docstring)
        self.particle_units = (
            {
                "length": self._sym(u.length),
                "time": self._sym(u.time),
                "velocity": h5md_unit(f"{u.length}/{u.time}"),
                "mass": self._sym(u.mass),
            }
            if self.si
            else {}
        )
        self._cache = {}  # group name -> [step, time, value datasets, length]: h5py lookups are slow
        from ..runctl import output_rank

        if not output_rank():  # another MPI rank writes nothing (rank 0 writes the file)
            self.f = None
            return
        if mode == "a" and os.path.exists(self.path):
            self._continue(system, truncate_step)
        else:
            os.makedirs(os.path.dirname(os.path.abspath(self.path)), exist_ok=True)
            self.f = h5py.File(self.path, "w")  # superblock v0: no open-for-write flag left by a kill
            self._create(system, parameters, author)
        _flush(self.f, self.path)

    def _continue(self, system, truncate_step):
        """Open the existing file to append (``mode='a'``), dropping entries after
        ``truncate_step``; a damaged file raises :class:`frame.DamagedFileError` naming it."""
        from ..errors import DamagedFileError

        self.f = None
        try:
            self.f = h5py.File(self.path, "a")
            self._upgrade(system)
            if truncate_step is not None:
                self._truncate(int(truncate_step))
        except (OSError, RuntimeError, KeyError, ValueError) as exc:
            if self.f is not None:
                try:
                    self.f.close()
                except Exception:  # noqa: BLE001 - the file is damaged; the error below says so
                    pass
            self.f = None
            raise DamagedFileError(
                f"trajectory {self.path} is damaged (not readable as HDF5: {str(exc).strip() or type(exc).__name__}); "
                f"it cannot be continued: start the run afresh with --overwrite"
            ) from None

    @staticmethod
    def _sym(name):
        return _SI_SYMBOLS.get(name, h5md_unit(name))

    # ---------------------------------------------------------------- layout
    def _units_module(self, system):
        m = self.f.require_group("h5md/modules/units")
        m.attrs["version"] = np.array([1, 0], dtype=np.int32)
        u = system.unit_system
        m.attrs["system"] = "SI" if self.si else u.name
        for k in ("length", "time", "mass", "energy", "temperature"):
            m.attrs[k] = self._sym(getattr(u, k)) if self.si else h5md_unit(getattr(u, k))

    def _create(self, system, parameters, author):
        f = self.f
        h = f.create_group("h5md")
        h.attrs["version"] = np.array([1, 1], dtype=np.int32)
        a = h.create_group("author")
        a.attrs["name"] = author
        c = h.create_group("creator")
        c.attrs["name"] = "frame"
        c.attrs["version"] = _versions().get("frame", "?")
        self._units_module(system)
        pu = self.particle_units
        p = f.create_group(f"particles/{self.group_name}")
        box = p.create_group("box")
        box.attrs["dimension"] = np.int32(3)
        box.attrs["boundary"] = np.array([b"periodic" if x else b"none" for x in system.box.periodic])
        self._element(box, "edges", (3,), np.float64, pu.get("length"), pu.get("time"))
        p.create_dataset("species", data=system.types.astype(np.int32))
        ms = p.create_dataset("mass", data=system.masses)
        if pu.get("mass"):
            ms.attrs["unit"] = pu["mass"]
        p.attrs["type_names"] = json.dumps(system.type_names)
        p.attrs["units"] = system.units
        n = system.n
        self._element(p, "position", (n, 3), np.float64, pu.get("length"), pu.get("time"))
        self._element(p, "image", (n, 3), np.int32, "", pu.get("time"))
        if self.write_velocities:
            self._element(p, "velocity", (n, 3), np.float64, pu.get("velocity"), pu.get("time"))
        f.create_group("observables")
        if parameters is not None:
            f.create_group("parameters").attrs["json"] = json.dumps(parameters, default=str)

    def _upgrade(self, system):
        """Bring a file of an older layout up to date before appending."""
        f = self.f
        if "h5md" in f and "modules/units" not in f["h5md"]:
            self._units_module(system)
        p = f.get(f"particles/{self.group_name}")
        if p is None or "box" not in p:
            return
        edges = p["box"].get("edges")
        if isinstance(edges, h5py.Dataset):  # fixed edges: one entry per existing frame
            L = edges[()]
            del p["box/edges"]
            pu = self.particle_units
            g = self._element(p["box"], "edges", (3,), np.float64, pu.get("length"), pu.get("time"))
            if "position" in p:
                steps, times = p["position/step"][()], p["position/time"][()]
                for s, t in zip(steps, times):
                    self._append(g, s, t, L)

    @staticmethod
    def _element(parent, name, shape, dtype, unit, time_unit=None):
        g = parent.create_group(name)
        g.create_dataset("step", shape=(0,), maxshape=(None,), dtype=np.int64, chunks=(256,))
        t = g.create_dataset("time", shape=(0,), maxshape=(None,), dtype=np.float64, chunks=(256,))
        if time_unit:
            t.attrs["unit"] = time_unit
        chunk = (1,) + tuple(shape) if int(np.prod(shape)) > 64 else (256,) + tuple(shape)
        v = g.create_dataset(
            "value", shape=(0,) + tuple(shape), maxshape=(None,) + tuple(shape), dtype=dtype, chunks=chunk
        )
        if unit:
            v.attrs["unit"] = unit
        return g

    def _handles(self, g):
        c = self._cache.get(g.name)
        if c is None:
            s = g["step"]
            c = self._cache[g.name] = [s, g["time"], g["value"], int(s.shape[0]), []]
        return c

    def _append(self, g, step, time, value):
        """One entry (step, time, value) at the end of the H5MD element ``g``; the dataset
        handles and the length are cached (a lookup by name costs more than the write)."""
        self._push(self._handles(g), step, time, value)

    @staticmethod
    def _push(c, step, time, value):
        k = c[3]
        for d, val in zip(c[:3], (step, time, value)):
            d.resize(k + 1, axis=0)
            d[k] = val
        c[3] = k + 1

    @staticmethod
    def _write_pending(c) -> None:
        """Write an element's held samples in one resize and one slice per dataset."""
        rows = c[4]
        if not rows:
            return
        k, m = c[3], len(rows)
        for d, col in zip(c[:3], zip(*rows)):
            d.resize(k + m, axis=0)
            d[k : k + m] = np.asarray(col, dtype=d.dtype)
        c[3] = k + m
        rows.clear()

    def _write_all_pending(self) -> None:
        for c in self._cache.values():
            self._write_pending(c)

    def _truncate(self, step):
        self._write_all_pending()
        self._cache.clear()

        def visit(name, obj):
            if isinstance(obj, h5py.Group) and "step" in obj and "value" in obj:
                steps = obj["step"][()]
                keep = int(np.searchsorted(steps, step, side="right"))
                for key in ("step", "time", "value"):
                    obj[key].resize(keep, axis=0)

        self.f.visititems(visit)

    # ---------------------------------------------------------------- writes
    def write_frame(self, state) -> None:
        if self.f is None:
            return
        if state.positions is not None and not np.isfinite(state.positions).all():
            raise ValidationError("refusing to write non-finite positions to H5MD")
        box = getattr(state, "box", None)
        box = self.box if box is None else box
        lengths = np.asarray(getattr(box, "lengths", box), dtype=np.float64).reshape(3)
        p = self.f[f"particles/{self.group_name}"]
        self._append(p["box/edges"], state.step, state.time, lengths)
        self._append(p["position"], state.step, state.time, state.positions)
        if state.images is not None:
            self._append(p["image"], state.step, state.time, state.images.astype(np.int32))
        if self.write_velocities and state.velocities is not None:
            self._append(p["velocity"], state.step, state.time, state.velocities)
        _flush(self.f, self.path)

    def write_observable(self, obs_name, step, time, row: dict, units: dict | None = None) -> None:
        if self.f is None:
            return
        og = None
        full = False
        for key, val in row.items():
            val = np.asarray(val, dtype=np.float64)
            c = self._cache.get(f"/observables/{obs_name}/{key}")
            if c is None:
                og = self.f["observables"] if og is None else og
                path = f"{obs_name}/{key}"
                g = (
                    og[path]
                    if path in og
                    else self._element(
                        og, path, val.shape, np.float64, h5md_unit((units or {}).get(key, "")), self.time_unit
                    )
                )
                c = self._handles(g)
            c[4].append((step, time, val))
            full = full or len(c[4]) >= self.observable_batch
        if full:
            _flush(self.f, self.path, self._write_all_pending)

    def flush(self) -> None:
        """Write the held observable samples and flush the file (an OSError on a full
        disk, never h5py's RuntimeError)."""
        if self.f is not None and self.f.id.valid:
            _flush(self.f, self.path, self._write_all_pending)

    def close(self):
        """Flush and close the file. If the flush fails (a full disk), the file and every
        cached dataset handle are released all the same before the error is raised: an
        HDF5 object left to the interpreter's exit would try to write again there (and
        crash it)."""
        f, self.f = self.f, None
        if f is None or not f.id.valid:
            self._cache.clear()
            return
        try:
            _flush(f, self.path, self._write_all_pending)
        except OSError:
            _release(f, self._cache)
            raise
        self._cache.clear()
        f.close()


def _release(f, cache: dict) -> None:
    """Let go of a file whose buffers cannot be written (a full disk): its dataset handles
    and the file itself."""
    cache.clear()
    try:
        f.close()
    except (OSError, RuntimeError):
        if f.id.valid:
            f.id.close()


#: an HDF5 write failed on a full disk in this process (its buffers are unwritable)
FULL_DISK = {"seen": False}


def _quiet_full_disk():
    """From the first full-disk write on, h5py's complaint at every handle it releases
    (one traceback each, 'Can't decrement id ref count ... errno = 28') is not printed:
    the run reports the one error that matters. Other errors still are. (h5py's Cython
    deallocator prints through sys.excepthook, then sys.unraisablehook: both are filtered.)"""
    import sys

    FULL_DISK["seen"] = True

    def full(exc) -> bool:
        return isinstance(exc, RuntimeError) and "errno = 28" in str(exc)

    previous_unraisable = sys.unraisablehook
    previous_except = sys.excepthook
    if getattr(previous_unraisable, "frame_full_disk_filter", False):
        return

    def unraisable(u):
        if not full(u.exc_value):
            previous_unraisable(u)

    def excepthook(kind, value, tb):
        if not full(value):
            previous_except(kind, value, tb)

    unraisable.frame_full_disk_filter = True
    sys.unraisablehook = unraisable
    sys.excepthook = excepthook


def _flush(f, path, before=None) -> None:
    """``f.flush()`` (after ``before()``, e.g. writing held samples), with h5py's
    RuntimeError for a failed write turned into the OSError it is (ENOSPC for a full
    disk), so that callers report it as I/O: one line, exit 1."""
    import errno

    try:
        if before is not None:
            before()
        f.flush()
    except RuntimeError as exc:
        text = str(exc)
        code = errno.ENOSPC if ("errno = 28" in text or "No space left" in text) else errno.EIO
        if code == errno.ENOSPC:
            _quiet_full_disk()
        raise OSError(code, f"{os.strerror(code)} (writing {path})") from None


def read_h5md(path) -> dict:
    """Read an H5MD file into nested dicts of NumPy arrays (small files)."""
    out = {}
    with h5py.File(path, "r") as f:

        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                out[name] = obj[()]

        f.visititems(visit)
    return out


def write_checkpoint(path, data: dict, attrs: dict | None = None) -> None:
    """Write ``data`` (flat dict: 'a/b' keys -> arrays/scalars/None) atomically
    (on MPI rank 0 only: see :func:`frame.runctl.output_rank`)."""
    from ..runctl import output_rank

    if not output_rank():
        return
    path = str(path)
    tmp = path + ".tmp"
    with h5py.File(tmp, "w") as f:
        for k, v in data.items():
            if v is None:
                continue
            if isinstance(v, str):
                f.attrs["str:" + k.replace("/", "|")] = v
                continue
            f.create_dataset(k, data=np.asarray(v))
        for k, v in (attrs or {}).items():
            f.attrs[k] = v if isinstance(v, (int, float, str)) else json.dumps(v, default=str)
    os.replace(tmp, path)


def read_checkpoint(path) -> tuple[dict, dict]:
    """Inverse of :func:`write_checkpoint`: (data, attrs)."""
    data, attrs = {}, {}
    with h5py.File(path, "r") as f:

        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                v = obj[()]
                data[name] = v

        f.visititems(visit)
        for k, v in f.attrs.items():
            if k.startswith("str:"):
                data[k[4:].replace("|", "/")] = v.decode() if isinstance(v, bytes) else str(v)
            else:
                attrs[k] = v
    return data, attrs
