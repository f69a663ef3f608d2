"""DEM benchmark (not a test): packing generation and contact-force evaluation.

1. Packing generation at relative density 0.60 for each N in --sizes (each in a
   fresh subprocess: wall time per stage, peak resident memory).
2. Contact-force evaluation on the same packing, radii scaled by
   --overlap-scale so that every contact overlaps (~0.02 R): frame numba
   (``dem_coube`` with history, velocity Verlet) against LAMMPS
   ``pair_style gran/hooke/history`` (normal Hooke spring with the same
   loading stiffness k_L sigma_N R, no tangential force, shear history on),
   same skin (0.2 R), neighbour check every step, same number of steps, in
   one process each; particle-steps per second and the time ratio
   (frame / LAMMPS). LAMMPS runs on 1 and on 2 OpenMP threads (frame: numba, 2 threads).

Run:  .venv/bin/python bench/bench_dem.py [--sizes 10000 100000] [--steps 200]
Writes bench/results/dem.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
PY = sys.executable


def gen_child(n, f, seed, out):
    from frame_dem.packing import PackingLog, generate_packing
    from frame_dem.stats import packing_statistics, rdf, rdf_peaks

    log = PackingLog()
    t = time.perf_counter()
    pos, rad, box = generate_packing(n, f, seed=seed, log=log)
    wall = time.perf_counter() - t
    st = packing_statistics(pos, rad, box, volume=box.volume)
    r, g, c = rdf(pos, box, r_max=5.0, dr=0.02, return_counts=True)
    peaks = rdf_peaks(r, g, counts=c)
    np.savez(out, pos=pos, rad=rad, L=box.lengths)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(
        json.dumps(
            {
                "n": n,
                "relative_density": st["relative_density"],
                "wall_seconds": wall,
                "stage_wall_seconds": log.wall,
                "steps": log.steps,
                "backoffs": log.backoffs,
                "mean_coordination": st["mean_coordination"],
                "p_z": st["p_z"][:12].tolist(),
                "connected_fraction": st["connected_fraction"],
                "peak_rss_mib": rss,
                "rdf_peaks_R": peaks,
            }
        )
    )


def frame_child(path, steps, scale, skin, threads=0):
    import frame

    d = np.load(path)
    pos, L = d["pos"], d["L"]
    n = len(pos)
    s = frame.System(pos, frame.Box(L), arrays={"radius": np.full(n, scale)}, units="dem")
    ff = frame.ForceField([frame.Term("dem_coube", params={"sigma_n": 1.0, "damping": 0.0, "max_overlap": 0.5})])
    be = frame.NumbaBackend(skin=skin, threads=threads or None)
    sim = frame.Simulation(s, ff, frame.VelocityVerlet(dt=0.01), backend=be)
    sim.run(10)  # warm-up (compilation is cached anyway)
    t = time.perf_counter()
    b0 = sim.engine.n_builds
    sim.run(steps)
    wall = time.perf_counter() - t
    nc = int(sim.engine.terms[0].ncontact.sum()) // 2
    import numba

    print(
        json.dumps(
            {
                "engine": "frame numba dem_coube",
                "threads": numba.get_num_threads(),
                "n": n,
                "steps": steps,
                "wall_seconds": wall,
                "particle_steps_per_second": n * steps / wall,
                "contacts": nc,
                "list_builds": sim.engine.n_builds - b0,
            }
        )
    )


def lammps_child(path, steps, scale, skin, threads):
    from lammps import lammps

    d = np.load(path)
    pos, L = d["pos"], d["L"]
    n = len(pos)
    rho = 1.0 / (4.0 / 3.0 * np.pi * scale**3)  # unit mass
    tmp = tempfile.mkdtemp()
    data = os.path.join(tmp, "packing.data")
    with open(data, "w") as fh:
        fh.write(
            f"packing\n\n{n} atoms\n1 atom types\n\n0 {L[0]} xlo xhi\n0 {L[1]} ylo yhi\n0 {L[2]} zlo zhi\n\n"
            "Atoms # sphere\n\n"
        )
        for i, p in enumerate(np.mod(pos, L)):
            fh.write(f"{i + 1} 1 {2 * scale} {rho} {p[0]} {p[1]} {p[2]}\n")
    kn = np.pi * (2 + np.pi) / np.sqrt(3)  # k_L sigma_N R (reduced)
    args = ["-log", "none", "-screen", "none", "-nocite"]
    if threads > 1:
        args += ["-sf", "omp", "-pk", "omp", str(threads)]
    lmp = lammps(cmdargs=args)
    for c in [
        "units lj",
        "atom_style sphere",
        "atom_modify map array",
        "boundary p p p",
        "comm_modify vel yes",
        f"read_data {data}",
        f"pair_style gran/hooke/history {kn} 0.0 0.0 0.0 0.0 0",
        "pair_coeff * *",
        f"neighbor {skin} bin",
        "neigh_modify every 1 delay 0 check yes",
        "fix 1 all nve",
        "timestep 0.01",
        "run 10",
    ]:
        lmp.command(c)
    t = time.perf_counter()
    lmp.command(f"run {steps}")
    wall = time.perf_counter() - t
    print(
        json.dumps(
            {
                "engine": "LAMMPS gran/hooke/history" + ("/omp" if threads > 1 else ""),
                "threads": threads,
                "n": n,
                "steps": steps,
                "wall_seconds": wall,
                "particle_steps_per_second": n * steps / wall,
                "version": lmp.version(),
            }
        )
    )
    lmp.close()


def run_child(args, env=None):
    r = subprocess.run(
        [PY, __file__, "--child"] + [str(a) for a in args], capture_output=True, text=True, env=env, cwd=ROOT
    )
    if r.returncode != 0:
        return {"error": r.stderr[-2000:]}
    return json.loads(r.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[10000])
    ap.add_argument("--density", type=float, default=0.60)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--overlap-scale", type=float, default=1.01)
    ap.add_argument("--skin", type=float, default=0.2)
    ap.add_argument("--out", default=os.path.join(HERE, "results", "dem.json"))
    ap.add_argument("--gen-threads", type=int, default=0, help="numba threads of the generation (0: default)")
    ap.add_argument("--reuse", action="store_true", help="reuse a packing from an earlier run (skip generation)")
    a = ap.parse_args()
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    env_l = dict(os.environ)
    env_l["LD_LIBRARY_PATH"] = (
        os.path.join(os.path.dirname(os.path.dirname(PY)), "lib") + ":" + env_l.get("LD_LIBRARY_PATH", "")
    )
    if a.reuse and os.path.exists(a.out):
        with open(a.out) as fh:
            old = json.load(fh)
    else:
        old = {}
    doc = {
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "load_average_at_start": os.getloadavg()},
        "created": time.strftime("%Y-%m-%dT%H:%M:%S"),
        "packing": old.get("packing", []),
        "contact_forces": [],
    }
    for n in a.sizes:
        path = os.path.join(tempfile.gettempdir(), f"dem_bench_{n}.npz")
        if not (a.reuse and os.path.exists(path)):
            env_g = dict(os.environ)
            if a.gen_threads:
                env_g["NUMBA_NUM_THREADS"] = str(a.gen_threads)
            g = run_child(["gen", n, a.density, 1, path], env_g)
            g["numba_threads"] = a.gen_threads or os.cpu_count()
            g["load_average_before"] = os.getloadavg()
            print("generation", g, flush=True)
            doc["packing"].append(g)
            if "error" in g:
                continue
        entry = {"n": n}
        for th in (1, 2):
            steps = max(a.steps, int(2e7 // n))  # >= 2e7 particle-steps per run: small N is timed long enough
            fr = run_child(["frame", path, steps, a.overlap_scale, a.skin, th])
            lm = run_child(["lammps", path, steps, a.overlap_scale, a.skin, th], env_l)
            entry[f"frame_{th}thread"] = fr
            entry[f"lammps_{th}thread"] = lm
            if "wall_seconds" in fr and "wall_seconds" in lm:
                entry[f"ratio_time_frame_over_lammps_{th}thread"] = fr["wall_seconds"] / lm["wall_seconds"]
        print("contact forces", entry, flush=True)
        doc["contact_forces"].append(entry)
        doc["machine"]["load_average_at_end"] = os.getloadavg()
        with open(a.out, "w") as fh:
            json.dump(doc, fh, indent=1)
    with open(a.out, "w") as fh:
        json.dump(doc, fh, indent=1)
    print("wrote", a.out)


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        kind = sys.argv[2]
        rest = sys.argv[3:]
        if kind == "gen":
            gen_child(int(rest[0]), float(rest[1]), int(rest[2]), rest[3])
        elif kind == "frame":
            frame_child(rest[0], int(rest[1]), float(rest[2]), float(rest[3]), int(rest[4]))
        else:
            lammps_child(rest[0], int(rest[1]), float(rest[2]), float(rest[3]), int(rest[4]))
    else:
        main()
