"""DEM random packing: the scene, then the three generator steps by hand, a gear cut-out and extents.

Run:  .venv/bin/python examples/dem_packing.py [--out runs/example-dem-packing] [--n 2000] [--density 0.6]
"""

import argparse

import numpy as np

import frame
from frame_dem import extent
from frame_dem import packing as P
from frame_dem.stats import packing_statistics, rdf_peaks


def main(out, n, f):
    # 1. the registered scene: H5MD + packing.txt + packing_stats.json + summary.json + packing.png
    res = frame.scene("dem.packing", n_particles=n, relative_density=f).run(out=f"{out}/scene", overwrite=True)
    print({k: res[k].value for k in ("relative_density", "mean_coordination", "connected_fraction")})
    print("p(Z):", np.round(res["p_z"].value[:11], 3))
    print("g(r) peaks [R]:", {k: res[f"rdf_peak_{k}"].value for k in ("first", "second_a", "second_b")})

    # 2. the generator by hand: fcc fill, Brownian gas (3.1), growth, contacts (3.2)
    pos, L = P.fcc_fill(n, f, seed=2)
    pos = P.shake(pos, L, n_steps=500, seed=2)
    pos = np.mod(P.grow(pos, L, seed=2), L)
    box = frame.Box([L] * 3)
    pos = np.mod(P.form_contacts(pos, box, np.ones(n)), L)
    st = packing_statistics(pos, np.ones(n), box, volume=box.volume)
    print("by hand: Z =", round(st["mean_coordination"], 3), "peaks", rdf_peaks(st["rdf_r"], st["rdf"]))

    # 3. a gear cut out of the periodic block, surface bonded by a short non-periodic step 3
    gp, gr = P.cut_out(pos, np.ones(n), box, "gear", 0.45 * L, height=0.9 * L, n_bond=1000)
    gs = packing_statistics(gp, gr, None)
    print(f"gear: {len(gp)} particles, Z = {gs['mean_coordination']:.2f}, connected {gs['connected_fraction']:.3f}")
    print(
        "gear extents: height (3.26) =",
        round(extent.rod_length(gp[:, 2]), 2),
        "R, radius (3.32) =",
        round(extent.disc_radius(gp[:, :2]), 2),
        "R",
    )


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="runs/example-dem-packing")
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--density", type=float, default=0.60)
    a = ap.parse_args()
    main(a.out, a.n, a.density)
