"""Memory known before work (issue 30, finding 4): every scene estimates its peak memory
from its parameters; runs and dry runs that do not fit are refused before the output
folder exists and before anything is allocated; the estimate bounds a measured peak.

No test here allocates much: the refusals run with the scene's work replaced by a trap
(the test fails, instead of allocating, if the guard lets a run through), and the
measured runs are small."""

import json

import pytest

import frame
from frame.cli import main
from frame.memory import GIB, MIB, available, human, parse_bytes
from frame.testing import peak_rss_increase

FINDING = [
    ("lj.fluid", ["--set", "n_cells=1000"], "n_cells", None),
    ("dem.packing", ["--set", "n_particles=1e9"], "n_particles", "frame_dem"),
    ("mdpd.slab", ["--set", "L_xy=2000"], "L_xy", "frame_mdpd"),
    ("mdpd.bulk", ["--set", "L=1000", "--dry-run"], "L", "frame_mdpd"),
]


@pytest.fixture
def no_work(monkeypatch):
    """A scene that starts its work fails the test (nothing is built or allocated)."""

    def trap(self, out, progress):
        raise AssertionError(f"{self.name}: the work started although the memory guard should refuse it")

    monkeypatch.setattr(frame.Scene, "_work", trap)
    monkeypatch.setenv("FRAME_MEMORY_AVAILABLE", "16G")


