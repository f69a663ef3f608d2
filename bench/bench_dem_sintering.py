"""Cost of one inertia-free sintering solve (thesis 3.21) against N, per method
(issue 16: one solve for 10^5 particles in < 10 s on 2 cores; the thesis'
dense SVD is O(N^3)).

Bodies: spheres of N particles cut from a periodic 60 % random packing
(``--block`` particles, dem.packing's generator, n_contact 10 000) tiled
periodically as often as needed (the tiling of a periodic packing is a valid
contact network), bonded at r < 2.001 R. Law: Parhami-McMeeking, phi = 75.5 deg,
eta = 0.1 (unique solution up to translations) and eta = 0 (floppy network:
minimum-norm CG only).

Per N and method: assembly, setup and solve seconds (cold start: zero initial
guess), iterations, relative residual |Mv - b|/|b| (tolerance 1e-8), memory of
M (+ factors or hierarchy where there are any) per particle; for ``cg`` and ``amg`` also a
warm-started solve after one Euler step (max displacement 2e-3 R) from the
previous velocities. SVD up to ``--svd-max`` particles. Two states per N: the green
body (every neck c_min) and a "sintered" one (shrunk affinely by 3 %: necks spread
over a decade, new bonds formed); the plot shows the sintered state (green-only
methods: SuperLU, SVD). JSON and a log-log plot. Run it on an idle machine.

    .venv/bin/python bench/bench_dem_sintering.py [--sizes 100,300,1000,3000,10000,30000,100000]
        [--json bench/results/dem_sintering_solver.json] [--plot docs/dem_sintering_solver.png]
"""

import argparse
import json
import os
import time

import numpy as np


def tiled_block(block, seed=1):
    from frame_dem.packing import generate_packing

    pos, _, box = generate_packing(block, 0.60, seed=seed, n_contact=10000, contact_tolerance=0.05, n_contact_max=20000)
    return np.mod(pos, box.lengths), float(box.lengths[0])


def sphere(pos, L, n):
    """The n particles nearest the centre of a k^3 tiling of the periodic block."""
    k = 1
    while len(pos) * k**3 < 1.3 * n:
        k += 1
    shifts = np.stack(np.meshgrid(*[np.arange(k)] * 3, indexing="ij"), -1).reshape(-1, 3) * L
    big = (pos[None] + shifts[:, None]).reshape(-1, 3)
    c = big.mean(0)
    d = ((big - c) ** 2).sum(1)
    return big[np.sort(np.argsort(d)[:n])]


def sintered(pos, factor=0.97):
    """A later-stage state: the body shrunk affinely by ``factor`` about its centre, so that bonds
    overlap by up to ~2 (1 - factor) x 2R (necks c^2 = 2R delta up to ~0.25 against c_min^2 = 0.0025:
    f_v spreads over three decades, as in a body a third of the way through densification)."""
    c = pos.mean(0)
    return c + factor * (pos - c)


