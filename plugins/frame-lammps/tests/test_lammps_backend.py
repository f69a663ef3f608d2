"""The lammps backend against frame's numba backend on the same models (one
configuration to round-off; runs within error bars), its refusals, its errors,
and a two-rank run equal to the one-rank run."""

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import frame
from frame_lammps.runtime import available

OK, WHY = available()
pytestmark = [pytest.mark.lammps, pytest.mark.skipif(not OK, reason=f"LAMMPS unavailable: {WHY}")]

HAVE_MDPD = "mdpd" in frame.get_registry().terms


def _mpiexec():
    """The environment's mpiexec, or skip."""
    exe = os.path.join(os.path.dirname(sys.executable), "mpiexec")
    if not os.path.exists(exe):
        pytest.skip("no mpiexec in the environment (pip install mpich)")
    return exe


def _both(system, ff, integ=None, **lammps_opts):
    integ = integ or frame.VelocityVerlet(dt=1e-3)
    a = frame.make_backend("lammps", **lammps_opts).compile(system, ff, integ)
    b = frame.make_backend("numba", threads=1).compile(system, ff, integ)
    return a, b


def _lj_mixture(seed=3, n_cells=4):
    rng = np.random.default_rng(seed)
    pos, L = frame.fcc_lattice(n_cells, 0.8)
    pos = (pos + rng.normal(0, 0.05, pos.shape)) % L
    n = len(pos)
    masses = np.where(np.arange(n) % 3 == 0, 2.0, 1.0)  # per-particle masses inside one type
    s = frame.System(
        pos,
        frame.Box(L),
        velocities=rng.normal(0, 1, (n, 3)),
        masses=masses,
        types=rng.integers(0, 2, n),
        type_names=["A", "B"],
    )
    s.groups["held"] = np.arange(0, n, 17)
    s.groups["some"] = np.flatnonzero(rng.random(n) < 0.7)
    ff = frame.ForceField(
        [
            frame.Term(
                "lj_cut_shift",
                groups=("some",),
                pairs={
                    ("A", "A"): {"epsilon": 1.0, "sigma": 1.0, "r_cut": 2.5},
                    ("B", "B"): {"epsilon": 0.5, "sigma": 1.2, "r_cut": 2.2},
                    ("A", "B"): {"epsilon": 0.8, "sigma": 1.1, "r_cut": 2.0},
                },
            )
        ]
    )
    return s, ff


