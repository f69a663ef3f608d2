"""Observables of the MDPD plugin: pressure tensor (scalar, and surface tension
by the virial anisotropy), and binned profiles along one axis (density,
velocity, temperature, pressure tensor, surface tension from the profile).

Errors are one standard error by block averaging (frame.block_average).
"""

from __future__ import annotations

import warnings

import numpy as np

from frame import Observable, Result, ValidationError, block_average
from frame.stats import drift_result, half_drift

AXES = {"x": 0, "y": 1, "z": 2}
_SYM = {(0, 0): 0, (0, 1): 1, (0, 2): 2, (1, 1): 3, (1, 2): 4, (2, 2): 5}


def _sym(a, b):
    return _SYM[(min(a, b), max(a, b))]


VIRIALS = ("conservative", "all")
_DIAG = [0, 3, 5]


def _uses_dpd_thermostat(sim) -> bool:
    """True when the simulation runs ``dpd_vv`` with an ``mdpd`` term (which then
    provides the thermostat's pair virials and the integrator the drift kinetic tensor)."""
    integ = getattr(sim, "integrator", None)
    return (
        getattr(integ, "name", None) == "dpd_vv"
        and float(getattr(integ, "gamma", 0.0)) > 0
        and any(t.kind == "mdpd" for t in sim.forcefield.terms)
    )


# the half-run drift (second half − first half) lives in the core, with its sign pinned
halves_drift = half_drift


