"""Statistics of time series, once for every scene: block averages, the half-run drift
with one sign, and steady-state detection.

**The sign convention** (pinned by ``tests/test_stats.py``): a half-run drift is the
mean of the *second* half of a series minus the mean of the *first* half, so a
quantity that grows during the run has a positive drift. Every scene and plugin
reports its steadiness and equilibration checks with this sign.

- :func:`block_average` (Flyvbjerg–Petersen, :func:`frame.block_average`): the mean
  and its standard error;
- :func:`half_drift`: second half − first half, its standard error (the two halves'
  block errors in quadrature) and their ratio z;
- :func:`drift_result`: the same as a :class:`frame.Result` whose doc says what it is;
- :func:`steady_start`: the first sample from which a series is steady (the start
  that keeps the most independent samples, then checked by the half-run drift).

Example
-------
>>> import numpy as np
>>> x = np.random.default_rng(1).normal(size=4000) + np.linspace(0.0, 1.0, 4000)
>>> d, e, z = half_drift(x)
>>> round(d, 1), z > 5          # it grows: positive, and clearly beyond its error
(0.5, True)
>>> y = np.concatenate([np.linspace(5.0, 0.0, 500), np.random.default_rng(2).normal(size=3000)])
>>> 300 < steady_start(y) <= 1000   # the relaxation (first 500 samples) is cut off
True
"""

from __future__ import annotations

import numpy as np

from .observables import Result, block_average

__all__ = ["block_average", "drift_result", "half_drift", "steady_start"]


def half_drift(x) -> tuple[float, float, float]:
    """Mean of the second half of ``x`` minus that of the first half, its standard
    error (block averages of each half, in quadrature) and the ratio z = |d|/error
    (two noiseless halves: 0 if equal, else inf). An odd last sample is left out."""
    x = np.asarray(x, float).ravel()
    h = len(x) // 2
    if h < 2:
        return float("nan"), float("nan"), float("nan")
    m1, e1 = block_average(x[:h])
    m2, e2 = block_average(x[h : 2 * h])
    d = float(m2 - m1)
    e = float(np.hypot(e1, e2))
    if e > 0:
        return d, e, abs(d) / e
    return d, e, (0.0 if d == 0 else float("inf"))


def drift_result(x, unit: str, what: str) -> Result:
    """:func:`half_drift` of ``x`` as a Result: value and error in ``unit``, the doc
    naming ``what`` and the sign (second half − first half)."""
    d, e, z = half_drift(x)
    return Result(
        d,
        e,
        unit,
        f"{what}: second half of the production run minus the first "
        f"({z:.1f} standard errors; > 3 means not equilibrated)",
    )


def steady_start(x, z_max: float = 3.0, keep: float = 0.5, grid: int = 20) -> int:
    """Index of the first sample from which ``x`` is steady.

    The start t₀ maximises the number of effectively independent samples of the
    rest, N_eff(t₀) = var(x[t₀:]) / err(x[t₀:])² with the block-average error
    (Chodera, J. Chem. Theory Comput. 12, 1799 (2016)): a relaxation left in the
    series inflates the variance less than it inflates the error. Candidates lie
    on ``grid`` points of the first ``1 − keep`` of the series. The rest must then
    pass the half-run test (|second − first| below ``z_max`` errors), else the
    series is not steady within its length and ``len(x)`` is returned."""
    x = np.asarray(x, float).ravel()
    n = len(x)
    if n < 16:
        return n
    best, best_neff = 0, -1.0
    for t0 in np.unique(np.linspace(0, int((1.0 - keep) * n), grid).astype(int)):
        rest = x[t0:]
        var = float(rest.var())
        _, err = block_average(rest)
        neff = var / err**2 if err > 0 else (np.inf if var == 0 else 0.0)
        if neff > best_neff:
            best, best_neff = int(t0), neff
    _, _, z = half_drift(x[best:])
    return best if z < z_max else n
