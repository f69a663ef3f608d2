"""ASE calculator over any frame backend.

``FrameCalculator`` implements ASE's calculator protocol for a frame
ForceField: ``energy`` (and ``free_energy``, the same number), per-atom
``energies``, ``forces`` and, where the cell is periodic along all three
axes, ``stress``. It converts at the boundary: positions from Å to the
system's length unit, energies to eV, forces to eV/Å, stress to eV/Å^3
(ASE's sign: stress = −virial/V).

Conversion factors: for ``units="openmm"`` 1 nm = 10 Å and
1 kJ/mol = 0.0103643 eV; for reduced units (``lj``, ``dpd``, ``dem``) give
``length_scale`` [Å per reduced length] and ``energy_scale`` [eV per
reduced energy] (e.g. argon: sigma = 3.405 Å, epsilon = 0.0103 eV).

Atoms map to frame types by chemical symbol through ``type_map``
({symbol: type name}); by default every symbol is its own type, in order of
first appearance.

Two evaluation paths
--------------------
*Engine path.* When each periodic cell vector lies along its own Cartesian
axis (an orthorhombic cell, the only box the frame backends know) and the
cut-off is at most half of every periodic edge, the force field runs on the
chosen backend (``numba``, ``reference``, ``openmm`` or a plugin's).

*Pair-list path.* Otherwise (a triclinic cell, as made by ASE's cell
filters and by its numerical stress, or a periodic edge shorter than twice
the cut-off), terms whose kind has a calculator-side pair kernel (see
``PAIR_KERNELS``; in the core: ``lj_cut_shift``) are evaluated in NumPy on
an explicit list of neighbour images (:func:`image_pairs`), which works for
any cell: every pair (i, j, shift) within the cut-off enters once from
each side, with its displacement D = r_j − r_i + shift·cell, so no minimum
image is needed. A term kind without a pair kernel (many-body EAM, bonded
terms, DEM contacts, ...) cannot be evaluated in such a cell; the
calculator then raises :class:`TermNotSupportedError` (an ASE
``PropertyNotImplementedError``) naming the term, its kind and the reason,
before any backend is compiled.

Per-atom energies
-----------------
``energies`` [eV] are per-atom energies. On the pair-list path, and for
any term split by its kind's pair kernel, each atom gets half of every pair
energy it takes part in. On the engine path a term's split comes from the
backend where the backend's term provides ``per_particle_energy`` (the
numba LJ term: half of each pair too), else from the pair kernel of the
term's kind; a term with neither is refused with
:class:`TermNotSupportedError` (energy, forces and stress still work). The
energies sum to ``energy`` to round-off; on the pair-list path ``energy`` is
their sum.

Example
-------
>>> from ase.build import bulk
>>> import frame
>>> from frame.ase import FrameCalculator
>>> ff = frame.ForceField([frame.lj_term(types=("Ar",))])      # cut-off 2.5 sigma = 8.5 Å
>>> calc = FrameCalculator(ff, length_scale=3.405, energy_scale=0.0103)
>>> atoms = bulk("Ar", "fcc", a=5.26, cubic=True).repeat(4)    # 21.0 Å edges > 2 x 8.5 Å
>>> atoms.calc = calc
>>> e = atoms.get_potential_energy()                             # [eV]
>>> round(e / len(atoms), 5)
-0.07684
>>> bool(abs(atoms.get_potential_energies().sum() - e) < 1e-12 * abs(e))
True

The same crystal in its one-atom primitive (rhombohedral) cell goes through
the pair-list path and gives the same energy per atom:

>>> prim = bulk("Ar", "fcc", a=5.26)
>>> prim.calc = calc
>>> round(prim.get_potential_energy(), 5)
-0.07684
>>> prim.get_stress().shape                                      # [eV/Å^3], Voigt order
(6,)
"""

from __future__ import annotations

import numpy as np
from ase.calculators.calculator import Calculator, PropertyNotImplementedError, all_changes

from .errors import UnsupportedError, ValidationError
from .integrators import VelocityVerlet
from .registry import get_registry
from .system import Box, System
from .units import EV_PER_KJ_PER_MOL


