"""Sintering pair law (3.13-3.20) and the inertia-free solver (3.21, 3.22).

References: the dense SVD pseudo-inverse (the thesis' method), Newton's third
law (rows/columns of M), the power balance v.Mv = b.v, the two-particle
force balance solved as an ODE by SciPy, and the law's formulas by hand."""

import math
import os

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.sparse import diags as sp_diags

import frame
from frame import SimulationError, ValidationError
from frame.testing import check_reanalysis
from frame_dem.inertia_free import assemble, components, remove_rigid, rigid_norm, solve_velocities
from frame_dem.packing import generate_packing
from frame_dem.sintering import Bonds, SinteringLaw, bcc_porosity, dihedral_angle, riedel_neck


@pytest.fixture(scope="module")
def body():
    pos, _, _ = generate_packing(250, 0.60, seed=2, n_shake=200, n_contact=3000, periodic=False)
    return pos


def sinter(pos, law, box=None, observables=(), **kw):
    """A frame.Simulation of the inertia_free integrator on ``pos`` (a free box by default)."""
    from frame_dem.integrators import InertiaFree

    box = box if box is not None else frame.Box(np.ptp(pos, 0) + 4.0, [False] * 3)
    s = frame.System(pos, box, units="dem")
    return frame.Simulation(s, frame.ForceField([]), InertiaFree(dt=1e-3, law=law, **kw), observables=observables)


def euler_loop(q, law, n_steps, t_end=None, max_disp=2e-3):
    """The sintering loop written out: n_steps Euler steps (3.22) of InertiaFreeDynamics,
    the warm start kept while the bond count stays, the last step cut to reach t_end.
    Returns (positions, time, bonds, dynamics, warm start)."""
    from frame_dem.inertia_free import InertiaFreeDynamics

    dyn = InertiaFreeDynamics(law, max_disp=max_disp)
    bonds = Bonds(len(q))
    bonds.update(q, law)
    pos, v, t = q.copy(), None, 0.0
    for step in range(n_steps):
        if t_end is not None and t >= t_end:
            break
        n_before = len(bonds.keys)
        new, vel, dt, _ = dyn.step(pos, bonds, v0=v, step=step)
        if t_end is not None and t + dt > t_end:
            dt = t_end - t
            new = pos + vel * dt
        pos = new
        v = vel if n_before == len(bonds.keys) else None
        t += dt
    return pos, t, bonds, dyn, v


def system(pos, eta):
    law = SinteringLaw(eta=eta)
    bonds = Bonds(len(pos))
    pairs, rij, r = bonds.update(pos, law)
    M, b = assemble(len(pos), pairs, rij, r, law)
    return law, pairs, rij, r, M, b


@pytest.mark.parametrize("eta", [0.0, 0.1])
def test_matrix_rows_and_columns_sum_to_zero(body, eta):
    law, pairs, rij, r, M, b = system(body, eta)
    scale = abs(M).max()
    assert abs(M.sum(axis=0)).max() < 1e-12 * scale
    assert abs(M.sum(axis=1)).max() < 1e-12 * scale
    assert abs(M - M.T).max() < 1e-14 * scale
    w = np.linalg.eigvalsh(M.toarray())
    assert w.min() > -1e-10 * w.max()  # positive semi-definite: dissipation >= 0
    assert abs(b.sum(0)).max() < 1e-12 * abs(b).max()  # internal forces: no net force


@pytest.mark.parametrize("eta,methods", [(0.1, ("cg", "jacobi", "amg", "splu")), (0.0, ("cg",))])
def test_sparse_solution_equals_svd_pseudo_inverse(body, eta, methods):
    law, pairs, rij, r, M, b = system(body, eta)
    ref, _ = solve_velocities(M, b, body, pairs, law, "svd")
    ncomp, labels = components(len(body), pairs)
    for m in methods:
        v, info = solve_velocities(M, b, body, pairs, law, m, rtol=1e-12)
        assert np.abs(v - ref).max() < 1e-8 * np.abs(ref).max(), (m, info)
        assert rigid_norm(v, body, labels, ncomp, rotations=eta == 0) < 1e-10
        power = float(b.ravel() @ v.ravel())
        assert float(v.ravel() @ (M @ v.ravel())) == pytest.approx(power, rel=1e-9)
        assert power > 0


