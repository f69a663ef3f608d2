#!/usr/bin/env bash
# The atomistic.capillary_filling default preset on dry and pre-wetted gold, SEEDS seeds each
# (default 2): runs/atomistic-filling/<surface>-s<seed>/ (summary.json, plots, trajectory.h5).
# About 8 minutes per run on 2 cores. Usage: bash bench/atomistic_filling_runs.sh [SEEDS] [extra --set ...]
set -euo pipefail
cd "$(dirname "$0")/.."
seeds=${1:-2}; shift || true
out=runs/atomistic-filling
mkdir -p "$out"
for seed in $(seq 1 "$seeds"); do
  for surface in dry prewet; do
    d="$out/$surface-s$seed"
    .venv/bin/frame run atomistic.capillary_filling --set surface="$surface" --set seed="$seed" "$@" \
      --out "$d" --overwrite > "$d.log" 2>&1 || echo "run $d failed (see $d.log)"
  done
done
.venv/bin/python - "$out" <<'PY'
import json, sys, glob, os
rows = []
for f in sorted(glob.glob(os.path.join(sys.argv[1], "*", "summary.json"))):
    r = json.load(open(f))["results"]
    v = lambda k: r[k]["value"]
    rows.append((os.path.basename(os.path.dirname(f)), v("rise_height"), v("slit_gain"), v("early_speed"),
                 r["early_speed"]["error"], v("early_speed_56_theta0"), v("contact_angle_dynamic_mean"),
                 v("liquid_temperature_start"), v("liquid_temperature_end"), v("energy_drift")))
print("| run | x_S end [nm] | slit gain [molecules] | c [nm/ps] | c (5.6), θ=0 | mean θ_D [deg] | T start→end [K] | energy drift [kJ/mol/ps/site] |")
print("|---|---|---|---|---|---|---|---|")
for n, xs, g, c, dc, c0, th, t0, t1, dr in rows:
    print(f"| {n} | {xs:.2f} | {g:.0f} | {c:.3f} ± {dc:.3f} | {c0:.3f} | {th:.0f} | {t0:.0f} → {t1:.0f} | {dr:.1e} |")
PY
