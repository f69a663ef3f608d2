"""dem.sintering at the paper size: eta = 0.1 and eta = 0 on the same ~20 000-particle green
body, drawn together from their trajectories (not a test). Runs (one core each):

    frame run dem.sintering --preset paper --set etas=0.1 --set n_contact_max=40000 \\
        --out runs/sint_paper_eta01
    python -c "import h5py; f = h5py.File('runs/sint_paper_eta01/trajectory_eta0.1.h5'); \\
        h5py.File('runs/sint_paper_green.h5', 'w')['particles/all/position/value'] = \\
        f['particles/all/position/value'][:1]"
    frame run dem.sintering --preset paper --set etas=0 --set n_steps=200 --set sample_every=5 \\
        --set green_body=runs/sint_paper_green.h5 --out runs/sint_paper_eta0
    .venv/bin/python bench/dem_sintering_paper.py      # -> docs/dem_sintering_paper.png, bench/results/...json

Reports per eta: steps, final rho/rho0 and time, rho_dot_t / rho_dot_n (mean and standard
error of the samples after the first 10 % of the densification), Z of the inner half from
start to end against Arzt (3.23), and the time each needs to the smaller final rho/rho0.
"""

from __future__ import annotations

import argparse
import json
import os

import h5py
import numpy as np

from frame_dem.sintering import ARZT_C, ARZT_Z0, arzt_coordination


def load(path):
    with h5py.File(path, "r") as f:
        # dem_sintering: the Simulation's observable; sintering: files of the loop it replaced
        g = f["observables/dem_sintering"] if "dem_sintering" in f["observables"] else f["observables/sintering"]
        d = {k: g[k]["value"][()] for k in g}
        d["time"] = g["rho_ratio"]["time"][()]
        d["step"] = g["rho_ratio"]["step"][()]
        d["n"] = f["particles/all/position/value"].shape[1]
    return d


def summarise(d, common):
    r = d["rate_t"] / d["rate_n"]
    late = d["rho_ratio"] > 1 + 0.1 * (d["rho_ratio"][-1] - 1)
    return {
        "particles": int(d["n"]),
        "steps": int(d["step"][-1]),
        "rho_ratio_final": float(d["rho_ratio"][-1]),
        "time_final": float(d["time"][-1]),
        "tangential_over_radial": float(r[late].mean()),
        "tangential_over_radial_error": float(r[late].std(ddof=1) / np.sqrt(late.sum())),
        "z_inner_start": float(d["z_inner"][0]),
        "z_inner_end": float(d["z_inner"][-1]),
        "z_arzt_end": float(arzt_coordination(d["rho_ratio"][-1], ARZT_Z0, ARZT_C)),
        "bonds_broken": int(d["bonds_broken"][-1]),
        "cg_iterations_mean": float(d["iterations"].mean()),
        "time_to_rho_common": float(np.interp(common, d["rho_ratio"], d["time"])),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--runs", default="0.1:runs/sint_paper_eta01/trajectory_eta0.1.h5,0:runs/sint_paper_eta0/trajectory_eta0.h5"
    )
    ap.add_argument("--png", default="docs/dem_sintering_paper.png")
    ap.add_argument("--json", default="bench/results/dem_sintering_paper.json")
    a = ap.parse_args()
    runs = {eta: load(path) for eta, path in (x.split(":", 1) for x in a.runs.split(","))}
    common = min(d["rho_ratio"][-1] for d in runs.values())
    rows = {eta: summarise(d, common) for eta, d in runs.items()}
    for eta, row in rows.items():
        print(
            f"eta = {eta}:", ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in row.items())
        )
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(15, 4.5))
    for eta, d in runs.items():
        lab = f"eta = {eta} ({rows[eta]['steps']} steps)"
        ax[0].loglog(d["time"][1:], d["rho_ratio"][1:] - 1, label=lab)
        ax[1].semilogy(d["rho_ratio"], d["rate_t"] / d["rate_n"], label=lab)
        ax[2].plot(d["rho_ratio"], d["z_inner"], label=lab)
    xs = np.linspace(1.0, max(d["rho_ratio"].max() for d in runs.values()), 50)
    ax[2].plot(xs, arzt_coordination(xs, ARZT_Z0, ARZT_C), "k--", label=f"Arzt (3.23), Z0 = {ARZT_Z0}, C = {ARZT_C}")
    ax[0].set_xlabel("t [k_B T R^4/(gamma_s Omega delta D_b)]")
    ax[0].set_ylabel("rho/rho0 - 1")
    ax[1].set_xlabel("rho / rho0")
    ax[1].set_ylabel("rho_dot_t / rho_dot_n")
    ax[2].set_xlabel("rho / rho0")
    ax[2].set_ylabel("Z, inner half")
    n = next(iter(rows.values()))["particles"]
    fig.suptitle(f"dem.sintering, paper size: {n}-particle cube cut from a 60 % packing, same body for both eta")
    for x in ax:
        x.legend(fontsize=8)
    fig.tight_layout()
    os.makedirs(os.path.dirname(a.png) or ".", exist_ok=True)
    fig.savefig(a.png, dpi=100)
    os.makedirs(os.path.dirname(a.json) or ".", exist_ok=True)
    with open(a.json, "w") as f:
        json.dump({"benchmark": "dem_sintering_paper", "rho_common": float(common), "runs": rows}, f, indent=1)
    print("wrote", a.png, a.json)


if __name__ == "__main__":
    main()
