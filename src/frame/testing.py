"""Helpers for tests of frame and its plugins (like ``numpy.testing``).

Example
-------
>>> import frame
>>> from frame.testing import interrupt_after, same_results
>>> sc = frame.scene("lj.fluid", n_cells=3, n_equil=100, n_steps=300)
>>> import tempfile, os
>>> d = tempfile.mkdtemp()
>>> with interrupt_after("NVE", 150):
...     try:
...         sc.run(out=os.path.join(d, "r"), progress=False)
...     except frame.RunInterrupted as exc:
...         print("interrupted at step", exc.step)
interrupted at step 250
"""

from __future__ import annotations

import os
import signal
from contextlib import contextmanager

import numpy as np

#: results that measure the machine, not the physics
TIMING_RESULTS = ("particle_steps_per_second",)


@contextmanager
def interrupt_after(label: str, steps: int, signum=signal.SIGINT):
    """Send ``signum`` to this process once the first Simulation whose label
    contains ``label`` has done more than ``steps`` steps (checked before each
    chunk of the run loop), as a user's Ctrl-C would. Works under
    :meth:`frame.Scene.run`, which turns the signal into a checkpoint and
    :class:`frame.runctl.RunInterrupted`."""
    from .simulation import Simulation

    real = Simulation._advance_steps
    state = {"sent": False}

    def patched(self, n_steps):
        if not state["sent"] and label in self.label:
            k = self._counters()[0]
            if k + n_steps > steps:
                # run up to the threshold, then signal: the loop sees it before the next chunk
                first = max(0, steps - k)
                real(self, first)
                state["sent"] = True
                os.kill(os.getpid(), signum)
                return real(self, n_steps - first)
        return real(self, n_steps)

    Simulation._advance_steps = patched
    try:
        yield state
    finally:
        Simulation._advance_steps = real


def same_results(a, b, skip=TIMING_RESULTS) -> None:
    """Assert two SceneResults hold bit-identical results (arrays included),
    apart from the machine-timing ones."""
    assert set(a.results) == set(b.results), set(a.results) ^ set(b.results)
    for k in a.results:
        if k in skip:
            continue
        ra, rb = a.results[k], b.results[k]
        np.testing.assert_array_equal(np.asarray(ra.value), np.asarray(rb.value), err_msg=k)
        if ra.error is not None or rb.error is not None:
            np.testing.assert_array_equal(
                np.asarray(ra.error, dtype=float), np.asarray(rb.error, dtype=float), err_msg=k
            )


def same_h5(a, b) -> None:
    """Assert two HDF5 files (trajectories) hold the same datasets, bit for bit."""
    import h5py

    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        na, nb = [], []
        fa.visit(lambda n: na.append(n) if isinstance(fa[n], h5py.Dataset) else None)
        fb.visit(lambda n: nb.append(n) if isinstance(fb[n], h5py.Dataset) else None)
        assert sorted(na) == sorted(nb), set(na) ^ set(nb)
        for n in na:
            np.testing.assert_array_equal(fa[n][()], fb[n][()], err_msg=n)


def assert_resumes_exactly(
    name: str, params: dict, label: str, steps: int, tmp_path, reference=None, backend_options=None
):
    """Run scene ``name`` with ``params`` (and ``backend_options``) uninterrupted (or take
    ``reference``: (SceneResult, out folder)), then again interrupted by SIGINT after
    ``steps`` steps of the simulation labelled ``label``, resume it, and assert results
    and trajectory equal bit for bit. Returns the reference for reuse."""
    import pytest

    from .runctl import RunInterrupted
    from .scene import scene

    if reference is None:
        out_a = os.path.join(str(tmp_path), "uninterrupted")
        reference = (scene(name, backend_options=backend_options, **params).run(out=out_a, progress=False), out_a)
    a, out_a = reference
    out = os.path.join(str(tmp_path), f"interrupted-{label}-{steps}")
    with interrupt_after(label, steps), pytest.raises(RunInterrupted):
        scene(name, backend_options=backend_options, **params).run(out=out, progress=False)
    b = scene(name, backend_options=backend_options, **params).run(out=out, progress=False, resume=True)
    same_results(a, b)
    traj = os.path.join(out_a, "trajectory.h5")
    if os.path.exists(traj):
        same_h5(traj, os.path.join(out, "trajectory.h5"))
    return reference


def check_reanalysis(out) -> None:
    """Assert that ``frame analyse`` of the finished staged run in ``out`` reproduces its
    ``summary.json`` results exactly (the registry's test, for a scene whose smoke run is
    too long to run twice: its own test runs it once and calls this)."""
    import json

    from .scene import analyse_run

    again = analyse_run(str(out))
    with open(again.files["summary"]) as fh:
        new = json.load(fh)["results"]
    with open(os.path.join(str(out), "summary.json")) as fh:
        old = json.load(fh)["results"]
    assert new == old, sorted(k for k in set(new) | set(old) if new.get(k) != old.get(k))


_PEAK_CHILD = """
import gc, json, os, sys, tempfile
import frame
frame.get_registry()
name, preset, kw = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
sc = frame.scene(name, preset=preset, **kw)
est = sc.estimated_memory()
gc.collect()
with open("/proc/self/statm") as fh:
    before = int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
with tempfile.TemporaryDirectory() as d:
    sc.run(out=os.path.join(d, "run"), progress=False)
# VmHWM: this process' own peak (ru_maxrss keeps the parent's peak across exec on Linux:
# under a big pytest worker every run read +800 MiB)
with open("/proc/self/status") as fh:
    peak = next(int(line.split()[1]) * 1024 for line in fh if line.startswith("VmHWM:"))
print(json.dumps({"rss_before": before, "peak_rss": peak, "increase": peak - before, "estimate": est}))
"""


def peak_rss_increase(name: str, overrides: dict | None = None, preset: str = "default", timeout: float = 600) -> dict:
    """Run scene ``name`` (with ``overrides``, writing into a temporary folder) in a fresh
    Python process and measure its memory: ``rss_before`` (resident bytes after import and
    construction), ``peak_rss`` (the process' own peak resident size, VmHWM, bytes),
    ``increase`` (peak minus before: what the run itself added, an upper bound of it), and
    the scene's ``estimate`` (:meth:`frame.Scene.estimated_memory`). Linux (``/proc``)."""
    import json
    import subprocess
    import sys

    args = [sys.executable, "-c", _PEAK_CHILD, name, preset, json.dumps(overrides or {})]
    done = subprocess.run(args, capture_output=True, text=True, timeout=timeout, env=dict(os.environ))
    if done.returncode != 0:
        raise RuntimeError(f"{name} failed in the measuring process: {done.stderr.strip()[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])
