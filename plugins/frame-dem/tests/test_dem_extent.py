"""Extent measures (3.26), (3.32) and the 3D analogues against uniformly filled bodies."""

import numpy as np
import pytest

import frame
from frame_dem import extent

N = 200_000


def _ball(rng, n, R):
    v = rng.normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1)[:, None]
    return v * R * rng.random(n)[:, None] ** (1 / 3)


def test_rod_length_3_26():
    rng = np.random.default_rng(1)
    L = 7.3
    x = 2.0 + L * rng.random(N)
    # sampling error of (4/n) sum|x - mean|: 4 * std(|x - L/2|) / sqrt(n) = 4 * L/sqrt(48) / sqrt(n)
    tol = 5 * 4 * L / np.sqrt(48) / np.sqrt(N)
    assert abs(extent.rod_length(x) - L) < tol
    # insensitive to an outlier, unlike max - min
    y = np.append(x, 1e3)
    assert abs(extent.rod_length(y) - L) < 0.01 * L
    assert np.ptp(y) > 100 * L


def test_disc_radius_3_32():
    rng = np.random.default_rng(2)
    R = 3.0
    rho = R * np.sqrt(rng.random(N))
    phi = 2 * np.pi * rng.random(N)
    xy = np.column_stack([rho * np.cos(phi), rho * np.sin(phi)]) + [5.0, -1.0]
    tol = 5 * 1.5 * R * np.sqrt(1 / 2 - 4 / 9) / np.sqrt(N)
    assert abs(extent.disc_radius(xy) - R) < tol


def test_sphere_radius_and_volume():
    rng = np.random.default_rng(3)
    R = 2.5
    p = _ball(rng, N, R) + 10.0
    tol = 5 * 4 / 3 * R * np.sqrt(3 / 5 - 9 / 16) / np.sqrt(N)
    assert abs(extent.sphere_radius(p) - R) < tol
    assert extent.volume(p, "sphere") == pytest.approx(4 / 3 * np.pi * R**3, rel=3 * tol / R)


def test_cube_and_cylinder_volume():
    rng = np.random.default_rng(4)
    a = 4.0
    p = a * rng.random((N, 3))
    assert np.allclose(extent.box_lengths(p), a, rtol=0.005)
    assert extent.volume(p, "box") == pytest.approx(a**3, rel=0.01)
    # cylinder of radius 2, height 5 along z
    rho = 2.0 * np.sqrt(rng.random(N))
    phi = 2 * np.pi * rng.random(N)
    c = np.column_stack([rho * np.cos(phi), rho * np.sin(phi), 5.0 * rng.random(N)])
    assert extent.volume(c, "cylinder") == pytest.approx(np.pi * 4.0 * 5.0, rel=0.01)


def test_extent_errors():
    with pytest.raises(frame.ValidationError):
        extent.rod_length([])
    with pytest.raises(frame.ValidationError):
        extent.volume(np.zeros((3, 3)), "torus")


def test_extent_observable_in_a_run():
    from frame_dem.observables import ExtentObservable

    rng = np.random.default_rng(5)
    g = np.stack(np.meshgrid(*[np.arange(6)] * 3, indexing="ij"), -1).reshape(-1, 3) * 2.5
    pos = g + rng.normal(scale=0.01, size=g.shape)
    s = frame.System(pos, frame.Box([40.0] * 3, [False] * 3), arrays={"radius": np.ones(len(pos))}, units="dem")
    ff = frame.ForceField([frame.Term("dem_coube", params={})])
    obs = [
        ExtentObservable(every=5, shape="rod", axis=2, name="rod"),
        ExtentObservable(every=5, shape="volume", volume_shape="box", name="vol"),
    ]
    sim = frame.Simulation(s, ff, frame.VelocityVerlet(dt=0.01), observables=obs)
    sim.run(10)
    assert obs[0].array("extent")[-1] == pytest.approx(extent.rod_length(pos[:, 2]), rel=1e-12)
    assert obs[1].array("extent")[-1] == pytest.approx(extent.volume(pos, "box"), rel=1e-12)
    assert sim.results()["rod_log_strain"].value == pytest.approx(0.0, abs=1e-12)
