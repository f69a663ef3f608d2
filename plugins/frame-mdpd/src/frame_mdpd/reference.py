"""Plain NumPy O(N²) reference of the ``mdpd`` conservative model, for tests
and the ``reference`` backend. Same equations as kernels.py, written
independently (all pairs, dense matrices)."""

from __future__ import annotations

import numpy as np

C_WARREN = 15.0 / (2.0 * np.pi)
C_LUCY = 105.0 / (16.0 * np.pi)


def pair_geometry(pos, lengths, periodic):
    d = pos[:, None, :] - pos[None, :, :]
    for a in range(3):
        if periodic[a]:
            d[..., a] -= lengths[a] * np.rint(d[..., a] / lengths[a])
    r = np.sqrt((d**2).sum(-1))
    np.fill_diagonal(r, 1e30)  # no self term
    return d, r


def kernel_w(r, rd, kernel):
    """w_ρ(r) [r_c⁻³] (zero beyond r_d)."""
    u = np.clip(1.0 - r / rd, 0.0, None)
    if kernel == "warren":
        return C_WARREN / rd**3 * u**2
    return C_LUCY / rd**3 * (1.0 + 3.0 * r / rd) * u**3


def density(pos, lengths, periodic, rd, kernel="warren"):
    _, r = pair_geometry(pos, lengths, periodic)
    return kernel_w(r, rd, kernel).sum(axis=1)


def energy(pos, lengths, periodic, A, B, rc, rd, kernel="warren", types=None):
    """U = Σ_i (π r_d⁴ B/30) ρ̄_i² + Σ_pairs A r_c ω_C²/2 (A scalar or (nt, nt))."""
    _, r = pair_geometry(pos, lengths, periodic)
    rho = kernel_w(r, rd, kernel).sum(axis=1)
    Aij = _pair_A(A, types, len(pos))
    wc = np.clip(1.0 - r / rc, 0.0, None)
    return float(np.pi * rd**4 * B / 30.0 * (rho**2).sum() + 0.25 * (Aij * rc * wc**2).sum())


def _pair_A(A, types, n):
    A = np.asarray(A, float)
    if A.ndim == 0:
        return np.full((n, n), float(A))
    t = np.zeros(n, int) if types is None else np.asarray(types)
    return A[t[:, None], t[None, :]]


def forces(pos, lengths, periodic, A, B, rc, rd, kernel="warren", force_weight="gradient", types=None):
    """Conservative forces (N, 3), virial (3, 3) and densities."""
    d, r = pair_geometry(pos, lengths, periodic)
    rho = kernel_w(r, rd, kernel).sum(axis=1)
    Aij = _pair_A(A, types, len(pos))
    wc = np.where(r < rc, 1.0 - r / rc, 0.0)
    u = np.where(r < rd, 1.0 - r / rd, 0.0)
    if kernel == "warren" or force_weight == "lammps":
        wb = u
    else:
        wb = 5.25 * (r / rd) * u**2
    f = Aij * wc + B * (rho[:, None] + rho[None, :]) * wb
    fr = f / r
    F = (fr[..., None] * d).sum(axis=1)
    W = 0.5 * np.einsum("ij,ija,ijb->ab", fr, d, d)
    return F, W, rho


class ReferenceMDPD:
    """``reference`` backend implementation of ``mdpd`` (conservative part only;
    the reference backend has no DPD thermostat)."""

    def __init__(self, rt, engine):
        p = rt.params
        self.label = rt.label
        self.p = p
        self.A = rt.pair_tables["A"]
        self.cutoff = float(max(p["r_c"], p["r_d"]))
        self.mask = rt.mask

    def compute(self, eng, need_energy, need_virial):
        p = self.p
        idx = np.flatnonzero(self.mask)
        pos = eng.positions[idx]
        F, W, _ = forces(
            pos,
            eng.lengths,
            eng.periodic,
            self.A,
            p["B"],
            p["r_c"],
            p["r_d"],
            p["kernel"],
            p["force_weight"],
            eng.types[idx],
        )
        eng.forces[idx] += F
        e = (
            energy(pos, eng.lengths, eng.periodic, self.A, p["B"], p["r_c"], p["r_d"], p["kernel"], eng.types[idx])
            if need_energy
            else 0.0
        )
        return e, (W if need_virial else None)


