"""Embedded-atom method (EAM) gold on OpenMM as a ``CustomGBForce``.

    E = Σ_i F(ρ_i) + ½ Σ_{i≠j} φ(r_ij),      ρ_i = Σ_{j≠i} f(r_ij)

(spec/atomistic.md §1). In OpenMM: ρ is the first, pair computed value
(``ParticlePairNoExclusions``), F(ρ) a single-particle energy term, φ(r) a
pair energy term (OpenMM sums a pair term once per pair, i.e. ½ Σ_{i≠j}).
A per-particle flag ``au`` (1 for EAM atoms, 0 otherwise) restricts the
force to the term's group: every OpenMM force holds all particles.

Two sources:

* ``potential="zjw"`` (default, no file): the Zhou–Johnson–Wadley analytic
  Au (Phys. Rev. B 69, 144113, 2004), lengths Å, energies eV:

      φ(r) = A e^(−α(r/r_e−1)) / (1 + (r/r_e − κ)^20) − B e^(−β(r/r_e−1)) / (1 + (r/r_e − λ)^20)
      f(r) = f_e e^(−β(r/r_e−1)) / (1 + (r/r_e − λ)^20)
      F(ρ) = Σ_i F_ni (ρ/ρ_n − 1)^i  (ρ < ρ_n = 0.85 ρ_e);  Σ_i F_i (ρ/ρ_e − 1)^i  (ρ_n ≤ ρ < ρ_o = 1.15 ρ_e);
             F_e [1 − ln (ρ/ρ_s)^η] (ρ/ρ_s)^η  (ρ ≥ ρ_o)

  cut at 6.5 Å (not shifted: |f|, |φ| < 1e-5 there). The customary √10/2 · a =
  6.4511 Å lies exactly on the fifth neighbour shell of the a = 4.08 Å lattice,
  where rounding decides whether 24 neighbours count (ASE: r ≤ r_c, OpenMM:
  r < r_c): spurious forces ~6e-6 eV/Å; 6.5 Å is clear of every shell at 4.08 Å.
  ``mode="analytic"`` writes these expressions into the OpenMM energy
  strings (exact, about 2× faster on the CPU platform); ``mode="table"``
  tabulates them like any file.
* ``potential=<path>``: any DYNAMO ``funcfl`` (``.eam``) or ``setfl``
  (``.eam.alloy``) single-element file, read through ASE's
  :class:`ase.calculators.eam.EAM`.

Tables: ASE interpolates the file's samples with not-a-knot cubic splines
(scipy ``InterpolatedUnivariateSpline``, φ from r φ without the r = 0
point); OpenMM's ``Continuous1DFunction`` is a natural cubic spline. To make
both the *same function*, OpenMM receives ASE's splines resampled ``refine``
times finer (interpolation differences ~ (dr/refine)^4 f'''', far below 1e-5).

Out of range: at build time the densities of the start are computed
(numpy) and a density above the embedding table's end, or a distance below
the first usable table point, raises :class:`frame.ValidationError`
(``out_of_range="error"``, default). During dynamics F is continued
linearly beyond ρ_max with the slope at ρ_max (LAMMPS' convention) — never
read past the table.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from frame import Param, Term, TermSpec, ValidationError
from frame.units import KJ_PER_MOL_PER_EV

EV_TO_KJMOL = KJ_PER_MOL_PER_EV  # kJ/mol per eV (frame.units)
HARTREE_BOHR = 27.211386245988 * 0.529177210903  # eV Å (funcfl effective-charge convention)


# --------------------------------------------------------------- ZJW gold
@dataclass(frozen=True)
class ZJWParameters:
    """Zhou–Johnson–Wadley 2004 Au parameters [Å, eV]."""

    re: float = 2.885034
    fe: float = 1.529021
    rhoe: float = 19.991632
    rhos: float = 19.991509
    alpha: float = 9.516052
    beta: float = 5.075228
    A: float = 0.229762
    B: float = 0.356666
    kappa: float = 0.356570
    lam: float = 0.748798
    Fn: tuple = (-2.937772, -0.500288, 1.601954, -0.835530)
    F: tuple = (-2.98, 0.00, 1.706587, -1.134778)
    eta: float = 1.021095
    Fe: float = -2.978815
    mass: float = 196.96654
    a: float = 4.08

    cutoff: float = 6.5  # Å; see the module docstring


ZJW_AU = ZJWParameters()


def zjw_au_functions(p: ZJWParameters = ZJW_AU):
    """The ZJW functions (φ(r) [eV], f(r) [-], F(ρ) [eV]) of r [Å] and ρ, NumPy-vectorised."""

    def phi(r):
        s = np.asarray(r, float) / p.re
        return p.A * np.exp(-p.alpha * (s - 1)) / (1 + (s - p.kappa) ** 20) - p.B * np.exp(-p.beta * (s - 1)) / (
            1 + (s - p.lam) ** 20
        )

    def dens(r):
        s = np.asarray(r, float) / p.re
        return p.fe * np.exp(-p.beta * (s - 1)) / (1 + (s - p.lam) ** 20)

    def embed(rho):
        rho = np.asarray(rho, float)
        rn, ro = 0.85 * p.rhoe, 1.15 * p.rhoe
        x1 = rho / rn - 1
        x2 = rho / p.rhoe - 1
        low = sum(c * x1**i for i, c in enumerate(p.Fn))
        mid = sum(c * x2**i for i, c in enumerate(p.F))
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(rho > 0, rho / p.rhos, 1.0) ** p.eta
            high = p.Fe * (1 - np.log(t)) * t
        return np.where(rho < rn, low, np.where(rho < ro, mid, high))

    return phi, dens, embed


def _zjw_openmm_expressions(p: ZJWParameters = ZJW_AU) -> tuple[str, str, str]:
    """Lepton strings for f(r), φ(r) [kJ/mol] with r in nm, and F(rho) [kJ/mol]."""
    ev = EV_TO_KJMOL
    re_nm = p.re / 10.0
    dens = f"({p.fe!r}*exp(-{p.beta!r}*(r/{re_nm!r}-1))/(1+(r/{re_nm!r}-{p.lam!r})^20))"
    phi = (
        f"({ev!r}*({p.A!r}*exp(-{p.alpha!r}*(r/{re_nm!r}-1))/(1+(r/{re_nm!r}-{p.kappa!r})^20)"
        f"-{p.B!r}*exp(-{p.beta!r}*(r/{re_nm!r}-1))/(1+(r/{re_nm!r}-{p.lam!r})^20)))"
    )
    rn, ro = 0.85 * p.rhoe, 1.15 * p.rhoe

    def poly(cs, ref):
        x = f"(rho/{ref!r}-1)"
        return "(" + "+".join(f"{c!r}*{x}^{i}" if i else f"{c!r}" for i, c in enumerate(cs)) + ")"

    low, mid = poly(p.Fn, rn), poly(p.F, p.rhoe)
    # guard the log for rho = 0 (non-EAM particles): the high branch is never selected there
    high = f"({p.Fe!r}*(1-{p.eta!r}*log(max(rho,1e-12)/{p.rhos!r}))*(max(rho,1e-12)/{p.rhos!r})^{p.eta!r})"
    embed = f"({ev!r}*select(step(rho-{rn!r}), select(step(rho-{ro!r}), {high}, {mid}), {low}))"
    return dens, phi, embed


# ------------------------------------------------------------------ tables
@dataclass
class EAMTables:
    """One element's EAM functions sampled on uniform grids (setfl convention).

    r [Å] = i·dr (i = 0..nr−1), density f(r) [-], rphi = r·φ(r) [eV Å];
    rho = i·drho, embedding F(ρ) [eV]; cutoff [Å]; mass [amu]; a [Å].
    """

    element: str
    Z: int
    mass: float
    a: float
    lattice: str
    dr: float
    density: np.ndarray
    rphi: np.ndarray
    drho: float
    embedding: np.ndarray
    cutoff: float
    source: str = ""

    @property
    def r(self) -> np.ndarray:
        return np.arange(len(self.density)) * self.dr

    @property
    def rho(self) -> np.ndarray:
        return np.arange(len(self.embedding)) * self.drho

    @property
    def rho_max(self) -> float:
        return float((len(self.embedding) - 1) * self.drho)

    @property
    def r_min(self) -> float:
        """Smallest distance the pair table covers (φ is splined from r[1:], as ASE does)."""
        return float(self.dr)

    # -- sources ---------------------------------------------------------
    @classmethod
    def zjw_au(cls, nr: int = 4000, nrho: int = 4000, rho_max: float = 60.0, p: ZJWParameters = ZJW_AU) -> EAMTables:
        """ZJW Au sampled: r on [0, cutoff] (nr points), ρ on [0, rho_max] (3× ρ_e by default)."""
        phi, dens, embed = zjw_au_functions(p)
        dr = p.cutoff / (nr - 1)
        r = np.arange(nr) * dr
        drho = rho_max / (nrho - 1)
        rho = np.arange(nrho) * drho
        return cls(
            "Au",
            79,
            p.mass,
            p.a,
            "fcc",
            dr,
            dens(r),
            r * phi(r),
            drho,
            embed(rho),
            p.cutoff,
            source=f"ZJW 2004 analytic Au, nr={nr}, nrho={nrho}",
        )

    @classmethod
    def from_file(cls, path: str, z2r: str = "ase") -> EAMTables:
        """Read a DYNAMO funcfl (``.eam``) or setfl (``.eam.alloy``, one element) file through ASE.

        funcfl stores effective charges: r φ = c Z(r)² with c = Hartree·Bohr. ASE uses
        CODATA (c = 14.39965 eV Å); LAMMPS uses 27.2 × 0.529 = 14.3888 eV Å (0.075 % smaller
        pair term). ``z2r="lammps"`` rescales to LAMMPS' convention (to compare with it)."""
        from ase.calculators.eam import EAM

        if not os.path.exists(path):
            raise ValidationError(f"EAM potential file {path!r} not found")
        calc = EAM(potential=path)
        if calc.Nelements != 1:
            raise ValidationError(
                f"EAM file {path!r} holds {calc.Nelements} elements; only single-element potentials are supported"
            )
        rphi = np.array(calc.rphi_data[0, 0], float)
        if z2r == "lammps" and calc.form == "eam":
            from ase.units import Bohr, Hartree

            rphi *= 27.2 * 0.529 / (Hartree * Bohr)
        return cls(
            str(calc.elements[0]),
            int(np.atleast_1d(calc.Z)[0]),
            float(np.atleast_1d(calc.mass)[0]),
            float(np.atleast_1d(calc.a)[0]),
            str(calc.lattice[0]),
            float(calc.dr),
            np.array(calc.density_data[0], float),
            rphi,
            float(calc.drho),
            np.array(calc.embedded_data[0], float),
            float(calc.cutoff),
            source=os.path.basename(path) + (" (LAMMPS z2r)" if z2r == "lammps" else ""),
        )

    @classmethod
    def resolve(cls, potential: str) -> EAMTables:
        if potential == "zjw":
            return cls.zjw_au()
        return cls.from_file(potential)

    # -- splines exactly as ASE builds them -------------------------------
    def splines(self):
        """(F(ρ), f(r), φ(r)) as scipy cubic splines, identical to ASE's ``set_splines``."""
        from scipy.interpolate import InterpolatedUnivariateSpline as spline

        r = self.r
        return (
            spline(self.rho, self.embedding, k=3),
            spline(r, self.density, k=3),
            spline(r[1:], self.rphi[1:] / r[1:], k=3),
        )

    def ase_calculator(self):
        """ASE's EAM calculator on these tables (eV, Å): the independent reference."""
        from ase.calculators.eam import EAM

        F, f, phi = self.splines()
        return EAM(
            elements=[self.element],
            embedded_energy=np.array([F]),
            electron_density=np.array([f]),
            phi=np.array([[phi]]),
            d_embedded_energy=np.array([F.derivative()]),
            d_electron_density=np.array([f.derivative()]),
            d_phi=np.array([[phi.derivative()]]),
            cutoff=self.cutoff,
            form="alloy",
            Z=[self.Z],
            nr=len(self.density),
            nrho=len(self.embedding),
            dr=self.dr,
            drho=self.drho,
            lattice=[self.lattice],
            mass=[self.mass],
            a=[self.a],
        )

    def setfl_text(self, energy_scale: float = 1.0, note: str = "") -> str:
        """The DYNAMO setfl (``.eam.alloy``) text: F(ρ), f(r), r φ(r), 17 significant
        digits; energies times ``energy_scale`` (1: eV, as the format has it)."""
        lines = [
            f"frame-atomistic {self.source}{note}",
            "setfl written by frame_atomistic.eam",
            "",
            f"1 {self.element}",
            f"{len(self.embedding)} {self.drho!r} {len(self.density)} {self.dr!r} {self.cutoff!r}",
            f"{self.Z} {self.mass!r} {self.a!r} {self.lattice}",
        ]
        for arr, scale in ((self.embedding, energy_scale), (self.density, 1.0), (self.rphi, energy_scale)):
            lines += [f"{x:.17e}" for x in np.asarray(arr, float) * scale]
        return "\n".join(lines) + "\n"

    def write_setfl(self, path: str) -> str:
        """Write the setfl file (eV, Å) to ``path``."""
        with open(path, "w") as fh:
            fh.write(self.setfl_text())
        return path

    def densities(self, positions_A: np.ndarray, cell_A: np.ndarray | None, pbc) -> tuple[np.ndarray, float]:
        """ρ_i of every atom and the smallest pair distance [Å] (numpy/scipy, for range checks)."""
        from scipy.spatial import cKDTree

        x = np.asarray(positions_A, float)
        pbc = np.asarray(pbc, bool)
        if pbc.all() and cell_A is not None:
            L = np.asarray(cell_A, float)
            tree = cKDTree(np.mod(x, L), boxsize=L)
            xq = np.mod(x, L)
        else:
            tree = cKDTree(x)
            xq = x
        pairs = tree.query_pairs(self.cutoff, output_type="ndarray")
        if len(pairs) == 0:
            return np.zeros(len(x)), np.inf
        d = xq[pairs[:, 0]] - xq[pairs[:, 1]]
        if pbc.all() and cell_A is not None:
            d -= L * np.round(d / L)
        r = np.sqrt((d**2).sum(1))
        _, f, _ = self.splines()
        fr = f(r)
        rho = np.zeros(len(x))
        np.add.at(rho, pairs[:, 0], fr)
        np.add.at(rho, pairs[:, 1], fr)
        return rho, float(r.min())


