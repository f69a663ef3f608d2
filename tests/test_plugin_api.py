"""A plugin defined inside this test — a toy pair term with history — registered
by hand in a private registry and run on the numba backend through the public
implementation API (frame.api) only: neighbour view, forces accumulator, the
core pair-history service, declared quantities, two-phase build with a
capability.

The toy law (``toy_sticky``, spheres of diameter d): a pair closer than d feels
the repulsion F = k (d − r) while it is being loaded (overlap at its largest so
far), and the stiffer unloading law F = 2k (overlap − δ_max/2) (zero below half
the largest overlap) once it recedes: δ_max is the pair's history.
"""

import numpy as np
import pytest

import frame
from frame import api

D, K = 1.0, 50.0


def toy_force(overlap, dmax):
    """Hand-written reference of the toy law (magnitude, repulsive > 0)."""
    if overlap <= 0:
        return 0.0
    if overlap >= dmax:
        return K * overlap
    return max(0.0, 2 * K * (overlap - 0.5 * dmax))


TOY_SPEC = frame.TermSpec(
    kind="toy_sticky",
    doc="toy pair law with history",
    params=[],
    cutoff=lambda rt: D,
    provides=("toy_max_overlap",),
    conservative=False,
)


class NumbaToySticky:
    """Pure-Python loops over the public half list (small N only)."""

    capabilities = ("toy_contacts",)

    def __init__(self, rt, ctx):
        self.label, self.cutoff = rt.label, D
        self.history = None
        self.seen_integrator = None

    def attach(self, ctx):
        self.history = ctx.pair_history(self.label, fields=("dmax",), combine="max")

    def compute(self, ctx, need_energy, need_virial):
        nl = ctx.neighbors()
        start, slots = self.history.slots(nl)
        dmax = slots["dmax"]
        x, f, L, per = ctx.positions, ctx.forces, ctx.lengths, ctx.periodic
        w = np.zeros((3, 3))
        for s in range(len(nl.order)):
            i = nl.order[s]
            for m in range(nl.counts[s]):
                j = nl.order[nl.half[s, m]]
                d = x[i] - x[j]
                d -= np.where(per, L * np.rint(d / L), 0.0)
                r = float(np.sqrt(d @ d))
                ov = D - r
                slot = start[s] + m
                if ov > dmax[slot]:
                    dmax[slot] = ov
                fm = toy_force(ov, dmax[slot])
                if fm:
                    fij = fm * d / r
                    f[i] += fij
                    f[j] -= fij
                    w += np.outer(d, fij)
        return 0.0, (w if need_virial else None)

    def provide(self, name, ctx):
        if name == "toy_max_overlap":
            h = self.history
            return np.array([h.column("dmax").max() if len(h) else 0.0])
        return None


class ToyIntegratorCheck:
    """Velocity Verlet that insists on a term with the capability ``toy_contacts`` (phase 2)."""

    def __init__(self, integrator, ctx):
        self.dt = float(integrator.dt)
        self.partner = None

    def attach(self, ctx):
        found = ctx.providers("toy_contacts")
        if not found:
            raise frame.ValidationError("toy_vv needs a term with the capability 'toy_contacts'")
        self.partner = found[0]
        self.partner.seen_integrator = self

    def step(self, ctx, need_energy, need_virial):
        api.vv_first_half(ctx.positions, ctx.velocities, ctx.forces, ctx.inv_masses, self.dt, ctx.movable)
        ctx.compute_forces(need_energy, need_virial)
        api.vv_second_half(ctx.velocities, ctx.forces, ctx.inv_masses, self.dt, ctx.movable)

    def set_dt(self, dt):
        self.dt = dt


class ToyVV(frame.Integrator):
    name = "toy_vv"


class ToyObservable(frame.Observable):
    name = "toy_obs"

    def __init__(self, every=1):
        super().__init__(every)
        self.requires = frozenset({"toy_max_overlap"})
        self.values = []

    def sample(self, st):
        self.values.append(float(st.extra["toy_max_overlap"][0]))
        return {"toy_max_overlap": self.values[-1]}

    def results(self):
        return {}


class ToyPlugin:
    @frame.hookimpl
    def register_terms(self, register):
        register(TOY_SPEC)

    @frame.hookimpl
    def register_term_implementations(self, register):
        register("numba", "toy_sticky", NumbaToySticky)

    @frame.hookimpl
    def register_integrators(self, register):
        register("toy_vv", ToyVV)

    @frame.hookimpl
    def register_integrator_implementations(self, register):
        register("numba", "toy_vv", ToyIntegratorCheck)


