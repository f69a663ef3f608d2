"""frame vs LAMMPS (DPD-MESO) on the Lucy-kernel model: forces on one
configuration, bulk pressure and slab surface tension within error bars."""

import numpy as np
import pytest

import frame
from frame_mdpd import DPDVelocityVerlet, lammps_peer, mdpd_term

OK, WHY = lammps_peer.lammps_status()
pytestmark = [pytest.mark.lammps, pytest.mark.skipif(not OK, reason=f"LAMMPS unavailable: {WHY}")]

LUCY = dict(kernel="lucy", force_weight="lammps")


def test_forces_match_lammps_one_configuration():
    rng = np.random.default_rng(11)
    L = np.array([5.0, 5.5, 6.0])
    pos = rng.random((int(6 * L.prod()), 3)) * L
    ref = lammps_peer.forces(pos, L, A=-40.0, B=25.0, r_c=1.0, r_d=0.75)
    s = frame.System(pos, frame.Box(L), units="dpd")
    sim = frame.Simulation(s, frame.ForceField([mdpd_term(**LUCY)]), frame.VelocityVerlet(dt=0.01))
    st = sim.engine.evaluate()
    rho = sim.engine.provide("mdpd_density")
    assert np.abs(rho - ref["rho"]).max() <= 1e-12 * rho.max()
    rel = np.abs(st.forces - ref["forces"]).max() / np.abs(ref["forces"]).max()
    assert rel < 1e-8, rel
    # LAMMPS 'compute pressure NULL virial' = W/V, order xx yy zz xy xz yz
    W = st.virial
    mine = np.array([W[0, 0], W[1, 1], W[2, 2], W[0, 1], W[0, 2], W[1, 2]]) / L.prod()
    assert np.allclose(mine, ref["virial"], rtol=1e-9, atol=1e-9 * np.abs(ref["virial"]).max())


def equilibrated(rho, L, n_equil, seed=2, lo=None, hi=None):
    L = np.asarray(L, float)
    n = int(round(rho * (L.prod() if lo is None else np.prod(np.asarray(hi) - np.asarray(lo)))))
    rng = np.random.default_rng(seed)
    lo = np.zeros(3) if lo is None else np.asarray(lo, float)
    hi = L if hi is None else np.asarray(hi, float)
    s = frame.System(
        lo + rng.random((n, 3)) * (hi - lo),
        frame.Box(L),
        velocities=frame.maxwell_boltzmann(np.ones(n), 1.0, seed),
        units="dpd",
    )
    ff = frame.ForceField([mdpd_term(**LUCY)])
    be = frame.NumbaBackend(threads=1)
    sim = frame.Simulation(s, ff, DPDVelocityVerlet(dt=0.0025, gamma=18.0, seed=seed), backend=be)
    sim.run(100)
    sim = frame.Simulation(sim.to_system(), ff, DPDVelocityVerlet(dt=0.01, gamma=18.0, seed=seed + 1), backend=be)
    sim.run(n_equil)
    return sim.to_system(), ff


def frame_series(system, ff, n_steps, every=10, seed=9):
    from frame_mdpd.observables import PressureTensor

    obs = PressureTensor(every=every, normal="z")
    sim = frame.Simulation(
        system,
        ff,
        DPDVelocityVerlet(dt=0.01, gamma=18.0, seed=seed, noise="gaussian"),
        backend=frame.NumbaBackend(threads=1),
        observables=[obs, frame.Thermo(every=every)],
    )
    sim.run(n_steps)
    return sim.results()


def lammps_results(system, n_steps, every=10):
    ser = lammps_peer.pressure_series(
        system.positions, system.box.lengths, system.velocities, n_steps=n_steps, sample_every=every, seed=12345
    )
    pxx, pyy, pzz, T = ser[:, 1], ser[:, 2], ser[:, 3], ser[:, 7]
    Lz = system.box.lengths[2]
    return {
        "pressure": frame.block_average((pxx + pyy + pzz) / 3),
        "temperature": frame.block_average(T),
        "surface_tension": tuple(0.5 * Lz * np.asarray(frame.block_average(pzz - 0.5 * (pxx + pyy)))),
    }


def agree(a, b, k=3.0):
    return abs(a[0] - b[0]) < k * np.hypot(a[1], b[1])


def test_bulk_pressure_matches_lammps():
    system, ff = equilibrated(6.0, [5.0] * 3, 400)
    fr = frame_series(system, ff, 3000)
    lm = lammps_results(system, 3000)
    f = (fr["pressure"].value, fr["pressure"].error)
    print(
        f"bulk rho=6 N={system.n}: frame p = {f[0]:.3f} ± {f[1]:.3f}, LAMMPS p = {lm['pressure'][0]:.3f} ± "
        f"{lm['pressure'][1]:.3f}; T {fr['temperature'].value:.4f} vs {lm['temperature'][0]:.4f}"
    )
    assert agree(f, lm["pressure"])
    assert agree((fr["temperature"].value, fr["temperature"].error), lm["temperature"])


@pytest.mark.slow
def test_slab_surface_tension_matches_lammps():
    L = [8.0, 8.0, 24.0]
    system, ff = equilibrated(6.0, L, 1500, lo=[0, 0, 7.0], hi=[8.0, 8.0, 17.0])
    fr = frame_series(system, ff, 10000)
    lm = lammps_results(system, 10000)
    f = (fr["surface_tension"].value, fr["surface_tension"].error)
    print(
        f"slab N={system.n}: frame sigma = {f[0]:.3f} ± {f[1]:.3f}, LAMMPS sigma = {lm['surface_tension'][0]:.3f} ± "
        f"{lm['surface_tension'][1]:.3f}"
    )
    assert agree(f, lm["surface_tension"])
