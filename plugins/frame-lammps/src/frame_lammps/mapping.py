"""How frame terms and integrators become LAMMPS commands (the ``lammps``
implementations, registered per kind in ``frame_lammps.plugin``).

A term implementation ``Impl(rt, ctx)`` (ctx: the :class:`LammpsEngine` being
built) offers ``pair_styles(ctx, seed_step)`` → [PairStyle] and/or
``fix_commands(ctx, k)`` → [str]; ``energy(ctx)`` where its energy is not a
LAMMPS ``compute pair``; ``mask`` (the particles it acts on: part of the
LAMMPS type key). An integrator implementation offers ``fix_commands(ctx,
group)`` (the integrating fixes on the movable group) and, if it draws random
numbers, ``reseed_commands(ctx, step, group)``. Only exact counterparts are
mapped; anything else is refused with :class:`frame.UnsupportedError` naming
the parameter that has no LAMMPS counterpart.
"""

from __future__ import annotations

import math

import numpy as np

from frame import UnsupportedError, ValidationError
from frame.api import SYM6, lammps_type_pairs
from frame.api import LammpsPairStyle as PairStyle
from frame.api import lammps_num as num
from frame.api import lammps_seed as seed_at

_pairs_in = lammps_type_pairs


# ----------------------------------------------------------------------- LJ
class LammpsLJ:
    """``lj_cut_shift`` → ``pair_style lj/cut`` with per-pair cut-offs and
    ``pair_modify shift yes`` (2.7): the same U, F and W."""

    atom_style = "atomic"

    def __init__(self, rt, eng):
        self.label = rt.label
        self.mask = rt.mask
        self.eps, self.sig, self.rc = (rt.pair_tables[k] for k in ("epsilon", "sigma", "r_cut"))
        self.shift = bool(rt.params["shift"])
        self.cutoff = float(np.max(self.rc))

    def pair_styles(self, eng, seed_step=None):
        u = eng.units
        coeffs = {
            (I, J): f"{num(self.eps[a, b] * u.energy)} {num(self.sig[a, b] * u.length)} {num(self.rc[a, b] * u.length)}"
            for I, J, a, b in _pairs_in(eng, self.mask)
        }
        return [
            PairStyle(
                "lj/cut",
                f"{num(self.cutoff * u.length)}",
                coeffs,
                modify=("shift yes",) if self.shift else (),
                zero="0.0 1.0",
            )
        ]

    def provide(self, name, eng):
        if name not in ("per_particle_energy", "per_particle_virial"):
            return None
        if len([t for t in eng.terms if hasattr(t, "pair_styles") or hasattr(t, "fix_commands")]) > 1:
            raise UnsupportedError(
                f"lammps backend: {name} of term {self.label!r} alone is not available when "
                "other terms contribute (LAMMPS' per-atom computes sum every style)"
            )
        return eng.per_atom_energy() if name == "per_particle_energy" else eng.per_atom_virial()


