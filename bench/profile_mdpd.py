"""Where an MDPD step goes (issue 33 item 6): the split of frame's cost on the thesis'
slab (10 x 10 x 40, 12 000 particles, Lucy kernel, LAMMPS' force weight, δt = 0.01,
skin 0.3, one numba thread), engine level and scene level, in one run.

Engine level, by difference (``--steps`` timed steps after 50 warm-up, each variant from
the same equilibrated state):
  - the production step (DPD thermostat in the pair loop, uniform noise, no virial);
  - without the thermostat (γ = 0: no dissipative force, no random numbers);
  - Gaussian noise instead of uniform;
  - the per-particle virial on every step (what an observable that asks for it costs).
Per kernel (cProfile of the production variant): density pass, force pass, list
builds, the rest.
Scene level: ``mdpd.slab --preset paper`` (its observables: Thermo, pressure tensor,
binned and Irving–Kirkwood profiles, test area, frames) for ``--scene-steps`` steps
under cProfile: the engine's share and the sampling's.

Run:  .venv/bin/python bench/profile_mdpd.py [--steps 300] [--scene-steps 2000] [--out bench/results/mdpd_profile.json]
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import platform
import pstats
import subprocess
import sys
import tempfile
import time

os.environ.setdefault("OMP_WAIT_POLICY", "passive")

import numpy as np  # noqa: E402

import frame  # noqa: E402
from frame_mdpd import DPDVelocityVerlet, mdpd_term  # noqa: E402

TERM = dict(kernel="lucy", force_weight="lammps")
KERNELS = {
    "density pass": "density_half_ser",
    "force pass": "force_half_ser",
    "list builds": "_scan_half",
    "integrator (mvv halves)": "mvv_first",
}


def slab_state():
    n = 12000
    rng = np.random.default_rng(12345)
    pos = np.column_stack([rng.random(n) * 10, rng.random(n) * 10, 10 + rng.random(n) * 20])
    s = frame.System(
        pos, frame.Box([10.0, 10.0, 40.0]), velocities=frame.maxwell_boltzmann(np.ones(n), 1.0, 1), units="dpd"
    )
    ff = frame.ForceField([mdpd_term(**TERM)])
    for dt, steps in ((0.0025, 100), (0.01, 900)):
        sim = frame.Simulation(
            s, ff, DPDVelocityVerlet(dt=dt, gamma=18.0, seed=2), backend=frame.NumbaBackend(threads=1)
        )
        sim.run(steps)
        s = sim.to_system()
    s.step, s.time = 0, 0.0
    return s


def timed(s, steps, gamma=18.0, noise="uniform", virial=False, profile=None):
    """Seconds per step of one variant; with ``profile`` a cProfile.Profile of the timed steps."""
    ff = frame.ForceField([mdpd_term(**TERM)])
    sim = frame.Simulation(
        s,
        ff,
        DPDVelocityVerlet(dt=0.01, gamma=gamma, seed=3, noise=noise),
        backend=frame.NumbaBackend(skin=0.3, threads=1),
    )
    sim.run(50)
    eng = sim.engine
    t0 = time.perf_counter()
    if profile is not None:
        profile.enable()
    if virial:
        for _ in range(steps):
            eng.advance(1, need={"virial"})
    else:
        sim.run(steps)
    if profile is not None:
        profile.disable()
    return (time.perf_counter() - t0) / steps


def cumulative(stats, name):
    return sum(v[3] for k, v in stats.stats.items() if k[2] == name)


def scene_profile(steps):
    """cProfile of ``frame run mdpd.slab --preset paper`` for ``steps`` production steps."""
    with tempfile.TemporaryDirectory() as tmp:
        prof = os.path.join(tmp, "slab.prof")
        cmd = [sys.executable, "-m", "cProfile", "-o", prof, "-m", "frame.cli", "run", "mdpd.slab", "--preset", "paper"]
        cmd += ["--set", "n_equil=300", "--set", f"n_steps={steps}", "--set", "kernel=lucy"]
        cmd += ["--set", "force_weight=lammps", "--backend-option", "threads=1", "--out", os.path.join(tmp, "run")]
        subprocess.run(cmd, check=True, capture_output=True)
        st = pstats.Stats(prof)
        prod = cumulative(st, "production")
        sample = cumulative(st, "_sample")
        return {
            "production_seconds": prod,
            "per_step_ms": 1e3 * prod / steps,
            "sampling_share": sample / prod,
            "engine_share": (prod - sample) / prod,
            "sampling_parts_seconds": {
                n: cumulative(st, n) for n in ("write_observable", "write_frame", "delta_u", "sample", "fetch")
            },
        }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--scene-steps", type=int, default=2000)
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    t_start = time.time()
    s = slab_state()
    prof = cProfile.Profile()
    base = timed(s, a.steps, profile=prof)
    st = pstats.Stats(prof)
    per = {k: cumulative(st, v) / a.steps for k, v in KERNELS.items()}
    per["rest (gather/scatter, list checks, Python)"] = max(base - sum(per.values()), 0.0)
    variants = {
        "production (thermostat, uniform noise, no virial)": base,
        "no thermostat (gamma = 0)": timed(s, a.steps, gamma=0.0),
        "gaussian noise": timed(s, a.steps, noise="gaussian"),
        "virial every step": timed(s, a.steps, virial=True),
    }
    doc = {
        "benchmark": "frame MDPD cost split, 12 000-particle slab, one numba thread",
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "load_average_at_start": os.getloadavg()},
        "engine_ms_per_step": {k: 1e3 * v for k, v in variants.items()},
        "engine_differences_ms": {
            "thermostat (dissipative + random)": 1e3 * (base - variants["no thermostat (gamma = 0)"]),
            "gaussian over uniform noise": 1e3 * (variants["gaussian noise"] - base),
            "virial bookkeeping": 1e3 * (variants["virial every step"] - base),
        },
        "production_split_ms (cProfile)": {k: 1e3 * v for k, v in per.items()},
        "scene_mdpd_slab_paper": scene_profile(a.scene_steps),
        "wall_seconds": time.time() - t_start,
    }
    text = json.dumps(doc, indent=1)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
