"""DEM die pressing: the scene (SI units in, SI results out) and the model by hand in reduced units.

Run:  .venv/bin/python examples/dem_pressing.py [--out runs/example-dem-pressing] [--n 3000]
"""

import argparse

import frame
from frame_dem.observables import PressingObservable
from frame_dem.pressing import die_packing, pressing_model, sound_speed_reduced


def main(out, n):
    # 1. the scene: 45 % packing in a cylindrical die, 370 MPa on the punch
    res = frame.scene("dem.pressing", n_particles=n).run(out=f"{out}/scene", overwrite=True)
    for k in (
        "final_relative_density",
        "final_mean_coordination",
        "axial_to_radial_stress_ratio",
        "final_sigma_zz",
        "final_sigma_rr",
        "storakers_sigma_zz",
        "storakers_sigma_rr",
        "simulated_time",
    ):
        print(f"{k:32s} {res[k].value:.4g} {res[k].unit}")

    # 2. by hand, reduced units (R = sigma_N = m = 1): P / sigma_N = 0.5, punch at 1 % of the sound speed
    pos, rad, r_die, h = die_packing(300, 0.45, seed=2, n_contact=500)
    system, ff, integ = pressing_model(
        pos, rad, r_die, h, pressure=0.5, punch_speed=0.01 * sound_speed_reduced(), dt=0.02
    )
    obs = PressingObservable(every=200)
    sim = frame.Simulation(system, ff, integ, observables=[obs])
    sim.run(20000)
    print(
        "by hand: density",
        round(obs.array("relative_density")[-1], 3),
        "sigma_zz/P",
        round(obs.array("sigma_zz")[-1] / 0.5, 3),
        "sigma_zz/sigma_rr",
        round(obs.array("sigma_zz")[-1] / obs.array("sigma_rr")[-1], 2),
    )


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="runs/example-dem-pressing")
    ap.add_argument("--n", type=int, default=3000)
    a = ap.parse_args()
    main(a.out, a.n)