class PressureTensor(Observable):
    """Pressure tensor P = (K + W)/V [k_BT/r_c³] at the time level t+δt of the
    step, in two forms (both always recorded; ``virial`` picks the one reported
    under the plain names, the other gets the suffix ``_conservative``/``_all``):

    - ``virial="conservative"`` (default): K = Σ m v⊗v with v = v(t+δt) and
      W = W_C = Σ_pairs r_ij ⊗ F_C,ij at x(t+δt) (the many-body term included;
      the exact strain derivative of U). The equilibrium (configurational)
      estimator; what (4.15) prescribes.
    - ``virial="all"``: W = W_C + W_D + W_R, the dissipative and random pair
      forces of the same step included, and K = ½ Σ m (v(t+δt/2)⊗v(t+δt/2) +
      v(t+3δt/2)⊗v(t+3δt/2)) = Σ m v⊗v + (δt²/4m) F⊗F, the two drift velocities
      next to x(t+δt). This is the momentum flux of the discrete DPD-VV
      dynamics: stationarity of the momentum of any slab of the box makes its
      normal component exactly uniform (= the vapour pressure) at every δt.
      The random part has zero mean (ζ of a step is drawn after x(t+δt) is
      known) but noise ∝ 1/√δt.

    Without ``dpd_vv`` (or with γ = 0) both forms are the conservative one.
    Results: ``pressure`` (tr P/3), ``p_xx``, ``p_yy``, ``p_zz``, with ``normal``
    the surface tension of a slab with two interfaces normal to that axis (4.15),

        σ = ½ L_n ⟨P_nn − ½ (P_t1 + P_t2)⟩   [k_BT/r_c²],

    the same for the other form, the components of the difference
    (``virial_dissipative_nn``, ``virial_random_nn``, ``kinetic_drift_minus_step_nn``
    /V) and ``surface_tension_drift`` (second half minus first half).
    """

    name = "pressure_tensor"
    requires = frozenset({"velocities", "virial"})

    def __init__(self, every=10, normal: str | None = None, skip: int = 0, virial: str = "conservative", name=None):
        super().__init__(every, name)
        if normal is not None and normal not in AXES:
            raise ValidationError(f"pressure_tensor: normal must be x, y or z, got {normal!r}")
        if virial not in VIRIALS:
            raise ValidationError(f"pressure_tensor: virial must be one of {VIRIALS}, got {virial!r}")
        self.normal = normal
        self.skip = int(skip)
        self.virial = virial

    def setup(self, sim):
        self.volume = sim.system.box.volume
        self.lengths = sim.system.box.lengths.copy()
        self.units = {"p": "k_BT/r_c^3"}
        self.thermo = _uses_dpd_thermostat(sim)
        self.requires = frozenset(
            {"velocities", "virial"}
            | ({"mdpd_dissipative_virial", "mdpd_random_virial", "dpd_drift_kinetic"} if self.thermo else set())
        )

    def context(self):
        """What :meth:`results` reads besides the samples (rebuilds it from stored data)."""
        return {
            **super().context(),
            "normal": self.normal,
            "skip": self.skip,
            "virial": self.virial,
            "volume": self.volume,
            "lengths": self.lengths.tolist(),
            "thermo": self.thermo,
        }

    def restore_context(self, ctx):
        super().restore_context(ctx)
        self.normal, self.skip, self.virial = ctx["normal"], int(ctx["skip"]), ctx["virial"]
        self.volume, self.lengths, self.thermo = ctx["volume"], np.asarray(ctx["lengths"], float), ctx["thermo"]

    def _aniso(self, P6):
        n = AXES[self.normal]
        t = [a for a in range(3) if a != n]
        return float(P6[_sym(n, n)] - 0.5 * (P6[_sym(t[0], t[0])] + P6[_sym(t[1], t[1])]))

    def sample(self, st):
        v = np.asarray(st.velocities)
        K = np.einsum("i,ia,ib->ab", st.masses, v, v)
        idx = ([0, 0, 0, 1, 1, 2], [0, 1, 2, 1, 2, 2])
        Pc = ((K + st.virial) / self.volume)[idx]
        if self.thermo:
            wd = st.extra["mdpd_dissipative_virial"].sum(0) / self.volume
            wr = st.extra["mdpd_random_virial"].sum(0) / self.volume
            kd = st.extra["dpd_drift_kinetic"].sum(0) / self.volume - K[idx] / self.volume
        else:
            wd = wr = kd = np.zeros(6)
        Pa = Pc + wd + wr + kd
        P = Pc if self.virial == "conservative" else Pa
        Po = Pa if self.virial == "conservative" else Pc
        row = {"p": P, "pressure": float(P[_DIAG].sum()) / 3.0, "p_other": Po, "w_d": wd, "w_r": wr, "k_d": kd}
        if self.normal is not None:
            row["anisotropy"] = self._aniso(P)
            row["anisotropy_other"] = self._aniso(Po)
        return row

    def results(self):
        if len(self.steps) - self.skip < 2:
            return {}
        sl = slice(self.skip, None)
        other = "all" if self.virial == "conservative" else "conservative"
        p = self.array("p")[sl]
        po = self.array("p_other")[sl]
        note = f"virial: {self.virial}" + ("" if self.thermo else " (no DPD thermostat: both forms agree)")
        out = {
            "pressure": Result(*block_average(self.array("pressure")[sl]), "k_BT/r_c^3", f"tr P / 3, {note}"),
            f"pressure_{other}": Result(*block_average(po[:, _DIAG].mean(1)), "k_BT/r_c^3", f"virial: {other}"),
        }
        for k, c in (("p_xx", 0), ("p_yy", 3), ("p_zz", 5)):
            out[k] = Result(*block_average(p[:, c]), "k_BT/r_c^3", note)
            out[f"{k}_{other}"] = Result(*block_average(po[:, c]), "k_BT/r_c^3", f"virial: {other}")
        if self.normal is not None:
            n = AXES[self.normal]
            c = _sym(n, n)
            for key, lab in (
                ("w_d", "virial_dissipative"),
                ("w_r", "virial_random"),
                ("k_d", "kinetic_drift_minus_step"),
            ):
                out[f"{lab}_{self.normal * 2}"] = Result(
                    *block_average(self.array(key)[sl][:, c]), "k_BT/r_c^3", "part of p_nn(all) - p_nn(conservative)"
                )
            L = self.lengths[n]
            m, e = block_average(self.array("anisotropy")[sl])
            out["surface_tension"] = Result(
                0.5 * L * m, 0.5 * L * e, "k_BT/r_c^2", f"virial anisotropy, two interfaces (4.15); {note}"
            )
            m, e = block_average(self.array("anisotropy_other")[sl])
            out[f"surface_tension_{other}"] = Result(
                0.5 * L * m, 0.5 * L * e, "k_BT/r_c^2", f"virial anisotropy (4.15); virial: {other}"
            )
            out["surface_tension_drift"] = drift_result(
                0.5 * L * self.array("anisotropy")[sl], "k_BT/r_c^2", "surface tension"
            )
        return out