# ------------------------------------------------------------------- term
def _eam_validate(rt, system) -> None:
    p = rt.params
    if system.units != "openmm":
        raise ValidationError(f"term {rt.label!r}: EAM needs units='openmm' (nm, kJ/mol), got {system.units!r}")
    if not rt.mask.any():
        raise ValidationError(f"term {rt.label!r}: no particles in groups {list(rt.term.groups)}")
    if p["potential"] != "zjw" and not os.path.exists(p["potential"]):
        raise ValidationError(
            f"term {rt.label!r}: EAM potential file {p['potential']!r} not found "
            "(give 'zjw' for the built-in Zhou–Johnson–Wadley Au or a funcfl/setfl path)"
        )
    if p["mode"] == "analytic" and p["potential"] != "zjw":
        raise ValidationError(f"term {rt.label!r}: mode='analytic' exists only for potential='zjw'")


def _eam_cutoff(rt) -> float:
    if rt.params["potential"] == "zjw":
        return ZJW_AU.cutoff / 10.0
    return _tables_for(rt).cutoff / 10.0


_TABLE_CACHE: dict = {}


def _tables_for(rt) -> EAMTables:
    p = rt.params
    key = (p["potential"], p["table_points"])
    if key not in _TABLE_CACHE:
        if p["potential"] == "zjw":
            _TABLE_CACHE[key] = EAMTables.zjw_au(nr=p["table_points"], nrho=p["table_points"])
        else:
            _TABLE_CACHE[key] = EAMTables.from_file(p["potential"])
    return _TABLE_CACHE[key]


