"""The cosine body force (periodic perturbation) and the viscosity it gives against
the double Poiseuille route's measured value (issue 33 item 4)."""

import numpy as np
import pytest

import frame
from frame.testing import check_reanalysis
from frame_mdpd import body_force_term
from frame_mdpd.constants import ETA


def test_cosine_body_force_is_g_cos_kz():
    rng = np.random.default_rng(4)
    L = np.array([3.0, 3.0, 7.0])
    s = frame.System(rng.random((200, 3)) * L - [0.0, 0.0, 3.0], frame.Box(L), units="dpd")  # some z < 0: wrapped
    ff = frame.ForceField([body_force_term(0.3, profile="cosine")])
    sim = frame.Simulation(s, ff, frame.VelocityVerlet(dt=0.01), backend="numba")
    st = sim.engine.fetch({"forces"})
    z = np.mod(s.positions[:, 2], L[2])
    np.testing.assert_allclose(st.forces[:, 0], 0.3 * np.cos(2 * np.pi * z / L[2]), rtol=0, atol=1e-14)
    assert np.all(st.forces[:, 1:] == 0)
    sim.close()


def test_cosine_viscosity_scene(tmp_path):
    """A 768-particle box, L_z = 8, 6 viscous times to set up the flow: eta = rho g /(V k^2)
    within 4 combined standard errors (and 15 %) of the double Poiseuille value, a flat
    temperature, no sin kz part."""
    s = frame.scene("mdpd.cosine_viscosity", **frame.scene("mdpd.cosine_viscosity").smoke_overrides)
    r = s.run(out=str(tmp_path), progress=False)
    check_reanalysis(tmp_path)
    eta = r["viscosity"]
    assert abs(eta.value - ETA.value) < 4 * np.hypot(eta.error, ETA.error), (eta, ETA.value)
    assert eta.value == pytest.approx(ETA.value, rel=0.15)
    sa = r["sine_amplitude"]
    assert abs(sa.value) < 4 * sa.error + 0.01 * r["velocity_amplitude"].value
    assert r["temperature"].value == pytest.approx(1.0, abs=0.03)
    assert (tmp_path / "mdpd_cosine_viscosity.png").exists()
