"""Shared helpers of the frame-mdpd tests (imported by the test modules)."""

import numpy as np

import frame
from frame_mdpd import DPDVelocityVerlet, mdpd_term


def random_fluid(rho, L, seed=1, kT=1.0):
    L = np.broadcast_to(np.asarray(L, float), (3,)).copy()
    n = int(round(rho * L.prod()))
    rng = np.random.default_rng(seed)
    return frame.System(
        rng.random((n, 3)) * L, frame.Box(L), velocities=frame.maxwell_boltzmann(np.ones(n), kT, seed), units="dpd"
    )


def bulk_run(
    rho,
    L,
    A,
    B,
    dt=0.01,
    gamma=18.0,
    n_warm=100,
    n_equil=500,
    n_steps=1500,
    noise="uniform",
    seed=1,
    lam=0.5,
    threads=1,
    kernel="warren",
    every=10,
):
    """Random start, warm-up at dt/4, equilibration, sampled run; returns (results, system)."""
    s = random_fluid(rho, L, seed)
    ff = frame.ForceField([mdpd_term(A=A, B=B, kernel=kernel)])
    be = frame.NumbaBackend(threads=threads)
    sim = frame.Simulation(
        s, ff, DPDVelocityVerlet(dt=0.25 * dt, gamma=gamma, seed=seed, noise=noise, lam=lam), backend=be
    )
    sim.run(n_warm)
    sim = frame.Simulation(
        sim.to_system(), ff, DPDVelocityVerlet(dt=dt, gamma=gamma, seed=seed + 1, noise=noise, lam=lam), backend=be
    )
    sim.run(n_equil)
    sim = frame.Simulation(
        sim.to_system(),
        ff,
        DPDVelocityVerlet(dt=dt, gamma=gamma, seed=seed + 2, noise=noise, lam=lam),
        backend=be,
        observables=[frame.Thermo(every=every, pressure=True)],
    )
    sim.run(n_steps)
    return sim.results(), sim.to_system()