def test_bond_operator_factors_the_eta0_matrix(body):
    """At eta = 0, M = B^T diag(f_v) B and b = B^T (-f_s) with the bond operator B."""
    from frame_dem.inertia_free import bond_operator

    law, pairs, rij, r, M, b = system(body, 0.0)
    fs, fv, _, _ = law.coefficients(r)
    B = bond_operator(len(body), pairs, rij / r[:, None])
    assert abs(M - B.T @ sp_diags(fv) @ B).max() < 1e-13 * abs(M).max()
    np.testing.assert_allclose(B.T @ (-fs), b.ravel(), atol=1e-13 * np.abs(b).max())


def test_eta0_bond_space_stage_keeps_the_minimum_norm_solution(body):
    """A body shrunk by 3 % (necks c^2 = 2R delta spread f_v ~ c^4 over decades): the bond-
    space stage then CG on M, and plain CG on M from zero, both give the SVD pseudo-inverse
    to 1e-8 (neither leaves the range of M), and the bond-space stage needs fewer
    iterations in all."""
    c = body.mean(0)
    pos = c + 0.97 * (body - c)
    law, pairs, rij, r, M, b = system(pos, 0.0)
    ref, _ = solve_velocities(M, b, pos, pairs, law, "svd")
    its = {}
    for bs in (True, False):
        v, info = solve_velocities(M, b, pos, pairs, law, "cg", rtol=1e-12, rij=rij, bond_space=bs)
        assert np.abs(v - ref).max() < 1e-8 * np.abs(ref).max(), (bs, info)
        its[bs] = info.iterations
    assert its[True] < its[False], its


def test_floppy_network_tikhonov_approaches_pseudo_inverse(body):
    """eta = 0: the Tikhonov drag of the preconditioned/direct methods converges to the
    minimum-norm solution as the drag goes to zero."""
    law, pairs, rij, r, M, b = system(body, 0.0)
    ref, _ = solve_velocities(M, b, body, pairs, law, "svd")
    dev = [
        np.abs(solve_velocities(M, b, body, pairs, law, "splu", regularization=z)[0] - ref).max()
        for z in (1e-4, 1e-6, 1e-8)
    ]
    assert dev[0] > dev[1] > dev[2]
    assert dev[2] < 1e-4 * np.abs(ref).max()


def test_every_bond_approaches_at_fs_over_fv(body):
    """An under-constrained network (Z < 6, no state of self-stress) balances every bond
    by itself: each approaches at f_s/f_v, with any eta, and the eta > 0 solution does
    not depend on eta."""
    vs = {}
    for eta in (0.0, 0.1, 0.01):
        law, pairs, rij, r, M, b = system(body, eta)
        v, _ = solve_velocities(M, b, body, pairs, law, "cg", rtol=1e-12)
        fs, fv, _, _ = law.coefficients(r)
        e = rij / r[:, None]
        approach = (e * (v[pairs[:, 0]] - v[pairs[:, 1]])).sum(1)
        # eta > 0: f_t/f_v = eta/c^2 = 40 at the initial necks, so the normal balance is a small
        # part of the residual that CG drives to 1e-12 |b|: 1e-4 there, round-off at eta = 0
        np.testing.assert_allclose(approach, -fs / fv, rtol=1e-4 if eta > 0 else 1e-9)
        vs[eta] = v
    assert np.abs(vs[0.01] - vs[0.1]).max() < 1e-4 * np.abs(vs[0.1]).max()
    assert np.abs(vs[0.0] - vs[0.1]).max() > 0.1 * np.abs(vs[0.1]).max()  # eta = 0: a different selection


