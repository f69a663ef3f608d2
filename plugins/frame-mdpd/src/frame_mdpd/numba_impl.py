"""numba backend implementations: the ``mdpd`` term, ``mdpd_body_force`` and
the ``dpd_vv`` integrator. Orchestration only; the loops are in kernels.py."""

from __future__ import annotations

import numba
import numpy as np

from frame import UnsupportedError
from frame.api import sym6_to_3x3

from . import kernels as K
from .terms import AXES


class DPDThermostat:
    """What the integrator lends the ``mdpd`` term's pair loop during a step."""

    def __init__(self, integ, dt):
        self.gamma = float(integ.gamma)
        self.sigma_dt = float(integ.sigma / np.sqrt(dt))
        self.seed = int(integ.seed)
        self.gaussian = integ.noise == "gaussian"
        self.active = False
        self.key_step = 0


class NumbaMDPD:
    """numba ``mdpd``: pass 1 densities, pass 2 forces (+ the DPD thermostat
    of a ``dpd_vv`` integrator, fused into the same pair loop).

    Capability ``pair_thermostat``: an integrator may lend this term a
    :class:`DPDThermostat` (``host.thermostat = th``, in its ``attach``); while
    ``th.active`` the pair loop adds its dissipative and random forces."""

    capabilities = ("pair_thermostat",)

    def __init__(self, rt, engine):
        p = rt.params
        self.label = rt.label
        self.A = np.ascontiguousarray(rt.pair_tables["A"])
        nt = self.A.shape[0]
        self.B = float(p["B"])
        self.rc = np.full((nt, nt), float(p["r_c"]))
        self.rd = float(p["r_d"])
        self.kernel = K.WARREN if p["kernel"] == "warren" else K.LUCY
        self.lammps_weight = p["force_weight"] == "lammps"
        self.cutoff = float(max(p["r_c"], p["r_d"]))
        self.mask = rt.mask.copy()
        self.all_in = bool(self.mask.all())
        self.rc_max = float(np.max(self.rc))
        n = engine.n
        self.rho = np.zeros(n)
        self.near = np.empty(0, dtype=np.int32)
        self.n_near = np.zeros(n, dtype=np.int64)
        self._near2 = np.empty((0, 0), dtype=np.int32)
        self._e = np.zeros(n)
        self._w = np.zeros((n, 6))
        self._dummy_e = np.zeros(1)
        self._dummy_w = np.zeros((1, 6))
        self._wt = np.zeros((n, 12))  # thermostat virial per particle: dissipative (0:6), random (6:12)
        self._dummy_wt = np.zeros((1, 12))
        self._have = (False, False)
        self._have_thermo = False
        self.ids = np.arange(n, dtype=np.int64)
        self._built = -1
        self._pos_s = None
        self.thermostat = None  # lent by a dpd_vv integrator (capability pair_thermostat)

    def compute(self, eng, need_energy, need_virial):
        th = self.thermostat
        thermo = th is not None and th.active
        th_args = (th.gamma, th.sigma_dt, th.seed, th.key_step, th.gaussian) if thermo else (0.0, 0.0, 0, 0, True)
        nl = eng.neighbors()
        if nl is not None:
            self._compute_sorted(eng, thermo, th_args, need_energy, need_virial)
        else:
            self._compute_original(eng, thermo, th_args, need_energy, need_virial)
        if need_energy:
            self._e[~self.mask] = 0.0
        if need_virial:
            self._w[~self.mask] = 0.0
            if not thermo:
                self._wt[:] = 0.0
        e = float(np.sum(self._e)) if need_energy else 0.0
        w = sym6_to_3x3(self._w.sum(axis=0)) if need_virial else None
        self._have = (need_energy, need_virial)
        self._have_thermo = bool(need_virial and thermo)
        return e, w

    def _ensure_near(self, m):
        if self.near.shape[0] < m:
            self.near = np.empty(int(1.2 * m) + 16, dtype=np.int32)

    def _compute_original(self, eng, thermo, th_args, need_energy, need_virial):
        """Loop over the engine's list in original particle order."""
        start, nbrs = eng.full_neighbors()
        self._ensure_near(nbrs.shape[0])
        K.density_pass(
            eng.positions,
            eng.lengths,
            eng.periodic,
            start,
            nbrs,
            self.mask,
            self.all_in,
            self.rd,
            self.rc_max,
            self.kernel,
            self.rho,
            self.near,
            self.n_near,
        )
        e_i = self._e if need_energy else self._dummy_e
        w_i = self._w if need_virial else self._dummy_w
        wt = self._wt if need_virial and thermo else self._dummy_wt
        wt[:] = 0.0
        K.force_pass(
            eng.positions,
            eng.velocities,
            eng.types,
            eng.lengths,
            eng.periodic,
            start,
            self.near,
            self.n_near,
            self.A,
            self.B,
            self.rc,
            self.rd,
            self.kernel,
            self.lammps_weight,
            self.rho,
            thermo,
            *th_args,
            self.ids,
            eng.forces,
            e_i,
            w_i,
            wt,
            need_energy,
            need_virial,
        )

    def _compute_sorted(self, eng, thermo, th_args, need_energy, need_virial):
        """Both passes over the engine's cell-sorted half list (each pair once,
        Newton's third law), on cell-sorted copies, results scattered back; the
        pair noise stays keyed by the original indices."""
        n = eng.n
        h = eng.neighbors()
        order = h.order
        if self._built != h.version:
            self._types_s = np.ascontiguousarray(eng.types[order])
            self._mask_s = np.ascontiguousarray(self.mask[order])
            self._ids_s = np.ascontiguousarray(order.astype(np.int64))
            self._built = h.version
            if self._near2.shape != h.half.shape:
                self._near2 = np.empty(h.half.shape, dtype=np.int32)
        if self._pos_s is None:
            self._pos_s = np.zeros((n, 3))
            self._vel_s = np.zeros((n, 3))
            self._f_s = np.zeros((n, 3))
            self._rho_s = np.zeros(n)
            self._e_s = np.zeros(n)
            self._w_s = np.zeros((n, 6))
            self._wt_s = np.zeros((n, 12))
        serial = numba.get_num_threads() == 1
        dens = K.density_half_ser if serial else K.density_half_par
        force = K.force_half_ser if serial else K.force_half_par
        K.gather(eng.positions, order, self._pos_s)
        if thermo:
            K.gather(eng.velocities, order, self._vel_s)
        self._rho_s[:] = 0.0
        dens(
            self._pos_s,
            eng.lengths,
            eng.periodic,
            h.cell_start,
            h.class_start,
            h.unit_start,
            h.class_cells,
            h.counts,
            h.half,
            self._mask_s,
            self.all_in,
            self.rd,
            self.rc_max,
            self.kernel,
            self._rho_s,
            self._near2,
            self.n_near,
        )
        self._rho_s *= (K.C_WARREN if self.kernel == K.WARREN else K.C_LUCY) / self.rd**3
        self._f_s[:] = 0.0
        e_s = self._e_s if need_energy else self._dummy_e
        w_s = self._w_s if need_virial else self._dummy_w
        if need_energy:
            e_s[:] = 0.0
        if need_virial:
            w_s[:] = 0.0
        wt_s = self._wt_s if need_virial and thermo else self._dummy_wt
        wt_s[:] = 0.0
        force(
            self._pos_s,
            self._vel_s,
            self._types_s,
            eng.lengths,
            eng.periodic,
            h.cell_start,
            h.class_start,
            h.unit_start,
            h.class_cells,
            self._near2,
            self.n_near,
            self.A,
            self.B,
            self.rc,
            self.rd,
            self.kernel,
            self.lammps_weight,
            self._rho_s,
            thermo,
            *th_args,
            self._ids_s,
            self._f_s,
            e_s,
            w_s,
            wt_s,
            need_energy,
            need_virial,
        )
        K.scatter_add(self._f_s, order, eng.forces)
        self.rho[order] = self._rho_s
        if need_energy:
            e_s += (np.pi * self.rd**4 * self.B / 30.0) * self._rho_s**2
            self._e[order] = e_s
        if need_virial:
            self._w[order] = w_s
            if thermo:
                self._wt[order] = wt_s

    def provide(self, name, eng):
        """Of the last evaluation: ``per_particle_energy`` (N,), ``per_particle_virial``
        (N, 6: xx xy xz yy yz zz; half of every pair to each side; the conservative force
        F_C only, which is the virial of the energy U), ``mdpd_dissipative_virial`` and
        ``mdpd_random_virial`` (N, 6, the same for the DPD thermostat's pair forces F_D and
        F_R of that step; zero when the evaluation had no thermostat, e.g. the state before
        the first step, whose force has no thermostat part either) and ``mdpd_density``
        (ρ̄_i, N)."""
        if name == "per_particle_energy" and self._have[0]:
            return self._e.copy()
        if name == "per_particle_virial" and self._have[1]:
            return self._w.copy()
        if name == "mdpd_dissipative_virial" and self._have[1]:
            return self._wt[:, :6].copy()
        if name == "mdpd_random_virial" and self._have[1]:
            return self._wt[:, 6:].copy()
        if name == "mdpd_density":
            return self.rho.copy()
        return None


