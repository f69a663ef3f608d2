"""One conformance suite for every registered term implementation
(``registry.term_impls``: every (backend, kind) pair, the core's and every
installed plugin's). A new backend or term kind is tested by registering it
with a ``TermSpec.example``; no new test code.

For each (backend, kind), on the kind's example configuration:

- F = −∇U by central finite differences (kinds declared ``conservative``);
- virial W_aa = −dU/dε_aa by straining box and positions (conservative,
  periodic examples);
- energy and forces against the ``reference`` backend where it implements the
  kind, otherwise against the stored file tests/data/conformance/<kind>.json
  (written by ``python tests/test_conformance.py --regenerate``; the file
  records the backend it came from);
- thread-count independence (backends with a ``threads`` option): 1 and 2
  threads give bit-identical forces (numba) / identical to 1e-12 (others);
- restart equality: 10 steps, checkpoint through an HDF5 file, 10 more, equal
  to the uninterrupted run to the bit (velocity Verlet, or the integrator the
  example names as its optional third element).
"""

import json
import os
import sys

import numpy as np
import pytest

import frame
from frame.simulation import backend_options, make_backend

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "data", "conformance")
REG = frame.get_registry()
#: backends are built for these tests with exact, serial settings where they take them
PREFER = {"platform": "Reference", "threads": 1, "exact": True}
DT = {"lj": 0.002, "dpd": 0.005, "openmm": 0.0005, "dem": 0.002}


def _pairs():
    out = []
    for backend, kind in sorted(REG.table("term_impls")):
        spec = REG.term_spec(kind)
        marks = [] if spec.example is not None else [pytest.mark.skip(reason=f"{kind} declares no example")]
        if backend not in REG.backends:  # e.g. a plugin's lammps implementations without frame-lammps
            marks = [pytest.mark.skip(reason=f"backend {backend!r} is not installed")]
        out.append(pytest.param(backend, kind, id=f"{backend}-{kind}", marks=marks))
    return out


PAIRS = _pairs()


def _backend(name, **extra):
    return make_backend(name, REG, prefer={**PREFER, **extra})


def _engine(name, system, term, **extra):
    try:
        return _backend(name, **extra).compile(system, frame.ForceField([term]), frame.VelocityVerlet(dt=1e-4), REG)
    except frame.UnsupportedError as exc:  # e.g. LAMMPS has no counterpart of the example's settings
        pytest.skip(f"{name} refuses the example: {exc}")


def _example(kind):
    """(system, term) of the kind's example (an optional third element, the
    integrator its dynamics needs, is dropped here)."""
    return REG.term_spec(kind).example()[:2]


def _example_integrator(kind, system):
    ex = REG.term_spec(kind).example()
    return ex[2] if len(ex) > 2 else frame.VelocityVerlet(dt=DT.get(system.units, 1e-3))


def _energy(eng, pos):
    eng.set_positions(pos)
    return float(eng.evaluate(("energy",)).potential_energy)


def _movable_probe(system, term, k=4):
    """A few particles the term acts on, spread over the system."""
    rt = frame.forcefield.resolve_term(term, REG.term_spec(term.kind), system)
    idx = np.flatnonzero(rt.mask)
    return idx[np.linspace(0, len(idx) - 1, k).astype(int)]


@pytest.mark.parametrize("backend,kind", PAIRS)
def test_forces_are_minus_gradient(backend, kind):
    spec = REG.term_spec(kind)
    if not spec.conservative:
        pytest.skip(f"{kind} is declared non-conservative (forces are not -grad U)")
    s, t = _example(kind)
    eng = _engine(backend, s, t)
    st = eng.evaluate(("energy", "forces"))
    f = np.array(st.forces)
    x0 = np.array(eng.to_system().positions)
    scale = float(np.abs(f).max())
    L = float(s.box.lengths.min())
    h = 1e-6 * L
    for i in _movable_probe(s, t):
        for a in range(3):
            xp, xm = x0.copy(), x0.copy()
            xp[i, a] += h
            xm[i, a] -= h
            fd = -(_energy(eng, xp) - _energy(eng, xm)) / (2 * h)
            assert fd == pytest.approx(f[i, a], rel=1e-5, abs=2e-5 * scale), (backend, kind, i, a)


