"""Every runnable example in a docstring of the core or a plugin runs and prints what it says.

The modules are found, not listed: each module under ``src/frame`` and
``plugins/*/src`` whose source holds a ``>>>`` example is run with doctest."""

import doctest
import importlib
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
SOURCES = [ROOT / "src", *sorted((ROOT / "plugins").glob("*/src"))]


def _modules_with_examples() -> list:
    names = []
    for src in SOURCES:
        for path in sorted(src.rglob("*.py")):
            if ">>>" not in path.read_text():
                continue
            rel = path.relative_to(src).with_suffix("")
            parts = list(rel.parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            names.append(".".join(parts))
    return names


MODULES = _modules_with_examples()


def test_the_examples_are_found():
    assert {"frame", "frame.scene", "frame.rundata", "frame.scenes.lj_fluid"} <= set(MODULES)


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    mod = importlib.import_module(name)
    res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert res.attempted > 0 and res.failed == 0
