"""Step 3 of the packing generator (thesis 3.1, contact law (3.2)): the FIRE minimiser
(``step3 = "fire"``, integrator ``dem_fire``) against the damped dynamics with quenches
(``step3 = "damped"``), Z against work (steps, seconds) from the same grown packing,
p(Z) and g(r) of each end state, and the cost of the contact kernel
(``gap_forces_half``) against the Coube kernel (``coube_half_par``) per particle-step.

    PYTHONPATH=... .venv/bin/python bench/bench_packing_fire.py [N] [first] [max_steps] [f1,f2] [m1,m2]
    PYTHONPATH=... .venv/bin/python bench/bench_packing_fire.py profile LABEL

defaults N = 10000, checks after 5000 x 1, 2, 4, 8 steps (max 40000), f = 0.60 and
0.64, methods fire and damped (also: fire_scaled; runs of other N, f or methods are added
to the same file); JSON in bench/results/packing_fire.json (``os.getloadavg()`` recorded: the
timings are those of a shared machine).
"""

import json
import os
import sys
import time

import numpy as np

import frame
from frame import Box
from frame_dem import packing as P
from frame_dem.stats import packing_statistics

#: step 3 variants: plain FIRE (the packing's settings), FIRE with the diagonal mass scaling
#: m_i = max(1, k_i dt^2) and dt_max 1e-2, the damped dynamics with quenches
METHODS = {
    "fire": {"method": "fire"},
    "fire_scaled": {"method": "fire", "mass_scaling": 1.0, "dt_max": 1e-2},
    "damped": {"method": "damped"},
}
HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results")
OUT = os.path.join(HERE, "packing_fire.json")


def grown(n, f, seed=1):
    """Steps 1 and 2: positions (wrapped) and box edge (cached in $FRAME_BENCH_CACHE if set)."""
    cache = os.environ.get("FRAME_BENCH_CACHE")
    path = os.path.join(cache, f"grown_{n}_{f:.2f}_{seed}.npz") if cache else None
    if path and os.path.exists(path):
        d = np.load(path)
        return d["pos"], float(d["L"])
    pos, L = P.fcc_fill(n, f, seed)
    pos = P.shake(pos, L, n_steps=500, seed=seed)
    pos = np.mod(P.grow(pos, L, ds=1e-4, seed=seed), L)
    if path:
        np.savez(path, pos=pos, L=L)
    return pos, L


def step3(pos, L, method, first, max_steps):
    """Step 3 from ``pos`` with the criterion off (tolerance 1e-9): Z, connected
    fraction and wall seconds at every check, p(Z) and g(r) at the end."""
    t0 = time.perf_counter()
    rows = []

    def report(h):
        rows.append({"steps": h.steps[-1], "z": h.z[-1], "connected": h.connected[-1]})
        rows[-1]["seconds"] = time.perf_counter() - t0
        if h.max_force:
            rows[-1]["max_force"] = h.max_force[-1]
        print(method, rows[-1], flush=True)

    h = P.ContactHistory(report=report)
    box = Box([L, L, L])
    kw = METHODS[method]
    q = P.form_contacts(
        pos, box, np.ones(len(pos)), n_steps=first, max_steps=max_steps, tolerance=1e-9, history=h, **kw
    )
    wall = time.perf_counter() - t0
    st = packing_statistics(q, np.ones(len(q)), box, volume=box.volume)
    return {
        "checks": rows,
        "wall_seconds": wall,
        "seconds_per_step": wall / max(h.steps[-1], 1),
        "z": st["mean_coordination"],
        "p_z": {str(k): float(v) for k, v in dict(enumerate(np.asarray(st["p_z"]).tolist())).items()},
        "rdf_r": np.asarray(st["rdf_r"]).tolist(),
        "rdf": np.asarray(st["rdf"]).tolist(),
        "max_overlap": st["max_overlap"],
        "connected_fraction": st["connected_fraction"],
        "loadavg_end": os.getloadavg(),
    }