@pytest.fixture
def reg():
    r = frame.Registry().load(entry_points=False)
    r.register_plugin(ToyPlugin(), name="toy")
    return r


def pair_system(r):
    return frame.System(np.array([[2.0, 2.0, 2.0], [2.0 + r, 2.0, 2.0]]), frame.Box([6.0, 6.0, 6.0]))


def test_contract_types(reg):
    sim = frame.Simulation(pair_system(0.9), frame.ForceField([frame.Term("toy_sticky")]), ToyVV(dt=0.01), registry=reg)
    eng = sim.engine
    assert isinstance(eng, api.ForceContext) and isinstance(eng, api.IntegratorContext)
    assert isinstance(eng.neighbors(), api.NeighborList)
    assert isinstance(eng.terms[0], api.TermImplementation) and isinstance(eng.integ, api.IntegratorImplementation)
    assert eng.terms[0].seen_integrator is eng.integ  # phase 2: the term was seen by the integrator


def test_history_through_rebuilds_separation_and_checkpoint(reg, tmp_path):
    """Load to 0.12, unload, separate beyond the list range, come back, restart from
    a checkpoint file: the law follows the hand reference with δ_max = 0.12 throughout."""
    sim = frame.Simulation(
        pair_system(0.95),
        frame.ForceField([frame.Term("toy_sticky")]),
        ToyVV(dt=0.01),
        registry=reg,
        observables=[ToyObservable()],
    )
    eng = sim.engine
    dmax = 0.0
    path = (
        list(np.linspace(0.05, 0.12, 8))
        + list(np.linspace(0.12, 0.0, 9))
        + [-3.0, -2.5]
        + list(np.linspace(0.02, 0.1, 5))
    )
    v0 = eng.neighbors().version
    for ov in path:
        p = eng.positions.copy()
        p[1, 0] = p[0, 0] + D - ov
        eng.set_positions(p)
        st = eng.evaluate(("forces",))
        dmax = max(dmax, ov)
        assert st.forces[1, 0] == pytest.approx(toy_force(ov, dmax), rel=1e-12, abs=1e-12), (ov, dmax)
        assert st.forces[0, 0] == pytest.approx(-st.forces[1, 0])
    assert eng.neighbors().version - v0 >= len(path)  # every set_positions rebuilt the list
    assert eng.terms[0].history.lookup(0, 1) == pytest.approx(0.12)
    ck = str(tmp_path / "toy.h5")
    sim.save_checkpoint(ck)
    again = frame.Simulation(
        pair_system(0.95),
        frame.ForceField([frame.Term("toy_sticky")]),
        ToyVV(dt=0.01),
        registry=reg,
        checkpoint=ck,
        restart=True,
    )
    h = again.engine.terms[0].history
    assert h.lookup(0, 1) == pytest.approx(0.12)
    st = again.engine.evaluate(("forces",))
    assert st.forces[1, 0] == pytest.approx(toy_force(0.1, 0.12), rel=1e-12)


def test_declared_quantity_reaches_the_observable(reg):
    obs = ToyObservable()
    sim = frame.Simulation(
        pair_system(0.9), frame.ForceField([frame.Term("toy_sticky")]), ToyVV(dt=0.005), registry=reg, observables=[obs]
    )
    sim.run(5)
    assert obs.values and obs.values[-1] == pytest.approx(D - 0.9, rel=1e-6, abs=0.02)


def test_undeclared_quantity_refused_before_any_step(reg):
    obs = ToyObservable()
    with pytest.raises(frame.ValidationError, match="toy_max_overlap.*declared by term toy_sticky"):
        frame.Simulation(
            pair_system(0.9),
            frame.ForceField([frame.lj_term()]),
            frame.VelocityVerlet(dt=0.005),
            registry=reg,
            observables=[obs],
        )


def test_missing_capability_refused_at_build(reg):
    with pytest.raises(frame.ValidationError, match="capability 'toy_contacts'"):
        frame.Simulation(pair_system(1.2), frame.ForceField([frame.lj_term()]), ToyVV(dt=0.005), registry=reg)


