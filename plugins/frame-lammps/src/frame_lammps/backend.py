"""The ``lammps`` backend: a frame System + ForceField + integrator compiled into
a LAMMPS instance through LAMMPS' Python module.

One rank in-process, or N ranks under ``mpiexec -n N python script.py``: every
rank runs the same Python, LAMMPS decomposes the domain, and the engine's
``fetch`` gathers only what the due observables ask for (ordered by atom ID,
on every rank). Energies and the virial come from LAMMPS computes evaluated on
the last step of each ``run`` (``thermo``), not from per-particle arrays.

How a frame model becomes LAMMPS input
--------------------------------------
- **Types.** A LAMMPS type is one combination of (frame type, mass, movable,
  membership of every term's groups, membership of the integrator's group):
  per-particle masses, fixed groups and group-restricted terms become type
  sets, so every group LAMMPS needs is a ``group ... type ...``.
- **Terms** map one by one (``frame_lammps.mapping``): ``lj_cut_shift`` →
  ``lj/cut`` with per-pair cut-offs and ``pair_modify shift``; ``mdpd`` (Lucy
  kernel, LAMMPS force weight) → ``mdpd/rhosum`` + ``mdpd``; ``mdpd_body_force``
  → ``fix addforce`` on regions. Several pair terms → ``hybrid/overlay``. A term
  or integrator with no exact LAMMPS counterpart is refused before any work,
  naming it.
- **Integrators**: ``velocity_verlet`` → ``fix nve``; ``langevin`` → ``fix
  langevin`` on its group + ``fix nve`` (LAMMPS' own discretisation and random
  stream); ``dpd_vv`` → ``fix mvv/dpd`` with the thermostat in ``pair mdpd``.
  A ``fixed`` group is left out of every integrating fix (zero velocity; its
  forces are reported as zero, as frame does).
- **Units**: reduced systems (``lj``, ``dpd``, ``dem``) run in ``units lj``;
  OpenMM-unit systems (nm, ps, kJ/mol) in ``units real`` (Å, fs, kcal/mol),
  converted at this boundary.

Exactness and restarts
----------------------
``exact=True`` (default) rebuilds the neighbour list every step and keeps the
atoms in ID order (``atom_modify sort 0``): a checkpointed run continues to
the bit on one rank, deterministic runs do not depend on how they are split
into ``run`` commands. ``exact=False`` uses LAMMPS' usual heuristics (rebuild
when an atom moved half the skin, spatial sorting): faster, and a restart
continues to round-off. On several ranks atoms migrate between processors and
the summation order changes with the decomposition: results agree with one
rank to round-off. Stochastic integrators use LAMMPS' random generators, which
LAMMPS cannot checkpoint: a restart re-seeds them from (seed, step) and
continues the same statistics, not the same numbers.

Example
-------
>>> import frame
>>> sc = frame.scene("lj.fluid", n_cells=3, n_equil=20, n_steps=40, backend="lammps")  # doctest: +SKIP
"""

from __future__ import annotations

import copy
import math
import os
from contextlib import nullcontext
from dataclasses import dataclass

import numpy as np

from frame import Backend, Engine, SimulationError, State, UnsupportedError, ValidationError
from frame.api import (
    LAMMPS_ADDFORCE_PREFIX,
    SYM6,
    LammpsPairStyle,
    advance_time,
    lammps_input_file,
    lammps_num,
    lammps_seed,
)
from frame.mpi import check_launch, end_failed_rank, start_watchdog, watch, who
from frame.units import BOLTZMANN_KJ_PER_MOL_K

from .runtime import load_lammps, world_comm

#: LAMMPS' order of the six tensor components (xx yy zz xy xz yz) as frame SYM6 indices
LAMMPS_TO_SYM6 = (0, 3, 5, 1, 2, 4)


@dataclass(frozen=True)
class UnitMap:
    """Factors that take a frame quantity into LAMMPS' unit style (multiply)."""

    style: str
    length: float
    time: float
    energy: float
    mass: float
    #: frame energy per kelvin (T_LAMMPS = kT_frame / kB); 1 in reduced units
    kB: float
    #: LAMMPS' pressure conversion (P = nktv2p W / V)
    nktv2p: float

    @property
    def velocity(self) -> float:
        return self.length / self.time

    @property
    def force(self) -> float:
        return self.energy / self.length

    def temperature(self, kT: float) -> float:
        return kT / self.kB


LJ_UNITS = UnitMap("lj", 1.0, 1.0, 1.0, 1.0, kB=1.0, nktv2p=1.0)
#: OpenMM units (nm, ps, kJ/mol, amu) -> LAMMPS real (Å, fs, kcal/mol, g/mol)
REAL_UNITS = UnitMap("real", 10.0, 1000.0, 1.0 / 4.184, 1.0, kB=BOLTZMANN_KJ_PER_MOL_K, nktv2p=68568.415)
UNITS = {"lj": LJ_UNITS, "dpd": LJ_UNITS, "dem": LJ_UNITS, "openmm": REAL_UNITS}


#: the contract's pair-style record (frame.api), under its short name here
PairStyle = LammpsPairStyle