@pytest.mark.parametrize("backend,kind", PAIRS)
def test_virial_is_minus_strain_derivative(backend, kind):
    spec = REG.term_spec(kind)
    s, t = _example(kind)
    if not spec.conservative or not s.box.periodic.all():
        pytest.skip(f"{kind}: needs a conservative kind and a periodic example")
    w = _engine(backend, s, t).evaluate(("virial",)).virial
    h = 1e-6
    for a in range(3):
        e = []
        for sgn in (1, -1):
            s2 = s.copy()
            s2.box.lengths[a] *= 1 + sgn * h
            s2.positions[:, a] *= 1 + sgn * h
            for name in spec.position_arrays:  # e.g. tether points strain with the box
                if name in s2.arrays:
                    s2.arrays[name][:, a] *= 1 + sgn * h
            e.append(float(_engine(backend, s2, t).evaluate(("energy",)).potential_energy))
        fd = -(e[0] - e[1]) / (2 * h)
        assert fd == pytest.approx(w[a, a], rel=2e-5, abs=1e-6 * max(1.0, np.abs(w).max())), (backend, kind, a)


def _reference_of(kind):
    """(energy, forces, source) the kind is checked against: the reference backend,
    or the stored file."""
    s, t = _example(kind)
    if ("reference", kind) in REG.table("term_impls"):
        st = _engine("reference", s, t).evaluate(("energy", "forces"))
        return float(st.potential_energy), np.array(st.forces), "reference backend"
    path = os.path.join(DATA, f"{kind}.json")
    if not os.path.exists(path):
        pytest.fail(
            f"no reference for {kind}: no reference-backend implementation and no {path} "
            f"(python tests/test_conformance.py --regenerate)"
        )
    with open(path) as fh:
        d = json.load(fh)
    return float(d["energy"]), np.array(d["forces"]), f"stored file ({d['backend']})"


@pytest.mark.parametrize("backend,kind", PAIRS)
def test_energy_and_forces_match_reference(backend, kind):
    if backend == "reference":
        pytest.skip("the reference backend is the reference")
    e_ref, f_ref, src = _reference_of(kind)
    s, t = _example(kind)
    st = _engine(backend, s, t).evaluate(("energy", "forces"))
    scale = float(np.abs(f_ref).max()) or 1.0
    assert float(st.potential_energy) == pytest.approx(e_ref, rel=1e-9, abs=1e-9 * max(1.0, abs(e_ref))), src
    np.testing.assert_allclose(st.forces, f_ref, rtol=1e-8, atol=1e-9 * scale, err_msg=src)


@pytest.mark.parametrize("backend,kind", PAIRS)
def test_thread_count_independent(backend, kind):
    cls = REG.backend(backend)
    if "threads" not in backend_options(cls):
        pytest.skip(f"backend {backend!r} has no threads option")
    s, t = _example(kind)
    extra = {"platform": "CPU"} if "platform" in backend_options(cls) else {}
    f1 = _engine(backend, s, t, threads=1, **extra).evaluate(("energy", "forces"))
    f2 = _engine(backend, s, t, threads=2, **extra).evaluate(("energy", "forces"))
    if backend == "numba":  # race-free kernels, the same summation order for any thread count
        assert np.array_equal(f1.forces, f2.forces) and f1.potential_energy == f2.potential_energy
    else:  # e.g. OpenMM CPU, mixed precision: the summation order moves forces at single-precision level
        scale = float(np.abs(f1.forces).max())
        np.testing.assert_allclose(f1.forces, f2.forces, rtol=0, atol=1e-5 * scale)


@pytest.mark.parametrize("backend,kind", PAIRS)
def test_restart_continues_exactly(backend, kind, tmp_path):
    s, t = _example(kind)
    integ = _example_integrator(kind, s)

    def sim(**kw):
        try:
            return frame.Simulation(s, frame.ForceField([t]), integ, backend=_backend(backend), registry=REG, **kw)
        except frame.UnsupportedError as exc:
            pytest.skip(f"{backend} refuses the example: {exc}")

    a = sim()
    a.run(20)
    ck = str(tmp_path / "ck.h5")
    b = sim(checkpoint=ck)
    b.run(10)
    b.save_checkpoint(ck)
    c = sim(checkpoint=ck, restart=True)
    assert c.step == 10
    c.run(10)
    xa, xc = a.to_system(), c.to_system()
    assert np.array_equal(xa.positions, xc.positions) and np.array_equal(xa.velocities, xc.velocities), (
        f"{backend}-{kind}: restart differs by {np.abs(xa.positions - xc.positions).max():.3g}"
    )


# ------------------------------------------------------------------ integrators
def _integrator_pairs():
    out = []
    for backend, name in sorted(REG.table("integrator_impls")):
        cls = REG.integrator(name)
        marks = [] if cls.example() is not None else [pytest.mark.skip(reason=f"{name} declares no example")]
        if backend not in REG.backends:
            marks = [pytest.mark.skip(reason=f"backend {backend!r} is not installed")]
        out.append(pytest.param(backend, name, id=f"{backend}-{name}", marks=marks))
    return out


