"""Verlet/cell lists equal brute force (property-based) and rebuild on skin/2."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import frame
from frame.backends.neighbors import brute_force_pairs, build_verlet_list


def _pairs(start, nbrs):
    out = set()
    for i in range(len(start) - 1):
        for j in nbrs[start[i] : start[i + 1]]:
            out.add((min(i, int(j)), max(i, int(j))))
    return out


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(2, 150),
    seed=st.integers(0, 10_000),
    periodic=st.tuples(st.booleans(), st.booleans(), st.booleans()),
    lx=st.floats(3.0, 12.0),
    ly=st.floats(3.0, 12.0),
    lz=st.floats(3.0, 12.0),
    r=st.floats(0.3, 1.5),
)
def test_verlet_list_equals_brute_force(n, seed, periodic, lx, ly, lz, r):
    rng = np.random.default_rng(seed)
    L = np.array([lx, ly, lz])
    per = np.array(periodic)
    pos = rng.random((n, 3)) * L
    pos[:, ~per] *= 1.3  # free axes: particles may spill past the nominal box
    pos[:, ~per] -= 0.15 * L[~per]
    start, nbrs = build_verlet_list(pos, L, per, r)
    full = _pairs(start, nbrs)
    # a full list: every pair appears from both sides
    assert len(nbrs) == 2 * len(full)
    assert full == brute_force_pairs(pos, L, per, r)


def test_cluster_on_lattice_boundaries():
    """Particles exactly on cell faces and at x = 0 and x -> L are binned correctly."""
    L = np.array([6.0, 6.0, 6.0])
    g = np.arange(0, 6, 1.0)
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    per = np.array([True, True, True])
    start, nbrs = build_verlet_list(pos, L, per, 1.5)
    assert _pairs(start, nbrs) == brute_force_pairs(pos, L, per, 1.5)
    # each lattice site has 6 nearest + 12 next-nearest neighbours within 1.5
    assert np.all(np.diff(start) == 18)


def test_rebuild_happens_only_after_half_skin(small_liquid, lj_ff):
    eng = frame.NumbaBackend(skin=0.4).compile(small_liquid, lj_ff, frame.VelocityVerlet(dt=0.005))
    builds = eng.n_builds
    eng.pos[0, 0] += 0.19  # < skin/2
    assert not eng.ensure_neighbors()
    eng.pos[0, 0] += 0.02  # now > skin/2
    assert eng.ensure_neighbors()
    assert eng.n_builds == builds + 1


@settings(max_examples=80, deadline=None)
@given(
    nx=st.integers(1, 40),
    ny=st.integers(1, 10),
    nz=st.integers(1, 10),
    periodic=st.tuples(st.booleans(), st.booleans(), st.booleans()),
)
def test_colour_classes_have_disjoint_neighbourhoods(nx, ny, nz, periodic):
    """Units of one class never write the same cell (a cell's rows write their own
    cell and the half-stencil partner cells, cyclic on periodic axes), so
    Newton's-third-law writes of one class cannot race; every cell is in
    exactly one unit; few classes when the grid allows."""
    from frame.backends.neighbors import MIN_UNITS, colour_classes

    n = np.array([nx, ny, nz])
    per = np.array(periodic)
    for a in range(3):  # the cell grid collapses periodic axes with < 3 cells to one cell
        if per[a] and n[a] < 3:
            n[a] = 1
    cstart, ustart, cells = colour_classes(n, per)
    assert sorted(cells.tolist()) == list(range(int(np.prod(n))))
    assert cstart[0] == 0 and cstart[-1] == len(ustart) - 1 and ustart[-1] == len(cells)
    # cells a cell's rows write: itself and its half-stencil partners (offsets
    # lexicographically > 0, wrapped on periodic axes, dropped off free edges)
    offs = [(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1) if (a, b, c) >= (0, 0, 0)]

    def footprint(cell):
        x = np.array(np.unravel_index(cell, n))
        out = set()
        for d in offs:
            if any(n[a] == 1 and d[a] != 0 for a in range(3)):
                continue
            y = x + d
            if any((not per[a]) and not (0 <= y[a] < n[a]) for a in range(3)):
                continue
            out.add(int(np.ravel_multi_index(tuple(y % n), n)))
        return out

    for k in range(len(cstart) - 1):
        seen = {}
        for u in range(cstart[k], cstart[k + 1]):
            for c in cells[ustart[u] : ustart[u + 1]]:
                for w in footprint(int(c)):
                    assert seen.setdefault(w, u) == u, f"class {k}: units {seen[w]} and {u} both write cell {w}"
    if max(n) >= 3 * MIN_UNITS:  # one axis long enough: one coloured axis or x blocks, few classes
        assert len(cstart) - 1 <= 5
