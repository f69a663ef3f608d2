"""Extent of amorphous bodies (thesis 3.4): statistics of the particle
positions whose expectation equals the body's size for uniform density,
insensitive to outliers (mean absolute deviations instead of extremes).

- :func:`rod_length` (3.26):  L = (4/n) sum |x_i - x_mean|        (uniform rod of length L: E|x - x_mean| = L/4)
- :func:`disc_radius` (3.32): R = (3/2) (1/n) sum rho_i           (uniform disc: E rho = 2R/3)
- :func:`sphere_radius` (3D analogue): R = (4/3) (1/n) sum r_i    (uniform ball: E r = 3R/4)
- :func:`volume`: the volume for a stated shape built from these:
  ``box`` L_x L_y L_z, ``cylinder`` pi R_xy^2 L_z, ``sphere`` 4/3 pi R^3.

Distances are from the centroid (or a given centre); positions must be
unwrapped (no periodic images).
"""

from __future__ import annotations

import numpy as np

from frame import ValidationError


def _pts(x, dim=None):
    x = np.asarray(x, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    if dim is not None and x.shape[1] != dim:
        raise ValidationError(f"expected points of dimension {dim}, got {x.shape[1]}")
    if len(x) == 0:
        raise ValidationError("extent of an empty set of points")
    return x


def rod_length(x) -> float:
    """(3.26) L = (4/n) sum_i |x_i - x_mean| of 1D coordinates x [length]."""
    x = _pts(x, 1)[:, 0]
    return float(4.0 * np.mean(np.abs(x - x.mean())))


def disc_radius(xy, center=None) -> float:
    """(3.32) R = (3/2) (1/n) sum_i rho_i, rho_i = |xy_i - centre| (2D) [length]."""
    p = _pts(xy, 2)
    c = p.mean(0) if center is None else np.asarray(center, float)
    return float(1.5 * np.mean(np.sqrt(((p - c) ** 2).sum(1))))


def sphere_radius(xyz, center=None) -> float:
    """3D analogue of (3.32): R = (4/3) (1/n) sum_i r_i [length]."""
    p = _pts(xyz, 3)
    c = p.mean(0) if center is None else np.asarray(center, float)
    return float(4.0 / 3.0 * np.mean(np.sqrt(((p - c) ** 2).sum(1))))


def box_lengths(xyz) -> np.ndarray:
    """(3.26) along each axis: the edge lengths (L_x, L_y, L_z) of a box-shaped body."""
    p = _pts(xyz, 3)
    return np.array([rod_length(p[:, a]) for a in range(3)])


def volume(xyz, shape: str = "box", axis: int = 2) -> float:
    """Volume [length^3] of a uniformly filled body of the given shape from its
    points: ``box`` (3.26 per axis), ``cylinder`` (3.32 across ``axis``, 3.26
    along it), ``sphere`` (4/3 pi R^3 with the 3D analogue of 3.32)."""
    p = _pts(xyz, 3)
    if shape == "box":
        return float(np.prod(box_lengths(p)))
    if shape == "cylinder":
        other = [a for a in range(3) if a != axis]
        return float(np.pi * disc_radius(p[:, other]) ** 2 * rod_length(p[:, axis]))
    if shape == "sphere":
        return float(4.0 / 3.0 * np.pi * sphere_radius(p) ** 3)
    raise ValidationError(f"unknown shape {shape!r}: use box, cylinder or sphere")
