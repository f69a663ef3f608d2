"""The run record of a run folder and its digest: what makes ``--resume`` refuse an
edited ``run.json`` and name a damaged checkpoint.

The *record* of a run is the part of ``run.json`` that decides what runs: scene,
preset, parameters, backend and backend options (not the command line that
started it). Its digest is the SHA-256 of its canonical JSON (keys sorted, no
spaces). ``run.json`` stores the record and its digest (``record``,
``record_sha256``) next to the fields a resume rebuilds the scene from, and every
checkpoint stores both as attributes (``run_record``, ``run_sha256``). A resume
recomputes the digest from ``run.json``'s fields and refuses, before any work, a
folder where it differs from the checkpoints' or from ``run.json``'s own,
naming the first key that differs.

Example
-------
>>> rec = {"scene": "lj.fluid", "preset": "default", "parameters": {"dt": 0.004}}
>>> first_difference(rec, {**rec, "parameters": {"dt": 0.005}})
('parameters.dt', 0.004, 0.005)
>>> len(digest(rec))
64
"""

from __future__ import annotations

import glob
import hashlib
import json
import os
import re

from ..errors import DamagedFileError, ValidationError

#: the keys of run.json that make up the record
RECORD_KEYS = ("scene", "preset", "parameters", "backend", "backend_options")
#: checkpoint files of a run folder: ``checkpoints/<nnn>-<label>.h5``
CHECKPOINT = re.compile(r"^(\d{3,})-(.*)\.h5$")
_MISSING = object()


def record_of(doc: dict) -> dict:
    """The record (the keys of :data:`RECORD_KEYS`) of a ``run.json`` document."""
    return {k: doc.get(k) for k in RECORD_KEYS}


def canonical(record: dict) -> str:
    """The canonical JSON text of ``record`` (sorted keys, no spaces)."""
    return json.dumps(record, sort_keys=True, separators=(",", ":"), default=str)


def digest(record: dict) -> str:
    """SHA-256 (hex, 64 characters) of the canonical JSON of ``record``."""
    return hashlib.sha256(canonical(record).encode()).hexdigest()


def first_difference(now, then, prefix: str = ""):
    """``(dotted key, value now, value then)`` of the first difference between two
    records (keys in :data:`RECORD_KEYS` order, then sorted), or None if equal."""
    if isinstance(now, dict) and isinstance(then, dict):
        keys = [k for k in RECORD_KEYS if k in now or k in then] if not prefix else []
        keys += sorted((set(now) | set(then)) - set(keys), key=str)
        for k in keys:
            found = first_difference(now.get(k, _MISSING), then.get(k, _MISSING), f"{prefix}{k}.")
            if found is not None:
                return found
        return None
    if now == then and type(now) is type(then):
        return None
    return prefix.rstrip("."), now, then


def _shown(v) -> str:
    return "absent" if v is _MISSING else json.dumps(v, default=str)


def edited(now: dict, then: dict, made_by: str) -> ValidationError:
    """The error for a run.json whose record ``now`` differs from ``then`` (what
    ``made_by``, e.g. 'the checkpoints were made', recorded)."""
    found = first_difference(now, then)
    if found is None:
        return ValidationError("run.json was edited after the run started: its record no longer matches its digest")
    key, a, b = found
    return ValidationError(
        f"run.json was edited after the run started: {key} is {_shown(a)}, {made_by} with {_shown(b)}; "
        f"restore it or start a new run"
    )


def checkpoint_files(out) -> list[str]:
    """The checkpoint files of run folder ``out`` in the order of their simulations."""
    paths = glob.glob(os.path.join(str(out), "checkpoints", "*.h5"))
    return sorted(p for p in paths if CHECKPOINT.match(os.path.basename(p)))