# --------------------------------------------------------------------- MDPD
class LammpsMDPD:
    """``mdpd`` with ``kernel="lucy"`` and ``force_weight="lammps"`` →
    ``pair_style hybrid/overlay mdpd/rhosum mdpd`` (DPD-MESO): density
    ρ_i = Σ_{j≠i} w_Lucy(r_ij), force A ω_C + B(ρ_i+ρ_j)(1 − r/r_d), with the
    DPD thermostat of ``dpd_vv`` in the same pair loop (σ = sqrt(2 γ k_BT)).
    LAMMPS tallies a pairwise energy that is not frame's many-body U
    (Σ_i π r_d⁴ B ρ_i²/30 + Σ_pairs A r_c ω_C²/2); U is computed here from
    LAMMPS' densities and the pair distances."""

    atom_style = "mdpd"
    capabilities = ("pair_thermostat",)
    stochastic = True

    def __init__(self, rt, eng):
        p = rt.params
        if p["kernel"] != "lucy":
            raise UnsupportedError(
                f"term {rt.label!r}: mdpd kernel={p['kernel']!r} has no LAMMPS counterpart (pair mdpd/rhosum is "
                "the Lucy kernel): use kernel='lucy' with force_weight='lammps' on the lammps backend"
            )
        if p["force_weight"] != "lammps":
            raise UnsupportedError(
                f"term {rt.label!r}: mdpd force_weight={p['force_weight']!r} has no LAMMPS counterpart (pair mdpd "
                "weights the repulsion 1 - r/r_d): use force_weight='lammps' on the lammps backend"
            )
        self.label = rt.label
        self.mask = rt.mask
        self.A = rt.pair_tables["A"]
        self.B, self.rc, self.rd = float(p["B"]), float(p["r_c"]), float(p["r_d"])
        self.cutoff = max(self.rc, self.rd)
        self.thermostat = None  # the dpd_vv integrator spec (gamma, kT, seed), set in its attach

    def pair_styles(self, eng, seed_step=None):
        th = self.thermostat
        gamma, kT, seed = (float(th.gamma), float(th.kT), int(th.seed)) if th is not None else (0.0, 1.0, 0)
        lseed = seed_at(seed, eng.step if seed_step is None else seed_step)
        rho, frc = {}, {}
        for I, J, a, b in _pairs_in(eng, self.mask):
            rho[(I, J)] = f"{num(self.rd)}"
            frc[(I, J)] = f"{num(self.A[a, b])} {num(self.B)} {num(gamma)} {num(self.rc)} {num(self.rd)}"
        return [
            PairStyle("mdpd/rhosum", "", rho, energy=False),
            PairStyle("mdpd", f"{num(kT)} {num(self.rc)} {lseed}", frc, energy=False),
        ]

    def density(self, eng) -> np.ndarray:
        return eng.gather("rho", 1)

    def setup_commands(self, eng):
        # this style's own virial (LAMMPS tallies F_C + F_D + F_R together)
        return ["compute fmdpdpv all pressure NULL pair/hybrid mdpd"]

    def _pairs(self, eng):
        """Pair geometry and the conservative pair force of the last evaluation
        (cached): i, j (original indices), r, e (unit vectors r_i - r_j), f_C."""
        key = eng.evaluation_key()
        if getattr(self, "_pcache", (None,))[0] == key:
            return self._pcache[1]
        idx = np.flatnonzero(self.mask)
        x = eng.gather("x")[idx]
        rho = self.density(eng)[idx]
        t = eng.types[idx]
        i, j, r, d = pairs_within(x, eng.lengths, eng.periodic, self.rc, vectors=True)
        e = d / r[:, None]
        wc = 1.0 - r / self.rc
        wd = np.clip(1.0 - r / self.rd, 0.0, None)
        fc = self.A[t[i], t[j]] * wc + self.B * (rho[i] + rho[j]) * wd
        out = {"i": idx[i], "j": idx[j], "r": r, "e": e, "wc": wc, "fc": fc, "rho": rho, "t": t}
        self._pcache = (key, out)
        return out

    @staticmethod
    def _per_particle(n, p, f):
        """(N, 6) per-particle virial, half of every pair's r f e⊗e to each side."""
        w = np.zeros((n, 6))
        rf = 0.5 * p["r"] * f
        for k, (a, b) in enumerate(SYM6):
            c = rf * p["e"][:, a] * p["e"][:, b]
            np.add.at(w[:, k], p["i"], c)
            np.add.at(w[:, k], p["j"], c)
        return w

    def conservative_virial(self, eng) -> np.ndarray:
        p = self._pairs(eng)
        return np.einsum("p,pa,pb->ab", p["fc"] * p["r"], p["e"], p["e"])

    def virial_correction(self, eng) -> np.ndarray:
        """frame's virial of this term is the conservative one (F_D, F_R are
        declared apart): W_C here minus what LAMMPS' pair mdpd tallied (F_C+F_D+F_R)."""
        return self.conservative_virial(eng) - eng.pressure_to_virial(eng.global_vector("fmdpdpv", 6))

    def energy(self, eng) -> float:
        p = self._pairs(eng)
        e_a = 0.5 * float(np.sum(self.A[eng.types[p["i"]], eng.types[p["j"]]] * self.rc * p["wc"] ** 2))
        return float(math.pi * self.rd**4 * self.B / 30.0 * np.sum(p["rho"] ** 2)) + e_a

    def provide(self, name, eng):
        if name == "mdpd_density":
            out = np.zeros(eng.n)
            out[self.mask] = self.density(eng)[self.mask]
            return out
        if name not in ("per_particle_virial", "mdpd_dissipative_virial", "mdpd_random_virial", "per_particle_energy"):
            return None
        p = self._pairs(eng)
        if name == "per_particle_virial":
            return self._per_particle(eng.n, p, p["fc"])
        if name == "per_particle_energy":
            e = np.zeros(eng.n)
            ua = 0.25 * self.A[eng.types[p["i"]], eng.types[p["j"]]] * self.rc * p["wc"] ** 2
            np.add.at(e, p["i"], ua)
            np.add.at(e, p["j"], ua)
            rho = np.zeros(eng.n)
            rho[self.mask] = p["rho"]
            return e + math.pi * self.rd**4 * self.B / 30.0 * rho**2
        th = self.thermostat
        gamma = float(th.gamma) if th is not None else 0.0
        ve = eng.gather("vest") / eng.units.velocity
        vij = ve[p["i"]] - ve[p["j"]]
        fd = -gamma * p["wc"] ** 2 * np.einsum("pa,pa->p", vij, p["e"])
        wd = self._per_particle(eng.n, p, fd)
        if name == "mdpd_dissipative_virial":
            return wd
        # F_R: what LAMMPS' pair forces hold beyond F_C + F_D (per particle, its stress/atom of the pair styles)
        if len([t for t in eng.terms if hasattr(t, "pair_styles")]) > 1:
            raise UnsupportedError("mdpd_random_virial on the lammps backend needs mdpd as the only pair term")
        return eng.per_atom_virial(pair_only=True) - self._per_particle(eng.n, p, p["fc"]) - wd


