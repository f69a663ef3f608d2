"""Loading the LAMMPS Python module, and turning LAMMPS errors into frame errors.

The PyPI ``lammps`` wheel links ``libmpi.so.12`` from the ``mpich`` wheel, which
sits in the virtual environment's ``lib/``. Instead of asking for
``LD_LIBRARY_PATH`` before the process starts, :func:`load_lammps` loads that
library by path (``RTLD_GLOBAL``) before ``liblammps.so`` is opened, so the
backend works in any Python process of the venv. A site-built LAMMPS (its own
MPI on the library path) is used as it is.
"""

from __future__ import annotations

import ctypes
import os
import sys

from frame import UnsupportedError

INSTALL = (
    "the lammps backend needs the LAMMPS Python module: pip install lammps mpich "
    "(and mpi4py for runs under mpiexec), or `pip install -e plugins/frame-lammps[lammps]`; "
    "on a cluster, a site-built LAMMPS with its Python module on PYTHONPATH"
)

_preloaded = False


def _preload_mpi() -> None:
    global _preloaded
    if _preloaded:
        return
    for name in ("libmpi.so.12",):
        path = os.path.join(sys.prefix, "lib", name)
        if os.path.exists(path):
            try:
                ctypes.CDLL(path, mode=ctypes.RTLD_GLOBAL)
            except OSError:  # pragma: no cover - a broken wheel: lammps' own import error says more
                pass
    _preloaded = True


def load_lammps():
    """The ``lammps.lammps`` class, or UnsupportedError saying how to install it."""
    _preload_mpi()
    try:
        from lammps import lammps
    except ImportError as exc:
        raise UnsupportedError(f"{INSTALL} ({exc})") from None
    return lammps


def world_comm():
    """The mpi4py COMM_WORLD when this process runs under mpiexec with more than one
    rank and mpi4py is installed, else None (LAMMPS then uses MPI_COMM_WORLD itself)."""
    from frame.runctl import mpi_launch

    if not mpi_launch():
        return None
    _preload_mpi()
    try:
        from mpi4py import MPI
    except ImportError:
        return None
    return MPI.COMM_WORLD if MPI.COMM_WORLD.Get_size() > 1 else None


def available() -> tuple[bool, str]:
    """(True, LAMMPS version) when an instance can be created here, else (False, why)."""
    try:
        cls = load_lammps()
        lmp = cls(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
        v = lmp.version()
        lmp.close()
        return True, str(v)
    except Exception as exc:  # noqa: BLE001 - any failure means "not available", with its reason
        return False, str(exc)
