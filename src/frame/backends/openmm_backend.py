"""OpenMM backend machinery: compile a frame ForceField to an OpenMM System
and run it on any platform (Reference, CPU, CUDA, OpenCL).

Units: OpenMM reads plain numbers as nm, ps, amu and kJ/mol. A system in
reduced units (``lj``, ``dpd``) is passed through unchanged: OpenMM's
formulas are unit-agnostic as long as no Boltzmann constant enters, and
frame's integrators pass k_BT directly as an energy.

Integration uses one ``CustomIntegrator`` (velocity Verlet with a BAOAB
Langevin step on a per-particle mask, and a per-particle ``movable`` mask
for fixed groups), the same scheme as the numba backend.

Example
-------
>>> import frame
>>> sim = frame.scene("lj.fluid", n_cells=3).build(backend=frame.OpenMMBackend(platform="Reference"))
"""

from __future__ import annotations

import numpy as np

from ..errors import UnsupportedError, ValidationError
from .base import Backend, Engine, State, advance_time, readonly, resolve_registry


def _mm():
    import openmm

    return openmm


def available_platforms() -> list[str]:
    mm = _mm()
    return [mm.Platform.getPlatform(i).getName() for i in range(mm.Platform.getNumPlatforms())]


class OpenMMBackend(Backend):
    """Parameters
    ----------
    platform : ``Reference``, ``CPU``, ``CUDA``, ``OpenCL`` or None (fastest available)
    precision : ``single``, ``mixed`` or ``double`` (CUDA/OpenCL; the CPU platform is
        mixed precision, Reference is double)
    threads : CPU platform threads
    deterministic : CPU platform DeterministicForces (same forces run to run)
    device_index : CUDA/OpenCL device (``DeviceIndex``), e.g. "0" or "0,1"; None: OpenMM's choice
    """

    name = "openmm"

    def __init__(
        self,
        platform: str | None = None,
        precision: str = "mixed",
        threads: int | None = None,
        deterministic: bool = True,
        device_index: str | int | None = None,
    ):
        plats = available_platforms()
        if platform is not None and platform not in plats:
            from ..errors import suggest

            raise ValidationError(f"OpenMM platform {platform!r} is not available here{suggest(platform, plats)}")
        if precision not in ("single", "mixed", "double"):
            raise ValidationError(f"OpenMM precision must be single, mixed or double, got {precision!r}")
        self.platform = platform
        self.precision = precision
        self.threads = threads
        self.deterministic = deterministic
        self.device_index = None if device_index is None else str(device_index)
        self.options = {
            "platform": platform,
            "precision": precision,
            "threads": threads,
            "device_index": self.device_index,
        }

    def compile(self, system, forcefield, integrator, registry=None):
        return OpenMMEngine(system, forcefield, integrator, resolve_registry(registry), self)


class OpenMMBuilder:
    """What an OpenMM term implementation receives: the frame system, the
    OpenMM System being built, and helpers."""

    def __init__(self, system, omm_system):
        self.system = system
        self.omm_system = omm_system
        self._group = 0
        self.energy_only_groups: set[int] = set()

    def periodic_method(self, force_cls):
        """Nonbonded method for the box: all periodic -> CutoffPeriodic, none -> CutoffNonPeriodic."""
        per = self.system.box.periodic
        if per.all():
            return force_cls.CutoffPeriodic
        if not per.any():
            return force_cls.CutoffNonPeriodic
        raise UnsupportedError(
            "backend 'openmm' cannot run mixed periodic/free boundaries "
            f"(periodic={per.tolist()}); use the numba backend"
        )

    def add_force(self, force, integrate: bool = True) -> int:
        """Add ``force`` in its own force group; returns the group index.
        ``integrate=False`` marks an energy-only correction: the integrator
        never evaluates it (its forces must vanish), energies include it."""
        if self._group > 31:
            raise UnsupportedError("backend 'openmm': more than 32 forces")
        force.setForceGroup(self._group)
        self.omm_system.addForce(force)
        if not integrate:
            self.energy_only_groups.add(self._group)
        self._group += 1
        return self._group - 1