def pairs_within(x, lengths, periodic, r, vectors=False):
    """(i, j, r_ij[, r_i - r_j]) of every pair i < j closer than ``r`` (minimum image
    on the periodic axes)."""
    from scipy.spatial import cKDTree

    x = np.array(x, float)
    box = np.empty(3)
    for a in range(3):
        if periodic[a]:
            box[a] = lengths[a]
            x[:, a] %= lengths[a]
        else:
            x[:, a] -= x[:, a].min()
            box[a] = x[:, a].max() + 2 * r + 1.0
    tree = cKDTree(x, boxsize=box)
    pairs = tree.query_pairs(r, output_type="ndarray")
    d = x[pairs[:, 0]] - x[pairs[:, 1]]
    for a in range(3):
        if periodic[a]:
            d[:, a] -= lengths[a] * np.rint(d[:, a] / lengths[a])
    dist = np.sqrt((d**2).sum(axis=1))
    return (pairs[:, 0], pairs[:, 1], dist, d) if vectors else (pairs[:, 0], pairs[:, 1], dist)


class LammpsBodyForce:
    """``mdpd_body_force`` → ``fix addforce`` (+g below half the box along the
    gradient axis, −g above; regions ``block``; ``cosine``: the atom-style variable
    g cos(2π x_grad / L_grad)); no energy, no virial (as frame)."""

    def __init__(self, rt, eng):
        p = rt.params
        self.label = rt.label
        self.mask = rt.mask
        self.cutoff = 0.0
        self.g = float(p["g"])
        self.flow, self.grad = "xyz".index(p["flow_axis"]), "xyz".index(p["gradient_axis"])
        self.double = p["profile"] == "double"
        self.cosine = p["profile"] == "cosine"

    def fix_commands(self, eng, k):
        u = eng.units
        vec = [0.0, 0.0, 0.0]
        vec[self.flow] = self.g * u.force
        grp = f"fbf{k}"
        cmds = [eng.group_command(grp, self.mask)]
        if self.cosine:
            # cos is periodic: a coordinate a little outside [0, L) between list builds reads the same
            Lg = num(eng.lengths[self.grad] * u.length)
            comp = ["0.0", "0.0", "0.0"]
            comp[self.flow] = f"v_fbfc{k}"
            axis = "xyz"[self.grad]
            cmds.append(f"variable fbfc{k} atom {num(self.g * u.force)}*cos(2.0*PI*{axis}/{Lg})")
            return cmds + [f"fix fbf{k} {grp} addforce {' '.join(comp)}"]
        if not self.double:
            return cmds + [f"fix fbf{k} {grp} addforce {num(vec[0])} {num(vec[1])} {num(vec[2])}"]
        # the wrapped coordinate decides, as in frame: between neighbour-list builds
        # LAMMPS' coordinates may stand a little outside [0, L)
        Lg = eng.lengths[self.grad] * u.length
        spans = {"lo": ((0.0, 0.5 * Lg), (Lg, None)), "hi": ((None, 0.0), (0.5 * Lg, Lg))}
        for side, sign in (("lo", 1.0), ("hi", -1.0)):
            parts = []
            for m, (a, b) in enumerate(spans[side]):
                lim = ["INF"] * 6
                lim[2 * self.grad] = "INF" if a is None else num(a)
                lim[2 * self.grad + 1] = "INF" if b is None else num(b)
                parts.append(f"fbf{k}{side}{m}")
                cmds.append(f"region {parts[-1]} block {' '.join(lim)}")
            cmds.append(f"region fbf{k}{side} union 2 {' '.join(parts)}")
            f = [sign * c for c in vec]
            cmds.append(f"fix fbf{k}{side} {grp} addforce {num(f[0])} {num(f[1])} {num(f[2])} region fbf{k}{side}")
        return cmds

    def energy(self, eng) -> float:
        return 0.0