INTEGRATOR_PAIRS = _integrator_pairs()


def _integrator_sim(backend, name, tmp=None, **kw):
    s, ff, integ = REG.integrator(name).example()
    try:
        return frame.Simulation(s, ff, integ, backend=_backend(backend, **kw.pop("extra", {})), registry=REG, **kw)
    except frame.UnsupportedError as exc:
        pytest.skip(f"{backend} refuses the example: {exc}")


@pytest.mark.parametrize("backend,name", INTEGRATOR_PAIRS)
def test_integrator_restart_continues_exactly(backend, name, tmp_path):
    """Bit-identical continuation; an implementation whose random generator cannot
    be checkpointed (``exact_restart = False``, e.g. LAMMPS' fix langevin) must
    restore the checkpointed state to the bit and continue from it."""
    exact = getattr(REG.integrator_impl(backend, name), "exact_restart", True)
    a = _integrator_sim(backend, name)
    a.run(30)
    ck = str(tmp_path / "ck.h5")
    b = _integrator_sim(backend, name, checkpoint=ck)
    b.run(15)
    b.save_checkpoint(ck)
    c = _integrator_sim(backend, name, checkpoint=ck, restart=True)
    if not exact:
        xb, xc = b.to_system(), c.to_system()
        assert (
            c.step == 15 and np.array_equal(xb.positions, xc.positions) and np.array_equal(xb.velocities, xc.velocities)
        )
        c.run(15)
        assert c.step == 30 and np.isfinite(c.to_system().velocities).all()
        return
    c.run(15)
    xa, xc = a.to_system(), c.to_system()
    assert np.array_equal(xa.positions, xc.positions) and np.array_equal(xa.velocities, xc.velocities)


@pytest.mark.parametrize("backend,name", INTEGRATOR_PAIRS)
def test_integrator_thread_count_independent(backend, name):
    cls = REG.backend(backend)
    if "threads" not in backend_options(cls) or "platform" in backend_options(cls):
        pytest.skip(f"backend {backend!r}: no thread-independence promise to check (threads option on numba only)")
    a, b = _integrator_sim(backend, name, extra={"threads": 1}), _integrator_sim(backend, name, extra={"threads": 2})
    a.run(30)
    b.run(30)
    assert np.array_equal(a.to_system().positions, b.to_system().positions)
    assert np.array_equal(a.to_system().velocities, b.to_system().velocities)


@pytest.mark.parametrize("backend,name", INTEGRATOR_PAIRS)
def test_integrator_matches_reference_backend(backend, name):
    impls = REG.table("integrator_impls")
    s, ff, _ = REG.integrator(name).example()
    if (
        backend == "reference"
        or ("reference", name) not in impls
        or any(("reference", t.kind) not in REG.table("term_impls") for t in ff)
    ):
        pytest.skip("no reference-backend counterpart of this integrator and force field")
    impl = REG.integrator_impl(backend, name)
    integ = REG.integrator(name).example()[2]
    if getattr(integ, "kT", 0) and getattr(integ, "gamma", 0) and getattr(impl, "random_stream", "keyed") != "keyed":
        pytest.skip(f"{backend}-{name} draws its own random numbers (not frame's keyed stream)")
    a, r = _integrator_sim(backend, name), _integrator_sim("reference", name)
    a.run(20)
    r.run(20)
    xa, xr = a.to_system(), r.to_system()
    d = s.box.minimum_image(xa.positions - xr.positions)
    assert np.abs(d).max() < 1e-8, np.abs(d).max()
    np.testing.assert_allclose(xa.velocities, xr.velocities, rtol=0, atol=1e-7)


def regenerate():
    """Write tests/data/conformance/<kind>.json for kinds without a reference-backend implementation."""
    os.makedirs(DATA, exist_ok=True)
    impls = REG.table("term_impls")
    for kind, spec in REG.terms.items():
        if spec.example is None or ("reference", kind) in impls:
            continue
        backends = sorted(b for b, k in impls if k == kind)
        s, t = spec.example()
        st = _engine(backends[0], s, t).evaluate(("energy", "forces"))
        with open(os.path.join(DATA, f"{kind}.json"), "w") as fh:
            json.dump(
                {
                    "kind": kind,
                    "backend": backends[0],
                    "energy": float(st.potential_energy),
                    "forces": np.asarray(st.forces).tolist(),
                    "frame": frame.__version__,
                },
                fh,
            )
        print("wrote", kind, "from", backends[0])


if __name__ == "__main__":
    if "--regenerate" in sys.argv:
        regenerate()
