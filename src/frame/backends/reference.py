"""Plain NumPy O(N^2) reference backend, for testing small systems.

Every pair is evaluated directly with the minimum image; no neighbour list.
The integrators use the same keyed random stream as the numba backend, so
both give the same Langevin trajectory to round-off.
"""

from __future__ import annotations

import numpy as np

from .base import Backend, resolve_registry
from .numba_backend import NumbaEngine
from .rng import gaussian_np


class ReferenceBackend(Backend):
    name = "reference"

    def __init__(self, max_particles: int = 5000):
        self.max_particles = max_particles
        self.skin = 0.0
        self.threads = None
        self.options = {"max_particles": max_particles}

    def compile(self, system, forcefield, integrator, registry=None):
        from ..errors import ValidationError

        if system.n > self.max_particles:
            raise ValidationError(
                f"reference backend is O(N^2) and limited to {self.max_particles} particles "
                f"(got {system.n}); use the numba backend"
            )
        return ReferenceEngine(system, forcefield, integrator, resolve_registry(registry), self)


class ReferenceEngine(NumbaEngine):
    """The numba engine's state and run loop with the ``reference``
    implementations and no neighbour list (terms loop over all pairs)."""

    backend_name = "reference"
    impl_backend = "reference"

    def ensure_neighbors(self):
        self.ref_pos = self.pos.copy()
        return False

    def _build(self, ref):
        self.ref_pos = ref.copy()

    def pair_displacements(self):
        """All r_i - r_j with the minimum image: (N, N, 3)."""
        d = self.pos[:, None, :] - self.pos[None, :, :]
        for a in range(3):
            if self.periodic[a]:
                d[..., a] -= self.lengths[a] * np.rint(d[..., a] / self.lengths[a])
        return d


class ReferenceLJ:
    """Direct O(N^2) cut-and-shift LJ (2.7)."""

    def __init__(self, rt, engine):
        eps, sig, rc = rt.pair_tables["epsilon"], rt.pair_tables["sigma"], rt.pair_tables["r_cut"]
        self.label = rt.label
        self.eps, self.sig, self.rc = eps, sig, rc
        self.shift_on = rt.params["shift"]
        self.cutoff = float(np.max(rc))
        self.mask = rt.mask

    def compute(self, eng, need_energy, need_virial):
        d = eng.pair_displacements()
        r2 = (d**2).sum(-1)
        ti, tj = eng.types[:, None], eng.types[None, :]
        eps, sig, rc = self.eps[ti, tj], self.sig[ti, tj], self.rc[ti, tj]
        inside = (r2 < rc**2) & self.mask[:, None] & self.mask[None, :]
        np.fill_diagonal(inside, False)
        r2s = np.where(inside, r2, 1.0)
        sr6 = (sig**2 / r2s) ** 3
        u = 4 * eps * (sr6**2 - sr6)
        if self.shift_on:
            src6 = (sig / rc) ** 6
            u = u - 4 * eps * (src6**2 - src6)
        u = np.where(inside, u, 0.0)
        fr = np.where(inside, 24 * eps * (2 * sr6**2 - sr6) / r2s, 0.0)  # F_ij = fr * d_ij
        eng.forces[:] += (fr[..., None] * d).sum(axis=1)
        e = 0.5 * float(u.sum()) if need_energy else 0.0
        w = 0.5 * np.einsum("ij,ija,ijb->ab", fr, d, d) if need_virial else None
        return e, w


class ReferenceVelocityVerlet:
    def __init__(self, integrator, engine):
        self.dt = float(integrator.dt)

    def step(self, eng, need_energy, need_virial):
        m = eng.movable
        eng.velocities[m] += 0.5 * self.dt * eng.forces[m] * eng.inv_masses[m, None]
        eng.positions[m] += self.dt * eng.velocities[m]
        eng.compute_forces(need_energy, need_virial)
        eng.velocities[m] += 0.5 * self.dt * eng.forces[m] * eng.inv_masses[m, None]


class ReferenceLangevin:
    def __init__(self, integrator, engine):
        self.dt = float(integrator.dt)
        self.c1 = float(np.exp(-integrator.gamma * integrator.dt))
        self.c2 = float(np.sqrt(max(0.0, 1.0 - self.c1**2)))
        self.kT, self.seed = float(integrator.kT), int(integrator.seed)
        self.thermo = np.zeros(engine.n, dtype=bool)
        self.thermo[engine.group(integrator.group)] = True

    def step(self, eng, need_energy, need_virial):
        dt, m = self.dt, eng.movable
        th = m & self.thermo
        pl = m & ~self.thermo
        eng.velocities[m] += 0.5 * dt * eng.forces[m] * eng.inv_masses[m, None]
        eng.positions[pl] += dt * eng.velocities[pl]
        idx = np.flatnonzero(th)
        if idx.size:
            eng.positions[th] += 0.5 * dt * eng.velocities[th]
            xi = gaussian_np(self.seed, eng.step, idx[:, None], 0, np.arange(3)[None, :])
            eng.velocities[th] = (
                self.c1 * eng.velocities[th] + self.c2 * np.sqrt(self.kT * eng.inv_masses[th])[:, None] * xi
            )
            eng.positions[th] += 0.5 * dt * eng.velocities[th]
        eng.compute_forces(need_energy, need_virial)
        eng.velocities[m] += 0.5 * dt * eng.forces[m] * eng.inv_masses[m, None]


class _ReferenceAxisField:
    """A term acting along one axis: ``field(eng)`` gives (F along the axis (N,),
    energy, W_aa); compute adds it."""

    def compute(self, eng, need_energy, need_virial):
        f, e, waa = self.field(eng)
        eng.forces[:, self.a] += f
        w = None
        if need_virial:
            w = np.zeros((3, 3))
            w[self.a, self.a] = waa
        return e, w


class ReferencePlaneWall(_ReferenceAxisField):
    """``plane_wall`` in NumPy (frame.terms.PLANE_WALL_DOC, frame.terms.plane_wall_field)."""

    def __init__(self, rt, engine):
        p = rt.params
        self.label, self.cutoff, self.mask = rt.label, 0.0, rt.mask
        self.a = "xyz".index(p["axis"])
        self.lo, self.hi, self.k = p["lo"], p["hi"], float(p["k"])

    def field(self, eng):
        from ..terms import plane_wall_field

        return plane_wall_field(eng.positions, self.mask, self.a, self.lo, self.hi, self.k)


class ReferenceBodyForce(_ReferenceAxisField):
    """``body_force`` in NumPy (frame.terms.BODY_FORCE_DOC, frame.terms.body_force_field)."""

    def __init__(self, rt, engine):
        self.label, self.cutoff, self.mask = rt.label, 0.0, rt.mask
        self.a = "xyz".index(rt.params["axis"])
        self.g = float(rt.params["g"])

    def field(self, eng):
        from ..terms import body_force_field

        return body_force_field(eng.positions, eng.masses, self.mask, self.a, self.g)