def test_two_particles_against_ode():
    """Neck growth and approach: dr/dt = -f_s(r)/f_v(r) (force balance of the pair),
    c(r) from c^2 = 2R(2R - r), integrated by SciPy; frame's Euler steps follow it."""
    from frame_dem.observables import SinteringObservable

    law = SinteringLaw(eta=0.1)
    obs = SinteringObservable(every=1)
    sim = sinter(np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]]), law, observables=[obs], max_disp=2.5e-4)
    sim.run(400)
    t_end = sim.engine.time
    sol = solve_ivp(
        lambda _, y: [-(law.coefficients(y)[0] / law.coefficients(y)[1])[0]],
        (0.0, t_end),
        [2.0],
        rtol=1e-10,
        atol=1e-12,
        dense_output=True,
        method="LSODA",
    )
    pos = sim.engine.positions
    r_end = float(np.linalg.norm(pos[1] - pos[0]))
    assert r_end < 1.85  # the neck grew: c > 0.54 R
    assert r_end == pytest.approx(float(sol.sol(t_end)[0]), abs=2e-3)
    c_end = float(law.neck(np.array([r_end]))[0])
    assert c_end == pytest.approx(float(law.neck(sol.sol(t_end))[0]), rel=5e-3)
    assert np.allclose(pos.mean(0), [1.0, 0, 0])  # the centre of mass stays put
    assert obs.steps == list(range(401))  # a sample before the first step and after every step
    assert obs.times[-1] == t_end and np.all(np.diff(obs.times) > 0)


def test_law_by_hand():
    phi = dihedral_angle(0.5)
    assert math.cos(phi) == pytest.approx(0.25)
    law = SinteringLaw(phi=phi, eta=0.1)
    fs, fv, ft, c = law.coefficients(np.array([1.9, 2.0005]))
    assert c[0] == pytest.approx(math.sqrt(0.2)) and c[1] == pytest.approx(law.c_min)
    assert fs[0] == pytest.approx(math.pi * (4 * 0.75 + math.sqrt(0.2) * math.sin(phi)))
    assert fv[0] == pytest.approx(math.pi * 0.04 / 8) and ft[0] == pytest.approx(0.1 * math.pi * 0.2 / 8)
    # Riedel: bcc porosity 0.32 at d = 2R, the neck fit (3.15), Y_s from the user
    assert bcc_porosity(2.0) == pytest.approx(1 - math.pi * math.sqrt(3) / 8) and abs(bcc_porosity(2.0) - 0.32) < 1e-3
    rl = SinteringLaw(phi=phi, model="riedel", y_s=lambda f, ph: 2.0 + 0 * f)
    fs, fv, _, c = rl.coefficients(np.array([2.0]))
    f = bcc_porosity(2.0)
    assert c[0] == pytest.approx(riedel_neck(f, phi))
    assert fs[0] == pytest.approx(math.pi ** (2 / 3) * 2.0 / (3 ** (1 / 6) * (1 - f) ** (2 / 3)))
    tab = SinteringLaw(phi=phi, model="riedel", y_s=([0.1, 0.5], [2.0, 2.0]))
    assert tab.coefficients(np.array([2.0]))[0][0] == pytest.approx(fs[0])
    # pair force (3.14) equals M's action: -P v_ij - f_s e
    rij = np.array([[1.9, 0.3, 0.0]])
    vij = np.array([[0.2, -0.5, 0.1]])
    F = law.pair_forces(rij, vij)
    e = rij[0] / np.linalg.norm(rij[0])
    fs, fv, ft, _ = law.coefficients(np.array([np.linalg.norm(rij[0])]))
    P = (fv[0] - ft[0]) * np.outer(e, e) + ft[0] * np.eye(3)
    np.testing.assert_allclose(F[0], -fs[0] * e - P @ vij[0], rtol=1e-12)


