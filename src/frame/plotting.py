"""Plotting helpers every scene uses: matplotlib on the Agg backend (no screen), and one
way to finish and write a figure.

Example
-------
>>> import tempfile
>>> plt = pyplot()
>>> fig, ax = plt.subplots()
>>> _ = ax.plot([0, 1], [0, 1])
>>> save_figure(fig, tempfile.mkdtemp(), "line.png").endswith("line.png")
True
"""

from __future__ import annotations

import os


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (imported here, lazily: the models need no
    matplotlib, and a run on a machine without a screen needs no display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def write_figure(fig, path: str, dpi: int = 100, tight: bool = True) -> str:
    """Lay out ``fig`` (``tight``), write it to ``path`` as PNG at ``dpi``, close it
    (figures left open pile up over a sweep) and return the path."""
    plt = pyplot()
    if tight:
        fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def save_figure(fig, out: str, name: str, dpi: int = 100, tight: bool = True) -> str:
    """:func:`write_figure` to ``out/name``."""
    return write_figure(fig, os.path.join(out, name), dpi=dpi, tight=tight)
