"""Linked cells and Verlet neighbour lists (numba).

The Verlet list is a *full* list in CSR form (``start[i]:start[i+1]`` indexes
``nbrs``): each particle sees all its neighbours, so force kernels write only
to their own particle (race-free, and the summation order does not depend on
the thread count). It holds every pair within ``r_list = r_cut + skin`` and
is rebuilt when any particle has moved more than ``skin/2`` since the last
build (md-basics.md, "Neighbour search").
"""

from __future__ import annotations

import functools

import numpy as np
from numba import njit, prange


@njit(cache=True)
def cell_grid(pos, lengths, periodic, r_list):
    """Cell origin, size and count per axis. Along periodic axes the grid spans
    the box; fewer than 3 cells collapse to 1 (then every image is in the
    same cell and the minimum image decides). Along free axes the grid spans
    the particles' extent."""
    n = pos.shape[0]
    origin = np.zeros(3)
    size = np.zeros(3)
    ncell = np.ones(3, dtype=np.int64)
    for a in range(3):
        if periodic[a]:
            lo, hi = 0.0, lengths[a]
        else:
            lo, hi = pos[0, a], pos[0, a]
            for i in range(1, n):
                x = pos[i, a]
                if x < lo:
                    lo = x
                if x > hi:
                    hi = x
            hi += 1e-9 * (1.0 + abs(hi))
        span = hi - lo
        k = int(span / r_list) if r_list > 0 else 1
        if k < 1:
            k = 1
        if periodic[a] and k < 3:
            k = 1
        if k > 1024:
            k = 1024
        ncell[a] = k
        origin[a] = lo
        size[a] = span / k if span > 0 else 1.0
    return origin, size, ncell


