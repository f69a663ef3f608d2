"""pluggy hook specifications of frame (project name ``"frame"``).

Every hook is callback style: it receives a ``register`` function and calls
it once per thing it provides. A plugin is a module or object with functions
decorated by :data:`frame.hookimpl`, published through the entry-point group
``frame`` or registered by hand with :func:`frame.register_plugin`.

Example plugin
--------------
>>> import frame
>>> class MyPlugin:
...     @frame.hookimpl
...     def register_scenes(self, register):
...         pass  # register(MySceneClass)
"""

from __future__ import annotations

import pluggy

hookspec = pluggy.HookspecMarker("frame")
hookimpl = pluggy.HookimplMarker("frame")


@hookspec
def register_backends(register) -> None:
    """Call ``register(name, backend_class)`` for each backend provided."""


@hookspec
def register_terms(register) -> None:
    """Call ``register(spec: TermSpec)`` for each term kind provided."""


@hookspec
def register_term_implementations(register) -> None:
    """Call ``register(backend_name, term_kind, factory)``: how a backend runs a term."""


@hookspec
def register_integrators(register) -> None:
    """Call ``register(name, integrator_class)`` for each integrator."""


@hookspec
def register_integrator_implementations(register) -> None:
    """Call ``register(backend_name, integrator_name, factory)``."""


@hookspec
def register_observables(register) -> None:
    """Call ``register(name, observable_class)`` for each observable."""


@hookspec
def register_scenes(register) -> None:
    """Call ``register(scene_class)`` for each scene (its ``name`` attribute is the key)."""