class TermNotSupportedError(PropertyNotImplementedError, UnsupportedError):
    """A term of the force field cannot give what ASE asked for in this cell
    (or cannot split its energy per atom). The message names the term, its
    kind and the reason. It is both ASE's ``PropertyNotImplementedError`` and
    frame's ``UnsupportedError``."""


# ------------------------------------------------------------ pair kernels
def lj_pair_kernel(rt, ti: np.ndarray, tj: np.ndarray, r2: np.ndarray):
    """Cut-and-shift LJ (``lj_cut_shift``) on a list of pairs.

    ``ti``, ``tj``: type codes of the two particles of each pair; ``r2``: squared
    distances [length^2]. Returns ``(u, fr)``: the pair energy U(r) [energy] and
    fr = −U'(r)/r [energy/length^2] (the force on i from j is fr·(r_i − r_j)),
    both zero at and beyond the pair's cut-off.
    """
    eps = rt.pair_tables["epsilon"][ti, tj]
    sig = rt.pair_tables["sigma"][ti, tj]
    rc = rt.pair_tables["r_cut"][ti, tj]
    inside = r2 < rc**2
    r2s = np.where(inside, r2, 1.0)
    sr6 = (sig**2 / r2s) ** 3
    u = 4.0 * eps * (sr6**2 - sr6)
    if rt.params["shift"]:
        src6 = (sig / rc) ** 6
        u = u - 4.0 * eps * (src6**2 - src6)
    u = np.where(inside, u, 0.0)
    fr = np.where(inside, 24.0 * eps * (2.0 * sr6**2 - sr6) / r2s, 0.0)
    return u, fr


#: term kind -> pair kernel ``(resolved term, ti, tj, r2) -> (u, fr)`` used on the
#: pair-list path (any cell) and for per-atom energies a backend does not provide
PAIR_KERNELS = {"lj_cut_shift": lj_pair_kernel}