def test_disconnected_bodies_and_broken_bonds():
    """Two bodies: each keeps its centre of mass; a bond stretched past break_gap breaks
    and its body splits: M gains the null space of the new body, the solve still works."""
    law = SinteringLaw(eta=0.1, break_gap=0.05)
    pos = np.array([[0.0, 0, 0], [1.99, 0, 0], [3.98, 0.1, 0], [20, 0, 0], [21.995, 0, 0]])
    bonds = Bonds(5)
    pairs, rij, r = bonds.update(pos, law)
    assert len(pairs) == 3
    M, b = assemble(5, pairs, rij, r, law)
    v, info = solve_velocities(M, b, pos, pairs, law, "cg", rtol=1e-12)
    assert info.n_components == 2
    np.testing.assert_allclose(v[:3].mean(0), 0, atol=1e-9 * np.abs(v).max())
    np.testing.assert_allclose(v[3:].mean(0), 0, atol=1e-9 * np.abs(v).max())
    pos2 = pos.copy()
    pos2[2, 0] += 0.1  # stretch bond (1, 2) past 2R + break_gap
    pairs, rij, r = bonds.update(pos2, law)
    assert bonds.broken == 1 and len(pairs) == 2
    M, b = assemble(5, pairs, rij, r, law)
    v, info = solve_velocities(M, b, pos2, pairs, law, "cg", rtol=1e-12)
    assert info.n_components == 3 and np.all(v[2] == 0)  # the lone particle does not move
    ncomp, labels = components(5, pairs)
    np.testing.assert_allclose(remove_rigid(v, pos2, labels, ncomp, False), v, atol=1e-9 * np.abs(v).max())


def test_bad_input_is_refused():
    with pytest.raises(ValidationError, match="outside"):
        SinteringLaw(phi=4.0)
    with pytest.raises(ValidationError, match="outside"):
        SinteringLaw(phi=0.0)
    with pytest.raises(ValidationError, match="eta"):
        SinteringLaw(eta=-0.1)
    with pytest.raises(ValidationError, match="gamma_s"):
        SinteringLaw(gamma_s=-1.0)
    with pytest.raises(ValidationError, match="no neck"):
        dihedral_angle(2.5)
    with pytest.raises(ValidationError, match="Svoboda"):
        SinteringLaw(model="riedel")
    with pytest.raises(ValidationError, match="outside the Y_s table"):
        SinteringLaw(model="riedel", y_s=([0.4, 0.5], [1, 1])).coefficients(np.array([2.0]))
    with pytest.raises(ValidationError, match="riedel"):
        frame.scene("dem.sintering", model="riedel")
    with pytest.raises(ValidationError, match="etas"):
        frame.scene("dem.sintering", etas="0.1,-1")
    with pytest.raises(ValidationError, match="method"):
        sinter(np.array([[0.0, 0, 0], [2.0, 0, 0]]), SinteringLaw(), method="qr")
    with pytest.raises(ValidationError, match="no bonded pairs"):
        sinter(np.array([[0.0, 0, 0], [3.0, 0, 0]]), SinteringLaw())


def test_step_that_passes_pairs_through_each_other_stops():
    sim = sinter(np.array([[0.0, 0, 0], [2.0, 0, 0]]), SinteringLaw(), max_disp=5.0)
    with pytest.raises(SimulationError, match="step 0: bonded pair .* passed through"):
        sim.run(3)


KW = dict(
    n_particles=160,
    n_contact=1000,
    n_contact_max=2000,
    n_bond=200,
    n_steps=40,
    etas="0,0.1",
    sample_every=2,
    frame_every=10,
    shape_size=0.9,
    rho_stop=1.015,  # reached by eta = 0.1 within n_steps, not by eta = 0
)


class Killed(BaseException):
    """Stands for SIGKILL: the process ends with no checkpoint written on the way out."""