class LammpsBackend(Backend):
    """LAMMPS through its Python module.

    Parameters
    ----------
    skin : neighbour skin [length, the system's units].
    exact : rebuild the neighbour list every step and keep atoms in ID order
        (bit-exact restarts on one rank); False: LAMMPS' heuristics (faster).
    comm : an mpi4py communicator (default: COMM_WORLD under mpiexec, else none).
    """

    name = "lammps"
    distributes = True

    def __init__(self, skin: float = 0.3, exact: bool = False, comm=None):
        if not (isinstance(skin, (int, float)) and skin >= 0 and math.isfinite(skin)):
            raise ValidationError(f"lammps backend: skin must be >= 0, got {skin!r}")
        self.skin = float(skin)
        self.exact = bool(exact)
        self.comm = comm
        self.options = {"skin": self.skin, "exact": self.exact}

    def compile(self, system, forcefield, integrator, registry=None):
        from frame import get_registry

        return LammpsEngine(system, forcefield, integrator, registry or get_registry(), self)


def _lammps_call(eng, fn, what: str, running: bool = False, watched: bool = True):
    """Run ``fn()``; a LAMMPS error becomes a frame error carrying LAMMPS' message. On
    several ranks the call is watched (:func:`frame.mpi.watch`): a rank left waiting in
    it by the others aborts every rank, naming the call (``watched=False``: calls that
    may rightly last long on every rank, such as a minimisation)."""
    try:
        with watch(f"the LAMMPS call {what} at step {eng.step}") if watched else nullcontext():
            return fn()
    except Exception as exc:  # noqa: BLE001 - LAMMPS raises plain Exception
        msg = str(exc).strip() or type(exc).__name__
        if running:
            step = eng._lammps_step()
            raise SimulationError(
                f"LAMMPS stopped at step {step} ({what}): {msg}", step=step, quantity="lammps"
            ) from None
        raise ValidationError(f"LAMMPS refused {what}: {msg}") from None


