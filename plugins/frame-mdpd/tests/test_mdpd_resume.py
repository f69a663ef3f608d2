"""mdpd.slab interrupted in equilibration and in production, then resumed:
the same results and trajectory as an uninterrupted run, bit for bit."""
import os

import pytest

import frame
from frame.testing import interrupt_after, same_h5, same_results

KW = dict(L_xy=4.0, L_z=12.0, width=4.0, n_warm=20, n_equil=200, n_steps=400, frame_every=100)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("slab") / "a")
    return frame.scene("mdpd.slab", **KW).run(out=out, progress=False), out


@pytest.mark.parametrize("label,steps", [("equilibrate", 120), ("mdpd.slab", 250)])
def test_interrupted_slab_resumes_exactly(uninterrupted, tmp_path, label, steps):
    a, out_a = uninterrupted
    out = str(tmp_path / "b")
    with interrupt_after(label, steps), pytest.raises(frame.RunInterrupted):
        frame.scene("mdpd.slab", **KW).run(out=out, progress=False)
    b = frame.scene("mdpd.slab", **KW).run(out=out, progress=False, resume=True)
    same_results(a, b)
    same_h5(os.path.join(out_a, "trajectory.h5"), os.path.join(out, "trajectory.h5"))
