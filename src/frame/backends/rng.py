"""Counter-based random numbers keyed by (seed, step, i, j, k).

Each draw is a pure function of its key (a splitmix64-style hash), so a run
gives the same random forces whatever the thread count, pair order or
restart point. Both a numba (scalar, inlinable) and a NumPy (vectorised)
version are provided; they agree bit for bit.
"""

from __future__ import annotations

import numpy as np
from numba import njit, uint64

_C1 = np.uint64(0xBF58476D1CE4E5B9)
_C2 = np.uint64(0x94D049BB133111EB)
_G = np.uint64(0x9E3779B97F4A7C15)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_INV53 = 1.0 / 9007199254740992.0  # 2^-53


@njit(inline="always", cache=True)
def _mix(z):
    z = (z ^ (z >> _S30)) * _C1
    z = (z ^ (z >> _S27)) * _C2
    return z ^ (z >> _S31)


@njit(inline="always", cache=True)
def uniform(seed, step, i, j, k):
    """Uniform in (0, 1) from the key (seed, step, i, j, k) (all non-negative ints)."""
    z = _mix(uint64(seed) * _G + uint64(step))
    z = _mix(z ^ (uint64(i) * _G))
    z = _mix(z ^ (uint64(j) * _C1 + uint64(k)))
    return (float(z >> _S11) + 0.5) * _INV53


@njit(inline="always", cache=True)
def gaussian(seed, step, i, j, k):
    """Standard normal deviate from the key (Box–Muller on two keyed uniforms)."""
    u1 = uniform(seed, step, i, j, 2 * k)
    u2 = uniform(seed, step, i, j, 2 * k + 1)
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)


def _mix_np(z):
    z = (z ^ (z >> _S30)) * _C1
    z = (z ^ (z >> _S27)) * _C2
    return z ^ (z >> _S31)


def uniform_np(seed, step, i, j, k):
    """Vectorised :func:`uniform` (NumPy broadcasting over i, j, k)."""
    with np.errstate(over="ignore"):
        i = np.asarray(i, dtype=np.uint64)
        j = np.asarray(j, dtype=np.uint64)
        k = np.asarray(k, dtype=np.uint64)
        z = _mix_np(np.uint64(seed) * _G + np.uint64(step))
        z = _mix_np(z ^ (i * _G))
        z = _mix_np(z ^ (j * _C1 + k))
    return ((z >> _S11).astype(np.float64) + 0.5) * _INV53


def gaussian_np(seed, step, i, j, k):
    k = np.asarray(k, dtype=np.uint64)
    u1 = uniform_np(seed, step, i, j, np.uint64(2) * k)
    u2 = uniform_np(seed, step, i, j, np.uint64(2) * k + np.uint64(1))
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)
