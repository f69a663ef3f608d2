"""Plots of the continuum models (matplotlib, Agg backend; imported lazily so
that the models themselves do not need matplotlib).

Each function returns the figure and, given ``path``, writes a PNG there.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

__all__ = ["plot_rise_curves", "plot_theta_cubed_vs_ca", "plot_meniscus_profiles", "plot_gap_scan"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _finish(fig, path):
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def plot_rise_curves(
    t, curves: Mapping[str, np.ndarray], measured=None, path=None, t_unit: float = 1e-12, x_unit: float = 1e-9
):
    """Rise height x_S(t) for several laws (dict label -> x [m] at t [s]);
    ``measured`` optional (t, x) pair. Axes in ps and nm by default.

    >>> fig = plot_rise_curves([0, 1e-12], {"LW": [0, 1e-9]})
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4))
    t = np.asarray(t, dtype=float)
    for label, x in curves.items():
        ax.plot(t / t_unit, np.asarray(x) / x_unit, label=label)
    if measured is not None:
        ax.plot(np.asarray(measured[0]) / t_unit, np.asarray(measured[1]) / x_unit, "k.", ms=3, label="measured")
    ax.set_xlabel("t [ps]" if t_unit == 1e-12 else f"t [{t_unit:g} s]")
    ax.set_ylabel("x_S [nm]" if x_unit == 1e-9 else f"x_S [{x_unit:g} m]")
    ax.legend(fontsize=8)
    ax.set_title("capillary rise (4.35, 4.37, 5.6, 5.15)")
    return _finish(fig, path)


def plot_theta_cubed_vs_ca(ca, theta_d, fits: Sequence = (), theta_err=None, path=None):
    """theta_D^3 against Ca with the fitted laws (FitResult objects; their
    predictors give theta or theta^3, see FitResult.model).

    >>> fig = plot_theta_cubed_vs_ca([0.01, 0.02], [0.5, 0.6])
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4))
    ca = np.asarray(ca, dtype=float)
    th = np.asarray(theta_d, dtype=float)
    yerr = None if theta_err is None else 3 * th**2 * np.asarray(theta_err, dtype=float)
    ax.errorbar(ca, th**3, yerr=yerr, fmt="ko", ms=4, label="data")
    grid = np.linspace(max(ca.min() * 0.2, 1e-6), ca.max() * 1.15, 200)
    for res in fits:
        y = np.asarray(res.predict(grid), dtype=float)
        if "(theta)" in res.model or "(g)" in res.model or "(cos)" in res.model:
            y = y**3
        label = res.model.split(" ")[0]
        if res.ca_min is not None and res.negative_region:
            label += f" [{res.negative_region}]"
        ax.plot(grid, y, label=label)
    ax.axhline(0.0, color="0.7", lw=0.8)
    ax.set_xlabel("Ca")
    ax.set_ylabel("theta_D^3 [rad^3]")
    ax.legend(fontsize=7)
    ax.set_title("dynamic contact angle (4.26, 4.27, 5.18)")
    return _finish(fig, path)


def plot_meniscus_profiles(results: Mapping[str, object], path=None, unit: float = 1e-9, align_bottom: bool = True):
    """Meniscus profiles h(x) from :func:`solve_meniscus` (dict label ->
    MeniscusResult), aligned at the meniscus bottom, with the apparent angle
    in the legend.

    >>> from frame.continuum import solve_meniscus
    >>> fig = plot_meniscus_profiles({"static": solve_meniscus(0.0, 20e-9, 2e-9, 1.0)})
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4))
    for label, r in results.items():
        shift = r.x_bottom if align_bottom else 0.0
        ax.plot((r.x - shift) / unit, r.h / unit, label=f"{label}: theta_app = {math.degrees(r.theta_app):.1f} deg")
        ax.plot([(r.x[r.i_sp] - shift) / unit], [r.h[r.i_sp] / unit], "k.", ms=4)
    ax.set_xlabel("x - x_bottom [nm]" if align_bottom else "x [nm]")
    ax.set_ylabel("h [nm]")
    ax.legend(fontsize=7)
    ax.set_title("meniscus profiles, lubrication equation (5.20)")
    return _finish(fig, path)


def plot_gap_scan(scans: Mapping[str, object], path=None):
    """Apparent dynamic angle against gap width b (dict label -> GapScanResult).

    >>> from frame.continuum import scan_gap_widths
    >>> fig = plot_gap_scan({"static": scan_gap_widths([20e-9, 40e-9], 0.0, 2e-9, 1.0)})
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4))
    for label, s in scans.items():
        ax.semilogx(s.b, np.degrees(s.theta_app), "o-", ms=3, label=label)
    ax.set_xlabel("b [m]")
    ax.set_ylabel("theta_app [deg]")
    ax.legend(fontsize=8)
    ax.set_title("dynamic angle vs gap width")
    return _finish(fig, path)