class Profile(Observable):
    """Profiles along ``axis`` in ``bins`` slabs: number density [r_c⁻³],
    mean velocity along ``flow_axis`` [r_c/τ], temperature from the velocity
    fluctuations about each bin's mean [k_BT], and (``pressure=True``, needs
    the terms' ``per_particle_virial``) the pressure tensor profile
    p_ab(z) = Σ_{i∈bin}(m v_a v_b + w_i,ab)/V_bin with each pair's virial
    split half and half between its particles (the integral over z is exact;
    the local shape is the per-particle approximation of Irving–Kirkwood).
    ``center=True`` shifts each sample so that the centre of mass along the
    axis (circular mean) sits at L/2 (for drifting slabs). ``group``: profile
    of that group only (e.g. ``liquid`` between walls; default all particles). ``window``
    = (axis, lo, hi): only particles with lo ≤ that coordinate < hi [r_c], each bin's
    volume the window's (e.g. the bulk of a liquid column between walls, away from
    them). ``virial`` as in :class:`PressureTensor` (``"all"``: thermostat pair
    virials and the drift kinetic tensor per particle).

    Results (prefix = observable name): ``<name>_z``, ``<name>_density``,
    ``<name>_velocity``, ``<name>_temperature``, ``<name>_p_normal``,
    ``<name>_p_tangential`` (arrays, with per-bin errors) and, with pressure,
    ``<name>_surface_tension`` = ½ ∫ (p_N − p_T) dz.
    """

    name = "profile"

    def __init__(
        self,
        every=10,
        axis="z",
        bins=50,
        flow_axis="x",
        pressure=False,
        center=False,
        skip=0,
        virial="conservative",
        group=None,
        window=None,
        name=None,
    ):
        super().__init__(every, name)
        self.group = group
        self.window = None if window is None else self.check_window(window, axis)
        if virial not in VIRIALS:
            raise ValidationError(f"profile: virial must be one of {VIRIALS}, got {virial!r}")
        self.virial = virial
        if axis not in AXES or flow_axis not in AXES:
            raise ValidationError(f"profile: axis and flow_axis must be x, y or z, got {axis!r}, {flow_axis!r}")
        if int(bins) < 1:
            raise ValidationError(f"profile: bins must be >= 1, got {bins}")
        self.axis, self.flow_axis, self.bins = AXES[axis], AXES[flow_axis], int(bins)
        self.pressure, self.center, self.skip = bool(pressure), bool(center), int(skip)
        self.requires = frozenset({"positions", "velocities"} | ({"per_particle_virial"} if pressure else set()))

    @staticmethod
    def check_window(window, axis):
        """(axis index, lo, hi) of a window across the profile's axis, checked."""
        wax, lo, hi = window
        if wax not in AXES or AXES[wax] == AXES[axis] or not float(hi) > float(lo):
            raise ValidationError(
                f"profile: window must be (axis other than {axis!r}, lo, hi) with hi > lo, got {window!r}"
            )
        return AXES[wax], float(lo), float(hi)

    def setup(self, sim):
        self.full = self.pressure and self.virial == "all" and _uses_dpd_thermostat(sim)
        if self.full:
            self.requires = self.requires | {"mdpd_dissipative_virial", "mdpd_random_virial", "dpd_drift_kinetic"}
        box = sim.system.box
        self.idx = None if self.group is None else sim.system.group(self.group)
        self.L = float(box.lengths[self.axis])
        self.area = float(box.volume / self.L)
        if self.window is not None:
            wax, lo, hi = self.window
            if lo < 0 or hi > box.lengths[wax]:
                raise ValidationError(f"profile: window {lo:g}..{hi:g} leaves the box (0..{box.lengths[wax]:g})")
            self.area *= (hi - lo) / float(box.lengths[wax])
        self.dz = self.L / self.bins
        self.vbin = self.area * self.dz
        self.z = (np.arange(self.bins) + 0.5) * self.dz

    def context(self):
        """The binning and options (rebuilds the profile from stored data)."""
        return {
            **super().context(),
            "axis": self.axis,
            "flow_axis": self.flow_axis,
            "bins": self.bins,
            "pressure": self.pressure,
            "center": self.center,
            "skip": self.skip,
            "virial": self.virial,
            "group": self.group,
            "window": None if self.window is None else list(self.window),
            "L": self.L,
            "area": self.area,
        }

    def restore_context(self, ctx):
        super().restore_context(ctx)
        self.axis, self.flow_axis, self.bins = int(ctx["axis"]), int(ctx["flow_axis"]), int(ctx["bins"])
        self.pressure, self.center, self.skip = bool(ctx["pressure"]), bool(ctx["center"]), int(ctx["skip"])
        self.virial, self.group, self.L, self.area = ctx["virial"], ctx["group"], ctx["L"], ctx["area"]
        w = ctx.get("window")
        self.window = None if w is None else (int(w[0]), float(w[1]), float(w[2]))
        self.dz = self.L / self.bins
        self.vbin = self.area * self.dz
        self.z = (np.arange(self.bins) + 0.5) * self.dz

    def sample(self, st):
        sel = slice(None) if self.idx is None else self.idx
        if self.window is not None:
            wax, lo, hi = self.window
            idx = np.arange(st.positions.shape[0]) if self.idx is None else np.asarray(self.idx)
            w = np.asarray(st.positions[idx, wax], float)
            sel = idx[(w >= lo) & (w < hi)]
        x = np.asarray(st.positions[sel, self.axis], float) % self.L
        if self.center:
            th = 2 * np.pi * x / self.L
            c = (np.arctan2(-np.sin(th).mean(), -np.cos(th).mean()) + np.pi) * self.L / (2 * np.pi)
            x = (x - c + 0.5 * self.L) % self.L
        b = np.minimum((x / self.dz).astype(np.int64), self.bins - 1)
        m = st.masses[sel]
        v = np.asarray(st.velocities)[sel]
        cnt = np.bincount(b, minlength=self.bins).astype(float)
        mass = np.bincount(b, weights=m, minlength=self.bins)
        safe = np.where(mass > 0, mass, 1.0)
        vmean = np.stack([np.bincount(b, weights=m * v[:, a], minlength=self.bins) / safe for a in range(3)], 1)
        dv = v - vmean[b]
        ke2 = np.bincount(b, weights=m * (dv**2).sum(1), minlength=self.bins)
        dof = np.maximum(3 * (cnt - 1), 1)
        row = {
            "density": cnt / self.vbin,
            "velocity": vmean[:, self.flow_axis],
            "temperature": np.where(cnt > 1, ke2 / dof, np.nan),
        }
        if self.pressure:
            w = np.asarray(st.extra["per_particle_virial"])[sel]
            n = self.axis
            t = [a for a in range(3) if a != n]
            kin = np.stack(
                [
                    m * v[:, 0] ** 2,
                    m * v[:, 0] * v[:, 1],
                    m * v[:, 0] * v[:, 2],
                    m * v[:, 1] ** 2,
                    m * v[:, 1] * v[:, 2],
                    m * v[:, 2] ** 2,
                ],
                1,
            )
            if self.full:
                w = w + st.extra["mdpd_dissipative_virial"][sel] + st.extra["mdpd_random_virial"][sel]
                kin = st.extra["dpd_drift_kinetic"][sel]
            tot = kin + w
            pn = np.bincount(b, weights=tot[:, _sym(n, n)], minlength=self.bins) / self.vbin
            pt = 0.5 * sum(np.bincount(b, weights=tot[:, _sym(a, a)], minlength=self.bins) for a in t) / self.vbin
            row["p_normal"] = pn
            row["p_tangential"] = pt
            row["surface_tension"] = 0.5 * float(((pn - pt) * self.dz).sum())
        return row

    def _mean_err(self, key):
        a = self.array(key)[self.skip :]
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            mean = np.nanmean(a, axis=0)
        err = np.array(
            [
                block_average(a[:, k][np.isfinite(a[:, k])])[1] if np.isfinite(a[:, k]).sum() > 1 else np.nan
                for k in range(a.shape[1])
            ]
        )
        return mean, err

    def results(self):
        if len(self.steps) - self.skip < 2:
            return {}
        nm = self.name
        out = {f"{nm}_z": Result(self.z, None, "r_c")}
        for key, unit in (
            ("density", "r_c^-3"),
            ("velocity", "r_c/tau"),
            ("temperature", "k_BT"),
            ("p_normal", "k_BT/r_c^3"),
            ("p_tangential", "k_BT/r_c^3"),
        ):
            if key in self.series:
                m, e = self._mean_err(key)
                out[f"{nm}_{key}"] = Result(m, e, unit)
        if "surface_tension" in self.series:
            out[f"{nm}_surface_tension"] = Result(
                *block_average(self.array("surface_tension")[self.skip :]),
                "k_BT/r_c^2",
                "½ ∫ (p_N − p_T) dz from the binned pressure tensor",
            )
        return out