class OpenMMEngine(Engine):
    backend_name = "openmm"

    def __init__(self, system, forcefield, integrator, registry, backend: OpenMMBackend):
        super().__init__()
        mm = _mm()
        self.mm = mm
        self.backend = backend
        self.system = system.copy()
        s = self.system
        self.n = s.n
        self.integrator = integrator
        omm = mm.System()
        for m in s.masses:
            omm.addParticle(float(m))
        L = s.box.lengths
        omm.setDefaultPeriodicBoxVectors(mm.Vec3(L[0], 0, 0), mm.Vec3(0, L[1], 0), mm.Vec3(0, 0, L[2]))
        self.builder = OpenMMBuilder(s, omm)
        resolved = forcefield.resolve(s, registry)
        self.terms = []
        for rt in resolved:
            impl = registry.term_impl("openmm", rt.kind)(rt, self.builder)
            self.terms.append(impl)
        self.r_cut = max([getattr(t, "cutoff", 0.0) for t in self.terms] + [0.0])
        for a in range(3):
            if s.box.periodic[a] and self.r_cut > 0.5 * L[a]:
                raise ValidationError(
                    f"cut-off {self.r_cut:g} is larger than half the periodic box edge {L[a]:g} along axis "
                    f"{'xyz'[a]}: enlarge the box or shorten the cut-off"
                )
        self.omm_system = omm
        self.movable = np.ones(self.n, dtype=bool)
        if integrator.fixed is not None:
            self.movable[s.group(integrator.fixed)] = False
        self.integ_impl = registry.integrator_impl("openmm", integrator.name)(integrator, self)
        self.attach_all()  # phase 2 (frame.api): the compiled set, before the Context exists
        if self.builder.energy_only_groups:
            mask = (2**32 - 1) & ~sum(1 << g for g in self.builder.energy_only_groups)
            self.integ_impl.omm_integrator.setIntegrationForceGroups(mask)
        plat = mm.Platform.getPlatformByName(backend.platform) if backend.platform else None
        props = {}
        if plat is not None and plat.getName() in ("CUDA", "OpenCL"):
            props["Precision"] = backend.precision
            if backend.device_index is not None:
                props["DeviceIndex"] = backend.device_index
        if plat is not None and plat.getName() == "CPU":
            if backend.threads:
                props["Threads"] = str(int(backend.threads))
            if backend.deterministic:
                props["DeterministicForces"] = "true"
        if plat is None:
            self.context = mm.Context(omm, self.integ_impl.omm_integrator)
        else:
            self.context = mm.Context(omm, self.integ_impl.omm_integrator, plat, props)
        self.platform_name = self.context.getPlatform().getName()
        self.integ_impl.bind(self)
        vel = s.velocities.copy()
        vel[~self.movable] = 0.0
        self.context.setPositions(s.unwrapped_positions())
        self.context.setVelocities(vel)
        self.step, self.time = s.step, s.time
        self._cache = None

    # ------------------------------------------------------------------ run
    def _advance(self, n, need):
        try:
            self.integ_impl.omm_integrator.step(int(n))
        except Exception as exc:  # OpenMM raises OpenMMException on NaN coordinates
            if "nan" not in str(exc).lower():
                raise
            from ..errors import SimulationError

            good = self._last_good["step"] if self._last_good else None
            raise SimulationError(
                f"simulation blew up between steps {self.step} and {self.step + int(n)}: OpenMM reports NaN "
                f"particle coordinates; last good frame is step {good}. Likely cause: time step too large "
                f"for the forces, or overlapping particles. Reduce dt or relax the start.",
                step=self.step + int(n),
                quantity="positions",
            ) from exc
        self.step += int(n)
        self.time = advance_time(self.time, self.integrator.dt, n)
        self._cache = None

    def _get(self, positions=True, velocities=True, forces=False, energy=False):
        st = self.context.getState(getPositions=positions, getVelocities=velocities, getForces=forces, getEnergy=energy)
        out = {}
        if positions:
            out["positions"] = np.asarray(st.getPositions(asNumpy=True)._value, dtype=np.float64)
        if velocities:
            out["velocities"] = np.asarray(st.getVelocities(asNumpy=True)._value, dtype=np.float64)
        if forces:
            out["forces"] = np.asarray(st.getForces(asNumpy=True)._value, dtype=np.float64)
        if energy:
            out["energy"] = float(st.getPotentialEnergy()._value)
        return out

    def _raw(self):
        d = self._get()
        return d["positions"], d["velocities"]

    def term_energies(self) -> dict:
        out = {}
        for t in self.terms:
            e = 0.0
            for g in t.groups:
                e += float(self.context.getState(getEnergy=True, groups={g}).getPotentialEnergy()._value)
            out[t.label] = e
        return out

    def virial_fd(self, h: float | None = None) -> np.ndarray:
        """Virial W_ab = -dU/d(eps_ab) by central differences of affine strains:
        scaling along each axis (diagonal) and simple shears x+=eps*y, x+=eps*z,
        y+=eps*z through triclinic box vectors (off-diagonals; W is symmetric for
        central forces). Free boundaries: no box, positions strained about the origin."""
        mm = self.mm
        if h is None:  # double precision on Reference; mixed/single elsewhere need a larger strain
            h = 1e-6 if self.platform_name == "Reference" else 1e-3
        st = self.context.getState(getPositions=True)
        x0 = np.asarray(st.getPositions(asNumpy=True)._value)
        L = self.system.box.lengths
        periodic = bool(self.system.box.periodic.all())
        w = np.zeros((3, 3))

        def energy(F):
            if periodic:
                A = np.diag(L) @ F.T  # rows are box vectors (strained)
                self.context.setPeriodicBoxVectors(*[mm.Vec3(*A[k]) for k in range(3)])
            self.context.setPositions(x0 @ F.T)
            return float(self.context.getState(getEnergy=True).getPotentialEnergy()._value)

        for a, b in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)):
            e = []
            for sgn in (1, -1):
                F = np.eye(3)
                F[a, b] += sgn * h
                e.append(energy(F))
            w[a, b] = w[b, a] = -(e[0] - e[1]) / (2 * h)
        if periodic:
            self.context.setPeriodicBoxVectors(mm.Vec3(L[0], 0, 0), mm.Vec3(0, L[1], 0), mm.Vec3(0, 0, L[2]))
        self.context.setPositions(x0)
        return w

    def set_timestep(self, dt: float) -> None:
        """Change the time step between steps."""
        if not (np.isfinite(dt) and dt > 0):
            raise ValidationError(f"time step must be finite and > 0, got {dt!r}")
        self.integ_impl.omm_integrator.setStepSize(float(dt))
        self.integrator.dt = float(dt)

    @property
    def dt(self) -> float:
        return float(self.integrator.dt)

    def minimize(self, tolerance: float = 10.0, max_iterations: int = 0) -> dict:
        """Minimise the potential energy in place (``openmm.LocalEnergyMinimizer``),
        fixed particles held (mass 0 while minimising). ``tolerance`` [energy/length]
        RMS force. Returns {'energy_before', 'energy_after'} [energy]."""
        mm = self.mm
        ctx, omm = self.context, self.omm_system
        e0 = float(ctx.getState(getEnergy=True).getPotentialEnergy()._value)
        held = np.flatnonzero(~self.movable)
        masses = [omm.getParticleMass(int(i)) for i in held]
        for i in held:
            omm.setParticleMass(int(i), 0.0)
        if len(held):
            ctx.reinitialize(preserveState=True)
        try:
            mm.LocalEnergyMinimizer.minimize(ctx, float(tolerance), int(max_iterations))
        finally:
            for i, m in zip(held, masses):
                omm.setParticleMass(int(i), m)
            if len(held):
                ctx.reinitialize(preserveState=True)
                self.integ_impl.bind(self)
        self._last_good = None
        self._cache = None
        e1 = float(ctx.getState(getEnergy=True).getPotentialEnergy()._value)
        if not np.isfinite(e1):
            from ..errors import SimulationError

            raise SimulationError(
                f"energy minimisation ended at a non-finite energy ({e1})", step=self.step, quantity="potential energy"
            )
        return {"energy_before": e0, "energy_after": e1}

    def energy_at(self, positions, lengths=None) -> float:
        """Potential energy [energy] of ``positions`` (N, 3) in a box of edges
        ``lengths`` (default: the run's), every force group included, evaluated in a
        second context on the same platform (the run's state is untouched)."""
        mm = self.mm
        if getattr(self, "_spare", None) is None:
            import copy

            plat = self.context.getPlatform()
            keys = {
                "CPU": ("Threads", "DeterministicForces"),
                "CUDA": ("Precision", "DeviceIndex"),
                "OpenCL": ("Precision", "DeviceIndex"),
            }.get(plat.getName(), ())
            props = {}
            for k in keys:
                try:
                    props[k] = plat.getPropertyValue(self.context, k)
                except Exception:  # noqa: BLE001 - a property this OpenMM version lacks: its default
                    pass
            self._spare = mm.Context(copy.deepcopy(self.omm_system), mm.VerletIntegrator(0.001), plat, props)
        L = self.system.box.lengths if lengths is None else lengths
        self._spare.setPeriodicBoxVectors(mm.Vec3(L[0], 0, 0), mm.Vec3(0, L[1], 0), mm.Vec3(0, 0, L[2]))
        self._spare.setPositions(np.asarray(positions, dtype=np.float64))
        return float(self._spare.getState(getEnergy=True, groups=set(range(32))).getPotentialEnergy()._value)

    def fetch(self, requires) -> State:
        requires = set(requires)
        d = self._get(
            positions=True,
            velocities="velocities" in requires,
            forces="forces" in requires,
            energy="energy" in requires,
        )
        pos, images = self.system.box.wrap(d["positions"])
        return State(
            step=self.step,
            time=self.time,
            box=self.system.box,
            masses=self.system.masses,
            types=self.system.types,
            positions=readonly(pos) if "positions" in requires else None,
            velocities=readonly(d.get("velocities")),
            forces=readonly(d.get("forces")),
            images=readonly(images) if "images" in requires else None,
            potential_energy=d.get("energy"),
            term_energies=self.term_energies() if "energy" in requires else None,
            virial=self.virial_fd() if "virial" in requires else None,
        )

    def evaluate(self, requires=("energy", "forces", "virial")) -> State:
        return self.fetch(set(requires) | {"positions", "velocities"})

    def set_positions(self, positions) -> None:
        self.context.setPositions(np.asarray(positions, dtype=np.float64))

    def get_checkpoint(self) -> dict:
        d = self._get()
        return {
            "step": self.step,
            "time": self.time,
            "positions": d["positions"],
            "velocities": d["velocities"],
            "openmm_checkpoint": np.frombuffer(self.context.createCheckpoint(), dtype=np.uint8).copy(),
            "openmm_platform": self.platform_name,
        }

    def set_checkpoint(self, d: dict) -> None:
        self.step, self.time = int(d["step"]), float(d["time"])
        plat = d.get("openmm_platform")
        if isinstance(plat, bytes):
            plat = plat.decode()
        if d.get("openmm_checkpoint") is not None and plat == self.platform_name:
            self.context.loadCheckpoint(np.asarray(d["openmm_checkpoint"], dtype=np.uint8).tobytes())
        else:
            self.context.setPositions(np.asarray(d["positions"]))
            self.context.setVelocities(np.asarray(d["velocities"]))
        self._last_good = None

    def to_system(self):
        d = self._get()
        s = self.system.copy()
        s.positions, s.images = s.box.wrap(d["positions"])
        s.velocities = d["velocities"]
        s.step, s.time = self.step, self.time
        return s


