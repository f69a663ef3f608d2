"""Parameters every scene declares, declared once: the seed and the step counts and
sampling intervals, with their kind (int), unit (steps) and bounds.

>>> p = steps("n_steps", 4000, "NVE steps")
>>> p.kind is int, p.low, p.default
(True, 1, 4000)
>>> [q.name for q in sampling(20, 500)]
['sample_every', 'frame_every']
"""

from __future__ import annotations

from dataclasses import dataclass

from .forcefield import Param


@dataclass(frozen=True)
class Measured:
    """A measured constant of a model: ``value`` ± ``error`` [``unit``], from ``run`` (the
    command and the set-up that produced it), ``note`` what else it rests on. Each plugin
    keeps its own in one module (``frame_mdpd.constants``, ``frame_atomistic.constants``),
    and scene defaults cite them instead of retyping numbers."""

    value: float
    error: float
    unit: str
    run: str
    note: str = ""


def seed(default: int = 1, doc: str = "random seed") -> Param:
    """The random seed [integer >= 0]."""
    return Param("seed", default, "", doc, low=0, kind=int)


def steps(name: str, default: int, doc: str, low: int = 1) -> Param:
    """A step count [steps, integer >= ``low``] (``n_steps``, ``n_equil`` ...)."""
    return Param(name, default, "", doc, low=low, kind=int)


def sample_every(default: int, doc: str = "observable sampling interval [steps]") -> Param:
    """Steps between observable samples [steps, integer >= 1]."""
    return Param("sample_every", default, "", doc, low=1, kind=int)


def frame_every(default: int, doc: str = "trajectory frame interval [steps]") -> Param:
    """Steps between trajectory frames [steps, integer >= 1]."""
    return Param("frame_every", default, "", doc, low=1, kind=int)


def sampling(sample: int, frame: int) -> list:
    """The sampling group: ``sample_every`` and ``frame_every``."""
    return [sample_every(sample), frame_every(frame)]