def fit_parabola(z, v, err=None):
    """Least-squares v = c0 + c1 z + c2 z²; returns (coefficients, covariance)."""
    z = np.asarray(z, float)
    v = np.asarray(v, float)
    X = np.vstack([np.ones_like(z), z, z * z]).T
    wts = None if err is None else 1.0 / np.maximum(np.asarray(err, float), 1e-300) ** 2
    if wts is None:
        coef, *_ = np.linalg.lstsq(X, v, rcond=None)
        res = v - X @ coef
        s2 = float(res @ res) / max(len(z) - 3, 1)
        cov = s2 * np.linalg.inv(X.T @ X)
    else:
        Xw = X * np.sqrt(wts)[:, None]
        coef, *_ = np.linalg.lstsq(Xw, v * np.sqrt(wts), rcond=None)
        cov = np.linalg.inv(Xw.T @ Xw)
    return coef, cov


def single_mdpd_term(sim, what: str):
    """(parameters, A) of the one ``mdpd`` term of a one-type system; the
    observables that recompute MDPD pair quantities need exactly that."""
    terms = [t for t in sim.forcefield.terms if t.kind == "mdpd"]
    if len(terms) != 1 or sim.system.n_types != 1:
        raise ValidationError(f"{what}: needs exactly one 'mdpd' term and one particle type")
    rt = [r for r in sim.forcefield.resolve(sim.system) if r.kind == "mdpd"][0]
    return dict(rt.params), float(rt.pair_tables["A"][0, 0])


