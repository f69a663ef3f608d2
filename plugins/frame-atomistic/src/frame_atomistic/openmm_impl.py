"""OpenMM implementations of the frame-atomistic terms and integrators (the
frame.api contract for the OpenMM backend: each term implementation receives
the OpenMM builder and adds its forces; the integrator builds its
CustomIntegrator). Specs: forcefield.py (propane terms), eam.py (EAM),
dynamics.py (cosine_shear)."""

from __future__ import annotations

import numpy as np

from frame import ValidationError

from .eam import EV_TO_KJMOL, ZJW_AU, EAMTables, _tables_for, _zjw_openmm_expressions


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


def _product_sets(pairs):
    """Split type pairs into blocks, each one flag-selected force: S × {j} (every
    pair of type j with the types S, j not in S) or {i} × {i}. Greedy: the
    remaining pairs of the type with most partners first."""
    todo = {(min(i, j), max(i, j)) for i, j in pairs}
    out = []
    while todo:
        deg = {}
        for i, j in todo:
            if i != j:
                deg[i] = deg.get(i, 0) + 1
                deg[j] = deg.get(j, 0) + 1
        if not deg:
            i, _ = min(todo)
            out.append(({i}, {i}))
            todo.discard((i, i))
            continue
        j = max(sorted(deg), key=lambda t: deg[t])
        S = {a for a in deg if a != j and (min(a, j), max(a, j)) in todo}
        out.append((S, {j}))
        todo -= {(min(a, j), max(a, j)) for a in S}
    return out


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
    CustomNonbondedForce with constants, selected by per-particle membership flags
    (f = s₁t₂ + t₁s₂ for a set S × T of type pairs) on the force's neighbour list.
    No interaction groups: OpenMM's CPU platform evaluates them about 5× slower
    than the same pairs through flags (24 against 5.3 ms for the Au–CH_x forces of
    a 1 643-particle filling slit).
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
            e = np.sqrt(eps[i, i] * eps[j, j])
            s_ = 0.5 * (sig[i, i] + sig[j, j])
            return (
                np.isclose(eps[i, j], e, rtol=1e-12, atol=0)
                and np.isclose(sig[i, j], s_, rtol=1e-12)
                and np.isclose(rc[i, j], kc * s_, rtol=1e-12)
            )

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
                f = new_force(f"-step({rc0!r} - r)*4*se1*se2*{(kc**-12 - kc**-6)!r}", rc0)
                f.addPerParticleParameter("se")
                for i, t in enumerate(types):  # √ε = 0 outside the mixed types: no pair
                    t = int(t)
                    ok = t in mixed and bool(in_term[i])
                    f.addParticle([float(np.sqrt(eps[t, t])) if ok else 0.0])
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
            shift = f"{(kc**-12 - kc**-6)!r}" if do_shift else "0"
            f = new_force(
                "step(rc - r)*4*eps*((sg/r)^12 - (sg/r)^6 - " + shift + ");"
                f"rc = {kc!r}*sg; eps = se1*se2; sg = 0.5*(s1 + s2)",
                max(rc[i, j] for i in mixed for j in mixed),
            )
            f.addPerParticleParameter("se")
            f.addPerParticleParameter("s")
            for i, t in enumerate(types):  # √ε = 0 outside the mixed types: no pair
                t = int(t)
                ok = t in mixed and bool(in_term[i])
                f.addParticle([float(np.sqrt(eps[t, t])) if ok else 0.0, float(sig[t, t]) if ok else 1.0])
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
            c12, c6 = 4 * e * s_**12, 4 * e * s_**6
            sh = (c12 / r_c**12 - c6 / r_c**6) if do_shift else 0.0
            for S, T in _product_sets(pairs):
                sel = "fs1*fs2" if S == T else "(fs1*ft2 + ft1*fs2)"
                f = new_force(f"{sel}*step({r_c!r} - r)*({c12!r}/r^12 - {c6!r}/r^6 - {sh!r})", r_c)
                f.addPerParticleParameter("fs")
                f.addPerParticleParameter("ft")
                for i, t in enumerate(types):
                    on = bool(in_term[i])
                    f.addParticle([1.0 if on and int(t) in S else 0.0, 1.0 if on and int(t) in T else 0.0])
                finish(f)


