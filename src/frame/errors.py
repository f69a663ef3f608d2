"""Exceptions with clear, actionable messages."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class FrameError(Exception):
    """Base class of all frame errors."""


class ValidationError(FrameError, ValueError):
    """Bad input, detected before any work starts."""


class RegistryError(FrameError, KeyError):
    """Unknown or duplicate name in the plugin registry."""

    def __str__(self) -> str:  # KeyError quotes its message; we do not want that
        return str(self.args[0]) if self.args else ""


class UnsupportedError(FrameError):
    """A backend cannot run a term or integrator."""


class DamagedFileError(FrameError):
    """A file frame wrote (run.json, a checkpoint, a trajectory) cannot be read back:
    its bytes are not JSON or HDF5 any more. The command line exits 1 (an I/O
    failure), not 2 (bad input)."""

    exit_code = 1


class SimulationError(FrameError, RuntimeError):
    """A run blew up; carries the step and the quantity that diverged."""

    def __init__(self, message: str, step: int | None = None, quantity: str | None = None):
        super().__init__(message)
        self.step = step
        self.quantity = quantity


def suggest(name: str, valid: Iterable[str]) -> str:
    """Return ' (did you mean: a, b?)' for close matches of ``name`` in ``valid``."""
    valid = sorted(valid)
    close = difflib.get_close_matches(name, valid, n=3, cutoff=0.5)
    if close:
        return f" (did you mean: {', '.join(close)}?)"
    if valid:
        return f" (valid: {', '.join(valid)})"
    return ""


def unknown(kind: str, name: str, valid: Iterable[str]) -> RegistryError:
    """An error for an unknown ``kind`` called ``name`` with close-name suggestions."""
    return RegistryError(f"unknown {kind} {name!r}{suggest(name, valid)}")
