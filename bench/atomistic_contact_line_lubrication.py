"""The lubrication comparison of atomistic.dynamic_contact_angle on a finished
atomistic.contact_line run: the advancing contour of its all-blocks map (rows of
0.1 nm, both walls folded, from the first layer's peak), made single-valued by
dynamic_angle.smooth_contour, Π_s (5.26) from it, and (5.20) shot from (h_SP, m_SP)
without and with Π_s, against the run's θ_A. The run's results come from
DIR/summary.json or, with --summary PATH, from a re-analysis of it (``frame analyse
DIR --set exclude=0`` writes DIR/analyses/exclude=0/summary.json). Not a test;
minutes per h_SP.

Usage: .venv/bin/python bench/atomistic_contact_line_lubrication.py DIR [--summary PATH] [h_sp ...]
(h_sp in nm, default 1.0)
"""

import json
import sys

import numpy as np

from frame_atomistic.contact_line import AtomisticContactLine, find_layers, fold_to_wall, rebin_x, slug_menisci
from frame_atomistic.dynamic_angle import lubrication_angles, meniscus_contour

d = sys.argv[1]
rest = sys.argv[2:]
summary = f"{d}/summary.json"
if rest[:1] == ["--summary"]:
    summary, rest = rest[1], rest[2:]
h_sps = [float(v) for v in rest] or [1.0]
params = json.load(open(f"{d}/summary.json"))["parameters"]
names = {q.name for q in AtomisticContactLine.parameters}
sc = AtomisticContactLine(**{k: v for k, v in params.items() if k in names})
sc.build_system()
lo, hi = sc._asm.info["surface_z"]
r = json.load(open(summary))["results"]
m = np.load(f"{d}/contact_line_maps.npz")
maps, L = m["maps"], m["box"]
nz, nx = maps.shape[2:]
xi = (np.arange(nx) + 0.5) * L[0] / nx - L[0] / 2
z = (np.arange(nz) + 0.5) * L[2] / nz
rho = maps[:, 0].mean(0)
f = max(1, int(round(0.1 / (L[2] / nz))))
zt, rt = rebin_x(z[None, :], f)[0] / f, rebin_x(rho.T, f).T / f
_, _, (adv, _) = slug_menisci(rt, xi, zt, (lo, hi), 0.5 * 0.1, params["slug_length"])
dd, _ = fold_to_wall(z, (lo, hi))
inside = (z > lo) & (z < hi)
peaks, bounds = find_layers(dd[inside], rho[:, np.abs(xi) < 0.25 * params["slug_length"]].mean(1)[inside], 3)
x, h = meniscus_contour(adv, (lo, hi), r["contact_line_position"]["value"])
keep = h >= peaks[0]
ca, ca_m = r["capillary_number"]["value"], r["capillary_number_monolayer"]["value"]
print(
    f"Ca = {ca:.3f}, Ca_M = {ca_m:.3f}, θ_A = {r['contact_angle_advancing']['value']:.1f} ± "
    f"{r['contact_angle_advancing']['error']:.1f}°, layers {np.round(peaks, 2)}, bounds {np.round(bounds, 2)}"
)
for h_sp in h_sps:
    q = lubrication_angles(
        x[keep], h[keep], bounds, params["width"], ca, ca_m, 0.43, 0.0, params["sigma"] * 1e-3, h_sp, 2.0
    )
    print(
        f"h_SP = {h_sp} nm: m_SP = {q['m_sp']:.3f}, (5.20) without Π_s {q['theta_no_pi']:.1f}°, with Π_s "
        f"{q['theta_pi']:.1f}° (Fermi gaps {q['gap_width']} nm)"
    )
