"""Parameter sweeps: one or more scenes run over the values of one parameter,
with one table and one plot (``frame sweep``).

``run_sweep(["mdpd.young", "mdpd.meniscus"], "A_sl", [-37.5, -35, -32.5],
metrics=["contact_angle"])`` runs each scene at each value (``with_`` zips more
parameters along, e.g. ``{"k_s": [12.5, 3, 3]}``), and writes ``sweep.json`` (every
scalar result with its error, per scene and value), ``sweep.csv`` and
``sweep.png`` (each metric against the parameter, one series per scene, error
bars). A value at which a scene stops with an error becomes a row that says so.

Example (a tiny LJ sweep, about a second):

>>> doc = run_sweep(["lj.fluid"], "kT", [1.0, 1.5], out="frame-sweep-doc",
...                 overrides={"n_cells": 3, "n_equil": 20, "n_steps": 40},
...                 metrics=["potential_energy"])
>>> [row["kT"] for row in doc["rows"]], "potential_energy" in doc["rows"][0]
([1.0, 1.5], True)
"""

from __future__ import annotations

import csv
import json
import os

import numpy as np

from .errors import FrameError, ValidationError, suggest
from .plotting import pyplot, write_figure
from .registry import get_registry


def run_sweep(
    scenes,
    param: str,
    values,
    with_: dict | None = None,
    metrics=None,
    preset: str = "default",
    overrides: dict | None = None,
    backend=None,
    out: str = "runs/sweep",
    progress: bool = False,
    jobs: int = 1,
    log=None,
    backend_options: dict | None = None,
) -> dict:
    """Run the sweep (module doc) through :func:`frame.batch.run_points`: each point a run
    folder ``out/<scene>-<param>=<value>,...``; finished points are reused, interrupted
    ones resumed, failed ones kept as rows that say why; ``jobs`` points side by side.
    ``backend_options``: options of the backend every point builds (``--backend-option``)."""
    from .batch import Point, run_points
    from .scene import versions

    reg = get_registry()
    classes = [reg.scene(s) for s in scenes]
    with_ = dict(with_ or {})
    for cls in classes:
        names = [p.name for p in cls.parameters]
        for k in [param, *with_]:
            if k not in names:
                raise ValidationError(f"scene {cls.name!r} has no parameter {k!r}{suggest(k, names)}")
    values = list(values)
    if len(values) < 2:
        raise ValidationError("a sweep needs at least two values")
    for k, v in with_.items():
        if len(v) != len(values):
            raise ValidationError(f"--with {k}: {len(v)} values for {len(values)} values of {param}")
    if metrics is None:
        metrics = sorted({m for cls in classes for m in cls.tradeoff_metrics})
    points, rows = [], []
    for cls in classes:
        for i, v in enumerate(values):
            extra = {k: cls.parse_value(k, str(vals[i])) for k, vals in with_.items()}
            val = cls.parse_value(param, str(v))
            rows.append({"scene": cls.name, param: val, **extra})
            tag = ",".join(f"{k}={x}" for k, x in {param: val, **extra}.items())
            folder = os.path.join(out, f"{cls.name}-{tag}")
            kw = {**(overrides or {}), **extra, param: val}
            points.append(Point(cls.name, kw, folder, preset, backend, dict(backend_options or {})))
    os.makedirs(out, exist_ok=True)
    for row, outcome in zip(rows, run_points(points, jobs=jobs, progress=progress, log=log)):
        row["run"] = outcome.how
        if outcome.failed:
            row["failed"] = outcome.error
            continue
        for k, r in outcome.result.scalars().items():
            if isinstance(r.value, (int, float, np.floating, np.integer)) and not isinstance(r.value, bool):
                row[k] = float(r.value)
                if r.error is not None:
                    row[f"{k}_error"] = float(r.error)
    missing = [m for m in metrics if not any(m in r for r in rows)]
    if missing and len(missing) == len(metrics):
        raise FrameError(f"sweep: none of the metrics {metrics} is a scalar result of {scenes}")
    doc = {
        "scenes": list(scenes),
        "param": param,
        "values": values,
        "with": with_,
        "metrics": metrics,
        "preset": preset,
        "overrides": overrides or {},
        "backend_options": dict(backend_options or {}),
        "rows": rows,
        "versions": versions(),
        "files": {
            "json": os.path.join(out, "sweep.json"),
            "csv": os.path.join(out, "sweep.csv"),
            "png": os.path.join(out, "sweep.png"),
        },
    }
    with open(doc["files"]["json"], "w") as f:
        json.dump(doc, f, indent=2, default=float)
    cols = ["scene", param, *with_, *[c for m in metrics for c in (m, f"{m}_error")], "failed"]
    with open(doc["files"]["csv"], "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in rows:
            w.writerow([r.get(c, "") for c in cols])
    _plot(rows, metrics, param, [c.name for c in classes], doc["files"]["png"])
    return doc


def _plot(rows, metrics, param, scenes, path):
    plt = pyplot()

    fig, axes = plt.subplots(1, len(metrics), figsize=(5 * len(metrics), 4), squeeze=False)
    for ax, m in zip(axes[0], metrics):
        for k, s in enumerate(scenes):
            pts = [(r[param], r[m], r.get(f"{m}_error", 0.0)) for r in rows if r["scene"] == s and m in r]
            if pts:
                x, y, e = np.array(pts, float).T
                ax.errorbar(x, y, e, fmt="o-", capsize=3, color=f"C{k}", label=s)
        ax.set_xlabel(param)
        ax.set_ylabel(m)
        ax.legend(fontsize=8)
    write_figure(fig, path)
