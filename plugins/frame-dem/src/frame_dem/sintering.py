"""Solid-state sintering pair law (thesis 3.3: 3.13-3.20), bonds, and the
sintering observables. NumPy, backend-neutral; the inertia-free solver is in
:mod:`frame_dem.inertia_free`.

Reduced units (spec section 4): R = gamma_s = 1 and Omega delta D_b / (k_B T) = 1;
time in units of ``k_B T R^4 / (gamma_s Omega delta D_b)``, velocities in R per
that time, forces in ``gamma_s R``, the tangential viscosity eta in units of
``k_B T R^2 / (8 Omega delta D_b)`` and masses in units of
``(k_B T)^2 R^8 / (gamma_s Omega^2 delta^2 D_b^2)``.

Pair force between bonded particles i, j (3.14, 3.20), e_ij = (r_i - r_j)/r,
v_ij = v_i - v_j, force on i:

    F_ij = -f_s e_ij - f_v (e_ij . v_ij) e_ij - f_t (v_ij - (e_ij . v_ij) e_ij)
    f_v  = pi c^4 k_B T / (8 Omega delta D_b)                  (normal viscosity)
    f_t  = eta pi c^2   (eta in the unit above: f_t = eta_red pi c^2 / 8)

Dihedral angle (3.13): cos(phi) = gamma_b / (2 gamma_s).

Driving force f_s:

- ``parhami_mcmeeking`` (default): f_s = pi gamma_s [4 R (1 - cos phi) + c sin phi],
  neck radius from the overlap delta = 2R - r, c^2 = 2 R delta (Bouvard-McMeeking).
  A bond whose overlap is below ``c_min^2 / (2R)`` (a contact of the packing has
  r up to 2.001 R, i.e. delta <= 0) keeps the neck ``c_min``: frame's choice, the
  spec is silent on the initial neck; ``c_min`` is a parameter, stated in every
  summary.
- ``riedel`` (3.17-3.19): f_s = pi^(2/3) R gamma_s Y_s(f, phi) / (3^(1/6) (1 - f)^(2/3)),
  f = 1 - pi sqrt(3) (R/d)^3 the porosity of the bcc cell with centre distance d,
  neck radius from the fit (3.15) c/R = 0.5998 + 0.0533 phi + (-1.271 + 0.4144 phi) f.
  Y_s(f, phi) must be supplied (a callable ``Y_s(f, phi)`` or a table ``(f, Y_s)``
  at the law's phi): frame ships no Svoboda-Riedel-Zipse coefficients.

Bonds: a pair bonds when r < ``r_bond`` (2.001 R, the packing's contact
criterion) and stays bonded while r < 2R + ``break_gap`` (frame's choice; the
spec gives no strength criterion). :class:`Bonds` keeps that history.

Force rule (``break_rule="force"``, frame's choice next to the gap rule, which stays
the default): a bond also breaks when its tensile normal force exceeds a strength
proportional to its neck area,

    T_ij = -F_ij . e_ij = f_s + f_v (e_ij . v_ij)  >  sigma_c pi c^2,

T the tension of the bond (3.14, 3.20: the pull f_s plus the normal dashpot's force when
the pair opens; the tangential part does not load the neck in tension). The inertia-free
solver applies it after each solve (3.21) and solves again without the broken bonds
until none is over its strength (:meth:`frame_dem.inertia_free.InertiaFreeDynamics.velocities`).
Default strength (``sigma_c=None``): the stress f_s/(pi c^2) of the smallest neck, c_min,
at rest (v_ij = 0, T = f_s), sigma_c = gamma_s [4R (1 - cos phi) + c_min sin phi] / c_min^2
(1219 gamma_s/R at phi = 75.5 deg, c_min = 0.05 R). f_s/(pi c^2) falls with c, so no bond
breaks under its own sintering pull alone (T = f_s <= sigma_c pi c^2 for every c >= c_min,
equality at c_min); a bond breaks only when the network pulls it open, the more the larger
its neck: an opening rate (sigma_c pi c^2 - f_s) / f_v.

Example
-------
>>> law = SinteringLaw(phi=dihedral_angle(0.5))
>>> round(float(np.degrees(law.phi)), 2)
75.52
>>> fs, fv, ft, c = law.coefficients(np.array([1.9]))
>>> round(float(c[0]), 4), round(float(fs[0]), 3)      # c^2 = 2 R delta = 0.2
(0.4472, 10.785)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from frame import ValidationError

from .terms import CONTACT

MODELS = ("parhami_mcmeeking", "riedel")
BREAK_RULES = ("gap", "force")
#: Arzt (1982) Z(rho) = Z0 + C ((rho/rho0)^(1/3) - 1): Z0 from the spec, C a parameter
ARZT_Z0 = 7.3
ARZT_C = 15.5


def dihedral_angle(gamma_b: float, gamma_s: float = 1.0) -> float:
    """(3.13) phi [rad] from cos(phi) = gamma_b / (2 gamma_s); gamma_b, gamma_s >= 0 [energy/area]."""
    if not (math.isfinite(gamma_b) and math.isfinite(gamma_s)) or gamma_s <= 0 or gamma_b < 0:
        raise ValidationError(
            f"dihedral angle: need gamma_s > 0 and gamma_b >= 0, got gamma_b={gamma_b}, gamma_s={gamma_s}"
        )
    x = gamma_b / (2.0 * gamma_s)
    if x >= 1.0:
        raise ValidationError(
            f"dihedral angle: gamma_b / (2 gamma_s) = {x:g} >= 1 has no angle (the grain "
            f"boundary costs more than two free surfaces: no neck forms)"
        )
    return float(math.acos(x))


def riedel_neck(f, phi):
    """(3.15) neck radius c/R of the bcc cell at porosity f, dihedral angle phi [rad]."""
    return 0.5998 + 0.0533 * phi + (-1.271 + 0.4144 * phi) * np.asarray(f, float)


def bcc_porosity(d, radius: float = 1.0):
    """Porosity f = 1 - pi sqrt(3) (R/d)^3 of the bcc cell with centre distance d (f = 0.32 at d = 2R)."""
    return 1.0 - math.pi * math.sqrt(3.0) * (radius / np.asarray(d, float)) ** 3


@dataclass
class SinteringLaw:
    """The pair law (3.14, 3.20) in reduced units (module doc).

    phi : dihedral angle [rad], in (0, pi) (see :func:`dihedral_angle`)
    eta : tangential viscosity [k_B T R^2 / (8 Omega delta D_b)], >= 0
    model : ``parhami_mcmeeking`` or ``riedel``
    y_s : Riedel's Y_s(f, phi): callable or table (f values, Y_s values) at ``phi``
    c_min : smallest neck radius of a bond [R] (parhami_mcmeeking; module doc)
    gamma_s : surface energy [gamma_s] (1 in reduced units)
    diffusion : Omega delta D_b / (k_B T) [R^4 gamma_s^-1 per time] (1 in reduced units)
    r_bond : a pair bonds below this centre distance [R]
    break_gap : a bond breaks when r > 2R + break_gap [R]
    break_rule : ``gap`` (the gap rule alone) or ``force`` (also the force rule, module doc)
    sigma_c : tensile strength of the force rule [gamma_s / R], >= 0; None: the stress of
        the smallest neck at rest, f_s(c_min) / (pi c_min^2) (module doc)
    """

    phi: float = field(default_factory=lambda: dihedral_angle(0.5))
    eta: float = 0.0
    model: str = "parhami_mcmeeking"
    y_s: object = None
    c_min: float = 0.05
    gamma_s: float = 1.0
    diffusion: float = 1.0
    radius: float = 1.0
    r_bond: float = CONTACT
    break_gap: float = 0.1
    break_rule: str = "gap"
    sigma_c: float | None = None

    def __post_init__(self):
        self.validate()

    def validate(self):
        if self.model not in MODELS:
            raise ValidationError(f"sintering law: model {self.model!r} is not one of {list(MODELS)}")
        if self.break_rule not in BREAK_RULES:
            raise ValidationError(f"sintering law: break_rule {self.break_rule!r} is not one of {list(BREAK_RULES)}")
        s = self.sigma_c
        if s is not None and not (isinstance(s, (int, float, np.floating)) and math.isfinite(s) and s >= 0):
            raise ValidationError(f"sintering law: sigma_c must be None or a finite number >= 0, got {s!r}")
        if not (math.isfinite(self.phi) and 0.0 < self.phi < math.pi):
            raise ValidationError(f"sintering law: dihedral angle phi = {self.phi} rad is outside (0, pi)")
        for k in ("eta", "gamma_s", "diffusion", "c_min", "radius", "break_gap"):
            v = getattr(self, k)
            if not (isinstance(v, (int, float, np.floating)) and math.isfinite(v) and v >= 0):
                raise ValidationError(f"sintering law: {k} must be a finite number >= 0, got {v!r}")
        for k in ("gamma_s", "diffusion", "radius"):
            if getattr(self, k) <= 0:
                raise ValidationError(f"sintering law: {k} must be > 0, got {getattr(self, k)}")
        if self.model == "parhami_mcmeeking" and self.c_min <= 0:
            raise ValidationError(
                "sintering law: c_min must be > 0 (a bond with no neck has no viscosity, and M would be singular)"
            )
        if not self.r_bond > 0:
            raise ValidationError(f"sintering law: r_bond must be > 0, got {self.r_bond}")
        if self.model == "riedel":
            if self.y_s is None:
                raise ValidationError(
                    "sintering law 'riedel' needs Y_s(f, phi) (y_s=callable or a table "
                    "(f, Y_s)): frame ships no Svoboda-Riedel-Zipse coefficients; use "
                    "model='parhami_mcmeeking' for the complete published law"
                )
            if not callable(self.y_s):
                try:
                    f, y = (np.asarray(a, float) for a in self.y_s)
                except (TypeError, ValueError):
                    raise ValidationError("sintering law: y_s table must be a pair (f values, Y_s values)") from None
                if f.ndim != 1 or f.shape != y.shape or len(f) < 2 or np.any(np.diff(f) <= 0):
                    raise ValidationError("sintering law: y_s table needs >= 2 increasing f values and as many Y_s")

    # ------------------------------------------------------------------ law
    def units(self) -> dict:
        return {
            "length": "R",
            "energy_per_area": "gamma_s",
            "time": "k_B T R^4 / (gamma_s Omega delta D_b)",
            "force": "gamma_s R",
            "eta": "k_B T R^2 / (8 Omega delta D_b)",
            "mass": "(k_B T)^2 R^8 / (gamma_s Omega^2 delta^2 D_b^2)",
        }

    def describe(self) -> dict:
        d = {
            "model": self.model,
            "phi_rad": self.phi,
            "phi_deg": math.degrees(self.phi),
            "eta": self.eta,
            "c_min": self.c_min,
            "gamma_s": self.gamma_s,
            "diffusion": self.diffusion,
            "r_bond": self.r_bond,
            "break_gap": self.break_gap,
        }
        if self.model == "riedel":
            d["y_s"] = "callable" if callable(self.y_s) else "table"
        if self.break_rule != "gap":  # the gap rule's summaries stay as they were
            d["break_rule"] = self.break_rule
            d["sigma_c"] = self.strength_stress()
        return d

    def strength_stress(self) -> float:
        """sigma_c of the force rule [gamma_s / R]: the given one, or (None) the stress
        f_s / (pi c^2) at rest of the neck at contact, r = 2R (c_min for parhami_mcmeeking;
        module doc)."""
        if self.sigma_c is not None:
            return float(self.sigma_c)
        R = self.radius
        fs = self.coefficients(np.array([2.0 * R]))[0][0]
        c = float(self.neck(np.array([2.0 * R]))[0])
        return float(fs) / (math.pi * c**2)

    def tension(self, rij, vij):
        """T = -F_ij . e_ij = f_s + f_v (e_ij . v_ij) [gamma_s R] of bonds with separation
        vectors r_ij and relative velocities v_ij (3.14, 3.20): > 0 pulls the pair together."""
        rij = np.asarray(rij, float)
        r = np.sqrt((rij**2).sum(1))
        fs, fv = self.coefficients(r)[:2]
        return fs + fv * (rij * np.asarray(vij, float)).sum(1) / r

    def strength(self, r):
        """sigma_c pi c^2 [gamma_s R] of bonds at centre distance r [R] (force rule)."""
        return self.strength_stress() * math.pi * self.neck(r) ** 2

    def _ys(self, f):
        if callable(self.y_s):
            return np.asarray(self.y_s(f, self.phi), float) * np.ones_like(f)
        tf, ty = (np.asarray(a, float) for a in self.y_s)
        if np.any(f < tf[0]) or np.any(f > tf[-1]):
            raise ValidationError(
                f"sintering law: porosity f in [{f.min():.4f}, {f.max():.4f}] is outside the "
                f"Y_s table [{tf[0]:g}, {tf[-1]:g}]"
            )
        return np.interp(f, tf, ty)

    def neck(self, r):
        """Neck radius c [R] of bonds at centre distance r [R]."""
        r = np.asarray(r, float)
        R = self.radius
        if self.model == "parhami_mcmeeking":
            return np.sqrt(np.maximum(2.0 * R * (2.0 * R - r), self.c_min**2))
        return R * riedel_neck(bcc_porosity(r, R), self.phi)

    def coefficients(self, r):
        """(f_s, f_v, f_t, c) of bonds at centre distance r [R]: driving force [gamma_s R],
        normal and tangential friction [force per velocity], neck radius [R]."""
        r = np.asarray(r, float)
        R = self.radius
        c = self.neck(r)
        if self.model == "parhami_mcmeeking":
            fs = math.pi * self.gamma_s * (4.0 * R * (1.0 - math.cos(self.phi)) + c * math.sin(self.phi))
            fs = np.asarray(fs, float)
        else:
            f = bcc_porosity(r, R)
            if np.any(f >= 1.0):
                raise ValidationError("sintering law 'riedel': centre distance too large (porosity >= 1)")
            fs = math.pi ** (2 / 3) * R * self.gamma_s * self._ys(f) / (3.0 ** (1 / 6) * (1.0 - f) ** (2 / 3))
        fv = math.pi * c**4 / (8.0 * self.diffusion)
        ft = self.eta * math.pi * c**2 * R**2 / (8.0 * self.diffusion)
        return fs * np.ones_like(r), fv, ft * np.ones_like(r), c

    def pair_forces(self, rij, vij):
        """Force on i (3.14, 3.20) of bonds with separation vectors r_ij = r_i - r_j [R]
        and relative velocities v_ij = v_i - v_j; shape (n, 3)."""
        rij = np.asarray(rij, float)
        vij = np.asarray(vij, float)
        r = np.sqrt((rij**2).sum(1))
        e = rij / r[:, None]
        fs, fv, ft, _ = self.coefficients(r)
        vn = (e * vij).sum(1)
        return -fs[:, None] * e - (fv * vn)[:, None] * e - ft[:, None] * (vij - vn[:, None] * e)


# ---------------------------------------------------------------------- bonds
def _keys(i, j, n):
    a, b = np.minimum(i, j), np.maximum(i, j)
    return a.astype(np.int64) * n + b.astype(np.int64)


@dataclass
class Bonds:
    """Which pairs sinter, with history: a pair bonds when r < ``law.r_bond`` and
    stays bonded while r < 2R + ``law.break_gap`` (see :class:`SinteringLaw`).

    ``keys``: sorted int64 ``i * n + j`` (i < j). ``broken`` counts bonds lost.
    ``barred``: the pairs the force rule broke (sorted keys) that are still in contact
    (r < r_bond): they do not bond again until they have parted (a fresh bond at their
    overlap would restore the broken neck at once, c^2 = 2 R delta)."""

    n: int
    keys: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    broken: int = 0
    formed: int = 0
    barred: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    def pairs(self):
        return np.stack([self.keys // self.n, self.keys % self.n], 1)

    def break_overloaded(self, rij, v, law: SinteringLaw) -> int:
        """The force rule: remove the bonds (``keys`` order, separation vectors ``rij``) whose
        tension (:meth:`SinteringLaw.tension` at the velocities v (n, 3)) exceeds their
        strength sigma_c pi c^2; returns how many broke (``broken`` counts them)."""
        p = self.pairs()
        vij = v[p[:, 0]] - v[p[:, 1]]
        r = np.sqrt((np.asarray(rij, float) ** 2).sum(1))
        over = law.tension(rij, vij) > law.strength(r)
        k = int(over.sum())
        if k:
            self.barred = np.union1d(self.barred, self.keys[over])
            self.keys = self.keys[~over]
            self.broken += k
        return k

    def update(self, pos, law: SinteringLaw, box=None):
        """Form new bonds, break stretched ones; returns (pairs (m, 2), r_ij (m, 3), r (m,))."""
        pos = np.asarray(pos, float)
        if len(pos) != self.n:
            raise ValidationError(f"bonds: {len(pos)} positions for {self.n} particles")
        close = neighbour_pairs(pos, law.r_bond * law.radius, box)
        new = _keys(close[:, 0], close[:, 1], self.n) if len(close) else np.zeros(0, np.int64)
        if len(self.barred):
            self.barred = np.intersect1d(self.barred, new)  # the parted ones may bond again
            new = np.setdiff1d(new, self.barred)
        old = self.keys
        if len(old):
            p = np.stack([old // self.n, old % self.n], 1)
            r = np.sqrt((separation(pos, p, box) ** 2).sum(1))
            keep = r < 2.0 * law.radius + law.break_gap
            self.broken += int((~keep).sum())
            old = old[keep]
        merged = np.union1d(old, new)
        self.formed += int(len(merged) - len(old))
        self.keys = merged
        p = self.pairs()
        rij = separation(pos, p, box)
        return p, rij, np.sqrt((rij**2).sum(1))


def neighbour_pairs(pos, r_max, box=None):
    """Pairs (i < j) closer than r_max; ``box`` (frame.Box) periodic in some axes or None."""
    pos = np.asarray(pos, float)
    if box is None or not np.any(box.periodic):
        return cKDTree(pos).query_pairs(r_max, output_type="ndarray").reshape(-1, 2)
    L = np.asarray(box.lengths, float)
    per = np.asarray(box.periodic, bool)
    p = pos - pos.min(0)
    size = np.where(per, L, p.max(0) + 10.0 * r_max + 1.0)
    p = np.where(per, np.mod(p, L), p)
    p = np.where(p >= size, 0.0, p)
    return cKDTree(p, boxsize=size).query_pairs(r_max, output_type="ndarray").reshape(-1, 2)


def separation(pos, pairs, box=None):
    """r_i - r_j of pairs, minimum image in the periodic axes of ``box``."""
    d = pos[pairs[:, 0]] - pos[pairs[:, 1]]
    if box is not None and np.any(box.periodic):
        L = np.asarray(box.lengths, float)
        per = np.asarray(box.periodic, bool)
        d = np.where(per, d - L * np.round(d / L), d)
    return d


# ----------------------------------------------------------------- observables
def relative_density(pos, shape: str = "box", radius: float = 1.0, volume=None):
    """N (4/3) pi R^3 / V with V the extent volume measure (spec section 2) of the centres."""
    from . import extent

    v = extent.volume(pos, shape) if volume is None else volume
    if not v > 0:
        return float("nan")  # a degenerate body (a pair, a chain): no volume measure
    return len(pos) * 4.0 / 3.0 * math.pi * radius**3 / v


def densification_rate(pos, vel, shape: str = "box"):
    """rho_dot / rho = -(dV/dt)/V of the extent volume measure (spec section 2) for the
    velocities ``vel`` [1/time]: ``box``: -sum_a (dL_a/dt) / L_a, L_a = 4 <|x_a - <x_a>|>
    (3.26), exact for the current velocities; ``sphere``: -3 (dR/dt) / R."""
    d = pos - pos.mean(0)
    dv = vel - vel.mean(0)
    if shape == "box":
        L = 4.0 * np.mean(np.abs(d), 0)
        dL = 4.0 * np.mean(np.sign(d) * dv, 0)
        if np.any(L <= 0):
            return float("nan")  # degenerate body
        return float(-(dL / L).sum())
    if shape == "sphere":
        r = np.sqrt((d**2).sum(1))
        ok = r > 0
        R = np.mean(r)
        dR = np.mean((d[ok] * dv[ok]).sum(1) / r[ok]) * ok.mean()
        return float(-3.0 * dR / R)
    raise ValidationError(f"densification rate: unknown shape {shape!r} (box or sphere)")


def radial_tangential_rates(pos, vel, center=None):
    """rho_dot_n = (1/N) sum |(e_i . v_i / r_i) e_i| and rho_dot_t = (1/N) sum |(e_i x v_i / r_i) x e_i|
    about the centre of mass (spec section 4) [1/time]; e_i = (r_i - r_cm)/|r_i - r_cm|."""
    pos = np.asarray(pos, float)
    vel = np.asarray(vel, float)
    c = pos.mean(0) if center is None else np.asarray(center, float)
    v = vel - vel.mean(0)
    d = pos - c
    r = np.sqrt((d**2).sum(1))
    ok = r > 1e-12
    e = d[ok] / r[ok, None]
    vn = (e * v[ok]).sum(1)
    rate_n = np.abs(vn) / r[ok]
    vt = v[ok] - vn[:, None] * e  # (e x v) x e = v - (e.v) e
    rate_t = np.sqrt((vt**2).sum(1)) / r[ok]
    return float(rate_n.mean()), float(rate_t.mean())


def arzt_coordination(rho_ratio, z0: float = ARZT_Z0, c: float = ARZT_C):
    """(3.23) Z(rho) = Z0 + C ((rho/rho0)^(1/3) - 1)."""
    return z0 + c * (np.asarray(rho_ratio, float) ** (1.0 / 3.0) - 1.0)


def local_stress(pairs, forces_on_i, rij, v_loc, n):
    """(3.24) sigma_i = (1/(2 V_loc)) sum_j F_ij (x) r_ij for every particle, shape (n, 3, 3),
    and its norm (3.25) ||sigma_i|| = sqrt(sum_kl sigma_kl^2). ``forces_on_i``: force on i
    of each bond (i, j), ``rij`` = r_i - r_j (minimum image); the bond adds the same
    F (x) r to j (F_ji = -F_ij, r_ji = -r_ij)."""
    w = forces_on_i[:, :, None] * rij[:, None, :]
    s = np.zeros((n, 3, 3))
    np.add.at(s, pairs[:, 0], w)
    np.add.at(s, pairs[:, 1], w)
    s /= 2.0 * v_loc
    return s, np.sqrt((s**2).sum((1, 2)))