# ---------------------------------------------------------------- terms
def _lorentz_berthelot(eps, sig):
    """Per-type (eps, sigma) if the pair tables follow Lorentz–Berthelot, else None."""
    e, sg = np.diag(eps).copy(), np.diag(sig).copy()
    if np.allclose(np.sqrt(np.outer(e, e)), eps, rtol=1e-12, atol=0) and np.allclose(
        0.5 * (sg[:, None] + sg[None, :]), sig, rtol=1e-12, atol=0
    ):
        return e, sg
    return None


class OpenMMLJ:
    """``lj_cut_shift`` on OpenMM, exact cut and shift per pair.

    Fast path (one cut-off, Lorentz–Berthelot-consistent tables, all
    particles): a ``NonbondedForce`` with zero charges and no switching or
    dispersion correction gives the truncated LJ forces; the shift, which
    only changes energies, is an energy-only ``CustomNonbondedForce`` in a
    force group the integrator never evaluates. Otherwise a
    ``CustomNonbondedForce`` with per-type-pair tables (each pair its own
    cut-off)."""

    def __init__(self, rt, b: OpenMMBuilder):
        mm = _mm()
        eps, sig, rc = rt.pair_tables["epsilon"], rt.pair_tables["sigma"], rt.pair_tables["r_cut"]
        nt = eps.shape[0]
        c12 = 4 * eps * sig**12
        c6 = 4 * eps * sig**6
        shift = (c12 / rc**12 - c6 / rc**6) if rt.params["shift"] else np.zeros_like(rc)
        self.label = rt.label
        self.cutoff = float(np.max(rc))
        types = b.system.types
        topo = b.system.topology
        excl = (
            [(int(i), int(j)) for i, j in topo.bonds]
            if (topo is not None and len(topo.bonds) and rt.params.get("exclude_bonded", True))
            else []
        )
        lb = _lorentz_berthelot(eps, sig)
        self.groups = []
        if lb is not None and np.allclose(rc, self.cutoff, rtol=1e-14, atol=0) and rt.mask.all():
            self.path = "NonbondedForce"
            e_t, s_t = lb
            nb = mm.NonbondedForce()
            for t in types:
                nb.addParticle(0.0, float(s_t[t]), float(e_t[t]))
            nb.setNonbondedMethod(b.periodic_method(mm.NonbondedForce))
            nb.setCutoffDistance(self.cutoff)
            nb.setUseDispersionCorrection(False)
            nb.setUseSwitchingFunction(False)
            for i, j in excl:
                nb.addException(i, j, 0.0, 1.0, 0.0)
            self.groups.append(b.add_force(nb))
            if np.any(shift != 0):
                corr = mm.CustomNonbondedForce("-step(rc2 - r^2) * shiftt(type1, type2)")
                corr.addGlobalParameter("rc2", self.cutoff**2)
                corr.addTabulatedFunction("shiftt", mm.Discrete2DFunction(nt, nt, shift.T.ravel().tolist()))
                corr.addPerParticleParameter("type")
                for t in types:
                    corr.addParticle([float(t)])
                corr.setNonbondedMethod(b.periodic_method(mm.CustomNonbondedForce))
                corr.setCutoffDistance(self.cutoff)
                for i, j in excl:
                    corr.addExclusion(i, j)
                self.groups.append(b.add_force(corr, integrate=False))
            return
        self.path = "CustomNonbondedForce"
        # select(a, ...): pairs with epsilon = 0 contribute exactly 0 (such pairs may overlap, and in
        # single/mixed precision 0/r^12 would be 0/0 = NaN)
        f = mm.CustomNonbondedForce(
            "step(rc2 - r^2) * select(a, a/r^12 - c/r^6 - s, 0);"
            "a = c12t(type1, type2); c = c6t(type1, type2); s = shiftt(type1, type2); rc2 = rc2t(type1, type2)"
        )
        for name, tab in (("c12t", c12), ("c6t", c6), ("shiftt", shift), ("rc2t", rc**2)):
            f.addTabulatedFunction(name, mm.Discrete2DFunction(nt, nt, np.asarray(tab, dtype=float).T.ravel().tolist()))
        f.addPerParticleParameter("type")
        for t in types:
            f.addParticle([float(t)])
        f.setNonbondedMethod(b.periodic_method(mm.CustomNonbondedForce))
        f.setCutoffDistance(self.cutoff)
        f.setUseLongRangeCorrection(False)
        f.setUseSwitchingFunction(False)
        if not rt.mask.all():
            idx = [int(i) for i in np.flatnonzero(rt.mask)]
            f.addInteractionGroup(idx, idx)
        for i, j in excl:
            f.addExclusion(i, j)
        self.groups.append(b.add_force(f))