def test_scene_runs_and_resumes_exactly(tmp_path, monkeypatch):
    """dem.sintering end to end (free sintering densifies, eta = 0.1 moves nearly affinely),
    eta = 0.1 stopped by rho_stop. Interrupted by SIGINT mid-sintering (checkpoint on the
    signal) and killed in the second run before its stop (no checkpoint then), each resumed
    through the core's checkpoints: the same results (the same stop) and trajectories bit
    for bit."""
    from frame.runctl import RunInterrupted
    from frame.simulation import Simulation
    from frame.testing import interrupt_after, same_h5, same_results

    a = frame.scene("dem.sintering", **KW).run(out=str(tmp_path / "a"), progress=False)
    check_reanalysis(tmp_path / "a")  # the registry's re-analysis check (smoke_slow), on this run
    for eta in ("0", "0.1"):
        assert a[f"final_rho_ratio_eta{eta}"].value > 1.002
    t0, t1 = a["tangential_over_radial_eta0"], a["tangential_over_radial_eta0.1"]
    assert t1.value + 3 * t1.error < t0.value - 3 * t0.error  # eta = 0.1 moves more affinely
    assert os.path.exists(tmp_path / "a" / "sintering.png")
    # eta = 0.1 stops at the first sample with rho/rho0 >= rho_stop; eta = 0 runs all n_steps
    obs = frame.RunData.load(str(tmp_path / "a")).observable("sintering_eta0.1")
    rho = obs.array("rho_ratio")
    assert rho[-2] < KW["rho_stop"] <= rho[-1]
    assert a["steps_eta0.1"].value == obs.steps[-1] < KW["n_steps"] == a["steps_eta0"].value
    # staged: the stored run compared with another Arzt constant; the simulated results stay
    again = frame.analyse_run(str(tmp_path / "a"), {"arzt_c": 2.0}, write=False)
    assert again["z_arzt_final_eta0.1"].value != a["z_arzt_final_eta0.1"].value
    for k in ("final_rho_ratio_eta0.1", "tangential_over_radial_eta0", "z_inner_final_eta0", "time_to_rho_common_eta0"):
        assert again[k].value == a[k].value, k
    with interrupt_after("dem.sintering eta=0", 20), pytest.raises(RunInterrupted):
        frame.scene("dem.sintering", **KW).run(out=str(tmp_path / "b"), progress=False)
    b = frame.scene("dem.sintering", **KW).run(out=str(tmp_path / "b"), progress=False, resume=True)
    same_results(a, b, skip=("solver_seconds_per_step_eta0", "solver_seconds_per_step_eta0.1"))
    for eta in ("0", "0.1"):
        same_h5(tmp_path / "a" / f"trajectory_eta{eta}.h5", tmp_path / "b" / f"trajectory_eta{eta}.h5")
    # killed (no checkpoint on the way out) in the second run: resumed from the last checkpoint by steps
    real = Simulation._advance_steps

    def dies(self, n_steps):
        if "eta=0.1" in self.label and self._counters()[0] >= 25:
            raise Killed
        return real(self, n_steps)

    monkeypatch.setattr(Simulation, "_advance_steps", dies)
    with pytest.raises(Killed):
        frame.scene("dem.sintering", **KW).run(out=str(tmp_path / "k"), progress=False, checkpoint_every=10)
    monkeypatch.setattr(Simulation, "_advance_steps", real)
    k = frame.scene("dem.sintering", **KW).run(
        out=str(tmp_path / "k"), progress=False, resume=True, checkpoint_every=10
    )
    same_results(a, k, skip=("solver_seconds_per_step_eta0", "solver_seconds_per_step_eta0.1"))
    for eta in ("0", "0.1"):
        same_h5(tmp_path / "a" / f"trajectory_eta{eta}.h5", tmp_path / "k" / f"trajectory_eta{eta}.h5")
    # the green body read back from the first frame of a trajectory: the other eta alone, bit for bit
    c = frame.scene(
        "dem.sintering", **{**KW, "etas": "0", "green_body": str(tmp_path / "a" / "trajectory_eta0.1.h5")}
    ).run(out=str(tmp_path / "c"), progress=False)
    for k in (
        "final_rho_ratio_eta0",
        "tangential_over_radial_eta0",
        "z_inner_final_eta0",
        "steps_eta0",
        "n_particles_body",
        "rho0",
    ):
        assert c[k].value == a[k].value, k


def test_green_body_file_is_checked_before_work(tmp_path):
    import h5py

    with pytest.raises(frame.ValidationError, match="no such file"):
        frame.scene("dem.sintering", green_body=str(tmp_path / "missing.h5"))
    bad = tmp_path / "big.h5"
    with h5py.File(bad, "w") as f:
        f["particles/all/position/value"] = np.zeros((1, 4, 3)) + np.arange(4)[None, :, None] * 3.0
        f["particles/all/radius"] = np.full(4, 2.0)
    with pytest.raises(frame.ValidationError, match="radii from 2 to 2"):
        frame.scene("dem.sintering", green_body=str(bad))
    (tmp_path / "empty.h5").write_bytes(b"")
    with pytest.raises(frame.ValidationError, match="no H5MD frame"):
        frame.scene("dem.sintering", green_body=str(tmp_path / "empty.h5"))