class NumbaBodyForce:
    def __init__(self, rt, engine):
        p = rt.params
        self.label = rt.label
        self.cutoff = 0.0
        self.g = float(p["g"])
        self.flow = AXES[p["flow_axis"]]
        self.grad = AXES[p["gradient_axis"]]
        self.mode = K.BODY_FORCE_MODES[p["profile"]]
        self.mask = rt.mask.copy()

    def compute(self, eng, need_energy, need_virial):
        K.body_force(eng.positions, eng.forces, self.mask, eng.lengths, self.g, self.flow, self.grad, self.mode)
        return 0.0, (np.zeros((3, 3)) if need_virial else None)


class NumbaDPDVV:
    """numba ``dpd_vv`` (see frame_mdpd.integrators)."""

    def __init__(self, integrator, engine):
        self.dt = float(integrator.dt)
        self.lam = float(integrator.lam)
        self.thermostat = DPDThermostat(integrator, self.dt)
        self.gamma = float(integrator.gamma)
        self.vest = np.zeros((engine.n, 3))
        self.f_prev = None
        self.vpred = None  # ṽ of the last step that computed the virial (for Irving–Kirkwood)
        self.vpred_step = -1

    def attach(self, ctx):
        """Lend the thermostat to the first term with capability ``pair_thermostat``."""
        hosts = ctx.providers("pair_thermostat")
        if not hosts and self.gamma > 0:
            raise UnsupportedError(
                "dpd_vv: the DPD thermostat is evaluated in the pair loop of a term with the "
                "capability 'pair_thermostat' (an 'mdpd' term; B=0 gives plain DPD); add one "
                "or use gamma=0"
            )
        self.host = hosts[0] if hosts else None
        if self.host is not None:
            self.host.thermostat = self.thermostat

    def step(self, eng, need_energy, need_virial):
        f_old = eng.forces if self.f_prev is None else self.f_prev
        K.mvv_first(eng.positions, eng.velocities, self.vest, f_old, eng.inv_masses, self.dt, self.lam, eng.movable)
        th = self.thermostat
        if need_virial:
            if self.vpred is None:
                self.vpred = np.empty_like(eng.velocities)
            self.vpred[:] = eng.velocities
            self.vpred_step = eng.step + 1
        th.active = True
        th.key_step = eng.step + 1
        try:
            eng.compute_forces(need_energy, need_virial)
        finally:
            th.active = False
        K.mvv_second(eng.velocities, self.vest, eng.forces, eng.inv_masses, self.dt, eng.movable)
        if self.f_prev is None:
            self.f_prev = np.empty_like(eng.forces)
        self.f_prev[:] = eng.forces

    def provide(self, name, eng):
        """``dpd_drift_kinetic`` (N, 6: xx xy xz yy yz zz): the kinetic tensor of the
        step's time level t+δt, ½ m (v(t+δt/2)⊗v(t+δt/2) + v(t+3δt/2)⊗v(t+3δt/2)), the
        mean of the two drift velocities next to x(t+δt) that carry momentum across a
        plane; with v(t+δt/2) = v − δt F/2m and v(t+3δt/2) = v + δt F/2m (F = F(t+δt),
        thermostat included) it is m v⊗v + (δt²/4m) F⊗F.

        ``dpd_step_thermostat``: what the pair thermostat of the last step used (the
        predicted velocities ṽ, noise key and amplitudes; ``valid`` False before the
        first step that computed a virial), so that an observable can recompute F_D and
        F_R of that step pair by pair."""
        if name == "dpd_step_thermostat":
            th = self.thermostat
            ok = self.vpred is not None and self.vpred_step == eng.step
            return {
                "valid": ok,
                "vpred": self.vpred.copy() if ok else None,
                "step": eng.step,
                "gamma": th.gamma,
                "sigma_dt": th.sigma_dt,
                "seed": th.seed,
                "gaussian": th.gaussian,
            }
        if name != "dpd_drift_kinetic":
            return None
        f = eng.forces if self.f_prev is None else self.f_prev
        m = 1.0 / eng.inv_masses
        v = eng.velocities
        c = 0.25 * self.dt * self.dt * eng.inv_masses * eng.movable
        out = np.empty((eng.n, 6))
        for k, (a, b) in enumerate(((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))):
            out[:, k] = m * v[:, a] * v[:, b] + c * f[:, a] * f[:, b]
        return out

    def get_state(self):
        return {} if self.f_prev is None else {"force": self.f_prev.copy()}

    def set_state(self, d):
        if "force" in d:
            self.f_prev = np.array(d["force"], dtype=np.float64)


