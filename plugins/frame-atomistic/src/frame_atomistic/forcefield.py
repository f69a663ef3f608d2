"""United-atom propane and propane–gold force field (spec/atomistic.md §1).

Terms (OpenMM units: nm, kJ/mol, rad):

* ``harmonic_bond`` (5.1):  U = ½ k_V (r − r₀)²  over every topology bond,
  k_V = 60 786 kJ/(mol nm²), r₀ = 0.154 nm.
* ``harmonic_angle`` (5.2): U = ½ k_W (φ − φ₀)²  over every topology angle,
  k_W = 520.558 kJ/(mol rad²), φ₀ = 112.4°.
* ``lj_molecular``: 4ε_ij[(σ_ij/r)¹² − (σ_ij/r)⁶] − U_ij(r_c,ij) for r < r_c,ij = 2.5 σ_ij,
  cut and shifted per type pair, **no LJ between sites of the same molecule**
  (every intramolecular pair is excluded, not only bonded ones). Missing
  pairs are mixed Lorentz–Berthelot (ε_ij = √(ε_i ε_j), σ_ij = (σ_i + σ_j)/2);
  a pair with ε = 0 (Au–Au: gold interacts with gold through EAM only) is
  left out of the OpenMM interaction groups.

Parameters (CH3 15.035 amu, CH2 14.027 amu):

| pair      | ε [kJ/mol] | σ [nm] |
| CH3–CH3   | 0.733      | 0.3905 |
| CH2–CH2   | 0.494      | 0.3905 |
| CH3–CH2   | √(0.733·0.494) | 0.3905 |
| Au–CH3/2  | 1.795      | 0.328  |
"""
from __future__ import annotations

import numpy as np

from frame import ForceField, Param, Term, TermSpec, ValidationError
from frame.terms import lj_check_cutoffs, lj_fill_cutoffs

PROPANE = {
    "mass": {"CH3": 15.035, "CH2": 14.027},
    "bond_k": 60786.0, "bond_r0": 0.154,
    "angle_k": 520.558, "angle_theta0_deg": 112.4,
    "lj": {("CH3", "CH3"): (0.733, 0.3905), ("CH2", "CH2"): (0.494, 0.3905)},
    "au_ch": (1.795, 0.328),
    "r_cut_sigma": 2.5,
}


# ----------------------------------------------------------------- specs
def _need_topology(what):
    def validate(rt, system):
        topo = system.topology
        arr = getattr(topo, what) if topo is not None else np.zeros((0,))
        if len(arr) == 0:
            raise ValidationError(f"term {rt.label!r}: the system has no {what} in its topology")
    return validate


BOND_SPEC = TermSpec(
    kind="harmonic_bond", doc="U = ½ k (r − r0)² over every topology bond (5.1)",
    params=[Param("k", PROPANE["bond_k"], "kJ/(mol nm^2)", "force constant k_V", low=0),
            Param("r0", PROPANE["bond_r0"], "nm", "equilibrium length", low=0, low_inclusive=False)],
    needs_topology=True, validate=_need_topology("bonds"), pairwise=False,
    example=lambda: _propane_example("harmonic_bond"))

ANGLE_SPEC = TermSpec(
    kind="harmonic_angle", doc="U = ½ k (θ − θ0)² over every topology angle (5.2)",
    params=[Param("k", PROPANE["angle_k"], "kJ/(mol rad^2)", "force constant k_W", low=0),
            Param("theta0", PROPANE["angle_theta0_deg"], "deg", "equilibrium angle", low=0, high=180)],
    needs_topology=True, validate=_need_topology("angles"), pairwise=False,
    example=lambda: _propane_example("harmonic_angle"))


def _lj_mix(ti, tj, params):
    return {"epsilon": float(np.sqrt(ti["epsilon"] * tj["epsilon"])), "sigma": 0.5 * (ti["sigma"] + tj["sigma"])}


