"""Bad input, one line, before any work: a table generated from the registry (as the
conformance suite is). For every parameter of every installed scene, a value beyond its
bounds, a fraction for an integer, a word for a number and a value outside its choices is
refused by ``frame run --dry-run`` with ``frame: error: ...`` naming the parameter, exit 2,
no traceback, and the output folder is never created."""

from __future__ import annotations

import pytest

import frame
from frame.cli import main


def _cases():
    out = []
    for name, cls in sorted(frame.get_registry().scenes.items()):
        for p in cls.parameters:
            if p.choices is not None:
                out.append((name, p.name, "no-such-choice"))
                continue
            if p.kind in (int, float):
                out.append((name, p.name, "warm"))
                if p.low is not None:
                    out.append((name, p.name, repr(p.low - 1 if p.low_inclusive else p.low)))
                if p.high is not None:
                    out.append((name, p.name, repr(p.high + 1)))
                if p.kind is int:
                    out.append((name, p.name, "2.5"))
    return out


CASES = _cases()


def test_the_table_covers_every_scene():
    assert {c[0] for c in CASES} == set(frame.get_registry().scenes)
    assert len(CASES) > 200


SCENES = sorted({c[0] for c in CASES})


@pytest.mark.parametrize("scene", SCENES)
def test_bad_values_are_one_line_before_work(scene, tmp_path, capsys):
    """Every case of this scene in turn (one test per scene: the table has >1000 rows)."""
    out = tmp_path / "out"
    for sc, param, value in CASES:
        if sc != scene:
            continue
        rc = main(["run", scene, "--set", f"{param}={value}", "--out", str(out), "--dry-run"])
        err = capsys.readouterr().err
        assert rc == 2, (param, value, err)
        assert err.startswith("frame: error: ") and err.count("\n") == 1, (param, value, err)
        assert param in err and "Traceback" not in err, (param, value, err)
        assert not out.exists(), (param, value)
