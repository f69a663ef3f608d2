"""Speed-versus-accuracy reports (spec/tradeoffs.md).

``run_tradeoff(scene_name, knob, values)`` runs a scene once per knob
value, measures cost (wall seconds per simulated time unit, particle-steps
per second) and errors of the scene's ``tradeoff_metrics`` relative to the
most accurate setting (the smallest or largest value, as the scene declares
in ``tradeoff_knobs``: 'low', 'high', or the most accurate value itself for
non-numeric knobs such as ``{"precision": "double"}``) or to a given reference value, and writes
``tradeoff.json``, ``tradeoff.csv`` and ``tradeoff.png``.

A knob is a scene parameter (``dt``, ``skin``, ``r_cut`` ...). A knob the
scene lists in ``tradeoff_statistical_knobs`` (run length ``n_steps``) changes
the statistics, not the cost per time unit: its report adds each metric's error
bar as ``abs_error_<metric>`` and plots it against the production wall time
``wall_seconds``.
"""
from __future__ import annotations

import csv
import json
import os

import numpy as np

from .errors import SimulationError, ValidationError, suggest
from .registry import get_registry


def run_tradeoff(scene_name: str, knob: str, values, preset: str = "default", overrides: dict | None = None,
                 backend=None, out: str = "runs/tradeoff", reference: float | None = None,
                 reference_metric: str | None = None, progress: bool = False) -> dict:
    from .scene import versions
    cls = get_registry().scene(scene_name)
    names = [p.name for p in cls.parameters]
    if knob not in names:
        raise ValidationError(f"scene {scene_name!r} has no knob {knob!r}{suggest(knob, names)}")
    values = [cls.parse_value(knob, str(v)) if isinstance(v, str) else v for v in values]
    if len(values) < 2:
        raise ValidationError("a trade-off needs at least two knob values")
    direction = cls.tradeoff_knobs.get(knob, "low")
    if direction == "low":
        best = min(values)
    elif direction == "high":
        best = max(values)
    else:  # a named most-accurate value, e.g. {"precision": "double"}
        if direction not in values:
            raise ValidationError(f"knob {knob!r}: include the most accurate value {direction!r} in the list")
        best = direction
    statistical = knob in getattr(cls, "tradeoff_statistical_knobs", ())
    os.makedirs(out, exist_ok=True)
    rows = []
    for v in values:
        sc = cls(preset=preset, backend=backend, **{**(overrides or {}), knob: v})
        try:
            res = sc.run(out=os.path.join(out, f"{knob}={v}"), progress=progress, overwrite=True)
        except SimulationError as exc:  # past the stable range: a row that says so, not a lost report
            rows.append({"knob": knob, "value": v, "wall_seconds_per_time_unit": None,
                         "particle_steps_per_second": None, "failed": str(exc),
                         "failed_step": exc.step, "failed_quantity": exc.quantity})
            continue
        perf = res.performance.get("production", res.performance)
        row = {"knob": knob, "value": v,
               "wall_seconds_per_time_unit": perf.get("wall_seconds_per_time_unit"),
               "particle_steps_per_second": perf.get("particle_steps_per_second"),
               "wall_seconds": perf.get("wall_seconds")}
        for m in cls.tradeoff_metrics:
            if m in res:
                row[m] = res[m].value
                row[m + "_error"] = res[m].error
                if statistical:
                    row["abs_error_" + m] = res[m].error
        rows.append(row)
    ref_row = next(r for r in rows if r["value"] == best)
    for r in rows:
        for m in cls.tradeoff_metrics:
            if m not in r:
                continue
            if m in ("energy_drift", "energy_fluctuation"):
                r["abs_" + m] = abs(r[m])  # drift is itself the error
                continue
            refv = reference if (reference is not None and (reference_metric in (None, m))) else ref_row[m]
            r["deviation_" + m] = r[m] - refv
    doc = {"scene": scene_name, "knob": knob, "most_accurate": best, "preset": preset,
           "reference": reference, "statistical": statistical, "rows": rows, "versions": versions()}
    with open(os.path.join(out, "tradeoff.json"), "w") as fh:
        json.dump(doc, fh, indent=2, default=float)
    keys = sorted({k for r in rows for k in r}, key=lambda k: (k not in ("knob", "value"), k))
    with open(os.path.join(out, "tradeoff.csv"), "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow(r)
    (_plot_statistical if statistical else _plot)(rows, cls.tradeoff_metrics, knob, os.path.join(out, "tradeoff.png"))
    doc["files"] = {"json": os.path.join(out, "tradeoff.json"), "csv": os.path.join(out, "tradeoff.csv"),
                    "png": os.path.join(out, "tradeoff.png")}
    return doc


def _plot(rows, metrics, knob, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ms = [m for m in metrics if any(("abs_" + m) in r or ("deviation_" + m) in r for r in rows)]
    fig, axes = plt.subplots(1, max(1, len(ms)), figsize=(4 * max(1, len(ms)), 3.6), squeeze=False)
    cost = np.array([r["wall_seconds_per_time_unit"] for r in rows], float)
    for ax, m in zip(axes[0], ms):
        key = "abs_" + m if ("abs_" + m) in rows[0] else "deviation_" + m
        err = np.array([abs(r.get(key, np.nan)) for r in rows], float)
        ax.loglog(cost, np.maximum(err, 1e-16), "o-")
        for c, e, r in zip(cost, err, rows):
            ax.annotate(f"{knob}={r['value']}", (c, max(e, 1e-16)), fontsize=7)
        ax.set_xlabel("cost [wall s per time unit]")
        ax.set_ylabel(f"|{key}|")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _plot_statistical(rows, metrics, knob, path):
    """Error bar of each metric against the production wall time, with a 1/√t guide."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ms = [m for m in metrics if any(r.get("abs_error_" + m) is not None for r in rows)]
    fig, axes = plt.subplots(1, max(1, len(ms)), figsize=(4 * max(1, len(ms)), 3.6), squeeze=False)
    ok = [r for r in rows if r.get("wall_seconds")]
    cost = np.array([r["wall_seconds"] for r in ok], float)
    for ax, m in zip(axes[0], ms):
        err = np.array([np.nan if r.get("abs_error_" + m) is None else r["abs_error_" + m] for r in ok], float)
        ax.loglog(cost, err, "o-")
        good = np.isfinite(err) & (err > 0)
        if good.any():
            c0 = np.sqrt(np.mean(err[good] ** 2 * cost[good]))  # error after one wall second
            t = np.geomspace(cost[good].min(), cost[good].max(), 20)
            ax.loglog(t, c0 / np.sqrt(t), "k:", lw=0.8, label=f"{c0:.3g}/√t")
            ax.legend(fontsize=7)
        for c, e, r in zip(cost, err, ok):
            ax.annotate(f"{knob}={r['value']}", (c, e if np.isfinite(e) else 1.0), fontsize=7)
        ax.set_xlabel("production wall time [s]")
        ax.set_ylabel(f"error bar of {m}")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