LJ_MOLECULAR_SPEC = TermSpec(
    kind="lj_molecular",
    doc="cut-and-shifted LJ per type pair (own cut-off r_c = r_cut_sigma·σ_ij), no intramolecular pairs",
    params=[Param("r_cut_sigma", PROPANE["r_cut_sigma"], "sigma", "cut-off per pair in units of its σ_ij", low=0,
                  low_inclusive=False),
            Param("shift", True, "", "shift each pair's U to zero at its cut-off", kind=bool),
            Param("native", True, "", "OpenMM NonbondedForce for the Lorentz–Berthelot pairs when they share one "
                  "cut-off (shift as an energy-only force); False: CustomNonbondedForce", kind=bool)],
    pair_params=[Param("epsilon", unit="kJ/mol", low=0), Param("sigma", unit="nm", low=0, low_inclusive=False),
                 Param("r_cut", None, "nm", low=0, low_inclusive=False)],
    type_params=[Param("epsilon", unit="kJ/mol", low=0), Param("sigma", unit="nm", low=0, low_inclusive=False)],
    mixing=_lj_mix,
    cutoff=lambda rt: float(np.max(np.where(rt.pair_tables["epsilon"] > 0, rt.pair_tables["r_cut"], 0.0))),
    fill=lj_fill_cutoffs,
    validate=lj_check_cutoffs,
    example=lambda: _propane_example("lj_molecular"),
)


def _propane_example(kind):
    """Conformance configuration: liquid propane, 2.2 nm box at 600 kg/m³ (about 87
    molecules), bonds and angles strained by the packing's random placement."""
    from .builders import pack_propane, to_system
    L = np.array([2.2, 2.2, 2.2])
    x = pack_propane([0, 0, 0], L, L, density=600.0, seed=3)
    x = x + np.random.default_rng(4).normal(0, 0.005, x.shape)
    s = to_system(propane=x, box=L, temperature=200.0)
    term = {"harmonic_bond": bond_term, "harmonic_angle": angle_term}.get(kind, lj_term_molecular)()
    return s, term


def bond_term(k: float = PROPANE["bond_k"], r0: float = PROPANE["bond_r0"]) -> Term:
    return Term("harmonic_bond", params={"k": k, "r0": r0})


def angle_term(k: float = PROPANE["angle_k"], theta0: float = PROPANE["angle_theta0_deg"]) -> Term:
    return Term("harmonic_angle", params={"k": k, "theta0": theta0})


def lj_term_molecular(gold: bool = False, r_cut_sigma: float = 2.5, shift: bool = True, native: bool = True,
                      name=None) -> Term:
    """LJ of propane (CH3, CH2) and, with ``gold``, Au–CH_x (Au–Au ε = 0: EAM only)."""
    pairs = {k: {"epsilon": e, "sigma": s} for k, (e, s) in PROPANE["lj"].items()}
    e3, s3 = PROPANE["lj"][("CH3", "CH3")]
    e2, s2 = PROPANE["lj"][("CH2", "CH2")]
    pairs[("CH3", "CH2")] = {"epsilon": float(np.sqrt(e3 * e2)), "sigma": 0.5 * (s3 + s2)}  # Lorentz–Berthelot
    if gold:
        e, s = PROPANE["au_ch"]
        pairs[("Au", "CH3")] = {"epsilon": e, "sigma": s}
        pairs[("Au", "CH2")] = {"epsilon": e, "sigma": s}
        pairs[("Au", "Au")] = {"epsilon": 0.0, "sigma": s}
    return Term("lj_molecular", params={"r_cut_sigma": r_cut_sigma, "shift": shift, "native": native}, pairs=pairs,
                name=name)


def propane_forcefield(**lj) -> ForceField:
    """Bonds, angles and intermolecular LJ of united-atom propane."""
    return ForceField([bond_term(), angle_term(), lj_term_molecular(**lj)])


def propane_gold_forcefield(eam_potential: str = "zjw", eam_mode: str = "auto") -> ForceField:
    """Propane + Au–CH_x LJ + EAM gold (group ``au``)."""
    from .eam import eam_term
    return ForceField([bond_term(), angle_term(), lj_term_molecular(gold=True),
                       eam_term(eam_potential, group="au", mode=eam_mode)])


# ------------------------------------------------------ OpenMM implementations
def _pbc(b) -> bool:
    return bool(b.system.box.periodic.all())


