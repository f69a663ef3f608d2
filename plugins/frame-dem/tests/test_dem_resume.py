"""dem.pressing interrupted (Ctrl-C) mid-production and in the packing it
starts from, then resumed: the same results and trajectory as an
uninterrupted run, bit for bit (its stop criterion runs through run_until)."""

import pytest

import frame
from frame.testing import assert_resumes_exactly

KW = dict(n_particles=150, n_contact=200, max_time=30.0, sample_every=20, frame_every=200)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("press") / "a")
    return frame.scene("dem.pressing", **KW).run(out=out, progress=False), out


@pytest.mark.parametrize("label,steps", [("dem.pressing", 700), ("run", 100)])
def test_interrupted_pressing_resumes_exactly(uninterrupted, tmp_path, label, steps):
    assert_resumes_exactly("dem.pressing", KW, label, steps, tmp_path, reference=uninterrupted)