# ------------------------------------------------------------------ EAM
class OpenMMEAM:
    """The ``eam`` term as one ``CustomGBForce`` (see module docstring)."""

    def __init__(self, rt, b):
        import openmm as mm

        p = rt.params
        mode = p["mode"]
        if mode == "auto":
            mode = "analytic" if p["potential"] == "zjw" else "table"
        self.mode = mode
        self.label = rt.label
        au = rt.mask.astype(float)
        gb = mm.CustomGBForce()
        gb.addPerParticleParameter("au")
        if mode == "analytic":
            dens, phi, embed = _zjw_openmm_expressions()
            self.cutoff = ZJW_AU.cutoff / 10.0
            gb.addComputedValue("rho", f"au1*au2*{dens}", mm.CustomGBForce.ParticlePairNoExclusions)
            gb.addEnergyTerm(f"au*{embed}", mm.CustomGBForce.SingleParticle)
            gb.addEnergyTerm(f"au1*au2*{phi}", mm.CustomGBForce.ParticlePairNoExclusions)
            self.tables = None
        else:
            t = _tables_for(rt)
            self.tables = t
            self.cutoff = t.cutoff / 10.0
            F, f, phi = t.splines()
            k = p["refine"]
            r_end = t.r[-1]
            rg = np.linspace(0.0, r_end, k * (len(t.density) - 1) + 1)
            rg_phi = np.linspace(t.r[1], r_end, k * (len(t.density) - 2) + 1)
            rho_g = np.linspace(0.0, t.rho_max, k * (len(t.embedding) - 1) + 1)
            dF = float(F.derivative()(t.rho_max)) * EV_TO_KJMOL
            gb.addTabulatedFunction("fden", mm.Continuous1DFunction(f(rg).tolist(), 0.0, r_end / 10.0))
            gb.addTabulatedFunction(
                "phit", mm.Continuous1DFunction((phi(rg_phi) * EV_TO_KJMOL).tolist(), t.r[1] / 10.0, r_end / 10.0)
            )
            gb.addTabulatedFunction("femb", mm.Continuous1DFunction((F(rho_g) * EV_TO_KJMOL).tolist(), 0.0, t.rho_max))
            gb.addComputedValue("rho", "au1*au2*fden(r)", mm.CustomGBForce.ParticlePairNoExclusions)
            gb.addEnergyTerm(
                f"au*(femb(rc) + {dF!r}*max(0, rho - {t.rho_max!r})); rc = min(rho, {t.rho_max!r})",
                mm.CustomGBForce.SingleParticle,
            )
            gb.addEnergyTerm("au1*au2*phit(r)", mm.CustomGBForce.ParticlePairNoExclusions)
            self._check_range(rt, b, t)
        for a in au:
            gb.addParticle([float(a)])
        gb.setNonbondedMethod(b.periodic_method(mm.CustomGBForce))
        gb.setCutoffDistance(self.cutoff)
        self.groups = [b.add_force(gb)]

    @staticmethod
    def _check_range(rt, b, t: EAMTables) -> None:
        s = b.system
        idx = np.flatnonzero(rt.mask)
        x = s.unwrapped_positions()[idx] * 10.0
        per = bool(s.box.periodic.all())
        rho, rmin = t.densities(x, s.box.lengths * 10.0 if per else None, [per] * 3)
        if rt.params["out_of_range"] == "error":
            if rho.max() > t.rho_max:
                i = int(idx[np.argmax(rho)])
                raise ValidationError(
                    f"term {rt.label!r}: EAM density {rho.max():.4g} at particle {i} exceeds the embedding table "
                    f"of {t.source} (rho_max = {t.rho_max:.4g}): atoms overlap or the structure is compressed "
                    "far beyond the potential's range; relax the start, or pass out_of_range='extrapolate'"
                )
            if rmin < t.r_min:
                raise ValidationError(
                    f"term {rt.label!r}: EAM pair distance {rmin:.4g} Å is below the first table point "
                    f"{t.r_min:.4g} Å of {t.source}: overlapping atoms"
                )


# ---------------------------------------------------------- integrators
class OpenMMCosineShear:
    """The CustomIntegrator of :class:`CosineShear`: the drive is a CustomExternalForce
    E = −m A cos(k z) x in its own force group g, of which the integrator uses only the
    x component (f − (1 − e_x) f_g); the reported potential energy includes E (not physical)."""

    def __init__(self, integrator, engine):
        import openmm as mm

        dt = float(integrator.dt)
        Lz = float(engine.system.box.lengths[2])
        k = 2 * np.pi / Lz
        grp = engine.system.group(integrator.group)
        drive = mm.CustomExternalForce(f"-fa*cos({k!r}*z)*x")
        drive.addPerParticleParameter("fa")
        for i in grp:
            drive.addParticle(int(i), [float(engine.system.masses[i] * integrator.amplitude)])
        g = engine.builder.add_force(drive)
        self.drive_group = g
        ci = mm.CustomIntegrator(dt)
        c1 = float(np.exp(-integrator.gamma * dt))
        ci.addGlobalVariable("c1", c1)
        ci.addGlobalVariable("c2", float(np.sqrt(max(0.0, 1 - c1 * c1))))
        ci.addGlobalVariable("kT", float(integrator.kT))
        ci.addPerDofVariable("thermo", 0.0)
        ci.addPerDofVariable("movable", 1.0)
        ci.addPerDofVariable("ex", 0.0)
        ci.addPerDofVariable("fd", 0.0)
        ci.addUpdateContextState()
        # OpenMM forbids mixing f and f_g in one step: the drive force f_g is stored in fd
        # after each position update (one extra evaluation of the cheap drive group only)
        fexpr = "(f - (1-ex)*fd)"
        ci.addComputePerDof("v", f"v + movable*0.5*dt*{fexpr}/m")
        ci.addComputePerDof("x", "x + movable*dt*v*(1 - 0.5*thermo)")
        ci.addComputePerDof("v", "thermo*movable*(c1*v + c2*sqrt(kT/m)*gaussian) + (1 - thermo*movable)*v")
        ci.addComputePerDof("x", "x + movable*thermo*0.5*dt*v")
        ci.addComputePerDof("fd", f"f{g}")
        ci.addComputePerDof("v", f"v + movable*0.5*dt*{fexpr}/m")
        if integrator.seed:
            ci.setRandomNumberSeed(int(integrator.seed) % 2**31)
        self.omm_integrator = ci
        n = engine.n
        self.thermo = np.zeros((n, 3))
        self.thermo[grp, 1:] = 1.0
        self.ex = np.zeros((n, 3))
        self.ex[:, 0] = 1.0
        self.movable = engine.movable.astype(float)
        self.k = k

    def bind(self, engine):
        import openmm as mm

        ci = self.omm_integrator
        ci.setPerDofVariableByName("thermo", [mm.Vec3(*t) for t in self.thermo])
        ci.setPerDofVariableByName("ex", [mm.Vec3(*t) for t in self.ex])
        ci.setPerDofVariableByName("movable", [mm.Vec3(t, t, t) for t in self.movable])