def one(pos, eta, method, rtol=1e-8, warm=False):
    from frame_dem.inertia_free import assemble, solve_velocities
    from frame_dem.sintering import Bonds, SinteringLaw

    law = SinteringLaw(eta=eta)
    bonds = Bonds(len(pos))
    t0 = time.perf_counter()
    pairs, rij, r = bonds.update(pos, law)
    M, b = assemble(len(pos), pairs, rij, r, law)
    t_asm = time.perf_counter() - t0
    v, info = solve_velocities(M, b, pos, pairs, law, method, rtol=rtol, max_iter=50000, strict=False)
    row = {
        "method": method,
        "eta": eta,
        "n": len(pos),
        "bonds": len(pairs),
        "assembly_s": t_asm,
        "setup_s": info.seconds_setup,
        "solve_s": info.seconds_solve,
        "total_s": t_asm + info.seconds_setup + info.seconds_solve,
        "iterations": info.iterations,
        "residual": info.residual,
        "memory_bytes_per_particle": info.memory_bytes / len(pos),
        "selection": info.extra.get("selection"),
    }
    if warm:
        vmax = np.sqrt((v**2).sum(1)).max()
        pos2 = pos + v * (2e-3 / vmax)
        pairs, rij, r = bonds.update(pos2, law)
        M, b = assemble(len(pos), pairs, rij, r, law)
        amg = info.extra.get("amg")
        v2, info2 = solve_velocities(
            M, b, pos2, pairs, law, method, x0=v, rtol=rtol, max_iter=50000, amg=amg, strict=False
        )
        row.update(
            warm_iterations=info2.iterations,
            warm_solve_s=info2.seconds_solve + info2.seconds_setup,
            warm_residual=info2.residual,
            warm_reused_hierarchy=amg is not None,
        )
    return row


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="100,300,1000,3000,10000,30000,100000")
    ap.add_argument("--block", type=int, default=2000)
    ap.add_argument("--svd-max", type=int, default=500)
    ap.add_argument("--splu-max", type=int, default=10000)
    ap.add_argument("--jacobi-max", type=int, default=100000)
    ap.add_argument("--json", default="bench/results/dem_sintering_solver.json")
    ap.add_argument("--plot", default="docs/dem_sintering_solver.png")
    a = ap.parse_args()
    import numba

    t0 = time.perf_counter()
    block, L = tiled_block(a.block)
    rows = []
    for n in [int(x) for x in a.sizes.split(",")]:
        green = sphere(block, L, n)
        for state, pos in (("green", green), ("sintered", sintered(green))):
            plan = [(0.1, "cg", True), (0.1, "amg", True), (0.0, "cg", False)]
            if n <= a.jacobi_max:
                plan.append((0.1, "jacobi", False))
            if n <= a.splu_max and state == "green":
                plan.append((0.1, "splu", False))
            if n <= a.svd_max and state == "green":
                plan.append((0.1, "svd", False))
            for eta, m, warm in plan:
                row = one(pos, eta, m, warm=warm)
                row["state"] = state
                rows.append(row)
                print(json.dumps({k: (round(v, 4) if isinstance(v, float) else v) for k, v in row.items()}), flush=True)
    doc = {
        "benchmark": "dem_sintering_solver",
        "block": a.block,
        "rtol": 1e-8,
        "machine": {"cpus": os.cpu_count(), "numba_threads": numba.config.NUMBA_NUM_THREADS},
        "wall_seconds": time.perf_counter() - t0,
        "rows": rows,
    }
    os.makedirs(os.path.dirname(a.json), exist_ok=True)
    with open(a.json, "w") as fh:
        json.dump(doc, fh, indent=1)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
    for (eta, m), style in {
        (0.1, "cg"): "o-",
        (0.1, "amg"): "s-",
        (0.1, "jacobi"): "^-",
        (0.1, "splu"): "d-",
        (0.1, "svd"): "k*-",
        (0.0, "cg"): "o--",
    }.items():
        rr = [r for r in rows if r["method"] == m and r["eta"] == eta and r["state"] == "sintered"] or [
            r for r in rows if r["method"] == m and r["eta"] == eta
        ]
        if not rr:
            continue
        lab = {
            "cg": "CG + block Jacobi",
            "amg": "CG + pyamg SA",
            "jacobi": "CG + Jacobi (baseline)",
            "splu": "SuperLU (regularised)",
            "svd": "dense SVD (thesis)",
        }[m]
        lab = "CG from zero (min. norm), eta = 0" if eta == 0 else lab + ", eta = 0.1"
        ax[0].loglog([r["n"] for r in rr], [r["total_s"] for r in rr], style, label=lab)
        ax[1].loglog([r["n"] for r in rr], [r["memory_bytes_per_particle"] for r in rr], style, label=lab)
        if m in ("cg", "amg") and eta > 0:
            ax[0].loglog(
                [r["n"] for r in rr],
                [r["warm_solve_s"] for r in rr],
                style.replace("-", ":"),
                label=lab.split(",")[0] + ", warm start",
            )
    ax[0].axhline(10, color="grey", lw=0.8)
    ax[0].set_xlabel("N")
    ax[0].set_ylabel("seconds per solve (assembly + setup + solve)")
    ax[1].set_xlabel("N")
    ax[1].set_ylabel("bytes per particle")
    ax[0].legend(fontsize=7)
    ax[1].legend(fontsize=7)
    fig.tight_layout()
    os.makedirs(os.path.dirname(a.plot), exist_ok=True)
    fig.savefig(a.plot, dpi=100)


if __name__ == "__main__":
    main()
