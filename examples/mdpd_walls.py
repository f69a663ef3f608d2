"""MDPD liquid between walls (thesis 4.2): the three wall kinds, then Couette
flow between moving rough walls with its Navier slip lengths.

    .venv/bin/python examples/mdpd_walls.py [--out runs/mdpd_walls]

Writes runs/mdpd_walls/{kinds,couette}/ (H5MD trajectories per kind, summary.json,
mdpd_wall.png); about 2 minutes on 2 cores.
"""

import argparse
import os

import frame


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="runs/mdpd_walls")
    a = ap.parse_args()
    res = frame.scene("mdpd.wall").run(out=os.path.join(a.out, "kinds"), overwrite=True)
    for kind in ("rough", "amorphous", "fcc"):
        o, t = res[f"{kind}_density_overshoot"], res[f"{kind}_liquid_temperature"]
        print(f"{kind:10s} density overshoot {o.value:+.3f} ± {o.error:.3f}   liquid T {t.value:.4f} ± {t.error:.4f}")
    res = frame.scene("mdpd.wall", kinds="rough", shear_velocity=1.0, n_steps=3000).run(
        out=os.path.join(a.out, "couette"), overwrite=True
    )
    for side in ("lower", "upper"):
        ls = res[f"rough_slip_length_{side}"]
        print(f"Couette U = 1: slip length at the {side} wall {ls.value:.2f} ± {ls.error:.2f} r_c")


if __name__ == "__main__":
    main()
