"""MDPD static and dynamic wetting (thesis 4.2–4.3): θ₀ by Young and by the
meniscus fit at one A_sl, slip in Couette flow at several wall speeds, and the
dynamic contact angle at one wall speed.

    .venv/bin/python examples/mdpd_wetting.py [--A_sl -35] [--out runs/mdpd_wetting]

Writes runs/mdpd_wetting/{young,meniscus,couette,dynamic}/ (summary.json, PNG
plots, H5MD trajectories); about 10 minutes on 2 cores. For θ₀(A_sl) and L_s(A_sl)
in one table: ``frame sweep mdpd.young,mdpd.meniscus --param A_sl=-40,-37.5,-35,-32.5
--with k_s=12.5,3,3,3 --metric contact_angle``.
"""

import argparse
import os

import frame


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--A_sl", type=float, default=-35.0)
    ap.add_argument("--out", default="runs/mdpd_wetting")
    a = ap.parse_args()
    k_s = 12.5 if a.A_sl <= -40 else 3.0
    y = frame.scene("mdpd.young", A_sl=a.A_sl, k_s=k_s).run(out=os.path.join(a.out, "young"), overwrite=True)
    m = frame.scene("mdpd.meniscus", A_sl=a.A_sl, k_s=k_s).run(out=os.path.join(a.out, "meniscus"), overwrite=True)
    for name, r in (("Young", y), ("meniscus", m)):
        t = r["contact_angle"]
        print(f"theta_0 by {name:8s}: {t.value:5.1f} ± {t.error:.1f} deg")
    c = frame.scene("mdpd.couette", A_sl=a.A_sl, k_s=k_s).run(out=os.path.join(a.out, "couette"), overwrite=True)
    ls = c["slip_length"]
    print(
        f"Couette slip length {ls.value:.2f} ± {ls.error:.2f} r_c (chi2/dof over U: {c['slip_length_chi2'].value:.2f})"
    )
    d = frame.scene("mdpd.dynamic_contact_angle", A_sl=a.A_sl, k_s=k_s).run(
        out=os.path.join(a.out, "dynamic"), overwrite=True
    )
    t = d["contact_angle_dynamic"]
    print(
        f"theta_D at Ca = {d['capillary_number'].value:.3f}: {t.value:.1f} ± {t.error:.1f} deg "
        f"(steady: {bool(d['steady'].value)})"
    )


if __name__ == "__main__":
    main()