def damaged_checkpoint(path, exc) -> DamagedFileError:
    """The error for an unreadable checkpoint: names it and says that the run must be
    restarted from its simulation (frame keeps one checkpoint per simulation, so
    there is no earlier one to fall back on)."""
    name = os.path.basename(str(path))
    m = CHECKPOINT.match(name)
    later = []
    if m is not None:
        folder = os.path.dirname(os.path.abspath(str(path)))
        later = [os.path.basename(p) for p in checkpoint_files(os.path.dirname(folder)) if os.path.basename(p) > name]
    what = f"remove it{' and the later checkpoints ' + ', '.join(later) if later else ''} and resume"
    phase = m.group(2) if m is not None else name
    reason = str(exc).strip() or type(exc).__name__
    return DamagedFileError(
        f"checkpoint {path} is damaged (not readable as HDF5: {reason}); frame keeps one checkpoint per "
        f"simulation, so the run must be restarted from that phase ({phase}): {what}, or start afresh "
        f"with --overwrite"
    )


def read_run_checkpoint(path) -> tuple[dict, dict]:
    """:func:`frame.io.h5md.read_checkpoint` of a run's checkpoint; a damaged file raises
    :func:`damaged_checkpoint`."""
    from .h5md import read_checkpoint

    try:
        return read_checkpoint(path)
    except (OSError, RuntimeError, ValueError, KeyError) as exc:
        raise damaged_checkpoint(path, exc) from None


def mismatched_checkpoint(path, exc) -> ValidationError:
    """The error for a readable checkpoint whose contents do not fit the run restored
    from it (arrays of another shape, missing entries)."""
    reason = str(exc).strip() or type(exc).__name__
    return ValidationError(
        f"checkpoint {path} does not fit this run ({reason}): it belongs to another run or was altered; "
        f"start afresh with --overwrite"
    )


def checkpoint_record(path):
    """``(run_sha256, run_record dict)`` stored in a checkpoint, (None, None) if it has
    none (written before records existed, or ``last_good.h5``); a damaged file
    raises :func:`damaged_checkpoint`."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            _walk(f)
            sha = f.attrs.get("run_sha256")
            text = f.attrs.get("run_record")
    except (OSError, RuntimeError, ValueError, KeyError) as exc:
        raise damaged_checkpoint(path, exc) from None
    if sha is None:
        return None, None
    try:
        rec = json.loads(text.decode() if isinstance(text, bytes) else str(text))
    except (TypeError, ValueError):
        rec = {}
    return (sha.decode() if isinstance(sha, bytes) else str(sha)), rec


def _walk(f) -> None:
    """Read the metadata of every object of the open HDF5 file ``f`` (not the data):
    damaged object headers and B-trees raise here."""
    import h5py

    def touch(_name, obj):
        if isinstance(obj, h5py.Dataset):
            _ = obj.shape, obj.dtype
        _ = list(obj.attrs.keys())

    f.visititems(touch)


def check_hdf5_readable(path, what: str) -> None:
    """Open the HDF5 file ``path`` and walk its objects; a damaged file raises
    :class:`DamagedFileError` naming it (``what``: 'trajectory')."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            _walk(f)
    except (OSError, RuntimeError, ValueError, KeyError) as exc:
        raise DamagedFileError(
            f"{what} {path} is damaged (not readable as HDF5: {str(exc).strip() or type(exc).__name__}); "
            f"it cannot be continued: start the run afresh with --overwrite"
        ) from None


def verify(out, doc: dict) -> None:
    """Refuse a resume of ``out`` whose ``run.json`` (``doc``) was edited after the run
    started, or whose checkpoints or trajectories cannot be read, before any work."""
    now = record_of(doc)
    sha = digest(now)
    for path in checkpoint_files(out):
        made, rec = checkpoint_record(path)
        if made is not None and made != sha:
            raise edited(now, rec, "the checkpoints were made")
    stored = doc.get("record_sha256")
    if stored is not None and stored != sha:
        then = doc.get("record")
        raise edited(now, then if isinstance(then, dict) else {}, "the run started")
    for path in sorted(glob.glob(os.path.join(str(out), "*.h5"))):
        check_hdf5_readable(path, "trajectory")
