"""``lammps`` implementations of the MDPD wall terms (the frame.api LAMMPS
contract; the backend is the frame-lammps plugin), native: the forces are
atom-style variables of a ``fix addforce``, evaluated inside LAMMPS on any
number of ranks, with no Python in the per-step path.

- ``mdpd_tether`` (4.13): F = −k_s (r − r⁰ − u t), minimum image. The tether
  points r⁰ and velocities u are custom per-atom floats (``fix property/atom``,
  set once by ``scatter``); they travel with their atoms between ranks. The
  time t is an equal-style variable re-anchored to frame's time before each
  LAMMPS run (t = t_run + (step − step_run) δt). ``fix spring/self`` has no
  moving tether points, hence the variables.
- ``mdpd_wall_confinement`` (4.14): F = −k (z − z_t) beyond the push-back
  planes. ``fix wall/harmonic`` has no wall inside a periodic dimension.
- ``mdpd_slit_confinement``: the slit walls' push-back, the nearest face wins.

The confinement forces act on a dynamic group (the liquid particles inside
the wall blocks, re-evaluated each step from LAMMPS' regions), so their
variables are evaluated on the few particles they can act on; the expressions
repeat every condition of the law, so the group only needs to hold them all.

Energies and virials are frame's own formulas (frame_mdpd.reference) on the
gathered positions, computed only when an observable asks (``fix addforce``
tallies neither): the same law in float64 as the ``reference`` backend.
"""

from __future__ import annotations

import numpy as np

from frame.api import lammps_addforce, lammps_coordinate, lammps_num

from .reference import ReferenceConfinement, ReferenceSlitConfinement, ReferenceTether

#: a depth that never wins the nearest-face choice (LAMMPS variables have no inf)
_FAR = "1.0e30"


class _Atoms:
    """What a reference implementation reads of an engine: frame-unit positions."""

    def __init__(self, positions, lengths, periodic, time):
        self.positions = positions
        self.forces = np.zeros_like(positions)
        self.lengths, self.periodic, self.time = lengths, periodic, time


class _Native:
    """Energy and virial of a native wall term from its reference formula on the
    gathered positions, cached per LAMMPS evaluation."""

    ref_class = None

    def __init__(self, rt, ctx):
        self.label, self.cutoff, self.mask = rt.label, 0.0, rt.mask
        self.ref = self.ref_class(rt, ctx)
        self._cache = (None, 0.0, np.zeros((3, 3)))

    def _evaluate(self, eng):
        key = eng.evaluation_key()
        if self._cache[0] != key:
            atoms = _Atoms(eng.wrapped_positions(), eng.lengths, eng.periodic, eng.time)
            e, w = self.ref.compute(atoms, True, True)
            self._cache = (key, float(e), np.zeros((3, 3)) if w is None else np.asarray(w, float))
        return self._cache

    def energy(self, eng) -> float:
        return self._evaluate(eng)[1]

    def virial_correction(self, eng) -> np.ndarray:
        return self._evaluate(eng)[2]


class LammpsTether(_Native):
    ref_class = ReferenceTether

    def __init__(self, rt, ctx):
        super().__init__(rt, ctx)
        self.moving = bool(np.any(self.ref.tv[self.mask] != 0.0))

    def fix_commands(self, eng, k):
        self.k = k
        u = eng.units
        props = [f"d_tp{k}{c}" for c in "xyz"] + ([f"d_tv{k}{c}" for c in "xyz"] if self.moving else [])
        cmds = [eng.group_command(f"gtet{k}", self.mask), f"fix ptet{k} all property/atom {' '.join(props)}"]
        if self.moving:
            cmds += self.run_commands(eng)
        ks = lammps_num(self.ref.k * u.force / u.length)
        comps, sq = [], []
        for a, c in enumerate("xyz"):
            d = f"({c}-d_tp{k}{c}" + (f"-d_tv{k}{c}*v_ttet{k})" if self.moving else ")")
            if eng.periodic[a]:
                d = f"({d}-l{c}*round({d}/l{c}))"
            comps.append(f"-{ks}*{d}")
            sq.append(f"{d}^2")
        e = f"{lammps_num(0.5 * self.ref.k * u.energy / u.length**2)}*({'+'.join(sq)})"
        return cmds + lammps_addforce(eng, k, f"gtet{k}", comps, e)

    def connect(self, eng):
        """Tether points [LAMMPS length] and velocities [LAMMPS length per frame time]."""
        L = eng.units.length
        for a, c in enumerate("xyz"):
            eng.scatter_property(f"tp{self.k}{c}", np.where(self.mask, self.ref.tp[:, a], 0.0) * L)
            if self.moving:
                eng.scatter_property(f"tv{self.k}{c}", np.where(self.mask, self.ref.tv[:, a], 0.0) * L)

    def run_commands(self, eng):
        """frame's time at the coming steps, anchored at the run's first step."""
        if not self.moving:
            return []
        t0, s0, dt = lammps_num(eng.time), int(eng.step), lammps_num(eng.dt)
        return [f"variable ttet{self.k} equal {t0}+(step-{s0})*{dt}"]