class IKProfile(Observable):
    """Irving–Kirkwood pressure profile along ``axis`` (4.15) for a one-type
    ``mdpd`` fluid: each pair's virial spread along the segment joining the
    particles, kinetic part per particle. Both forms of :class:`PressureTensor`:
    conservative (F_C, kinetic m v⊗v at t+δt) and, under ``dpd_vv``, all (F_C +
    F_D + F_R of the step, recomputed pair by pair with the step's predicted
    velocities and keyed noise, and the drift kinetic tensor). In the ``all``
    form p_N(z) is the momentum flux of the discrete dynamics through the plane
    z: flat, at every δt; in the conservative form flat up to the thermostat's
    O(δt) offset inside the liquid. σ = ½ ∫ (p_N − p_T) dz.

    Results: ``ik_z``, ``ik_p_normal``, ``ik_p_tangential``, ``ik_surface_tension``
    (``virial`` form) and the same with the suffix of the other form.
    Needs the term's densities (``mdpd_density``), provided by the ``mdpd`` term.
    """

    name = "ik"

    def __init__(self, every=10, axis="z", bins=50, skip=0, virial="conservative", name=None):
        super().__init__(every, name)
        if virial not in VIRIALS:
            raise ValidationError(f"ik profile: virial must be one of {VIRIALS}, got {virial!r}")
        self.axis, self.bins, self.skip, self.virial = AXES[axis], int(bins), int(skip), virial
        self.requires = frozenset({"positions", "velocities", "mdpd_density"})

    def setup(self, sim):
        self.p, self.A = single_mdpd_term(sim, "ik profile")
        self.thermo = _uses_dpd_thermostat(sim)
        if self.thermo:
            self.requires = self.requires | {"dpd_step_thermostat", "dpd_drift_kinetic"}
        box = sim.system.box
        self.lengths, self.periodic = box.lengths.copy(), box.periodic.copy()
        L = float(self.lengths[self.axis])
        self.dz = L / self.bins
        self.vbin = box.volume / self.bins
        self.z = (np.arange(self.bins) + 0.5) * self.dz

    def context(self):
        """The binning and form (rebuilds the profile from stored data)."""
        return {
            **super().context(),
            "axis": self.axis,
            "bins": self.bins,
            "skip": self.skip,
            "virial": self.virial,
            "thermo": self.thermo,
            "lengths": self.lengths.tolist(),
            "periodic": self.periodic.tolist(),
        }

    def restore_context(self, ctx):
        super().restore_context(ctx)
        self.axis, self.bins, self.skip, self.virial = (
            int(ctx["axis"]),
            int(ctx["bins"]),
            int(ctx["skip"]),
            ctx["virial"],
        )
        self.thermo = ctx["thermo"]
        self.lengths, self.periodic = np.asarray(ctx["lengths"], float), np.asarray(ctx["periodic"], bool)
        self.dz = float(self.lengths[self.axis]) / self.bins
        self.vbin = float(np.prod(self.lengths)) / self.bins
        self.z = (np.arange(self.bins) + 0.5) * self.dz

    def sample(self, st):
        from frame.api import build_verlet_list

        from . import kernels as K

        pos = np.ascontiguousarray(st.positions)
        start, nbrs = build_verlet_list(pos, self.lengths, self.periodic, float(self.p["r_c"]))
        pn = np.zeros(self.bins)
        pt = np.zeros(self.bins)
        pn_t = np.zeros(self.bins)
        pt_t = np.zeros(self.bins)
        th = st.extra.get("dpd_step_thermostat") if self.thermo else None
        on = bool(th is not None and th["valid"])
        vp = np.ascontiguousarray(th["vpred"]) if on else np.zeros((1, 3))
        K.ik_profile(
            pos,
            np.ascontiguousarray(st.extra["mdpd_density"]),
            self.lengths,
            self.periodic,
            start,
            nbrs,
            self.axis,
            self.bins,
            self.A,
            float(self.p["B"]),
            float(self.p["r_c"]),
            float(self.p["r_d"]),
            K.WARREN if self.p["kernel"] == "warren" else K.LUCY,
            self.p["force_weight"] == "lammps",
            on,
            vp,
            th["gamma"] if on else 0.0,
            th["sigma_dt"] if on else 0.0,
            th["seed"] if on else 0,
            int(th["step"]) if on else 0,
            bool(th["gaussian"]) if on else True,
            pn,
            pt,
            pn_t,
            pt_t,
        )
        L = self.lengths[self.axis]
        x = pos[:, self.axis] % L
        b = np.minimum((x / self.dz).astype(np.int64), self.bins - 1)
        a = self.axis
        t = [c for c in range(3) if c != a]
        v = np.asarray(st.velocities)
        m = np.asarray(st.masses)
        kn = np.bincount(b, weights=m * v[:, a] ** 2, minlength=self.bins)
        kt = 0.5 * np.bincount(b, weights=m * (v[:, t[0]] ** 2 + v[:, t[1]] ** 2), minlength=self.bins)
        row = {"p_normal": (pn + kn) / self.vbin, "p_tangential": (pt + kt) / self.vbin}
        if self.thermo and th is not None and th.get("unavailable"):
            # the backend cannot recompute the step's F_D and F_R pair by pair (LAMMPS'
            # own noise): the 'all' form is not available, rather than wrong
            row["p_normal_all"] = np.full(self.bins, np.nan)
            row["p_tangential_all"] = np.full(self.bins, np.nan)
        elif self.thermo:
            kd = np.asarray(st.extra["dpd_drift_kinetic"])
            kn2 = np.bincount(b, weights=kd[:, _sym(a, a)], minlength=self.bins)
            kt2 = 0.5 * np.bincount(b, weights=kd[:, _sym(t[0], t[0])] + kd[:, _sym(t[1], t[1])], minlength=self.bins)
            row["p_normal_all"] = (pn + pn_t + kn2) / self.vbin
            row["p_tangential_all"] = (pt + pt_t + kt2) / self.vbin
        else:
            row["p_normal_all"] = row["p_normal"]
            row["p_tangential_all"] = row["p_tangential"]
        for sfx in ("", "_all"):
            row["surface_tension" + sfx] = 0.5 * float(
                ((row["p_normal" + sfx] - row["p_tangential" + sfx]) * self.dz).sum()
            )
        return row

    def results(self):
        if len(self.steps) - self.skip < 2:
            return {}
        out = {"ik_z": Result(self.z, None, "r_c")}
        # (result suffix, series suffix): the chosen form under the plain names
        forms = (("", "_all"), ("_conservative", "")) if self.virial == "all" else (("", ""), ("_all", "_all"))
        for rs, ss in forms:
            for key in ("p_normal", "p_tangential"):
                a = self.array(key + ss)[self.skip :]
                err = np.array([block_average(a[:, k])[1] for k in range(a.shape[1])])
                out[f"ik_{key}{rs}"] = Result(a.mean(0), err, "k_BT/r_c^3")
            form = "all" if ss else "conservative"
            out[f"ik_surface_tension{rs}"] = Result(
                *block_average(self.array("surface_tension" + ss)[self.skip :]),
                "k_BT/r_c^2",
                f"Irving-Kirkwood profile, virial: {form}",
            )
        return out