class ReferenceTether:
    """``reference`` ``mdpd_tether``: (4.13) in NumPy."""

    def __init__(self, rt, engine):
        self.label, self.cutoff = rt.label, 0.0
        self.k = float(rt.params["k_s"])
        self.mask = rt.mask
        self.tp = np.asarray(engine.arrays["tether_point"])
        tv = engine.arrays.get("tether_velocity")
        self.tv = np.zeros_like(self.tp) if tv is None else np.asarray(tv)

    def compute(self, eng, need_energy, need_virial):
        d = eng.positions - (self.tp + self.tv * eng.time)
        for a in range(3):
            if eng.periodic[a]:
                d[:, a] -= eng.lengths[a] * np.rint(d[:, a] / eng.lengths[a])
        d[~self.mask] = 0.0
        f = -self.k * d
        eng.forces[:] += f
        return 0.5 * self.k * float((d**2).sum()), (d.T @ f if need_virial else None)


class ReferenceConfinement:
    """``reference`` ``mdpd_wall_confinement``: (4.14) in NumPy."""

    def __init__(self, rt, engine):
        p = rt.params
        self.label, self.cutoff = rt.label, 0.0
        self.mask = rt.mask
        self.a = {"x": 0, "y": 1, "z": 2}[p["axis"]]
        self.lo, self.hi, self.k = p["z_lo"] - p["d"], p["z_hi"] + p["d"], p["k"]

    def compute(self, eng, need_energy, need_virial):
        z = eng.positions[:, self.a]
        d = np.where(z > self.hi, z - self.hi, np.where(z < self.lo, z - self.lo, 0.0)) * self.mask
        eng.forces[:, self.a] += -self.k * d
        w = np.zeros((3, 3))
        w[self.a, self.a] = float((d * (-self.k * d)).sum())
        return 0.5 * self.k * float((d**2).sum()), (w if need_virial else None)


class ReferenceSlitConfinement:
    """``reference`` ``mdpd_slit_confinement``: the slit walls' push-back in NumPy
    (depth below every face, the nearest face wins)."""

    def __init__(self, rt, engine):
        p = rt.params
        self.label, self.cutoff = rt.label, 0.0
        self.mask = rt.mask
        self.p = p

    def compute(self, eng, need_energy, need_virial):
        p = self.p
        x, z = eng.positions[:, 0], eng.positions[:, 2]
        L = eng.lengths[2]
        inside = self.mask & (x > p["x0"]) & (x < p["x1"]) & ~((z > p["z_lo"]) & (z < p["z_hi"]))
        big = np.full_like(x, np.inf)
        below = z <= p["z_lo"]
        per = bool(eng.periodic[2])
        depth = np.stack(
            [
                x - p["x0"],
                p["x1"] - x,
                np.where(below, p["z_lo"] - z, (p["z_lo"] + L - z) if per else big),
                np.where(below, (z + L - p["z_hi"]) if per else big, z - p["z_hi"]),
            ],
            1,
        )
        face = np.argmin(depth, 1)
        pen = np.where(inside, np.clip(depth[np.arange(len(x)), face] - p["d"], 0, None), 0.0)
        axis = np.array([0, 0, 2, 2])[face]
        sign = np.array([-1.0, 1.0, 1.0, -1.0])[face]
        f = sign * p["k"] * pen
        w = np.zeros((3, 3))
        for a in (0, 2):
            sel = axis == a
            eng.forces[sel, a] += f[sel]
            w[a, a] = -p["k"] * float((pen[sel] ** 2).sum())
        return 0.5 * p["k"] * float((pen**2).sum()), (w if need_virial else None)
