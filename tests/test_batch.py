"""The many-run driver (frame.batch) under frame sweep and frame tradeoff: finished points
are reused, interrupted ones resumed, failed ones kept as failed rows, and a study that
was stopped half-way and started again runs only the missing points, to the same
numbers as an uninterrupted study."""

from __future__ import annotations

import json
import os
import shutil

import pytest

import frame
from frame.batch import Point, run_points
from frame.cli import main
from frame.sweep import run_sweep
from frame.testing import interrupt_after

TINY = {"n_cells": 3, "n_equil": 20, "n_steps": 300, "sample_every": 10, "frame_every": 100}
VALUES = [0.9, 1.0, 1.1]


def _sweep(out, **kw):
    return run_sweep(["lj.fluid"], "kT", VALUES, overrides=TINY, out=str(out), metrics=["pressure"], **kw)


def test_a_sweep_stopped_half_way_runs_only_the_missing_points(tmp_path):
    full = _sweep(tmp_path / "full")
    assert [r["run"] for r in full["rows"]] == ["ran"] * 3
    # the same study stopped in its second point (an interrupt), the third never started
    part = tmp_path / "part"
    shutil.copytree(tmp_path / "full", part)
    second = part / "lj.fluid-kT=1.0"
    third = part / "lj.fluid-kT=1.1"
    shutil.rmtree(second)
    shutil.rmtree(third)
    first_summary = (part / "lj.fluid-kT=0.9" / "summary.json").stat().st_mtime_ns
    with pytest.raises(frame.RunInterrupted):
        with interrupt_after("NVE", 150):
            frame.scene("lj.fluid", kT=1.0, **TINY).run(out=str(second), progress=False)
    assert json.load(open(second / "summary.json"))["status"] == "interrupted"
    again = _sweep(part)
    assert [r["run"] for r in again["rows"]] == ["reused", "resumed", "ran"]
    assert (part / "lj.fluid-kT=0.9" / "summary.json").stat().st_mtime_ns == first_summary  # not run again
    for a, b in zip(full["rows"], again["rows"]):
        assert a["pressure"] == b["pressure"] and a["pressure_error"] == b["pressure_error"]


def test_a_failed_point_is_a_row_and_is_not_rerun(tmp_path, capsys):
    pts = [
        Point("lj.fluid", {**TINY, "dt": 0.005}, str(tmp_path / "ok")),
        Point("lj.fluid", {**TINY, "dt": 0.2, "n_equil": 0}, str(tmp_path / "blows-up")),
    ]
    first = run_points(pts)
    assert [o.how for o in first] == ["ran", "failed"]
    assert "step" in first[1].error or "NaN" in first[1].error or "non-finite" in first[1].error
    again = run_points(pts)
    assert [o.how for o in again] == ["reused", "failed"] and "not rerun" in again[1].error
    assert [o.how for o in run_points(pts, retry_failed=True)] == ["reused", "failed"]


def test_another_set_up_in_a_point_folder_is_replaced_not_reused(tmp_path):
    p = Point("lj.fluid", dict(TINY), str(tmp_path / "pt"))
    assert run_points([p])[0].how == "ran"
    q = Point("lj.fluid", {**TINY, "kT": 1.3}, p.folder)
    assert run_points([q])[0].how == "ran"  # other parameters: run again, never reused
    assert json.load(open(os.path.join(p.folder, "run.json")))["parameters"]["kT"] == 1.3


def test_a_bad_value_anywhere_is_refused_before_the_first_point_runs(tmp_path, capsys):
    rc = main(["tradeoff", "lj.fluid", "--knob", "dt=0.005,-1", "--out", str(tmp_path / "t"), "--quiet"])
    assert rc == 2
    assert "dt must be >" in capsys.readouterr().err
    assert not any(os.scandir(tmp_path / "t")) if (tmp_path / "t").exists() else True


def test_jobs_run_points_side_by_side_to_the_same_numbers(tmp_path):
    serial = _sweep(tmp_path / "serial")
    parallel = _sweep(tmp_path / "parallel", jobs=2)
    assert [r["run"] for r in parallel["rows"]] == ["ran"] * 3
    for a, b in zip(serial["rows"], parallel["rows"]):
        # numba forces do not depend on the thread count: the same trajectory, the same numbers
        assert a["pressure"] == b["pressure"]
    engines = json.load(open(tmp_path / "parallel" / "lj.fluid-kT=1.0" / "summary.json"))["provenance"]["engines"]
    assert all(e["threads"] == frame.batch.thread_share(2) for e in engines)
