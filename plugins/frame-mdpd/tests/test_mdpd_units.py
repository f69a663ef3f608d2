"""The reduced-to-SI unit mapping (4.10–4.12): a value worked by hand, round trips,
the two time routes, and bad input."""

import math

import pytest

import frame
from frame_mdpd.units import WATER, map_units


def test_water_three_molecules_by_hand():
    """Worked by hand: V_m = 18.015e-3 / (6.02214e23 x 997.05) = 3.00034e-29 m^3;
    r_c = (3.00034e-29 x 6 x 3)^(1/3) = 8.1436e-10 m; m = 3 x 18.015e-3 / N_A = 8.9744e-26 kg;
    k_BT = 1.380649e-23 x 298.15 = 4.1164e-21 J; viscosity route with eta* = 7.63:
    tau = 7.63 x 8.9744e-26 / (8.1436e-10 x 0.89e-3) = 9.4477e-13 s."""
    u = map_units(WATER, n_m=3, eta=7.63)
    assert u.length == pytest.approx(8.1436e-10, rel=1e-4)
    assert u.mass == pytest.approx(8.9744e-26, rel=2e-4)
    assert u.energy == pytest.approx(4.1164e-21, rel=2e-4)
    assert u.time == pytest.approx(9.4477e-13, rel=1e-4)
    # the matched transport coefficient comes back as the liquid's
    assert u.to_si(7.63, "viscosity") == pytest.approx(WATER.viscosity, rel=1e-12)


def test_diffusion_route_matches_the_particle_diffusion():
    """Groot-Rabone: a particle of N_m molecules diffuses at D_liquid / N_m."""
    u = map_units("water", n_m=4, route="diffusion", diffusion=0.25)
    assert u.to_si(0.25, "diffusion") == pytest.approx(WATER.diffusion / 4, rel=1e-12)
    # the two routes disagree by the ratio of the Schmidt numbers at the particle's level (a particle's
    # diffusion is the molecule's / N_m, so the liquid's Sc counts N_m times): no tau matches both
    v = map_units("water", n_m=4, route="viscosity", diffusion=0.25)
    assert u.time / v.time == pytest.approx(4 * WATER.schmidt / v.model_schmidt, rel=1e-10)


@pytest.mark.parametrize("quantity", ["length", "time", "velocity", "viscosity", "diffusion", "surface_tension"])
def test_round_trip(quantity):
    u = map_units(WATER, n_m=2.5)
    x = 3.7
    assert u.to_reduced(u.to_si(x, quantity), quantity) == pytest.approx(x, rel=1e-14)


def test_natural_time_is_rc_sqrt_m_over_kt():
    u = map_units(WATER, n_m=3)
    assert u.natural_time == pytest.approx(u.length * math.sqrt(u.mass / u.energy), rel=1e-14)
    assert u.factor("velocity") == pytest.approx(u.length / u.time, rel=1e-14)


@pytest.mark.parametrize(
    "kw, match",
    [({"n_m": 0}, "n_m"), ({"n_m": 3, "route": "speed"}, "route"), ({"n_m": 3, "eta": -1.0}, "eta")],
)
def test_bad_input(kw, match):
    with pytest.raises(frame.ValidationError, match=match):
        map_units(WATER, **kw)
    with pytest.raises(frame.ValidationError, match="unknown liquid"):
        map_units("mercury", n_m=1)
