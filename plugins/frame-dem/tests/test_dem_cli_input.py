"""The DEM scenes' choice parameters from the command line (shape, model, method)
and a green body file of the wrong content: accepted or refused in one line
(``frame: error: ...``, exit 2), never a traceback (issue 30, items 5 and 6)."""

import numpy as np
import pytest

import frame
from frame.cli import main

#: (scene, parameter, its choices): every string choice of the DEM scenes
SOLVERS = ("cg", "jacobi", "minres", "amg", "splu", "svd")
MODELS = ("parhami_mcmeeking", "riedel")
CHOICES = [
    ("dem.packing", "shape", ("block", "sphere", "cylinder", "gear")),
    ("dem.sintering", "shape", ("cube", "sphere")),
    ("dem.sintering", "model", MODELS),
    ("dem.sintering", "method", SOLVERS),
    ("dem.sintering_crack", "model", MODELS),
    ("dem.sintering_crack", "method", SOLVERS),
    ("dem.sintering_crack", "break_rule", ("gap", "force")),
    ("dem.sintering_mass_scan", "shape", ("cube", "sphere")),
    ("dem.sintering_mass_scan", "model", MODELS),
    ("dem.sintering_mass_scan", "method", SOLVERS),
]


def _one_line_error(err):
    assert "Traceback" not in err, err
    lines = [ln for ln in err.strip().splitlines() if "error:" in ln]
    assert len(lines) == 1 and err.strip().startswith("frame: error: "), err
    return lines[0]


@pytest.mark.parametrize("name,key,choices", CHOICES)
def test_every_choice_is_a_string_parameter_read_from_the_command_line(name, key, choices):
    cls = frame.get_registry().scene(name)
    p = {q.name: q for q in cls.parameters}[key]
    assert p.kind is str and tuple(p.choices) == choices
    for c in choices:
        assert cls.parse_value(key, c) == c
    with pytest.raises(frame.ValidationError, match=f"{key} must be one of {', '.join(choices)}, got 'bogus'"):
        cls.parse_value(key, "bogus")


def test_a_shape_choice_is_accepted_by_a_dry_run(tmp_path, capsys):
    out = tmp_path / "p"
    argv = ["run", "dem.packing", "--set", "shape=sphere", "--set", "n_particles=50", "--dry-run", "--out", str(out)]
    assert main(argv) == 0
    assert '"shape": "sphere"' in capsys.readouterr().out
    assert not out.exists()


def test_a_bad_choice_is_refused_naming_the_choices(tmp_path, capsys):
    out = tmp_path / "p"
    assert main(["run", "dem.packing", "--set", "shape=cube", "--out", str(out)]) == 2
    line = _one_line_error(capsys.readouterr().err)
    assert "shape must be one of block, sphere, cylinder, gear, got 'cube'" in line
    assert not out.exists()


def test_show_lists_the_choices_and_their_type(capsys):
    assert main(["show", "dem.sintering"]) == 0
    rows = {ln.split()[0]: ln for ln in capsys.readouterr().out.splitlines() if ln.strip()}
    for key, choices in (("shape", "cube|sphere"), ("method", "cg|jacobi|minres|amg|splu|svd")):
        assert " str " in rows[key] and f"one of {choices}" in rows[key], rows[key]
        assert "float" not in rows[key]


def test_a_green_body_of_string_positions_is_one_line(tmp_path, capsys):
    import h5py

    path = tmp_path / "strings.h5"
    with h5py.File(path, "w") as f:
        f["particles/all/position/value"] = np.array([[["a", "b", "c"], ["d", "e", "f"]]], dtype="S1")
    out = tmp_path / "s"
    rc = main(["run", "dem.sintering", "--set", f"green_body={path}", "--out", str(out)])
    line = _one_line_error(capsys.readouterr().err)
    assert rc == 2 and "green_body" in line and "must be numbers" in line, line
    assert not out.exists()
