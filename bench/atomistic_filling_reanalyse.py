"""Re-run the analysis of atomistic.capillary_filling on a finished run's stored
observable state (the density maps and time series in its last checkpoint), with the
current code and optional parameter overrides (analysis parameters only: exclude,
theta_window, interface, c_window_*, sigma, eta, rho). Writes plots to DIR/reanalysed/
and prints the results. Not a test.

Usage: .venv/bin/python bench/atomistic_filling_reanalyse.py DIR [name=value ...]
"""

import json
import sys

import h5py
import numpy as np

from frame_atomistic.filling import AtomisticCapillaryFilling, FillingProbe

d = sys.argv[1]
params = json.load(open(f"{d}/summary.json"))["parameters"]
over = dict(a.split("=") for a in sys.argv[2:])
kinds = {q.name: q.kind for q in AtomisticCapillaryFilling.parameters}
for k, v in over.items():
    params[k] = kinds[k](v)
sc = AtomisticCapillaryFilling(
    **{k: v for k, v in params.items() if k in {q.name for q in AtomisticCapillaryFilling.parameters}}
)
s = sc.build_system()
import glob  # noqa: E402

f = h5py.File(sorted(glob.glob(f"{d}/checkpoints/*-capillary-filling.h5"))[-1], "r")
st = {}
f["observables/filling"].visititems(lambda n, o: st.__setitem__(n, o[()]) if isinstance(o, h5py.Dataset) else None)
probe = FillingProbe(params["sample_every"], sc._asm.info, s.box.lengths, (1, 1), params["block"])
probe.set_state(st)
res = sc.analyse(probe, s)
np.set_printoptions(precision=1, suppress=True, linewidth=160)
print("th", res["contact_angle_dynamic_series"].value)
for k in (
    "rise_height",
    "contact_angle_dynamic_first",
    "contact_angle_dynamic_mean",
    "early_speed",
    "early_speed_56_theta0",
    "early_speed_56_theta_mean",
    "washburn_alpha",
    "washburn_offset",
    "washburn_alpha_lw_theta0",
    "washburn_alpha_lw_theta_mean",
):
    print(k, res[k].value, res[k].error)
import os  # noqa: E402

os.makedirs(os.path.join(d, "reanalysed"), exist_ok=True)
sc.plot(res, os.path.join(d, "reanalysed"))
with open(os.path.join(d, "reanalysed", "results.json"), "w") as fh:
    json.dump(
        {
            k: {
                "value": np.asarray(r.value).tolist(),
                "error": None if r.error is None else float(r.error),
                "unit": r.unit,
            }
            for k, r in res.items()
        },
        fh,
        indent=1,
        default=float,
    )