class _AxisTally:
    """Energy and W_aa of a native force along one axis from ``_field(eng)`` =
    (F_a, U, W_aa) on the gathered positions (``fix addforce`` tallies neither)."""

    def energy(self, eng) -> float:
        return self._field(eng)[1]

    def virial_correction(self, eng):
        w = np.zeros((3, 3))
        w[self.a, self.a] = self._field(eng)[2]
        return w


class LammpsPlaneWall(_AxisTally):
    """``plane_wall`` natively: ``fix addforce`` with the atom-style variable
    F_a = −k (x_a − hi) beyond hi, −k (x_a − lo) below lo, on the wrapped
    coordinate (``fix wall/harmonic`` has no wall inside a periodic dimension).
    It acts on a dynamic group, the particles beyond the planes, so the variable is
    evaluated only where it can act. Energy and W_aa = Σ x_a F_a are frame's
    formula (frame.terms.plane_wall_field) on the gathered positions."""

    def __init__(self, rt, eng):
        p = rt.params
        self.label, self.cutoff, self.mask = rt.label, 0.0, rt.mask
        self.a = "xyz".index(p["axis"])
        self.lo, self.hi, self.k = p["lo"], p["hi"], float(p["k"])
        self._cache = (None, 0.0, 0.0)

    def fix_commands(self, eng, k):
        from frame.api import lammps_addforce, lammps_coordinate

        u = eng.units
        x = lammps_coordinate(eng, self.a)
        kk = num(self.k * u.force / u.length)
        terms, parts, cmds = [], [], [eng.group_command(f"gpw{k}", self.mask)]
        for side, v in (("lo", self.lo), ("hi", self.hi)):
            if v is None:
                continue
            c = num(v * u.length)
            terms.append(f"({x}{'<' if side == 'lo' else '>'}{c})*({x}-{c})")
            lim = ["INF"] * 6
            lim[2 * self.a + (1 if side == "lo" else 0)] = c
            parts.append(f"rpw{k}{side}")
            cmds.append(f"region {parts[-1]} block {' '.join(lim)}")
        if len(parts) > 1:
            cmds.append(f"region rpw{k} union {len(parts)} {' '.join(parts)}")
        region = parts[0] if len(parts) == 1 else f"rpw{k}"
        cmds.append(f"group dpw{k} dynamic gpw{k} region {region} every 1")
        comps = [None, None, None]
        d = f"({'+'.join(terms)})"
        comps[self.a] = f"-{kk}*{d}"
        return cmds + lammps_addforce(eng, k, f"dpw{k}", comps, f"{num(0.5 * self.k * u.energy / u.length**2)}*{d}^2")

    def _field(self, eng):
        from frame.terms import plane_wall_field

        key = eng.evaluation_key()
        if self._cache[0] != key:
            _, e, waa = plane_wall_field(eng.wrapped_positions(), self.mask, self.a, self.lo, self.hi, self.k)
            self._cache = (key, e, waa)
        return self._cache