def image_pairs(positions, cell, pbc, r_max: float):
    """Every pair of particles within ``r_max`` [length] in any cell, with explicit images.

    Positions are wrapped into the cell along periodic axes; the images r_j + S·cell
    with integer shifts |S_a| <= ceil(r_max / h_a) along each periodic axis (h_a: the
    distance between the cell faces normal to that axis) contain every partner of
    every particle, for any cell shape and any cell size (a particle's own images
    included). Returns ``(i, j, D)``: each pair once from each side, with
    D = r_j + S·cell − r_i [length].
    """
    from ase.geometry import complete_cell
    from scipy.spatial import cKDTree

    n = len(positions)
    cellc = complete_cell(np.asarray(cell, dtype=np.float64))
    if not abs(np.linalg.det(cellc)) > 0:
        raise ValidationError(f"FrameCalculator: the cell {np.asarray(cell).tolist()} is degenerate (zero volume)")
    frac = np.linalg.solve(cellc.T, np.asarray(positions, dtype=np.float64).T).T
    for a in range(3):
        if pbc[a]:
            frac[:, a] -= np.floor(frac[:, a])
    x = frac @ cellc
    recip = np.linalg.inv(cellc).T  # rows: reciprocal vectors b_a, face distance h_a = 1/|b_a|
    n_img = [int(np.ceil(r_max * np.linalg.norm(recip[a]))) if pbc[a] else 0 for a in range(3)]
    grid = np.stack(np.meshgrid(*[np.arange(-k, k + 1) for k in n_img], indexing="ij"), -1).reshape(-1, 3)
    images = (x[None, :, :] + (grid @ cellc)[:, None, :]).reshape(-1, 3)
    found = cKDTree(x).sparse_distance_matrix(cKDTree(images), r_max, output_type="ndarray")
    i = found["i"].astype(np.int64)
    k = found["j"].astype(np.int64)
    j = k % n
    zero = int(np.flatnonzero((grid == 0).all(axis=1))[0])
    keep = ~((i == j) & (k // n == zero))
    i, j, k = i[keep], j[keep], k[keep]
    return i, j, images[k] - x[i]


def pair_list_evaluate(resolved, types, positions, cell, pbc) -> dict:
    """Energy, per-atom energies, forces and virial of pair terms in any cell.

    Parameters
    ----------
    resolved : resolved terms, each of a kind in ``PAIR_KERNELS``
    types : (N,) type codes
    positions : (N, 3) [length]
    cell : (3, 3) cell vectors as rows [length] (any shape, triclinic included)
    pbc : (3,) periodic flag per cell vector

    Returns a dict with ``energy`` [energy] (the sum of ``energies``),
    ``energies`` (N,) [energy] (half of each pair to each particle), ``forces``
    (N, 3) [energy/length] and ``virial`` (3, 3) [energy] = sum over pairs of
    r_ij ⊗ F_ij.
    """
    n = len(positions)
    energies = np.zeros(n)
    forces = np.zeros((n, 3))
    virial = np.zeros((3, 3))
    r_max = max([rt.cutoff() for rt in resolved] + [0.0])
    if r_max > 0 and n > 0:
        i, j, D = image_pairs(positions, cell, pbc, r_max)
        r2 = np.einsum("pa,pa->p", D, D)
        ti, tj = types[i], types[j]
        for rt in resolved:
            u, fr = PAIR_KERNELS[rt.kind](rt, ti, tj, r2)
            both = rt.mask[i] & rt.mask[j]
            u = np.where(both, u, 0.0)
            fr = np.where(both, fr, 0.0)
            energies += 0.5 * np.bincount(i, weights=u, minlength=n)
            for a in range(3):
                forces[:, a] -= np.bincount(i, weights=fr * D[:, a], minlength=n)
            virial += 0.5 * np.einsum("p,pa,pb->ab", fr, D, D)
    return {"energy": float(np.sum(energies)), "energies": energies, "forces": forces, "virial": virial}


def _orthorhombic(cell: np.ndarray, pbc: np.ndarray) -> bool:
    """True when every periodic cell vector lies along its own axis with positive length
    (the vectors of free axes do not matter: nothing is periodic along them)."""
    for a in range(3):
        if pbc[a]:
            if not cell[a, a] > 0:
                return False
            for b in range(3):
                if b != a and cell[a, b] != 0.0:
                    return False
    return True


class FrameCalculator(Calculator):
    """ASE calculator for a frame :class:`~frame.ForceField`.

    Parameters
    ----------
    forcefield : the frame ForceField
    backend : backend name, class or instance for the engine path (default ``numba``)
    units : frame unit system of the force-field parameters (``lj``, ``dpd``, ``dem``, ``openmm``)
    length_scale : [Å per system length] (default 1 for reduced units, 10 for ``openmm``)
    energy_scale : [eV per system energy] (default 1 for reduced units, 0.0103643 for ``openmm``)
    type_map : {chemical symbol: frame type name}; default: each symbol is its own type
    masses : [system mass] scalar or (N,), for the backend (not used by static properties)

    Properties: ``energy``, ``free_energy`` [eV], ``energies`` (N,) [eV],
    ``forces`` (N, 3) [eV/Å], ``stress`` (6,) [eV/Å^3] (fully periodic cells only).
    See the module docstring for the engine and pair-list paths and
    :class:`TermNotSupportedError`.
    """

    implemented_properties = ["energy", "free_energy", "energies", "forces", "stress"]

    def __init__(
        self,
        forcefield,
        backend="numba",
        units: str = "lj",
        length_scale: float | None = None,
        energy_scale: float | None = None,
        type_map: dict | None = None,
        masses=None,
        **kwargs,
    ):
        super().__init__(**kwargs)
        if units == "openmm":
            length_scale = 10.0 if length_scale is None else length_scale
            energy_scale = EV_PER_KJ_PER_MOL if energy_scale is None else energy_scale
        if length_scale is None or energy_scale is None:
            if units in ("lj", "dpd", "dem"):
                length_scale = 1.0 if length_scale is None else length_scale
                energy_scale = 1.0 if energy_scale is None else energy_scale
        if not (length_scale > 0 and energy_scale > 0):
            raise ValidationError("FrameCalculator: length_scale and energy_scale must be > 0")
        self.forcefield = forcefield
        self.backend_spec = backend
        self.units = units
        self.length_scale = float(length_scale)  # Å per system length
        self.energy_scale = float(energy_scale)  # eV per system energy
        self.type_map = type_map
        self.masses = masses
        self._engine = None
        self._key = None
        self._resolved = None
        #: which path the last calculation took: "engine" or "pair_list"
        self.path = None

    # ------------------------------------------------------------- helpers
    def _types(self, atoms) -> tuple[np.ndarray, list]:
        syms = atoms.get_chemical_symbols()
        if self.type_map is None:
            names = list(dict.fromkeys(syms))
            tmap = {s: s for s in names}
        else:
            tmap = self.type_map
            missing = sorted(set(syms) - set(tmap))
            if missing:
                raise ValidationError(f"FrameCalculator: no frame type for symbols {missing} in type_map")
            names = list(dict.fromkeys(list(tmap.values())))
        types = np.array([names.index(tmap[s]) for s in syms], dtype=np.int64)
        return types, names

    def _make_system(self, pos, lengths, pbc, types, names) -> System:
        masses = self.masses if self.masses is not None else 1.0
        return System(pos, Box(lengths, pbc), masses=masses, types=types, type_names=names, units=self.units)

    def _refuse_unless_pair_kernels(self, reason: str) -> None:
        """Raise TermNotSupportedError for the first term whose kind has no pair kernel."""
        reg = get_registry()
        for t in self.forcefield.terms:
            if t.kind not in PAIR_KERNELS:
                what = "a pair term" if reg.term_spec(t.kind).pairwise else "not a pair term"
                raise TermNotSupportedError(
                    f"FrameCalculator: term {t.label!r} (kind {t.kind!r}) cannot be evaluated here: {reason}. "
                    f"The frame backends only know orthorhombic boxes with periodic edges of at least twice "
                    f"the cut-off, and only the pair kinds {sorted(PAIR_KERNELS)} have the calculator's "
                    f"pair-list evaluation that works in any cell ({t.kind!r} is {what} and has no such kernel). "
                    f"Use an orthorhombic cell large enough for the cut-off (e.g. ase.build.bulk(..., cubic=True) "
                    f"or orthorhombic=True, repeated); ASE's cell filters and numerical stress shear the cell "
                    f"and so cannot be used with this term."
                )

    def _resolve(self, system) -> list:
        """The force field resolved against ``system`` (cached while particles, types and box stay)."""
        key = (
            system.n,
            tuple(system.types),
            tuple(system.type_names),
            tuple(system.box.lengths),
            tuple(system.box.periodic),
        )
        if self._resolved is None or self._resolved[0] != key:
            self._resolved = (key, self.forcefield.resolve(system))
        return self._resolved[1]

    # ------------------------------------------------------------- calculate
    def calculate(self, atoms=None, properties=("energy",), system_changes=all_changes):
        super().calculate(atoms, properties, system_changes)
        atoms = self.atoms
        ls, es = self.length_scale, self.energy_scale
        types, names = self._types(atoms)
        pbc = np.asarray(atoms.pbc, dtype=bool).copy()
        cell = atoms.cell.array / ls
        pos = atoms.positions / ls
        n = len(pos)
        if n == 0:
            raise ValidationError("FrameCalculator: the Atoms object has no atoms")

        if _orthorhombic(cell, pbc):
            L = np.diag(cell).copy()
            for a in range(3):
                if not pbc[a] and (L[a] <= 0):
                    L[a] = max(1.0, float(np.ptp(pos[:, a])) + 1.0)
            system = self._make_system(pos, L, pbc, types, names)
            resolved = self._resolve(system)
            r_cut = max([rt.cutoff() for rt in resolved] + [0.0])
            too_small = any(pbc[a] and r_cut > 0.5 * L[a] for a in range(3))
            if too_small and all(t.kind in PAIR_KERNELS for t in self.forcefield.terms):
                out = self._pair_path(resolved, types, pos, cell, pbc)
            else:
                out = self._engine_path(system, resolved, types, pos, cell, pbc, "energies" in properties)
        else:
            self._refuse_unless_pair_kernels(
                "the cell is not orthorhombic (a periodic cell vector has a component off its own axis)"
            )
            # resolve the terms against a stand-in box: pair kernels do not use it
            lengths = np.linalg.norm(cell, axis=1)
            lengths[~(lengths > 0)] = 1.0
            resolved = self._resolve(self._make_system(pos, lengths, pbc, types, names))
            out = self._pair_path(resolved, types, pos, cell, pbc)

        e = out["energy"] * es
        if out.get("energies") is not None:
            self.results["energies"] = np.array(out["energies"]) * es
            if self.path == "pair_list":
                # the energy is the sum of the per-atom energies in eV, exactly (scaling each
                # term and then summing is not the same float as scaling the sum)
                e = float(np.sum(self.results["energies"]))
        self.results["energy"] = e
        self.results["free_energy"] = e
        self.results["forces"] = np.array(out["forces"]) * es / ls
        w = out.get("virial")
        if pbc.all() and w is not None and np.isfinite(w).all():
            V = abs(float(np.linalg.det(cell))) * ls**3  # [Å^3]
            s = -np.asarray(w) * es / V
            self.results["stress"] = np.array([s[0, 0], s[1, 1], s[2, 2], s[1, 2], s[0, 2], s[0, 1]])

    def _pair_path(self, resolved, types, pos, cell, pbc) -> dict:
        self.path = "pair_list"
        return pair_list_evaluate(resolved, types, pos, cell, pbc)

    def _engine_path(self, system, resolved, types, pos, cell, pbc, want_energies: bool) -> dict:
        self.path = "engine"
        key = (system.n, tuple(system.types), tuple(system.box.lengths), tuple(system.box.periodic))
        if self._engine is None or key != self._key:
            from .simulation import make_backend

            backend = make_backend(self.backend_spec)
            system.validate()
            self._engine = backend.compile(system, self.forcefield, VelocityVerlet(dt=1.0))
            self._key = key
        else:
            self._engine.set_positions(system.positions)
        st = self._engine.evaluate(("energy", "forces", "virial"))
        out = {"energy": st.potential_energy, "forces": st.forces, "virial": st.virial}
        if want_energies:
            out["energies"] = self._engine_energies(resolved, types, pos, cell, pbc)
        return out

    def _engine_energies(self, resolved, types, pos, cell, pbc) -> np.ndarray:
        """Per-particle energies [system energy] of the last engine evaluation: per term from the
        backend (``per_particle_energy``) where it provides them, else from the kind's pair kernel."""
        eng = self._engine
        n = len(pos)
        terms = getattr(eng, "terms", None)
        total = np.zeros(n)
        by_kernel = []
        for k, rt in enumerate(resolved):
            e = None
            if terms is not None and len(terms) == len(resolved) and hasattr(terms[k], "provide"):
                e = terms[k].provide("per_particle_energy", eng)
            if e is not None:
                e = np.asarray(e, dtype=np.float64).reshape(-1)
                if e.shape != (n,):
                    e = None
            if e is not None:
                total += e
            elif rt.kind in PAIR_KERNELS:
                by_kernel.append(rt)
            else:
                raise TermNotSupportedError(
                    f"FrameCalculator: term {rt.label!r} (kind {rt.kind!r}) gives no per-atom energies: "
                    f"backend {getattr(eng, 'backend_name', '?')!r} does not provide 'per_particle_energy' "
                    f"for it and the calculator has no pair kernel for kind {rt.kind!r} to split its energy "
                    f"honestly (pair kernels: {sorted(PAIR_KERNELS)}). Energy, forces and stress still work."
                )
        if by_kernel:
            total += pair_list_evaluate(by_kernel, types, pos, cell, pbc)["energies"]
        return total
