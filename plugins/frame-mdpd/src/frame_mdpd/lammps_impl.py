"""``lammps`` implementations of the MDPD wall terms (the frame.api LAMMPS
contract; the backend is the frame-lammps plugin).

LAMMPS' ``fix spring/self`` has no moving tether points and ``fix
wall/harmonic`` no wall inside a periodic dimension, so the wall model runs
through ``fix external``: each step LAMMPS hands over its atoms and these
implementations evaluate frame's own law on them — the NumPy code of the
``reference`` backend (frame_mdpd.reference), so the force is the same formula
in float64 (exact, at the cost of a Python call per step):

- ``mdpd_tether`` (4.13): F = −k_s (r − r⁰ − u t), moving tether points included;
- ``mdpd_wall_confinement`` (4.14) and ``mdpd_slit_confinement``: the push-back
  of liquid particles that entered a wall.

The conservative ``mdpd`` pair term and the body force map onto native LAMMPS
styles in frame-lammps itself.
"""

from __future__ import annotations

import numpy as np

from .reference import ReferenceConfinement, ReferenceSlitConfinement, ReferenceTether


class _Atoms:
    """What a reference implementation reads of an engine: the atoms LAMMPS handed over."""

    def __init__(self, positions, lengths, periodic, time):
        self.positions = positions
        self.forces = np.zeros_like(positions)
        self.lengths, self.periodic, self.time = lengths, periodic, time


class _External:
    ref_class = None

    def __init__(self, rt, ctx):
        self.label, self.cutoff, self.mask = rt.label, 0.0, rt.mask
        self.ref = self.ref_class(rt, ctx)

    def external_field(self, ctx, idx, positions, time):
        """(F (n, 3), U, W (3, 3)) of the atoms ``idx`` at ``positions`` and ``time``."""
        full = np.zeros((ctx.n, 3))
        full[idx] = positions
        here = np.zeros(ctx.n, bool)
        here[idx] = True
        atoms = _Atoms(full, ctx.lengths, ctx.periodic, time)
        mask = self.ref.mask
        self.ref.mask = mask & here
        try:
            e, w = self.ref.compute(atoms, True, True)
        finally:
            self.ref.mask = mask
        return atoms.forces[idx], e, (np.zeros((3, 3)) if w is None else w)


class LammpsTether(_External):
    ref_class = ReferenceTether


class LammpsConfinement(_External):
    ref_class = ReferenceConfinement


class LammpsSlitConfinement(_External):
    ref_class = ReferenceSlitConfinement
