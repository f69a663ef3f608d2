"""MDPD benchmark: frame numba vs LAMMPS (pair_style mdpd/rhosum + mdpd,
fix mvv/dpd) on the thesis-parameter liquid slab, same system, same step
count, one run.

System (as ../shared/peers/lammps/mdpd_slab.in): box 10 x 10 x 40, 12 000
particles in a slab 10 < z < 30, ρ = 6, A = −40, B = 25, r_d = 0.75,
γ = 18, k_BT = 1, δt = 0.01, Lucy kernel with LAMMPS' force weight
(frame: ``mdpd_term(kernel="lucy", force_weight="lammps")``). Both engines
start from the same state, equilibrated by frame. frame: 1 and 2 numba
threads, noise uniform (default) and gaussian (LAMMPS' kind), skins scanned;
LAMMPS: 1 MPI rank in this process and 2 ranks under mpiexec, skins scanned
(the peer file's 0.3 and the best one). Then frame's cost per particle-step
for N = 12 000 … ``--max-n`` (the equilibrated slab tiled in x and y) and memory per
particle.

Run:  .venv/bin/python bench/bench_mdpd.py [--steps 200] [--max-n 1000000] [--out bench/results/mdpd.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
import time

from frame_mdpd.lammps_peer import lammps_env

if os.path.join(sys.prefix, "lib") not in os.environ.get("LD_LIBRARY_PATH", "").split(":") and not os.environ.get(
    "FRAME_MDPD_REEXEC"
):
    env = lammps_env()
    env["FRAME_MDPD_REEXEC"] = "1"
    env.setdefault("OMP_WAIT_POLICY", "passive")  # numba's OpenMP threads must not spin on a shared machine
    os.execve(sys.executable, [sys.executable] + sys.argv, env)

import numpy as np  # noqa: E402

import frame  # noqa: E402
from frame_mdpd import DPDVelocityVerlet, mdpd_term  # noqa: E402
from frame_mdpd.lammps_peer import setup_commands  # noqa: E402

PAR = dict(A=-40.0, B=25.0, gamma=18.0, kT=1.0, r_c=1.0, r_d=0.75)
TERM = dict(kernel="lucy", force_weight="lammps")


def slab(nx=1, ny=1, seed=12345):
    """10nx x 10ny x 40 box, liquid slab 10 < z < 30 at rho = 6."""
    L = np.array([10.0 * nx, 10.0 * ny, 40.0])
    n = int(6 * L[0] * L[1] * 20)
    rng = np.random.default_rng(seed)
    pos = np.column_stack([rng.random(n) * L[0], rng.random(n) * L[1], 10 + rng.random(n) * 20])
    return frame.System(pos, frame.Box(L), velocities=frame.maxwell_boltzmann(np.ones(n), 1.0, seed), units="dpd")


def tile(s, nx, ny):
    """The equilibrated slab repeated nx x ny times in x and y (periodic there,
    so the copy is an equilibrated state of the larger box: the same local
    structure, temperature and list-rebuild rate as the original)."""
    L = np.asarray(s.box.lengths, float)
    pos = np.asarray(s.positions, float)
    shifts = [(i * L[0], j * L[1], 0.0) for i in range(nx) for j in range(ny)]
    p = np.concatenate([pos + np.array(d) for d in shifts])
    v = np.concatenate([np.asarray(s.velocities, float)] * len(shifts))
    return frame.System(p, frame.Box([L[0] * nx, L[1] * ny, L[2]]), velocities=v, units="dpd")


def equilibrate(s, steps):
    ff = frame.ForceField([mdpd_term(**TERM)])
    sim = frame.Simulation(s, ff, DPDVelocityVerlet(dt=0.0025, gamma=18.0, seed=1))
    sim.run(100)
    sim = frame.Simulation(sim.to_system(), ff, DPDVelocityVerlet(dt=0.01, gamma=18.0, seed=2))
    sim.run(steps)
    s = sim.to_system()
    s.step, s.time = 0, 0.0
    return s


def engine_bytes(eng):
    tot = 0
    for obj in [eng, eng.integ] + list(eng.terms):
        for v in vars(obj).values():
            if isinstance(v, np.ndarray):
                tot += v.nbytes
    return tot


def frame_run(s, steps, threads, skin, noise="uniform", warm=50):
    ff = frame.ForceField([mdpd_term(**TERM)])
    sim = frame.Simulation(
        s,
        ff,
        DPDVelocityVerlet(dt=0.01, gamma=18.0, seed=3, noise=noise),
        backend=frame.NumbaBackend(skin=skin, threads=threads),
    )
    sim.run(warm)
    b0 = sim.engine.n_builds
    t0 = time.perf_counter()
    sim.run(steps)
    dt = time.perf_counter() - t0
    return {
        "engine": "frame",
        "threads": threads,
        "skin": skin,
        "noise": noise,
        "seconds": dt,
        "steps": steps,
        "n": s.n,
        "particle_steps_per_second": s.n * steps / dt,
        "list_builds": sim.engine.n_builds - b0,
        "bytes_per_particle": engine_bytes(sim.engine) / s.n,
    }


def _parse_log(path):
    txt = open(path).read()
    loops = re.findall(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps", txt)
    mem = re.findall(
        r"Per MPI rank memory allocation \(min/avg/max\) = ([0-9.]+) \| ([0-9.]+) \| ([0-9.]+) Mbytes", txt
    )
    builds = re.findall(r"Neighbor list builds = (\d+)", txt)
    neigh = re.findall(r"Neigh\s+\|[^|]+\|[^|]+\|[^|]+\|[^|]+\|\s*([0-9.]+)", txt)
    return loops, mem, builds, neigh


def lammps_setup_lines(L, skin):
    return setup_commands(
        list(map(float, L)), PAR["A"], PAR["B"], PAR["gamma"], PAR["kT"], PAR["r_c"], PAR["r_d"], 4928459, skin=skin
    )


def lammps_one_rank(s, steps, skin, tmp, warm=50):
    from lammps import lammps

    log = os.path.join(tmp, f"log_1_{skin}.lammps")
    lmp = lammps(cmdargs=["-log", log, "-screen", "none", "-nocite"])
    lmp.commands_list(lammps_setup_lines(s.box.lengths, skin))
    n = s.n
    lmp.create_atoms(n, list(range(1, n + 1)), [1] * n, np.asarray(s.positions).ravel().tolist())
    ids = lmp.numpy.extract_atom("id")[:n]
    lmp.numpy.extract_atom("v")[:n] = np.asarray(s.velocities)[ids - 1]
    lmp.command(f"thermo {steps}")
    lmp.command(f"run {warm}")
    t0 = time.perf_counter()
    lmp.command(f"run {steps}")
    dt = time.perf_counter() - t0
    data = os.path.join(tmp, "start.data")
    if not os.path.exists(data):
        lmp.command(f"write_data {data}")
    lmp.close()
    loops, mem, builds, neigh = _parse_log(log)
    loop = float(loops[-1][0])
    return {
        "engine": "lammps",
        "ranks": 1,
        "skin": skin,
        "seconds": dt,
        "loop_seconds": loop,
        "steps": steps,
        "n": n,
        "particle_steps_per_second": n * steps / loop,
        "list_builds": int(builds[-1]),
        "neigh_fraction": float(neigh[-1]) / 100 if neigh else None,
        "mbytes_per_rank": float(mem[-1][1]) if mem else None,
    }


def lammps_mpi(s, steps, skin, tmp, ranks=2, warm=50):
    data = os.path.join(tmp, "start.data")
    lines = [
        ln for ln in lammps_setup_lines(s.box.lengths, skin) if not ln.startswith(("region", "create_box", "mass"))
    ]
    lines.insert(4, f"read_data {data}")
    lines += [f"thermo {steps}", f"run {warm}", f"run {steps}"]
    inp = os.path.join(tmp, f"in_{ranks}_{skin}.lammps")
    open(inp, "w").write("\n".join(lines) + "\n")
    log = os.path.join(tmp, f"log_{ranks}_{skin}.lammps")
    bindir = os.path.dirname(sys.executable)
    cmd = [
        os.path.join(bindir, "mpiexec"),
        "-n",
        str(ranks),
        os.path.join(bindir, "lmp"),
        "-in",
        inp,
        "-log",
        log,
        "-screen",
        "none",
        "-nocite",
    ]
    subprocess.run(cmd, env=lammps_env(), check=True, timeout=900)
    loops, mem, builds, neigh = _parse_log(log)
    loop = float(loops[-1][0])
    return {
        "engine": "lammps",
        "ranks": ranks,
        "skin": skin,
        "loop_seconds": loop,
        "steps": steps,
        "n": s.n,
        "particle_steps_per_second": s.n * steps / loop,
        "list_builds": int(builds[-1]),
        "neigh_fraction": float(neigh[-1]) / 100 if neigh else None,
        "mbytes_per_rank": float(mem[-1][1]) if mem else None,
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--equil", type=int, default=500)
    ap.add_argument("--max-n", type=int, default=1000000)
    ap.add_argument("--frame-skins", default="0.3,0.45")
    ap.add_argument("--lammps-skins", default="0.2,0.3,0.4,0.5,0.6")
    ap.add_argument("--out", default=os.path.join("bench", "results", "mdpd.json"))
    a = ap.parse_args()
    import numba

    t_start = time.time()
    load0 = os.getloadavg()
    s = equilibrate(slab(), a.equil)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for skin in map(float, a.lammps_skins.split(",")):
            rows.append(lammps_one_rank(s, a.steps, skin, tmp))
            print(rows[-1], flush=True)
        for skin in map(float, a.lammps_skins.split(",")):
            rows.append(lammps_mpi(s, a.steps, skin, tmp))
            print(rows[-1], flush=True)
    for threads in (1, 2):
        for skin in map(float, a.frame_skins.split(",")):
            for noise in ("uniform", "gaussian"):
                rows.append(frame_run(s, a.steps, threads, skin, noise))
                print(rows[-1], flush=True)

    def best(engine, key, val, **kw):
        c = [
            r for r in rows if r["engine"] == engine and r.get(key) == val and all(r.get(k) == v for k, v in kw.items())
        ]
        return max(c, key=lambda r: r["particle_steps_per_second"])

    ratios = {}
    for cores in (1, 2):
        lm_default = [r for r in rows if r["engine"] == "lammps" and r["ranks"] == cores and r["skin"] == 0.3][0]
        lm_best = best("lammps", "ranks", cores)
        for noise in ("uniform", "gaussian"):
            fr = best("frame", "threads", cores, noise=noise)
            ratios[f"{cores}core_{noise}"] = {
                "frame": fr["particle_steps_per_second"],
                "frame_skin": fr["skin"],
                "lammps_skin0.3": lm_default["particle_steps_per_second"],
                "lammps_best": lm_best["particle_steps_per_second"],
                "lammps_best_skin": lm_best["skin"],
                "ratio_vs_lammps_skin0.3": fr["particle_steps_per_second"] / lm_default["particle_steps_per_second"],
                "ratio_vs_lammps_best": fr["particle_steps_per_second"] / lm_best["particle_steps_per_second"],
            }
    # cost per particle-step vs N (frame, 2 threads, best uniform skin)
    skin = ratios["2core_uniform"]["frame_skin"]
    scaling = []
    for nx in (1, 2, 4, 9):  # 12 000, 48 000, 192 000, 972 000 particles
        ny = nx
        n = int(6 * 100 * nx * ny * 20)
        if n > a.max_n * 1.01 and nx > 1:
            break
        sN = s if nx == 1 else tile(s, nx, ny)
        r = frame_run(sN, max(50, a.steps // (nx * ny)), 2, skin)
        r["ns_per_particle_step"] = 1e9 / r["particle_steps_per_second"]
        scaling.append(r)
        print(r, flush=True)
    doc = {
        "benchmark": "mdpd slab, thesis parameters, Lucy kernel",
        "steps": a.steps,
        "n": s.n,
        "machine": {
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "processor": platform.processor(),
            "numba_threads_max": numba.config.NUMBA_NUM_THREADS,
            "load_average_at_start": load0,
            "load_average_at_end": os.getloadavg(),
            "OMP_WAIT_POLICY": os.environ.get("OMP_WAIT_POLICY"),
        },
        "versions": frame.versions(),
        "rows": rows,
        "ratios": ratios,
        "scaling": scaling,
        "wall_seconds": time.time() - t_start,
        "command": "python bench/bench_mdpd.py " + " ".join(sys.argv[1:]),
    }
    os.makedirs(os.path.dirname(a.out) or ".", exist_ok=True)
    with open(a.out, "w") as fh:
        json.dump(doc, fh, indent=2, default=float)
    print(json.dumps(ratios, indent=1))
    print("wrote", a.out)


if __name__ == "__main__":
    main()
