"""Observables of the atomistic scenes (OpenMM units inside, SI-style units in results).

Surface tension of a slab with two free surfaces normal to z, two routes:

* :class:`PressureTensor` — pressure-tensor anisotropy (Irving–Kirkwood /
  Kirkwood–Buff):

      γ = (L_z / 2) [P_zz − ½ (P_xx + P_yy)]        [kJ/(mol nm²)] → mN/m

  with P_ab = (Σ_i m_i v_ia v_ib + W_ab)/V. ``method="pairs"`` (default): the
  **atomic** virial W_ab = Σ_pairs r_ij,a F_ij,b from analytic forces on the
  OpenMM positions (:class:`PropaneVirial`: intermolecular LJ pairs from a
  periodic k-d tree neighbour list, cut at r_c,ij, plus every **bond and angle**);
  the molecular form (centre-of-mass separations, molecular kinetic tensor) is
  recorded alongside as ``surface_tension_molecular``. ``method="strain"``: the
  atomic virial by central finite strains of OpenMM energies
  (``engine.virial_fd``, 12 energy evaluations per sample; the reference the
  pair virial is tested against).
* :class:`TestArea` — test-area perturbation (Gloor et al., J. Chem. Phys. 123,
  134703, 2005): A → A(1 ± ε) with L_z → L_z/(1 ± ε) (constant volume), molecular
  centres of mass scaled, molecules translated rigidly (bonds and angles
  unchanged), ΔU± from OpenMM energies of the perturbed box in a second
  context (the dynamics is not touched), and per sign

      γ± = −(k_BT / ΔA±) ln⟨exp(−ΔU± / k_BT)⟩,   ΔA± = ±ε · 2 L_x L_y

  reported with their mean. A perturbation that makes molecules overlap
  (ΔU > ``overlap_kT`` k_BT in one sample) is refused.

Error bars: Flyvbjerg–Petersen blocking (:func:`blocking`; the plateau must
hold over two successive doublings), with the error at every block length kept
(the plateau is in the results). A series too short for the blocking (fewer than
2 × ``min_blocks`` samples) gets no error bar and says so.

* :class:`DensityProfile` — mass density ρ(z) [kg/m³] of a group along an axis,
  optionally relative to the group's centre of mass (circular mean on a
  periodic axis, so a drifting slab stays centred).
"""

from __future__ import annotations

import numpy as np

import frame
from frame import Result, block_average

from .builders import AMU_KG

KJMOL_NM2_TO_MN_M = 1e3 / 6.02214076e23 * 1e18 * 1e3  # kJ/(mol nm²) -> mN/m  (= 1.66054)
AMU_NM3_TO_KG_M3 = AMU_KG * 1e27  # amu/nm³ -> kg/m³   (= 1.66054)
KJMOL_NM3_TO_MPA = 1e3 / 6.02214076e23 * 1e27 * 1e-6  # kJ/(mol nm³) -> MPa (= 1.66054)