@njit(cache=True)
def bin_particles(pos, origin, size, ncell, periodic):
    """Counting sort of particles into cells: returns (cell_of, cell_start, order)."""
    n = pos.shape[0]
    nc = ncell[0] * ncell[1] * ncell[2]
    cell_of = np.empty(n, dtype=np.int64)
    counts = np.zeros(nc + 1, dtype=np.int64)
    for i in range(n):
        ci = 0
        for a in range(3):
            k = int(np.floor((pos[i, a] - origin[a]) / size[a]))
            if periodic[a]:
                k = k % ncell[a]
            else:
                if k < 0:
                    k = 0
                if k >= ncell[a]:
                    k = ncell[a] - 1
            ci = ci * ncell[a] + k
        cell_of[i] = ci
        counts[ci + 1] += 1
    for c in range(nc):
        counts[c + 1] += counts[c]
    fill = counts[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        ci = cell_of[i]
        order[fill[ci]] = i
        fill[ci] += 1
    return cell_of, counts, order


@njit(inline="always", cache=True)
def min_image(d, lengths, periodic):
    """Minimum image of displacement ``d`` (3,) in place (any |d|)."""
    for a in range(3):
        if periodic[a]:
            d[a] -= lengths[a] * np.rint(d[a] / lengths[a])


@njit(inline="always", cache=True)
def _neighbour_cell(c, d, n, periodic, length):
    """Cell index along one axis at offset ``d`` from cell ``c`` of ``n``:
    (index, image shift of its particles, exists). A periodic axis wraps (the
    shift is one box length); a collapsed axis (n == 1) has only offset 0; a
    free axis ends at its edges."""
    x = c + d
    if n == 1:
        return x, 0.0, d == 0
    if periodic:
        s = -length if x < 0 else (length if x >= n else 0.0)
        return x % n, s, True
    return x, 0.0, 0 <= x < n


@njit(parallel=True, fastmath=True, cache=True)
def _scan_half(spos, lengths, periodic, r_list, cell_start, ncell, counts, half, cap):
    """Half list: every unordered pair within ``r_list`` once. Particles are
    visited through the cell-sorted copy ``spos`` (``spos[s] = pos[order[s]]``);
    a cell pair (c, c') is scanned from the cell whose offset to the other is
    lexicographically positive only (a half stencil), and pairs inside one
    cell with s' > s. Row ``s`` of ``half`` holds the partners
    (sorted indices) of sorted particle s; ``counts[s]`` their number (may
    exceed ``cap``: the caller retries). ``half`` has ``cap + 1`` columns.

    Per cell, the (at most 14) half-stencil cells and their periodic image
    shifts are listed once; the candidate loop is branch-free (always write
    the slot, advance only inside r_list)."""
    nc = ncell[0] * ncell[1] * ncell[2]
    rl2 = r_list * r_list
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    Lx, Ly, Lz = lengths[0], lengths[1], lengths[2]
    ix, iy, iz = 1.0 / Lx, 1.0 / Ly, 1.0 / Lz
    px, py, pz = periodic[0], periodic[1], periodic[2]
    # a periodic axis collapsed to one cell needs the full minimum image;
    # otherwise the image of a wrapped neighbour cell is a shift by one box length
    mx, my, mz = px and nx == 1, py and ny == 1, pz and nz == 1
    for c in prange(nc):
        cx = c // (ny * nz)
        cy = (c // nz) % ny
        cz = c % nz
        nb = np.empty(27, dtype=np.int64)
        shx = np.empty(27)
        shy = np.empty(27)
        shz = np.empty(27)
        k = 0
        for dx in range(-1, 2):
            x, sx, okx = _neighbour_cell(cx, dx, nx, px, Lx)
            if not okx:
                continue
            for dy in range(-1, 2):
                y, sy, oky = _neighbour_cell(cy, dy, ny, py, Ly)
                if not oky:
                    continue
                for dz in range(-1, 2):
                    z, sz, okz = _neighbour_cell(cz, dz, nz, pz, Lz)
                    if not okz:
                        continue
                    # half stencil: offsets lexicographically >= (0, 0, 0), so every
                    # cell scans 14 cells (balanced threads) and each cell pair once
                    if dx < 0 or (dx == 0 and (dy < 0 or (dy == 0 and dz < 0))):
                        continue
                    cc = (x * ny + y) * nz + z
                    nb[k] = cc
                    shx[k] = sx
                    shy[k] = sy
                    shz[k] = sz
                    k += 1
        for si in range(cell_start[c], cell_start[c + 1]):
            xi, yi, zi = spos[si, 0], spos[si, 1], spos[si, 2]
            row = half[si]
            cnt = 0
            for q in range(k):
                cc = nb[q]
                s0 = si + 1 if cc == c else cell_start[cc]
                xs, ys, zs = xi - shx[q], yi - shy[q], zi - shz[q]
                for s in range(s0, cell_start[cc + 1]):
                    ex = xs - spos[s, 0]
                    ey = ys - spos[s, 1]
                    ez = zs - spos[s, 2]
                    if mx:
                        ex -= Lx * np.rint(ex * ix)
                    if my:
                        ey -= Ly * np.rint(ey * iy)
                    if mz:
                        ez -= Lz * np.rint(ez * iz)
                    row[min(cnt, cap)] = s
                    cnt += 1 if ex * ex + ey * ey + ez * ez < rl2 else 0
            counts[si] = cnt


@njit(cache=True)
def _to_full_sorted(counts, half, n):
    """Full CSR list in sorted indices from a sorted-index half list."""
    deg = np.zeros(n + 1, dtype=np.int64)
    for si in range(n):
        deg[si + 1] += counts[si]
        for k in range(counts[si]):
            deg[half[si, k] + 1] += 1
    for i in range(n):
        deg[i + 1] += deg[i]
    fill = deg[:-1].copy()
    nbrs = np.empty(deg[-1], dtype=np.int32)
    for si in range(n):
        for k in range(counts[si]):
            sj = half[si, k]
            nbrs[fill[si]] = sj
            fill[si] += 1
            nbrs[fill[sj]] = si
            fill[sj] += 1
    return deg, nbrs


@njit(parallel=True, cache=True)
def sorted_to_original(order, rank, s_start, s_nbrs):
    """The same full list in original particle indices (row i = row rank[i])."""
    n = order.shape[0]
    start = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        si = rank[i]
        start[i + 1] = start[i] + s_start[si + 1] - s_start[si]
    nbrs = np.empty(start[n], dtype=np.int32)
    for i in prange(n):
        si = rank[i]
        o = start[i]
        for k in range(s_start[si], s_start[si + 1]):
            nbrs[o] = order[s_nbrs[k]]
            o += 1
    return start, nbrs


def _fold(pos, lengths, periodic):
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    if np.any(periodic):
        # fold into one image so that comparisons give the minimum image
        pos = pos.copy()
        for a in range(3):
            if periodic[a]:
                pos[:, a] -= lengths[a] * np.floor(pos[:, a] / lengths[a])
    return pos


def _half_list(pos, lengths, periodic, r_list, cap_hint=0, cells_out=None, out=None):
    origin, size, ncell = cell_grid(pos, lengths, periodic, r_list)
    if cells_out is not None:
        cells_out["ncell"] = ncell
    cell_of, cell_start, order = bin_particles(pos, origin, size, ncell, periodic)
    spos = pos[order]
    n = pos.shape[0]
    counts = np.zeros(n, dtype=np.int64)
    if cap_hint <= 0:
        # from the densest cell (a slab or a cluster is much denser than the box
        # average; an underestimate costs a second scan)
        occ = int(np.max(np.diff(cell_start))) if n else 0
        vol = float(np.prod(size))
        dens = occ / vol if vol > 0 else float(n)
        cap_hint = int(0.75 * dens * 4.18879 * r_list**3) + 16
    cap = min(max(cap_hint, 8), max(n - 1, 1))
    while True:
        if out is not None and out.shape[0] == n and cap + 1 <= out.shape[1] <= 2 * cap + 2:
            half = out  # reuse: a fresh table costs its page faults (~40 % of a scan)
            cap = out.shape[1] - 1
        else:
            half = np.empty((n, cap + 1), dtype=np.int32)  # one spare column for the branch-free append
        out = None
        _scan_half(spos, lengths, periodic, r_list, cell_start, ncell, counts, half, cap)
        mx = int(counts.max()) if n else 0
        if mx <= cap:
            break
        cap = mx
    if cells_out is not None:
        cells_out["cell_start"] = cell_start
    return order, counts, half


def _axis_colours(n, periodic):
    """Colour of each of the n cells along one axis so that two cells of one
    colour are >= 3 apart (cyclically on a periodic axis): c % 3, with the 1–2
    remainder cells of a periodic axis whose count is not a multiple of 3 given
    colours of their own. Returns (colours, number of colours)."""
    c = np.arange(n)
    if n < 3:
        if periodic and n == 1:
            return np.zeros(n, dtype=np.int64), 1
        return c.astype(np.int64), max(n, 1)
    if periodic and n % 3:
        base = 3 * (n // 3)
        return np.where(c < base, c % 3, 3 + (c - base)).astype(np.int64), 3 + n % 3
    return (c % 3).astype(np.int64), 3


#: fewest work units per colour class wanted before fewer axes are coloured
MIN_UNITS = 4
#: chunks (private buffers) for kernels on grids with nothing to colour
N_CHUNKS = 4


def _x_blocks(ncell):
    """Schedule of x-plane blocks for grids with >= 8 planes along x (the
    outermost axis of the cell index): the half stencil writes a cell's
    particles and partners only in its own plane and the next one, so blocks
    of consecutive planes coloured even/odd never share a written plane
    (2 * B blocks, B = 8 or 4 per class, so 2, 4 or 8 threads share a class
    evenly; an even count keeps the periodic wrap between classes). Units are
    whole blocks: their cells are contiguous in memory and run in index order,
    so a plane is still in cache when it is processed after being a partner.
    Returns None when the grid is too thin along x."""
    nx, ny, nz = (int(k) for k in ncell)
    if nx < 8:
        return None
    b = 8 if nx >= 16 else 4
    nb = 2 * b
    bounds = (np.arange(nb + 1) * nx) // nb  # plane bounds of the blocks (each >= 1 plane)
    per_plane = ny * nz
    units = [np.arange(bounds[k] * per_plane, bounds[k + 1] * per_plane, dtype=np.int64) for k in range(nb)]
    order = [k for k in range(0, nb, 2)] + [k for k in range(1, nb, 2)]
    cells = np.concatenate([units[k] for k in order])
    sizes = np.array([len(units[k]) for k in order])
    unit_start = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    class_start = np.array([0, b, nb], dtype=np.int64)
    return class_start, unit_start, cells


def colour_classes(ncell, periodic, min_units: int = MIN_UNITS):
    """Schedule of cells for race-free Newton's-third-law kernels.

    Grids with >= 8 planes along x (and x not much shorter than the longest
    axis) get :func:`_x_blocks`. Otherwise cells are grouped into *units*
    (the cells sharing their coordinates on the coloured axes, i.e. a plane, a
    row or a single cell) and units into colour classes: along each coloured axis two units of one class are >= 3 cells
    apart (:func:`_axis_colours`), so their 27-cell neighbourhoods never
    overlap and the units of one class may run on different threads; a unit's
    cells run in order on one thread. The fewest axes are coloured (the
    longest first) that still give ``min_units`` units per class: fewer
    classes, fewer parallel regions per pass. The schedule depends only on the
    grid, never on the thread count, so results are bit-identical for any.

    Returns (class_start, unit_start, cells): the units of class k are
    ``class_start[k]:class_start[k+1]``, the cells of unit u are
    ``cells[unit_start[u]:unit_start[u+1]]``; ``cells`` lists every cell once,
    class by class, unit by unit (the one-thread order)."""
    ncell = np.asarray(ncell, dtype=np.int64)
    periodic = np.asarray(periodic, dtype=bool)
    blocks = _x_blocks(ncell)
    if blocks is not None and int(ncell[0]) * 4 >= int(ncell.max()):
        return blocks
    axes_by_size = sorted(range(3), key=lambda a: -int(ncell[a]))
    cols = [_axis_colours(int(ncell[a]), bool(periodic[a])) for a in range(3)]
    for m in range(1, 4):
        coloured = axes_by_size[:m]
        units_per_class = int(np.prod([max(int(ncell[a]) // 3, 1) for a in coloured]))
        if units_per_class >= min_units:
            break
    coloured = sorted(coloured)
    grid = np.stack(np.meshgrid(*[np.arange(int(k)) for k in ncell], indexing="ij"), -1).reshape(-1, 3)
    cls = np.zeros(len(grid), dtype=np.int64)
    unit = np.zeros(len(grid), dtype=np.int64)
    for a in coloured:
        col, k = cols[a]
        cls = cls * k + col[grid[:, a]]
        unit = unit * int(ncell[a]) + grid[:, a]
    # cell index is row-major over (x, y, z): sort by class, then unit, then cell
    cell = np.arange(len(grid), dtype=np.int64)
    order = np.lexsort((cell, unit, cls))
    cls_o, unit_o = cls[order], unit[order]
    new_unit = np.ones(len(order), dtype=bool)
    new_unit[1:] = (unit_o[1:] != unit_o[:-1]) | (cls_o[1:] != cls_o[:-1])
    unit_first = np.flatnonzero(new_unit)
    unit_start = np.concatenate([unit_first, [len(order)]]).astype(np.int64)
    ucls = cls_o[unit_first]
    new_cls = np.ones(len(ucls), dtype=bool)
    new_cls[1:] = ucls[1:] != ucls[:-1]
    class_start = np.concatenate([np.flatnonzero(new_cls), [len(ucls)]]).astype(np.int64)
    return class_start, unit_start, order.astype(np.int64)


@functools.lru_cache(maxsize=16)
def _schedule(ncell, periodic):
    """:func:`colour_classes` of a grid, computed once per grid shape (read-only)."""
    out = colour_classes(np.array(ncell), np.array(periodic))
    for a in out:
        a.setflags(write=False)
    return out


class HalfList:
    """A cell-sorted half neighbour list with what a Newton's-third-law kernel
    needs to stay race-free and deterministic: particles in sorted order
    (``order``, ``rank``), per cell ranges (``cell_start``), each unordered
    pair once in ``half[s, :counts[s]]`` (sorted indices), and the schedule
    of :func:`colour_classes`: classes (``class_start``) of units
    (``unit_start``) of cells (``class_cells``); the units of one class may be
    processed in parallel. ``out``: an (N, k) int32 table to reuse for
    ``half`` when wide enough (the engine passes the list it replaces, after
    its pair histories have been folded back). ``version``: the engine's
    build counter (frame.api.NeighborList)."""

    version = 0

    def __init__(self, pos, lengths, periodic, r_list, cap_hint=0, out=None):
        pos = _fold(pos, lengths, periodic)
        cells = {}
        self.order, self.counts, self.half = _half_list(pos, lengths, periodic, r_list, cap_hint, cells, out)
        self.rank = np.empty_like(self.order)
        self.rank[self.order] = np.arange(len(self.order))
        self.cell_start = cells["cell_start"]
        self.ncell = cells["ncell"]
        self.class_start, self.unit_start, self.class_cells = _schedule(
            tuple(int(k) for k in self.ncell), tuple(bool(p) for p in periodic)
        )
        self.chunk_start = self._chunks(N_CHUNKS) if np.diff(self.class_start).max() < 2 else None
        self.max_count = int(self.counts.max()) if len(self.counts) else 0
        self._full = None

    def _chunks(self, p):
        """``p`` + 1 bounds into ``class_cells`` cutting it into ``p`` runs of
        about equal particle counts (for grids with nothing to colour)."""
        per_cell = np.diff(self.cell_start)[self.class_cells]
        cum = np.concatenate([[0], np.cumsum(per_cell)])
        cuts = np.searchsorted(cum, np.linspace(0, cum[-1], p + 1)[1:-1])
        return np.concatenate([[0], cuts, [len(self.class_cells)]]).astype(np.int64)

    def schedule(self) -> tuple:
        """(cell_start, class_start, unit_start, class_cells, counts, half): what a
        coloured half-list kernel loops over."""
        return self.cell_start, self.class_start, self.unit_start, self.class_cells, self.counts, self.half

    def full(self):
        """(start, nbrs) full list in sorted indices (computed once)."""
        if self._full is None:
            self._full = _to_full_sorted(self.counts, self.half, len(self.order))
        return self._full


def build_verlet_list(pos, lengths, periodic, r_list, cap_hint: int = 0):
    """Full neighbour list of all pairs closer than ``r_list``, in original
    particle indices: returns ``(start, nbrs)`` with the neighbours of i in
    ``nbrs[start[i]:start[i+1]]`` (int32), in an order that depends only on the
    positions (not on the thread count). See :func:`build_sorted_list`."""
    order, rank, start, nbrs = build_sorted_list(pos, lengths, periodic, r_list, cap_hint)
    return sorted_to_original(order, rank, start, nbrs)


def build_sorted_list(pos, lengths, periodic, r_list, cap_hint: int = 0):
    """Full neighbour list in cell-sorted index space (the mirrored
    :class:`HalfList`). Returns ``(order, rank, start, nbrs)`` where
    ``order[s]`` is the particle at sorted position s, ``rank = order^-1``,
    and the list rows and entries are sorted indices."""
    h = HalfList(pos, lengths, periodic, r_list, cap_hint)
    start, nbrs = h.full()
    return h.order, h.rank, start, nbrs


@njit(parallel=True, cache=True)
def max_displacement_exceeds(pos, ref, limit):
    """True when some particle moved more than ``limit`` since ``ref`` (every
    step: a threaded count, no early exit, since mostly none has)."""
    lim2 = limit * limit
    n_over = 0
    for i in prange(pos.shape[0]):
        dx = pos[i, 0] - ref[i, 0]
        dy = pos[i, 1] - ref[i, 1]
        dz = pos[i, 2] - ref[i, 2]
        n_over += 1 if dx * dx + dy * dy + dz * dz > lim2 else 0
    return n_over > 0


@njit(cache=True)
def max_displacement(pos, ref):
    """(largest displacement since ``ref``, index of that particle)."""
    best = 0.0
    k = 0
    for i in range(pos.shape[0]):
        dx = pos[i, 0] - ref[i, 0]
        dy = pos[i, 1] - ref[i, 1]
        dz = pos[i, 2] - ref[i, 2]
        d2 = dx * dx + dy * dy + dz * dz
        if not (d2 <= best):  # also catches NaN
            best = d2
            k = i
    return np.sqrt(best), k


@njit(cache=True)
def wrap_positions(pos, images, lengths, periodic):
    """Wrap positions into [0, L) on periodic axes, counting image shifts."""
    for i in range(pos.shape[0]):
        for a in range(3):
            if periodic[a]:
                s = np.floor(pos[i, a] / lengths[a])
                if s != 0.0:
                    pos[i, a] -= s * lengths[a]
                    images[i, a] += int(s)
                    if pos[i, a] >= lengths[a]:  # round-off guard
                        pos[i, a] -= lengths[a]
                        images[i, a] += 1


def brute_force_pairs(pos, lengths, periodic, r):
    """All unordered pairs (i<j) closer than r, O(N^2) in NumPy (for tests)."""
    d = pos[:, None, :] - pos[None, :, :]
    for a in range(3):
        if periodic[a]:
            d[..., a] -= lengths[a] * np.rint(d[..., a] / lengths[a])
    r2 = (d**2).sum(-1)
    i, j = np.nonzero(np.triu(r2 < r * r, 1))
    return set(zip(i.tolist(), j.tolist()))