class _ExternalTerm:
    """Shared by the wall-model terms: per-particle energy and virial of the last
    evaluation (``provide``), totals returned by ``compute``."""

    def __init__(self, rt, engine):
        self.label = rt.label
        self.cutoff = 0.0
        self.mask = rt.mask.copy()
        self._e = np.zeros(engine.n)
        self._w = np.zeros((engine.n, 6))

    def _totals(self, need_energy, need_virial):
        e = float(self._e.sum()) if need_energy else 0.0
        w = sym6_to_3x3(self._w.sum(axis=0)) if need_virial else None
        return e, w

    def provide(self, name, eng):
        if name == "per_particle_energy":
            return self._e.copy()
        if name == "per_particle_virial":
            return self._w.copy()
        return None


class NumbaTether(_ExternalTerm):
    """numba ``mdpd_tether`` (4.13)."""

    def __init__(self, rt, engine):
        super().__init__(rt, engine)
        self.k_s = float(rt.params["k_s"])
        self.tp = np.ascontiguousarray(engine.arrays["tether_point"])
        tv = engine.arrays.get("tether_velocity")
        self.tv = np.zeros((engine.n, 3)) if tv is None else np.ascontiguousarray(tv)

    def compute(self, eng, need_energy, need_virial):
        K.tether_forces(
            eng.positions,
            self.tp,
            self.tv,
            float(eng.time),
            self.k_s,
            self.mask,
            eng.lengths,
            eng.periodic,
            eng.forces,
            self._e,
            self._w,
        )
        return self._totals(need_energy, need_virial)


