"""``lammps`` implementations of the atomistic terms (the LAMMPS contract of
``frame.api``; the backend itself is the frame-lammps plugin). OpenMM units
(nm, ps, kJ/mol) become LAMMPS ``real`` (Å, fs, kcal/mol) through
``ctx.units``.

- ``harmonic_bond`` (5.1) → ``bond_style harmonic``: LAMMPS' E = K (r − r₀)², K = k/2.
- ``harmonic_angle`` (5.2) → ``angle_style harmonic``: E = K (θ − θ₀)², K = k/2, θ₀ in degrees.
- ``lj_molecular`` → ``pair_style lj/cut`` with per-pair cut-offs, ``pair_modify
  shift yes``, ε = 0 pairs left out, and every intramolecular pair excluded
  (``neigh_modify exclude molecule/intra all``; particles in no molecule get
  molecule IDs of their own).
- ``eam`` → ``pair_style eam/alloy`` on frame's own EAM tables (the ZJW
  analytic Au sampled, or the funcfl/setfl file read through ASE) written as a
  setfl file in kcal/mol and Å, mapped onto the LAMMPS types of the term's group
  (``NULL`` elsewhere). LAMMPS interpolates the tables with its own cubic
  splines: energies and forces agree with the OpenMM backend to the tables'
  interpolation error, not to round-off (the built-in ZJW Au is sampled at
  20 000 points for LAMMPS: ~1e-9 of the forces).
"""

from __future__ import annotations

import numpy as np

from frame.api import LammpsPairStyle, lammps_input_file, lammps_num, lammps_type_pairs
from frame.units import KJ_PER_MOL_PER_EV


class LammpsHarmonicBond:
    mask = None

    def __init__(self, rt, ctx):
        self.label, self.cutoff = rt.label, 0.0
        self.k, self.r0 = float(rt.params["k"]), float(rt.params["r0"])

    def bond_style(self, ctx):
        u = ctx.units
        return "harmonic", f"{lammps_num(0.5 * self.k * u.energy / u.length**2)} {lammps_num(self.r0 * u.length)}"

    def energy(self, ctx) -> float:
        return ctx.bonded_energy("ebond")


class LammpsHarmonicAngle:
    mask = None

    def __init__(self, rt, ctx):
        self.label, self.cutoff = rt.label, 0.0
        self.k, self.theta0 = float(rt.params["k"]), float(rt.params["theta0"])

    def angle_style(self, ctx):
        return "harmonic", f"{lammps_num(0.5 * self.k * ctx.units.energy)} {lammps_num(self.theta0)}"

    def energy(self, ctx) -> float:
        return ctx.bonded_energy("eangle")


class LammpsLJMolecular:
    def __init__(self, rt, ctx):
        self.label = rt.label
        self.mask = rt.mask
        self.eps, self.sig, self.rc = (rt.pair_tables[k] for k in ("epsilon", "sigma", "r_cut"))
        self.shift = bool(rt.params["shift"])
        self.cutoff = float(np.max(np.where(self.eps > 0, self.rc, 0.0)))

    def pair_styles(self, ctx, seed_step=None):
        u = ctx.units
        coeffs = {
            (i, j): f"{lammps_num(self.eps[a, b] * u.energy)} {lammps_num(self.sig[a, b] * u.length)} "
            f"{lammps_num(self.rc[a, b] * u.length)}"
            for i, j, a, b in lammps_type_pairs(ctx, self.mask)
            if self.eps[a, b] > 0
        }
        return [
            LammpsPairStyle(
                "lj/cut",
                lammps_num(self.cutoff * u.length),
                coeffs,
                modify=("shift yes",) if self.shift else (),
                zero="0.0 1.0",
            )
        ]

    def setup_commands(self, ctx):
        return ["neigh_modify exclude molecule/intra all"]


class LammpsEAM:
    #: samples of the built-in ZJW functions in LAMMPS' table: its cubic interpolation
    #: then agrees with the analytic functions to ~1e-9 of the forces
    ZJW_POINTS = 20000

    def __init__(self, rt, ctx):
        from .eam import EAMTables, _tables_for

        self.label = rt.label
        self.mask = rt.mask
        zjw = rt.params["potential"] == "zjw"
        self.tables = EAMTables.zjw_au(nr=self.ZJW_POINTS, nrho=self.ZJW_POINTS) if zjw else _tables_for(rt)
        self.cutoff = self.tables.cutoff / 10.0

    def setfl(self, ctx) -> str:
        """frame's tables as a setfl file in LAMMPS' energy unit (kcal/mol for real:
        the file carries no UNITS tag, so LAMMPS reads it as it is)."""
        c = KJ_PER_MOL_PER_EV * ctx.units.energy  # LAMMPS energy per eV
        text = self.tables.setfl_text(c, f" (energies in LAMMPS {ctx.units.style} units)")
        return lammps_input_file(text, ".eam.alloy")

    def pair_styles(self, ctx, seed_step=None):
        inside = set(ctx.ltypes_in(self.mask))
        elems = " ".join(self.tables.element if i in inside else "NULL" for i in range(1, ctx.n_ltypes + 1))
        return [LammpsPairStyle("eam/alloy", "", {}, global_coeff=f"{self.setfl(ctx)} {elems}")]