class TestArea(Observable):
    __test__ = False  # not a pytest class
    """Surface tension by the test-area (energy) route (Gloor, Jackson, Blas, de
    Miguel 2005) for a slab with two interfaces normal to ``normal``: each
    sample scales the configuration affinely at constant volume, tangential
    edges by √(1 ± ε), the normal edge by 1/(1 ± ε), so that the interfacial
    area changes by ΔA = ±2 ε L_t1 L_t2 (two interfaces), and records the energy
    change ΔU± (energies only: an independent route from the virial). Then

        σ± = −(k_BT/ΔA±) ln ⟨exp(−ΔU±/k_BT)⟩,   σ = ½ (σ₊ + σ₋)

    (the two signs cancel the O(ε) term). Errors by blocks of the exponential
    averages. One ``mdpd`` term with one type; k_BT = ``kT``.
    Results: ``test_area_surface_tension`` (and ``_plus``, ``_minus``).
    """

    name = "test_area"

    def __init__(self, every=50, normal="z", eps=5e-4, kT=1.0, skip=0, name=None):
        super().__init__(every, name)
        if normal not in AXES:
            raise ValidationError(f"test_area: normal must be x, y or z, got {normal!r}")
        if not (0 < eps < 0.1):
            raise ValidationError(f"test_area: eps must be in (0, 0.1), got {eps}")
        self.n, self.eps, self.kT, self.skip = AXES[normal], float(eps), float(kT), int(skip)
        self.requires = frozenset({"positions"})

    def setup(self, sim):
        self.p, self.A = single_mdpd_term(sim, "test_area")
        box = sim.system.box
        self.lengths, self.periodic = box.lengths.copy(), box.periodic.copy()
        t = [a for a in range(3) if a != self.n]
        self.area = float(self.lengths[t[0]] * self.lengths[t[1]])

    def context(self):
        """What :meth:`results` reads besides the samples (rebuilds it from stored data)."""
        return {**super().context(), "n": self.n, "eps": self.eps, "kT": self.kT, "skip": self.skip, "area": self.area}

    def restore_context(self, ctx):
        super().restore_context(ctx)
        self.n, self.eps, self.kT, self.skip = int(ctx["n"]), float(ctx["eps"]), float(ctx["kT"]), int(ctx["skip"])
        self.area = float(ctx["area"])

    def scale(self, e):
        """Edge scale factors for a relative area change ``e``."""
        S = np.full(3, np.sqrt(1.0 + e))
        S[self.n] = 1.0 / (1.0 + e)
        return S

    def energy(self, pos, lengths):
        from frame.api import build_verlet_list

        from . import kernels as K

        p = self.p
        cut = float(max(p["r_c"], p["r_d"]))
        start, nbrs = build_verlet_list(pos, lengths, self.periodic, cut)
        return float(
            K.energy_full_list(
                pos,
                lengths,
                self.periodic,
                start,
                nbrs,
                self.A,
                float(p["B"]),
                float(p["r_c"]),
                float(p["r_d"]),
                K.WARREN if p["kernel"] == "warren" else K.LUCY,
            )
        )

    def delta_u(self, positions):
        """(ΔU₊, ΔU₋) of the configuration (wrapped into the box first)."""
        pos = np.ascontiguousarray(np.asarray(positions, float) % self.lengths)
        u0 = self.energy(pos, self.lengths)
        out = []
        for e in (self.eps, -self.eps):
            S = self.scale(e)
            out.append(self.energy(np.ascontiguousarray(pos * S), self.lengths * S) - u0)
        return out

    def sample(self, st):
        up, um = self.delta_u(st.positions)
        return {"du_plus": up, "du_minus": um}

    def results(self):
        if len(self.steps) - self.skip < 4:
            return {}
        out = {}
        sig = {}
        for key, e in (("plus", self.eps), ("minus", -self.eps)):
            du = self.array(f"du_{key}")[self.skip :]
            dA = 2.0 * e * self.area
            c = float(np.min(du))  # shift for a stable exponential average
            x = np.exp(-(du - c) / self.kT)
            m, err = block_average(x)
            val = -(self.kT / dA) * (np.log(m) - c / self.kT)
            sig[key] = (val, abs(self.kT / dA) * err / m)
            out[f"test_area_surface_tension_{key}"] = Result(
                float(val), float(sig[key][1]), "k_BT/r_c^2", f"test-area route, dA/A = {2 * e:+g} (two interfaces)"
            )
        # the ± estimates are strongly anti-correlated through <dU>: error from the blocked ½(σ+ + σ−) series
        # to first order, ½(ΔU₊/ΔA₊ + ΔU₋/ΔA₋) per sample
        lin = (
            0.5
            * (self.array("du_plus")[self.skip :] - self.array("du_minus")[self.skip :])
            / (2 * self.eps * self.area)
        )
        out["test_area_surface_tension"] = Result(
            0.5 * (sig["plus"][0] + sig["minus"][0]),
            float(block_average(lin)[1]),
            "k_BT/r_c^2",
            "test-area (energy) route, ½(σ₊ + σ₋)",
        )
        return out


