#!/usr/bin/env bash
# Create (or update) the project's virtual environment in .venv with the core,
# every plugin under plugins/ and the test extras. Sourced by scripts/main and
# scripts/test; safe to run repeatedly (it reinstalls only when pyproject files
# changed). Set FRAME_PYTHON to choose the interpreter (default python3) and
# FRAME_LAMMPS=0 to skip the optional LAMMPS engine (about 270 MB).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
py="${FRAME_PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  "$py" -m venv .venv
fi
stamp=".venv/.frame-installed"
shopt -s nullglob
projects=(pyproject.toml plugins/*/pyproject.toml)
want="$(cat "${projects[@]}" | sha1sum | cut -d' ' -f1)"
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  args=(-e ".[test]")
  for p in plugins/*/; do
    [ -f "$p/pyproject.toml" ] && args+=(-e "$p")
  done
  echo "frame: installing ${args[*]} into .venv (first run takes a few minutes)" >&2
  .venv/bin/python -m pip install --quiet "${args[@]}"
  # LAMMPS: the peer engine for cross-checks and the lammps backend (optional extra;
  # its tests skip with the reason if absent); mpi4py gives it a communicator under mpiexec
  if [ "${FRAME_LAMMPS:-1}" = "1" ]; then
    .venv/bin/python -m pip install --quiet lammps mpich mpi4py \
      || echo "frame: could not install the optional LAMMPS engine (lammps, mpich, mpi4py); its tests will skip" >&2
  fi
  echo "$want" > "$stamp"
fi
