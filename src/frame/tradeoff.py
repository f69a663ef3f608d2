"""Speed-versus-accuracy reports (spec/tradeoffs.md): bias separated from noise, and a decision.

``run_tradeoff(scene, "dt", [0.005, 0.01, 0.02])`` runs a scene once per knob
value (or per point of a grid of knobs, ``grid={"dt": [...], "skin": [...]}``),
``seeds`` times each, and reports for every ``tradeoff_metrics`` result of the
scene:

- the **value with its statistical error**. One run: the scene's own error
  (block averages), treated as exact in its degrees of freedom. ``seeds >= 2``:
  the standard error of the replicate mean, ``s/sqrt(K)``, with K - 1 degrees
  of freedom (Student t), but never less than the runs' own errors combined
  (``<m>_error_blocks``, reported beside it; a note says where they
  underestimate the spread).
- the **deviation from a reference** with its combined error
  ``sqrt(e^2 + e_ref^2)`` (Welch–Satterthwaite degrees of freedom) and a
  **significance flag**: ``|dev| > t_{(1+c)/2, dof} * err`` at confidence c
  (default 0.95). The reference is, per metric and in this order: an analytic
  value the caller gives (``reference=VALUE``), one the scene declares
  (``tradeoff_references``: a number, or the name of a scene parameter such as
  the thermostat's ``kT``), the **extrapolation** of the knob to its exact limit
  (``reference="extrapolate"``: a weighted fit ``v(x) = v0 + a x^p`` with x the
  knob, or 1/knob for knobs whose accurate end is 'high', the order p fitted
  and reported, or fixed by ``order``), or the **most accurate run** with its
  error (``reference="best"``, the default). The extrapolated v0 comes from the
  same runs it is compared with; the correlation is not propagated (stated in
  the report).
- a ``dt`` knob holds the **simulated time fixed**: the scene's
  ``tradeoff_time_steps`` (e.g. ``n_equil``, ``n_steps``) are scaled by dt0/dt,
  so that a scan does not also shorten the start's equilibration and the
  statistics at small dt (``fixed_time=False`` keeps the step counts).
- the **cost**: wall seconds per simulated time unit (the production phase as
  the scene reports it) and particle-steps per second; for a statistical knob
  (``tradeoff_statistical_knobs``, e.g. ``n_steps``) the production wall time;
  for scenes that declare ``tradeoff_cost = "total_wall_seconds"`` (a knob that
  sets the amount of work, e.g. a packing's step budget) the whole run's.

With ``tolerance={"surface_tension": 0.05}`` (relative; ``("abs", 1e-4)`` for
an absolute bound, which a metric whose reference is 0 needs) a setting
*qualifies* when for every named metric the one-sided upper confidence bound
of the bias, ``|dev| + t_{c, dof} * err``, lies within the tolerance. The
report names the cheapest qualifying setting and the cost it saves against the
most accurate setting, or "none" with the reason. Each metric's Pareto front
(no other point both cheaper and closer, by that upper bound) is marked.

A knob must be one the scene declares in ``tradeoff_knobs`` (scene parameters)
or ``tradeoff_backend_knobs`` (backend options, e.g. OpenMM's ``precision``: each
point passes them to its backend; the refusal lists both). A point that blows up or is refused (:class:`frame.SimulationError`,
:class:`frame.ValidationError`) is a failed row with the scene's message — the
stability edge — not a dropped one.

Writes ``tradeoff.json``, ``tradeoff.csv``, ``tradeoff.md`` (a table for a
README) and ``tradeoff.png`` (value ± error against cost on a log cost axis and
a linear value axis; the deviation and the Pareto front beneath).

Example
-------
>>> from frame.tradeoff import replicate_statistics
>>> m, e, dof, _, _ = replicate_statistics([1.0, 1.2, 0.8], [0.1, 0.1, 0.1])
>>> round(m, 6), round(e, 6), dof
(1.0, 0.11547, 2)
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import os

import numpy as np

from .errors import FrameError, ValidationError, suggest
from .plotting import pyplot, write_figure
from .registry import get_registry

CONFIDENCE = 0.95


# ------------------------------------------------------------------ statistics
def _t(q: float, dof: float) -> float:
    from scipy import stats

    return float(stats.norm.ppf(q) if not np.isfinite(dof) else stats.t.ppf(q, max(dof, 1e-9)))


def two_sided(confidence: float, dof: float) -> float:
    """Critical value ``t_{(1+c)/2, dof}`` (normal where dof is infinite)."""
    return _t(0.5 + confidence / 2, dof)


def one_sided(confidence: float, dof: float) -> float:
    """Critical value ``t_{c, dof}`` of a one-sided bound."""
    return _t(confidence, dof)


def replicate_statistics(values, errors):
    """Mean of K replicate values and its standard error.

    Returns ``(mean, error, dof, error_blocks, error_replicates)``: K >= 2 uses
    the replicate spread ``s/sqrt(K)`` (dof K - 1: Student t, so two seeds give
    wide bounds; use three or more), or the runs' own errors combined,
    ``sqrt(sum e_i^2)/K`` (dof inf), where those are larger; one run its own
    error (dof inf). Where the own errors are much smaller than the spread, the
    scene's block errors miss run-to-run scatter (e.g. the energy an NVE run
    inherits from its thermostatted start). Unknown errors are NaN.
    """
    v = np.asarray(values, float)
    e = np.asarray([np.nan if x is None else x for x in errors], float)
    k = len(v)
    mean = float(v.mean())
    blocks = float(np.sqrt(np.sum(e**2)) / k) if np.all(np.isfinite(e)) else math.nan
    reps = float(v.std(ddof=1) / np.sqrt(k)) if k >= 2 else math.nan
    err, dof = _point_error(k, blocks, reps)
    return mean, err, dof, blocks, reps


def _point_error(k: int, blocks: float, reps: float):
    """(error, dof) of a point from K runs: the replicate spread (dof K - 1) for K >= 2, but
    never less than the runs' own errors combined (dof inf): a quantised measure (a peak
    position on a grid) can repeat exactly, and its resolution is still its error."""
    if k >= 2 and not (np.isfinite(blocks) and blocks > reps):
        return reps, k - 1
    return blocks, math.inf


def welch_dof(e1, d1, e2, d2) -> float:
    """Welch–Satterthwaite degrees of freedom of ``sqrt(e1^2 + e2^2)``."""
    num = (e1**2 + e2**2) ** 2
    den = sum(e**4 / d for e, d in ((e1, d1), (e2, d2)) if np.isfinite(d) and e > 0)
    return math.inf if den == 0 else float(num / den)


def fit_extrapolation(x, y, err=None, order: float | None = None) -> dict:
    """Weighted fit ``y = v0 + a x^p`` for the exact limit x -> 0 (Richardson with a fitted order).

    ``err``: standard errors of y (None or NaN: unweighted, the covariance scaled
    by the residuals). ``order`` fixes p (a linear fit, >= 2 points); otherwise p
    is fitted in [0.25, 8] (>= 3 points). Returns v0, a, p with errors, chi2 and
    dof. Example: ``fit_extrapolation([.01, .02, .04], [1.0001, 1.0004, 1.0016], order=2)["v0"]`` ≈ 1.
    """
    from scipy.optimize import curve_fit

    x = np.asarray(x, float)
    y = np.asarray(y, float)
    s = None if err is None else np.asarray(err, float)
    weighted = s is not None and np.all(np.isfinite(s)) and np.all(s > 0)
    if order is not None:
        if len(x) < 2:
            raise ValidationError("an extrapolation of fixed order needs at least two points")
        A = np.column_stack([np.ones_like(x), x**order])
        w = 1 / s**2 if weighted else np.ones_like(x)
        cov = np.linalg.inv(A.T @ (A * w[:, None]))
        coef = cov @ (A.T @ (w * y))
        r = y - A @ coef
        dof = len(x) - 2
        chi2 = float(np.sum(w * r**2))
        if not weighted:
            cov = cov * (chi2 / dof if dof > 0 else np.nan)
        return {
            "v0": float(coef[0]),
            "v0_error": float(np.sqrt(cov[0, 0])),
            "a": float(coef[1]),
            "a_error": float(np.sqrt(cov[1, 1])),
            "p": float(order),
            "p_error": 0.0,
            "order_fixed": True,
            "chi2": chi2,
            "dof": dof,
        }
    if len(x) < 3:
        raise ValidationError(
            "fitting the order of an extrapolation needs at least three knob values (or give the order)"
        )
    i0, i1 = int(np.argmin(x)), int(np.argmax(x))
    a0 = (y[i1] - y[i0]) / (x[i1] ** 2 - x[i0] ** 2) if x[i1] != x[i0] else 0.0
    p0 = (y[i0] - a0 * x[i0] ** 2, a0 if a0 != 0 else 1e-12, 2.0)
    try:
        popt, pcov = curve_fit(
            lambda xx, v0, a, p: v0 + a * xx**p,
            x,
            y,
            p0=p0,
            sigma=s if weighted else None,
            absolute_sigma=weighted,
            bounds=([-np.inf, -np.inf, 0.25], [np.inf, np.inf, 8.0]),
            maxfev=20000,
        )
    except (RuntimeError, ValueError) as exc:
        raise FrameError(f"the extrapolation fit did not converge: {exc}") from None
    r = y - (popt[0] + popt[1] * x ** popt[2])
    chi2 = float(np.sum((r / s) ** 2)) if weighted else float(np.sum(r**2))
    perr = np.sqrt(np.abs(np.diag(pcov)))
    return {
        "v0": float(popt[0]),
        "v0_error": float(perr[0]),
        "a": float(popt[1]),
        "a_error": float(perr[1]),
        "p": float(popt[2]),
        "p_error": float(perr[2]),
        "order_fixed": False,
        "chi2": chi2,
        "dof": len(x) - 3,
    }


def pareto_front(cost, err) -> np.ndarray:
    """Boolean mask of the points no other point beats in both cost and error (NaN: never on it)."""
    c = np.asarray(cost, float)
    e = np.asarray(err, float)
    ok = np.isfinite(c) & np.isfinite(e)
    out = np.zeros(len(c), bool)
    for i in np.flatnonzero(ok):
        dominated = ok & (c <= c[i]) & (e <= e[i]) & ((c < c[i]) | (e < e[i]))
        out[i] = not dominated.any()
    return out


def parse_tolerance(text: str):
    """``"0.05"`` -> ("rel", 0.05); ``"abs:1e-4"`` -> ("abs", 1e-4)."""
    kind, val = ("abs", text[4:]) if text.startswith("abs:") else ("rel", text)
    try:
        x = float(val)
    except ValueError:
        raise ValidationError(
            f"tolerance {text!r}: give a relative tolerance (0.05) or an absolute one (abs:1e-4)"
        ) from None
    if not (x > 0 and np.isfinite(x)):
        raise ValidationError(f"tolerance {text!r} must be positive and finite")
    return kind, x


# ------------------------------------------------------------------ the report
def _label(point: dict) -> str:
    return ",".join(f"{k}={v}" for k, v in point.items())


def _run_all(cls, points, seeds, seed0, overrides, scaled_steps, preset, backend, out, progress, log, jobs, options):
    """Every (point, seed) run of a trade-off through :func:`frame.batch.run_points`, in order:
    the point's scene knobs are parameters, its backend knobs (``tradeoff_backend_knobs``)
    backend options over ``options``. Without an output folder (``out=None``) the runs write
    nothing and are not reused."""
    from .batch import Point, run_points

    backend_knobs = dict(getattr(cls, "tradeoff_backend_knobs", {}))
    todo = []
    for point in points:
        opts = {**(options or {}), **{k: v for k, v in point.items() if k in backend_knobs}}
        knobs = {k: v for k, v in point.items() if k not in backend_knobs}
        for s in range(seeds):
            kw = {**(overrides or {}), **scaled_steps(point), **knobs}
            if seeds > 1:
                kw["seed"] = seed0 + s
            where = (
                None if out is None else os.path.join(out, _label(point) + (f"/seed={seed0 + s}" if seeds > 1 else ""))
            )
            todo.append(Point(cls.name, kw, where, preset, backend, dict(opts)))
    return run_points(todo, jobs=jobs if out is not None else 1, progress=progress, log=log)


def run_tradeoff(
    scene_name: str,
    knob: str | None = None,
    values=None,
    preset: str = "default",
    overrides: dict | None = None,
    backend=None,
    out: str = "runs/tradeoff",
    reference="best",
    reference_metric: str | None = None,
    progress: bool = False,
    *,
    grid: dict | None = None,
    seeds: int = 1,
    tolerance: dict | None = None,
    confidence: float = CONFIDENCE,
    order: float | None = None,
    plot: bool = True,
    log=None,
    rows: list | None = None,
    fixed_time: bool = True,
    jobs: int = 1,
    backend_options: dict | None = None,
) -> dict:
    """Run the trade-off report (see the module docstring); returns the report as a dict.

    ``out=None`` runs without writing anything (each scene run, too); ``plot=False`` skips the PNG;
    ``log`` (a text stream, e.g. sys.stderr) gets one line per run: which, and how it ended.
    ``rows``: the measured rows of an earlier report (see :func:`reanalyse`): nothing is run.
    ``fixed_time``: with a ``dt`` knob, scale the scene's ``tradeoff_time_steps`` parameters by
    dt0/dt so every point simulates the same time (False: the step counts stay as given).
    ``backend_options``: options of the backend every run builds (``--backend-option``: threads,
    platform ...; backend settings are not knobs)."""
    from .scene import versions
    from .simulation import parse_option_value

    cls = get_registry().scene(scene_name)
    params = {p.name: p for p in cls.parameters}
    grid = dict(grid or {})
    if knob is not None:
        grid = {knob: values, **grid}
    if not grid:
        raise ValidationError("name at least one knob and its values")
    backend_knobs = dict(getattr(cls, "tradeoff_backend_knobs", {}))
    declared = {**dict(cls.tradeoff_knobs), **backend_knobs}
    for k, vals in grid.items():
        if k not in declared:
            raise ValidationError(
                f"scene {scene_name!r} does not declare {k!r} as a trade-off knob"
                f"{suggest(k, declared)}; its knobs: {', '.join(declared) or 'none'}"
            )
        parse = parse_option_value if k in backend_knobs else (lambda v, k=k: cls.parse_value(k, v))
        grid[k] = [parse(str(v)) if isinstance(v, str) else v for v in vals]
        if len(grid[k]) < 2 and len(grid) == 1:
            raise ValidationError("a trade-off needs at least two knob values")
    statistical = [k for k in grid if k in getattr(cls, "tradeoff_statistical_knobs", ())]
    if statistical and len(grid) > 1:
        raise ValidationError(f"{statistical[0]!r} changes the statistics, not the cost per time unit: report it alone")
    best = {}
    for k, vals in grid.items():
        d = declared[k]
        if d == "low":
            best[k] = min(vals)
        elif d == "high":
            best[k] = max(vals)
        else:  # a named most-accurate value, e.g. {"precision": "double"}
            if d not in vals:
                raise ValidationError(f"knob {k!r}: include the most accurate value {d!r} in the list")
            best[k] = d
    if not (0 < confidence < 1):
        raise ValidationError(f"confidence must lie in (0, 1), got {confidence}")
    seeds = int(seeds)
    if seeds < 1:
        raise ValidationError("--seeds must be at least 1")
    if seeds > 1 and "seed" not in params:
        raise ValidationError(f"scene {scene_name!r} has no seed parameter: replicates need one")
    metrics = tuple(cls.tradeoff_metrics)
    tol = {}
    for m, t in (tolerance or {}).items():
        if m not in metrics:
            raise ValidationError(
                f"tolerance on {m!r}: not a trade-off metric of {scene_name!r}"
                f"{suggest(m, metrics)}; metrics: {', '.join(metrics)}"
            )
        tol[m] = parse_tolerance(t) if isinstance(t, str) else (("rel", float(t)) if np.isscalar(t) else tuple(t))
    mode = reference if isinstance(reference, str) else "value"
    if mode not in ("best", "extrapolate", "value"):
        raise ValidationError(f"reference must be 'best', 'extrapolate' or a number, got {reference!r}")
    if mode == "extrapolate":
        ek = next(iter(grid)) if len(grid) == 1 else None
        evals = grid[ek] if ek is not None else []
        if ek is None or declared[ek] not in ("low", "high") or statistical:
            raise ValidationError("extrapolation needs one numeric knob whose accurate end is 'low' or 'high'")
        if min(evals) <= 0:
            raise ValidationError(f"extrapolation in {ek!r} needs positive values")
    base = {**cls.presets.get(preset, {}), **(overrides or {})}
    seed0 = int(base.get("seed", params["seed"].default)) if "seed" in params else None
    # the cost axis: the scene's choice (a knob that sets the amount of work, e.g. a packing's step
    # budget, is judged by the whole run's wall time), else per simulated time unit
    cost_key = getattr(cls, "tradeoff_cost", None) or ("wall_seconds" if statistical else "wall_seconds_per_time_unit")
    points = [dict(zip(grid, combo)) for combo in itertools.product(*grid.values())]
    # a time-step knob holds the simulated time fixed: the scene's step-count parameters are scaled
    # by dt0/dt (dt0: the time step of the preset and overrides), so that a dt scan does not also
    # change how long the start equilibrates and how long the statistics run
    time_steps = (
        [k for k in getattr(cls, "tradeoff_time_steps", ()) if k in params and k not in grid]
        if ("dt" in grid and fixed_time)
        else []
    )
    dt0 = float(base.get("dt", params["dt"].default)) if time_steps else None

    def scaled_steps(point):
        if not time_steps:
            return {}
        out = {}
        for k in time_steps:  # scaled, but never below the parameter's own lower bound
            n = int(round(int(base.get(k, params[k].default)) * dt0 / float(point["dt"])))
            low = params[k].low
            out[k] = max(n, int(np.ceil(low)) if low is not None else 0)
        return out

    if out is not None:
        os.makedirs(out, exist_ok=True)
    measured = [_measured_only(r) for r in rows] if rows is not None else None
    rows = measured if measured is not None else []
    outcomes = iter(
        []
        if measured is not None
        else _run_all(
            cls,
            points,
            seeds,
            seed0,
            overrides,
            scaled_steps,
            preset,
            backend,
            out,
            progress,
            log,
            jobs,
            backend_options,
        )
    )
    for point in points if measured is None else []:
        row = {"knobs": dict(point), "label": _label(point), "seeds": seeds}
        if len(grid) == 1:
            row["knob"], row["value"] = next(iter(point.items()))
        steps = scaled_steps(point)
        if steps:
            row["steps"] = steps
        got = [next(outcomes) for _ in range(seeds)]
        failure = next((o for o in got if o.failed), None)
        runs = [o.result for o in got if not o.failed]
        if failure is not None:
            row.update(
                {
                    "failed": failure.error,
                    "failed_step": failure.failed_step,
                    "failed_quantity": failure.failed_quantity,
                    "wall_seconds_per_time_unit": None,
                    "particle_steps_per_second": None,
                }
            )
            rows.append(row)
            continue
        perfs = [r.performance.get("production", r.performance) for r in runs]
        for key in ("wall_seconds_per_time_unit", "particle_steps_per_second", "wall_seconds"):
            vals = [p.get(key) for p in perfs if p.get(key) is not None]
            row[key] = float(np.mean(vals)) if vals else None
        row["total_wall_seconds"] = float(np.mean([r.performance.get("total_wall_seconds", np.nan) for r in runs]))
        row["cost"] = row[cost_key]
        for m in metrics:
            got = [r[m] for r in runs if m in r and np.ndim(r[m].value) == 0]
            if len(got) != len(runs):
                continue
            mean, err, dof, eb, er = replicate_statistics([g.value for g in got], [g.error for g in got])
            row[m], row[m + "_error"], row[m + "_dof"] = mean, err, dof
            row["unit_" + m] = got[0].unit
            if seeds > 1:
                row[m + "_error_blocks"], row[m + "_error_replicates"] = eb, er
                row[m + "_replicates"] = [float(g.value) for g in got]
            if statistical:
                row["abs_error_" + m] = err
        rows.append(row)
    ref_label = _label(best)
    ref_row = next((r for r in rows if r["label"] == ref_label), None)
    refs, notes = {}, []
    scene_refs = dict(getattr(cls, "tradeoff_references", {}) or {})
    for m in metrics:
        if mode == "value" and reference_metric in (None, m):
            refs[m] = {"kind": "given", "value": float(reference), "error": 0.0, "dof": math.inf}
        elif m in scene_refs:
            v = scene_refs[m]
            if isinstance(v, str):
                if v not in params:
                    raise ValidationError(
                        f"scene {scene_name!r}: tradeoff_references[{m!r}] names {v!r}, "
                        f"which is not one of its parameters"
                    )
                v = base.get(v, params[v].default)
            refs[m] = {"kind": "analytic (declared by the scene)", "value": float(v), "error": 0.0, "dof": math.inf}
        elif mode == "extrapolate":
            ok = [r for r in rows if m in r and np.isfinite(r[m])]
            if len(ok) < (2 if order is not None else 3):
                notes.append(f"{m}: too few successful points to extrapolate; reference = most accurate run")
            else:
                x = np.array([r["value"] for r in ok], float)
                x = x if declared[ek] == "low" else 1 / x
                errs = np.array([r[m + "_error"] for r in ok], float)
                try:
                    fit = fit_extrapolation(x, [r[m] for r in ok], errs, order=order)
                    refs[m] = {
                        "kind": f"extrapolated to {ek} -> " + ("0" if declared[ek] == "low" else "inf"),
                        "value": fit["v0"],
                        "error": fit["v0_error"],
                        "dof": math.inf,
                        "fit": fit,
                    }
                except FrameError as exc:
                    notes.append(f"{m}: {exc}; reference = most accurate run")
        if m not in refs and ref_row is not None and m in ref_row:
            refs[m] = {
                "kind": f"most accurate run ({ref_label})",
                "value": ref_row[m],
                "error": ref_row[m + "_error"],
                "dof": ref_row[m + "_dof"],
                "is_row": True,
            }
        if m not in refs:
            notes.append(f"{m}: no reference (the most accurate run {ref_label} failed or lacks it)")
    if seeds > 1:
        for m in metrics:
            ratio = [
                r[m + "_error_replicates"] / r[m + "_error_blocks"]
                for r in rows
                if r.get(m + "_error_blocks")
                and np.isfinite(r.get(m + "_error_blocks", np.nan))
                and r[m + "_error_blocks"] > 0
                and np.isfinite(r.get(m + "_error_replicates", np.nan))
            ]
            if len(ratio) >= 2 and float(np.exp(np.mean(np.log(np.maximum(ratio, 1e-300))))) > 2:
                notes.append(
                    f"{m}: the replicate spread is {np.exp(np.mean(np.log(ratio))):.3g}× the runs' own "
                    f"(block) errors (geometric mean over the points): the block errors miss run-to-run "
                    f"scatter, so one run's error bar would understate the noise"
                )
    if time_steps:
        notes.append(
            f"every dt simulates the same time: {', '.join(time_steps)} scaled by dt0/dt from their "
            f"values at dt0 = {dt0:g} (row 'steps')"
        )
    if measured is not None:
        notes.append("re-analysed from the stored rows of an earlier report: nothing was re-run")
    if mode == "extrapolate":
        notes.append(
            "the extrapolated reference is fitted to the same runs it is compared with; that "
            "correlation is not propagated into the deviation errors"
        )
    for r in rows:
        for m, ref in refs.items():
            if m not in r:
                continue
            is_ref = ref.get("is_row") and r["label"] == ref_label
            dev = r[m] - ref["value"]
            e = r[m + "_error"] if is_ref else math.hypot(r[m + "_error"], ref["error"])
            dof = r[m + "_dof"] if is_ref else welch_dof(r[m + "_error"], r[m + "_dof"], ref["error"], ref["dof"])
            r["deviation_" + m], r["deviation_" + m + "_error"] = dev, e
            r["relative_deviation_" + m] = dev / abs(ref["value"]) if ref["value"] != 0 else None
            r["significant_" + m] = (
                None if (is_ref or not np.isfinite(e)) else bool(abs(dev) > two_sided(confidence, dof) * e)
            )
            r["upper_deviation_" + m] = abs(dev) + one_sided(confidence, dof) * e if np.isfinite(e) else None
            if ref["value"] == 0:
                r["abs_" + m] = abs(r[m])
    ok_rows = [r for r in rows if "failed" not in r]
    for m in refs:
        mask = pareto_front(
            [r.get("cost") for r in ok_rows],
            [np.nan if r.get("upper_deviation_" + m) is None else r["upper_deviation_" + m] for r in ok_rows],
        )
        for r, on in zip(ok_rows, mask):
            r["pareto_" + m] = bool(on)
    decision = None
    if tol:
        decision = _decide(rows, refs, tol, ref_row, confidence)
    doc = {
        "scene": scene_name,
        "knobs": {k: list(v) for k, v in grid.items()},
        "preset": preset,
        "overrides": dict(overrides or {}),
        "backend_options": dict(backend_options or {}),
        "seeds": seeds,
        "confidence": confidence,
        "most_accurate": best[next(iter(grid))] if len(grid) == 1 else dict(best),
        "most_accurate_label": ref_label,
        "reference_mode": mode,
        "references": {m: {k: v for k, v in ref.items() if k != "is_row"} for m, ref in refs.items()},
        "statistical": bool(statistical),
        "cost_measure": cost_key,
        "decision": decision,
        "notes": notes,
        "rows": rows,
        "versions": versions(),
    }
    if len(grid) == 1:
        doc["knob"] = next(iter(grid))
    if out is None:
        return doc
    with open(os.path.join(out, "tradeoff.json"), "w") as fh:
        json.dump(doc, fh, indent=2, default=_json_default)
    keys = sorted(
        {k for r in rows for k in r if not isinstance(r[k], (dict, list))},
        key=lambda k: (k not in ("label", "knob", "value"), k),
    )
    with open(os.path.join(out, "tradeoff.csv"), "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow(r)
    with open(os.path.join(out, "tradeoff.md"), "w") as fh:
        fh.write(markdown_table(doc))
    if not plot:
        pass
    elif statistical:
        _plot_statistical(rows, metrics, statistical[0], os.path.join(out, "tradeoff.png"))
    else:
        _plot(doc, metrics, os.path.join(out, "tradeoff.png"))
    doc["files"] = {k: os.path.join(out, "tradeoff." + k) for k in ("json", "csv", "md", "png")}
    return doc


#: row keys the analysis writes (a re-analysis starts from a row without them)
_ANALYSIS_KEYS = ("deviation_", "relative_deviation_", "significant_", "upper_deviation_", "pareto_")


def _measured_only(row: dict) -> dict:
    out = {
        k: v
        for k, v in row.items()
        if not k.startswith(_ANALYSIS_KEYS)
        and k != "within_tolerance"
        and not (k.startswith("abs_") and not k.startswith("abs_error_"))
    }
    for k in list(out):  # replicate points: the error by this version's rule
        if k.endswith("_error_replicates") and k[: -len("_replicates")] + "_blocks" in out:
            m = k[: -len("_error_replicates")]
            out[m + "_error"], out[m + "_dof"] = _point_error(
                int(out.get("seeds", 1)), float(out[m + "_error_blocks"]), float(out[k])
            )
    return out


def reanalyse(path: str, out: str | None = None, scene: str | None = None, **options) -> dict:
    """Re-analyse the report in ``path`` (a folder with ``tradeoff.json``, or the file)
    with other ``tolerance``, ``reference``, ``reference_metric``, ``confidence`` or
    ``order``, without running anything; writes into ``out`` (default: the same folder).
    ``scene``: refuse a report of another scene.

    Example: ``reanalyse("runs/tradeoff-tables/lj", tolerance={"pressure": 0.1})``."""
    f = os.path.join(path, "tradeoff.json") if os.path.isdir(path) else path
    try:
        with open(f) as fh:
            doc = json.load(fh)
    except (OSError, ValueError) as exc:
        raise ValidationError(f"cannot read the trade-off report {f!r}: {exc}") from None
    if scene is not None and doc.get("scene") != scene:
        raise ValidationError(f"{f} is a report of {doc.get('scene')!r}, not {scene!r}")
    allowed = {"tolerance", "reference", "reference_metric", "confidence", "order", "plot"}
    bad = sorted(set(options) - allowed)
    if bad:
        raise ValidationError(f"reanalyse: unknown option(s) {', '.join(bad)}; options: {', '.join(sorted(allowed))}")
    return run_tradeoff(
        doc["scene"],
        grid=doc["knobs"],
        preset=doc["preset"],
        overrides=doc["overrides"],
        backend_options=doc.get("backend_options"),
        seeds=doc["seeds"],
        out=out if out is not None else os.path.dirname(os.path.abspath(f)),
        rows=doc["rows"],
        **options,
    )


def _json_default(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, np.bool_):
        return bool(x)
    return str(x)


def _decide(rows, refs, tol, ref_row, confidence) -> dict:
    bounds = {}
    for m, (kind, x) in tol.items():
        if m not in refs:
            return {
                "tolerance": {k: list(v) for k, v in tol.items()},
                "cheapest": None,
                "reason": f"no reference for {m}",
            }
        if kind == "rel" and refs[m]["value"] == 0:
            raise ValidationError(f"tolerance on {m!r}: its reference is 0, so give an absolute tolerance (abs:VALUE)")
        bounds[m] = x * abs(refs[m]["value"]) if kind == "rel" else x
    qualifying = []
    for r in rows:
        if "failed" in r or r.get("cost") is None:
            r["within_tolerance"] = False
            continue
        ups = [r.get("upper_deviation_" + m) for m in bounds]
        r["within_tolerance"] = all(u is not None and u <= bounds[m] for u, m in zip(ups, bounds))
        if r["within_tolerance"]:
            qualifying.append(r)
    base_cost = ref_row.get("cost") if ref_row is not None and "failed" not in ref_row else None
    doc = {
        "tolerance": {m: {"kind": k, "value": x, "bound": bounds[m]} for m, (k, x) in tol.items()},
        "confidence": confidence,
        "qualifying": [r["label"] for r in qualifying],
        "most_accurate_cost": base_cost,
    }
    if not qualifying:
        loose = [
            r["label"]
            for r in rows
            if "failed" not in r
            and all(r.get("upper_deviation_" + m) is not None and abs(r["deviation_" + m]) <= bounds[m] for m in bounds)
        ]
        doc.update(
            {
                "cheapest": None,
                "reason": (
                    "no setting's upper confidence bound lies within the tolerance; the error bars are too large to "
                    "decide (run longer or more seeds): " + ", ".join(loose)
                )
                if loose
                else "no setting lies within the tolerance",
            }
        )
        return doc
    pick = min(qualifying, key=lambda r: r["cost"])
    doc.update({"cheapest": pick["label"], "cheapest_knobs": pick["knobs"], "cost": pick["cost"]})
    if base_cost:
        doc.update({"speedup": base_cost / pick["cost"], "cost_saved_fraction": 1 - pick["cost"] / base_cost})
    return doc


COST_NAMES = {
    "wall_seconds_per_time_unit": "cost [wall s / time unit]",
    "wall_seconds": "production wall [s]",
    "total_wall_seconds": "cost [wall s per run]",
}


def _fmt(x, e=None) -> str:
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "–"
    if e is None or not np.isfinite(e):
        return f"{x:.4g}"
    return f"{x:.4g} ± {e:.2g}"


def markdown_table(doc: dict) -> str:
    """The report as a Markdown table with the reference and the decision beneath."""
    rows = doc["rows"]
    metrics = [m for m in doc["references"]] or []
    knobs = list(doc["knobs"])
    cost_name = COST_NAMES.get(doc["cost_measure"], doc["cost_measure"])
    ref_cost = next(
        (r.get("cost") for r in rows if r["label"] == doc["most_accurate_label"] and "failed" not in r), None
    )
    head = (
        knobs
        + [cost_name, "× cheaper"]
        + [f"{m} [{next((r['unit_' + m] for r in rows if 'unit_' + m in r), '')}]" for m in metrics]
        + [f"Δ{m}" for m in metrics]
    )
    if doc.get("decision"):
        head.append("within tolerance")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [str(r["knobs"][k]) for k in knobs]
        if "failed" in r:
            cells += [f"failed: {r['failed'][:80]}"] + [""] * (len(head) - len(cells) - 1)
        else:
            cells.append(_fmt(r.get("cost")))
            cells.append(f"{ref_cost / r['cost']:.3g}" if ref_cost and r.get("cost") else "–")
            cells += [_fmt(r.get(m), r.get(m + "_error")) for m in metrics]
            for m in metrics:
                s = _fmt(r.get("deviation_" + m), r.get("deviation_" + m + "_error"))
                cells.append(s + (" *" if r.get("significant_" + m) else ""))
            if doc.get("decision"):
                cells.append("yes" if r.get("within_tolerance") else "no")
        lines.append("| " + " | ".join(cells) + " |")
    seeds = doc["seeds"]
    out = "\n".join(lines) + "\n\n"
    out += (
        f"Scene `{doc['scene']}`, preset `{doc['preset']}`"
        + (f", overrides {json.dumps(doc['overrides'])}" if doc["overrides"] else "")
        + f"; {seeds} seed(s) per point; errors are one standard error; * = deviation significant at "
        f"{100 * doc['confidence']:.0f} % (two-sided).\n"
    )
    for m, ref in doc["references"].items():
        fit = ref.get("fit")
        extra = (
            (
                f" (fit v0 + a·x^p: p = {fit['p']:.3g}"
                + ("" if fit["order_fixed"] else f" ± {fit['p_error']:.2g}")
                + f", χ² = {fit['chi2']:.3g} for {fit['dof']} dof)"
            )
            if fit
            else ""
        )
        out += f"- reference of {m}: {ref['kind']}: {_fmt(ref['value'], ref['error'])}{extra}\n"
    for n in doc["notes"]:
        out += f"- note: {n}\n"
    d = doc.get("decision")
    if d:
        tl = ", ".join(
            f"|Δ{m}| ≤ {t['bound']:.3g}" + (f" ({100 * t['value']:.3g} %)" if t["kind"] == "rel" else "")
            for m, t in d["tolerance"].items()
        )
        if d.get("cheapest"):
            sv = (
                (
                    f", {d['speedup']:.3g}× cheaper than the most accurate setting ({100 * d['cost_saved_fraction']:.0f} % "
                    f"of its cost saved)"
                )
                if d.get("speedup")
                else ""
            )
            out += (
                f"\n**Decision** ({tl} at {100 * doc['confidence']:.0f} %): cheapest setting `{d['cheapest']}`{sv}.\n"
            )
        else:
            out += f"\n**Decision** ({tl} at {100 * doc['confidence']:.0f} %): none — {d['reason']}.\n"
    return out


def _plot(doc, metrics, path):
    """Value ± error against cost (log cost, linear value) per metric; the deviation's upper bound and the
    Pareto front beneath; failed points listed."""
    plt = pyplot()

    rows, refs = doc["rows"], doc["references"]
    ms = [m for m in metrics if m in refs]
    n = max(1, len(ms))
    fig, axes = plt.subplots(2, n, figsize=(4.2 * n, 6.4), squeeze=False)
    ok = [r for r in rows if "failed" not in r and r.get("cost")]
    failed = [r for r in rows if "failed" in r]
    conf = doc["confidence"]
    for j, m in enumerate(ms):
        ax, bx = axes[0, j], axes[1, j]
        pts = [r for r in ok if m in r]
        c = np.array([r["cost"] for r in pts], float)
        v = np.array([r[m] for r in pts], float)
        e = np.array([r[m + "_error"] for r in pts], float)
        sig = np.array([bool(r.get("significant_" + m)) for r in pts])
        ref = refs[m]
        zr = two_sided(conf, ref["dof"]) * ref["error"] if np.isfinite(ref["error"]) else 0.0
        ax.axhspan(ref["value"] - zr, ref["value"] + zr, color="0.85", lw=0)
        ax.axhline(ref["value"], color="0.4", lw=0.8, label="reference")
        d = (doc.get("decision") or {}).get("tolerance", {}).get(m)
        if d:
            for s in (-1, 1):
                ax.axhline(ref["value"] + s * d["bound"], color="tab:green", ls="--", lw=0.8)
        for mask, col, lab in ((~sig, "tab:blue", "not significant"), (sig, "tab:red", "significant")):
            if mask.any():
                ax.errorbar(
                    c[mask], v[mask], yerr=np.nan_to_num(e[mask]), fmt="o", color=col, ms=4, capsize=2, label=lab
                )
        for ci, vi, r in zip(c, v, pts):
            ax.annotate(r["label"], (ci, vi), fontsize=6, xytext=(3, 3), textcoords="offset points")
        ax.set_xscale("log")
        ax.set_ylabel(f"{m} [{pts[0].get('unit_' + m, '') if pts else ''}]")
        ax.legend(fontsize=6)
        up = np.array([np.nan if r.get("upper_deviation_" + m) is None else r["upper_deviation_" + m] for r in pts])
        dv = np.array([abs(r.get("deviation_" + m, np.nan)) for r in pts])
        de = np.array([r.get("deviation_" + m + "_error", np.nan) for r in pts])
        bx.errorbar(c, dv, yerr=np.nan_to_num(de), fmt="o", color="tab:blue", ms=4, capsize=2, label="|Δ| ± error")
        bx.plot(c, up, "v", color="0.5", ms=3, label=f"upper bound ({100 * conf:.0f} %)")
        front = np.array([bool(r.get("pareto_" + m)) for r in pts])
        if front.any():
            o = np.argsort(c[front])
            bx.step(c[front][o], up[front][o], where="post", color="tab:orange", lw=1, label="Pareto front")
        if d:
            bx.axhline(d["bound"], color="tab:green", ls="--", lw=0.8, label="tolerance")
        bx.set_xscale("log")
        bx.set_ylim(bottom=0)
        bx.set_xlabel(COST_NAMES.get(doc["cost_measure"], doc["cost_measure"]))
        bx.set_ylabel(f"|Δ{m}|")
        bx.legend(fontsize=6)
    if failed:
        fig.text(
            0.01,
            0.005,
            "failed: " + "; ".join(f"{r['label']} ({r['failed'][:60]})" for r in failed),
            fontsize=6,
            color="tab:red",
        )
    fig.tight_layout(rect=(0, 0.03 if failed else 0, 1, 1))
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _plot_statistical(rows, metrics, knob, path):
    """Error bar of each metric against the production wall time, with a 1/√t guide."""
    plt = pyplot()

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
    write_figure(fig, path)