EAM_SPEC = TermSpec(
    kind="eam",
    doc=__doc__.split("\n\n")[1],
    params=[
        Param(
            "potential", "zjw", "", "'zjw' (built-in Zhou–Johnson–Wadley Au) or a DYNAMO funcfl/setfl path", kind=str
        ),
        Param(
            "mode",
            "auto",
            "",
            "analytic expressions (zjw only) or tables; auto: analytic for zjw",
            kind=str,
            choices=("auto", "analytic", "table"),
        ),
        Param("table_points", 4000, "", "samples of the built-in ZJW tables (mode=table)", low=50, kind=int),
        Param("refine", 4, "", "OpenMM table points per file table interval (resampled ASE spline)", low=1, kind=int),
        Param(
            "out_of_range",
            "error",
            "",
            "start with densities/distances outside the tables: error or extrapolate (F linear beyond rho_max)",
            kind=str,
            choices=("error", "extrapolate"),
        ),
    ],
    cutoff=_eam_cutoff,
    validate=_eam_validate,
    pairwise=False,
    example=lambda: _eam_example(),
)


def _eam_example():
    """Conformance configuration: bulk fcc gold, 4 × 4 × 4 cubic cells (256 atoms,
    a = 4.08 Å, box 1.632 nm > 2 r_c), displaced by 0.05 Å rms."""
    from ase.build import bulk

    from .builders import to_system

    atoms = bulk("Au", "fcc", a=4.08, cubic=True).repeat((4, 4, 4))
    atoms.positions += np.random.default_rng(2).normal(0, 0.05, atoms.positions.shape)
    s = to_system(gold=atoms, box=np.diag(atoms.cell.array) / 10.0)
    return s, eam_term(group="all")


def eam_term(potential: str = "zjw", group: str = "au", mode: str = "auto", name: str | None = None, **params) -> Term:
    """An EAM term acting on ``group`` (default ``au``; use ``all`` for pure gold)."""
    return Term("eam", params={"potential": potential, "mode": mode, **params}, groups=(group,), name=name)