def _depth_region(eng, k, name, blocks):
    """A union region of blocks, ``blocks`` as (lo, hi) per axis in LAMMPS units
    (None: unbounded)."""
    cmds, parts = [], []
    for m, box in enumerate(blocks):
        lim = []
        for lo, hi in box:
            lim += ["INF" if lo is None else lammps_num(lo), "INF" if hi is None else lammps_num(hi)]
        parts.append(f"{name}{k}b{m}")
        cmds.append(f"region {parts[-1]} block {' '.join(lim)}")
    return cmds + [f"region {name}{k} union {len(parts)} {' '.join(parts)}"]


class LammpsConfinement(_Native):
    ref_class = ReferenceConfinement

    def fix_commands(self, eng, k):
        u, r = eng.units, self.ref
        a = r.a
        lo, hi = r.lo * u.length, r.hi * u.length
        blocks = []
        for side in ((None, lo), (hi, None)):
            box = [(None, None)] * 3
            box[a] = side
            blocks.append(box)
        cmds = [eng.group_command(f"gcon{k}", self.mask)]
        cmds += _depth_region(eng, k, "rcon", blocks)
        cmds.append(f"group dcon{k} dynamic gcon{k} region rcon{k} every 1")
        z = lammps_coordinate(eng, a)
        kk = lammps_num(r.k * u.force / u.length)
        d = f"(({z}>{lammps_num(hi)})*({z}-{lammps_num(hi)})+({z}<{lammps_num(lo)})*({z}-{lammps_num(lo)}))"
        comps = [None, None, None]
        comps[a] = f"-{kk}*{d}"
        e = f"{lammps_num(0.5 * r.k * u.energy / u.length**2)}*{d}^2"
        return cmds + lammps_addforce(eng, k, f"dcon{k}", comps, e)


class LammpsSlitConfinement(_Native):
    ref_class = ReferenceSlitConfinement

    def fix_commands(self, eng, k):
        u, p = eng.units, self.ref.p
        L = eng.lengths[2] * u.length
        x0, x1, zlo, zhi = (lammps_num(p[n] * u.length) for n in ("x0", "x1", "z_lo", "z_hi"))
        per = bool(eng.periodic[2])
        X, Z = lammps_coordinate(eng, 0), lammps_coordinate(eng, 2)
        below = f"({Z}<={zlo})"
        above = f"(1-{below})"
        # depths below the four faces (x0, x1, z_lo, z_hi), as in the reference
        d2_other = f"({zlo}+{lammps_num(L)}-{Z})" if per else _FAR
        d3_other = f"({Z}+{lammps_num(L)}-{zhi})" if per else _FAR
        d = [
            f"({X}-{x0})",
            f"({x1}-{X})",
            f"({below}*({zlo}-{Z})+{above}*{d2_other})",
            f"({below}*{d3_other}+{above}*({Z}-{zhi}))",
        ]
        # the first face of least depth (numpy's argmin)
        f0 = f"(({d[0]}<={d[1]})*({d[0]}<={d[2]})*({d[0]}<={d[3]}))"
        f1 = f"((1-{f0})*({d[1]}<={d[2]})*({d[1]}<={d[3]}))"
        f2 = f"((1-{f0})*(1-{f1})*({d[2]}<={d[3]}))"
        f3 = f"((1-{f0})*(1-{f1})*(1-{f2}))"
        dmin = f"({f0}*{d[0]}+{f1}*{d[1]}+{f2}*{d[2]}+{f3}*{d[3]})"
        inside = f"(({X}>{x0})*({X}<{x1})*(1-({Z}>{zlo})*({Z}<{zhi})))"
        dd = lammps_num(p["d"] * u.length)
        pen = f"({inside}*({dmin}>{dd})*({dmin}-{dd}))"
        kk = lammps_num(p["k"] * u.force / u.length)
        comps = [f"{kk}*{pen}*({f1}-{f0})", None, f"{kk}*{pen}*({f2}-{f3})"]
        xr = (None, None) if eng.periodic[0] else (p["x0"] * u.length, p["x1"] * u.length)
        blocks = [[xr, (None, None), (None, p["z_lo"] * u.length)], [xr, (None, None), (p["z_hi"] * u.length, None)]]
        cmds = [eng.group_command(f"gslc{k}", self.mask)]
        cmds += _depth_region(eng, k, "rslc", blocks)
        cmds.append(f"group dslc{k} dynamic gslc{k} region rslc{k} every 1")
        e = f"{lammps_num(0.5 * p['k'] * u.energy / u.length**2)}*{pen}^2"
        return cmds + lammps_addforce(eng, k, f"dslc{k}", comps, e)
