"""p_zz of an MDPD slab against the time step: which kinetic/virial combination
satisfies mechanical equilibrium (p_zz = vapour pressure ≈ 0)?

Per sample the global tensors (diagonal) are recorded separately:
K_v = Σ m v⊗v at t+δt, K_mid = the drift kinetic ½m(v_{n+½}² + v_{n+3/2}²),
W_C (conservative), W_D (dissipative), W_R (random) at x(t+δt).

    .venv/bin/python bench/mdpd_pzz_dt.py --dt 0.01 --steps 20000 --out runs/pzz_dt
"""

import argparse
import json
import os
import time

import numpy as np

import frame
from frame import Observable, block_average
from frame_mdpd import DPDVelocityVerlet, mdpd_term


class Parts(Observable):
    name = "parts"
    requires = frozenset(
        {
            "velocities",
            "positions",
            "per_particle_virial",
            "mdpd_dissipative_virial",
            "mdpd_random_virial",
            "dpd_drift_kinetic",
        }
    )

    def setup(self, sim):
        self.V = sim.system.box.volume

    def sample(self, st):
        v = np.asarray(st.velocities)
        kv = (st.masses[:, None] * v * v).sum(0)
        d = [0, 3, 5]
        km = st.extra["dpd_drift_kinetic"][:, d].sum(0)
        wc = st.extra["per_particle_virial"][:, d].sum(0)
        wd = st.extra["mdpd_dissipative_virial"][:, d].sum(0)
        wr = st.extra["mdpd_random_virial"][:, d].sum(0)
        return {"kv": kv / self.V, "km": km / self.V, "wc": wc / self.V, "wd": wd / self.V, "wr": wr / self.V}


def run(dt, steps, Lxy, Lz, width, seed, equil_time=20.0, every=10):
    L = np.array([Lxy, Lxy, Lz])
    n = int(round(6.0 * Lxy * Lxy * width))
    rng = np.random.default_rng(seed)
    pos = np.column_stack([rng.random(n) * Lxy, rng.random(n) * Lxy, 0.5 * Lz + (rng.random(n) - 0.5) * width])
    s = frame.System(pos, frame.Box(L), velocities=frame.maxwell_boltzmann(np.ones(n), 1.0, seed), units="dpd")
    ff = frame.ForceField([mdpd_term()])
    be = frame.NumbaBackend(threads=1)
    sim = frame.Simulation(s, ff, DPDVelocityVerlet(dt=0.0025, gamma=18.0, seed=seed, noise="uniform"), backend=be)
    sim.run(200)
    sim = frame.Simulation(sim.to_system(), ff, DPDVelocityVerlet(dt=dt, gamma=18.0, seed=seed + 1), backend=be)
    sim.run(int(round(equil_time / dt)))
    obs = Parts(every=every)
    prof = frame.Thermo(every=every)
    sim = frame.Simulation(
        sim.to_system(), ff, DPDVelocityVerlet(dt=dt, gamma=18.0, seed=seed + 2), backend=be, observables=[obs, prof]
    )
    t0 = time.time()
    sim.run(steps)
    out = {"dt": dt, "steps": steps, "n": n, "L": L.tolist(), "width": width, "seed": seed, "wall": time.time() - t0}
    a = {k: np.array(obs.series[k]) for k in obs.series}
    combos = {
        "Kv+WC": a["kv"] + a["wc"],
        "Kv+Wall": a["kv"] + a["wc"] + a["wd"] + a["wr"],
        "Kmid+Wall": a["km"] + a["wc"] + a["wd"] + a["wr"],
        "Kmid+WC": a["km"] + a["wc"],
        "Kmid+WC+WD": a["km"] + a["wc"] + a["wd"],
        "WD": a["wd"],
        "WR": a["wr"],
        "Kmid-Kv": a["km"] - a["kv"],
    }
    for k, x in combos.items():
        pzz = block_average(x[:, 2])
        sig = block_average(0.5 * Lz * (x[:, 2] - 0.5 * (x[:, 0] + x[:, 1])))
        out[k] = {"p_zz": pzz, "sigma": sig}
    out["T"] = block_average(np.array(prof.series["temperature"]))
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--dt", type=float, nargs="+", default=[0.01])
    ap.add_argument("--time", type=float, default=100.0, help="production time [tau] per dt")
    ap.add_argument("--Lxy", type=float, default=6.0)
    ap.add_argument("--Lz", type=float, default=18.0)
    ap.add_argument("--width", type=float, default=8.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default="runs/pzz_dt")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    for dt in a.dt:
        r = run(dt, int(round(a.time / dt)), a.Lxy, a.Lz, a.width, a.seed)
        print(json.dumps(r), flush=True)
        with open(os.path.join(a.out, f"dt{dt:g}.json"), "w") as f:
            json.dump(r, f, indent=1, default=float)