class LammpsEngine(Engine):
    """A compiled simulation on LAMMPS (frame.Engine). It is also the build
    context its term and integrator implementations see (``n``, ``system``,
    ``units``, ``ltype``, ``ltypes_in``, ``providers``)."""

    backend_name = "lammps"

    def __init__(self, system, forcefield, integrator, registry, backend: LammpsBackend):
        super().__init__()
        self.backend = backend
        self.system = system.copy()
        s = self.system
        self.n = s.n
        if s.units not in UNITS:
            raise UnsupportedError(f"lammps backend: no LAMMPS unit style for frame units {s.units!r}")
        self.units = UNITS[s.units]
        self.integrator = copy.copy(integrator)  # set_timestep changes dt: not the caller's spec
        self.masses, self.types = s.masses, s.types
        self.lengths, self.periodic = s.box.lengths.copy(), s.box.periodic.copy()
        self.movable = np.ones(self.n, dtype=bool)
        if integrator.fixed is not None:
            self.movable[s.group(integrator.fixed)] = False
        self.step, self.time = int(s.step), float(s.time)
        resolved = forcefield.resolve(s, registry)
        self.terms = []
        for rt in resolved:
            self.terms.append(registry.term_impl("lammps", rt.kind)(rt, self))
        self.integ = registry.integrator_impl("lammps", integrator.name)(integrator, self)
        self.attach_all()
        self.r_cut = max([getattr(t, "cutoff", 0.0) for t in self.terms] + [0.0])
        for a in range(3):
            if self.periodic[a] and self.r_cut > 0.5 * self.lengths[a]:
                raise ValidationError(
                    f"cut-off {self.r_cut:g} is larger than half the periodic box edge {self.lengths[a]:g} along "
                    f"axis {'xyz'[a]}: enlarge the box or shorten the cut-off"
                )
        self._type_map()
        self.dirty = True  # the next run must do LAMMPS' setup (state changed from Python)
        self._eval_step = None  # LAMMPS step of the last full evaluation (thermo output)
        self.lmp = None
        self._start()

    # ------------------------------------------------------------ build
    @property
    def integ_impl(self):
        return self.__dict__.get("integ")

    @property
    def dt(self) -> float:
        return float(self.integrator.dt)

    def group(self, name: str) -> np.ndarray:
        return self.system.group(name)

    @property
    def arrays(self) -> dict:
        """The system's per-particle arrays (tether points ...)."""
        return self.system.arrays

    def _type_map(self) -> None:
        cols = [self.types.astype(float), self.masses.astype(float), self.movable.astype(float)]
        for impl in self.implementations():
            m = getattr(impl, "mask", None)
            if m is not None:
                cols.append(np.asarray(m, float))
        key = np.column_stack(cols)
        uniq, inv = np.unique(key, axis=0, return_inverse=True)
        #: LAMMPS type (0-based) of every particle
        self.ltype = inv.reshape(-1).astype(np.int64)
        self.n_ltypes = len(uniq)
        self.ltype_ftype = uniq[:, 0].astype(int)
        self.ltype_mass = uniq[:, 1]

    def ltypes_in(self, mask) -> list:
        """The 1-based LAMMPS types whose particles are all in ``mask`` (N,) bool
        (each LAMMPS type is wholly in or out of every mask the build knows)."""
        mask = np.asarray(mask, bool)
        return sorted({int(t) + 1 for t in np.unique(self.ltype[mask])})

    def group_command(self, name: str, mask) -> str:
        ts = self.ltypes_in(mask)
        return f"group {name} type {' '.join(map(str, ts))}" if ts else f"group {name} empty"

    def _atom_style(self) -> str:
        styles = {getattr(t, "atom_style", "atomic") for t in self.terms} - {"atomic"}
        topo = self.system.topology
        if topo is not None and (len(topo.bonds) or len(topo.angles)) and "mdpd" not in styles:
            styles.add("molecular")
        if len(styles) > 1:
            raise UnsupportedError(f"lammps backend: terms need incompatible atom styles {sorted(styles)}")
        return styles.pop() if styles else "atomic"

    def _wrapped(self, pos):
        """(wrapped positions, images) on the periodic axes."""
        pos = np.array(pos, float)
        img = np.zeros((self.n, 3), np.int64)
        for a in range(3):
            if self.periodic[a]:
                L = self.lengths[a]
                k = np.floor(pos[:, a] / L)
                pos[:, a] -= k * L
                over = pos[:, a] >= L
                pos[over, a] -= L
                k[over] += 1
                img[:, a] = k.astype(np.int64)
        return pos, img

    def _start(self) -> None:
        self._recording = []  # every set-up command, for write_input
        cls = load_lammps()
        check_launch(self.backend)  # several ranks need mpi4py: refused here before LAMMPS starts
        comm = self.backend.comm if self.backend.comm is not None else world_comm()
        if comm is not None and comm.Get_size() > 1:
            start_watchdog(comm)
        args = ["-log", "none", "-screen", "none", "-nocite"]
        self.lmp = _lammps_call(
            self, lambda: cls(cmdargs=args, comm=comm) if comm is not None else cls(cmdargs=args), "starting LAMMPS"
        )
        self.rank = int(self.lmp.extract_setting("world_rank"))
        self.n_ranks = int(self.lmp.extract_setting("world_size"))
        #: the ranks of this engine (mpi4py), which the run loop agrees over; None on one rank
        self.comm = comm if self.n_ranks > 1 else None
        if self.n_ranks > 1:
            _abort_all_ranks_on_error(comm)
        self._imgbits = int(self.lmp.extract_setting("IMGBITS"))
        self._imgmax = int(self.lmp.extract_setting("IMGMAX"))
        self._imgmask = int(self.lmp.extract_setting("IMGMASK"))
        u = self.units
        pos, img = self._wrapped(self.system.positions)
        self.images = self.system.images + img
        lo, hi = np.zeros(3), self.lengths.copy()
        for a in range(3):
            if not self.periodic[a]:
                lo[a] = min(0.0, float(pos[:, a].min()) - 1e-6 * max(1.0, hi[a]))
                hi[a] = max(hi[a], float(pos[:, a].max()) + 1e-6 * max(1.0, hi[a]))
        lo, hi = lo * u.length, hi * u.length
        style = self._atom_style()
        self.atom_style = style
        cmds = [
            f"units {u.style}",
            f"atom_style {style}",
            "atom_modify map array" + (" sort 0 0.0" if self.backend.exact else ""),
            "boundary " + " ".join("p" if p else "m" for p in self.periodic),
        ]
        if style == "mdpd":
            cmds.append("comm_modify vel yes")
        vel = np.where(self.movable[:, None], self.system.velocities, 0.0)
        if style == "molecular":
            self._commands(cmds, "the atom style")
            self._read_molecular(pos, vel, lo, hi)
        else:
            cmds += [
                f"region fbox block {num(lo[0])} {num(hi[0])} {num(lo[1])} {num(hi[1])} {num(lo[2])} {num(hi[2])}",
                f"create_box {self.n_ltypes} fbox",
            ]
            cmds += [f"mass {I + 1} {num(m * u.mass)}" for I, m in enumerate(self.ltype_mass)]
            self._commands(cmds, "the box and types")
            ids = list(range(1, self.n + 1))
            x, v = (pos * u.length).ravel().tolist(), (vel * u.velocity).ravel().tolist()
            packed = self._encode_images(self.images).tolist()
            _lammps_call(
                self,
                lambda: self.lmp.create_atoms(self.n, ids, (self.ltype + 1).tolist(), x, v, packed, shrinkexceed=True),
                "creating the atoms",
            )
        if int(self.lmp.get_natoms()) != self.n:
            raise ValidationError(f"LAMMPS kept {self.lmp.get_natoms()} of {self.n} atoms: positions outside the box")
        self._commands(self._pair_commands(), "the force field")
        for t in self.terms:
            self._commands(list(getattr(t, "setup_commands", lambda eng: [])(self)), f"the set-up of {t.label!r}")
        skin = self.backend.skin * u.length
        cmds = [
            f"neighbor {num(skin)} bin",
            "neigh_modify every 1 delay 0 check " + ("no" if self.backend.exact else "yes"),
            f"timestep {num(self.dt * u.time)}",
            self.group_command("fmovable", self.movable),
        ]
        self._commands(cmds, "neighbour settings and groups")
        fixes = []
        for k, t in enumerate(self.terms):
            fixes += list(getattr(t, "fix_commands", lambda eng, k: [])(self, k))
        self._external = []
        for k, t in enumerate(self.terms):
            if hasattr(t, "external_field"):
                self._external.append(_ExternalField(self, t, k))
                fixes += self._external[-1].commands()
        fixes += list(self.integ.fix_commands(self, "fmovable"))
        self._commands(fixes, f"the fixes of integrator {self.integrator.name!r} and the terms")
        for ext in self._external:
            ext.connect()
        for t in self.terms:
            getattr(t, "connect", lambda eng: None)(self)
        self._commands(self._compute_commands(), "the computes")
        self.setup_commands, self._recording = self._recording, None

    def molecule_ids(self) -> np.ndarray:
        """LAMMPS molecule ID (1-based) of every particle: the topology's molecule
        index + 1, or the bonded clusters; a particle in no molecule gets an ID of
        its own (so ``neigh_modify exclude molecule/intra`` leaves it alone)."""
        topo = self.system.topology
        if topo is not None and topo.molecules is not None:
            mol = np.asarray(topo.molecules, np.int64).copy()
        else:
            from scipy.sparse import coo_matrix
            from scipy.sparse.csgraph import connected_components

            b = topo.bonds if topo is not None else np.zeros((0, 2), np.int64)
            g = coo_matrix((np.ones(len(b)), (b[:, 0], b[:, 1])), shape=(self.n, self.n))
            _, mol = connected_components(g, directed=False)
            sizes = np.bincount(mol)
            mol = np.where(sizes[mol] > 1, mol, -1)
        out = np.empty(self.n, np.int64)
        inside = mol >= 0
        _, out[inside] = np.unique(mol[inside], return_inverse=True)
        out[inside] += 1
        start = int(out[inside].max()) + 1 if inside.any() else 1
        out[~inside] = start + np.arange(int((~inside).sum()))
        return out

    def _read_molecular(self, pos, vel, lo, hi) -> None:
        """atom_style molecular: the atoms, bonds and angles through a data file
        (one bond and one angle type: frame's bond and angle terms act on every
        bond / angle of the topology)."""
        u = self.units
        topo = self.system.topology
        bonds = topo.bonds if topo is not None else np.zeros((0, 2), np.int64)
        angles = topo.angles if topo is not None else np.zeros((0, 3), np.int64)
        styles = {}
        for t in self.terms:
            for what in ("bond", "angle"):
                f = getattr(t, f"{what}_style", None)
                if f is not None:
                    if what in styles:
                        raise UnsupportedError(f"lammps backend: two {what} terms; one {what} style is mapped")
                    styles[what] = f(self)
        mol = self.molecule_ids()
        x = pos * u.length
        v = vel * u.velocity
        lines = [
            "frame data file (frame_lammps)",
            "",
            f"{self.n} atoms",
            f"{len(bonds)} bonds",
            f"{len(angles)} angles",
            f"{self.n_ltypes} atom types",
            f"{1 if len(bonds) else 0} bond types",
            f"{1 if len(angles) else 0} angle types",
            "",
        ]
        for a, ax in enumerate("xyz"):
            lines.append(f"{num(lo[a])} {num(hi[a])} {ax}lo {ax}hi")
        lines += ["", "Masses", ""] + [f"{I + 1} {num(m * u.mass)}" for I, m in enumerate(self.ltype_mass)]
        lines += ["", "Atoms # molecular", ""]
        img = self.images
        lines += [
            f"{i + 1} {mol[i]} {self.ltype[i] + 1} {num(x[i, 0])} {num(x[i, 1])} {num(x[i, 2])} "
            f"{img[i, 0]} {img[i, 1]} {img[i, 2]}"
            for i in range(self.n)
        ]
        lines += ["", "Velocities", ""] + [
            f"{i + 1} {num(v[i, 0])} {num(v[i, 1])} {num(v[i, 2])}" for i in range(self.n)
        ]
        if len(bonds):
            lines += ["", "Bonds", ""] + [f"{k + 1} 1 {b[0] + 1} {b[1] + 1}" for k, b in enumerate(bonds)]
        if len(angles):
            lines += ["", "Angles", ""] + [f"{k + 1} 1 {a[0] + 1} {a[1] + 1} {a[2] + 1}" for k, a in enumerate(angles)]
        path = lammps_input_file("\n".join(lines) + "\n", ".data")
        cmds = [f"read_data {path}"]
        for what, n_items in (("bond", len(bonds)), ("angle", len(angles))):
            if n_items == 0:
                continue
            style, coeff = styles.get(what, ("zero", ""))
            cmds += [f"{what}_style {style}", f"{what}_coeff 1 {coeff}".rstrip()]
        cmds.append("special_bonds lj/coul 1.0 1.0 1.0")  # exclusions are the terms' business
        self._commands(cmds, "the molecular topology")

    def minimize(self, tolerance: float = 10.0, max_iterations: int = 0) -> dict:
        """Minimise the potential energy in place (LAMMPS ``minimize``, conjugate
        gradients; fixed particles held). ``tolerance``: RMS force [energy/length]
        (as OpenMM's), turned into LAMMPS' 2-norm of the force vector."""
        e0 = self.evaluate(("energy",)).potential_energy
        ftol = float(tolerance) * math.sqrt(3 * self.n) * self.units.force
        it = int(max_iterations) if max_iterations else 10000
        cmds = ["min_style cg"]
        # the native per-atom forces' energies count while minimising (consistent line searches)
        native = [c.split()[1] for c in self.setup_commands if c.startswith(f"fix {LAMMPS_ADDFORCE_PREFIX}")]
        cmds += [f"fix_modify {f} energy yes" for f in native]
        if not self.movable.all():
            cmds += [self.group_command("ffixedmin", ~self.movable), "fix ffixmin ffixedmin setforce 0.0 0.0 0.0"]
        self._commands(cmds, "the minimiser")
        _lammps_call(
            self,
            lambda: self.lmp.command(f"minimize 0.0 {num(ftol)} {it} {10 * it}"),
            "minimize",
            running=True,
            watched=False,
        )
        if not self.movable.all():
            self._commands(["unfix ffixmin"], "the minimiser")
        self._commands([f"fix_modify {f} energy no" for f in native], "the minimiser")
        self._commands([f"reset_timestep {self.step}"], "the step after minimising")
        self.dirty = True
        e1 = self.evaluate(("energy",)).potential_energy
        return {"energy_before": e0, "energy_after": e1}

    def energy_at(self, positions, lengths) -> float:
        """Potential energy [energy] of ``positions`` in a box of edges ``lengths``
        (periodic axes), the state left as it was (test-area perturbations)."""
        u = self.units
        lengths = np.asarray(lengths, float)
        if np.any(lengths[~self.periodic] != self.lengths[~self.periodic]):
            raise UnsupportedError("energy_at: only periodic box edges can change on the lammps backend")
        x0, v0, img0 = self.gather("x"), self.gather("v"), self.gather("image", 1, 0)
        L0 = self.lengths.copy()

        def box(L):
            return (
                "change_box all "
                + " ".join(f"{ax} final 0.0 {num(L[a] * u.length)}" for a, ax in enumerate("xyz") if self.periodic[a])
                + " units box"
            )

        try:
            self._commands([box(lengths)], "the perturbed box")
            self.lengths = lengths.copy()
            self.set_positions(positions)
            e = self.evaluate(("energy",)).potential_energy
        finally:
            self.lengths = L0
            self._commands([box(L0)], "the box")
            self._scatter("x", x0)
            self._scatter("v", v0)
            self._scatter("image", img0, dtype=0)
            self.images = self._decode_images(img0)
            self.dirty = True
        return float(e)

    def _pair_commands(self, seed_step: int | None = None) -> list:
        styles = []
        for k, t in enumerate(self.terms):
            for ps in t.pair_styles(self, seed_step) if hasattr(t, "pair_styles") else ():
                styles.append((k, ps))
        self._pair_styles = styles
        if not styles:
            return ["pair_style zero 1.0", "pair_coeff * *"]
        names = [ps.style for _, ps in styles]
        if len(set(names)) != len(names):
            raise UnsupportedError(
                f"lammps backend: two terms map to the same pair style ({names}); merge them into one term"
            )
        nt = self.n_ltypes
        out = []
        if len(styles) == 1:
            ps = styles[0][1]
            out.append(f"pair_style {ps.style} {ps.args}".rstrip())
            if ps.global_coeff is not None:
                return out + [f"pair_coeff * * {ps.global_coeff}"] + [f"pair_modify {m}" for m in ps.modify]
            for I in range(1, nt + 1):
                for J in range(I, nt + 1):
                    c = ps.coeffs.get((I, J))
                    out.append(f"pair_coeff {I} {J} {c if c is not None else ps.zero}")
            out += [f"pair_modify {m}" for m in ps.modify]
        else:
            out.append("pair_style hybrid/overlay " + " ".join(f"{ps.style} {ps.args}".rstrip() for _, ps in styles))
            for I in range(1, nt + 1):
                for J in range(I, nt + 1):
                    parts = [(ps.style, ps.coeffs.get((I, J))) for _, ps in styles if ps.global_coeff is None]
                    live = [(s, c) for s, c in parts if c is not None]
                    if not live:
                        out.append(f"pair_coeff {I} {J} none")
                    for s, c in live:
                        out.append(f"pair_coeff {I} {J} {s} {c}")
            for _, ps in styles:
                if ps.global_coeff is not None:
                    out.append(f"pair_coeff * * {ps.style} {ps.global_coeff}")
                out += [f"pair_modify pair {ps.style} {m}" for m in ps.modify]
        return out

    def _compute_commands(self) -> list:
        cmds = [
            "compute fpv all pressure NULL virial",
            "compute fke all ke",
            "compute fpea all pe/atom",
            "compute fsva all stress/atom NULL virial",
            "compute fsvap all stress/atom NULL pair",
            "compute fpeas all reduce sum c_fpea",
            "compute fsvas all reduce sum c_fsva[1]",
            "compute fsvaps all reduce sum c_fsvap[1]",
        ]
        # per-atom tallies at the end of every run (one step in a run's worth: cheap), so
        # per-particle quantities never need a second force evaluation (which would also
        # draw new random forces for the DPD thermostat)
        keys = ["step", "pe", "c_fke", "c_fpeas", "c_fsvas", "c_fsvaps"] + [f"c_fpv[{i}]" for i in range(1, 7)]
        self._energy_computes = {}
        for k, ps in self._pair_styles:
            if ps.energy:
                cid = f"fe{k}_{len(self._energy_computes)}"
                cmds.append(f"compute {cid} all pair {ps.style}")
                keys.append(f"c_{cid}")
                self._energy_computes.setdefault(k, []).append(cid)
        return cmds + ["thermo_style custom " + " ".join(keys), "thermo_modify norm no lost error flush no", "thermo 0"]

    def _commands(self, cmds, what: str) -> None:
        if getattr(self, "_recording", None) is not None:
            self._recording += list(cmds)
        for c in cmds:
            _lammps_call(self, lambda c=c: self.lmp.command(c), f"{what} ({c!r})")

    # ------------------------------------------------------- gather/scatter
    def _encode_images(self, img) -> np.ndarray:
        img = np.asarray(img, np.int64)
        b, m, mx = self._imgbits, self._imgmask, self._imgmax
        return (((img[:, 2] + mx) & m) << (2 * b)) | (((img[:, 1] + mx) & m) << b) | ((img[:, 0] + mx) & m)

    def _decode_images(self, packed) -> np.ndarray:
        p = np.asarray(packed, np.int64)
        b, m, mx = self._imgbits, self._imgmask, self._imgmax
        return np.column_stack([(p & m) - mx, ((p >> b) & m) - mx, (p >> (2 * b)) - mx])

    def gather(self, name: str, count: int = 3, dtype: int = 1) -> np.ndarray:
        """An atom property or ``c_ID`` per-atom compute, (N, count) ordered by atom ID
        (LAMMPS units), on every rank."""
        fn = self.lmp.gather_atoms if not name.startswith(("c_", "f_", "v_")) else self.lmp.gather
        data = _lammps_call(self, lambda: fn(name, dtype, count), f"gathering {name!r}")
        a = np.ctypeslib.as_array(data).copy()
        return a.reshape(self.n, count) if count > 1 else a

    @staticmethod
    def _buffer(arr, dtype: int = 1):
        """(flat array, ctypes buffer) of ``arr`` as LAMMPS' scatter calls take it."""
        import ctypes

        a = np.ascontiguousarray(arr, np.float64 if dtype == 1 else np.int32).ravel()
        ct = ctypes.c_double if dtype == 1 else ctypes.c_int
        return a, (ct * a.size)(*a.tolist())

    def _scatter(self, name: str, arr, dtype: int = 1) -> None:
        a, buf = self._buffer(arr, dtype)
        count = a.size // self.n
        _lammps_call(self, lambda: self.lmp.scatter_atoms(name, dtype, count, buf), f"setting {name!r}")

    #: set-up commands that make the atoms (replaced by a ``read_data`` of the state in write_input)
    _ATOM_COMMANDS = ("region fbox ", "create_box ", "mass ", "read_data ")

    def write_input(self, path: str, n_steps: int) -> str:
        """Write this engine as a plain LAMMPS input, ``path`` (and its state as
        ``path.data``): the set-up commands frame issued (styles, groups, fixes,
        computes) on a ``read_data`` of the present state, then ``run n_steps``.
        ``lmp -in path`` (under ``mpiexec -n N``) then runs the same model with no
        Python, e.g. to time frame against plain LAMMPS. Refused for terms that set
        per-atom data or evaluate in Python (``connect``, ``fix external``), whose
        state a data file does not hold. Returns ``path``."""
        if self._external or any(hasattr(t, "connect") for t in self.terms):
            raise UnsupportedError("write_input: a term sets per-atom data or runs in Python; no plain input holds it")
        path = os.path.abspath(path)
        data = path + ".data"
        self._commands([f"write_data {data} nocoeff"], "writing the state")
        lines, placed = [], False
        for c in self.setup_commands:
            if c.startswith(self._ATOM_COMMANDS):
                if not placed:
                    lines.append(f"read_data {data}")
                    placed = True
                continue
            lines.append(c)
        lines.append(f"run {int(n_steps)}")
        if self.rank == 0:
            with open(path, "w") as fh:
                fh.write("# frame engine as a plain LAMMPS input (frame_lammps write_input)\n")
                fh.write("\n".join(lines) + "\n")
        return path

    def scatter_property(self, name: str, values) -> None:
        """Set the custom per-atom float ``d_<name>`` (``fix property/atom d_<name>``,
        defined by a term's fix commands) of every atom, ``values`` (N,) in atom-ID
        order (a collective call under MPI)."""
        a, buf = self._buffer(values)
        if a.size != self.n:
            raise ValidationError(f"d_{name}: {a.size} values for {self.n} atoms")
        _lammps_call(self, lambda: self.lmp.scatter(f"d_{name}", 1, 1, buf), f"setting d_{name}")

    def wrapped_positions(self) -> np.ndarray:
        """Positions [length] of every atom in ID order, wrapped into the box on the
        periodic axes as frame keeps them (LAMMPS' own may stand a little outside
        between neighbour-list builds); on every rank."""
        return self._wrapped(self.gather("x") / self.units.length)[0]

    def _lammps_step(self) -> int:
        try:
            return int(self.lmp.extract_global("ntimestep"))
        except Exception:  # noqa: BLE001
            return self.step

    # ----------------------------------------------------------------- run
    #: wall seconds spent inside LAMMPS' run commands (the rest of a run's time is frame's)
    lammps_seconds = 0.0

    def _run(self, n: int) -> None:
        import time

        pre = "" if self.dirty else " pre no post no"
        what = f"run {n}"
        for t in self.terms:
            self._commands(list(getattr(t, "run_commands", lambda eng: [])(self)), f"the run set-up of {t.label!r}")
        t0 = time.perf_counter()
        _lammps_call(self, lambda: self.lmp.command(f"run {int(n)}{pre}"), what, running=True)
        self.lammps_seconds += time.perf_counter() - t0
        self.dirty = False
        self._eval_step = self._lammps_step()
        self._n_runs = getattr(self, "_n_runs", 0) + 1

    def _advance(self, n, need):
        if n <= 0:
            return
        self._run(n)
        self.step += int(n)
        self.time = advance_time(self.time, self.dt, n)

    def _raw(self):
        return self.gather("x"), self.gather("v")

    def check(self) -> None:
        """Blow-up check from LAMMPS' own sums (kinetic and potential energy at the
        end of the last run: a NaN anywhere makes them NaN), without gathering the
        particles; the last good state is kept as the core's check keeps it."""
        ke, pe = self._global("fke"), self._global("thermo_pe")
        if not (np.isfinite(ke) and np.isfinite(pe)):
            pos, vel = self._raw()
            bad = np.flatnonzero(~(np.isfinite(pos).all(axis=1) & np.isfinite(vel).all(axis=1)))
            good = self._last_good["step"] if self._last_good else None
            q = "velocities" if not np.isfinite(ke) else "potential energy"
            raise SimulationError(
                f"simulation blew up by step {self.step}: {q} is NaN/Inf ({len(bad)} particles with non-finite "
                f"positions or velocities); last good frame is step {good}. Likely cause: time step too large "
                f"for the forces, or overlapping particles. Reduce dt or relax the start.",
                step=self.step,
                quantity=q,
            )
        self._remember()

    def _evaluated(self) -> None:
        if self.dirty or self._eval_step != self._lammps_step():
            self._run(0)

    def _global(self, cid: str, size: int = 0):
        """A global compute's scalar (size 0) or vector at the last evaluation. LAMMPS
        evaluates it now if it was not yet at this step (its caches are per step: a
        second ``run 0`` at the same step gets fresh values only this way)."""
        key = (self._n_runs, cid)
        cache = self.__dict__.setdefault("_gcache", {})
        if key not in cache:
            if len(cache) > 64:
                cache.clear()
            if size == 0:
                val = float(_lammps_call(self, lambda: self.lmp.extract_compute(cid, 0, 0), f"reading {cid}"))
            else:
                ptr = _lammps_call(self, lambda: self.lmp.extract_compute(cid, 0, 1), f"reading {cid}")
                val = np.array([ptr[i] for i in range(size)], float)
            cache[key] = val
        return cache[key]

    def _volume(self) -> float:
        lo, hi = self.lmp.extract_box()[:2]
        return float(np.prod(np.array(hi) - np.array(lo)))

    def term_energies(self) -> dict:
        """Energy of every term [the system's energy unit] at the last evaluation."""
        u = self.units
        out = {}
        ext = {x.k: x for x in getattr(self, "_external", [])}
        for k, t in enumerate(self.terms):
            if k in ext:
                out[t.label] = ext[k].energy
            elif hasattr(t, "energy"):
                out[t.label] = float(t.energy(self))
            else:
                cids = self._energy_computes.get(k, [])
                out[t.label] = sum(self._global(c) for c in cids) / u.energy
        return out

    def bonded_energy(self, keyword: str) -> float:
        """A LAMMPS thermo energy (``ebond``, ``eangle``) at the last evaluation [energy]."""
        key = (self._n_runs, keyword)
        cache = self.__dict__.setdefault("_gcache", {})
        if key not in cache:
            cache[key] = float(_lammps_call(self, lambda: self.lmp.get_thermo(keyword), f"reading {keyword}"))
        return cache[key] / self.units.energy

    def pressure_to_virial(self, pv) -> np.ndarray:
        """A LAMMPS virial pressure vector (xx yy zz xy xz yz) as W (3, 3) [energy]."""
        u = self.units
        w6 = np.empty(6)
        w6[list(LAMMPS_TO_SYM6)] = np.asarray(pv) * self._volume() / u.nktv2p / u.energy
        w = np.empty((3, 3))
        for k, (a, b) in enumerate(SYM6):
            w[a, b] = w[b, a] = w6[k]
        return w

    def global_vector(self, cid: str, size: int) -> np.ndarray:
        """A global vector compute at the last evaluation (e.g. a term's own pressure compute)."""
        self._evaluated()
        return self._global(cid, size)

    def evaluation_key(self) -> int:
        """Changes with every LAMMPS evaluation (terms cache their Python-side work on it)."""
        self._evaluated()
        return self._n_runs

    def virial(self) -> np.ndarray:
        """W = Σ r_ij ⊗ F_ij [energy] from LAMMPS' virial pressure (P V / nktv2p), plus
        the corrections of terms whose LAMMPS style tallies more than frame's virial
        (``pair mdpd``: its thermostat forces)."""
        w = self.pressure_to_virial(self._global("fpv", 6))
        for t in self.terms:
            if hasattr(t, "virial_correction"):
                w = w + t.virial_correction(self)
        for ext in getattr(self, "_external", []):
            w = w + ext.virial
        return w

    def time_at(self, lammps_step: int) -> float:
        """frame time [time] at a LAMMPS step of the run in progress."""
        return self.time + (int(lammps_step) - self.step) * self.dt

    def fetch(self, requires) -> State:
        requires = set(requires)
        u = self.units
        extra_names = requires - {"positions", "velocities", "forces", "energy", "virial", "images"}
        if requires & {"energy", "virial"} or extra_names:
            self._evaluated()
        pos = vel = frc = img = None
        if "positions" in requires or "images" in requires:
            x = self.gather("x") / u.length
            img = self._decode_images(self.gather("image", 1, 0))
            pos = x
        if "velocities" in requires:
            vel = self.gather("v") / u.velocity
        if "forces" in requires:
            frc = self.gather("f") / u.force
            frc[~self.movable] = 0.0
        energy = tes = w = None
        if "energy" in requires:
            tes = self.term_energies()
            energy = float(sum(tes.values()))
        if "virial" in requires:
            w = self.virial()
        # sorted: a set's order follows the process' string hashes, which differ between ranks,
        # and every provider gathers (a collective call): every rank must ask in the same order
        extra = {k: self.provide(k) for k in sorted(extra_names)}
        ro = _readonly
        return State(
            step=self.step,
            time=self.time,
            box=self.system.box,
            masses=self.masses,
            types=self.types,
            positions=ro(pos) if "positions" in requires else None,
            velocities=ro(vel),
            forces=ro(frc),
            images=ro(img) if "images" in requires else None,
            potential_energy=energy,
            term_energies=tes,
            virial=w,
            extra=extra,
        )

    def evaluate(self, requires=("energy", "forces", "virial")) -> State:
        self._run(0)
        return self.fetch(set(requires) | {"positions", "velocities"})

    def per_atom_energy(self) -> np.ndarray:
        """Per-particle potential energy (each pair split half and half) [energy]."""
        self._evaluated()
        return self.gather("c_fpea", 1) / self.units.energy

    def per_atom_virial(self, pair_only: bool = False) -> np.ndarray:
        """Per-particle virial (N, 6 in frame's SYM6 order) [energy] (minus LAMMPS' stress/atom;
        ``pair_only``: of the pair styles alone)."""
        self._evaluated()
        s = -self.gather("c_fsvap" if pair_only else "c_fsva", 6) / self.units.nktv2p / self.units.energy
        out = np.empty_like(s)
        out[:, list(LAMMPS_TO_SYM6)] = s
        return out

    def set_positions(self, positions) -> None:
        u = self.units
        pos, img = self._wrapped(positions)
        self.images = img
        self._scatter("x", pos * u.length)
        self._scatter("image", self._encode_images(img), dtype=0)
        self.dirty = True

    def set_timestep(self, dt: float) -> None:
        if not (np.isfinite(dt) and dt > 0):
            raise ValidationError(f"time step must be finite and > 0, got {dt!r}")
        self.integrator.dt = float(dt)
        self._commands([f"timestep {num(dt * self.units.time)}"], "the new time step")
        self.dirty = True

    # ------------------------------------------------------------ checkpoint
    def get_checkpoint(self) -> dict:
        x, v = self.gather("x"), self.gather("v")
        img = self._decode_images(self.gather("image", 1, 0))
        u = self.units
        return {
            "step": self.step,
            "time": self.time,
            "dt": self.dt,
            "positions": x / u.length,
            "velocities": v / u.velocity,
            "images": img,
            "lammps_x": x,
            "lammps_v": v,
        }

    def set_checkpoint(self, d: dict) -> None:
        u = self.units
        self.step, self.time = int(d["step"]), float(d["time"])
        if "dt" in d and float(d["dt"]) != self.dt:
            self.set_timestep(float(d["dt"]))
        x = d["lammps_x"] if "lammps_x" in d else np.asarray(d["positions"]) * u.length
        v = d["lammps_v"] if "lammps_v" in d else np.asarray(d["velocities"]) * u.velocity
        self._scatter("x", x)
        self._scatter("v", v)
        self._scatter("image", self._encode_images(np.asarray(d["images"])), dtype=0)
        self._commands([f"reset_timestep {self.step}"], "the restored step")
        reseed = []
        if any(getattr(t, "stochastic", False) for t in self.terms):
            reseed = self._pair_commands(seed_step=self.step)
        reseed += list(getattr(self.integ, "reseed_commands", lambda e, s, g: [])(self, self.step, "fmovable"))
        self._commands(reseed, "re-seeding the random streams")
        self.dirty = True
        self._last_good = None

    def to_system(self):
        st = self.fetch({"positions", "velocities", "images"})
        s = self.system.copy()
        s.positions, s.velocities, s.images = np.array(st.positions), np.array(st.velocities), np.array(st.images)
        s.step, s.time = self.step, self.time
        return s

    def close(self) -> None:
        if self.lmp is not None:
            try:
                self.lmp.close()
            finally:
                self.lmp = None

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001
            pass


