"""Is MDPD slower than it was? Two source trees of frame timed side by side in one run
on one machine (issue 33 item 6: tell a regression from a different processor).

Each tree (a git worktree: its ``src`` and every ``plugins/*/src``, ahead of the installed ones) runs the same
engine-level job in its own subprocess: the thesis' slab of ``bench_mdpd.py`` (10 x 10
x 40, 12 000 particles, Lucy kernel, LAMMPS' force weight, δt = 0.01, skin 0.3),
equilibrated by that tree from the same seed, then 50 warm-up and ``--steps`` timed
steps, at 1 and 2 numba threads. The trees alternate ``--repeats`` times, so that a
load change on a shared machine shows as spread rather than as a difference.

Run:  .venv/bin/python bench/bench_mdpd_commits.py --tree new=. --tree old=/work/wt-old \
          [--steps 200] [--repeats 3] [--out bench/results/mdpd_commits.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time

JOB = r"""
import importlib.metadata, json, os, sys, time
import pluggy

ROOT = os.environ["FRAME_TREE_ROOT"]

def _load_eps(self, group, name=None):
    # the installed entry points belong to the newest tree: only the plugins whose
    # module comes from the timed tree are registered (an older tree's registry
    # cannot call a newer plugin's hooks)
    n = 0
    for dist in importlib.metadata.distributions():
        for ep in dist.entry_points:
            if ep.group != group or (name is not None and ep.name != name) or self.get_plugin(ep.name):
                continue
            try:
                mod = ep.load()
            except ImportError:
                continue
            if os.path.abspath(getattr(mod, "__file__", "") or "").startswith(ROOT):
                self.register(mod, name=ep.name)
                n += 1
    return n

pluggy.PluginManager.load_setuptools_entrypoints = _load_eps
import numpy as np
import frame
from frame_mdpd import DPDVelocityVerlet, mdpd_term
threads, steps = int(sys.argv[1]), int(sys.argv[2])
TERM = dict(kernel="lucy", force_weight="lammps")
L = np.array([10.0, 10.0, 40.0]); n = 12000
rng = np.random.default_rng(12345)
pos = np.column_stack([rng.random(n) * 10, rng.random(n) * 10, 10 + rng.random(n) * 20])
s = frame.System(pos, frame.Box(L), velocities=frame.maxwell_boltzmann(np.ones(n), 1.0, 12345), units="dpd")
ff = frame.ForceField([mdpd_term(**TERM)])
sim = frame.Simulation(s, ff, DPDVelocityVerlet(dt=0.0025, gamma=18.0, seed=1),
                       backend=frame.NumbaBackend(skin=0.3, threads=threads))
sim.run(100)
sim = frame.Simulation(sim.to_system(), ff, DPDVelocityVerlet(dt=0.01, gamma=18.0, seed=2),
                       backend=frame.NumbaBackend(skin=0.3, threads=threads))
sim.run(300)
sim = frame.Simulation(sim.to_system(), ff, DPDVelocityVerlet(dt=0.01, gamma=18.0, seed=3),
                       backend=frame.NumbaBackend(skin=0.3, threads=threads))
sim.run(50)
t0 = time.perf_counter()
sim.run(steps)
dt = time.perf_counter() - t0
import frame_mdpd
print(json.dumps({"threads": threads, "steps": steps, "n": n, "seconds": dt, "frame_file": frame.__file__, "frame_mdpd_file": frame_mdpd.__file__,
                  "particle_steps_per_second": n * steps / dt}))
"""


def run_tree(root, threads, steps):
    """One timed job of the tree at ``root`` in a fresh interpreter."""
    root = os.path.abspath(root)
    env = dict(os.environ)
    plugins = sorted(os.path.join(root, "plugins", d, "src") for d in os.listdir(os.path.join(root, "plugins")))
    env["PYTHONPATH"] = os.pathsep.join([os.path.join(root, "src"), *plugins])  # every plugin of that tree
    env.setdefault("OMP_WAIT_POLICY", "passive")
    env["FRAME_TREE_ROOT"] = root + os.sep
    out = subprocess.run([sys.executable, "-c", JOB, str(threads), str(steps)], env=env, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"tree {root}: the job failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def commit_of(root):
    try:
        return subprocess.run(
            ["git", "-C", root, "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tree", action="append", required=True, help="label=path of a source tree")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    trees = dict(t.split("=", 1) for t in a.tree)
    rows = []
    t_start = time.time()
    for rep in range(a.repeats):
        for th in map(int, a.threads.split(",")):
            for label, root in trees.items():
                r = run_tree(root, th, a.steps)
                r.update({"tree": label, "commit": commit_of(root), "repeat": rep})
                rows.append(r)
                print(json.dumps(r), flush=True)
    summary = {}
    for th in map(int, a.threads.split(",")):
        per = {}
        for label in trees:
            v = [r["particle_steps_per_second"] for r in rows if r["tree"] == label and r["threads"] == th]
            per[label] = {"best": max(v), "median": sorted(v)[len(v) // 2], "all": v}
        summary[f"{th}_threads"] = per
    doc = {
        "benchmark": "frame MDPD engine, two source trees side by side (12 000-particle slab, Lucy, skin 0.3)",
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "load_average_at_start": os.getloadavg()},
        "trees": {k: {"path": v, "commit": commit_of(v)} for k, v in trees.items()},
        "rows": rows,
        "summary": summary,
        "wall_seconds": time.time() - t_start,
    }
    text = json.dumps(doc, indent=1)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text + "\n")
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
