"""dem.packing interrupted in its growth stage (step 2, the ``dem_grow`` integrator
under frame.Simulation.run_until) and resumed: by SIGINT (checkpoint written on the
signal) and by a kill (no checkpoint then: the resume starts from the last one by
steps). Either way the same results and packing file as an uninterrupted run, bit
for bit."""

import os

import pytest

import frame
from frame.simulation import Simulation
from frame.testing import assert_resumes_exactly, same_h5, same_results

KW = dict(n_particles=150, relative_density=0.6, n_shake=100, n_contact=300, n_contact_max=300, shape="block")


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("packing") / "a")
    return frame.scene("dem.packing", **KW).run(out=out, progress=False), out


def test_growth_interrupted_by_sigint_resumes_exactly(uninterrupted, tmp_path):
    a, out_a = uninterrupted
    assert a["relative_density"].value == pytest.approx(0.6, abs=1e-9)
    assert_resumes_exactly("dem.packing", KW, "packing grow", 1700, tmp_path, reference=uninterrupted)


class Killed(BaseException):
    """Stands for SIGKILL: the process ends with no checkpoint written on the way out."""


def test_growth_killed_resumes_from_its_last_checkpoint_exactly(uninterrupted, tmp_path, monkeypatch):
    a, out_a = uninterrupted
    real = Simulation._advance_steps

    def dies(self, n_steps):
        if "grow" in self.label and self._counters()[0] >= 1750:
            raise Killed
        return real(self, n_steps)

    monkeypatch.setattr(Simulation, "_advance_steps", dies)
    out = str(tmp_path / "killed")
    with pytest.raises(Killed):
        frame.scene("dem.packing", **KW).run(out=out, progress=False, checkpoint_every=500)
    monkeypatch.setattr(Simulation, "_advance_steps", real)
    ck = [f for f in os.listdir(os.path.join(out, "checkpoints")) if "grow" in f]
    assert ck, os.listdir(os.path.join(out, "checkpoints"))
    b = frame.scene("dem.packing", **KW).run(out=out, progress=False, resume=True, checkpoint_every=500)
    same_results(a, b)
    same_h5(os.path.join(out_a, "packing.h5"), os.path.join(out, "packing.h5"))


FIRE_KW = dict(KW, step3="fire", n_contact=200, n_contact_max=800)


@pytest.fixture(scope="module")
def uninterrupted_fire(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("packing_fire") / "a")
    return frame.scene("dem.packing", **FIRE_KW).run(out=out, progress=False), out


@pytest.mark.parametrize("steps", [300, 400])  # between two checks, and at one (checkpoint before the check)
def test_fire_stage_interrupted_by_sigint_resumes_exactly(uninterrupted_fire, tmp_path, steps):
    """Step 3 by FIRE (``dem_fire`` in the simulation labelled ``packing contacts``):
    dt, alpha, the counters and the Z checks are in the checkpoint; the resumed run
    gives the same results (Z history included) and packing file bit for bit."""
    a, out_a = uninterrupted_fire
    assert list(a["contact_z_steps"].value) == [200, 400, 800]
    assert_resumes_exactly("dem.packing", FIRE_KW, "packing contacts", steps, tmp_path, reference=uninterrupted_fire)
    same_h5(
        os.path.join(out_a, "packing.h5"),
        os.path.join(str(tmp_path), f"interrupted-packing contacts-{steps}", "packing.h5"),
    )