# ------------------------------------------------------------------ blocking
def blocking(x, min_blocks: int = 8, min_block_length: int = 1) -> dict:
    """Flyvbjerg–Petersen blocking of a time series.

    Returns ``mean``, ``error`` (the plateau value: the first level whose estimate
    the next **two** levels match within the combined uncertainties — stricter than
    ``frame.block_average``, which stops at the first agreeing pair and so, on a
    slowly rising curve, too early — the largest of the three; else the largest
    estimate with at least ``min_blocks`` blocks), ``plateau`` (True when such a
    level was found; then also ``plateau_block_length``; the search starts at
    blocks of ``min_block_length`` samples),
    ``too_short`` (fewer than 2 × ``min_blocks`` samples: no error, ``error`` is
    NaN) and the table ``block_length`` [samples], ``n_blocks``, ``errors``,
    ``uncertainties`` over all levels with at least ``min_blocks`` blocks."""
    x = np.asarray(x, dtype=np.float64).ravel()
    n = len(x)
    out = {
        "mean": float(x.mean()) if n else float("nan"),
        "error": float("nan"),
        "plateau": False,
        "too_short": n < 2 * min_blocks,
        "block_length": [],
        "n_blocks": [],
        "errors": [],
        "uncertainties": [],
        "n_samples": n,
    }
    if out["too_short"]:
        return out
    y, b = x.copy(), 1
    while len(y) >= min_blocks:
        m = len(y)
        e = float(np.sqrt(y.var() / (m - 1)))
        out["block_length"].append(b)
        out["n_blocks"].append(m)
        out["errors"].append(e)
        out["uncertainties"].append(e / np.sqrt(2.0 * (m - 1)))
        y = 0.5 * (y[: m // 2 * 2 : 2] + y[1 : m // 2 * 2 : 2])
        b *= 2
    errs, uncs = out["errors"], out["uncertainties"]
    k0 = next((k for k, b in enumerate(out["block_length"]) if b >= min_block_length), len(errs))
    for k in range(k0, len(errs) - 2):
        # plateau: the estimate stays within the combined uncertainty over two successive doublings
        if all(abs(errs[k + d] - errs[k]) < np.hypot(uncs[k], uncs[k + d]) for d in (1, 2)):
            out["error"], out["plateau"] = max(errs[k : k + 3]), True
            out["plateau_block_length"] = out["block_length"][k]
            break
    else:
        out["error"] = max(errs)
    return out


#: shortest block [ps] at which a surface-tension plateau is looked for: below it every
#: route's blocking curve still rises (measured), and the atomic virial's bond vibrations
#: give a spurious flat stretch at 20–80 fs blocks
PLATEAU_MIN_PS = 0.3


def blocking_result(
    x,
    unit: str,
    doc: str,
    scale: float = 1.0,
    mean: float | None = None,
    sample_interval: float | None = None,
    min_blocks: int = 8,
    plateau_min_ps: float = PLATEAU_MIN_PS,
) -> tuple[Result, dict]:
    """(Result with the blocking error, blocking table); ``scale`` multiplies mean and
    errors, ``mean`` replaces the series mean (for linearised estimators). A series
    too short for one blocking level gets error None and a doc that says so. With
    ``sample_interval`` [ps] the plateau is searched from blocks of ``plateau_min_ps`` on."""
    mb = int(np.ceil(plateau_min_ps / sample_interval - 1e-9)) if sample_interval else 1
    bl = blocking(x, min_blocks, max(1, mb))
    value = bl["mean"] * scale if mean is None else mean
    if bl["too_short"]:
        return Result(
            value,
            None,
            unit,
            doc + f"; NO ERROR BAR: {bl['n_samples']} samples are too short for "
            f"block averaging (needs >= {2 * min_blocks}); run longer",
        ), bl
    note = "" if bl["plateau"] else "; no plateau over block lengths: the error is a lower bound, run longer"
    if sample_interval is not None:
        bl["block_length_ps"] = [b * sample_interval for b in bl["block_length"]]
    bl["errors"] = [e * abs(scale) for e in bl["errors"]]
    bl["uncertainties"] = [e * abs(scale) for e in bl["uncertainties"]]
    bl["error"] = bl["error"] * abs(scale)
    return Result(value, bl["error"], unit, doc + note), bl


# ----------------------------------------------------------- pair virial
def first_sites(mol) -> np.ndarray:
    """Index of the first site of every molecule (molecule indices 0 .. n−1)."""
    mol = np.asarray(mol)
    first = np.full(int(mol.max()) + 1, len(mol))
    np.minimum.at(first, mol, np.arange(len(mol)))
    return first


def make_whole(x, mol, first, L):
    """Positions with every molecule whole: each site at the minimum image of its
    molecule's first site (molecules smaller than half the box)."""
    ref = x[first[mol]]
    d = x - ref
    d -= L * np.round(d / L)
    return ref + d


class PropaneVirial:
    """Analytic virial of the propane model (``propane_forcefield``: per-pair cut LJ
    without intramolecular pairs, harmonic bonds and angles) on given positions.

    :meth:`compute` returns (W_atomic, W_molecular) [kJ/mol], 3×3:

    * atomic: W = Σ_LJ pairs r_ij ⊗ F_ij + Σ_bonds r_ij ⊗ F_ij
      + Σ_angles (r_ji ⊗ F_i + r_jk ⊗ F_k)   (r_ij = r_i − r_j, minimum image;
      F_ij the force on i from j; the shift of the LJ changes no force);
    * molecular: W = Σ_LJ pairs R_IJ ⊗ F_ij with R_IJ the minimum-image
      centre-of-mass separation of the two molecules (intramolecular forces
      drop out).

    Neighbour list: a periodic ``scipy.spatial.cKDTree`` at the largest cut-off,
    rebuilt every call.
    """

    def __init__(self, system, r_cut_sigma: float | None = None, gold: bool = False):
        from .forcefield import PROPANE

        self.P = PROPANE
        kc = PROPANE["r_cut_sigma"] if r_cut_sigma is None else float(r_cut_sigma)
        names = list(system.type_names)
        self.gold = bool(gold) and "Au" in names
        self.n_all = int(system.n)
        if self.gold:
            # to_system's layout: the propane sites first, then the gold
            n_p = len(system.group("propane"))
            if not np.array_equal(system.group("propane"), np.arange(n_p)):
                raise frame.ValidationError(
                    "PropaneVirial(gold=True): the propane sites must come first (builders.to_system's layout)"
                )
            self.n_p = n_p
            e, s_ = PROPANE["au_ch"]
            self.au_eps, self.au_rc = e, kc * s_
            self.au_sig = s_
            names = names[: names.index("Au")]
        else:
            self.n_p = self.n_all
        per_type = {}
        for t, nm in enumerate(names):
            if (nm, nm) not in PROPANE["lj"]:
                raise frame.ValidationError(
                    f"PropaneVirial: type {nm!r} is not a propane site (CH3, CH2 only; Au with gold=True)"
                )
            per_type[t] = PROPANE["lj"][(nm, nm)]
        nt = len(names)
        eps = np.array([[np.sqrt(per_type[i][0] * per_type[j][0]) for j in range(nt)] for i in range(nt)])
        sig = np.array([[0.5 * (per_type[i][1] + per_type[j][1]) for j in range(nt)] for i in range(nt)])
        self.eps, self.sig, self.rc = eps, sig, kc * sig
        self.r_max = float(self.rc.max())
        n_p = self.n_p
        self.types = np.asarray(system.types)[:n_p]
        topo = system.topology
        self.mol = np.asarray(topo.molecules)[:n_p]
        self.bonds = np.asarray(topo.bonds, int).reshape(-1, 2)
        self.angles = np.asarray(topo.angles, int).reshape(-1, 3)
        self.masses = np.asarray(system.masses, float)[:n_p]
        self.n_mol = int(self.mol.max()) + 1
        self.M = np.bincount(self.mol, weights=self.masses, minlength=self.n_mol)
        self.first = first_sites(self.mol)

    def whole(self, x, L):
        """Positions with every molecule whole (minimum image to its first site)."""
        return make_whole(x, self.mol, self.first, L)

    def com(self, xw):
        w = self.masses / self.M[self.mol]
        return np.stack([np.bincount(self.mol, weights=w * xw[:, a], minlength=self.n_mol) for a in range(3)], 1)

    def _lj_pairs(self, x, L):
        """Intermolecular LJ pairs inside their cut-offs: (i, j, d = r_i − r_j, F_ij on i)."""
        from scipy.spatial import cKDTree

        L = np.asarray(L, float)
        xm = np.mod(np.asarray(x, float), L)
        pairs = cKDTree(xm, boxsize=L).query_pairs(self.r_max, output_type="ndarray")
        i, j = pairs[:, 0], pairs[:, 1]
        keep = self.mol[i] != self.mol[j]
        i, j = i[keep], j[keep]
        d = xm[i]
        d -= xm[j]
        d -= L * np.rint(d * (1.0 / L))
        r2 = np.einsum("pa,pa->p", d, d)
        tij = self.types[i] * len(self.eps) + self.types[j]
        inside = r2 < self.rc.ravel()[tij] ** 2
        if not inside.all():
            i, j, d, r2, tij = i[inside], j[inside], d[inside], r2[inside], tij[inside]
        s6 = (self.sig.ravel()[tij] ** 2 / r2) ** 3
        fr = 24.0 * self.eps.ravel()[tij] * (2.0 * s6 * s6 - s6) / r2  # |F|/r: F_ij = fr * d
        return i, j, d, d * fr[:, None]

    def _au_pairs(self, x, L):
        """Au–CH_x pairs inside r_c (gold=True): (propane index, global gold index,
        d = r_i − r_j, F on the propane site)."""
        from scipy.spatial import cKDTree

        xm = np.mod(np.asarray(x, float), L)
        tp, tg = cKDTree(xm[: self.n_p], boxsize=L), cKDTree(xm[self.n_p :], boxsize=L)
        sp = tp.sparse_distance_matrix(tg, self.au_rc, output_type="ndarray")
        i, j = sp["i"].astype(np.int64), sp["j"].astype(np.int64) + self.n_p
        d = xm[i] - xm[j]
        d -= L * np.rint(d / L)
        r2 = np.einsum("pa,pa->p", d, d)
        s6 = (self.au_sig**2 / r2) ** 3
        fr = 24.0 * self.au_eps * (2.0 * s6 * s6 - s6) / r2
        return i, j, d, d * fr[:, None]

    def _contributions(self, x, L):
        """Every force term as (r (P, 3), F (P, 3), owners): W = Σ r ⊗ F, and each
        term's share of a site-resolved virial goes half to each of its two owner
        index arrays (LJ: i, j; bond: both ends; angle arm a–c: a and the centre c;
        with gold=True also the Au–CH_x pairs, last: Au–Au (EAM) is not included, so
        cells holding gold miss its part)."""
        L = np.asarray(L, float)
        x_all = np.asarray(x, float)
        x = x_all[: self.n_p]
        i, j, d, fd = self._lj_pairs(x, L)
        out = [(d, fd, (i, j))]
        xw = self.whole(x, L)
        if len(self.bonds):
            a, b = self.bonds[:, 0], self.bonds[:, 1]
            db = xw[a] - xw[b]
            r = np.sqrt(np.einsum("pa,pa->p", db, db))
            f = -self.P["bond_k"] * (r - self.P["bond_r0"]) / r  # F_a = f * db
            out.append((db, db * f[:, None], (a, b)))
        if len(self.angles):
            a, c, b = self.angles[:, 0], self.angles[:, 1], self.angles[:, 2]
            u, v = xw[a] - xw[c], xw[b] - xw[c]
            ru, rv = np.linalg.norm(u, axis=1), np.linalg.norm(v, axis=1)
            cos = np.clip(np.einsum("pa,pa->p", u, v) / (ru * rv), -1.0, 1.0)
            th = np.arccos(cos)
            sin = np.maximum(np.sqrt(1.0 - cos * cos), 1e-12)
            pre = self.P["angle_k"] * (th - np.deg2rad(self.P["angle_theta0_deg"])) / sin  # F = pre * dcos/dr
            Fa = pre[:, None] * (v / (ru * rv)[:, None] - (cos / ru**2)[:, None] * u)
            Fb = pre[:, None] * (u / (ru * rv)[:, None] - (cos / rv**2)[:, None] * v)
            out += [(u, Fa, (a, c)), (v, Fb, (b, c))]
        if self.gold:
            gi, gj, gd, gf = self._au_pairs(x_all, L)
            out.append((gd, gf, (gi, gj)))
        return out, xw, (i, fd, j)

    def compute(self, x, L):
        if self.gold:
            raise frame.ValidationError("PropaneVirial.compute: propane-only (use site_virial with gold=True)")
        terms, xw, (i, fd, j) = self._contributions(x, L)
        w = sum(r.T @ f for r, f, _ in terms)
        # molecular: R_IJ = d − o_i + o_j (o: site offset from its molecule's centre), so
        # W_mol = W_LJ − Σ_sites o ⊗ f_LJ with f_LJ the total LJ force on each site
        o = xw - self.com(xw)[self.mol]
        n = len(x)
        f_site = np.stack(
            [
                np.bincount(i, weights=fd[:, a], minlength=n) - np.bincount(j, weights=fd[:, a], minlength=n)
                for a in range(3)
            ],
            1,
        )
        w_mol = terms[0][0].T @ terms[0][1] - o.T @ f_site
        return w, w_mol

    def site_virial(self, x, L, a: int = 0, b: int = 2) -> np.ndarray:
        """Per-site virial ½(r_a F_b + r_b F_a) [kJ/mol], each term split half to
        each owner (:meth:`_contributions`); summed over sites it is W_ab of
        :meth:`compute`. Divided by a cell's volume and summed over its sites, it
        is the configurational part of the local pressure tensor (5.17)."""
        terms, _, _ = self._contributions(x, L)
        n = self.n_all
        out = np.zeros(n)
        for r, f, (p, q) in terms:
            c = 0.25 * (r[:, a] * f[:, b] + r[:, b] * f[:, a])
            out += np.bincount(p, weights=c, minlength=n) + np.bincount(q, weights=c, minlength=n)
        return out

    def molecular_kinetic_tensor(self, v):
        v = np.asarray(v, float)
        P = np.stack([np.bincount(self.mol, weights=self.masses * v[:, a], minlength=self.n_mol) for a in range(3)], 1)
        return (P / self.M[:, None]).T @ P


def _anisotropy(p, Lz):
    return 0.5 * Lz * (p[2, 2] - 0.5 * (p[0, 0] + p[1, 1])) * KJMOL_NM2_TO_MN_M


class PressureTensor(frame.Observable):
    """Diagonal pressure tensor [kJ/(mol nm³)] and slab surface tension [mN/m]
    (module doc). ``method``: ``pairs`` (atomic virial from analytic pair, bond and
    angle forces, plus the molecular form; one neighbour search per sample) or
    ``strain`` (atomic virial by finite strains of OpenMM energies, 12 energy
    evaluations per sample). ``wall_seconds`` accumulates the sampling cost."""

    name = "pressure_tensor"

    def __init__(self, every=10, method: str = "pairs", name=None):
        super().__init__(every, name)
        if method not in ("pairs", "strain"):
            raise frame.ValidationError(f"PressureTensor: method must be 'pairs' or 'strain', got {method!r}")
        self.method = method
        self.requires = frozenset({"positions", "velocities"} if method == "pairs" else {"velocities", "virial"})
        self.wall_seconds = 0.0
        self.tables = {}

    def setup(self, sim):
        self.volume = sim.system.box.volume
        self.L = np.asarray(sim.system.box.lengths, float)
        self.Lz = float(self.L[2])
        self.dt = float(sim.integrator.dt)
        self.virial = PropaneVirial(sim.system) if self.method == "pairs" else None
        self.units = {
            "p_xx": "kJ/(mol nm^3)",
            "p_yy": "kJ/(mol nm^3)",
            "p_zz": "kJ/(mol nm^3)",
            "surface_tension": "mN/m",
            "surface_tension_molecular": "mN/m",
        }

    def sample(self, st):
        import time

        t0 = time.perf_counter()
        k = st.kinetic_tensor()
        if self.method == "pairs":
            w, wm = self.virial.compute(st.positions, self.L)
        else:
            w, wm = st.virial, None
        p = (k + w) / self.volume
        row = {"p_xx": p[0, 0], "p_yy": p[1, 1], "p_zz": p[2, 2], "surface_tension": _anisotropy(p, self.Lz)}
        if wm is not None:
            pm = (self.virial.molecular_kinetic_tensor(st.velocities) + wm) / self.volume
            row["surface_tension_molecular"] = _anisotropy(pm, self.Lz)
        self.wall_seconds += time.perf_counter() - t0
        return row

    def context(self):
        """The method, box, time step [ps] and the sampling cost [s] (what :meth:`results`
        and the route costs need besides the samples)."""
        return {
            **super().context(),
            "method": self.method,
            "box": [float(v) for v in self.L],
            "dt": self.dt,
            "wall_seconds": self.wall_seconds,
        }

    def restore_context(self, ctx):
        super().restore_context(ctx)
        self.method = str(ctx["method"])
        self.L = np.asarray(ctx["box"], float)
        self.Lz = float(self.L[2])
        self.volume = float(np.prod(self.L))
        self.dt = float(ctx["dt"])
        self.wall_seconds = float(ctx["wall_seconds"])
        self.virial = None
        self.tables = {}

    def sample_interval(self):
        s = np.asarray(self.steps)
        return float(np.median(np.diff(s)) * self.dt) if len(s) > 1 else None

    def results(self):
        g = self.array("surface_tension")
        if len(g) == 0:
            return {}
        kind = "pair forces" if self.method == "pairs" else "finite strains of OpenMM energies"
        out = {}
        r, self.tables["surface_tension"] = blocking_result(
            g,
            "mN/m",
            f"(L_z/2)[P_zz − (P_xx+P_yy)/2], atomic virial (LJ, bonds, angles) from {kind}, {len(g)} samples",
            sample_interval=self.sample_interval(),
        )
        out["surface_tension"] = r
        gm = self.array("surface_tension_molecular")
        if len(gm):
            r, self.tables["surface_tension_molecular"] = blocking_result(
                gm,
                "mN/m",
                f"(L_z/2)[P_zz − (P_xx+P_yy)/2], molecular virial (centre-of-mass separations, "
                f"molecular kinetic tensor), {len(gm)} samples",
                sample_interval=self.sample_interval(),
            )
            out["surface_tension_molecular"] = r
        return out


# ------------------------------------------------------------- test area
def area_perturbed_positions(x, mol, masses, box, eps):
    """(positions, box) after A → A(1+ε), L_z → L_z/(1+ε) with molecular centres of
    mass scaled and molecules translated rigidly; ``x`` must hold whole molecules."""
    s = np.array([np.sqrt(1.0 + eps), np.sqrt(1.0 + eps), 1.0 / (1.0 + eps)])
    n_mol = int(mol.max()) + 1
    M = np.bincount(mol, weights=masses, minlength=n_mol)
    R = np.zeros((n_mol, 3))
    np.add.at(R, mol, masses[:, None] * x)
    R /= M[:, None]
    return x + (R * (s - 1.0))[mol], np.asarray(box, float) * s


class TestArea(frame.Observable):
    """Test-area ΔU± [kJ/mol] for A → A(1 ± ``strain``) at constant volume (module doc).

    The perturbed energies come from a second OpenMM context of the same System on
    the same platform (so the integrating context, its neighbour list and the
    trajectory are untouched); ``wall_seconds`` accumulates the sampling cost.
    """

    name = "test_area"
    requires = frozenset({"positions"})
    __test__ = False  # not a pytest class

    def __init__(
        self,
        every=20,
        strain: float = 5e-4,
        kT: float | None = None,
        overlap_kT: float = 50.0,
        max_strain: float = 0.05,
        name=None,
    ):
        super().__init__(every, name)
        strain = float(strain)
        if not 0 < strain <= max_strain:
            raise frame.ValidationError(
                f"test-area strain must be in (0, {max_strain}], got {strain}: a perturbation this large compresses "
                f"L_z by {1 - 1 / (1 + abs(strain)):.1%} and molecules overlap (ΔU ≫ k_BT); the method needs "
                "|ΔU| of order k_BT (ε ≈ 1e-4 .. 1e-3)"
            )
        self.strain, self.kT, self.overlap_kT = strain, kT, float(overlap_kT)
        self.wall_seconds = 0.0
        self.tables = {}
        self.groups = set(range(32))  # every force group, energy-only corrections included

    def setup(self, sim):
        s = sim.system
        if self.kT is None:
            self.kT = float(getattr(sim.integrator, "kT", 0.0) or 0.0) or None
        if not self.kT:
            raise frame.ValidationError("TestArea: give kT [kJ/mol]")
        self.mol = np.asarray(s.topology.molecules)
        if np.any(self.mol < 0):
            raise frame.ValidationError("TestArea: every particle must belong to a molecule")
        self.first = first_sites(self.mol)
        self.masses = np.asarray(s.masses, float)
        self.L = np.asarray(s.box.lengths, float)
        self.area2 = 2.0 * self.L[0] * self.L[1]  # two interfaces
        self.dt = float(sim.integrator.dt)
        self._sim = sim  # the engine is compiled after the observables' setup

    def context(self):
        """Strain, k_BT [kJ/mol], the two interfaces' area 2 L_x L_y [nm²], the time step
        [ps] and the sampling cost [s] (what :meth:`results` needs besides ΔU±)."""
        return {
            **super().context(),
            "strain": self.strain,
            "kT": self.kT,
            "overlap_kT": self.overlap_kT,
            "area2": self.area2,
            "dt": self.dt,
            "wall_seconds": self.wall_seconds,
        }

    def restore_context(self, ctx):
        super().restore_context(ctx)
        self.strain, self.kT = float(ctx["strain"]), float(ctx["kT"])
        self.overlap_kT, self.area2 = float(ctx["overlap_kT"]), float(ctx["area2"])
        self.dt, self.wall_seconds = float(ctx["dt"]), float(ctx["wall_seconds"])
        self.tables = {}
        self._sim = None  # rebuilt from run data: no engine, no new samples

    def energy(self, x, box):
        """U [kJ/mol] of positions ``x`` in a box of edges ``box`` (the engine's ``energy_at``)."""
        eng = getattr(self._sim, "engine", None)
        if not hasattr(eng, "energy_at"):
            raise frame.ValidationError(
                "TestArea needs an engine that evaluates energies of perturbed boxes (energy_at: the OpenMM backend)"
            )
        return eng.energy_at(x, box)

    def delta_u(self, positions):
        """(ΔU+, ΔU−) [kJ/mol] of the configuration ``positions`` [nm]."""
        x = make_whole(np.asarray(positions, float), self.mol, self.first, self.L)
        u0 = self.energy(x, self.L)
        du = []
        for sgn in (1, -1):
            xp, bp = area_perturbed_positions(x, self.mol, self.masses, self.L, sgn * self.strain)
            du.append(self.energy(xp, bp) - u0)
        bad = max(du) / self.kT
        if not np.isfinite(bad) or bad > self.overlap_kT:
            raise frame.ValidationError(
                f"test-area perturbation ε = ±{self.strain} makes molecules overlap: ΔU = {max(du):.4g} kJ/mol "
                f"= {bad:.3g} k_BT in one sample (limit {self.overlap_kT:g} k_BT); use a smaller strain"
            )
        return du[0], du[1]

    def sample(self, st):
        import time

        t0 = time.perf_counter()
        dp, dm = self.delta_u(st.positions)
        self.wall_seconds += time.perf_counter() - t0
        return {"dU_plus": dp, "dU_minus": dm}

    def sample_interval(self):
        s = np.asarray(self.steps)
        return float(np.median(np.diff(s)) * self.dt) if len(s) > 1 else None

    def gammas(self):
        """{'plus', 'minus', 'mean'}: (value [mN/m], linearised per-sample series [mN/m])."""
        out = {}
        lin = {}
        for key, sgn in (("plus", 1), ("minus", -1)):
            du = self.array("dU_" + key)
            dA = sgn * self.strain * self.area2
            w = np.exp(-(du - du.mean()) / self.kT)  # shifted for range; the shift cancels below
            mw = w.mean()
            g = (-(self.kT / dA) * (np.log(mw) - du.mean() / self.kT)) * KJMOL_NM2_TO_MN_M
            # delta method: δγ = −(kT/ΔA) δ⟨w⟩/⟨w⟩ → per-sample linearised series with mean γ
            lin[key] = g - (self.kT / dA) * (w / mw - 1.0) * KJMOL_NM2_TO_MN_M
            out[key] = (float(g), lin[key])
        out["mean"] = (0.5 * (out["plus"][0] + out["minus"][0]), 0.5 * (lin["plus"] + lin["minus"]))
        return out

    def results(self):
        if len(self.array("dU_plus")) == 0:
            return {}
        n = len(self.array("dU_plus"))
        dt = self.sample_interval()
        out = {}
        base = (
            f"test area, ΔA/A = ±{self.strain:g} at constant volume, molecular centres scaled, ΔU from "
            f"OpenMM energies, {n} samples"
        )
        for key, (g, series) in self.gammas().items():
            name = "surface_tension_test_area" + ("" if key == "mean" else "_" + key)
            doc = base + {"plus": ", A(1+ε)", "minus": ", A(1−ε)", "mean": ", mean of the two signs"}[key]
            r, self.tables[name] = blocking_result(series, "mN/m", doc, mean=g, sample_interval=dt)
            out[name] = r
        return out


class LocalStress(frame.Observable):
    """Local pressure tensor component P_ab [MPa] on an (x, z) grid of ``bins`` =
    (n_x, n_z) cells spanning the box (each the full box along y), from
    :class:`PropaneVirial` (intermolecular LJ, bonds, angles; with ``gold`` also the
    Au–CH_x pairs, so cells of liquid next to a wall are complete — Au–Au, EAM, is
    left out, and cells holding gold miss it):

        P_ab(C) = (1/V_C) [Σ_{i∈C} m_i v'_a v'_b + Σ_{i∈C} ½ Σ_j ½(r_a F_b + r_b F_a)_ij],

    the configurational part as (5.17) — each pair's virial split between the
    cells of its two sites — and the kinetic part with peculiar velocities v'
    (the cell's mass-weighted mean velocity removed at each sample). Summed over
    all cells it is the global pressure tensor. ``maps()`` returns the mean
    (n_z, n_x) map; each sample's map is also projected on sin(2π z/L_z)
    (``sin_amplitude``: 2⟨P_ab sin kz⟩ over the cells), the shear stress of the
    cosine-shear flow."""

    name = "local_stress"
    requires = frozenset({"positions", "velocities"})

    def __init__(
        self, every=20, bins=(1, 20), component=(0, 2), r_cut_sigma: float | None = None, gold=False, name=None
    ):
        super().__init__(every, name)
        self.gold = bool(gold)
        self.bins = (int(bins[0]), int(bins[1]))
        self.ab = tuple(int(c) for c in component)
        self.r_cut_sigma = r_cut_sigma
        self._sum = np.zeros((self.bins[1], self.bins[0]))
        self._n = 0

    def setup(self, sim):
        s = sim.system
        self.idx = s.group("propane")
        if len(self.idx) != s.n and not self.gold:
            raise frame.ValidationError(
                "LocalStress: a system with gold needs gold=True (the Au–CH_x pairs' virial; "
                "Au–Au is left out, so only cells without gold are complete)"
            )
        self.vir = PropaneVirial(s, self.r_cut_sigma, gold=self.gold)
        self.L = np.asarray(s.box.lengths, float)
        self.vcell = self.L.prod() / (self.bins[0] * self.bins[1])
        self.m = np.asarray(s.masses, float)
        zc = (np.arange(self.bins[1]) + 0.5) * self.L[2] / self.bins[1]
        self._sin = np.sin(2 * np.pi * zc / self.L[2])

    def sample_map(self, x, v):
        a, b = self.ab
        w = self.vir.site_virial(x, self.L, a, b)
        xm = np.mod(x, self.L)
        cx = np.minimum((xm[:, 0] / self.L[0] * self.bins[0]).astype(np.int64), self.bins[0] - 1)
        cz = np.minimum((xm[:, 2] / self.L[2] * self.bins[1]).astype(np.int64), self.bins[1] - 1)
        cell = cz * self.bins[0] + cx
        nc = self.bins[0] * self.bins[1]
        M = np.bincount(cell, weights=self.m, minlength=nc)
        pa = np.bincount(cell, weights=self.m * v[:, a], minlength=nc)
        pb = np.bincount(cell, weights=self.m * v[:, b], minlength=nc)
        kin = np.bincount(cell, weights=self.m * v[:, a] * v[:, b], minlength=nc) - pa * pb / np.maximum(M, 1e-300)
        conf = np.bincount(cell, weights=w, minlength=nc)
        return ((kin + conf) / self.vcell * KJMOL_NM3_TO_MPA).reshape(self.bins[1], self.bins[0])

    def sample(self, st):
        m = self.sample_map(np.asarray(st.positions, float), np.asarray(st.velocities, float))
        self._sum += m
        self._n += 1
        return {"sin_amplitude": float(2.0 * np.mean(m.mean(1) * self._sin)), "mean": float(m.mean())}

    def maps(self):
        return self._sum / max(self._n, 1)

    def get_state(self):
        d = super().get_state()
        d["sum"], d["n"] = self._sum, np.asarray(self._n)
        return d

    def set_state(self, d):
        super().set_state({k: v for k, v in d.items() if k not in ("sum", "n")})
        if "sum" in d:
            self._sum, self._n = np.array(d["sum"], float), int(d["n"])


class DensityProfile(frame.Observable):
    """ρ(z) [kg/m³] of ``group`` in ``bins`` slabs along ``axis``; ``center``: relative to the COM."""

    name = "density_profile"
    requires = frozenset({"positions"})

    def __init__(
        self,
        every=100,
        group: str = "propane",
        axis: int = 2,
        bins: int = 100,
        center: bool = False,
        central_halfwidth: float | None = None,
        name=None,
    ):
        super().__init__(every, name)
        self.group, self.axis, self.bins, self.center = group, axis, int(bins), center
        self.central_halfwidth = central_halfwidth
        self.hist = None
        self.count = 0

    def setup(self, sim):
        s = sim.system
        self.idx = s.group(self.group)
        self.m = s.masses[self.idx]
        self.L = float(s.box.lengths[self.axis])
        area = float(np.prod(np.delete(s.box.lengths, self.axis)))
        self.edges = (
            np.linspace(-0.5 * self.L, 0.5 * self.L, self.bins + 1)
            if self.center
            else np.linspace(0.0, self.L, self.bins + 1)
        )
        self.bin_volume = area * self.L / self.bins
        self.hist = np.zeros(self.bins)
        self.units = {"central_density": "kg/m^3"}

    def context(self):
        """The axis length, binning and bin volume (what :meth:`profile` and :meth:`results`
        need besides the histogram)."""
        return {
            **super().context(),
            "axis": self.axis,
            "bins": self.bins,
            "center": self.center,
            "central_halfwidth": self.central_halfwidth,
            "L": self.L,
            "bin_volume": self.bin_volume,
        }

    def restore_context(self, ctx):
        super().restore_context(ctx)
        self.axis, self.bins, self.center = int(ctx["axis"]), int(ctx["bins"]), bool(ctx["center"])
        self.central_halfwidth = ctx["central_halfwidth"]
        self.L, self.bin_volume = float(ctx["L"]), float(ctx["bin_volume"])
        self.edges = (
            np.linspace(-0.5 * self.L, 0.5 * self.L, self.bins + 1)
            if self.center
            else np.linspace(0.0, self.L, self.bins + 1)
        )
        self.hist = np.zeros(self.bins)
        self.count = 0

    def sample(self, st):
        z = np.mod(st.positions[self.idx, self.axis], self.L)
        if self.center:
            th = 2 * np.pi * z / self.L
            c = np.arctan2((self.m * np.sin(th)).sum(), (self.m * np.cos(th)).sum()) * self.L / (2 * np.pi)
            z = z - c
            z -= self.L * np.round(z / self.L)
        h, _ = np.histogram(z, bins=self.edges, weights=self.m)
        self.hist += h
        self.count += 1
        row = {}
        if self.central_halfwidth is not None:
            sel = np.abs(z) < self.central_halfwidth
            vol = self.bin_volume * self.bins / self.L * 2 * self.central_halfwidth
            row["central_density"] = float(self.m[sel].sum() / vol * AMU_NM3_TO_KG_M3)
        return row

    def profile(self):
        z = 0.5 * (self.edges[1:] + self.edges[:-1])
        return z, self.hist / max(self.count, 1) / self.bin_volume * AMU_NM3_TO_KG_M3

    def results(self):
        if self.count == 0:
            return {}
        z, rho = self.profile()
        out = {"density_profile_z": Result(z, None, "nm"), "density_profile": Result(rho, None, "kg/m^3")}
        c = self.array("central_density")
        if len(c) >= 2:
            out["central_density"] = Result(*block_average(c), "kg/m^3", "mean density of the central region")
        return out

    def get_state(self):
        d = super().get_state()
        d.update({"hist": self.hist, "count": np.int64(self.count)})
        return d

    def set_state(self, d):
        super().set_state({k: v for k, v in d.items() if k not in ("hist", "count")})
        if "hist" in d:
            self.hist = np.asarray(d["hist"], float).copy()
            self.count = int(d["count"])


def fit_slab_profile(z, rho):
    """Fit ρ(z) = ρ_v + ½(ρ_l − ρ_v)[tanh((z − z1)/d) − tanh((z − z2)/d)]; returns dict."""
    from scipy.optimize import curve_fit

    def f(z, rl, rv, z1, z2, d):
        return rv + 0.5 * (rl - rv) * (np.tanh((z - z1) / d) - np.tanh((z - z2) / d))

    rl0 = float(np.max(rho))
    half = z[rho > 0.5 * rl0]
    p0 = [rl0, 0.0, float(half.min()) if len(half) else -1.0, float(half.max()) if len(half) else 1.0, 0.3]
    try:
        p, cov = curve_fit(f, z, rho, p0=p0, maxfev=20000)
        err = np.sqrt(np.diag(cov))
    except Exception:  # noqa: BLE001 - a failed fit is reported as NaN
        return {"rho_l": np.nan, "rho_l_err": np.nan, "rho_v": np.nan, "z1": np.nan, "z2": np.nan, "d": np.nan}
    return {"rho_l": p[0], "rho_l_err": err[0], "rho_v": p[1], "z1": p[2], "z2": p[3], "d": abs(p[4])}
