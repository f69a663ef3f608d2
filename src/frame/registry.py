"""The plugin registry: collects backends, terms, integrators, observables
and scenes from the core and from plugins (entry-point group ``frame``).

Registering one name twice is an error naming both sources.

Example
-------
>>> import frame
>>> reg = frame.get_registry()
>>> "lj.fluid" in reg.scenes
True
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import pluggy

from . import hookspecs
from .errors import RegistryError, unknown

ENTRY_POINT_GROUP = "frame"

#: plugins every registry loads first, by module path (as pytest's builtin
#: plugins and llm's DEFAULT_PLUGINS): the core registers its own backends,
#: terms and scenes through the same hooks as any plugin
DEFAULT_PLUGINS = {"frame.core": "frame.builtin"}


@dataclass
class Entry:
    obj: Any
    source: str


def _staged(cls, source: str):
    """A scene class as registered: it must implement the three stages (``simulate``,
    ``analyse``; :class:`frame.Scene`), so that every stored run can be analysed again."""
    from .scene import Scene

    if not (isinstance(cls, type) and issubclass(cls, Scene)):
        raise RegistryError(f"scene {getattr(cls, 'name', cls)!r} from {source!r} is not a frame.Scene subclass")
    missing = [m for m in ("simulate", "analyse") if getattr(cls, m).__qualname__.startswith("Scene.")]
    if missing:
        raise RegistryError(
            f"scene {cls.name!r} from {source!r} does not implement {' and '.join(missing)}: a scene runs in three "
            "stages (simulate -> RunData, analyse, plot; docs/plugin-api.md, 'Scenes in three stages')"
        )
    return cls


class Registry:
    def __init__(self):
        self.pm = pluggy.PluginManager("frame")
        self.pm.add_hookspecs(hookspecs)
        self._tables: dict[str, dict[Any, Entry]] = {}
        self._loaded = False

    # ---------------------------------------------------------------- plugins
    def load(self, entry_points: bool = True) -> Registry:
        """Register the core plugin and, unless disabled, entry-point plugins; then collect."""
        import importlib

        for name, module in DEFAULT_PLUGINS.items():
            if self.pm.get_plugin(name) is None:
                self.pm.register(importlib.import_module(module), name=name)
        if entry_points:
            self.pm.load_setuptools_entrypoints(ENTRY_POINT_GROUP)
        self.collect()
        return self

    def register_plugin(self, plugin, name: str | None = None) -> str:
        """Register a plugin object by hand (tests, notebooks) and re-collect."""
        name = name or getattr(plugin, "__name__", None) or type(plugin).__name__
        if self.pm.get_plugin(name) is not None or name in {n for n, _ in self.pm.list_name_plugin()}:
            raise RegistryError(f"a plugin named {name!r} is already registered")
        self.pm.register(plugin, name=name)
        try:
            self.collect()
        except Exception:
            self.pm.unregister(name=name)
            self.collect()
            raise
        return name

    def unregister_plugin(self, name: str) -> None:
        self.pm.unregister(name=name)
        self.collect()

    def plugins(self) -> list[tuple[str, str]]:
        """(name, version or module) of every registered plugin."""
        out = []
        dists = {id(p): d for p, d in self.pm.list_plugin_distinfo()}
        for name, plugin in self.pm.list_name_plugin():
            d = dists.get(id(plugin))
            out.append(
                (name, f"{d.project_name} {d.version}" if d else getattr(plugin, "__name__", type(plugin).__name__))
            )
        return out

    def collect(self) -> None:
        """Call every hook implementation with a ``register`` that records its source."""
        tables: dict[str, dict[Any, Entry]] = {
            k: {}
            for k in ("backends", "terms", "term_impls", "integrators", "integrator_impls", "observables", "scenes")
        }

        def adder(table: str, what: str, source: str):
            def add(key, obj):
                t = tables[table]
                if key in t:
                    raise RegistryError(f"duplicate {what} {key!r}: registered by {t[key].source!r} and by {source!r}")
                t[key] = Entry(obj, source)

            return add

        def call(hookname, make_register):
            hook = getattr(self.pm.hook, hookname)
            for impl in hook.get_hookimpls():
                impl.function(make_register(impl.plugin_name))

        call("register_backends", lambda src: lambda name, cls: adder("backends", "backend", src)(name, cls))
        call("register_terms", lambda src: lambda spec: adder("terms", "term", src)(spec.kind, spec))
        call(
            "register_term_implementations",
            lambda src: lambda backend, kind, f: adder("term_impls", "term implementation", src)((backend, kind), f),
        )
        call("register_integrators", lambda src: lambda name, cls: adder("integrators", "integrator", src)(name, cls))
        call(
            "register_integrator_implementations",
            lambda src: (
                lambda backend, name, f: adder("integrator_impls", "integrator implementation", src)((backend, name), f)
            ),
        )
        call("register_observables", lambda src: lambda name, cls: adder("observables", "observable", src)(name, cls))
        call("register_scenes", lambda src: lambda cls: adder("scenes", "scene", src)(cls.name, _staged(cls, src)))
        self._tables = tables
        self._loaded = True

    # ----------------------------------------------------------------- lookup
    def _get(self, table: str, what: str, key):
        t = self._tables[table]
        if key not in t:
            raise unknown(what, key, [k for k in t if isinstance(k, str)])
        return t[key].obj

    def source(self, table: str, key) -> str:
        return self._tables[table][key].source

    def table(self, name: str) -> dict:
        return {k: e.obj for k, e in self._tables[name].items()}

    @property
    def backends(self) -> dict:
        return self.table("backends")

    @property
    def terms(self) -> dict:
        return self.table("terms")

    @property
    def integrators(self) -> dict:
        return self.table("integrators")

    @property
    def observables(self) -> dict:
        return self.table("observables")

    @property
    def scenes(self) -> dict:
        return self.table("scenes")

    def backend(self, name: str):
        return self._get("backends", "backend", name)

    def term_spec(self, kind: str):
        return self._get("terms", "term", kind)

    def integrator(self, name: str):
        return self._get("integrators", "integrator", name)

    def observable(self, name: str):
        return self._get("observables", "observable", name)

    def scene(self, name: str):
        return self._get("scenes", "scene", name)

    def term_impl(self, backend: str, kind: str):
        from .errors import UnsupportedError

        key = (backend, kind)
        if key not in self._tables["term_impls"]:
            have = sorted(b for b, k in self._tables["term_impls"] if k == kind)
            raise UnsupportedError(
                f"backend {backend!r} cannot run term {kind!r}"
                + (f"; backends that can: {', '.join(have)}" if have else "")
            )
        return self._tables["term_impls"][key].obj

    def integrator_impl(self, backend: str, name: str):
        from .errors import UnsupportedError

        key = (backend, name)
        if key not in self._tables["integrator_impls"]:
            have = sorted(b for b, k in self._tables["integrator_impls"] if k == name)
            raise UnsupportedError(
                f"backend {backend!r} cannot run integrator {name!r}"
                + (f"; backends that can: {', '.join(have)}" if have else "")
            )
        return self._tables["integrator_impls"][key].obj

    def implementations(self) -> dict:
        """kind -> sorted list of backends implementing it (terms and integrators)."""
        out: dict[str, list] = {}
        for b, k in list(self._tables["term_impls"]) + list(self._tables["integrator_impls"]):
            out.setdefault(k, []).append(b)
        return {k: sorted(v) for k, v in out.items()}


_REGISTRY: Registry | None = None


def get_registry() -> Registry:
    """The process-wide registry, loaded on first use (core + entry points)."""
    global _REGISTRY
    if _REGISTRY is None:
        reg = Registry()
        _REGISTRY = reg
        try:
            reg.load()
        except Exception:
            _REGISTRY = None
            raise
    return _REGISTRY


def register_plugin(plugin, name: str | None = None) -> str:
    """Register a plugin by hand in the process-wide registry."""
    return get_registry().register_plugin(plugin, name)


def unregister_plugin(name: str) -> None:
    get_registry().unregister_plugin(name)