class NumbaConfinement(_ExternalTerm):
    """numba ``mdpd_wall_confinement`` (4.14)."""

    def __init__(self, rt, engine):
        super().__init__(rt, engine)
        p = rt.params
        self.axis = AXES[p["axis"]]
        self.z_lo = float(p["z_lo"]) - float(p["d"])
        self.z_hi = float(p["z_hi"]) + float(p["d"])
        self.k = float(p["k"])

    def compute(self, eng, need_energy, need_virial):
        K.confinement_forces(
            eng.positions, self.axis, self.z_lo, self.z_hi, self.k, self.mask, eng.forces, self._e, self._w
        )
        return self._totals(need_energy, need_virial)


class NumbaSlitConfinement(_ExternalTerm):
    """numba ``mdpd_slit_confinement`` (4.14 for a slit's walls)."""

    def __init__(self, rt, engine):
        super().__init__(rt, engine)
        p = rt.params
        self.args = (float(p["x0"]), float(p["x1"]), float(p["z_lo"]), float(p["z_hi"]), float(p["d"]), float(p["k"]))

    def compute(self, eng, need_energy, need_virial):
        K.slit_confinement_forces(
            eng.positions,
            *self.args,
            float(eng.lengths[2]),
            bool(eng.periodic[2]),
            self.mask,
            eng.forces,
            self._e,
            self._w,
        )
        return self._totals(need_energy, need_virial)
