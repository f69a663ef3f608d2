"""Observables: declare what they need (``requires``), when they sample (a
trigger), and produce typed results with units and block-averaged errors.

The run loop gathers the union of ``requires`` of all due observables and
fetches it from the engine once per step (as OpenMM reporters do).

Example
-------
>>> import frame
>>> thermo = frame.Thermo(every=100, pressure=True)
>>> sorted(thermo.requires)
['energy', 'velocities', 'virial']
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ValidationError


# ------------------------------------------------------------------ results
@dataclass
class Result:
    """A scalar or array result: value, error (one standard error, or None), unit."""

    value: object
    error: object = None
    unit: str = ""
    doc: str = ""

    def __getitem__(self, k):  # result["value"] style access
        return getattr(self, k)

    def to_dict(self) -> dict:
        def conv(x):
            if x is None:
                return None
            a = np.asarray(x)
            return a.item() if a.ndim == 0 else a.tolist()

        return {
            "value": conv(self.value),
            "error": conv(self.error),
            "unit": self.unit,
            **({"doc": self.doc} if self.doc else {}),
        }

    def __repr__(self):
        if np.ndim(self.value) == 0 and self.error is not None:
            return f"Result({self.value:.6g} ± {self.error:.2g} {self.unit})"
        return f"Result({self.value!r} {self.unit})"


def block_average(x, min_blocks: int = 8) -> tuple[float, float]:
    """Mean and its standard error by the Flyvbjerg–Petersen blocking method.

    The series is repeatedly halved by averaging neighbours; the error
    estimate at each level is sqrt(var/(n-1)). The first level whose
    estimate agrees with the next within its own uncertainty (the plateau)
    is returned; if none, the largest estimate with at least ``min_blocks``
    blocks (conservative).
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    n = len(x)
    if n == 0:
        raise ValidationError("block_average of an empty series")
    mean = float(x.mean())
    if n < 2:
        return mean, float("nan")
    errs, uncs = [], []
    y = x.copy()
    while len(y) >= min_blocks:
        m = len(y)
        e = float(np.sqrt(y.var() / (m - 1)))
        errs.append(e)
        uncs.append(e / np.sqrt(2.0 * (m - 1)))
        y = 0.5 * (y[: m // 2 * 2 : 2] + y[1 : m // 2 * 2 : 2])
    if not errs:
        return mean, float(np.sqrt(x.var() / (n - 1)))
    for k in range(len(errs) - 1):
        if abs(errs[k + 1] - errs[k]) < uncs[k] and errs[k + 1] <= errs[k] + uncs[k]:
            # plateau reached: use the larger of the two to be safe
            return mean, max(errs[k], errs[k + 1])
    return mean, max(errs)


# ------------------------------------------------------------------ triggers
@dataclass
class Periodic:
    """Due at steps ``start, start+period, ...``."""

    period: int
    start: int = 0

    def __post_init__(self):
        if int(self.period) < 1:
            raise ValidationError(f"trigger period must be >= 1, got {self.period}")

    def due(self, step: int) -> bool:
        return step >= self.start and (step - self.start) % self.period == 0

    def next(self, step: int) -> int:
        """The first due step strictly after ``step``."""
        if step < self.start:
            return self.start
        return self.start + ((step - self.start) // self.period + 1) * self.period


@dataclass
class At:
    """Due at the listed steps only."""

    steps: tuple

    def due(self, step):
        return step in self.steps

    def next(self, step):
        later = [s for s in self.steps if s > step]
        return min(later) if later else 2**62


def as_trigger(t):
    if isinstance(t, (Periodic, At)):
        return t
    if isinstance(t, int):
        return Periodic(t)
    if hasattr(t, "due") and hasattr(t, "next"):
        return t
    raise ValidationError(f"not a trigger: {t!r} (use an int period, frame.Periodic or frame.At)")


# --------------------------------------------------------------- observable
class Observable:
    """Base class. Subclasses set ``name``, ``requires`` and implement
    :meth:`sample` (returns a dict of arrays or scalars: one row of its time
    series, written to H5MD) and :meth:`results`.
    """

    name = "observable"
    requires: frozenset = frozenset()

    def __init__(self, every=1, name: str | None = None):
        self.trigger = as_trigger(every)
        if name:
            self.name = name
        self.series: dict[str, list] = {}
        self.steps: list[int] = []
        self.times: list[float] = []
        self.units: dict[str, str] = {}

    def setup(self, simulation) -> None:
        """Called once before the run with the Simulation (system, units...)."""

    def sample(self, state) -> dict:
        raise NotImplementedError

    def record(self, state) -> dict:
        row = self.sample(state)
        self.steps.append(state.step)
        self.times.append(state.time)
        for k, v in row.items():
            self.series.setdefault(k, []).append(v)
        return row

    def array(self, key: str) -> np.ndarray:
        return np.asarray(self.series.get(key, []))

    def results(self) -> dict[str, Result]:
        return {}

    # analysis from stored run data (frame.rundata): what results() needs besides the samples
    def context(self) -> dict:
        """The numbers and strings :meth:`results` needs besides the samples (set in
        :meth:`setup`): stored with the samples by :meth:`frame.RunData.add_observable`.
        Subclasses whose ``setup`` sets more extend it and :meth:`restore_context`."""
        return {"units": dict(self.units)}

    def restore_context(self, ctx: dict) -> None:
        """Set what :meth:`setup` would have set, from :meth:`context`'s dict."""
        self.units = dict(ctx.get("units", {}))

    @classmethod
    def from_data(cls, name: str, state: dict, context: dict) -> Observable:
        """The observable as it stood at the end of a run, rebuilt from stored data
        (no simulation): its samples from ``state`` (:meth:`get_state`'s dict) and
        its set-up from ``context``."""
        obs = cls.__new__(cls)
        Observable.__init__(obs, 1, name)
        obs.restore_context(context)
        obs.set_state(state)
        return obs

    # restart support: the samples so far
    def get_state(self) -> dict:
        d = {"steps": np.asarray(self.steps, dtype=np.int64), "times": np.asarray(self.times)}
        for k, v in self.series.items():
            d[f"series/{k}"] = np.asarray(v)
        return d

    def set_state(self, d: dict) -> None:
        self.steps = [int(s) for s in d.get("steps", [])]
        self.times = [float(t) for t in d.get("times", [])]
        self.series = {k[7:]: list(np.asarray(v)) for k, v in d.items() if k.startswith("series/")}


class Thermo(Observable):
    """Kinetic, potential and total energy [energy], temperature [energy/k_B]
    T = 2 E_kin / (k_B f) with f = 3 N_free − 3 (momentum conserved) unless
    given, and optionally the pressure p = (2 E_kin + tr W)/(3V) [energy/length^3]
    from the virial W = Σ_pairs r_ij ⊗ F_ij.

    Results: ``temperature``, ``potential_energy`` (per particle),
    ``pressure``, all block-averaged, and ``energy_drift``: slope of the total
    energy per particle per unit time from a least-squares fit [energy/time].
    """

    name = "thermo"

    def __init__(self, every=100, pressure: bool = False, dof: int | None = None, skip: int = 0, name=None):
        super().__init__(every, name)
        self.pressure = pressure
        self.dof = dof
        self.skip = skip
        self.requires = frozenset({"velocities", "energy"} | ({"virial"} if pressure else set()))

    def setup(self, sim):
        s = sim.system
        self.kB = s.unit_system.kB
        self.volume = s.box.volume
        self.n = s.n
        u = s.unit_system
        nfree = s.n if sim.integrator.fixed is None else s.n - len(s.group(sim.integrator.fixed))
        self.dof_eff = self.dof if self.dof is not None else max(1, 3 * nfree - (3 if s.box.periodic.all() else 0))
        self.time_unit = u.time
        self.units = {
            "kinetic_energy": u.energy,
            "potential_energy": u.energy,
            "total_energy": u.energy,
            "temperature": u.temperature,
            "pressure": f"{u.energy}/{u.length}^3",
        }

    def context(self):
        return {
            **super().context(),
            "kB": self.kB,
            "volume": self.volume,
            "n": self.n,
            "dof_eff": self.dof_eff,
            "time_unit": self.time_unit,
            "pressure": self.pressure,
            "skip": self.skip,
        }

    def restore_context(self, ctx):
        super().restore_context(ctx)
        for k in ("kB", "volume", "n", "dof_eff", "time_unit", "pressure", "skip"):
            setattr(self, k, ctx[k])
        self.dof = None

    def sample(self, st):
        ke = st.kinetic_energy
        row = {
            "kinetic_energy": ke,
            "potential_energy": st.potential_energy,
            "total_energy": ke + st.potential_energy,
            "temperature": 2 * ke / (self.kB * self.dof_eff),
        }
        if self.pressure:
            row["pressure"] = (2 * ke + np.trace(st.virial)) / (3 * self.volume)
        return row

    def results(self):
        out = {}
        if len(self.steps) < 2:
            return out
        sl = slice(self.skip, None)
        T = self.array("temperature")[sl]
        u = self.units
        if len(T) >= 2:
            out["temperature"] = Result(*block_average(T), u["temperature"])
            out["potential_energy"] = Result(
                *block_average(self.array("potential_energy")[sl] / self.n), u["potential_energy"], "per particle"
            )
            if self.pressure:
                out["pressure"] = Result(*block_average(self.array("pressure")[sl]), u["pressure"])
            t = np.asarray(self.times)[sl]
            e = self.array("total_energy")[sl] / self.n
            out["energy_drift"] = Result(
                *drift(t, e),
                f"{u['total_energy']}/{self.time_unit}",
                "slope of total energy per particle per unit time",
            )
            out["energy_fluctuation"] = Result(
                float(np.std(e)), None, u["total_energy"], "std of total energy per particle"
            )
        return out


def drift(t, y) -> tuple[float, float]:
    """Least-squares slope of y(t) and its standard error. Closed form on centred
    times (slope = Σ t_c y / Σ t_c², intercept = ȳ): the same solution as a
    least-squares solve, with no BLAS call, so a resumed run reproduces it to the
    bit whatever the BLAS threading."""
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    if len(t) < 3:
        return float("nan"), float("nan")
    tc = t - t.mean()
    stt = float((tc * tc).sum())
    slope = float((tc * y).sum()) / stt
    resid = y - (y.mean() + slope * tc)
    s2 = float((resid * resid).sum()) / (len(t) - 2)
    return slope, float(np.sqrt(s2 / stt))


class Momentum(Observable):
    """Total momentum vector Σ m v [mass length/time]."""

    name = "momentum"
    requires = frozenset({"velocities"})

    def sample(self, st):
        return {"momentum": (st.masses[:, None] * st.velocities).sum(axis=0)}

    def results(self):
        p = self.array("momentum")
        if len(p) == 0:
            return {}
        return {"max_momentum_change": Result(float(np.abs(p - p[0]).max()), None, "mass*length/time")}


class MSD(Observable):
    """Mean square displacement of the unwrapped positions from the first sample,
    and the self-diffusion coefficient from Einstein's relation

        D = lim_(t -> inf) <|r_i(t) - r_i(0)|^2> / (6 t)     [length^2/time]

    (``dims`` axes: 2 dims t in the denominator for a slab's lateral diffusion).
    The particles are split into ``groups`` interleaved sets; each set's MSD is
    its own series, D is the mean of the sets' slopes over the last ``fit``
    share of the samples (the diffusive regime, past the ballistic start) and
    its error the standard error over the sets (independent particles: no
    time correlation enters it). The centre of mass is removed per sample.
    Positions must come with their periodic images (every engine supplies them).

    Results: ``diffusion`` [length^2/time], ``msd_final`` [length^2].

    >>> import numpy as np
    >>> from frame import Box, System
    >>> from frame.backends.base import State
    >>> s = System(np.zeros((8, 3)), Box([5.0, 5.0, 5.0]))
    >>> m = MSD(every=1, groups=2)
    >>> m.setup_system(s)
    >>> speed = 2.0 * (np.arange(8) % 2)          # odd particles move along x, even ones rest
    >>> for k in range(5):
    ...     x = np.zeros((8, 3))
    ...     x[:, 0] = speed * k
    ...     st = State(k, float(k), s.box, s.masses, s.types, positions=x, images=np.zeros((8, 3), int))
    ...     _ = m.record(st)
    >>> float(m.array("msd_0")[-1])   # the centre moved 4: every particle is 4 from it
    16.0
    """

    name = "msd"
    requires = frozenset({"positions", "images"})

    def __init__(self, every=10, groups: int = 8, dims: str = "xyz", fit: float = 0.5, name=None):
        super().__init__(every, name)
        if int(groups) < 2:
            raise ValidationError(f"msd: groups must be >= 2 (the error is their spread), got {groups}")
        if not dims or any(c not in "xyz" for c in dims) or len(set(dims)) != len(dims):
            raise ValidationError(f"msd: dims must be distinct letters of 'xyz', got {dims!r}")
        if not (0 < fit <= 1):
            raise ValidationError(f"msd: fit must be in (0, 1], got {fit}")
        self.groups, self.dims, self.fit = int(groups), dims, float(fit)
        self.ref = None

    def setup(self, sim):
        self.setup_system(sim.system)

    def setup_system(self, system):
        """The box and units from a :class:`frame.System` (what :meth:`setup` takes from the run)."""
        self.lengths = np.asarray(system.box.lengths, float).copy()
        u = system.unit_system
        self.units = {f"msd_{g}": f"{u.length}^2" for g in range(self.groups)}
        self.length_unit, self.time_unit = u.length, u.time

    def context(self):
        ctx = {"groups": self.groups, "dims": self.dims, "fit": self.fit, "length_unit": self.length_unit}
        return {**super().context(), **ctx, "time_unit": self.time_unit}

    def restore_context(self, ctx):
        super().restore_context(ctx)
        self.groups, self.dims, self.fit = int(ctx["groups"]), str(ctx["dims"]), float(ctx["fit"])
        self.length_unit, self.time_unit = ctx["length_unit"], ctx["time_unit"]

    def sample(self, st):
        x = np.asarray(st.positions, float) + np.asarray(st.images) * self.lengths
        w = np.asarray(st.masses, float)
        x = x - (w[:, None] * x).sum(0) / w.sum()
        if self.ref is None:
            self.ref = x.copy()
        axes = ["xyz".index(c) for c in self.dims]
        d2 = ((x - self.ref)[:, axes] ** 2).sum(1)
        return {f"msd_{g}": float(d2[g :: self.groups].mean()) for g in range(self.groups)}

    def results(self):
        t = np.asarray(self.times, float)
        if len(t) < 4:
            return {}
        start = min(len(t) - 3, int(round((1.0 - self.fit) * len(t))))
        rate = 2.0 * len(self.dims)
        slopes = np.array([drift(t[start:], self.array(f"msd_{g}")[start:])[0] for g in range(self.groups)])
        final = np.mean([self.array(f"msd_{g}")[-1] for g in range(self.groups)])
        return {
            "diffusion": Result(
                float(slopes.mean() / rate),
                float(slopes.std(ddof=1) / np.sqrt(self.groups) / rate),
                f"{self.length_unit}^2/{self.time_unit}",
                f"Einstein slope over the last {self.fit:g} of the run, error over {self.groups} particle sets",
            ),
            "msd_final": Result(float(final), None, f"{self.length_unit}^2"),
        }

    def get_state(self):
        d = super().get_state()
        if self.ref is not None:
            d["ref"] = self.ref
        return d

    def set_state(self, d):
        super().set_state(d)
        self.ref = np.asarray(d["ref"], float).copy() if "ref" in d else None


#: the cubic-lattice constant of the Yeh–Hummer correction
YEH_HUMMER_XI = 2.837297


def yeh_hummer(diffusion: float, box_length: float, viscosity: float, kT: float = 1.0) -> float:
    """Self-diffusion of an infinite system from a cubic periodic box of edge L
    (Yeh and Hummer, J. Phys. Chem. B 108, 15873, 2004): the hydrodynamic images
    slow a particle by ξ k_BT / (6 π η L), ξ = 2.837297,

        D_inf = D(L) + ξ k_BT / (6 π η L)     [length^2/time]

    >>> round(yeh_hummer(0.04, 8.0, 7.63), 5)
    0.04247
    """
    if not (box_length > 0 and viscosity > 0):
        raise ValidationError(f"yeh_hummer: box length and viscosity must be > 0, got {box_length}, {viscosity}")
    return float(diffusion + YEH_HUMMER_XI * kT / (6.0 * np.pi * viscosity * box_length))


class BlockMaps:
    """Block averages of a per-sample grid (e.g. a density map): :meth:`add` one
    sample's grid; every ``block`` samples the mean times ``scale`` is appended to
    ``maps`` with the step that closed it (``map_steps``). :meth:`state` and
    :meth:`restore` carry the finished maps and the open block through a
    checkpoint (keys ``maps``, ``map_steps``, ``acc``, ``acc_n``), so an
    observable that owns one resumes exactly.

    >>> bm = BlockMaps((2, 3), block=2)
    >>> bm.add(np.ones((2, 3)), 10); bm.add(3 * np.ones((2, 3)), 20)
    >>> float(bm.maps[0][0, 0]), bm.map_steps
    (2.0, [20])
    """

    KEYS = ("maps", "map_steps", "acc", "acc_n")

    def __init__(self, shape, block: int, scale: float = 1.0):
        self.shape, self.block, self.scale = tuple(int(n) for n in shape), int(block), float(scale)
        self.maps: list = []
        self.map_steps: list = []
        self._acc = np.zeros(self.shape)
        self._n = 0

    def add(self, grid, step: int) -> None:
        self._acc += grid
        self._n += 1
        if self._n == self.block:
            self.maps.append(self._acc / self._n * self.scale)
            self.map_steps.append(int(step))
            self._acc = np.zeros(self.shape)
            self._n = 0

    def state(self) -> dict:
        return {
            "maps": np.asarray(self.maps) if self.maps else np.zeros((0,) + self.shape),
            "map_steps": np.asarray(self.map_steps, np.int64),
            "acc": self._acc,
            "acc_n": np.asarray(self._n),
        }

    def restore(self, d: dict) -> None:
        self.maps = list(np.asarray(d.get("maps", [])))
        self.map_steps = [int(s) for s in d.get("map_steps", [])]
        if "acc" in d:
            self._acc, self._n = np.array(d["acc"], float), int(d["acc_n"])

    @classmethod
    def others(cls, d: dict) -> dict:
        """``d`` without this class' keys (what the owning observable's base restores)."""
        return {k: v for k, v in d.items() if k not in cls.KEYS}


class MapObservable(Observable):
    """An observable that owns a :class:`BlockMaps` as ``self.blocks`` (the subclass
    creates it): ``maps`` and ``map_steps`` read through, and its checkpoint state
    carries the maps besides the time series."""

    blocks: BlockMaps

    @property
    def maps(self):
        return self.blocks.maps

    @property
    def map_steps(self):
        return self.blocks.map_steps

    def get_state(self):
        return {**super().get_state(), **self.blocks.state()}

    def set_state(self, d):
        super().set_state(BlockMaps.others(d))
        self.blocks.restore(d)


class RDF(Observable):
    """Radial distribution function g(r) of all particles (or a pair of
    types), averaged over samples; O(N) through the cell list.

    Results: ``rdf_r`` and ``rdf`` arrays, ``rdf_first_peak`` position.
    """

    name = "rdf"
    requires = frozenset({"positions"})

    def __init__(self, every=100, r_max: float = 3.0, bins: int = 150, name=None):
        super().__init__(every, name)
        self.r_max, self.bins = float(r_max), int(bins)
        self.hist = np.zeros(self.bins)
        self.count = 0

    def setup(self, sim):
        box = sim.system.box
        per = box.lengths[box.periodic]
        if per.size and self.r_max > 0.5 * per.min():
            raise ValidationError(f"rdf: r_max {self.r_max} exceeds half the periodic box edge {0.5 * per.min():g}")
        self.box = box
        self.n = sim.system.n
        self.edges = np.linspace(0.0, self.r_max, self.bins + 1)
        self.units = {"r": sim.system.unit_system.length}
        self.volume = float(box.volume)

    def context(self):
        return {**super().context(), "r_max": self.r_max, "bins": self.bins, "n": self.n, "volume": self.volume}

    def restore_context(self, ctx):
        super().restore_context(ctx)
        self.r_max, self.bins, self.n, self.volume = float(ctx["r_max"]), int(ctx["bins"]), int(ctx["n"]), ctx["volume"]
        self.edges = np.linspace(0.0, self.r_max, self.bins + 1)

    def sample(self, st):
        from .backends.neighbors import HalfList
        from .backends.numba_kernels import pair_histogram_half

        pos = np.ascontiguousarray(st.positions)
        h = HalfList(pos, self.box.lengths, self.box.periodic, self.r_max)
        half = np.zeros(self.bins)
        # each pair once: count it twice (g(r) normalises by N, as for the full list)
        pair_histogram_half(
            np.ascontiguousarray(pos[h.order]), self.box.lengths, self.box.periodic, h.counts, h.half, self.r_max, half
        )
        self.hist += 2.0 * half
        self.count += 1
        self.n = len(pos)
        return {}

    def g(self):
        edges = self.edges
        shell = 4 / 3 * np.pi * (edges[1:] ** 3 - edges[:-1] ** 3)
        rho = self.n / self.volume
        g = self.hist / (self.count * self.n * rho * shell)
        return 0.5 * (edges[1:] + edges[:-1]), g

    def results(self):
        if self.count == 0:
            return {}
        r, g = self.g()
        return {
            "rdf_r": Result(r, None, self.units["r"]),
            "rdf": Result(g, None, ""),
            "rdf_first_peak": Result(float(r[np.argmax(g)]), float(r[1] - r[0]), self.units["r"]),
        }

    def get_state(self):
        return {"hist": self.hist, "count": np.int64(self.count)}

    def set_state(self, d):
        self.hist = np.asarray(d["hist"], float).copy()
        self.count = int(d["count"])
