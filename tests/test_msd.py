"""The MSD observable against Einstein's relation for free Langevin particles, where
D = k_B T / (m gamma) exactly, and its resume and re-analysis from stored data."""

import numpy as np
import pytest

import frame


def _free_gas(n=800, L=8.0, seed=2):
    rng = np.random.default_rng(seed)
    s = frame.System(rng.random((n, 3)) * L, frame.Box([L, L, L]), masses=2.0)
    s.velocities = frame.maxwell_boltzmann(s.masses, 1.0, seed)
    return s


def _run(system, n_steps=1500, gamma=1.0, dims="xyz"):
    # a weak LJ at a cut-off below any encounter's distance scale: the particles move freely
    ff = frame.ForceField([frame.lj_term(epsilon=1e-12, sigma=0.01, r_cut=0.03)])
    msd = frame.MSD(every=20, dims=dims)
    integ = frame.Langevin(dt=0.01, kT=1.0, gamma=gamma, seed=4)
    sim = frame.Simulation(system, ff, integ, observables=[msd], backend="numba")
    sim.run(n_steps)
    sim.close()
    return msd


def test_free_langevin_diffusion_is_kt_over_m_gamma():
    """Einstein: D = kT / (m gamma) = 1 / (2 x 1) = 0.5 [length^2/time], fitted over the
    last half of t = 15 >> 1/gamma = 1 (the ballistic start is left out); a factor 2 off
    (gamma or the 6 t of 3 dimensions) is 15 errors away."""
    msd = _run(_free_gas())
    res = msd.results()
    d = res["diffusion"]
    assert d.error > 0
    assert abs(d.value - 0.5) < max(4 * d.error, 0.015), (d.value, d.error)
    assert d.error < 0.03


def test_lateral_diffusion_uses_two_dimensions():
    """dims='xy': the slope divided by 4 t, the same D."""
    d = _run(_free_gas(seed=5), dims="xy").results()["diffusion"]
    assert abs(d.value - 0.5) < max(4 * d.error, 0.02), (d.value, d.error)


def test_msd_rebuilt_from_its_state_gives_the_same_results():
    msd = _run(_free_gas(n=200), n_steps=200)
    again = frame.MSD.from_data("msd", msd.get_state(), msd.context())
    assert again.results()["diffusion"].value == msd.results()["diffusion"].value


@pytest.mark.parametrize("kw", [{"groups": 1}, {"dims": "xq"}, {"dims": "xx"}, {"fit": 0.0}])
def test_msd_bad_input_is_refused(kw):
    with pytest.raises(frame.ValidationError, match="msd"):
        frame.MSD(**kw)