def test_pair_history_store_semantics():
    h = api.PairHistory("t", n=5, fields=("a", "b"), combine="last")
    h.merge(np.array([[0, 1], [3, 2]]), {"a": [1.0, 2.0], "b": [0.5, 0.0]})
    h.merge(np.array([[1, 0]]), {"a": [4.0]})
    assert h.lookup(0, 1, "a") == 4.0 and h.lookup(1, 0, "b") == 0.0  # last: replaced, b reset
    assert h.lookup(2, 3, "a") == 2.0 and len(h) == 2
    h.merge(np.array([[2, 3]]), {"a": [0.0]})  # all-zero: dropped
    assert len(h) == 1
    m = api.PairHistory("m", n=5, fields=("x",), combine="max")
    m.merge(np.array([[0, 4]]), {"x": [0.3]})
    m.merge(np.array([[4, 0]]), {"x": [0.1]})
    assert m.lookup(0, 4) == 0.3
    with pytest.raises(frame.ValidationError):
        m.merge(np.array([[1, 1]]), {"x": [1.0]})
    with pytest.raises(frame.ValidationError):
        api.PairHistory("bad", n=3, combine="sum")


# ------------------------------------------------------------------ a toy scene plugin
class ToyGas(frame.Scene):
    """A staged scene written against the public API only: a dilute LJ gas in NVE.

    simulate -> RunData (the Thermo samples), analyse (pure), plot."""

    name = "toy.gas"
    description = "dilute LJ gas, NVE (a toy staged scene)"
    parameters = [
        frame.Param("n_side", 3, "", "particles per edge of the start lattice", low=2, kind=int),
        frame.Param("spacing", 2.0, "sigma", "lattice spacing", low=1.2),
        frame.Param("n_steps", 200, "", "NVE steps", low=1, kind=int),
        frame.Param("skip", 0, "", "samples dropped before the averages (analysis only)", low=0, kind=int),
    ]
    analysis_parameters = ("skip",)
    smoke_overrides = {"n_steps": 50}
    term_kinds = ("lj_cut_shift",)
    integrator_names = ("velocity_verlet",)

    def simulate(self, out, progress):
        p = self.params
        g = np.arange(p["n_side"]) * p["spacing"]
        pos = np.array([[x, y, z] for x in g for y in g for z in g]) + 0.5
        m = np.ones(len(pos))
        vel = frame.maxwell_boltzmann(m, 1.0, 7)
        system = frame.System(pos, frame.Box([p["n_side"] * p["spacing"]] * 3), velocities=vel, masses=m)
        thermo = frame.Thermo(every=5)
        sim = frame.Simulation(
            system,
            frame.ForceField([frame.lj_term(r_cut=2.5)]),
            frame.VelocityVerlet(dt=0.002),
            backend=self.make_backend(),
            observables=[thermo],
        )
        sim.run(p["n_steps"])
        data = frame.RunData(meta={"n": system.n}, performance={"production": sim.performance()})
        data.add_observable(thermo)
        return data

    @classmethod
    def analyse(cls, params, data):
        th = data.observable("thermo")
        th.skip = params["skip"]
        res = th.results()
        e = th.array("total_energy")
        res["energy_change"] = frame.Result(float(np.abs(e - e[0]).max() / data.meta["n"]), None, "epsilon")
        return res

    @classmethod
    def plot(cls, params, data, results, out):
        return {}


class ToyScenePlugin:
    @frame.hookimpl
    def register_scenes(self, register):
        register(ToyGas)


@pytest.fixture
def toy_scene():
    frame.register_plugin(ToyScenePlugin(), name="toy-scene")
    yield
    frame.unregister_plugin("toy-scene")


def test_a_toy_scene_plugin_runs_in_three_stages_and_is_analysed_again(toy_scene, tmp_path):
    out = tmp_path / "gas"
    res = frame.scene("toy.gas").run(out=str(out), progress=False)
    # physics: NVE conserves the energy (velocity Verlet, dt = 0.002: |dE|/N far below kT)
    assert res["energy_change"].value < 1e-3
    same = frame.analyse_run(str(out))
    assert same["temperature"].value == res["temperature"].value
    later = frame.analyse_run(str(out), {"skip": 20})
    assert later["temperature"].value != res["temperature"].value
    assert later["energy_change"].value == res["energy_change"].value  # the whole series: unchanged
    with pytest.raises(frame.ValidationError, match="not an analysis parameter"):
        frame.analyse_run(str(out), {"n_steps": 10})
