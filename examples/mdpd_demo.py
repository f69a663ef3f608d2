"""MDPD demo: the three calibration scenes at the thesis parameters (kernel
warren) and one figure with the slab density profile, both Poiseuille
parabolas with their fits, and g(r).

    .venv/bin/python examples/mdpd_demo.py                 # small, ~2 min on 2 cores
    .venv/bin/python examples/mdpd_demo.py --size medium   # the numbers of the plugin README (~15 min)

Writes runs/mdpd_demo/<scene>/ (H5MD, summary.json, PNG) and
runs/mdpd_demo/mdpd_demo.png, and prints ∂p/∂ρ, σ, ρ_l and η with errors.
"""

from __future__ import annotations

import argparse
import json
import os

import numpy as np

import frame

SIZES = {
    "small": {
        "mdpd.bulk": dict(L=5.0, scan="5.6,6.0,6.4", n_equil=500, n_steps=2000),
        "mdpd.slab": dict(L_xy=6.0, L_z=20.0, width=8.0, n_equil=1000, n_steps=3000),
        "mdpd.poiseuille": dict(L_xy=5.0, L_z=14.0, g=0.08, n_equil=2000, n_steps=3000),
    },
    "medium": {
        "mdpd.bulk": dict(L=6.0, scan="5.5,5.75,6.0,6.25,6.5", n_equil=1000, n_steps=5000),
        "mdpd.slab": dict(L_xy=8.0, L_z=24.0, width=10.0, bins=96, n_equil=2000, n_steps=20000),
        "mdpd.poiseuille": dict(L_xy=6.0, L_z=16.0, g=0.05, n_equil=3000, n_steps=20000),
    },
}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", choices=sorted(SIZES), default="small")
    ap.add_argument("--out", default="runs/mdpd_demo")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--only", default="", help="comma-separated scene names")
    a = ap.parse_args(argv)
    res = {}
    for name, kw in SIZES[a.size].items():
        if a.only and name not in a.only.split(","):
            continue
        # the thread count is a backend option (frame run ... --backend-option threads=N)
        sc = frame.scene(name, backend_options={"threads": a.threads} if a.threads else {}, **kw)
        res[name] = sc.run(out=os.path.join(a.out, name.replace(".", "_")), progress=False, overwrite=True)
        print(
            name,
            {
                k: repr(v)
                for k, v in res[name].scalars().items()
                if k
                in (
                    "pressure",
                    "dp_drho",
                    "warren_eos_dp_drho",
                    "surface_tension",
                    "liquid_density",
                    "vapour_density",
                    "viscosity",
                    "temperature",
                    "n_particles",
                )
            },
            flush=True,
        )
    summary = {n: {k: v.to_dict() for k, v in r.scalars().items()} for n, r in res.items()}
    with open(os.path.join(a.out, f"numbers_{a.size}.json"), "w") as fh:
        json.dump({"size": a.size, "parameters": SIZES[a.size], "results": summary}, fh, indent=2, default=float)
    plot(res, os.path.join(a.out, "mdpd_demo.png"))


def plot(res, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(15, 4))
    if "mdpd.slab" in res:
        r = res["mdpd.slab"]
        ax[0].errorbar(r["profile_z"].value, r["profile_density"].value, r["profile_density"].error, lw=1)
        ax[0].set_xlabel("z [r_c]")
        ax[0].set_ylabel("rho(z) [r_c^-3]")
        s = r["surface_tension"]
        ax[0].set_title(f"slab: sigma = {s.value:.2f} ± {s.error:.2f}, rho_l = {r['liquid_density'].value:.3f}")
    if "mdpd.poiseuille" in res:
        r = res["mdpd.poiseuille"]
        z = np.asarray(r["profile_z"].value)
        ax[1].errorbar(z, r["profile_velocity"].value, r["profile_velocity"].error, fmt="o", ms=3, label="v_x(z)")
        Lz = z[-1] + z[0]
        for key, zz in (("fit_lower", np.linspace(0, Lz / 2, 50)), ("fit_upper", np.linspace(Lz / 2, Lz, 50))):
            c = r[key].value
            ax[1].plot(zz, c[0] + c[1] * zz + c[2] * zz**2, label=key.replace("_", " "))
        e = r["viscosity"]
        ax[1].set_title(f"double Poiseuille: eta = {e.value:.2f} ± {e.error:.2f}")
        ax[1].set_xlabel("z [r_c]")
        ax[1].set_ylabel("v_x [r_c/tau]")
        ax[1].legend(fontsize=8)
    if "mdpd.bulk" in res:
        r = res["mdpd.bulk"]
        ax[2].plot(r["rdf_r"].value, r["rdf"].value)
        ax[2].axhline(1, color="k", lw=0.5)
        d = r["dp_drho"]
        ax[2].set_title(f"bulk rho=6: g(r); dp/drho = {d.value:.1f} ± {d.error:.1f}")
        ax[2].set_xlabel("r [r_c]")
        ax[2].set_ylabel("g(r)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print("figure:", path)


if __name__ == "__main__":
    main()
