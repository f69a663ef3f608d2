"""The FIRE minimiser ``dem_fire`` (Bitzek et al., PRL 97, 170201, 2006) on the energy
of the contact law (3.2), and step 3 of the packing generator with ``method="fire"``:
the minimum FIRE finds is SciPy's (L-BFGS-B on an independent NumPy energy), the
converged generator's Z does not move when the work is doubled, bad input is refused
before any step."""

import numpy as np
import pytest
from scipy.optimize import minimize

import frame
from frame_dem import packing as P
from frame_dem.integrators import Fire
from frame_dem.terms import DELTA, THETA

R_CUT = 3.0


def energy_and_gradient(x, r_cut=R_CUT, eps=1.0):
    """Independent (3.2) for unit radii, all pairs, no box: E [eps] and dE/dx [eps/R],
    phi = eps[a/(4 x^4) - 1/x] - phi(r_cut), x = r - 2 + Delta, a = (Theta - 2 + Delta)^3."""
    p = x.reshape(-1, 3)
    iu = np.triu_indices(len(p), 1)
    d = p[iu[0]] - p[iu[1]]
    r = np.sqrt((d**2).sum(1))
    a = (THETA - 2.0 + DELTA) ** 3
    xc = r_cut - 2.0 + DELTA
    xx = r - 2.0 + DELTA
    m = r < r_cut
    if np.any(xx[m] <= 0):
        return 1e30, np.zeros_like(x)  # inside the singularity: a wall for the line search
    phi = eps * (a / (4 * xx**4) - 1 / xx) - eps * (a / (4 * xc**4) - 1 / xc)
    dphi = eps * (-a / xx**5 + 1 / xx**2)
    c = np.where(m, dphi / r, 0.0)[:, None] * d
    g = np.zeros_like(p)
    np.add.at(g, iu[0], c)
    np.add.at(g, iu[1], -c)
    return float(phi[m].sum()), g.ravel()


def fcc13(spacing, jitter, seed=3):
    """A centre and its 12 fcc neighbours at ``spacing`` [R], jittered by U(-jitter, jitter)."""
    v = [[0, 0, 0]]
    for s1 in (1, -1):
        for s2 in (1, -1):
            v += [[s1, s2, 0], [s1, 0, s2], [0, s1, s2]]
    rng = np.random.default_rng(seed)
    return np.array(v, float) * spacing / np.sqrt(2.0) + 10.0 + rng.uniform(-jitter, jitter, (13, 3))


def _sim(pos, **kw):
    s = frame.System(pos, frame.Box([20.0] * 3, [False] * 3), arrays={"radius": np.ones(len(pos))}, units="dem")
    ff = frame.ForceField([frame.Term("dem_contact", params={"r_cut": R_CUT})])
    return frame.Simulation(s, ff, Fire(**{"dt": 1e-5, "dt_max": 1e-5, **kw}))


def _distances(q):
    return np.sqrt(((q[:, None] - q[None]) ** 2).sum(-1))


def test_engine_energy_and_forces_are_the_reference_ones():
    pos = fcc13(2.05, 0.01)
    st = _sim(pos).engine.evaluate()
    e, g = energy_and_gradient(pos.ravel())
    assert st.potential_energy == pytest.approx(e, rel=1e-12)
    np.testing.assert_allclose(st.forces.ravel(), -g, rtol=1e-9, atol=1e-9 * np.abs(g).max())
    h = 1e-7  # and the reference gradient is its energy's (central differences)
    for k in (0, 7, 20):
        xp, xm = pos.ravel().copy(), pos.ravel().copy()
        xp[k] += h
        xm[k] -= h
        assert g[k] == pytest.approx((energy_and_gradient(xp)[0] - energy_and_gradient(xm)[0]) / (2 * h), rel=1e-5)


def test_fire_finds_the_lbfgs_minimum_of_13_spheres_near_contact():
    """13 spheres (fcc centre + shell) jittered by 1e-4 R about r = Theta: FIRE to
    max |F| < 1e-3 eps/R, L-BFGS-B on the NumPy energy (variables scaled by 1e-5 so
    that its first trial step stays outside the singularity): the same energy to
    1e-12 and the same pair distances to 1e-8 R (rigid motions aside)."""
    pos = fcc13(THETA, 1e-4)
    sim = _sim(pos)
    fire = sim.engine.providers("fire")[0]
    for _ in range(50):
        sim.run(100)
        if fire.max_force < 1e-3:
            break
    assert fire.max_force < 1e-3, fire.max_force
    q_fire = sim.engine.positions.copy()
    s = 1e-5
    res = minimize(
        lambda y: (lambda e, g: (e, s * g))(*energy_and_gradient(s * y)),
        pos.ravel() / s,
        jac=True,
        method="L-BFGS-B",
        options={"maxiter": 10000, "ftol": 1e-16, "gtol": 1e-9, "maxcor": 30},
    )
    q_ref = (s * res.x).reshape(-1, 3)
    assert np.abs(energy_and_gradient(q_ref.ravel())[1]).max() < 1e-3  # SciPy did converge
    e_fire = energy_and_gradient(q_fire.ravel())[0]
    assert e_fire == pytest.approx(res.fun, rel=1e-12)
    assert e_fire < energy_and_gradient(pos.ravel())[0] - 1.0  # and it was a descent
    assert np.abs(_distances(q_fire) - _distances(q_ref)).max() < 1e-8