class OpenMMHarmonicBond:
    def __init__(self, rt, b):
        import openmm as mm
        f = mm.HarmonicBondForce()
        for i, j in b.system.topology.bonds:
            f.addBond(int(i), int(j), float(rt.params["r0"]), float(rt.params["k"]))
        f.setUsesPeriodicBoundaryConditions(_pbc(b))
        self.label, self.cutoff = rt.label, 0.0
        self.groups = [b.add_force(f)]


class OpenMMHarmonicAngle:
    def __init__(self, rt, b):
        import openmm as mm
        f = mm.HarmonicAngleForce()
        th0 = np.deg2rad(rt.params["theta0"])
        for i, j, k in b.system.topology.angles:
            f.addAngle(int(i), int(j), int(k), float(th0), float(rt.params["k"]))
        f.setUsesPeriodicBoundaryConditions(_pbc(b))
        self.label, self.cutoff = rt.label, 0.0
        self.groups = [b.add_force(f)]


def intramolecular_pairs(topology, n: int) -> list[tuple[int, int]]:
    """Every pair (i < j) of sites sharing a molecule index; falls back to bonds and
    1-3 angle pairs when the topology has no molecule indices."""
    out = set()
    if topology is None:
        return []
    if topology.molecules is not None:
        mol = np.asarray(topology.molecules)
        order = np.argsort(mol, kind="stable")
        cuts = np.flatnonzero(np.diff(mol[order])) + 1
        for block in np.split(order, cuts):
            if mol[block[0]] < 0:  # negative index: not part of a molecule (gold)
                continue
            block = np.sort(block)
            for a in range(len(block)):
                for c in range(a + 1, len(block)):
                    out.add((int(block[a]), int(block[c])))
    for i, j in topology.bonds:
        out.add((int(min(i, j)), int(max(i, j))))
    for i, _, k in topology.angles:
        out.add((int(min(i, k)), int(max(i, k))))
    return sorted(out)