def _abort_all_ranks_on_error(comm) -> None:
    """Under MPI a Python exception on one rank would leave the others waiting in a
    collective call (a hung mpiexec): print it, name the rank, then abort every rank
    (:func:`frame.mpi.end_failed_rank`: rank 0 at once, another rank after a grace
    period in which rank 0 may still write its summary). The exit code is the
    exception's (143 for an interrupt every rank agreed on), else 1."""
    import sys

    if getattr(sys.excepthook, "_frame_mpi_abort", False):
        return
    previous = sys.excepthook

    def hook(kind, value, tb):
        import traceback

        code = getattr(value, "exit_code", 1)
        # one write, flushed, before any abort: the launcher ends every rank at the first
        # MPI_Abort, and a traceback printed line by line could be cut short by it
        text = "".join(traceback.format_exception(kind, value, tb)) if previous is sys.__excepthook__ else None
        if text is None:
            previous(kind, value, tb)
            text = ""
        sys.stderr.write(f"{text}frame: {who()} ended with {kind.__name__}; aborting every rank (exit {code})\n")
        sys.stderr.flush()
        end_failed_rank(code if isinstance(code, int) and code > 0 else 1, comm)

    hook._frame_mpi_abort = True
    sys.excepthook = hook


class _ExternalField:
    """A term LAMMPS has no exact style for, evaluated by the term itself each step
    through ``fix external`` (``pf/callback``): LAMMPS hands over its local atoms,
    the term returns forces, energy and virial in frame units (the contract:
    ``external_field(ctx, idx, positions, time) -> (F (n, 3), U, W (3, 3))``,
    ``idx`` the particles' frame indices). Exact (the term's own float64 formula),
    not native: a Python call per step."""

    def __init__(self, eng, term, k):
        self.eng, self.term, self.k = eng, term, k
        self.fid = f"fext{k}"
        self.energy = 0.0
        self.virial = np.zeros((3, 3))

    def commands(self):
        mask = getattr(self.term, "mask", None)
        grp = f"gext{self.k}"
        mask = np.ones(self.eng.n, bool) if mask is None else mask
        return [self.eng.group_command(grp, mask), f"fix {self.fid} {grp} external pf/callback 1 1"]

    def connect(self):
        if self.eng.n_ranks > 1:
            raise UnsupportedError(f"term {self.term.label!r} runs through fix external, on one rank only for now")
        self.eng.lmp.set_fix_external_callback(self.fid, self._callback, None)

    def _callback(self, caller, ntimestep, nlocal, tag, x, f):
        u = self.eng.units
        idx = np.asarray(tag).reshape(-1)[:nlocal] - 1
        F, e, w = self.term.external_field(
            self.eng, idx, np.asarray(x)[:nlocal] / u.length, self.eng.time_at(ntimestep)
        )
        f[:nlocal] = np.asarray(F) * u.force
        self.energy, self.virial = float(e), np.asarray(w, float)


def _readonly(a):
    if a is None:
        return None
    a.flags.writeable = False
    return a


num = lammps_num
seed_at = lammps_seed
