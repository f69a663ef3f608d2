import numpy as np
import pytest

import frame


def random_gas(n, L, periodic=(True, True, True), seed=0, min_dist=0.85, types=1):
    """Random positions with no pair closer than min_dist (rejection sampling)."""
    rng = np.random.default_rng(seed)
    L = np.broadcast_to(np.asarray(L, float), (3,))
    box = frame.Box(L, periodic)
    pos = []
    while len(pos) < n:
        x = rng.random(3) * L
        if pos:
            d = box.minimum_image(np.asarray(pos) - x)
            if (d**2).sum(1).min() < min_dist**2:
                continue
        pos.append(x)
    t = rng.integers(0, types, n) if types > 1 else None
    names = [chr(65 + i) for i in range(types)]
    return frame.System(np.asarray(pos), box, types=t, type_names=names, velocities=rng.normal(scale=0.5, size=(n, 3)))


@pytest.fixture
def lj_ff():
    return frame.ForceField([frame.lj_term()])


@pytest.fixture
def small_liquid():
    """108 LJ particles at rho=0.8442 from a slightly perturbed fcc lattice."""
    pos, L = frame.fcc_lattice(3, 0.8442)
    rng = np.random.default_rng(3)
    pos = pos + rng.normal(scale=0.04, size=pos.shape)
    v = frame.maxwell_boltzmann(np.ones(len(pos)), 0.72, 5)
    return frame.System(pos, frame.Box(L), velocities=v)
