"""Backends: execute force field + integrator on a System.

- ``numba``: the in-house backend (cell lists, Verlet lists with skin,
  threaded race-free kernels).
- ``reference``: plain NumPy O(N^2), for testing small cases.
- ``openmm``: compiles the force field to an OpenMM System (any platform).
"""

from .base import Backend, Engine, State  # noqa: F401
