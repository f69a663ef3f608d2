"""Memory known before work in the DEM scenes (issue 30, finding 4): a green_body file is
checked against its declared sizes before anything is read, and may not read other files
(links, virtual datasets, external storage); the solver's memory is part of the estimate.

Nothing here allocates much: the crafted files declare large datasets without data, and
the refusals are checked with h5py's reads replaced by a trap."""

import os

import h5py
import numpy as np
import pytest

import frame
from frame.cli import main


@pytest.fixture
def no_reads(monkeypatch):
    """Reading a dataset's data fails the test (the checks must use the metadata alone)."""

    def trap(self, *args, **kw):
        raise AssertionError(f"{self.name}: data read although the file should be refused first")

    monkeypatch.setattr(h5py.Dataset, "__getitem__", trap)
    monkeypatch.setattr(h5py.Dataset, "read_direct", trap)
    monkeypatch.setenv("FRAME_MEMORY_AVAILABLE", "16G")


def good_body(path, n=8):
    """A small valid green body: n centres 2.5 R apart, radii 1."""
    with h5py.File(path, "w") as f:
        f["particles/all/position/value"] = (np.arange(n)[:, None] * [2.5, 0.0, 0.0])[None]
        f["particles/all/radius"] = np.ones(n)
    return path


def test_a_green_body_declaring_a_billion_particles_is_refused_before_reading(tmp_path, capsys, no_reads):
    path = tmp_path / "huge.h5"
    with h5py.File(path, "w") as f:  # chunked, compressed, nothing written: the shape alone is declared
        f.create_dataset(
            "particles/all/position/value",
            shape=(1, 10**9, 3),
            dtype="f8",
            chunks=(1, 4096, 3),
            compression="gzip",
        )
    assert os.path.getsize(path) < 100_000
    with pytest.raises(frame.ValidationError) as e:
        frame.scene("dem.sintering", green_body=str(path))
    msg = str(e.value)
    assert "declares 1.0e9 particles" in msg and "1x1000000000x3 positions" in msg, msg
    assert "16 GiB available" in msg and "use a smaller green body" in msg, msg
    out = tmp_path / "run"
    assert main(["run", "dem.sintering", "--set", f"green_body={path}", "--dry-run", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "declares 1.0e9 particles" in err and "Traceback" not in err, err
    assert not out.exists()


def test_a_green_body_with_a_huge_chunk_is_refused(tmp_path, no_reads, monkeypatch):
    monkeypatch.setenv("FRAME_MEMORY_AVAILABLE", "2G")
    path = tmp_path / "chunk.h5"
    with h5py.File(path, "w") as f:  # 4 particles, but one read decompresses a 3 GiB chunk
        f.create_dataset(
            "particles/all/position/value",
            shape=(1, 4, 3),
            maxshape=(None, None, 3),
            dtype="f8",
            chunks=(1, 2**27, 3),
        )
    with pytest.raises(
        frame.ValidationError, match=r"declares 4 particles .*reading them takes 3 GiB.*2 GiB available"
    ):
        frame.scene("dem.sintering", green_body=str(path))


def test_a_green_body_may_not_read_other_files(tmp_path, no_reads):
    target = good_body(tmp_path / "elsewhere.h5")
    cases = {}
    cases["external link"] = tmp_path / "ext.h5"
    with h5py.File(cases["external link"], "w") as f:
        f["particles/all/position"] = h5py.ExternalLink(str(target), "/particles/all/position")
    cases["soft link"] = tmp_path / "soft.h5"
    with h5py.File(cases["soft link"], "w") as f:
        f["data/value"] = np.zeros((1, 4, 3))
        f["particles/all/position/value"] = h5py.SoftLink("/data/value")
    cases["virtual dataset"] = tmp_path / "vds.h5"
    layout = h5py.VirtualLayout(shape=(1, 8, 3), dtype="f8")
    layout[:] = h5py.VirtualSource(str(target), "particles/all/position/value", shape=(1, 8, 3))
    with h5py.File(cases["virtual dataset"], "w") as f:
        f.create_virtual_dataset("particles/all/position/value", layout)
    raw = tmp_path / "raw.bin"
    raw.write_bytes(np.zeros(24).tobytes())
    cases["external files"] = tmp_path / "external.h5"
    with h5py.File(cases["external files"], "w") as f:
        f.create_dataset("particles/all/position/value", shape=(1, 8, 3), dtype="f8", external=[(str(raw), 0, 192)])
    for what, path in cases.items():
        with pytest.raises(frame.ValidationError, match=what) as e:
            frame.scene("dem.sintering", green_body=str(path))
        assert "green_body" in str(e.value), str(e.value)


def test_a_small_green_body_is_read_and_counted(tmp_path):
    path = good_body(tmp_path / "ok.h5", n=8)
    sc = frame.scene("dem.sintering", green_body=str(path))
    assert sc.estimated_particles() == sc.body_particles() == 8
    assert sc.green_body().shape == (8, 3)


def test_the_dense_solver_is_refused_by_its_size(monkeypatch):
    monkeypatch.setenv("FRAME_MEMORY_AVAILABLE", "16G")
    sc = frame.scene("dem.sintering", n_particles=100_000, method="svd")
    est = sc.estimated_memory()
    assert est["driver"] == "solver" and est["terms"]["solver"]["bytes"] > 100 * 1024**3
    with pytest.raises(frame.ValidationError, match=r"dem.sintering: about .*dense SVD.*: lower n_particles or use"):
        sc.run(out=None, progress=False)
    assert frame.scene("dem.sintering", n_particles=100_000).check_memory()["driver"] == "particles"


def test_the_pressing_die_is_counted_from_its_block():
    from frame_dem.pressing import die_block

    sc = frame.scene("dem.pressing", n_particles=3000)
    n, f = die_block(3000, sc.params["relative_density"])
    assert sc.estimated_particles() == n and n > 3000 * 4 / np.pi and f >= sc.params["relative_density"]
