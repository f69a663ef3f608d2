"""Small shared helpers for the continuum models (input validation, inputs as
constants, callables or sampled series)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np


def positive(value: float, name: str, allow_zero: bool = False) -> float:
    """Return ``float(value)`` or raise ``ValueError`` if it is not a finite
    positive number (or non-negative when ``allow_zero``)."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number, got {value!r}") from exc
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    if allow_zero:
        if v < 0.0:
            raise ValueError(f"{name} must be >= 0, got {v}")
    elif v <= 0.0:
        raise ValueError(f"{name} must be > 0, got {v}")
    return v


def finite(value: float, name: str) -> float:
    """Return ``float(value)`` or raise ``ValueError`` if it is not finite."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number, got {value!r}") from exc
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    return v


def finite_array(values, name: str) -> np.ndarray:
    """Return ``values`` as a float array, raising if any entry is NaN/inf."""
    arr = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return arr


def as_function(value, name: str) -> Callable[[float], float]:
    """Turn ``value`` into a scalar function of one variable.

    Accepted: a number (constant), a callable ``f(t)``, or a sampled series
    ``(t_samples, values)`` which is interpolated linearly (held constant
    beyond the sampled range).
    """
    if value is None:
        raise ValueError(f"{name} must not be None")
    if callable(value):
        return value
    if np.isscalar(value):
        v = finite(value, name)
        return lambda t: v
    try:
        ts, vs = value
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number, a callable or a pair (t_samples, values)") from exc
    ts = finite_array(ts, f"{name} sample times").ravel()
    vs = finite_array(vs, f"{name} sample values").ravel()
    if ts.size != vs.size or ts.size < 2:
        raise ValueError(f"{name}: sample times and values must have the same length >= 2")
    if np.any(np.diff(ts) <= 0):
        raise ValueError(f"{name}: sample times must be strictly increasing")
    return lambda t: float(np.interp(t, ts, vs))
