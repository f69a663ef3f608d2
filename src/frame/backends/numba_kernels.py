"""Small numba kernels for the numba backend: LJ forces and integrator steps.

All loops over particles run in ``prange`` and write only their own
particle's entries, so they are race-free and thread-count independent.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .rng import gaussian


@njit(inline="always", cache=True)
def add_pair_virial(virial_i, i, j, h, dx, dy, dz):
    """Half of the pair virial r_ij ⊗ f_ij to each of i and j: ``h`` = f/(2r)
    [energy/length²] times (xx, xy, xz, yy, yz, zz) of the displacement."""
    w0 = h * dx * dx
    w1 = h * dx * dy
    w2 = h * dx * dz
    w3 = h * dy * dy
    w4 = h * dy * dz
    w5 = h * dz * dz
    virial_i[i, 0] += w0
    virial_i[i, 1] += w1
    virial_i[i, 2] += w2
    virial_i[i, 3] += w3
    virial_i[i, 4] += w4
    virial_i[i, 5] += w5
    virial_i[j, 0] += w0
    virial_i[j, 1] += w1
    virial_i[j, 2] += w2
    virial_i[j, 3] += w3
    virial_i[j, 4] += w4
    virial_i[j, 5] += w5


@njit(inline="always", cache=True)
def box_scalars(lengths, periodic):
    """(L_x, L_y, L_z, 1/L_x, 1/L_y, 1/L_z) with 0, 0 on free axes, so that
    d -= L rint(d / L) is the minimum image on periodic axes and a no-op on
    free ones, without a branch in a pair loop."""
    lx = lengths[0] if periodic[0] else 0.0
    ly = lengths[1] if periodic[1] else 0.0
    lz = lengths[2] if periodic[2] else 0.0
    return (
        lx,
        ly,
        lz,
        1.0 / lx if periodic[0] else 0.0,
        1.0 / ly if periodic[1] else 0.0,
        1.0 / lz if periodic[2] else 0.0,
    )


@njit(inline="always", cache=True)
def min_image_delta(xi, yi, zi, pos, j, box):
    """r_i − r_j, minimum image on the periodic axes of ``box`` (:func:`box_scalars`)."""
    lx, ly, lz, ilx, ily, ilz = box
    dx = xi - pos[j, 0]
    dy = yi - pos[j, 1]
    dz = zi - pos[j, 2]
    return dx - lx * np.rint(dx * ilx), dy - ly * np.rint(dy * ily), dz - lz * np.rint(dz * ilz)


@njit(inline="always", fastmath=True, cache=True)
def _lj_pair(r2, c12, c6, rc2, shift, weight):
    """Cut-and-shift LJ (2.7) of one pair: (f/r [force/length], half the pair
    energy), both zero beyond r_c or with ``weight`` 0 (branch-free)."""
    inside = (1.0 if r2 < rc2 else 0.0) * weight
    ir2 = inside / r2
    ir6 = ir2 * ir2 * ir2
    a = c12 * ir6 * ir6
    b = c6 * ir6
    return (12.0 * a - 6.0 * b) * ir2, 0.5 * (a - b - inside * shift)


@njit(inline="always", fastmath=True, cache=True)
def _lj_cell(
    c,
    pos,
    types,
    lengths,
    periodic,
    cell_start,
    counts,
    half,
    c12,
    c6,
    rc2,
    shift,
    maskf,
    force,
    energy_i,
    virial_i,
    need_energy,
    need_virial,
):
    box = box_scalars(lengths, periodic)
    for i in range(cell_start[c], cell_start[c + 1]):
        mi = maskf[i]
        ti = types[i]
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        fx = 0.0
        fy = 0.0
        fz = 0.0
        for m in range(counts[i]):
            j = half[i, m]
            tj = types[j]
            dx, dy, dz = min_image_delta(xi, yi, zi, pos, j, box)
            fr, u = _lj_pair(
                dx * dx + dy * dy + dz * dz, c12[ti, tj], c6[ti, tj], rc2[ti, tj], shift[ti, tj], mi * maskf[j]
            )
            gx = fr * dx
            gy = fr * dy
            gz = fr * dz
            fx += gx
            fy += gy
            fz += gz
            force[j, 0] -= gx
            force[j, 1] -= gy
            force[j, 2] -= gz
            if need_energy:
                energy_i[i] += u
                energy_i[j] += u
            if need_virial:
                add_pair_virial(virial_i, i, j, 0.5 * fr, dx, dy, dz)
        force[i, 0] += fx
        force[i, 1] += fy
        force[i, 2] += fz


@njit(parallel=True, fastmath=True, cache=True)
def lj_forces_half(
    pos,
    types,
    lengths,
    periodic,
    cell_start,
    class_start,
    unit_start,
    class_cells,
    counts,
    half,
    c12,
    c6,
    rc2,
    shift,
    maskf,
    force,
    energy_i,
    virial_i,
    need_energy,
    need_virial,
):
    """Cut-and-shift LJ (2.7) over a half list with Newton's third law:
    F_i += f_ij, F_j −= f_ij, f_ij = (48 ε σ¹²/r¹⁴ − 24 ε σ⁶/r⁸) r_ij for r < r_c.

    Cells are processed colour class by colour class; cells of one class
    have disjoint neighbourhoods, so the scattered writes to partners never
    race, and every particle receives its contributions in the same order
    whatever the thread count (bit-identical results). Inputs in sorted order.
    """
    for k in range(class_start.shape[0] - 1):
        for u in prange(class_start[k], class_start[k + 1]):
            for q in range(unit_start[u], unit_start[u + 1]):
                _lj_cell(
                    class_cells[q],
                    pos,
                    types,
                    lengths,
                    periodic,
                    cell_start,
                    counts,
                    half,
                    c12,
                    c6,
                    rc2,
                    shift,
                    maskf,
                    force,
                    energy_i,
                    virial_i,
                    need_energy,
                    need_virial,
                )


@njit(fastmath=True, cache=True)
def lj_forces_half_serial(
    pos,
    types,
    lengths,
    periodic,
    cell_start,
    class_start,
    unit_start,
    class_cells,
    counts,
    half,
    c12,
    c6,
    rc2,
    shift,
    maskf,
    force,
    energy_i,
    virial_i,
    need_energy,
    need_virial,
):
    """:func:`lj_forces_half` on one thread without parallel regions (one per
    colour class there): the same cell sequence, so the same bits."""
    for q in range(class_cells.shape[0]):
        _lj_cell(
            class_cells[q],
            pos,
            types,
            lengths,
            periodic,
            cell_start,
            counts,
            half,
            c12,
            c6,
            rc2,
            shift,
            maskf,
            force,
            energy_i,
            virial_i,
            need_energy,
            need_virial,
        )


@njit(inline="always", fastmath=True, cache=True)
def _lj_cell_uniform(
    c,
    pos,
    lengths,
    periodic,
    cell_start,
    counts,
    half,
    c12,
    c6,
    rc2,
    shift,
    force,
    energy_i,
    virial_i,
    need_energy,
    need_virial,
):
    """:func:`_lj_cell` for one parameter set and every particle in the term
    (scalars instead of per-type tables: ~40 % fewer loads per pair)."""
    box = box_scalars(lengths, periodic)
    for i in range(cell_start[c], cell_start[c + 1]):
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        fx = 0.0
        fy = 0.0
        fz = 0.0
        row = half[i]
        for m in range(counts[i]):
            j = row[m]
            dx, dy, dz = min_image_delta(xi, yi, zi, pos, j, box)
            fr, u = _lj_pair(dx * dx + dy * dy + dz * dz, c12, c6, rc2, shift, 1.0)
            gx = fr * dx
            gy = fr * dy
            gz = fr * dz
            fx += gx
            fy += gy
            fz += gz
            force[j, 0] -= gx
            force[j, 1] -= gy
            force[j, 2] -= gz
            if need_energy:
                energy_i[i] += u
                energy_i[j] += u
            if need_virial:
                add_pair_virial(virial_i, i, j, 0.5 * fr, dx, dy, dz)
        force[i, 0] += fx
        force[i, 1] += fy
        force[i, 2] += fz


@njit(inline="always", fastmath=True, cache=True)
def _lj_cell_uniform_totals(
    c,
    pos,
    lengths,
    periodic,
    cell_start,
    counts,
    half,
    c12,
    c6,
    rc2,
    shift,
    force,
    energy_i,
    virial_i,
    need_energy,
    need_virial,
):
    """:func:`_lj_cell_uniform` for a pass that needs only the total energy and
    virial: each pair's whole energy and virial go to its row particle, kept in
    registers (the per-particle split is not formed; the sums are the same)."""
    box = box_scalars(lengths, periodic)
    for i in range(cell_start[c], cell_start[c + 1]):
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        fx = 0.0
        fy = 0.0
        fz = 0.0
        ei = 0.0
        w0 = 0.0
        w1 = 0.0
        w2 = 0.0
        w3 = 0.0
        w4 = 0.0
        w5 = 0.0
        row = half[i]
        for m in range(counts[i]):
            j = row[m]
            dx, dy, dz = min_image_delta(xi, yi, zi, pos, j, box)
            fr, u = _lj_pair(dx * dx + dy * dy + dz * dz, c12, c6, rc2, shift, 1.0)
            gx = fr * dx
            gy = fr * dy
            gz = fr * dz
            fx += gx
            fy += gy
            fz += gz
            force[j, 0] -= gx
            force[j, 1] -= gy
            force[j, 2] -= gz
            ei += u
            w0 += gx * dx
            w1 += gx * dy
            w2 += gx * dz
            w3 += gy * dy
            w4 += gy * dz
            w5 += gz * dz
        force[i, 0] += fx
        force[i, 1] += fy
        force[i, 2] += fz
        if need_energy:
            energy_i[i] += 2.0 * ei
        if need_virial:
            virial_i[i, 0] += w0
            virial_i[i, 1] += w1
            virial_i[i, 2] += w2
            virial_i[i, 3] += w3
            virial_i[i, 4] += w4
            virial_i[i, 5] += w5


@njit(parallel=True, fastmath=True, cache=True)
def lj_uniform_half_totals(
    pos,
    lengths,
    periodic,
    cell_start,
    class_start,
    unit_start,
    class_cells,
    counts,
    half,
    c12,
    c6,
    rc2,
    shift,
    force,
    energy_i,
    virial_i,
    need_energy,
    need_virial,
):
    """:func:`lj_uniform_half` for totals only (see :func:`_lj_cell_uniform_totals`)."""
    for k in range(class_start.shape[0] - 1):
        for u in prange(class_start[k], class_start[k + 1]):
            for q in range(unit_start[u], unit_start[u + 1]):
                _lj_cell_uniform_totals(
                    class_cells[q],
                    pos,
                    lengths,
                    periodic,
                    cell_start,
                    counts,
                    half,
                    c12,
                    c6,
                    rc2,
                    shift,
                    force,
                    energy_i,
                    virial_i,
                    need_energy,
                    need_virial,
                )


@njit(fastmath=True, cache=True)
def lj_uniform_half_totals_serial(
    pos,
    lengths,
    periodic,
    cell_start,
    class_start,
    unit_start,
    class_cells,
    counts,
    half,
    c12,
    c6,
    rc2,
    shift,
    force,
    energy_i,
    virial_i,
    need_energy,
    need_virial,
):
    """:func:`lj_uniform_half_totals` on one thread (same cell order, same bits)."""
    for q in range(class_cells.shape[0]):
        _lj_cell_uniform_totals(
            class_cells[q],
            pos,
            lengths,
            periodic,
            cell_start,
            counts,
            half,
            c12,
            c6,
            rc2,
            shift,
            force,
            energy_i,
            virial_i,
            need_energy,
            need_virial,
        )


@njit(parallel=True, fastmath=True, cache=True)
def lj_uniform_half(
    pos,
    lengths,
    periodic,
    cell_start,
    class_start,
    unit_start,
    class_cells,
    counts,
    half,
    c12,
    c6,
    rc2,
    shift,
    force,
    energy_i,
    virial_i,
    need_energy,
    need_virial,
):
    """:func:`lj_forces_half` with one parameter set (c12 = 4εσ¹², c6 = 4εσ⁶,
    rc2 = r_c², shift = the energy shift), all particles in the term."""
    for k in range(class_start.shape[0] - 1):
        for u in prange(class_start[k], class_start[k + 1]):
            for q in range(unit_start[u], unit_start[u + 1]):
                _lj_cell_uniform(
                    class_cells[q],
                    pos,
                    lengths,
                    periodic,
                    cell_start,
                    counts,
                    half,
                    c12,
                    c6,
                    rc2,
                    shift,
                    force,
                    energy_i,
                    virial_i,
                    need_energy,
                    need_virial,
                )


@njit(parallel=True, fastmath=True, cache=True)
def lj_uniform_half_forces(
    pos,
    lengths,
    periodic,
    cell_start,
    class_start,
    unit_start,
    class_cells,
    counts,
    half,
    c12,
    c6,
    rc2,
    force,
    energy_i,
    virial_i,
):
    """:func:`lj_uniform_half`, forces only (the flags are constants here, so
    the energy and virial code is compiled out of the pair loop)."""
    for k in range(class_start.shape[0] - 1):
        for u in prange(class_start[k], class_start[k + 1]):
            for q in range(unit_start[u], unit_start[u + 1]):
                _lj_cell_uniform(
                    class_cells[q],
                    pos,
                    lengths,
                    periodic,
                    cell_start,
                    counts,
                    half,
                    c12,
                    c6,
                    rc2,
                    0.0,
                    force,
                    energy_i,
                    virial_i,
                    False,
                    False,
                )


@njit(fastmath=True, cache=True)
def lj_uniform_half_serial(
    pos,
    lengths,
    periodic,
    cell_start,
    class_start,
    unit_start,
    class_cells,
    counts,
    half,
    c12,
    c6,
    rc2,
    shift,
    force,
    energy_i,
    virial_i,
    need_energy,
    need_virial,
):
    """:func:`lj_uniform_half` on one thread (same cell order, same bits)."""
    for q in range(class_cells.shape[0]):
        _lj_cell_uniform(
            class_cells[q],
            pos,
            lengths,
            periodic,
            cell_start,
            counts,
            half,
            c12,
            c6,
            rc2,
            shift,
            force,
            energy_i,
            virial_i,
            need_energy,
            need_virial,
        )


@njit(fastmath=True, cache=True)
def lj_uniform_half_forces_serial(
    pos,
    lengths,
    periodic,
    cell_start,
    class_start,
    unit_start,
    class_cells,
    counts,
    half,
    c12,
    c6,
    rc2,
    force,
    energy_i,
    virial_i,
):
    """:func:`lj_uniform_half_forces` on one thread (same cell order, same bits)."""
    for q in range(class_cells.shape[0]):
        _lj_cell_uniform(
            class_cells[q],
            pos,
            lengths,
            periodic,
            cell_start,
            counts,
            half,
            c12,
            c6,
            rc2,
            0.0,
            force,
            energy_i,
            virial_i,
            False,
            False,
        )


@njit(parallel=True, fastmath=True, cache=True)
def lj_uniform_chunks(
    pos,
    lengths,
    periodic,
    cell_start,
    chunk_start,
    class_cells,
    counts,
    half,
    c12,
    c6,
    rc2,
    shift,
    fbuf,
    ebuf,
    wbuf,
    need_energy,
    need_virial,
):
    """:func:`lj_uniform_half` for cell grids too small to colour (fewer than
    two units per class, e.g. 5 cells per periodic edge): the cells are cut
    into a fixed number of chunks (``chunk_start`` into ``class_cells``), each
    chunk writes its own buffer ``fbuf[p]`` (zeroed by the caller) and
    :func:`reduce_chunks` sums them in chunk order. The chunks depend on the
    grid only, so the result is the same to the bit for any thread count."""
    for p in prange(chunk_start.shape[0] - 1):
        f = fbuf[p]
        e = ebuf[p]
        w = wbuf[p]
        for q in range(chunk_start[p], chunk_start[p + 1]):
            if need_energy or need_virial:
                _lj_cell_uniform(
                    class_cells[q],
                    pos,
                    lengths,
                    periodic,
                    cell_start,
                    counts,
                    half,
                    c12,
                    c6,
                    rc2,
                    shift,
                    f,
                    e,
                    w,
                    need_energy,
                    need_virial,
                )
            else:
                _lj_cell_uniform(
                    class_cells[q],
                    pos,
                    lengths,
                    periodic,
                    cell_start,
                    counts,
                    half,
                    c12,
                    c6,
                    rc2,
                    0.0,
                    f,
                    e,
                    w,
                    False,
                    False,
                )


@njit(parallel=True, cache=True)
def reduce_chunks(buf, out):
    """out[i] = Σ_p buf[p, i] in chunk order (rows of k entries)."""
    for i in prange(buf.shape[1]):
        for a in range(buf.shape[2]):
            acc = 0.0
            for p in range(buf.shape[0]):
                acc += buf[p, i, a]
            out[i, a] = acc


@njit(parallel=True, cache=True)
def gather_rows(src, order, dst):
    """dst[s] = src[order[s]] for (N, k) arrays."""
    for s in prange(order.shape[0]):
        i = order[s]
        for a in range(src.shape[1]):
            dst[s, a] = src[i, a]


@njit(parallel=True, cache=True)
def scatter_add_rows(src, order, dst):
    """dst[order[s]] += src[s] for (N, k) arrays."""
    for s in prange(order.shape[0]):
        i = order[s]
        for a in range(src.shape[1]):
            dst[i, a] += src[s, a]


@njit(parallel=True, cache=True)
def vv_first_half(pos, vel, force, invm, dt, movable):
    """Velocity Verlet (2.5): v += F dt/(2m); x += v dt."""
    for i in prange(pos.shape[0]):
        if not movable[i]:
            continue
        h = 0.5 * dt * invm[i]
        for a in range(3):
            vel[i, a] += h * force[i, a]
            pos[i, a] += dt * vel[i, a]


@njit(parallel=True, cache=True)
def baoab_first_half(pos, vel, force, invm, dt, movable, thermo, c1, c2, kT, seed, step):
    """BAOA part of BAOAB Langevin on the particles with ``thermo`` set:
    v += F dt/(2m); x += v dt/2; v = c1 v + c2 sqrt(kT/m) xi; x += v dt/2,
    with c1 = exp(-gamma dt), c2 = sqrt(1 - c1^2) and xi keyed by
    (seed, step, i). Other movable particles follow velocity Verlet."""
    for i in prange(pos.shape[0]):
        if not movable[i]:
            continue
        h = 0.5 * dt * invm[i]
        if thermo[i]:
            sd = c2 * np.sqrt(kT * invm[i])
            for a in range(3):
                v = vel[i, a] + h * force[i, a]
                pos[i, a] += 0.5 * dt * v
                v = c1 * v + sd * gaussian(seed, step, i, 0, a)
                pos[i, a] += 0.5 * dt * v
                vel[i, a] = v
        else:
            for a in range(3):
                vel[i, a] += h * force[i, a]
                pos[i, a] += dt * vel[i, a]


@njit(parallel=True, cache=True)
def vv_second_half(vel, force, invm, dt, movable):
    """Velocity Verlet (2.6): v += F(t+dt) dt/(2m)."""
    for i in prange(vel.shape[0]):
        if not movable[i]:
            continue
        h = 0.5 * dt * invm[i]
        for a in range(3):
            vel[i, a] += h * force[i, a]


@njit(cache=True)
def pair_histogram_half(spos, lengths, periodic, counts, half, r_max, hist):
    """Add to ``hist`` (bins over [0, r_max)) every pair distance of a half list
    (sorted positions ``spos``; each pair once), minimum image on periodic axes.
    The RDF's pair count without materialising the pairs."""
    bins = hist.shape[0]
    scale = bins / r_max
    r2max = r_max * r_max
    box = box_scalars(lengths, periodic)
    for s in range(spos.shape[0]):
        xi, yi, zi = spos[s, 0], spos[s, 1], spos[s, 2]
        for m in range(counts[s]):
            dx, dy, dz = min_image_delta(xi, yi, zi, spos, half[s, m], box)
            r2 = dx * dx + dy * dy + dz * dz
            if r2 < r2max:
                k = int(np.sqrt(r2) * scale)
                if k < bins:
                    hist[k] += 1.0