# ----------------------------------------------------------- integrators
class OpenMMVerletLangevin:
    """Velocity Verlet / BAOAB Langevin on a mask, as a CustomIntegrator. Its
    Langevin noise is OpenMM's own (``random_stream``), not frame's keyed one:
    statistically the same process, not the same trajectory as numba's."""

    random_stream = "platform"

    def __init__(self, integrator, engine):
        mm = _mm()
        dt = float(integrator.dt)
        ci = mm.CustomIntegrator(dt)
        thermo_on = integrator.name == "langevin"
        c1 = float(np.exp(-integrator.gamma * dt)) if thermo_on else 1.0
        ci.addGlobalVariable("c1", c1)
        ci.addGlobalVariable("c2", float(np.sqrt(max(0.0, 1 - c1 * c1))))
        ci.addGlobalVariable("kT", float(integrator.kT) if thermo_on else 0.0)
        ci.addPerDofVariable("thermo", 0.0)
        ci.addPerDofVariable("movable", 1.0)
        ci.addUpdateContextState()
        ci.addComputePerDof("v", "v + movable*0.5*dt*f/m")
        ci.addComputePerDof("x", "x + movable*dt*v*(1 - 0.5*thermo)")
        ci.addComputePerDof("v", "thermo*movable*(c1*v + c2*sqrt(kT/m)*gaussian) + (1 - thermo*movable)*v")
        ci.addComputePerDof("x", "x + movable*thermo*0.5*dt*v")
        ci.addComputePerDof("v", "v + movable*0.5*dt*f/m")
        if thermo_on and integrator.seed:
            ci.setRandomNumberSeed(int(integrator.seed) % 2**31)
        self.omm_integrator = ci
        self.thermo = np.zeros(engine.n)
        if thermo_on:
            self.thermo[engine.system.group(integrator.group)] = 1.0
        self.movable = engine.movable.astype(float)

    def bind(self, engine):
        mm = _mm()
        ci = self.omm_integrator
        ci.setPerDofVariableByName("thermo", [mm.Vec3(t, t, t) for t in self.thermo])
        ci.setPerDofVariableByName("movable", [mm.Vec3(t, t, t) for t in self.movable])


