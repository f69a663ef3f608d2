"""Many runs of scenes, each point a run folder: the one driver under ``frame sweep``,
``frame tradeoff`` and series such as frame-mdpd's θ_D(Ca).

A :class:`Point` is a scene with its preset, parameters and backend, and the folder
it runs in. :func:`run_points` runs a list of them with one rule for every point:

- **reused**: the folder holds a complete run of the same scene, preset,
  parameters and backend (its ``run.json`` and ``summary.json``): the results are
  read from its ``summary.json``, nothing runs;
- **resumed**: the folder holds an interrupted run of the same set-up (a run
  record, checkpoints, status ``interrupted``): it continues from its checkpoints;
- **failed**: the folder holds a run of the same set-up that stopped with an
  error: the failure is reported again, not rerun (``retry_failed=True`` reruns it);
- **ran**: anything else: a fresh run (a folder holding another set-up is
  replaced through ``--overwrite``'s rules: only files frame wrote).

A point whose run stops with a :class:`frame.SimulationError`, a
:class:`frame.ValidationError` or a scene's own RuntimeError (an unstable time
step, a bad combination, a meniscus that detached) becomes a failed outcome; the
others go on. An interrupt (Ctrl-C, SIGTERM) stops the study: started again, it
resumes the interrupted point and runs the rest. ``jobs > 1`` runs points side by side in
worker processes, each backend given ``threads = cores // jobs`` where it takes
that option, so the points do not oversubscribe the machine.

Example
-------
>>> import frame
>>> pts = [Point("lj.fluid", {"n_cells": 3, "n_equil": 10, "n_steps": 40, "kT": kT}, f"pts/kT={kT}")
...        for kT in (1.0, 1.2)]
>>> [o.how for o in run_points(pts)]
['ran', 'ran']
>>> [o.how for o in run_points(pts)]                 # finished points are not run again
['reused', 'reused']
>>> run_points(pts)[0].result["temperature"].unit
'epsilon/k_B'
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field

from .errors import SimulationError, ValidationError
from .observables import Result


@dataclass
class Point:
    """One run of a many-run study: ``scene`` at ``params`` (over its ``preset``) in ``folder``
    (None: a run that writes nothing, so nothing is reused either)."""

    scene: str
    params: dict
    folder: str
    preset: str = "default"
    backend: str | None = None
    backend_options: dict = field(default_factory=dict)


@dataclass
class Outcome:
    """How a point ended: ``how`` is ``ran``, ``resumed``, ``reused`` or ``failed``;
    ``result`` the :class:`frame.SceneResult` (None when failed), ``error`` the message."""

    point: Point
    how: str
    result: object = None
    error: str | None = None
    failed_step: int | None = None
    failed_quantity: str | None = None

    @property
    def failed(self) -> bool:
        return self.how == "failed"


def _jsonish(d: dict) -> dict:
    return json.loads(json.dumps(dict(d), default=str))


def _read(path: str):
    try:
        with open(path) as fh:
            doc = json.load(fh)
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) else None


def folder_state(point: Point, scene) -> str:
    """What ``point.folder`` holds for this set-up: ``complete``, ``interrupted``,
    ``failed``, ``other`` (another set-up or not a frame run) or ``empty``."""
    if not os.path.isdir(point.folder) or not os.listdir(point.folder):
        return "empty"
    rec = _read(os.path.join(point.folder, "run.json"))
    summary = _read(os.path.join(point.folder, "summary.json"))
    if rec is None or summary is None:
        return "other"
    backend = scene.backend if isinstance(scene.backend, (str, type(None))) else repr(scene.backend)
    same = (
        rec.get("scene") == scene.name
        and rec.get("preset", "default") == scene.preset
        and rec.get("parameters") == _jsonish(scene.params)
        and str(rec.get("backend")) == str(backend)
        and dict(rec.get("backend_options") or {}) == _jsonish(scene.backend_options)
    )
    if not same:
        return "other"
    status = summary.get("status")
    return status if status in ("complete", "interrupted", "failed") else "other"


def load_result(folder: str):
    """The :class:`frame.SceneResult` of a complete run, read from its ``summary.json``
    (scalar results with value, error and unit; performance; files)."""
    from .scene import SceneResult

    doc = _read(os.path.join(folder, "summary.json")) or {}
    results = {
        k: Result(
            float("nan") if r.get("value") is None else r["value"],
            r.get("error"),
            r.get("unit", ""),
            r.get("doc", ""),
        )
        for k, r in (doc.get("results") or {}).items()
    }
    files = {k: os.path.join(folder, v) for k, v in (doc.get("files") or {}).items()}
    return SceneResult(
        doc.get("scene"), results, dict(doc.get("parameters") or {}), files, doc.get("performance") or {}
    )


def check_points(points) -> None:
    """Build every point's scene (parameters, preset, backend options) before any runs:
    a bad value anywhere in the study is refused before the first point starts."""
    from .scene import scene as make_scene

    for p in points:
        try:
            make_scene(p.scene, preset=p.preset, backend=p.backend, backend_options=p.backend_options, **p.params)
        except ValidationError as exc:
            raise ValidationError(f"{p.folder or p.scene}: {exc}") from None


def run_point(point: Point, progress: bool = False, retry_failed: bool = False) -> Outcome:
    """Run, resume or reuse one point (see the module doc)."""
    from .scene import scene as make_scene

    sc = make_scene(
        point.scene, preset=point.preset, backend=point.backend, backend_options=point.backend_options, **point.params
    )
    state = "empty" if point.folder is None else folder_state(point, sc)
    if state == "complete":
        return Outcome(point, "reused", load_result(point.folder))
    if state == "failed" and not retry_failed:
        note = (_read(os.path.join(point.folder, "summary.json")) or {}).get("note", "failed")
        return Outcome(point, "failed", error=f"{note} (an earlier run; not rerun)")
    resume = state == "interrupted" and os.path.isdir(os.path.join(point.folder, "checkpoints"))
    try:
        res = sc.run(out=point.folder, progress=progress, resume=resume, overwrite=not resume and state != "empty")
    except (SimulationError, ValidationError, RuntimeError) as exc:  # a scene's own stop (RuntimeError) too
        return Outcome(
            point,
            "failed",
            error=str(exc),
            failed_step=getattr(exc, "step", None),
            failed_quantity=getattr(exc, "quantity", None),
        )
    return Outcome(point, "resumed" if resume else "ran", res)


def _worker(args):
    point, progress, retry_failed = args
    out = run_point(point, progress, retry_failed)
    if out.result is not None:  # a SceneResult from a fresh run: keep what crosses a process cleanly
        out.result = load_result(point.folder)
    return out


def thread_share(jobs: int) -> int:
    """Threads per point when ``jobs`` points run side by side on this machine."""
    return max(1, (os.cpu_count() or 1) // max(1, int(jobs)))


def run_points(points, jobs: int = 1, progress: bool = False, log=None, retry_failed: bool = False) -> list:
    """Run every point (see the module doc); returns their :class:`Outcome` in order.
    ``log``: a text stream that gets one line per point as it ends."""
    points = list(points)
    folders = [os.path.abspath(p.folder) for p in points if p.folder is not None]
    if len(set(folders)) != len(folders):
        raise ValidationError("two points of one study share a run folder")
    jobs = int(jobs)
    if jobs < 1:
        raise ValidationError(f"jobs must be >= 1, got {jobs}")
    check_points(points)
    if jobs == 1 or len(points) < 2:
        outcomes = []
        for k, p in enumerate(points):
            outcomes.append(run_point(p, progress and jobs == 1, retry_failed))
            _log(log, k, len(points), outcomes[-1])
        return outcomes
    return _run_parallel(points, jobs, log, retry_failed)


def _run_parallel(points, jobs, log, retry_failed):
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    from .registry import get_registry
    from .simulation import backend_options as accepted

    share = thread_share(jobs)
    todo = []
    for p in points:
        cls = get_registry().backend(p.backend or get_registry().scene(p.scene).default_backend)
        opts = dict(p.backend_options)
        if "threads" in accepted(cls) and "threads" not in opts:
            opts["threads"] = share
        todo.append(Point(p.scene, dict(p.params), p.folder, p.preset, p.backend, opts))
    outcomes = [None] * len(points)
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
        futures = {pool.submit(_worker, (p, False, retry_failed)): k for k, p in enumerate(todo)}
        done = 0
        for fut in as_completed(futures):
            k = futures[fut]
            outcomes[k] = fut.result()
            outcomes[k].point = points[k]
            _log(log, done, len(points), outcomes[k])
            done += 1
    return outcomes


def _log(log, k, n, outcome) -> None:
    if log is None:
        return
    tail = f": {outcome.error}" if outcome.failed else ""
    wall = ""
    if outcome.result is not None and outcome.how != "reused":
        tw = outcome.result.performance.get("total_wall_seconds")
        wall = f" in {tw:.1f} s" if tw is not None else ""
    where = outcome.point.folder or f"{outcome.point.scene} {outcome.point.params}"
    print(f"[{k + 1}/{n}] {where}: {outcome.how}{wall}{tail}", file=log, flush=True)
