"""Force fields: ordered sets of validated terms.

A term has a ``kind`` (``"lj_cut_shift"``, ``"mdpd"``, ...), global
parameters, parameters per type pair and/or per type, and the groups it acts
on. What a kind accepts is declared by a :class:`TermSpec` registered by the
core or a plugin. Terms know nothing about backends.

Example
-------
>>> import frame
>>> ff = frame.ForceField([frame.Term("lj_cut_shift", params={"r_cut": 2.5},
...                                   pairs={("A", "A"): {"epsilon": 1.0, "sigma": 1.0}})])
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import ValidationError, suggest
from .registry import get_registry

REQUIRED = object()


@dataclass(frozen=True)
class Param:
    """One validated parameter: default (or REQUIRED), unit, bounds, docs."""

    name: str
    default: Any = REQUIRED
    unit: str = ""
    doc: str = ""
    low: float | None = None
    high: float | None = None
    low_inclusive: bool = True
    kind: type = float
    choices: tuple | None = None

    def check(self, value, where: str):
        if value is None and self.default is None:
            return None
        if self.choices is not None:
            if value not in self.choices:
                raise ValidationError(f"{where}: {self.name}={value!r} is not one of {list(self.choices)}")
            return value
        if self.kind is bool:
            if not isinstance(value, (bool, np.bool_)):
                raise ValidationError(f"{where}: {self.name} must be a bool, got {value!r}")
            return bool(value)
        if self.kind in (float, int):
            if isinstance(value, (bool, np.bool_)):
                raise ValidationError(f"{where}: {self.name} must be a number, got {value!r}")
            try:
                f = float(value)
            except OverflowError:
                raise ValidationError(f"{where}: {self.name}={value!r} is out of range") from None
            except (TypeError, ValueError):
                what = "an integer" if self.kind is int else "a number"
                raise ValidationError(f"{where}: {self.name} must be {what}, got {value!r}") from None
            if not math.isfinite(f):
                raise ValidationError(f"{where}: {self.name} must be finite, got {value!r} (out of range)")
            if self.kind is int:
                if isinstance(value, (int, np.integer)):
                    v = int(value)
                elif f != math.floor(f):
                    raise ValidationError(f"{where}: {self.name} must be an integer, got {value!r}")
                else:
                    try:
                        v = int(str(value)) if isinstance(value, str) else int(f)
                    except ValueError:
                        v = int(f)
                if abs(v) > 2**62:
                    raise ValidationError(f"{where}: {self.name}={value!r} is out of range (|n| <= 2^62)")
            else:
                v = f
            if self.low is not None and (v < self.low or (v == self.low and not self.low_inclusive)):
                op = ">=" if self.low_inclusive else ">"
                raise ValidationError(f"{where}: {self.name} must be {op} {self.low}, got {v}")
            if self.high is not None and v > self.high:
                raise ValidationError(f"{where}: {self.name} must be <= {self.high}, got {v}")
            return v
        return value


def _fill(params: Sequence[Param], given: dict, where: str) -> dict:
    known = {p.name: p for p in params}
    for k in given:
        if k not in known:
            raise ValidationError(f"{where}: unknown parameter {k!r}{suggest(k, known)}")
    out = {}
    for p in params:
        if p.name in given:
            out[p.name] = p.check(given[p.name], where)
        elif p.default is REQUIRED:
            raise ValidationError(f"{where}: missing required parameter {p.name!r} [{p.unit}]")
        else:
            out[p.name] = p.default
    return out


@dataclass
class TermSpec:
    """Declaration of a term kind.

    ``cutoff(resolved) -> float`` returns the largest interaction range so the
    run can check it against the box; ``mixing(type_params_i, type_params_j)``
    fills a missing pair from per-type parameters; ``fill(resolved, system)``
    derives what the user may leave out (the one hook allowed to write into the
    resolved tables, run first); ``validate(resolved, system)`` only checks and
    raises :class:`ValidationError` (no side effects).

    Declarations (frame.api): ``provides`` the extra quantities its
    implementations give through ``provide`` (beyond energy, forces, virial);
    ``conservative`` False when its forces are not −∇U (dissipative, history
    laws: the conformance suite then checks no F = −∇U); ``example()`` -> (System,
    Term) or (System, Term, Integrator): a small configuration the conformance
    suite runs on every backend implementing the kind (the integrator, when
    given, is the one its dynamics needs; default velocity Verlet).
    ``position_arrays``: per-particle arrays the term reads that are positions
    (or velocities of positions) and strain with the box, e.g. tether points.
    """

    kind: str
    doc: str = ""
    params: Sequence[Param] = ()
    pair_params: Sequence[Param] = ()
    type_params: Sequence[Param] = ()
    mixing: Callable[[dict, dict, dict], dict] | None = None
    cutoff: Callable[[ResolvedTerm], float] | None = None
    validate: Callable[[ResolvedTerm, Any], None] | None = None
    needs_topology: bool = False
    pairwise: bool = True
    fill: Callable[[ResolvedTerm, Any], None] | None = None
    provides: tuple = ()
    conservative: bool = True
    example: Callable[[], tuple] | None = None
    position_arrays: tuple = ()


@dataclass
class Term:
    """A force-field term as the user writes it.

    ``pairs`` maps (type_name, type_name) to pair parameters; ``types`` maps
    type names to per-type parameters; ``groups`` lists the groups it acts on
    (``"all"`` by default); ``state`` carries data that must survive a
    restart (contact history, ...).
    """

    kind: str
    params: dict = field(default_factory=dict)
    pairs: dict = field(default_factory=dict)
    types: dict = field(default_factory=dict)
    groups: tuple = ("all",)
    name: str | None = None
    state: dict = field(default_factory=dict)

    @property
    def label(self) -> str:
        return self.name or self.kind


@dataclass
class ResolvedTerm:
    """A term validated against a system: parameters as dense type tables."""

    term: Term
    spec: TermSpec
    params: dict
    pair_tables: dict  # name -> (ntypes, ntypes) float64 array
    type_tables: dict  # name -> (ntypes,) float64 array
    mask: np.ndarray  # (N,) bool: particle belongs to one of the term's groups
    arrays: dict = field(default_factory=dict)  # the system's per-particle arrays (e.g. "radius")

    @property
    def kind(self) -> str:
        return self.term.kind

    @property
    def label(self) -> str:
        return self.term.label

    def cutoff(self) -> float:
        return float(self.spec.cutoff(self)) if self.spec.cutoff else 0.0


def resolve_term(term: Term, spec: TermSpec, system) -> ResolvedTerm:
    """Validate ``term`` against ``spec`` and ``system``; build dense tables."""
    where = f"term {term.label!r} ({term.kind})"
    params = _fill(spec.params, term.params, where)
    nt = system.n_types
    type_vals: dict[int, dict] = {}
    for tname, tp in term.types.items():
        ti = system.type_index(tname)
        type_vals[ti] = _fill(spec.type_params, tp, f"{where}, type {tname}")
    type_tables = {}
    for p in spec.type_params:
        arr = np.full(nt, np.nan)
        for ti, d in type_vals.items():
            arr[ti] = np.nan if d[p.name] is None else d[p.name]
        type_tables[p.name] = arr
    pair_tables = {p.name: np.full((nt, nt), np.nan) for p in spec.pair_params}
    given = set()
    for key, pp in term.pairs.items():
        if not (isinstance(key, (tuple, list)) and len(key) == 2):
            raise ValidationError(f"{where}: pair keys must be (type, type), got {key!r}")
        i, j = system.type_index(key[0]), system.type_index(key[1])
        vals = _fill(spec.pair_params, pp, f"{where}, pair {key[0]}-{key[1]}")
        for name, v in vals.items():
            pair_tables[name][i, j] = pair_tables[name][j, i] = np.nan if v is None else v
        given.add((i, j))
        given.add((j, i))
    if spec.pair_params:
        for i in range(nt):
            for j in range(i, nt):
                if (i, j) in given:
                    continue
                if spec.mixing is not None and i in type_vals and j in type_vals:
                    vals = spec.mixing(type_vals[i], type_vals[j], params)
                    vals = _fill(spec.pair_params, vals, f"{where}, mixed pair")
                    for name, v in vals.items():
                        pair_tables[name][i, j] = pair_tables[name][j, i] = np.nan if v is None else v
                else:
                    raise ValidationError(
                        f"{where}: no parameters for type pair ({system.type_names[i]}, {system.type_names[j]})"
                        + (" and no per-type parameters to mix" if spec.mixing else "")
                    )
    mask = np.zeros(system.n, dtype=bool)
    for g in term.groups:
        mask[system.group(g)] = True
    if spec.needs_topology and (system.topology is None):
        raise ValidationError(f"{where} needs a topology (bonds/angles), but the system has none")
    rt = ResolvedTerm(term, spec, params, pair_tables, type_tables, mask, dict(system.arrays))
    if spec.fill is not None:
        spec.fill(rt, system)
    if spec.validate is not None:
        spec.validate(rt, system)
    return rt


class ForceField:
    """An ordered list of :class:`Term`."""

    def __init__(self, terms: Sequence[Term] = ()):
        self.terms = list(terms)

    def add(self, term: Term) -> ForceField:
        self.terms.append(term)
        return self

    def resolve(self, system, registry=None) -> list[ResolvedTerm]:
        """Validate every term against ``system``; returns resolved terms."""
        reg = registry or get_registry()
        labels = [t.label for t in self.terms]
        dup = {x for x in labels if labels.count(x) > 1}
        if dup:
            raise ValidationError(f"force field has several terms labelled {sorted(dup)}; give them distinct names")
        return [resolve_term(t, reg.term_spec(t.kind), system) for t in self.terms]

    def __iter__(self):
        return iter(self.terms)

    def __len__(self):
        return len(self.terms)

    def __repr__(self):
        return f"ForceField({[t.label for t in self.terms]})"
