"""Re-run the analysis of atomistic.contact_line on a finished run's stored observable
state (the block maps, stress maps and series in its last production checkpoint), with
the current code and optional overrides of analysis parameters (exclude, dz_theta,
flow_cell, theta_max, sigma, eta, rho). Writes the plots and results.json to
DIR/reanalysed/ and prints the scalar results. Not a test.

Usage: .venv/bin/python bench/atomistic_contact_line_reanalyse.py DIR [name=value ...]
"""

import glob
import json
import os
import sys

import h5py
import numpy as np

from frame_atomistic.contact_line import AtomisticContactLine, SlugProbe
from frame_atomistic.observables import LocalStress

d = sys.argv[1]
params = json.load(open(f"{d}/summary.json"))["parameters"]
names = {q.name: q for q in AtomisticContactLine.parameters}
for a in sys.argv[2:]:
    k, v = a.split("=", 1)
    params[k] = names[k].kind(v)
sc = AtomisticContactLine(**{k: v for k, v in params.items() if k in names})
s = sc.build_system()
L = s.box.lengths
with h5py.File(sorted(glob.glob(f"{d}/checkpoints/*-contact-line-production.h5"))[-1], "r") as f:
    st = {}
    f["observables/slug"].visititems(lambda n, o: st.__setitem__(n, o[()]) if isinstance(o, h5py.Dataset) else None)
stress = None
if "stress_maps" in st and len(st["stress_maps"]):
    nz, nx = st["stress_maps"].shape[1:]
    stress = LocalStress(params["stress_every"], bins=(nx, nz), gold=True)
probe = SlugProbe(params["sample_every"], L, (1, 1), 1, stress, 1, 1)
probe.set_state(st)
g = sc.acceleration()
res = sc.analyse(probe, s, g)
out = os.path.join(d, "reanalysed")
os.makedirs(out, exist_ok=True)
sc.plot(res, out)
for k, r in res.items():
    if np.ndim(r.value) == 0:
        print(f"{k:40s} {r.value} ± {r.error} {r.unit}")
with open(os.path.join(out, "results.json"), "w") as fh:
    json.dump(
        {
            k: {
                "value": np.asarray(r.value).tolist() if not isinstance(r.value, list) else r.value,
                "error": None if r.error is None else np.asarray(r.error).tolist(),
                "unit": r.unit,
            }
            for k, r in res.items()
        },
        fh,
        indent=1,
        default=float,
    )
