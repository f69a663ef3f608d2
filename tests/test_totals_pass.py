"""A sampling pass that needs only the total energy and virial (Thermo) takes the
numba LJ kernel's totals path; the totals equal the per-particle path's, and an
observable that needs per-particle values still gets the half-and-half split."""

import numpy as np
import pytest

import frame
from frame.backends.base import force_pass_needs


def test_need_flags():
    assert force_pass_needs({"energy", "virial"}) == {"energy", "virial"}
    assert "per_particle" in force_pass_needs({"per_particle_virial"})
    assert "per_particle" in force_pass_needs({"mdpd_density"})


def test_totals_path_equals_per_particle_path():
    sim = frame.scene("lj.fluid", n_cells=12, n_equil=0, n_steps=10).build(backend=frame.NumbaBackend(threads=1))
    assert sim.engine.neighbors().chunk_start is None  # the coloured kernels (not the small-grid path)
    sim.run(30)
    eng = sim.engine
    eng.per_particle = False
    eng.compute_forces(True, True)
    e_t, w_t, f_t = eng.energy, eng.virial.copy(), eng.force.copy()
    assert eng.terms[0].provide("per_particle_virial", eng) is None  # the split was not formed
    eng.per_particle = True
    eng.compute_forces(True, True)
    assert e_t == pytest.approx(eng.energy, rel=1e-12)
    np.testing.assert_allclose(w_t, eng.virial, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(f_t, eng.force, rtol=1e-12, atol=1e-12)  # fastmath may round differently
    pp = eng.terms[0].provide("per_particle_virial", eng)
    assert pp is not None and pp.sum(axis=0)[0] == pytest.approx(eng.virial[0, 0], rel=1e-12)


def test_observable_needing_per_particle_values_gets_them():
    class PerAtom(frame.Observable):
        name = "per_atom"
        requires = frozenset({"per_particle_energy", "energy"})

        def sample(self, st):
            self.ok = abs(st.extra["per_particle_energy"].sum() - st.potential_energy) < 1e-9 * abs(st.potential_energy)
            return {}

        def results(self):
            return {}

    obs = PerAtom(every=5)
    sim = frame.scene("lj.fluid", n_cells=4, n_equil=0, n_steps=10).build(observables=[obs, frame.Thermo(every=5)])
    sim.run(20)
    assert obs.ok
