#!/usr/bin/env bash
# The trade-off table of one scene family, as quoted in its README (spec/tradeoffs.md):
#   bash bench/tradeoff_tables.sh lj|mdpd|atomistic|gold|dem    [extra frame-tradeoff options]
# Writes runs/tradeoff-tables/FAMILY/ (tradeoff.md: the table; .json, .csv, .png).
# Sizes are chosen so that the bias is resolved against the noise where it matters; costs are
# wall times of this machine (noisy by +-20 %: compare within one table only).
set -euo pipefail
cd "$(dirname "$0")/.."
F=".venv/bin/frame"
fam="${1:?family: lj, mdpd, atomistic, gold or dem}"; shift || true
out="runs/tradeoff-tables/$fam"
case "$fam" in
  lj)         # NVE after a Langevin start, 2048 atoms; the same step counts at every dt (--fixed-steps),
              # n_equil long enough at the smallest dt (20 tau)
    $F tradeoff lj.fluid --knob dt=0.0025,0.005,0.0075,0.01 --seeds 4 --fixed-steps --set n_cells=8 --set n_equil=8000 \
      --set n_steps=8000 --reference extrapolate --order 2 --tolerance pressure=0.1 \
      --tolerance energy_fluctuation=abs:1e-4 --out "$out" --quiet "$@" ;;
  mdpd)       # DPD-VV heating against the surface tension's noise, slab 8 x 8 x 24 (N = 3840), the same step
              # counts at every dt (--fixed-steps)
    $F tradeoff mdpd.slab --knob dt=0.01,0.02,0.03,0.04 --seeds 3 --fixed-steps --set n_equil=2000 --set n_steps=2000 \
      --tolerance temperature=0.02 --tolerance surface_tension=0.1 --out "$out" --quiet "$@" ;;
  atomistic)  # propane slab, 300 molecules, 16 ps Langevin start + 20 ps NVE at every dt (step counts scaled)
    $F tradeoff atomistic.propane.slab --knob dt=1,2,4 --seeds 3 --set n_equil=8000 --set n_steps=10000 \
      --tolerance liquid_density=0.01 --tolerance energy_drift=abs:1e-4 --out "$out" --quiet "$@" ;;
  gold)       # the gold slit: frozen fcc gold (no EAM, no bath) against EAM gold with its heat bath
    $F tradeoff atomistic.propane_gold.slit --knob gold=eam,frozen --seeds 3 --out "$out" --quiet "$@" ;;
  dem)        # random dense packing f = 0.60, 2000 particles: Z and density against the step budget
    $F tradeoff dem.packing --knob n_contact_max=10000,20000,40000,80000 --seeds 3 --set n_particles=2000 \
      --set n_contact=5000 --tolerance mean_coordination=0.02 --tolerance relative_density=0.005 \
      --out "$out" --quiet "$@" ;;
  *) echo "unknown family $fam (lj, mdpd, atomistic, gold, dem)" >&2; exit 2 ;;
esac
