"""RunData: everything a scene's analysis needs, saved in the run folder.

A staged scene (see :class:`frame.Scene`) runs in three stages with data
between them, as MDAnalysis' AnalysisBase separates running from concluding:

1. ``simulate(out, progress) -> RunData``: builds and runs the simulations and
   keeps what analysis needs: the observables' samples and accumulators
   (:meth:`RunData.add_observable`), other arrays (:attr:`RunData.arrays`),
   JSON metadata (:attr:`RunData.meta`), the cost (:attr:`RunData.performance`)
   and the files written (:attr:`RunData.files`);
2. ``analyse(params, data) -> results``: pure, from the parameters and the data
   alone (no engine, no scene state);
3. ``plot(params, data, results, out) -> files``.

:meth:`frame.Scene.run` saves the RunData to ``OUT/rundata.h5`` and analyses
the copy *read back from that file*, so ``frame analyse OUT`` reproduces the
run's ``summary.json`` bit for bit by construction, and a changed analysis
parameter changes only what depends on it.

The file: HDF5, ``/arrays/<key>`` one dataset per array (keys may hold ``/``),
and root attributes ``format``, ``meta``, ``performance``, ``files`` (JSON).

Example
-------
>>> import os, tempfile
>>> import numpy as np
>>> d = RunData(meta={"n_particles": 108})
>>> d.arrays["profile/z"] = np.linspace(0.0, 1.0, 5)
>>> path = d.save(tempfile.mkdtemp())
>>> back = RunData.load(os.path.dirname(path))
>>> back.meta["n_particles"], float(back.arrays["profile/z"][-1])
(108, 1.0)
"""

from __future__ import annotations

import importlib
import json
import os
from dataclasses import dataclass, field

import numpy as np

from .errors import ValidationError

#: the file name of a run's data inside its folder
NAME = "rundata.h5"
#: version of the file layout
FORMAT = 1


@dataclass
class RunData:
    """What a staged scene's ``simulate`` hands to ``analyse`` and ``plot``.

    arrays : name -> numpy array (names may contain ``/``)
    meta : JSON-serialisable metadata (counts, geometry, units, observable contexts)
    performance : cost of each phase (wall seconds, particle-steps/s ...)
    files : name -> path of files the simulation wrote (trajectory ...)
    """

    arrays: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)
    performance: dict = field(default_factory=dict)
    files: dict = field(default_factory=dict)

    # -- observables ------------------------------------------------------------
    def add_observable(self, obs, key: str | None = None) -> None:
        """Keep an observable's samples and accumulators (``obs.get_state()``) and the
        context its ``results()`` needs (``obs.context()``), under ``key`` (default:
        its name)."""
        key = key or obs.name
        cls = type(obs)
        self.meta.setdefault("observables", {})[key] = {
            "class": f"{cls.__module__}.{cls.__qualname__}",
            "name": obs.name,
            "context": _jsonable(obs.context()),
        }
        for k, v in obs.get_state().items():
            self.arrays[f"observables/{key}/{k}"] = np.asarray(v)

    def observable(self, key: str):
        """The observable stored under ``key``, rebuilt from its data (no simulation):
        its ``results()``, ``array()``, ``times`` work as after the run."""
        info = self.meta.get("observables", {}).get(key)
        if info is None:
            have = sorted(self.meta.get("observables", {}))
            raise ValidationError(f"run data holds no observable {key!r} (it holds: {', '.join(have) or 'none'})")
        module, _, qual = info["class"].rpartition(".")
        cls = getattr(importlib.import_module(module), qual)
        prefix = f"observables/{key}/"
        state = {k[len(prefix) :]: v for k, v in self.arrays.items() if k.startswith(prefix)}
        return cls.from_data(info["name"], state, info["context"])

    def group(self, prefix: str) -> dict:
        """The arrays under ``prefix/`` with the prefix removed."""
        p = prefix.rstrip("/") + "/"
        return {k[len(p) :]: v for k, v in self.arrays.items() if k.startswith(p)}

    # -- file ---------------------------------------------------------------------
    def save(self, out: str) -> str:
        """Write ``out/rundata.h5`` (through a temporary file: never half-written)."""
        import h5py

        path = os.path.join(out, NAME)
        tmp = path + ".tmp"
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = FORMAT
            f.attrs["meta"] = json.dumps(_jsonable(self.meta))
            f.attrs["performance"] = json.dumps(_jsonable(self.performance))
            f.attrs["files"] = json.dumps({k: os.path.basename(str(v)) for k, v in self.files.items() if v})
            g = f.create_group("arrays")
            for k, v in self.arrays.items():
                a = np.asarray(v)
                if a.dtype.kind in "US":
                    a = a.astype("S")
                g.create_dataset(k, data=a)
        os.replace(tmp, path)
        return path

    @classmethod
    def load(cls, out: str) -> RunData:
        """Read ``out/rundata.h5``; file paths are made relative to ``out`` again."""
        import h5py

        path = os.path.join(out, NAME)
        if not os.path.exists(path):
            raise ValidationError(
                f"{out!r} has no {NAME}: it is not a finished run of a staged scene (or one made before "
                f"frame kept run data); only such runs can be analysed again"
            )
        arrays = {}
        try:
            with h5py.File(path, "r") as f:
                if int(f.attrs.get("format", 0)) != FORMAT:
                    raise ValidationError(f"{path}: run data format {f.attrs.get('format')!r}, expected {FORMAT}")
                meta = json.loads(f.attrs["meta"])
                perf = json.loads(f.attrs["performance"])
                files = json.loads(f.attrs["files"])

                def take(name, obj):
                    if isinstance(obj, h5py.Dataset):
                        a = obj[()]
                        arrays[name] = (
                            a.astype(str) if getattr(a, "dtype", None) is not None and a.dtype.kind == "S" else a
                        )

                f["arrays"].visititems(take)
        except (OSError, KeyError, ValueError) as exc:
            raise ValidationError(f"{path} cannot be read ({exc}); run the scene again") from None
        files = {k: os.path.join(out, v) for k, v in files.items()}
        return cls(arrays=arrays, meta=meta, performance=perf, files=files)


def _jsonable(x):
    """``x`` with numpy scalars and arrays turned into JSON types (keys as strings)."""
    return json.loads(json.dumps(x, default=_default))


def _default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"not JSON-serialisable in run data: {type(o).__name__}")
