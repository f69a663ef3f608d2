"""Step 3 of the packing generator: Z against contact-formation steps, and
what sets its rate (DEM README, "Why Z converges slowly").

    .venv/bin/python bench/dem_contact_convergence.py history 10000 0.64 150000
    .venv/bin/python bench/dem_contact_convergence.py variants            # N = 2000, f = 0.64

``history``: geometric checks (n, 2n, 4n ... steps) of the quenched mean
coordination Z with the criterion switched off (tolerance 1e-9), one line per
check, JSON in bench/results/dem_contact_<N>_<f>.json. ``variants``: the same
grown packing, 60 000 steps of step 3 with dt, gamma, restart interval and
displacement cap varied; Z at every check.
"""

import json
import os
import sys
import time

import numpy as np

from frame import Box
from frame_dem import packing as P

HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results")


def history(n, f, cap, first=5000, seed=1):
    h = P.ContactHistory(report=lambda h: print(h.steps[-1], round(h.z[-1], 4), round(h.connected[-1], 4), flush=True))
    log = P.PackingLog()
    t = time.time()
    P.generate_packing(
        n, f, seed=seed, n_contact=first, contact_tolerance=1e-9, n_contact_max=cap, contact_history=h, log=log
    )
    doc = {
        "n": n,
        "f": f,
        "seed": seed,
        "wall_seconds": time.time() - t,
        "steps": h.steps,
        "z": h.z,
        "connected": h.connected,
        "log": log.__dict__,
    }
    os.makedirs(HERE, exist_ok=True)
    with open(os.path.join(HERE, f"dem_contact_{n}_{f}.json"), "w") as fh:
        json.dump(doc, fh, indent=1)
    print("wall", doc["wall_seconds"])


def variants(n=2000, f=0.64, seed=1):
    pos, L = P.fcc_fill(n, f, seed)
    pos = P.shake(pos, L, n_steps=500, seed=seed)
    pos = np.mod(P.grow(pos, L, ds=1e-4, seed=seed), L)
    box = Box([L, L, L])
    cases = {
        "base": {},
        "gamma0.1": {"gamma": 0.1},
        "gamma10": {"gamma": 10.0},
        "dt2e-3": {"dt": 2e-3},
        "dt5e-4": {"dt": 5e-4},
        "cap0.5": {"cap": 0.5},
        "noquench": {"n_quench": 0},
    }
    for name, kw in cases.items():
        h = P.ContactHistory()
        t = time.time()
        P.form_contacts(pos, box, np.ones(n), n_steps=5000, tolerance=1e-9, max_steps=60000, history=h, **kw)
        print(
            name, f"{time.time() - t:.0f}s", " ".join(f"{s // 1000}k:{z:.3f}" for s, z in zip(h.steps, h.z)), flush=True
        )


if __name__ == "__main__":
    if sys.argv[1] == "history":
        history(int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]))
    else:
        variants()