class OpenMMLJMolecular:
    """``lj_molecular`` on OpenMM: exact per-pair cut and shift, every intramolecular
    pair excluded, ε = 0 pairs skipped.

    OpenMM's CPU platform evaluates ``Discrete2DFunction`` look-ups slowly (≈ 3.5 ms
    per look-up for 660 sites here), so the pair tables are split: the types whose
    pairs follow Lorentz–Berthelot with r_c,ij = r_cut_sigma·σ_ij (CH3, CH2) go into
    one force — OpenMM's native NonbondedForce when they share one cut-off (propane:
    all σ = 0.3905 nm) plus the shift 4ε_ij (k⁻¹² − k⁻⁶), k = r_cut_sigma, as an
    energy-only force; else a CustomNonbondedForce with per-particle √ε_i and σ_i —
    and every other active pair set with equal (ε, σ, r_c) (Au–CH_x) gets its own
    CustomNonbondedForce with constants and interaction groups.
    """

    def __init__(self, rt, b):
        import openmm as mm
        eps, sig, rc = rt.pair_tables["epsilon"], rt.pair_tables["sigma"], rt.pair_tables["r_cut"]
        nt = eps.shape[0]
        kc = float(rt.params["r_cut_sigma"])
        do_shift = bool(rt.params["shift"])
        active = eps > 0
        types = b.system.types
        in_term = rt.mask
        self.label = rt.label
        self.cutoff = float(np.max(np.where(active, rc, 0.0)))
        self.excluded = intramolecular_pairs(b.system.topology, b.system.n)
        self.groups = []
        self.forces = []
        mixed = [t for t in range(nt) if active[t, t]]

        def lb_ok(i, j):
            e = np.sqrt(eps[i, i] * eps[j, j]); s_ = 0.5 * (sig[i, i] + sig[j, j])
            return (np.isclose(eps[i, j], e, rtol=1e-12, atol=0) and np.isclose(sig[i, j], s_, rtol=1e-12)
                    and np.isclose(rc[i, j], kc * s_, rtol=1e-12))
        if not all(lb_ok(i, j) for i in mixed for j in mixed):
            mixed = []
        handled = np.zeros((nt, nt), bool)
        method = b.periodic_method(mm.CustomNonbondedForce)

        def new_force(expr, cutoff):
            f = mm.CustomNonbondedForce(expr)
            f.setNonbondedMethod(method)
            f.setCutoffDistance(float(cutoff))
            f.setUseLongRangeCorrection(False)
            f.setUseSwitchingFunction(False)
            return f

        def finish(f):
            for i, j in self.excluded:
                f.addExclusion(i, j)
            self.forces.append(f)
            self.groups.append(b.add_force(f))

        def members(tset):
            return [int(i) for i in np.flatnonzero(np.isin(types, list(tset)) & in_term)]

        rc_mixed = [rc[i, j] for i in mixed for j in mixed]
        native = bool(mixed) and rt.params["native"] and np.allclose(rc_mixed, rc_mixed[0], rtol=1e-14, atol=0)
        if native:
            # OpenMM's native NonbondedForce (zero charges, no switch, no dispersion correction)
            # gives the truncated LJ forces; the shift, a constant per pair inside r_c, only
            # changes energies: an energy-only force the integrator skips.
            rc0 = float(rc_mixed[0])
            nb = mm.NonbondedForce()
            nb.setNonbondedMethod(b.periodic_method(mm.NonbondedForce))
            nb.setCutoffDistance(rc0)
            nb.setUseDispersionCorrection(False)
            nb.setUseSwitchingFunction(False)
            for i, t in enumerate(types):
                t = int(t)
                ok = t in mixed and bool(in_term[i])
                nb.addParticle(0.0, float(sig[t, t]) if ok else 1.0, float(eps[t, t]) if ok else 0.0)
            for i, j in self.excluded:
                nb.addException(i, j, 0.0, 1.0, 0.0)
            self.forces.append(nb)
            self.groups.append(b.add_force(nb))
            if do_shift:
                f = new_force(f"-step({rc0!r} - r)*4*se1*se2*{(kc ** -12 - kc ** -6)!r}", rc0)
                f.addPerParticleParameter("se")
                for i, t in enumerate(types):
                    t = int(t)
                    ok = t in mixed and bool(in_term[i])
                    f.addParticle([float(np.sqrt(eps[t, t])) if ok else 0.0])
                if len(mixed) < nt or not in_term.all():
                    m = members(mixed)
                    f.addInteractionGroup(m, m)
                for i, j in self.excluded:
                    f.addExclusion(i, j)
                self.forces.append(f)
                try:
                    self.groups.append(b.add_force(f, integrate=False))
                except TypeError:  # older core: an ordinary group (its forces are zero)
                    self.groups.append(b.add_force(f))
            for i in mixed:
                for j in mixed:
                    handled[i, j] = True
        elif mixed:
            shift = f"{(kc ** -12 - kc ** -6)!r}" if do_shift else "0"
            f = new_force("step(rc - r)*4*eps*((sg/r)^12 - (sg/r)^6 - " + shift + ");"
                          f"rc = {kc!r}*sg; eps = se1*se2; sg = 0.5*(s1 + s2)",
                          max(rc[i, j] for i in mixed for j in mixed))
            f.addPerParticleParameter("se")
            f.addPerParticleParameter("s")
            for t in types:
                t = int(t)
                ok = t in mixed
                f.addParticle([float(np.sqrt(eps[t, t])) if ok else 0.0, float(sig[t, t]) if ok else 1.0])
            if len(mixed) < nt or not in_term.all():
                m = members(mixed)
                f.addInteractionGroup(m, m)
            finish(f)
            for i in mixed:
                for j in mixed:
                    handled[i, j] = True
        # remaining active pairs, grouped by identical parameters
        sets: dict = {}
        for i in range(nt):
            for j in range(i, nt):
                if active[i, j] and not handled[i, j]:
                    sets.setdefault((float(eps[i, j]), float(sig[i, j]), float(rc[i, j])), []).append((i, j))
        for (e, s_, r_c), pairs in sets.items():
            c12, c6 = 4 * e * s_ ** 12, 4 * e * s_ ** 6
            sh = (c12 / r_c ** 12 - c6 / r_c ** 6) if do_shift else 0.0
            f = new_force(f"step({r_c!r} - r)*({c12!r}/r^12 - {c6!r}/r^6 - {sh!r})", r_c)
            for _ in types:
                f.addParticle([])
            for i, j in pairs:
                f.addInteractionGroup(members([i]), members([j]))
            finish(f)
