"""Benchmark: frame-atomistic on OpenMM vs LAMMPS on the same systems and step counts.

Systems (spec/tradeoffs.md, issue 5):
  * gold: Au(100) slab, 25 x 25 cells x 16 layers = 10 000 atoms (vacuum 1.5 nm above and
    below), EAM; OpenMM CustomGBForce with the ZJW analytic expressions and with tables
    (Au_u3.eam through ASE, or ZJW tables when the lammps wheel is absent) vs LAMMPS
    ``pair_style eam`` on Au_u3.eam (funcfl, Foiles) — same slab, same steps, NVE, dt = 2 fs,
    300 K start (as shared/peers/lammps/eam_bench.in).
  * propane: 3 334 united-atom molecules (10 002 sites) at 600 kg/m³, bonds, angles and
    per-pair cut-and-shifted LJ (2.5 σ), NVE, dt = 2 fs; LAMMPS ``lj/cut`` + ``pair_modify
    shift yes`` + harmonic bonds/angles + ``special_bonds lj 0 0 0`` on the same minimised
    configuration.

Timing excludes set-up and ``--warmup`` steps; OpenMM is timed on its integrator's
``step`` (what frame's run loop calls), LAMMPS on ``run N`` in its Python module (one MPI
rank, in a child process). Not a test: writes JSON to bench/results/.

Usage
-----
    .venv/bin/python bench/bench_atomistic.py                       # CPU platform, 2 threads
    .venv/bin/python bench/bench_atomistic.py --platform CUDA --precision mixed
    .venv/bin/python bench/bench_atomistic.py --steps 50 --skip-lammps
"""

from __future__ import annotations

import argparse
import json
import os
import platform as _platform
import sys
import time

import numpy as np

import frame
import frame_atomistic as fa
from frame_atomistic.lammps_ref import lammps_available, lammps_eam, lammps_potential, lammps_propane

KB = frame.units.BOLTZMANN_KJ_PER_MOL_K


def time_openmm(system, ff, backend, n_steps, warmup, fixed=None):
    t0 = time.perf_counter()
    eng = backend.compile(system, ff, frame.VelocityVerlet(dt=0.002, fixed=fixed))
    setup = time.perf_counter() - t0
    ci = eng.integ_impl.omm_integrator
    ci.step(warmup)
    t0 = time.perf_counter()
    ci.step(n_steps)
    st = eng.context.getState(getEnergy=True)  # forces completion (asynchronous GPU platforms)
    sec = time.perf_counter() - t0
    e = float(st.getPotentialEnergy()._value)
    if not np.isfinite(e):
        raise RuntimeError("OpenMM run blew up")
    return {
        "seconds": sec,
        "steps": n_steps,
        "steps_per_second": n_steps / sec,
        "particle_steps_per_second": system.n * n_steps / sec,
        "setup_seconds": setup,
        "platform": eng.platform_name,
    }


def gold_case(args, backend):
    slab = fa.gold_slab(size=(25, 25), layers=16, a=4.08, vacuum=15.0)
    n = len(slab)
    s = fa.to_system(gold=slab)
    np.random.default_rng(1)
    s.velocities = frame.maxwell_boltzmann(s.masses, KB * 300.0, 1)
    pot = lammps_potential("Au_u3.eam")
    out = {"n_atoms": n, "steps": args.steps}
    modes = [("zjw_analytic", "zjw", "analytic"), ("zjw_table", "zjw", "table")]
    if pot:
        modes.append(("au_u3_table", pot, "table"))
    for label, p, mode in modes:
        ff = frame.ForceField([fa.eam_term(p, group="all", mode=mode)])
        out["openmm_" + label] = time_openmm(s, ff, backend, args.steps, args.warmup)
        print(f"gold {label}: {out['openmm_' + label]['steps_per_second']:.2f} steps/s", flush=True)
    if pot and not args.skip_lammps and lammps_available():
        r = lammps_eam(slab.positions, np.diag(slab.cell.array), pot, n_steps=args.steps, temperature=300.0)
        out["lammps_eam"] = {
            "seconds": r["seconds"],
            "steps": args.steps,
            "steps_per_second": r["steps_per_second"],
            "particle_steps_per_second": n * r["steps_per_second"],
            "ranks": 1,
        }
        out["ratio_openmm_au_u3_over_lammps"] = out["openmm_au_u3_table"]["steps_per_second"] / r["steps_per_second"]
        out["ratio_openmm_zjw_analytic_over_lammps"] = (
            out["openmm_zjw_analytic"]["steps_per_second"] / r["steps_per_second"]
        )
        print(f"gold lammps: {r['steps_per_second']:.2f} steps/s", flush=True)
    return out


