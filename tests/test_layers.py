"""Layering rules, enforced with import-linter (contracts in pyproject.toml,
``[tool.importlinter]``): the core never imports a plugin, plugins never import
each other, plugins reach the core through ``frame`` / ``frame.api`` and never
import ``frame.backends`` internals."""

import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def test_import_contracts_hold():
    exe = os.path.join(os.path.dirname(sys.executable), "lint-imports")
    r = subprocess.run(
        [exe, "--config", os.path.join(ROOT, "pyproject.toml")], cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
    assert r.stdout.count("KEPT") == 3, r.stdout


def test_core_imports_without_any_plugin():
    """``import frame`` and a core scene work with entry-point plugins switched off."""
    code = (
        "import frame; r = frame.Registry().load(entry_points=False); "
        "assert sorted(r.backends) == ['numba', 'openmm', 'reference'], r.backends; "
        "assert list(r.scenes) == ['lj.fluid'], list(r.scenes); "
        "import sys; assert not any(m.startswith(('frame_dem', 'frame_mdpd', 'frame_atomistic', 'frame_lammps')) "
        "for m in sys.modules), [m for m in sys.modules if m.startswith('frame_')]"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
