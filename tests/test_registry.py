"""Plugins: by hand, through entry points, and duplicate names."""

import subprocess
import sys
import textwrap

import pytest

import frame
from frame.errors import RegistryError
from frame.scene import Scene


class _ToyScene(Scene):
    name = "toy.scene"
    description = "a toy scene registered by hand"
    parameters = [frame.Param("x", 1.0, "", "a number")]

    def simulate(self, out, progress):
        return frame.RunData(meta={"x": self.params["x"]})

    @classmethod
    def analyse(cls, params, data):
        return {"x": frame.Result(data.meta["x"] * 2, None, "")}


class ToyPlugin:
    @frame.hookimpl
    def register_scenes(self, register):
        register(_ToyScene)


class ClashPlugin:
    @frame.hookimpl
    def register_backends(self, register):
        register("numba", object)


def test_plugin_registered_by_hand_appears_in_list(capsys):
    name = frame.register_plugin(ToyPlugin(), name="toy-plugin")
    try:
        assert "toy.scene" in frame.get_registry().scenes
        assert frame.scene("toy.scene", x=3.0).run(out=None)["x"].value == 6.0
        from frame.cli import main

        assert main(["list"]) == 0
        out = capsys.readouterr().out
        assert "toy-plugin" in out and "toy.scene" in out
    finally:
        frame.unregister_plugin(name)
    assert "toy.scene" not in frame.get_registry().scenes


def test_duplicate_name_names_both_sources():
    with pytest.raises(RegistryError) as exc:
        frame.register_plugin(ClashPlugin(), name="clash-plugin")
    msg = str(exc.value)
    assert "numba" in msg and "frame.core" in msg and "clash-plugin" in msg
    # the failed plugin was rolled back: the registry still works
    assert "numba" in frame.get_registry().backends


def test_entry_point_plugin_is_discovered(tmp_path):
    """A distribution advertising an entry point in group 'frame' is loaded."""
    pkg = tmp_path / "frame_toyplug.py"
    pkg.write_text(
        textwrap.dedent("""
        import frame
        from frame.scene import Scene

        class EPScene(Scene):
            name = "ep.scene"
            description = "from an entry point"
            parameters = []
            def simulate(self, out, progress):
                return frame.RunData()

            @classmethod
            def analyse(cls, params, data):
                return {}

        @frame.hookimpl
        def register_scenes(register):
            register(EPScene)
    """)
    )
    dist = tmp_path / "frame_toyplug-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: frame-toyplug\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[frame]\ntoyplug = frame_toyplug\n")
    code = "import frame; r = frame.get_registry(); print('ep.scene' in r.scenes, dict(r.plugins()).get('toyplug'))"
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env={"PYTHONPATH": str(tmp_path), "PATH": ""},
        check=True,
    ).stdout
    assert out.split()[0] == "True"
    assert "frame-toyplug" in out


def test_unknown_names_suggest_close_ones():
    reg = frame.get_registry()
    with pytest.raises(RegistryError, match="did you mean: lj.fluid"):
        reg.scene("lj.fluidd")
    with pytest.raises(RegistryError, match="did you mean: lj_cut_shift"):
        reg.term_spec("lj_cut_shfit")
    with pytest.raises(RegistryError, match="did you mean: openmm"):
        reg.backend("openm")


def test_backend_refuses_unknown_term_clearly():
    from frame.forcefield import TermSpec

    spec = TermSpec(kind="toy_pair")

    class P:
        @frame.hookimpl
        def register_terms(self, register):
            register(spec)

        @frame.hookimpl
        def register_term_implementations(self, register):
            register("reference", "toy_pair", object)

    name = frame.register_plugin(P(), name="toy-term")
    try:
        s = frame.System([[0, 0, 0], [1.5, 0, 0]], frame.Box([10, 10, 10]))
        with pytest.raises(frame.UnsupportedError, match="backend 'numba' cannot run term 'toy_pair'.*reference"):
            frame.NumbaBackend().compile(s, frame.ForceField([frame.Term("toy_pair")]), frame.VelocityVerlet(dt=0.01))
    finally:
        frame.unregister_plugin(name)


def _scene_presets():
    from frame.registry import get_registry

    return [
        (name, p)
        for name, cls in sorted(get_registry().scenes.items())
        for p in getattr(cls, "presets", {"default": {}})
    ]


@pytest.mark.parametrize("name,preset", _scene_presets())
def test_every_registered_preset_passes_its_own_validation(name, preset):
    """Every preset of every installed scene names only declared parameters and
    passes the scene's checks (two paper presets once failed their own checks: an
    unknown parameter, a reservoir too small for the slit)."""
    frame.scene(name, preset=preset)


def test_a_setting_beyond_the_tradeoff_table_warns_once_with_the_tables_figure(capsys):
    import warnings

    import frame
    from frame.scene import UntestedSetting

    with pytest.warns(UntestedSetting, match="pressure is 8 % and T 2 % low"):
        frame.scene("lj.fluid", dt=0.015)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UntestedSetting)
        frame.scene("lj.fluid", dt=0.005)  # inside the tested range: silent
    for name, cls in frame.get_registry().scenes.items():
        names = {p.name for p in cls.parameters}
        for knob, (low, high, what) in cls.tested_ranges.items():
            assert knob in names and low < high and what, (name, knob)
            default = next(p.default for p in cls.parameters if p.name == knob)
            assert low <= default <= high, (name, knob, default)  # the defaults are tested settings


def test_the_cli_prints_the_warning_as_one_line(tmp_path, capsys):
    from frame.cli import main

    assert main(["run", "lj.fluid", "--set", "dt=0.015", "--dry-run", "--out", str(tmp_path / "x")]) == 0
    err = capsys.readouterr().err
    assert "frame: warning: lj.fluid: dt=0.015 lies outside" in err and "UntestedSetting" not in err


def test_every_scene_declares_each_parameter_once():
    """A parameter declared twice (a subclass' list that kept its parent's and added its
    own: dem.sintering_mass_scan's max_disp) shows twice in `frame show` with two
    defaults, one of them not the one the scene uses."""
    from collections import Counter

    from frame.registry import get_registry

    for name, cls in sorted(get_registry().scenes.items()):
        twice = [k for k, n in Counter(p.name for p in cls.parameters).items() if n > 1]
        assert not twice, f"{name} declares {twice} more than once"