class LammpsUniformBodyForce(_AxisTally):
    """``body_force`` → ``fix addforce`` with the atom-style variable m_i g (native,
    so it runs on any number of ranks); the energy U = −Σ m_i g x_a and the virial
    W_aa = Σ x_a F_a (frame.terms.body_force_field) from the gathered positions, as
    ``fix addforce`` tallies neither into LAMMPS' pe and pressure by default."""

    def __init__(self, rt, eng):
        self.label, self.cutoff, self.mask = rt.label, 0.0, rt.mask
        self.a = "xyz".index(rt.params["axis"])
        self.g = float(rt.params["g"])
        self.masses = np.asarray(eng.system.masses, float)

    def fix_commands(self, eng, k):
        u = eng.units
        grp = f"gbf{k}"
        comp = ["0.0", "0.0", "0.0"]
        comp[self.a] = f"v_bfa{k}"
        return [
            eng.group_command(grp, self.mask),
            f"variable bfa{k} atom mass*{num(self.g * u.force / u.mass)}",
            f"fix fbfa{k} {grp} addforce {' '.join(comp)}",
        ]

    def _field(self, eng):
        from frame.terms import body_force_field

        x = eng.gather("x") / eng.units.length
        return body_force_field(x, self.masses, self.mask, self.a, self.g)


# -------------------------------------------------------------- integrators
class LammpsVelocityVerlet:
    """``velocity_verlet`` → ``fix nve`` on the movable particles (2.5, 2.6)."""

    def __init__(self, integrator, eng):
        self.integrator = integrator

    def fix_commands(self, eng, group):
        return [f"fix fint {group} nve"]


class LammpsLangevin:
    """``langevin`` → ``fix nve`` + ``fix langevin T T 1/γ seed`` on the group.
    LAMMPS' Langevin force (Schneider–Stoll) with its own random stream: the same
    stationary distribution and friction as frame's BAOAB, another
    discretisation (differences O(δt²) in averages)."""

    random_stream = "platform"
    exact_restart = False

    def __init__(self, integrator, eng):
        self.integrator = integrator
        self.mask = np.zeros(eng.n, bool)
        self.mask[eng.group(integrator.group)] = True

    def _langevin(self, eng, step):
        it, u = self.integrator, eng.units
        if it.gamma <= 0:
            return []
        T = u.temperature(float(it.kT))
        damp = u.time / float(it.gamma)
        return [f"fix flgv flgv langevin {num(T)} {num(T)} {num(damp)} {seed_at(it.seed, step)}"]

    def fix_commands(self, eng, group):
        return [f"fix fint {group} nve", eng.group_command("flgv", self.mask & eng.movable)] + self._langevin(
            eng, eng.step
        )

    def reseed_commands(self, eng, step, group):
        return (["unfix flgv"] + self._langevin(eng, step)) if self.integrator.gamma > 0 else []


class LammpsDPDVV:
    """``dpd_vv`` → ``fix mvv/dpd λ`` (Groot–Warren modified velocity Verlet) with
    the pairwise thermostat in ``pair mdpd`` (γ, k_BT, its own random stream;
    Gaussian noise whatever ``noise`` says: LAMMPS draws Gaussians)."""

    random_stream = "platform"
    exact_restart = False

    def __init__(self, integrator, eng):
        self.integrator = integrator

    def attach(self, eng):
        hosts = eng.providers("pair_thermostat")
        if not hosts:
            raise ValidationError(
                "dpd_vv on the lammps backend needs an mdpd term: LAMMPS' DPD thermostat lives in pair_style mdpd"
            )
        hosts[0].thermostat = self.integrator

    def fix_commands(self, eng, group):
        return [f"fix fint {group} mvv/dpd {num(float(self.integrator.lam))}"]

    def provide(self, name, eng):
        """``dpd_drift_kinetic`` as frame's dpd_vv defines it: m v⊗v + (δt²/4m) F⊗F
        (F = F(t+δt), thermostat included: LAMMPS' f after the step). Not
        ``dpd_step_thermostat``: LAMMPS' noise cannot be recomputed pair by pair."""
        if name == "dpd_step_thermostat":
            it = self.integrator
            return {
                "valid": False,
                "vpred": None,
                "step": eng.step,
                "gamma": float(it.gamma),
                "sigma_dt": float(it.sigma) / np.sqrt(eng.dt),
                "seed": int(it.seed),
                "gaussian": True,
                "unavailable": "LAMMPS draws its own pair noise: F_D and F_R of a step cannot be recomputed",
            }
        if name != "dpd_drift_kinetic":
            return None
        u = eng.units
        v = eng.gather("v") / u.velocity
        f = eng.gather("f") / u.force
        m = eng.masses
        c = 0.25 * eng.dt**2 / m * eng.movable
        out = np.empty((eng.n, 6))
        for k, (a, b) in enumerate(SYM6):
            out[:, k] = m * v[:, a] * v[:, b] + c * f[:, a] * f[:, b]
        return out
