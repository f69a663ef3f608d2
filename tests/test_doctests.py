"""The runnable examples in the core's docstrings run and print what they say."""

import doctest
import importlib

import pytest

MODULES = [
    "frame",
    "frame.scene",
    "frame.simulation",
    "frame.runctl",
    "frame.io.record",
    "frame.testing",
    "frame.terms",
    "frame.observables",
    "frame.continuum.meniscus",
    "frame.continuum.imbibition",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    mod = importlib.import_module(name)
    res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert res.attempted > 0 and res.failed == 0