def test_mass_scaled_pair_approaches_inertia_free_as_mass_shrinks():
    """Two bonded particles under dem_sintering + velocity Verlet: the centre of mass stays
    put (Newton's third law) and the pair distance approaches the inertia-free ODE
    dr/dt = -f_s/f_v monotonically as m -> 0."""
    from frame_dem.mass_scaling import run_mass_scaled

    law = SinteringLaw(eta=0.1)
    pos = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    t_end = 2e-5
    sol = solve_ivp(
        lambda _, y: [-(law.coefficients(y)[0] / law.coefficients(y)[1])[0]],
        (0.0, t_end),
        [2.0],
        rtol=1e-10,
        atol=1e-12,
        method="LSODA",
    )
    r_ode = float(sol.y[0, -1])
    dev = []
    for m in (1e-8, 1e-9, 1e-10):
        p, _ = run_mass_scaled(pos, law, m, [t_end])[2][-1]
        np.testing.assert_allclose(p.mean(0), pos.mean(0), atol=1e-12)
        dev.append(abs(float(np.linalg.norm(p[1] - p[0])) - r_ode))
    assert dev[0] > dev[1] > dev[2]
    assert dev[2] < 0.3 * (2.0 - r_ode)


def test_mass_scaled_step_that_passes_pairs_through_stops():
    from frame_dem.mass_scaling import mass_scaled_model

    law = SinteringLaw()
    s, ff, integ, _ = mass_scaled_model(np.array([[0.0, 0, 0], [2.0, 0, 0]]), law, 1e-12, 1e-6)
    sim = frame.Simulation(s, ff, integ, backend="numba")
    with pytest.raises(SimulationError, match=r"step \d+.*(pass through|time step)"):
        sim.run(20)


MASS_KW = dict(
    n_particles=160, n_contact=1000, n_contact_max=2000, n_bond=200, masses="1e-8,1e-9,1e-10", t_end=2e-6, n_samples=4
)


def test_mass_scan_scene_deviation_shrinks_with_mass(tmp_path):
    """The deviation of mass-scaled DEM from the inertia-free run shrinks with the mass.
    The inertia-free reference (one Simulation, a run_until per comparison time) interrupted
    after 60 % of its steps and resumed: the calls it had finished replay from the checkpoint
    and the positions at every time are those of the uninterrupted run, bit for bit."""
    from frame.runctl import RunInterrupted
    from frame.testing import interrupt_after, same_results

    res = frame.scene("dem.sintering_mass_scan", **MASS_KW).run(out=str(tmp_path / "m"), progress=False)
    check_reanalysis(tmp_path / "m")  # the registry's re-analysis check (smoke_slow), on this run
    assert res["deviation_monotone"].value
    d = res["deviations"].value
    assert d[-1] < 0.8 * d[0]
    assert res["densification_inertia_free"].value > 0.01
    assert os.path.exists(tmp_path / "m" / "mass_scan.png")
    steps = frame.RunData.load(str(tmp_path / "m")).performance["inertia_free"]["steps"]
    with interrupt_after("inertia-free", int(0.6 * steps)), pytest.raises(RunInterrupted):
        frame.scene("dem.sintering_mass_scan", **MASS_KW).run(out=str(tmp_path / "i"), progress=False)
    again = frame.scene("dem.sintering_mass_scan", **MASS_KW).run(out=str(tmp_path / "i"), progress=False, resume=True)
    same_results(res, again)
    a, b = (frame.RunData.load(str(tmp_path / x)).arrays["inertia_free/positions"] for x in ("m", "i"))
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("eta", [0.0, 0.1])
def test_solver_thread_count_independent(body, eta, monkeypatch):
    """The numba CG (chunked reductions) gives the same bits on 1 and 2 threads."""
    import numba

    from frame_dem import inertia_free

    monkeypatch.setattr(inertia_free, "SERIAL_BELOW", 0)  # threaded even for this small body
    law, pairs, rij, r, M, b = system(body, eta)
    old = numba.get_num_threads()
    try:
        out = []
        for k in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(k)
            out.append(solve_velocities(M, b, body, pairs, law, "cg", rtol=1e-10)[0])
    finally:
        numba.set_num_threads(old)
    np.testing.assert_array_equal(out[0], out[1])