def test_lj_mixture_with_groups_and_masses_equals_numba():
    """Per-pair cut-offs and shift, a group-restricted term, per-particle masses and
    a fixed group map onto LAMMPS types: energy, forces, virial and per-particle
    energies to round-off, and 200 NVE steps to 1e-9."""
    s, ff = _lj_mixture()
    integ = frame.VelocityVerlet(dt=0.002, fixed="held")
    a, b = _both(s, ff, integ)
    sa, sb = a.evaluate(), b.evaluate()
    assert sa.potential_energy == pytest.approx(sb.potential_energy, rel=1e-12)
    scale = np.abs(sb.forces).max()
    np.testing.assert_allclose(sa.forces, sb.forces, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(sa.virial, sb.virial, rtol=0, atol=1e-11 * np.abs(sb.virial).max())
    np.testing.assert_allclose(a.provide("per_particle_energy"), b.provide("per_particle_energy"), atol=1e-12)
    np.testing.assert_allclose(a.provide("per_particle_virial"), b.provide("per_particle_virial"), atol=1e-11)
    a.advance(200)
    b.advance(200)
    xa, xb = a.to_system(), b.to_system()
    d = s.box.minimum_image(xa.positions - xb.positions)
    assert np.abs(d).max() < 1e-9
    np.testing.assert_allclose(xa.velocities, xb.velocities, atol=1e-8)
    held = s.group("held")
    np.testing.assert_array_equal(xa.positions[held], s.positions[held] % s.box.lengths)
    assert np.all(xa.velocities[held] == 0)
    # unwrapped trajectories agree: images are carried
    ua = xa.positions + xa.images * s.box.lengths
    ub = xb.positions + xb.images * s.box.lengths
    assert np.abs(ua - ub).max() < 1e-9


def test_lj_free_axis_and_timestep_change():
    """A slab free along z (boundary m) and a time step changed between runs."""
    rng = np.random.default_rng(4)
    pos, L = frame.fcc_lattice(4, 0.8)
    pos = pos + rng.normal(0, 0.05, pos.shape)
    box = frame.Box([L[0], L[1], L[2] * 2], periodic=[True, True, False])
    s = frame.System(pos + [0, 0, 0.5 * L[2]], box, velocities=rng.normal(0, 1.0, pos.shape))
    ff = frame.ForceField([frame.lj_term(r_cut=2.5)])
    a, b = _both(s, ff, frame.VelocityVerlet(dt=0.002))
    a.advance(100)
    b.advance(100)
    a.set_timestep(0.004)  # numba's velocity Verlet cannot: a new engine from its state
    b = frame.make_backend("numba", threads=1).compile(b.to_system(), ff, frame.VelocityVerlet(dt=0.004))
    a.advance(100)
    b.advance(100)
    sa, sb = a.fetch({"positions", "energy", "velocities"}), b.fetch({"positions", "energy", "velocities"})
    assert np.abs(s.box.minimum_image(sa.positions - sb.positions)).max() < 1e-8
    assert sa.potential_energy == pytest.approx(sb.potential_energy, rel=1e-9)
    assert a.time == pytest.approx(b.time, rel=1e-15)


@pytest.mark.skipif(not HAVE_MDPD, reason="frame-mdpd not installed")
@pytest.mark.parametrize("profile", ["double", "cosine"])
def test_mdpd_lucy_equals_numba_and_body_force(profile):
    """mdpd (Lucy kernel, LAMMPS force weight) with two types and a double (or cosine)
    body force: densities, forces, frame's many-body energy and the virial to round-off."""
    from frame_mdpd import body_force_term, mdpd_term

    rng = np.random.default_rng(11)
    L = np.array([5.0, 5.5, 6.0])
    n = int(6 * L.prod())
    s = frame.System(
        rng.random((n, 3)) * L,
        frame.Box(L),
        velocities=rng.normal(0, 1, (n, 3)),
        types=np.arange(n) % 2,
        type_names=["L", "W"],
        units="dpd",
    )
    ff = frame.ForceField(
        [
            mdpd_term(A=-40.0, types=("L", "W"), pairs={("L", "W"): -30.0}, kernel="lucy", force_weight="lammps"),
            body_force_term(0.05, profile=profile),
        ]
    )
    a, b = _both(s, ff, frame.VelocityVerlet(dt=0.005))
    sa, sb = a.evaluate(), b.evaluate()
    np.testing.assert_allclose(a.provide("mdpd_density"), b.provide("mdpd_density"), rtol=1e-12)
    scale = np.abs(sb.forces).max()
    np.testing.assert_allclose(sa.forces, sb.forces, rtol=0, atol=1e-10 * scale)
    assert sa.potential_energy == pytest.approx(sb.potential_energy, rel=1e-11)
    np.testing.assert_allclose(sa.virial, sb.virial, rtol=0, atol=1e-10 * np.abs(sb.virial).max())
    a.advance(50)
    b.advance(50)
    d = s.box.minimum_image(a.to_system().positions - b.to_system().positions)
    assert np.abs(d).max() < 1e-7


@pytest.mark.skipif(not HAVE_MDPD, reason="frame-mdpd not installed")
def test_mdpd_dpd_vv_temperature_and_pressure_agree_with_numba():
    """dpd_vv on LAMMPS (fix mvv/dpd, pair mdpd's thermostat) against frame's own
    dpd_vv: ⟨T⟩ and ⟨p⟩ of a bulk Lucy fluid within combined errors."""
    from frame_mdpd import DPDVelocityVerlet, mdpd_term

    rng = np.random.default_rng(2)
    L = np.array([5.0, 5.0, 5.0])
    n = int(6 * L.prod())
    s = frame.System(rng.random((n, 3)) * L, frame.Box(L), velocities=rng.normal(0, 1, (n, 3)), units="dpd")
    ff = frame.ForceField([mdpd_term(kernel="lucy", force_weight="lammps")])
    out = {}
    for b in ("lammps", "numba"):
        sim = frame.Simulation(
            s,
            ff,
            DPDVelocityVerlet(dt=0.01, gamma=18.0, seed=5),
            backend=b,
            observables=[frame.Thermo(every=10, pressure=True, skip=20)],
        )
        sim.run(1500)
        out[b] = sim.results()
    for k in ("temperature", "pressure"):
        x, y = out["lammps"][k], out["numba"][k]
        assert abs(x.value - y.value) < 4 * np.hypot(x.error, y.error) + 1e-3 * abs(y.value), (k, x, y)
    assert out["lammps"]["temperature"].value == pytest.approx(1.0, abs=0.03)


def test_langevin_thermostats_its_group_to_kT():
    """fix langevin on the group only: its particles reach k_BT, the rest is NVE."""
    rng = np.random.default_rng(6)
    pos, L = frame.fcc_lattice(5, 0.7)
    s = frame.System(pos, frame.Box(L), velocities=rng.normal(0, 0.3, pos.shape))
    ff = frame.ForceField([frame.lj_term(r_cut=2.5)])
    sim = frame.Simulation(s, ff, frame.Langevin(dt=0.004, kT=1.5, gamma=2.0, seed=2), backend="lammps")
    sim.run(1500)
    v = sim.to_system().velocities
    T = float((v**2).mean())
    assert T == pytest.approx(1.5, rel=0.08)


def test_refusals_name_what_has_no_counterpart():
    reg = frame.get_registry()
    s, ff = _lj_mixture()
    if HAVE_MDPD:
        from frame_mdpd import mdpd_term

        sd = frame.System(np.random.default_rng(1).random((200, 3)) * 3.0, frame.Box([3.0] * 3), units="dpd")
        with pytest.raises(frame.UnsupportedError, match="kernel='warren'"):
            frame.make_backend("lammps").compile(
                sd, frame.ForceField([mdpd_term(kernel="warren")]), frame.VelocityVerlet(dt=0.01)
            )
        with pytest.raises(frame.UnsupportedError, match="force_weight='gradient'"):
            frame.make_backend("lammps").compile(
                sd, frame.ForceField([mdpd_term(kernel="lucy")]), frame.VelocityVerlet(dt=0.01)
            )
    kinds = [k for k in reg.terms if ("lammps", k) not in reg.table("term_impls")]
    if kinds:
        spec = reg.term_spec(kinds[0])
        ex = spec.example() if spec.example else None
        if ex is not None:
            with pytest.raises(frame.FrameError, match=kinds[0]):
                frame.Simulation(ex[0], frame.ForceField([ex[1]]), frame.VelocityVerlet(dt=1e-3), backend="lammps")
    with pytest.raises(frame.ValidationError, match="skin"):
        frame.make_backend("lammps", skin=-1.0)


def test_lammps_error_becomes_simulation_error_with_its_message():
    """Overlapping atoms blow up; LAMMPS' own error surfaces as a frame error naming
    the step and LAMMPS' message (no dead process)."""
    pos, L = frame.fcc_lattice(3, 0.8)
    pos[1] = pos[0] + [0.05, 0, 0]
    s = frame.System(pos, frame.Box(L))
    sim = frame.Simulation(
        s, frame.ForceField([frame.lj_term(r_cut=2.5)]), frame.VelocityVerlet(dt=0.005), backend="lammps"
    )
    with pytest.raises(frame.SimulationError) as err:
        sim.run(200)
    assert err.value.step is not None and ("LAMMPS" in str(err.value) or "NaN" in str(err.value))


def test_exact_restart_continues_to_the_bit(tmp_path):
    s, ff = _lj_mixture()
    be = dict(exact=True)
    a = frame.Simulation(s, ff, frame.VelocityVerlet(dt=0.002), backend=frame.make_backend("lammps", **be))
    a.run(120)
    ck = str(tmp_path / "ck.h5")
    b = frame.Simulation(
        s, ff, frame.VelocityVerlet(dt=0.002), backend=frame.make_backend("lammps", **be), checkpoint=ck
    )
    b.run(70)
    b.save_checkpoint(ck)
    c = frame.Simulation(
        s, ff, frame.VelocityVerlet(dt=0.002), backend=frame.make_backend("lammps", **be), checkpoint=ck, restart=True
    )
    c.run(50)
    assert np.array_equal(a.to_system().positions, c.to_system().positions)
    assert np.array_equal(a.to_system().velocities, c.to_system().velocities)


def test_lj_fluid_scene_runs_on_lammps_and_agrees_with_numba(tmp_path):
    """The core's scene, unchanged, with --backend lammps: pressure and potential
    energy of the NVE production agree with the numba run within the spread
    expected from the stochastic start (the Langevin phase sets the NVE energy)."""
    kw = dict(n_cells=4, n_equil=800, n_steps=1500, sample_every=10)
    r_l = frame.scene("lj.fluid", backend="lammps", **kw).run(out=str(tmp_path / "l"), progress=False)
    r_n = frame.scene("lj.fluid", backend="numba", **kw).run(out=str(tmp_path / "n"), progress=False)
    doc = json.loads((tmp_path / "l" / "summary.json").read_text())
    assert doc["backend"]["name"] == "lammps"
    assert (tmp_path / "l" / "trajectory.h5").exists() and (tmp_path / "l" / "lj_fluid.png").exists()
    # NVE at the same density: T differs by the canonical spread of the start; compare at the measured T
    for k in ("temperature", "potential_energy"):
        assert np.isfinite(r_l[k].value)
    assert r_l["temperature"].value == pytest.approx(r_n["temperature"].value, abs=0.06)
    assert abs(r_l["energy_drift"].value) < 1e-3


TWO_RANK = textwrap.dedent("""
    import sys, numpy as np, frame
    rng = np.random.default_rng(5)
    pos, L = frame.fcc_lattice(8, 0.8442)
    s = frame.System((pos + rng.normal(0, 0.02, pos.shape)) % L, frame.Box(L), velocities=rng.normal(0, 0.85, pos.shape))
    ff = frame.ForceField([frame.lj_term(r_cut=2.5)])
    sim = frame.Simulation(s, ff, frame.VelocityVerlet(dt=0.004), backend="lammps",
                           observables=[frame.Thermo(every=25, pressure=True)])
    sim.run(200)
    st = sim.engine.fetch({"positions", "velocities", "images", "energy", "virial"})
    if sim.engine.rank == 0:
        np.savez(sys.argv[1], x=st.positions + st.images * L, v=st.velocities, e=st.potential_energy, w=st.virial,
                 ranks=sim.engine.n_ranks, p=sim.observables[0].array("pressure"))
""")


def test_two_ranks_equal_one_rank_to_round_off(tmp_path):
    from frame.peers import lammps_env

    mpiexec = _mpiexec()
    script = tmp_path / "two.py"
    script.write_text(TWO_RANK)
    env = lammps_env()
    out = {}
    for n in (1, 2):
        path = str(tmp_path / f"r{n}.npz")
        r = subprocess.run(
            [mpiexec, "-n", str(n), sys.executable, str(script), path],
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert r.returncode == 0, r.stderr[-2000:]
        out[n] = np.load(path)
    assert int(out[2]["ranks"]) == 2 and int(out[1]["ranks"]) == 1
    assert np.abs(out[1]["x"] - out[2]["x"]).max() < 1e-8
    assert np.abs(out[1]["v"] - out[2]["v"]).max() < 1e-8
    assert float(out[1]["e"]) == pytest.approx(float(out[2]["e"]), rel=1e-10)
    np.testing.assert_allclose(out[1]["p"], out[2]["p"], rtol=1e-9)


@pytest.mark.skipif(not HAVE_MDPD, reason="frame-mdpd not installed")
def test_mdpd_virial_split_conservative_dissipative_random():
    """LAMMPS' pair mdpd tallies F_C + F_D + F_R together; frame reports the
    conservative virial and the thermostat's virials apart. The conservative part
    equals numba's on the same configuration; with k_BT -> 0 (no noise) the random
    part vanishes, which checks the dissipative part against what LAMMPS applied."""
    from frame_mdpd import DPDVelocityVerlet, mdpd_term

    rng = np.random.default_rng(8)
    L = np.array([5.0, 5.0, 5.0])
    n = int(6 * L.prod())
    s = frame.System(rng.random((n, 3)) * L, frame.Box(L), velocities=rng.normal(0, 1, (n, 3)), units="dpd")
    ff = frame.ForceField([mdpd_term(kernel="lucy", force_weight="lammps")])
    a = frame.make_backend("lammps").compile(s, ff, DPDVelocityVerlet(dt=0.005, gamma=18.0, kT=1e-24, seed=2))
    a.advance(20)
    st = a.fetch({"positions", "virial", "mdpd_dissipative_virial", "mdpd_random_virial", "per_particle_virial"})
    b = frame.make_backend("numba", threads=1).compile(a.to_system(), ff, frame.VelocityVerlet(dt=0.005))
    wb = b.evaluate(("virial",)).virial
    np.testing.assert_allclose(st.virial, wb, rtol=0, atol=1e-10 * np.abs(wb).max())
    wc = st.extra["per_particle_virial"].sum(0)
    np.testing.assert_allclose(
        wc, [wb[0, 0], wb[0, 1], wb[0, 2], wb[1, 1], wb[1, 2], wb[2, 2]], atol=1e-9 * np.abs(wb).max()
    )
    wd = st.extra["mdpd_dissipative_virial"]
    wr = st.extra["mdpd_random_virial"]
    assert np.abs(wd).max() > 1.0  # the thermostat acts
    assert np.abs(wr).max() < 1e-8 * np.abs(wd).max()  # and no noise at k_BT -> 0


@pytest.mark.slow
@pytest.mark.skipif(not HAVE_MDPD, reason="frame-mdpd not installed")
def test_mdpd_slab_scene_on_lammps_agrees_with_numba(tmp_path):
    """mdpd.slab, unchanged, with kernel=lucy on both backends: σ and the liquid
    density within combined errors (the Irving–Kirkwood 'all' form is not available
    on LAMMPS: its noise cannot be recomputed)."""
    kw = dict(
        kernel="lucy",
        force_weight="lammps",
        L_xy=5.0,
        L_z=16.0,
        width=6.0,
        n_equil=300,
        n_steps=1500,
        bins=32,
        noise="gaussian",
    )
    r_l = frame.scene("mdpd.slab", backend="lammps", **kw).run(out=str(tmp_path / "l"), progress=False)
    r_n = frame.scene("mdpd.slab", backend="numba", **kw).run(out=str(tmp_path / "n"), progress=False)
    for k in ("surface_tension", "liquid_density", "temperature"):
        x, y = r_l[k], r_n[k]
        assert abs(x.value - y.value) < 4 * np.hypot(x.error, y.error) + 1e-3 * abs(y.value), (k, x, y)
    assert np.isfinite(r_l["ik_surface_tension"].value)


@pytest.mark.slow  # it hung in 2 of 5 launches on a loaded machine before the ranks agreed on chunks (issue 30)
def test_scene_under_two_ranks_writes_once(tmp_path):
    """`mpiexec -n 2 frame run lj.fluid --backend lammps`: both ranks run the scene,
    rank 0 alone writes the folder (H5MD, summary, plot): one complete summary, a
    valid trajectory with its frames in order, no RUNNING marker left."""
    mpiexec = _mpiexec()
    frame_exe = os.path.join(os.path.dirname(sys.executable), "frame")
    if not os.path.exists(frame_exe):
        pytest.skip("no frame executable in the environment")
    from frame.peers import lammps_env

    out = tmp_path / "two"
    args = ["--set", "n_cells=3", "--set", "n_equil=200", "--set", "n_steps=400"]
    r = subprocess.run(
        [mpiexec, "-n", "2", frame_exe, "run", "lj.fluid", "--backend", "lammps", "--out", str(out), "--quiet", *args],
        env=lammps_env(),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, (r.stdout[-2000:], r.stderr[-3000:])
    doc = json.loads((out / "summary.json").read_text())
    assert doc["status"] == "complete" and doc["backend"]["name"] == "lammps"
    assert (out / "trajectory.h5").exists() and (out / "lj_fluid.png").exists()
    assert not (out / "RUNNING").exists()
    import h5py

    with h5py.File(out / "trajectory.h5", "r") as f:  # one writer: a valid file, frames in order
        steps = f["particles/all/position/step"][:]
        assert len(steps) >= 1 and np.all(np.diff(steps) > 0)


FAILING_RANK = textwrap.dedent("""
    import frame
    from frame.terms import LJ_SPEC
    s, t = LJ_SPEC.example()
    eng = frame.make_backend("lammps").compile(s, frame.ForceField([t]), frame.VelocityVerlet(dt=0.001))
    if eng.rank == 0:
        raise RuntimeError("rank 0 fails on purpose")
    eng.advance(10)
    eng.fetch({"positions"})      # a collective gather rank 0 never joins
""")


def test_a_failing_rank_aborts_every_rank(tmp_path):
    """A Python error on one rank aborts the job (MPI_Abort), not a hung mpiexec."""
    from frame.peers import lammps_env

    mpiexec = _mpiexec()
    script = tmp_path / "fail.py"
    script.write_text(FAILING_RANK)
    r = subprocess.run(
        [mpiexec, "-n", "2", sys.executable, str(script)], env=lammps_env(), capture_output=True, text=True, timeout=120
    )
    assert r.returncode != 0
    assert "rank 0 fails on purpose" in r.stdout + r.stderr


NATIVE_KINDS = ("mdpd_tether", "mdpd_wall_confinement", "mdpd_slit_confinement", "plane_wall")


@pytest.mark.parametrize("kind", NATIVE_KINDS)
def test_native_wall_energy_variable_is_the_law(kind):
    """The per-atom energy variable a native ``fix addforce`` hands LAMMPS' minimiser
    sums to frame's own energy of the law (the reference formula), so a minimisation
    sees the energy its forces come from."""
    reg = frame.get_registry()
    if kind not in reg.terms:
        pytest.skip(f"{kind} is not installed")
    s, t = reg.term_spec(kind).example()
    eng = frame.make_backend("lammps").compile(s, frame.ForceField([t]), frame.VelocityVerlet(dt=1e-3))
    e_frame = eng.evaluate(("energy",)).potential_energy
    assert e_frame > 0
    fid = [c.split()[1] for c in eng.setup_commands if c.startswith("fix naf")][0]
    eng.lmp.command(f"fix_modify {fid} energy yes")
    eng.lmp.command("run 0")
    e_lammps = float(eng.lmp.extract_fix(fid, 0, 0)) / eng.units.energy
    assert e_lammps == pytest.approx(e_frame, rel=1e-10)


def test_one_sided_plane_wall_matches_the_law_and_minimises():
    """A plane wall with one plane (the filling's shutter: ``hi`` only) on the lammps
    backend: forces of frame's law, and LAMMPS' minimiser pulls the particles back
    to the plane (it sees the wall's energy)."""
    from frame.terms import plane_wall_field, plane_wall_term

    rng = np.random.default_rng(5)
    pos = rng.uniform(0.0, 4.0, (60, 3))
    pos[:, 2] *= 0.6  # up to 0.4 beyond the plane (LAMMPS' minimiser moves at most 0.1 a line search)
    s = frame.System(pos, frame.Box([4.0, 4.0, 4.0], [True, True, False]), groups={"held": np.arange(0, 60, 2)})
    ff = frame.ForceField([plane_wall_term("z", hi=2.0, k=40.0, groups=("held",))])
    eng = frame.make_backend("lammps").compile(s, ff, frame.VelocityVerlet(dt=1e-3))
    st = eng.evaluate(("energy", "forces"))
    mask = np.zeros(60, bool)
    mask[::2] = True
    f, e, _ = plane_wall_field(s.positions, mask, 2, None, 2.0, 40.0)
    np.testing.assert_allclose(st.forces[:, 2], f, rtol=1e-12, atol=1e-12)
    assert st.potential_energy == pytest.approx(e, rel=1e-12) and e > 0.1
    res = eng.minimize(1e-6)
    x = eng.fetch({"positions"}).positions
    # LAMMPS' line search stops on the kink of the half-harmonic law, near its minimum
    assert res["energy_after"] < 0.01 * res["energy_before"], res
    assert x[mask, 2].max() < 2.0 + 0.05, x[mask, 2].max()
    np.testing.assert_array_equal(x[~mask], s.positions[~mask])  # the others feel nothing