def test_fire_closes_the_contacts_of_a_13_cluster_and_z_stays_when_the_work_doubles():
    """Step 3 with method fire on 13 spheres at gaps 0.02 R: the criterion (max |F| <
    1 eps/R, Z within 0.01 a doubling of the steps apart) stops it; twice the step
    budget gives the same Z (within 0.02: here exactly), all 36 fcc contacts closed."""
    pos = fcc13(2.02, 0.01)
    box = frame.Box([30.0] * 3, [False] * 3)
    z = []
    for cap in (4000, 8000):
        h = P.ContactHistory()
        q = P.form_contacts(pos, box, np.ones(13), n_steps=500, max_steps=cap, tolerance=0.01, history=h, method="fire")
        assert h.converged, (h.steps, h.z, h.max_force)
        assert h.max_force[-1] < 1.0 and abs(h.z[-1] - h.z[-2]) <= 0.01
        z.append(h.z[-1])
    assert abs(z[1] - z[0]) < 0.02
    assert z[0] == pytest.approx(2 * 36 / 13)
    d = _distances(q)[np.triu_indices(13, 1)]
    assert np.sort(d)[35] == pytest.approx(THETA, abs=1e-4)  # the contacts sit in the minimum


def _refuse_work(monkeypatch):
    def no(*a, **k):
        raise AssertionError("work started before the input was checked")

    monkeypatch.setattr(P, "Simulation", no)


@pytest.mark.parametrize(
    "kw,msg",
    [
        ({"force_tolerance": -1.0}, "force_tolerance"),
        ({"force_tolerance": 0.0}, "force_tolerance"),
        ({"tolerance": -0.01}, "tolerance"),
        ({"cap": 0.0}, "cap"),
        ({"method": "newton"}, "method"),
    ],
)
def test_bad_step3_input_is_refused_before_work(kw, msg, monkeypatch):
    _refuse_work(monkeypatch)
    box = frame.Box([30.0] * 3, [False] * 3)
    with pytest.raises(frame.ValidationError, match=msg) as e:
        P.form_contacts(fcc13(2.05, 0.01), box, np.ones(13), **{"method": "fire", **kw})
    assert "\n" not in str(e.value)


@pytest.mark.parametrize(
    "kw,msg",
    [
        ({"cap": 0.0}, "cap"),
        ({"dt_max": 1e-6}, "dt_max"),
        ({"f_dec": 1.5}, "f_dec"),
        ({"n_min": -1}, "n_min"),
        ({"mass_scaling": -1.0}, "mass_scaling"),
    ],
)
def test_bad_fire_settings_are_refused(kw, msg):
    with pytest.raises(frame.ValidationError, match=msg) as e:
        _sim(fcc13(2.05, 0.01), **{"dt_max": 1e-3, **kw})
    assert "\n" not in str(e.value)


def test_scene_refuses_bad_step3_choices_and_tolerances():
    with pytest.raises(frame.ValidationError, match="step3"):
        frame.scene("dem.packing", step3="newton")
    with pytest.raises(frame.ValidationError, match="force_tolerance"):
        frame.scene("dem.packing", force_tolerance=-1.0)


@pytest.mark.parametrize("kind", ["dem_contact", "dem_repulsion"])
def test_stiffness_is_skipped_only_where_no_integrator_reads_it(kind):
    """gap_forces_half computes the stiffness sums only for ``dem_overdamped`` (and a
    mass-scaled ``dem_fire``); forces, gaps and energies are the same bits either way."""
    from frame_dem.integrators import Damped, Overdamped

    pos = fcc13(2.05, 0.01)
    params = {"r_cut": R_CUT} if kind == "dem_contact" else {"gap_cut": 0.5}
    out = {}
    for name, integ in [
        ("overdamped", Overdamped(dt=1e-6)),
        ("damped", Damped(dt=1e-6)),
        ("fire", Fire(dt=1e-6)),
        ("fire_scaled", Fire(dt=1e-6, mass_scaling=1.0)),
    ]:
        s = frame.System(pos, frame.Box([20.0] * 3, [False] * 3), arrays={"radius": np.ones(13)}, units="dem")
        sim = frame.Simulation(s, frame.ForceField([frame.Term(kind, params=params)]), integ)
        st = sim.engine.evaluate()
        term = sim.engine.providers("singularity_gap")[0]
        out[name] = (st.forces.copy(), st.potential_energy, term.min_gap.copy(), term.stiffness.copy())
    ref = out["overdamped"]
    assert ref[3].min() > 0
    for name in ("damped", "fire", "fire_scaled"):
        assert np.array_equal(out[name][0], ref[0]) and out[name][1] == ref[1]
        assert np.array_equal(out[name][2], ref[2])
    assert np.array_equal(out["fire_scaled"][3], ref[3])
    assert not out["damped"][3].any() and not out["fire"][3].any()
