"""Engine throughput through the public API only, so that two source trees can
be compared in one run (the engine-contract refactor's "no cost in speed"):

- LJ: 32 000 atoms (fcc 20³, ρ* = 0.8442, T* = 1.44 start, r_c 2.5, skin 0.3), NVE,
  forces only between samples (no observables);
- MDPD: a 12 000-particle slab (10 × 10 × 40, ρ = 6 in 10 < z < 30, A = −40, B = 25,
  r_d = 0.75, Warren kernel, dpd_vv γ = 18, δt = 0.01), equilibrated 300 steps first.

Each at 1 and 2 numba threads, ``--repeats`` times, median particle-steps/s.

    .venv/bin/python bench/bench_engine.py [--steps 600] [--repeats 3] [--json out.json]
    PYTHONPATH=/tmp/before/src:/tmp/before/plugins/frame-mdpd/src .venv/bin/python bench/bench_engine.py ...
"""

import argparse
import json
import statistics
import time

import numpy as np

import frame
import frame_mdpd


def lj(threads, steps):
    pos, L = frame.fcc_lattice(20, 0.8442)
    s = frame.System(pos, frame.Box(L), velocities=frame.maxwell_boltzmann(np.ones(len(pos)), 1.44, 87287))
    sim = frame.Simulation(
        s,
        frame.ForceField([frame.lj_term(r_cut=2.5)]),
        frame.VelocityVerlet(dt=0.005),
        backend=frame.NumbaBackend(skin=0.3, threads=threads),
    )
    sim.run(100)
    t = time.perf_counter()
    sim.run(steps)
    return len(pos) * steps / (time.perf_counter() - t)


_SLAB = {}


def mdpd(threads, steps):
    if "sys" not in _SLAB:
        rng = np.random.default_rng(1)
        n = 12000
        pos = rng.random((n, 3)) * [10, 10, 20] + [0, 0, 10]
        s = frame.System(pos, frame.Box([10.0, 10.0, 40.0]), velocities=rng.normal(0, 1, (n, 3)), units="dpd")
        eq = frame.Simulation(
            s,
            frame.ForceField([frame_mdpd.mdpd_term()]),
            frame_mdpd.DPDVelocityVerlet(dt=0.0025, kT=1.0, gamma=18.0, seed=1),
            backend=frame.NumbaBackend(skin=0.3),
        )
        eq.run(300)
        _SLAB["sys"] = eq.to_system()
    s = _SLAB["sys"]
    sim = frame.Simulation(
        s,
        frame.ForceField([frame_mdpd.mdpd_term()]),
        frame_mdpd.DPDVelocityVerlet(dt=0.01, kT=1.0, gamma=18.0, seed=2),
        backend=frame.NumbaBackend(skin=0.3, threads=threads),
    )
    sim.run(50)
    t = time.perf_counter()
    sim.run(steps)
    return s.n * steps / (time.perf_counter() - t)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=600)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    out = {"frame": frame.__file__}
    for name, f in (("lj_32000", lj), ("mdpd_slab_12000", mdpd)):
        for th in (1, 2):
            v = [f(th, a.steps) for _ in range(a.repeats)]
            out[f"{name}_{th}t"] = {"median": statistics.median(v), "runs": v}
            print(
                f"{name} {th} thread(s): {statistics.median(v) / 1e6:.3f} M particle-steps/s "
                f"({', '.join(f'{x / 1e6:.3f}' for x in v)})",
                flush=True,
            )
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
