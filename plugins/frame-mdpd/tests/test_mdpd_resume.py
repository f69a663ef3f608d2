"""mdpd.slab interrupted in equilibration and in production, then resumed:
the same results and trajectory as an uninterrupted run, bit for bit."""

import pytest

import frame
from frame.testing import assert_resumes_exactly

KW = dict(L_xy=4.0, L_z=12.0, width=4.0, n_warm=20, n_equil=200, n_steps=400, frame_every=100)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("slab") / "a")
    return frame.scene("mdpd.slab", **KW).run(out=out, progress=False), out


@pytest.mark.parametrize("label,steps", [("equilibrate", 120), ("mdpd.slab", 250)])
def test_interrupted_slab_resumes_exactly(uninterrupted, tmp_path, label, steps):
    assert_resumes_exactly("mdpd.slab", KW, label, steps, tmp_path, reference=uninterrupted)
