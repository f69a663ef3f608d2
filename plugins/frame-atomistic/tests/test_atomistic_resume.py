"""atomistic.propane.slab interrupted and resumed on OpenMM.

What is reproducible (stated in the plugin README): on the Reference platform
a resumed run continues bit for bit; on the CPU platform two runs agree bit
for bit only with one thread (``reproducible=true``, or ``--backend-option threads=1``), and a resume on CPU
continues from the exact checkpointed state (OpenMM's own checkpoint) but
not bit for bit: the CPU platform rebuilds and reorders its neighbour list
at the restore, so forces differ at round-off and the trajectory drifts
apart chaotically (as any two MD runs do), with the same statistics."""

import numpy as np

import frame
from frame.testing import assert_resumes_exactly, same_h5, same_results

KW = dict(
    n_molecules=120,
    lateral=2.2,
    n_equil=200,
    n_steps=600,
    sample_every=20,
    frame_every=100,
    virial_every=10,
    test_area_every=10,
)
#: the Reference platform: a backend option (--backend-option platform=Reference), not a scene parameter
REFERENCE = {"platform": "Reference"}


def test_resume_on_reference_is_exact(tmp_path):
    kw = {**KW, "n_equil": 100, "n_steps": 300}
    assert_resumes_exactly("atomistic.propane.slab", kw, "NVE", 150, tmp_path, backend_options=REFERENCE)


def test_cpu_one_thread_runs_are_identical_and_recorded(tmp_path):
    runs = [
        frame.scene("atomistic.propane.slab", reproducible=True, **KW).run(out=str(tmp_path / k), progress=False)
        for k in "ab"
    ]
    same_results(*runs)
    same_h5(str(tmp_path / "a" / "trajectory.h5"), str(tmp_path / "b" / "trajectory.h5"))
    import json

    eng = json.load(open(tmp_path / "a" / "summary.json"))["provenance"]["engines"]
    assert eng and all(
        e["platform"] == "CPU" and e["threads"] == "1" and e["deterministic_forces"] == "true" for e in eng
    )


def test_trajectory_has_every_site_in_nm(tmp_path):
    import h5py

    frame.scene("atomistic.propane.slab", backend_options=REFERENCE, **{**KW, "n_steps": 200}).run(
        out=str(tmp_path / "t"), progress=False
    )
    with h5py.File(tmp_path / "t" / "trajectory.h5") as f:
        pos = f["particles/all/position/value"]
        assert pos.shape[1:] == (3 * KW["n_molecules"], 3) and pos.attrs["unit"] == "nm"
        assert f["particles/all/species"].shape == (3 * KW["n_molecules"],)
        edges = f["particles/all/box/edges/value"][()]
        assert np.all(pos[()] >= -1e-9) and np.all(pos[()] <= edges[:, None, :] + 1e-9)
