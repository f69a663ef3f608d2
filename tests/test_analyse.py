"""Staged scenes: simulate -> RunData -> analyse -> plot, and ``frame analyse`` of a stored run.

The reference for a re-analysis is the run's own ``summary.json``: with no change the
results must be equal bit for bit; a changed analysis parameter must change the results
that depend on it and leave every other one equal."""

from __future__ import annotations

import json

import numpy as np
import pytest

import frame
from frame.cli import main
from frame.registry import get_registry
from frame.rundata import RunData

TINY = ["--set", "n_cells=3", "--set", "n_equil=20", "--set", "n_steps=200", "--set", "sample_every=5"]


@pytest.fixture(scope="module")
def lj_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("lj") / "run"
    assert main(["run", "lj.fluid", *TINY, "--quiet", "--out", str(out)]) == 0
    return out


def _results(path):
    return json.load(open(path))["results"]


def test_analyse_of_a_stored_run_reproduces_its_summary_bit_for_bit(lj_run, capsys):
    assert main(["analyse", str(lj_run)]) == 0
    again = lj_run / "analyses" / "as-run" / "summary.json"
    assert _results(again) == _results(lj_run / "summary.json")
    assert (lj_run / "analyses" / "as-run" / "lj_fluid.png").exists()
    listed = json.load(open(lj_run / "manifest.json"))["files"]
    assert "analyses/as-run/summary.json" in listed  # frame's files: --overwrite may remove them


def test_a_changed_analysis_parameter_changes_only_what_depends_on_it(lj_run):
    assert main(["analyse", str(lj_run), "--set", "skip_samples=20"]) == 0
    old = _results(lj_run / "summary.json")
    new = _results(lj_run / "analyses" / "skip_samples=20" / "summary.json")
    for k in ("temperature", "pressure", "potential_energy", "energy_drift"):
        assert new[k]["value"] != old[k]["value"], k
    for k in ("rdf_first_peak", "max_momentum_change", "n_particles", "particle_steps_per_second"):
        assert new[k] == old[k], k
    # the averages of the stored samples without the first 20, computed independently
    data = RunData.load(str(lj_run))
    T = data.group("observables/thermo")["series/temperature"][20:]
    assert new["temperature"]["value"] == pytest.approx(float(np.mean(T)), rel=1e-12)


def test_analyse_refuses_a_simulation_parameter_and_a_folder_without_run_data(lj_run, tmp_path, capsys):
    assert main(["analyse", str(lj_run), "--set", "n_steps=10"]) == 2
    err = capsys.readouterr().err
    assert "not an analysis parameter" in err and "skip_samples" in err and "Traceback" not in err
    assert main(["analyse", str(tmp_path)]) == 2
    assert "no run.json" in capsys.readouterr().err


def test_simulate_and_analyse_are_separate_stages():
    sc = frame.scene("lj.fluid", n_cells=3, n_equil=10, n_steps=60, sample_every=5)
    data = sc.simulate(None, False)
    assert isinstance(data, RunData) and "thermo" in data.meta["observables"]
    res = type(sc).analyse(dict(sc.params), data)  # no scene state: the class alone
    assert res["n_particles"].value == 108
    thermo = data.observable("thermo")
    assert len(thermo.times) == 13  # steps 0, 5, ..., 60


STAGED = sorted(get_registry().scenes)  # the registry takes only scenes in three stages


def test_a_scene_without_the_stages_is_refused_at_registration():
    class Monolith(frame.Scene):
        name = "toy.monolith"
        parameters = []

    class Plugin:
        @frame.hookimpl
        def register_scenes(self, register):
            register(Monolith)

    with pytest.raises(frame.RegistryError, match="does not implement simulate and analyse"):
        frame.register_plugin(Plugin(), name="monolith-plugin")
    assert "toy.monolith" not in get_registry().scenes


def _param(name):
    slow = get_registry().scene(name).smoke_slow
    return pytest.param(name, marks=pytest.mark.slow) if slow else name


@pytest.mark.parametrize("name", [_param(n) for n in STAGED])
def test_every_staged_scene_reanalyses_to_its_summary(name, tmp_path):
    """Registry test: each staged scene, run at its smoke size, analysed again from its
    rundata.h5 gives its summary.json's results exactly."""
    cls = get_registry().scene(name)
    assert cls.smoke_overrides, f"{name}: a staged scene declares smoke_overrides for this test"
    out = tmp_path / "run"
    sc = frame.scene(name, backend_options=cls.smoke_backend_options, **cls.smoke_overrides)
    res = sc.run(out=str(out), progress=False)
    again = frame.analyse_run(str(out))
    assert _results(again.files["summary"]) == _results(out / "summary.json")
    assert set(res.scalars()) == set(again.scalars())