class DensityMap(Observable):
    """Time-averaged number density of a group on a 2-D grid [r_c⁻³]: bins along
    ``axes[0]`` × ``axes[1]``, averaged over the third axis, accumulated in
    blocks of ``block`` samples (block maps give the errors of anything derived
    from the map, e.g. a meniscus' circle fit). Each sample's row holds the
    group's centre along ``axes[0]`` and, with ``region`` = (lo, hi) along
    ``axes[0]``, the number of group particles inside it (a leak check: liquid
    inside a piston).

    Results: ``<name>_x``, ``<name>_z`` (bin centres), ``<name>_density`` (the
    mean map, rows along ``axes[1]``)."""

    name = "density_map"

    def __init__(
        self,
        every=10,
        axes=("x", "z"),
        bins=(40, 40),
        group=None,
        block=50,
        region=None,
        skip=0,
        velocities=False,
        name=None,
    ):
        super().__init__(every, name)
        self.velocities = bool(velocities)
        self.vmaps: list[np.ndarray] = []
        self._vacc = None
        if len(axes) != 2 or any(a not in AXES for a in axes) or axes[0] == axes[1]:
            raise ValidationError(f"density map: axes must be two different of x, y, z, got {axes!r}")
        self.ax = (AXES[axes[0]], AXES[axes[1]])
        self.bins = (int(bins[0]), int(bins[1]))
        if min(self.bins) < 1 or int(block) < 1:
            raise ValidationError("density map: bins and block must be >= 1")
        self.group, self.block, self.region, self.skip = group, int(block), region, int(skip)
        self.requires = frozenset({"positions", "velocities"} if self.velocities else {"positions"})
        self.maps: list[np.ndarray] = []
        self._acc = None
        self._n = 0

    def setup(self, sim):
        box = sim.system.box
        self.idx = None if self.group is None else sim.system.group(self.group)
        self.L = (float(box.lengths[self.ax[0]]), float(box.lengths[self.ax[1]]))
        third = [a for a in range(3) if a not in self.ax][0]
        self.vbin = self.L[0] / self.bins[0] * self.L[1] / self.bins[1] * float(box.lengths[third])
        if self._acc is None:
            self._acc = np.zeros((self.bins[1], self.bins[0]))
        if self.velocities and self._vacc is None:
            self._vacc = np.zeros((2, self.bins[1], self.bins[0]))

    def context(self):
        """The grid, blocking and options (rebuilds the map from stored data)."""
        return {
            **super().context(),
            "ax": list(self.ax),
            "bins": list(self.bins),
            "group": self.group,
            "block": self.block,
            "region": None if self.region is None else [float(r) for r in self.region],
            "skip": self.skip,
            "velocities": self.velocities,
            "L": list(self.L),
            "vbin": self.vbin,
        }

    def restore_context(self, ctx):
        super().restore_context(ctx)
        self.ax, self.bins = tuple(int(a) for a in ctx["ax"]), tuple(int(b) for b in ctx["bins"])
        self.group, self.block, self.skip = ctx["group"], int(ctx["block"]), int(ctx["skip"])
        self.region = None if ctx["region"] is None else tuple(ctx["region"])
        self.velocities = bool(ctx["velocities"])
        self.L, self.vbin = tuple(float(v) for v in ctx["L"]), float(ctx["vbin"])
        self.requires = frozenset({"positions", "velocities"} if self.velocities else {"positions"})
        self.maps, self.vmaps, self._acc, self._vacc, self._n = [], [], None, None, 0

    def sample(self, st):
        sel = slice(None) if self.idx is None else self.idx
        p = np.asarray(st.positions)[sel]
        u = np.clip(p[:, self.ax[0]] % self.L[0] / self.L[0] * self.bins[0], 0, self.bins[0] - 1).astype(np.int64)
        w = np.clip(p[:, self.ax[1]] / self.L[1] * self.bins[1], 0, self.bins[1] - 1).astype(np.int64)
        if len(self.steps) >= self.skip:
            cell = w * self.bins[0] + u
            nb = self.bins[0] * self.bins[1]
            self._acc += np.bincount(cell, minlength=nb).reshape(self.bins[1], self.bins[0])
            if self.velocities:
                v = np.asarray(st.velocities)[sel]
                for k, a in enumerate(self.ax):
                    self._vacc[k] += np.bincount(cell, weights=v[:, a], minlength=nb).reshape(
                        self.bins[1], self.bins[0]
                    )
            self._n += 1
            if self._n == self.block:
                self.maps.append(self._acc / (self._n * self.vbin))
                if self.velocities:
                    self.vmaps.append(self._vacc / np.where(self._acc > 0, self._acc, np.nan))
                    self._vacc[:] = 0.0
                self._acc[:] = 0.0
                self._n = 0
        row = {"centre": float(p[:, self.ax[0]].mean())}
        if self.region is not None:
            x = p[:, self.ax[0]]
            row["in_region"] = int(np.count_nonzero((x >= self.region[0]) & (x < self.region[1])))
        return row

    def block_maps(self) -> np.ndarray:
        """(blocks, bins[1], bins[0]) completed block maps [r_c⁻³]."""
        return np.asarray(self.maps)

    def velocity_map(self) -> np.ndarray:
        """(2, bins[1], bins[0]) mean velocity along ``axes[0]``, ``axes[1]`` per bin
        [length/time] (count-weighted over the blocks; NaN where no particle came)."""
        if not self.vmaps:
            raise ValidationError("density map: no velocity blocks (velocities=False or no block completed)")
        n = np.asarray(self.maps)[:, None]
        v = np.nan_to_num(np.asarray(self.vmaps)) * n
        tot = n.sum(0)
        return v.sum(0) / np.where(tot > 0, tot, np.nan)

    def results(self):
        if not self.maps:
            return {}
        nm = self.name
        x = (np.arange(self.bins[0]) + 0.5) * self.L[0] / self.bins[0]
        z = (np.arange(self.bins[1]) + 0.5) * self.L[1] / self.bins[1]
        m = self.block_maps()
        err = m.std(0, ddof=1) / np.sqrt(len(m)) if len(m) > 1 else np.full(m.shape[1:], np.nan)
        return {
            f"{nm}_x": Result(x, None, "r_c"),
            f"{nm}_z": Result(z, None, "r_c"),
            f"{nm}_density": Result(m.mean(0), err, "r_c^-3", f"mean of {len(m)} block maps"),
        }

    def get_state(self):
        d = super().get_state()
        d["maps"] = np.asarray(self.maps) if self.maps else np.zeros((0, self.bins[1], self.bins[0]))
        d["acc"] = self._acc if self._acc is not None else np.zeros((self.bins[1], self.bins[0]))
        d["acc_n"] = np.asarray(self._n)
        if self.velocities:
            d["vmaps"] = np.asarray(self.vmaps) if self.vmaps else np.zeros((0, 2, self.bins[1], self.bins[0]))
            d["vacc"] = self._vacc if self._vacc is not None else np.zeros((2, self.bins[1], self.bins[0]))
        return d

    def set_state(self, d):
        super().set_state({k: v for k, v in d.items() if k not in ("maps", "acc", "acc_n", "vmaps", "vacc")})
        self.maps = list(np.asarray(d.get("maps", [])))
        self.vmaps = list(np.asarray(d.get("vmaps", [])))
        self._vacc = np.array(d["vacc"], float) if "vacc" in d else None
        self._acc = np.array(d["acc"], float) if "acc" in d else None
        self._n = int(d.get("acc_n", 0))