class OpenMMBodyForce:
    """``body_force`` as a CustomExternalForce U = −g m x_a on the term's particles
    (frame.terms.BODY_FORCE_DOC; m each particle's frame mass, x_a unwrapped)."""

    def __init__(self, rt, b: OpenMMBuilder):
        mm = _mm()
        q = rt.params["axis"]
        f = mm.CustomExternalForce(f"-bf_g*bf_m*{q}")
        f.addGlobalParameter("bf_g", float(rt.params["g"]))
        f.addPerParticleParameter("bf_m")
        masses = np.asarray(b.system.masses, float)
        for i in np.flatnonzero(rt.mask):
            f.addParticle(int(i), [float(masses[i])])
        self.label, self.cutoff = rt.label, 0.0
        self.groups = [b.add_force(f)]


class OpenMMPlaneWall:
    """``plane_wall`` as a CustomExternalForce on the term's particles
    (frame.terms.PLANE_WALL_DOC; OpenMM's x, y, z are the unwrapped coordinates)."""

    def __init__(self, rt, b: OpenMMBuilder):
        mm = _mm()
        p = rt.params
        q = p["axis"]
        parts = []
        if p["hi"] is not None:
            parts.append(f"step({q} - w_hi)*({q} - w_hi)^2")
        if p["lo"] is not None:
            parts.append(f"step(w_lo - {q})*(w_lo - {q})^2")
        f = mm.CustomExternalForce(f"0.5*w_k*({' + '.join(parts)})")
        f.addGlobalParameter("w_k", float(p["k"]))
        for side in ("lo", "hi"):
            if p[side] is not None:
                f.addGlobalParameter(f"w_{side}", float(p[side]))
        for i in np.flatnonzero(rt.mask):
            f.addParticle(int(i), [])
        self.label, self.cutoff = rt.label, 0.0
        self.groups = [b.add_force(f)]