def propane_case(args, backend):
    n_mol = 3334
    rho = 600.0
    V = n_mol / fa.builders.molecules_per_nm3(rho)
    L = np.full(3, V ** (1 / 3))
    x = fa.pack_propane([0, 0, 0], L, L, n_molecules=n_mol, seed=1)
    s = fa.to_system(propane=x, box=L, temperature=150.0)
    ff = fa.propane_forcefield()
    eng = frame.OpenMMBackend("CPU").compile(s, ff, frame.VelocityVerlet(dt=0.002))
    fa.minimize(eng, max_iterations=200)
    s = eng.to_system()
    out = {"n_sites": s.n, "box_nm": L.tolist(), "steps": args.steps}
    out["openmm"] = time_openmm(s, ff, backend, args.steps, args.warmup)
    print(f"propane openmm: {out['openmm']['steps_per_second']:.2f} steps/s", flush=True)
    if not args.skip_lammps and lammps_available():
        r = lammps_propane(s.unwrapped_positions(), L, n_steps=args.steps, temperature=150.0)
        out["lammps"] = {
            "seconds": r["seconds"],
            "steps": args.steps,
            "steps_per_second": r["steps_per_second"],
            "particle_steps_per_second": s.n * r["steps_per_second"],
            "ranks": 1,
        }
        out["ratio_openmm_over_lammps"] = out["openmm"]["steps_per_second"] / r["steps_per_second"]
        print(f"propane lammps: {r['steps_per_second']:.2f} steps/s", flush=True)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--platform", default="CPU", help="OpenMM platform: CPU, CUDA, OpenCL, Reference")
    ap.add_argument("--precision", default="mixed", choices=("single", "mixed", "double"))
    ap.add_argument("--threads", type=int, default=2, help="CPU platform threads")
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--warmup", type=int, default=10)
    ap.add_argument("--skip-lammps", action="store_true")
    ap.add_argument("--only", choices=("gold", "propane"), default=None)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    backend = frame.OpenMMBackend(
        args.platform, precision=args.precision, threads=args.threads if args.platform == "CPU" else None
    )
    doc = {
        "benchmark": "bench_atomistic",
        "platform": args.platform,
        "precision": args.precision,
        "threads": args.threads,
        "versions": frame.versions(),
        "machine": {"platform": _platform.platform(), "cpus": os.cpu_count(), "python": sys.version.split()[0]},
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "note": "LAMMPS: one MPI rank (one core); OpenMM CPU: --threads threads",
    }
    if args.only in (None, "gold"):
        doc["gold_eam"] = gold_case(args, backend)
    if args.only in (None, "propane"):
        doc["propane"] = propane_case(args, backend)
    out = args.out or os.path.join(
        os.path.dirname(os.path.abspath(__file__)), "results", f"bench_atomistic_{args.platform.lower()}.json"
    )
    os.makedirs(os.path.dirname(out), exist_ok=True)
    with open(out, "w") as fh:
        json.dump(doc, fh, indent=2)
    print("wrote", out)
    return doc


if __name__ == "__main__":
    main()
