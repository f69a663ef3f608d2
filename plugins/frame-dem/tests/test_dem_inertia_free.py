"""Restarts of the inertia-free solver (frame_dem.inertia_free)."""

import numpy as np


def test_amg_restart_continues_exactly(tmp_path):
    """method="amg" reuses its hierarchy for amg_reuse solves. A checkpoint in the middle
    of a reuse cycle keeps what built the hierarchy, the restart rebuilds the same one,
    and the run continues bit for bit (before, the restart built a new hierarchy at its
    first solve and the trajectory differed at the solver's tolerance)."""
    import frame
    from frame_dem.integrators import InertiaFree
    from frame_dem.sintering import SinteringLaw

    # 216 touching spheres (648 unknowns: a two-level hierarchy), a free body at eta = 0.1
    g = np.stack(np.meshgrid(*[np.arange(6) * 2.0] * 3, indexing="ij"), -1).reshape(-1, 3)
    g = g + np.random.default_rng(5).normal(0, 0.01, g.shape) + 5.0
    s = frame.System(g, frame.Box([30.0] * 3, [False] * 3), units="dem")
    ff = frame.ForceField([])
    integ = InertiaFree(dt=1e-3, law=SinteringLaw(eta=0.1), max_disp=1e-3, method="amg", amg_reuse=3)

    def sim(**kw):
        return frame.Simulation(s, ff, integ, backend="numba", **kw)

    a = sim()
    a.run(10)
    ck = str(tmp_path / "ck.h5")
    b = sim(checkpoint=ck)
    b.run(4)  # the hierarchy was built at the first solve and again 3 solves later: mid-cycle
    b.save_checkpoint(ck)
    c = sim(checkpoint=ck, restart=True)
    assert c.step == 4
    c.run(6)
    xa, xc = a.to_system().positions, c.to_system().positions
    assert np.array_equal(xa, xc), np.abs(xa - xc).max()
