"""LJ fluid benchmark: frame numba (1, 2 threads), OpenMM CPU and LAMMPS lj/cut
(1 thread; 2 OpenMP threads) on the same system, same step count, one run.

System (as ../shared/peers/lammps/lj_bench.in): fcc at rho* = 0.8442,
velocities at T* = 1.44, r_c = 2.5, skin 0.3, NVE. LAMMPS rebuilds every 20
steps without check (the peer file's settings) and, as a second setting,
with frame's criterion (check every step, rebuild on skin/2).

Run:  .venv/bin/python bench/bench_lj.py [--sizes 10,20,30,40] [--steps-budget 2e7] [--out bench/results/lj.json]
Output: JSON with machine, versions, and particle-steps/s of each engine and the ratios.
"""

import argparse
import json
import os
import platform
import sys
import time

from frame.peers import ensure_lammps_env

ensure_lammps_env()

import numpy as np  # noqa: E402

import frame  # noqa: E402


def frame_run(ncell, nsteps, backend, warm=200):
    pos, L = frame.fcc_lattice(ncell, 0.8442)
    s = frame.System(pos, frame.Box(L), velocities=frame.maxwell_boltzmann(np.ones(len(pos)), 1.44, 87287))
    sim = frame.Simulation(
        s, frame.ForceField([frame.lj_term(r_cut=2.5)]), frame.VelocityVerlet(dt=0.005), backend=backend
    )
    sim.run(warm)
    t0 = time.perf_counter()
    sim.run(nsteps)
    dt = time.perf_counter() - t0
    out = {"seconds": dt, "particle_steps_per_second": len(pos) * nsteps / dt}
    if hasattr(sim.engine, "n_builds"):
        out["list_builds"] = sim.engine.n_builds
    return out


def lammps_run(ncell, nsteps, threads=1, every=20, check="no", warm=200):
    from lammps import lammps

    args = ["-log", "none", "-screen", "none", "-nocite"]
    if threads > 1:
        args += ["-sf", "omp", "-pk", "omp", str(threads)]
    lmp = lammps(cmdargs=args)
    lmp.commands_string(f"""
units lj
atom_style atomic
lattice fcc 0.8442
region box block 0 {ncell} 0 {ncell} 0 {ncell}
create_box 1 box
create_atoms 1 box
mass 1 1.0
velocity all create 1.44 87287 loop geom
pair_style lj/cut 2.5
pair_coeff 1 1 1.0 1.0 2.5
pair_modify shift yes
neighbor 0.3 bin
neigh_modify delay 0 every {every} check {check}
fix 1 all nve
thermo 0
run {warm}
""")
    t0 = time.perf_counter()
    lmp.command(f"run {nsteps}")
    dt = time.perf_counter() - t0
    n = lmp.get_natoms()
    lmp.close()
    return {"seconds": dt, "particle_steps_per_second": n * nsteps / dt}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="10,20,30,40", help="fcc cells per edge (N = 4 n^3)")
    ap.add_argument("--steps-budget", type=float, default=2e7, help="particle-steps per measurement")
    ap.add_argument("--no-openmm", action="store_true")
    ap.add_argument("--out", default="bench/results/lj.json")
    a = ap.parse_args()
    try:
        import lammps  # noqa: F401

        have_lammps = True
    except Exception as exc:
        have_lammps = False
        print(f"LAMMPS not available ({exc}); frame only", file=sys.stderr)
    rows = []
    for nc in [int(x) for x in a.sizes.split(",")]:
        n = 4 * nc**3
        steps = max(50, int(a.steps_budget / n))
        row = {"n": n, "steps": steps}
        for th in (1, 2):
            row[f"frame_numba_{th}t"] = frame_run(nc, steps, frame.NumbaBackend(skin=0.3, threads=th))
        if not a.no_openmm:
            row["openmm_cpu_2t"] = frame_run(
                nc, max(10, steps // 20), frame.OpenMMBackend(platform="CPU", threads=2), warm=20
            )
        if have_lammps:
            row["lammps_1t"] = lammps_run(nc, steps, 1)
            row["lammps_2t_omp"] = lammps_run(nc, steps, 2)
            row["lammps_1t_check"] = lammps_run(nc, steps, 1, every=1, check="yes")
            for th in (1, 2):
                lk = "lammps_1t" if th == 1 else "lammps_2t_omp"
                row[f"ratio_frame_over_lammps_{th}t"] = (
                    row[f"frame_numba_{th}t"]["particle_steps_per_second"] / row[lk]["particle_steps_per_second"]
                )
        rows.append(row)
        print(
            json.dumps({k: (v["particle_steps_per_second"] if isinstance(v, dict) else v) for k, v in row.items()}),
            flush=True,
        )
    base = rows[0]["frame_numba_1t"]["particle_steps_per_second"]
    for r in rows:
        r["frame_1t_cost_relative_to_smallest"] = base / r["frame_numba_1t"]["particle_steps_per_second"]
    doc = {
        "benchmark": "lj_fluid",
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "processor": platform.processor()},
        "versions": frame.versions(),
        "rows": rows,
        "notes": "particle-steps per second; ratio = frame / LAMMPS (> 1: frame is faster; the issue's "
        "target 'within 1.5x of LAMMPS' time' is ratio >= 0.667). LAMMPS: the peer file's rebuild "
        "every 20 steps without check (lammps_1t, lammps_2t_omp) and frame's criterion "
        "(lammps_1t_check). frame kernel: cell-sorted half list with Newton's third law, colour "
        "classes of cell units (race-free, the same bits for any thread count).",
    }
    if have_lammps:
        from lammps import lammps

        doc["versions"]["lammps"] = str(lammps(cmdargs=["-log", "none", "-screen", "none"]).version())
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    with open(a.out, "w") as fh:
        json.dump(doc, fh, indent=2)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
