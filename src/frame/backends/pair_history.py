"""The pair-history service of the numba-family engines.

Some contact laws remember something per pair of particles: the Coube law
(3.3, 3.4) the largest overlap delta_min a pair ever had, a sintering law
(3.14, 3.20) its neck radius. A :class:`PairHistory` keeps such values keyed
by the pair ``(min(i, j), max(i, j))`` of original particle indices — never
by a neighbour-list slot — so they survive list rebuilds, a pair leaving the
list and coming back, and checkpoints.

While one neighbour list lives, a term works on per-slot copies (one value
per pair slot of the cell-sorted half list, fast to read and write in a
kernel): :meth:`PairHistory.slots` maps the keyed store onto the slots of a
list the first time it is asked for that list, and the engine folds the
slots back into the store before every rebuild and checkpoint
(:meth:`PairHistory.flush`). Folding combines the live slot values with the
stored ones by ``combine``:

- ``"max"``  keep the larger (monotone quantities: delta_min);
- ``"last"`` the live value replaces the stored one (evolving state: neck radius).

Entries whose fields are all zero are dropped (zero is "no history").

Example
-------
>>> import numpy as np
>>> h = PairHistory("demo", n=4, fields=("delta_min",), combine="max")
>>> h.merge(np.array([[2, 1], [0, 3]]), {"delta_min": np.array([0.1, 0.2])})
>>> h.lookup(1, 2), h.lookup(3, 0), h.lookup(0, 1)
(0.1, 0.2, 0.0)
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..errors import ValidationError

COMBINE = {"max": 0, "last": 1}


@njit(cache=True)
def _merge(ka, va, kb, vb, mode):
    """Union of key-sorted runs a (stored, unique) and b (new; sorted, may repeat
    a key): values (M, k). mode 0: the larger per field; 1: b replaces a."""
    nf = va.shape[1]
    keys = np.empty(ka.shape[0] + kb.shape[0], dtype=np.int64)
    vals = np.empty((ka.shape[0] + kb.shape[0], nf))
    i = 0
    j = 0
    n = 0
    while i < ka.shape[0] or j < kb.shape[0]:
        from_b = not (j >= kb.shape[0] or (i < ka.shape[0] and ka[i] <= kb[j]))
        if from_b:
            k = kb[j]
        else:
            k = ka[i]
        if n > 0 and keys[n - 1] == k:
            for f in range(nf):
                v = vb[j, f] if from_b else va[i, f]
                if mode == 1 and from_b:
                    vals[n - 1, f] = v
                elif v > vals[n - 1, f]:
                    vals[n - 1, f] = v
        else:
            keys[n] = k
            for f in range(nf):
                vals[n, f] = vb[j, f] if from_b else va[i, f]
            n += 1
        if from_b:
            j += 1
        else:
            i += 1
    return keys[:n].copy(), vals[:n].copy()


@njit(parallel=True, cache=True)
def _store_to_slots(order, counts, half, slot_start, keys, values, out):
    """out[slot, f] = the stored value of the slot's pair (0 when absent). The
    keys of particle a form one block (a*n + b, b > a): a binary search per
    particle for the block starts, then a scan of the block per slot."""
    n = order.shape[0]
    m_keys = keys.shape[0]
    nf = values.shape[1]
    block = np.empty(n + 1, dtype=np.int64)
    for a in prange(n + 1):
        key = a * n
        lo = 0
        hi = m_keys
        while lo < hi:
            mid = (lo + hi) // 2
            if keys[mid] < key:
                lo = mid + 1
            else:
                hi = mid
        block[a] = lo
    for s in prange(n):
        gi = order[s]
        for m in range(counts[s]):
            gj = order[half[s, m]]
            a = gi if gi < gj else gj
            key = a * n + (gj if gi < gj else gi)
            o = slot_start[s] + m
            for f in range(nf):
                out[o, f] = 0.0
            for q in range(block[a], block[a + 1]):
                if keys[q] == key:
                    for f in range(nf):
                        out[o, f] = values[q, f]
                    break


@njit(inline="always", cache=True)
def _keep(slots, o, all_slots):
    """Slot ``o`` goes to the store: every slot, or one with a nonzero field."""
    if all_slots:
        return True
    for f in range(slots.shape[1]):
        if slots[o, f] != 0.0:
            return True
    return False


@njit(cache=True)
def _slots_to_store(order, counts, half, slot_start, slots, all_slots):
    """(keys, values) of the slots (those with a nonzero field unless ``all_slots``)."""
    n = order.shape[0]
    nf = slots.shape[1]
    k = 0
    for s in range(n):
        for m in range(counts[s]):
            if _keep(slots, slot_start[s] + m, all_slots):
                k += 1
    keys = np.empty(k, dtype=np.int64)
    values = np.empty((k, nf))
    k = 0
    for s in range(n):
        gi = order[s]
        for m in range(counts[s]):
            o = slot_start[s] + m
            if _keep(slots, o, all_slots):
                gj = order[half[s, m]]
                keys[k] = (gi if gi < gj else gj) * n + (gj if gi < gj else gi)
                for f in range(nf):
                    values[k, f] = slots[o, f]
                k += 1
    return keys, values


class PairHistory:
    """Per-pair values (``fields``, float64) keyed by the unordered pair.

    Parameters
    ----------
    name : its key in checkpoints (``history/<name>/…``); the owning term's label.
    n : number of particles.
    fields : names of the values kept per pair.
    combine : ``"max"`` or ``"last"`` (see the module docstring).
    """

    def __init__(self, name: str, n: int, fields=("value",), combine: str = "last"):
        if combine not in COMBINE:
            raise ValidationError(f"pair history {name!r}: combine must be one of {sorted(COMBINE)}, got {combine!r}")
        fields = tuple(fields)
        if not fields or len(set(fields)) != len(fields):
            raise ValidationError(f"pair history {name!r}: fields must be distinct names, got {fields}")
        self.name = str(name)
        self.n = int(n)
        self.fields = fields
        self.combine = combine
        self.keys = np.zeros(0, dtype=np.int64)
        self.values = np.zeros((0, len(fields)))
        self._list = None  # the neighbour list the live slots belong to
        self._slot_start = None
        self._slots = None  # (S, k) live values
        self._views = None

    # --------------------------------------------------------- keyed store
    def _key(self, pairs):
        p = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        if p.size and (p.min() < 0 or p.max() >= self.n or np.any(p[:, 0] == p[:, 1])):
            raise ValidationError(f"pair history {self.name!r}: pairs must be distinct indices in 0..{self.n - 1}")
        return np.minimum(p[:, 0], p[:, 1]) * self.n + np.maximum(p[:, 0], p[:, 1])

    def _fold(self, keys, values):
        if len(keys) == 0:
            return
        o = np.argsort(keys, kind="stable")
        self.keys, vals = _merge(
            self.keys,
            self.values,
            np.ascontiguousarray(keys[o]),
            np.ascontiguousarray(values[o]),
            COMBINE[self.combine],
        )
        keep = np.any(vals != 0.0, axis=1)
        self.keys, self.values = (self.keys, vals) if keep.all() else (self.keys[keep], vals[keep])

    def merge(self, pairs, values: dict) -> None:
        """Fold values ``{field: (M,)}`` for ``pairs`` (M, 2) into the store (by ``combine``)."""
        keys = self._key(pairs)
        v = np.zeros((len(keys), len(self.fields)))
        for f, arr in values.items():
            if f not in self.fields:
                raise ValidationError(f"pair history {self.name!r} has no field {f!r} (fields: {self.fields})")
            v[:, self.fields.index(f)] = np.asarray(arr, float)
        self.flush()
        self._fold(keys, v)
        self._invalidate()

    def lookup(self, i: int, j: int, field: str | None = None) -> float:
        """The stored value of pair (i, j) (0 when absent), live slots folded in first."""
        self.flush()
        key = min(i, j) * self.n + max(i, j)
        p = int(np.searchsorted(self.keys, key))
        f = self.fields.index(field) if field is not None else 0
        return float(self.values[p, f]) if p < len(self.keys) and self.keys[p] == key else 0.0

    def pairs(self) -> np.ndarray:
        """(M, 2) the pairs with a history, i < j."""
        self.flush()
        return np.stack([self.keys // self.n, self.keys % self.n], axis=1)

    def column(self, field: str) -> np.ndarray:
        """(M,) the stored values of ``field``, in the order of :meth:`pairs`."""
        self.flush()
        return self.values[:, self.fields.index(field)].copy()

    def __len__(self) -> int:
        self.flush()
        return len(self.keys)

    # ------------------------------------------------------- list slots
    def slots(self, nlist) -> tuple[np.ndarray, dict]:
        """(slot_start, {field: (S,) float64}) for the half list ``nlist``: the
        values of pair slot m of sorted particle s are at ``slot_start[s] + m``.
        The arrays are live: a kernel writes them, the engine folds them back."""
        if self._list is not nlist:
            self.flush()
            start = np.concatenate([[0], np.cumsum(nlist.counts)]).astype(np.int64)
            slots = np.empty((int(start[-1]), len(self.fields)))
            _store_to_slots(nlist.order, nlist.counts, nlist.half, start, self.keys, self.values, slots)
            self._list, self._slot_start = nlist, start
            self._views = {f: np.ascontiguousarray(slots[:, k]) for k, f in enumerate(self.fields)}
        return self._slot_start, self._views

    def flush(self) -> None:
        """Fold the live slots into the keyed store (idempotent)."""
        if self._list is None:
            return
        h = self._list
        slots = (
            np.stack([self._views[f] for f in self.fields], axis=1)
            if len(self.fields) > 1
            else self._views[self.fields[0]].reshape(-1, 1)
        )
        keys, vals = _slots_to_store(
            h.order, h.counts, h.half, self._slot_start, np.ascontiguousarray(slots), self.combine == "last"
        )
        self._fold(keys, vals)

    def _invalidate(self) -> None:
        self._list = None
        self._slot_start = self._slots = self._views = None

    def release(self) -> None:
        """Fold and drop the live slots (before the list they belong to is replaced)."""
        self.flush()
        self._invalidate()

    # ------------------------------------------------------- checkpoints
    def get_state(self) -> dict:
        self.flush()
        d = {"keys": self.keys.copy()}
        for k, f in enumerate(self.fields):
            d[f] = self.values[:, k].copy()
        return d

    def set_state(self, d: dict) -> None:
        self._invalidate()
        self.keys = np.asarray(d.get("keys", np.zeros(0)), dtype=np.int64).copy()
        self.values = np.zeros((len(self.keys), len(self.fields)))
        for k, f in enumerate(self.fields):
            if f in d:
                self.values[:, k] = np.asarray(d[f], float)
