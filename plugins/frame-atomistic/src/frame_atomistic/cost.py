"""Cost model of the atomistic wetting scenes on the ``lammps`` backend: wall
time per step from the atom count and the number of ranks,

    t_step(N, r) = c₁ N / (r_eff e(r_eff)),   r_eff = min(r, max(1, N / N_min)),

c₁ [s per atom-step] measured on one rank, e the parallel efficiency measured
at 2 ranks (taken for every r > 1: an assumption, the cluster's interconnect
decides), N_min the atoms per rank below which more ranks are not counted
(LAMMPS' communication then dominates: a common rule of thumb, not measured
here). The constants come from ``bench/bench_lammps_slit_plain.py`` (the
propane–gold slit, EAM gold, frame's sampling every 20 steps), whose JSON
``bench/results/lammps_slit_plain.json`` also gives frame's overhead against
the same model as a plain LAMMPS input.

>>> m = SLIT_COST
>>> round(m.seconds_per_step(100_000, 1) / m.seconds_per_step(100_000, 2), 2) == round(2 * m.efficiency_2, 2)
True
>>> m.seconds_per_step(1000, 64) == m.seconds_per_step(1000, 1)  # too few atoms to split
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class LammpsCost:
    #: c₁: wall seconds per atom-step on one rank [s]
    seconds_per_atom_step: float
    #: parallel efficiency at 2 ranks, t(1) / (2 t(2))
    efficiency_2: float
    #: atoms per rank below which further ranks are not counted
    min_atoms_per_rank: int
    #: where the constants were measured
    source: str

    def effective_ranks(self, n_atoms: int, ranks: int) -> int:
        return max(1, min(int(ranks), int(n_atoms) // self.min_atoms_per_rank))

    def seconds_per_step(self, n_atoms: int, ranks: int) -> float:
        """t_step(N, r) [s]."""
        r = self.effective_ranks(n_atoms, ranks)
        eff = 1.0 if r == 1 else self.efficiency_2
        return float(n_atoms) * self.seconds_per_atom_step / (r * eff)

    def ranks_for(self, n_atoms: int, steps: int, hours: float) -> int | None:
        """The fewest ranks that finish ``steps`` within ``hours``, or None where no
        count does (the N_min floor)."""
        need = float(n_atoms) * self.seconds_per_atom_step * steps / (3600.0 * hours)
        r = 1 if need <= 1.0 else math.ceil(need / self.efficiency_2)
        return r if self.effective_ranks(n_atoms, r) == r else None

    def plan(self, n_atoms: int, steps: int, ranks: int, peak_bytes: int | None = None) -> dict:
        """The run's wall time on ``ranks`` [h], the ranks for 24 h and for 2 h, and the
        memory per rank (at most the one-rank estimate: every rank holds frame's
        full per-atom arrays, LAMMPS' share shrinks with the ranks)."""
        t = self.seconds_per_step(n_atoms, ranks) * steps
        return {
            "ranks": int(ranks),
            "effective_ranks": self.effective_ranks(n_atoms, ranks),
            "n_atoms": int(n_atoms),
            "steps": int(steps),
            "seconds_per_step": self.seconds_per_step(n_atoms, ranks),
            "hours": t / 3600.0,
            "ranks_for_24_h": self.ranks_for(n_atoms, steps, 24.0),
            "ranks_for_2_h": self.ranks_for(n_atoms, steps, 2.0),
            "memory_per_rank_bytes_at_most": peak_bytes,
            "model": "t_step = c1 N / (r_eff e), r_eff = min(r, N / N_min)",
            "constants": {
                "c1_seconds_per_atom_step": self.seconds_per_atom_step,
                "efficiency_2": self.efficiency_2,
                "min_atoms_per_rank": self.min_atoms_per_rank,
            },
            "source": self.source,
        }


#: measured on this project's 2-core VM (bench/results/lammps_slit_plain.json, "cost"):
#: the 31 952-atom slit (40 cells, b = 6 nm), frame's best of 4 runs of 300 steps
SLIT_COST = LammpsCost(
    seconds_per_atom_step=1.75e-6,
    efficiency_2=0.83,
    min_atoms_per_rank=2000,
    source="bench/bench_lammps_slit_plain.py on a 2-core VM, 2026-12-20: c1 = 1.75e-6 s, e(2) = 0.83",
)