def kernel_profile(pos, L, reps=50):
    """Seconds per particle-step of the force evaluation with ``dem_contact`` (r_cut 3 R,
    the packing's) and with ``dem_coube`` (cut-off 2 R) at the same positions (compressed
    by 0.5 % for the Coube law, so that its contacts overlap)."""
    from frame_dem.integrators import Damped

    out = {}
    for kind, params, scale in (("dem_contact", {"r_cut": 3.0}, 1.0), ("dem_coube", {}, 0.995)):
        s = frame.System(pos * scale, Box([L * scale] * 3), arrays={"radius": np.ones(len(pos))}, units="dem")
        sim = frame.Simulation(s, frame.ForceField([frame.Term(kind, params=params)]), Damped(dt=1e-6))
        eng = sim.engine
        eng.compute_forces()
        h = eng.neighbors()
        pairs = int(np.asarray(h.counts).sum())
        t = time.perf_counter()
        for _ in range(reps):
            eng.compute_forces()
        sec = (time.perf_counter() - t) / reps
        out[kind] = {"seconds_per_step": sec, "seconds_per_particle_step": sec / len(pos), "half_list_pairs": pairs}
    out["ratio_contact_over_coube"] = out["dem_contact"]["seconds_per_step"] / out["dem_coube"]["seconds_per_step"]
    out["ratio_per_listed_pair"] = (out["dem_contact"]["seconds_per_step"] / out["dem_contact"]["half_list_pairs"]) / (
        out["dem_coube"]["seconds_per_step"] / out["dem_coube"]["half_list_pairs"]
    )
    return out


def profile_only(label, n=10000, reps=5):
    """``profile LABEL``: the kernel profile alone (best of ``reps`` rounds) on the grown
    packing at f = 0.60, into ``kernel_profile_LABEL`` (run with another frame_dem on
    PYTHONPATH to time another version of the kernel)."""
    pos, L = grown(n, 0.60)
    best = None
    for _ in range(reps):
        p = kernel_profile(pos, L)
        if best is None or p["dem_contact"]["seconds_per_step"] < best["dem_contact"]["seconds_per_step"]:
            best = {"dem_contact": p["dem_contact"]}
        if "dem_coube" not in best or p["dem_coube"]["seconds_per_step"] < best["dem_coube"]["seconds_per_step"]:
            best["dem_coube"] = p["dem_coube"]
    best["ratio_contact_over_coube"] = best["dem_contact"]["seconds_per_step"] / best["dem_coube"]["seconds_per_step"]
    best.update({"n": n, "rounds": reps, "loadavg": os.getloadavg(), "frame_dem": P.__file__})
    doc = json.load(open(OUT)) if os.path.exists(OUT) else {}
    doc[f"kernel_profile_{label}"] = best
    with open(OUT, "w") as fh:
        json.dump(doc, fh, indent=1)
    print(label, best, flush=True)


def main():
    if len(sys.argv) > 2 and sys.argv[1] == "profile":
        return profile_only(sys.argv[2])
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 10000
    first = int(sys.argv[2]) if len(sys.argv) > 2 else 5000
    max_steps = int(sys.argv[3]) if len(sys.argv) > 3 else 40000
    densities = [float(x) for x in sys.argv[4].split(",")] if len(sys.argv) > 4 else [0.60, 0.64]
    methods = sys.argv[5].split(",") if len(sys.argv) > 5 else ["fire", "damped"]
    doc = json.load(open(OUT)) if os.path.exists(OUT) else {}
    doc.setdefault("runs", {})
    command = "python bench/bench_packing_fire.py " + " ".join(sys.argv[1:])
    doc["numba_num_threads"] = os.environ.get("NUMBA_NUM_THREADS")
    for f in densities:
        t = time.perf_counter()
        pos, L = grown(n, f)
        key = f"N{n}_f{f:.2f}"
        run = {"n": n, "f": f, "command": command, "grow_seconds": time.perf_counter() - t}
        run["loadavg_start"] = os.getloadavg()
        if f == 0.60 and "kernel_profile" not in doc:
            doc["kernel_profile"] = {**kernel_profile(pos, L), "n": n, "loadavg": os.getloadavg()}
            print("kernel", doc["kernel_profile"], flush=True)
        run = {**run, **doc["runs"].get(key, {})}  # a run of other methods adds to the same entry
        for method in methods:
            run[method] = step3(pos, L, method, first, max_steps)
            run[f"{method}_command"] = command
            doc["runs"][key] = run
            os.makedirs(HERE, exist_ok=True)
            with open(OUT, "w") as fh:
                json.dump(doc, fh, indent=1)


if __name__ == "__main__":
    main()