@pytest.mark.slow
def test_eta0_mass_scaled_dem_approaches_the_minimum_norm_solution(body):
    """eta = 0: the floppy modes' velocities are fixed by the m -> 0 limit of mass-scaled DEM;
    it approaches the inertia-free minimum-norm (pseudo-inverse) curve, rearranging alike
    (rho_dot_t ~ rho_dot_n). About 1 min. (A selection that keeps the previous step's floppy
    velocities instead, warm-started CG, was tried: it de-densifies, rho/rho0 falling from 1.009
    to 1.006, and the DEM does not follow it.)"""
    from frame_dem.mass_scaling import run_mass_scaled
    from frame_dem.sintering import radial_tangential_rates, relative_density

    law = SinteringLaw(eta=0.0)
    t_end = 4e-6
    rho0 = relative_density(body, "box")
    ref_pos = euler_loop(body, law, 10**6, t_end=t_end, max_disp=5e-4)[0]
    ref = relative_density(ref_pos, "box") / rho0
    dev = []
    for m in (1e-9, 1e-10, 3e-11):
        q, v = run_mass_scaled(body, law, m, [t_end])[2][-1]
        dev.append(abs(relative_density(q, "box") / rho0 - ref))
        rn, rt = radial_tangential_rates(q, v)
    # measured: rho/rho0 - 1 = 0.0155; deviations 0.0065, 0.0011, 0.0014: converged to ~10 % of the
    # densification from m = 1e-10 on (the remaining difference is below the Euler error of the reference)
    assert max(dev[1:]) < min(dev[0], 0.15 * (ref - 1.0))
    assert rt / rn > 0.5  # the DEM rearranges too


CRACK_KW = dict(
    n_particles=600, n_contact=1000, n_contact_max=2000, n_bond=200, n_steps=20, sample_every=5, frame_every=10
)


def test_crack_scene_runs_and_stress_vanishes_at_eta0(tmp_path):
    """dem.sintering_crack end to end on a small clamped, notched slab. At eta = 0 every bond of
    the under-constrained network is balanced by itself (F_ij = 0 to round-off), so the local
    stress (3.24) vanishes; eta = 0.1 carries stress. The notch is seen as a crack of about
    its depth. Staged: analysed again from its run data, the same summary; interrupted
    after the middle snapshot of its second run and resumed, the same results and
    trajectories bit for bit."""
    from frame.runctl import RunInterrupted
    from frame.testing import interrupt_after, same_h5, same_results

    res = frame.scene("dem.sintering_crack", **CRACK_KW).run(out=str(tmp_path / "c"), progress=False)
    check_reanalysis(tmp_path / "c")  # the registry's re-analysis check (smoke_slow), on this run
    assert res["stress_norm_max_end_eta0"].value < 1e-5 * res["stress_norm_max_end_eta0.1"].value
    assert res["stress_norm_mean_end_eta0"].value < 1e-5 * res["stress_norm_mean_end_eta0.1"].value
    depth = res["notch_tip_depth"].value
    assert abs(res["crack_length_start_eta0.1"].value - depth) <= 2.0
    for f in ("crack_stress.png", "crack_coordination.png", "crack_length.png", "trajectory_eta0.1.h5"):
        assert os.path.exists(tmp_path / "c" / f)
    data = frame.RunData.load(str(tmp_path / "c"))
    assert data.observable("snapshots_eta0.1").steps == [0, 10]  # the start and the middle
    with interrupt_after("dem.sintering_crack eta=0.1", 15), pytest.raises(RunInterrupted):
        frame.scene("dem.sintering_crack", **CRACK_KW).run(out=str(tmp_path / "i"), progress=False)
    again = frame.scene("dem.sintering_crack", **CRACK_KW).run(out=str(tmp_path / "i"), progress=False, resume=True)
    same_results(res, again)
    for eta in ("0", "0.1"):
        same_h5(tmp_path / "c" / f"trajectory_eta{eta}.h5", tmp_path / "i" / f"trajectory_eta{eta}.h5")


