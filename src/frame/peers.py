"""Access to the peer engine LAMMPS (optional extra ``frame[lammps]``).

The PyPI ``lammps`` wheel loads ``libmpi.so.12`` from the ``mpich`` wheel,
which lives in the virtual environment's ``lib/`` folder; that folder must be
on ``LD_LIBRARY_PATH`` before the process starts. :func:`ensure_lammps_env`
re-executes the current script with it set (once); :func:`lammps_status`
says whether LAMMPS can be imported and why not.
"""

from __future__ import annotations

import os
import subprocess
import sys


def venv_lib() -> str:
    return os.path.join(sys.prefix, "lib")


def lammps_env() -> dict:
    """The environment a child process running LAMMPS needs: the venv's lib/ on
    LD_LIBRARY_PATH (for libmpi.so.12) and, unless set, OMP_NUM_THREADS=1 (the
    peer runs are single-threaded comparisons). The one LAMMPS environment helper
    of frame and its plugins."""
    env = dict(os.environ)
    lib = venv_lib()
    parts = [p for p in env.get("LD_LIBRARY_PATH", "").split(":") if p]
    if lib not in parts:
        env["LD_LIBRARY_PATH"] = ":".join([lib] + parts)
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


def ensure_lammps_env() -> None:
    """Re-exec this Python process with the venv's lib/ on LD_LIBRARY_PATH if missing."""
    lib = venv_lib()
    if lib not in os.environ.get("LD_LIBRARY_PATH", "").split(":") and not os.environ.get("FRAME_LAMMPS_REEXEC"):
        env = lammps_env()
        env["FRAME_LAMMPS_REEXEC"] = "1"
        os.execve(sys.executable, [sys.executable] + sys.argv, env)


def lammps_status(packages=()) -> tuple[bool, str]:
    """(True, version) if ``import lammps`` works in a process with the right
    environment (and LAMMPS has every package in ``packages``), else (False, reason)."""
    need = "".join(f"assert l.has_package({p!r}), 'LAMMPS lacks {p}'; " for p in packages)
    code = f"from lammps import lammps; l = lammps(cmdargs=['-log','none','-screen','none']); {need}print(l.version())"
    try:
        r = subprocess.run([sys.executable, "-c", code], env=lammps_env(), capture_output=True, text=True, timeout=120)
    except Exception as exc:  # pragma: no cover
        return False, f"could not start LAMMPS check: {exc}"
    if r.returncode != 0:
        tail = (r.stderr or r.stdout).strip().splitlines()[-1:] or ["?"]
        return False, f"LAMMPS not importable (install the extra: pip install 'frame[lammps]'): {tail[0]}"
    return True, r.stdout.strip()


def lmp_executable() -> str | None:
    p = os.path.join(os.path.dirname(sys.executable), "lmp")
    return p if os.path.exists(p) else None