@pytest.mark.parametrize("scene,args,param,plugin", FINDING, ids=[f[0] for f in FINDING])
def test_the_commands_of_the_finding_are_refused_before_work(tmp_path, capsys, no_work, scene, args, param, plugin):
    if plugin:
        pytest.importorskip(plugin)
    out = tmp_path / "run"
    assert main(["run", scene, *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err  # one line
    assert err.startswith(f"frame: error: {scene}: about "), err
    assert f"({param}=" in err and f"lower {param}" in err and "16 GiB available" in err, err
    assert not out.exists()


def test_the_refusal_says_what_is_needed_and_what_is_available(no_work):
    sc = frame.scene("lj.fluid", n_cells=1000)
    with pytest.raises(frame.ValidationError) as e:
        sc.run(out=None, progress=False)
    msg = str(e.value)
    assert msg.startswith("lj.fluid: about ") and "TiB needed (n_cells=1000 → 4.0e9 particles)" in msg, msg
    assert msg.endswith("16 GiB available (FRAME_MEMORY_AVAILABLE): lower n_cells"), msg
    with pytest.raises(frame.ValidationError, match="lower n_cells"):
        sc.dry_run(out=None)


def test_a_run_is_refused_before_its_output_folder_is_created(tmp_path, monkeypatch):
    monkeypatch.setenv("FRAME_MEMORY_AVAILABLE", "1M")  # even a tiny run does not fit in 1 MiB
    out = tmp_path / "a" / "b"
    sc = frame.scene("lj.fluid", n_cells=3, n_equil=10, n_steps=20)
    with pytest.raises(frame.ValidationError, match=r"lj.fluid: about .* needed .* 1 MiB available"):
        sc.run(out=str(out), progress=False)
    assert not (tmp_path / "a").exists()


def test_the_dry_run_prints_the_estimate(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("FRAME_MEMORY_AVAILABLE", raising=False)
    out = tmp_path / "dry"
    assert main(["run", "lj.fluid", "--set", "n_cells=3", "--set", "n_equil=10", "--dry-run", "--out", str(out)]) == 0
    o = capsys.readouterr()
    doc = json.loads(o.out)
    mem = doc["memory"]
    assert doc["estimated_peak_bytes"] == mem["peak_bytes"] > 0
    assert mem["particles"] == 108 == doc["n_particles"]
    assert mem["peak_bytes"] == sum(t["bytes"] for t in mem["terms"].values())
    assert mem["available_source"] in ("MemAvailable", "sysconf", "cgroup memory.max")
    assert f"peak memory about {mem['peak']} ({mem['available']} available)" in o.err
    assert not out.exists()


def test_the_memory_available():
    assert parse_bytes("8G") == 8 * GIB and parse_bytes("512MiB") == 512 * MIB and parse_bytes("1000") == 1000
    for bad in ("lots", "-1G", "0"):
        with pytest.raises(frame.ValidationError, match="FRAME_MEMORY_AVAILABLE"):
            parse_bytes(bad)
    n, source = available()
    import os

    assert 0 < n <= os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    assert source in ("MemAvailable", "sysconf", "cgroup memory.max", "FRAME_MEMORY_AVAILABLE")
    assert human(180 * GIB) == "180 GiB" and human(1.5 * MIB) == "1.5 MiB"


@pytest.mark.parametrize("preset", ["default", "paper"])
def test_every_scene_estimates_its_memory_from_its_parameters(preset):
    for name, cls in sorted(frame.get_registry().scenes.items()):
        sc = cls(preset=preset)
        n = sc.estimated_particles()
        assert isinstance(n, int) and n > 0, name
        est = sc.estimated_memory()
        assert est["particles"] == n, name
        assert est["peak_bytes"] == sum(t["bytes"] for t in est["terms"].values()) > sc.memory_runtime, name
        names = {p.name for p in cls.parameters}
        assert set(sc.size_parameters) <= names and set(est["parameters"]) <= names, name
        t = est["terms"]
        drives = t[est["driver"]]["bytes"] + (t["neighbour_list"]["bytes"] if est["driver"] == "particles" else 0)
        assert est["driver"] not in ("runtime", "neighbour_list"), name
        assert drives >= max(b["bytes"] for k, b in t.items() if k not in ("runtime", "particles")), name


def test_the_estimated_particles_are_those_the_scene_builds():
    sc = frame.scene("lj.fluid", n_cells=5)
    assert sc.estimated_particles() == sc.make_system().n == 500
    pytest.importorskip("frame_atomistic")
    cases = [
        ("atomistic.propane.slab", {"n_molecules": 150}),
        ("atomistic.propane.viscosity", {"n_molecules": 150}),
        ("atomistic.propane_gold.slit", {"cells": 7, "width": 2.4}),
        ("atomistic.propane_gold.slit", {"cells": 7, "width": 3.0, "surface": "prewet"}),
        ("atomistic.capillary_filling", {"width": 2.6, "cells_y": 7, "slit_length": 2.5, "reservoir_length": 4.0}),
        ("atomistic.contact_line", {"width": 3.5, "wall_length": 9.0, "slug_length": 5.0}),
        ("atomistic.contact_line", {"width": 3.5, "wall_length": 9.0, "slug_length": 5.0, "gold": "eam"}),
    ]
    for name, kw in cases:
        sc = frame.scene(name, **kw)
        assert sc.estimated_particles() == sc.build_system().n, (name, kw)


def test_a_large_map_is_refused_naming_its_bins(no_work):
    pytest.importorskip("frame_mdpd")
    sc = frame.scene("mdpd.meniscus", dx=0.05, dz=0.05, block=1, n_steps=10**6, sample_every=1)
    with pytest.raises(frame.ValidationError, match=r"mdpd.meniscus: about .* needed \(dx=0.05, dz=0.05, block=1 → "):
        sc.run(out=None, progress=False)


#: one small, short run per family: (scene, overrides); the runs write their folder and plots
SMALL = {
    "lj": ("lj.fluid", {"n_cells": 12, "n_equil": 20, "n_steps": 40, "sample_every": 5}),
    "mdpd": ("mdpd.bulk", {"L": 10.0, "scan": "", "n_warm": 5, "n_equil": 5, "n_steps": 20, "sample_every": 5}),
    "dem": ("dem.packing", {"n_particles": 2000, "n_shake": 20, "ds": 0.005, "n_contact": 50, "n_contact_max": 100}),
    "atomistic": (
        "atomistic.propane.viscosity",
        {"n_molecules": 1000, "n_equil": 10, "n_transient": 0, "n_steps": 40, "sample_every": 10, "stress_every": 20},
    ),
}


@pytest.mark.parametrize("family", sorted(SMALL))
def test_the_estimate_bounds_the_measured_peak_of_a_small_run(family):
    name, kw = SMALL[family]
    if "." in name and not name.startswith("lj"):
        pytest.importorskip({"mdpd": "frame_mdpd", "dem": "frame_dem", "atomistic": "frame_atomistic"}[family])
    r = peak_rss_increase(name, kw)
    est, got = r["estimate"]["peak_bytes"], r["increase"]
    assert got <= est <= 20 * got, f"{name}: measured +{human(got)}, estimated {human(est)}"