@pytest.mark.slow
def test_crack_damage_grows_from_the_notch_at_eta01_only(tmp_path):
    """dem.sintering_crack default (1 610-particle slab at 48 %, notch half the height, 400
    steps): at eta = 0.1 bonds break, and they break at the notch: the share of the t = 0
    bonds lost within crack_band of the notch plane is over five times the share lost
    elsewhere, and the notch section ends with fewer bonds across it than at eta = 0; at
    eta = 0 (every bond balanced by itself: no stress) none breaks."""
    sc = frame.scene("dem.sintering_crack")
    res = sc.run(out=str(tmp_path / "c"), progress=False)
    assert res["bonds_broken_eta0"].value == 0
    near, far = res["bonds_broken_near_notch_eta0.1"], res["bonds_broken_elsewhere_eta0.1"]
    n_near, n_far = res["bonds_near_notch_start_eta0.1"].value, res["bonds_elsewhere_start_eta0.1"].value
    assert near.value >= 5, (near, far)
    assert near.value / n_near > 5 * far.value / n_far, (near, far)
    assert res["notch_section_bonds_end_eta0.1"].value < res["notch_section_bonds_end_eta0"].value


def test_inertia_free_integrator_steps_as_the_sintering_loop(body):
    """The ``inertia_free`` integrator under frame.Simulation takes the Euler steps of the
    sintering loop written out (:func:`euler_loop`) bit for bit (positions, clock, bonds),
    the t_end cut included; after the steps the engine's velocities are the solve at the
    positions reached (the next step's), bit for bit."""
    law = SinteringLaw(eta=0.1)
    q = body - body.min(0) + 2.0  # inside a free box
    pos, t, bonds, dyn, v_warm = euler_loop(q, law, 12)
    t_cut = 0.5 * (euler_loop(q, law, 11)[1] + t)  # inside the 12th step
    pos2, t2, _, _, _ = euler_loop(q, law, 12, t_end=t_cut)
    box = frame.Box(q.max(0) + 2.0, [False] * 3)
    a = sinter(q, law, box)
    a.run(12)
    np.testing.assert_array_equal(a.engine.positions, pos)
    impl = a.engine.providers("inertia_free")[0]
    assert a.engine.time == t and np.array_equal(impl.bonds.keys, bonds.keys)
    assert (impl.bonds.formed, impl.bonds.broken) == (bonds.formed, bonds.broken)
    v_next = dyn.velocities(pos, bonds, v_warm)[0]
    np.testing.assert_array_equal(a.engine.velocities, v_next)
    b = sinter(q, law, box, t_end=t_cut)
    b.run(12)
    assert b.engine.time == t2 == t_cut
    np.testing.assert_array_equal(b.engine.positions, pos2)


def test_sintering_observable_against_the_state_by_hand(body):
    """The dem_sintering row after step s: rho = N (4/3) pi / prod_a 4 <|x_a - <x_a>|> of the
    positions (3.26), Z = 2 bonds / N, and rho_dot/rho of the velocities there equal to the
    change of ln V over the next step, -(ln V(t + dt) - ln V(t)) / dt, to first order in dt."""
    from frame_dem.observables import SinteringObservable

    law = SinteringLaw(eta=0.1)
    obs = SinteringObservable(every=1, shape="box")
    sim = sinter(body, law, observables=[obs], max_disp=1e-4)
    sim.run(6)
    positions = []
    for _ in range(2):
        positions.append(sim.engine.positions.copy())
        sim.run(1)
    volume = [np.prod(4.0 * np.abs(p - p.mean(0)).mean(0)) for p in positions]
    row = {k: obs.array(k)[6] for k in obs.series}
    assert row["rho"] == pytest.approx(len(body) * 4.0 / 3.0 * math.pi / volume[0], rel=1e-12)
    assert row["z_all"] == pytest.approx(2.0 * row["n_bonds"] / len(body), rel=1e-12)
    rate = -(np.log(volume[1]) - np.log(volume[0])) / row["dt"]
    assert row["rho_dot_over_rho"] > 0
    assert row["rho_dot_over_rho"] == pytest.approx(rate, rel=1e-3)
    assert obs.times[7] - obs.times[6] == pytest.approx(row["dt"], rel=1e-12)
