"""numba kernels of the DEM plugin (small, one model each).

All pair kernels loop over the engine's cell-sorted *half* list (each pair
once, Newton's third law), colour class by colour class of cell units (see
frame.backends.neighbors.colour_classes): race-free, and the same bits for any
thread count.
Lengths in units of the particle radius R (packing) or in any consistent unit
(pressing runs in reduced units R = sigma_N = m = 1, see ``pressing.py``).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from frame.api import add_pair_virial, box_scalars, gaussian, min_image, min_image_delta

#: Prandtl constant of the Coube law (3.3): k_L = pi (2 + pi) / sqrt(3)
K_L = np.pi * (2.0 + np.pi) / np.sqrt(3.0)

#: ``kind`` of :func:`gap_forces_half`
REPULSION = 0
CONTACT_POTENTIAL = 1


@njit(inline="always", cache=True)
def _gap_rows(
    i0,
    i1,
    kind,
    pos,
    radius,
    box,
    counts,
    half,
    eps,
    delta,
    gap_cut,
    a,
    xc,
    ec,
    mask,
    all_in,
    force,
    energy_i,
    virial_i,
    min_gap,
    stiff,
    bad,
    need_energy,
    need_virial,
    need_stiffness,
):
    """Rows i0..i1-1 of :func:`gap_forces_half` for ``kind`` (a constant at each call site)."""
    for i in range(i0, i1):
        if not all_in and not mask[i]:
            continue
        xi = pos[i, 0]
        yi = pos[i, 1]
        zi = pos[i, 2]
        ri = radius[i]
        fx = 0.0
        fy = 0.0
        fz = 0.0
        gi = min_gap[i]
        for m in range(counts[i]):
            j = half[i, m]
            if not all_in and not mask[j]:
                continue
            dx, dy, dz = min_image_delta(xi, yi, zi, pos, j, box)
            r2 = dx * dx + dy * dy + dz * dz
            if kind == REPULSION:
                rb = 1.0
                rc = ri + radius[j] + xc - delta  # x >= xc beyond
            else:
                rb = 0.5 * (ri + radius[j])
                rc = (xc + 2.0 - delta) * rb
            if r2 > rc * rc * (1.0 + 1e-9):
                continue  # a skin pair beyond the cut (margin: the exact test on x follows)
            r = np.sqrt(r2)
            if kind == REPULSION:
                x = r - (ri + radius[j]) + delta
            else:
                x = r / rb - 2.0 + delta
            if x <= 0.0:
                bad[i] = j
                bad[j] = i
                gi = 0.0
                min_gap[j] = 0.0
                continue
            if x >= xc:
                continue
            g = x * rb
            gi = min(gi, g)
            min_gap[j] = min(min_gap[j], g)
            ix = 1.0 / x
            if kind == REPULSION:
                ix4 = ix * ix * ix * ix
                fmag = eps * ix4 * ix
                fr = fmag / r
                k = 5.0 * fmag * ix + fr
                u = 0.25 * eps * ix4 - ec
            else:
                ix2 = ix * ix
                ix5 = ix2 * ix2 * ix
                fmag = eps * (a * ix5 - ix2) / rb  # > 0 repulsive
                fr = fmag / r
                k = abs(eps * (5.0 * a * ix5 * ix - 2.0 * ix2 * ix) / (rb * rb)) + abs(fr) if need_stiffness else 0.0
                u = eps * (0.25 * a * ix2 * ix2 - ix) - ec
            if need_stiffness:
                stiff[i] += k
                stiff[j] += k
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
                energy_i[i] += 0.5 * u
                energy_i[j] += 0.5 * u
            if need_virial:
                add_pair_virial(virial_i, i, j, 0.5 * fr, dx, dy, dz)
        force[i, 0] += fx
        force[i, 1] += fy
        force[i, 2] += fz
        min_gap[i] = gi


@njit(parallel=True, cache=True)
def gap_forces_half(
    kind,
    pos,
    radius,
    lengths,
    periodic,
    cell_start,
    class_start,
    unit_start,
    class_cells,
    counts,
    half,
    eps,
    theta,
    delta,
    gap_cut,
    mask,
    all_in,
    force,
    energy_i,
    virial_i,
    min_gap,
    stiff,
    bad,
    need_energy,
    need_virial,
    need_stiffness=True,
):
    """The packing potentials over the engine's cell-sorted half list, each pair
    once with Newton's third law, colour classes of cell units in parallel
    (race-free, the same bits for any thread count). ``kind`` REPULSION: (3.1)
    phi = eps/(4x^4) - eps/(4x_c^4), x = r - (R_i + R_j) + delta, cut at
    x_c = ``gap_cut``; CONTACT_POTENTIAL: (3.2) phi = eps[a/(4x^4) - 1/x] - phi(r_c),
    x = r/Rb - 2 + delta, a = (theta - 2 + delta)^3, Rb = (R_i + R_j)/2, cut at
    r_c = ``gap_cut`` Rb. Also per particle: the smallest gap x Rb (``min_gap``),
    the Hessian diagonal estimate sum |phi''| + |phi'|/r (``stiff``; only with
    ``need_stiffness``: no integrator but ``dem_overdamped`` and a mass-scaled
    ``dem_fire`` reads it) and a partner
    inside the singularity (``bad``). Inputs in sorted order; the caller zeroes the outputs
    and sets ``min_gap`` to its no-neighbour value and ``bad`` to -1 (``bad``
    gets a sorted partner index)."""
    box = box_scalars(lengths, periodic)
    if kind == REPULSION:
        a = 0.0
        xc = gap_cut
        ec = eps / (4.0 * gap_cut**4)
    else:
        a = (theta - 2.0 + delta) ** 3
        xc = gap_cut - 2.0 + delta
        ec = eps * (a / (4.0 * xc**4) - 1.0 / xc)
    for k in range(class_start.shape[0] - 1):
        for u in prange(class_start[k], class_start[k + 1]):
            for q in range(unit_start[u], unit_start[u + 1]):
                c = class_cells[q]
                if kind == REPULSION:
                    _gap_rows(
                        cell_start[c],
                        cell_start[c + 1],
                        REPULSION,
                        pos,
                        radius,
                        box,
                        counts,
                        half,
                        eps,
                        delta,
                        gap_cut,
                        a,
                        xc,
                        ec,
                        mask,
                        all_in,
                        force,
                        energy_i,
                        virial_i,
                        min_gap,
                        stiff,
                        bad,
                        need_energy,
                        need_virial,
                        need_stiffness,
                    )
                else:
                    _gap_rows(
                        cell_start[c],
                        cell_start[c + 1],
                        CONTACT_POTENTIAL,
                        pos,
                        radius,
                        box,
                        counts,
                        half,
                        eps,
                        delta,
                        gap_cut,
                        a,
                        xc,
                        ec,
                        mask,
                        all_in,
                        force,
                        energy_i,
                        virial_i,
                        min_gap,
                        stiff,
                        bad,
                        need_energy,
                        need_virial,
                        need_stiffness,
                    )


@njit(inline="always", cache=True)
def coube_normal_force(delta, delta_min, rb, sigma_n, big_i, big_j):
    """Coube contact law with history, normal force magnitude [force] (> 0 repulsive).

    loading (delta >= delta_min), Prandtl (3.3):  F = k_L sigma_N R delta
    unloading (delta < delta_min) (3.4):          F = sigma_N R [ (X/2) delta - (X/2 - k_L) delta_min ],
        X = I + J delta_min / (2R);  continuous at delta = delta_min;  F = 0 where it would attract.
    """
    if delta <= 0.0:
        return 0.0
    if delta >= delta_min:
        return K_L * sigma_n * rb * delta
    x = big_i + big_j * delta_min / (2.0 * rb)
    f = sigma_n * rb * (0.5 * x * delta - (0.5 * x - K_L) * delta_min)
    return f if f > 0.0 else 0.0


@njit(inline="always", cache=True)
def _coube_rows(
    i0,
    i1,
    pos,
    vel,
    radius,
    box,
    counts,
    half,
    sigma_n,
    big_i,
    big_j,
    damping,
    mask,
    all_in,
    slot_start,
    dmin,
    force,
    virial_i,
    row_max,
    need_virial,
):
    """Rows i0..i1-1 of :func:`coube_half_par`. Branch-free in the pair loop
    (most list pairs are not in contact, and a mispredicted branch costs more
    than the arithmetic): every pair is evaluated and multiplied by its
    contact flag; the loading/unloading choice of (3.3)/(3.4) is a select.
    ``box``: :func:`frame.backends.numba_kernels.box_scalars`."""
    for i in range(i0, i1):
        if not all_in and not mask[i]:
            continue
        xi = pos[i, 0]
        yi = pos[i, 1]
        zi = pos[i, 2]
        vxi = vel[i, 0]
        vyi = vel[i, 1]
        vzi = vel[i, 2]
        ri = radius[i]
        fx = 0.0
        fy = 0.0
        fz = 0.0
        moi = 0.0
        s0 = slot_start[i]
        for m in range(counts[i]):
            j = half[i, m]
            dx, dy, dz = min_image_delta(xi, yi, zi, pos, j, box)
            r2 = dx * dx + dy * dy + dz * dz
            rs = ri + radius[j]
            r = np.sqrt(r2)
            rb = 0.5 * rs
            irb = 2.0 / rs
            dl = rs - r
            on = (dl > 0.0) & (all_in | mask[j])
            w = 1.0 if on else 0.0
            dm = dmin[s0 + m]
            # (3.3) loading, (3.4) unloading (continuous at dm, never attractive)
            x = big_i + 0.5 * big_j * dm * irb
            f_un = sigma_n * rb * (0.5 * x * dl - (0.5 * x - K_L) * dm)
            fn = K_L * sigma_n * rb * dl if dl >= dm else max(f_un, 0.0)
            dmin[s0 + m] = dl if on & (dl > dm) else dm
            ir = 1.0 / r
            f = fn
            if damping != 0.0:
                vn = (dx * (vxi - vel[j, 0]) + dy * (vyi - vel[j, 1]) + dz * (vzi - vel[j, 2])) * ir
                f -= damping * vn
            f *= w * ir
            gx = f * dx
            gy = f * dy
            gz = f * dz
            fx += gx
            fy += gy
            fz += gz
            force[j, 0] -= gx
            force[j, 1] -= gy
            force[j, 2] -= gz
            moi = max(moi, w * dl * irb)
            if need_virial:
                add_pair_virial(virial_i, i, j, 0.5 * f, dx, dy, dz)
        force[i, 0] += fx
        force[i, 1] += fy
        force[i, 2] += fz
        row_max[i] = moi


@njit(parallel=True, cache=True)
def coube_half_par(
    pos,
    vel,
    radius,
    lengths,
    periodic,
    cell_start,
    class_start,
    unit_start,
    class_cells,
    counts,
    half,
    sigma_n,
    big_i,
    big_j,
    damping,
    mask,
    all_in,
    slot_start,
    dmin,
    force,
    virial_i,
    row_max,
    need_virial,
):
    """Coube pair force with history and normal damping (3.5) over the engine's
    cell-sorted half list, each pair
    once with Newton's third law (F_j −= F_ij), colour classes of cell units in
    parallel (race-free; the same bits for any thread count; on one thread this
    parallel driver measured 2.4x faster than a plain serial loop over the same
    cells). ``dmin[slot_start[s] + m]``: delta_min of the pair in half-list
    slot (s, m), updated in place (compact: only the used slots of each row,
    a quarter of the memory traffic of a padded table). ``row_max[s]``: the largest overlap [R] of the pairs in
    row s (their maximum is the largest overlap of all). Contacts per particle:
    :func:`contact_counts`. Inputs in sorted order."""
    box = box_scalars(lengths, periodic)
    for k in range(class_start.shape[0] - 1):
        for u in prange(class_start[k], class_start[k + 1]):
            for q in range(unit_start[u], unit_start[u + 1]):
                c = class_cells[q]
                if all_in and damping == 0.0 and not need_virial:
                    # the common case with constants: mask, velocity and virial code compile out of this copy
                    _coube_rows(
                        cell_start[c],
                        cell_start[c + 1],
                        pos,
                        vel,
                        radius,
                        box,
                        counts,
                        half,
                        sigma_n,
                        big_i,
                        big_j,
                        0.0,
                        mask,
                        True,
                        slot_start,
                        dmin,
                        force,
                        virial_i,
                        row_max,
                        False,
                    )
                elif all_in:  # a constant inside: the mask loads compile out of this copy of the loop
                    _coube_rows(
                        cell_start[c],
                        cell_start[c + 1],
                        pos,
                        vel,
                        radius,
                        box,
                        counts,
                        half,
                        sigma_n,
                        big_i,
                        big_j,
                        damping,
                        mask,
                        True,
                        slot_start,
                        dmin,
                        force,
                        virial_i,
                        row_max,
                        need_virial,
                    )
                else:
                    _coube_rows(
                        cell_start[c],
                        cell_start[c + 1],
                        pos,
                        vel,
                        radius,
                        box,
                        counts,
                        half,
                        sigma_n,
                        big_i,
                        big_j,
                        damping,
                        mask,
                        False,
                        slot_start,
                        dmin,
                        force,
                        virial_i,
                        row_max,
                        need_virial,
                    )


@njit(cache=True)
def contact_counts(pos, radius, lengths, periodic, counts, half, mask, all_in, ncontact, max_overlap):
    """Contacts (r < R_i + R_j, both in the term) and the largest overlap [pair
    radius] per particle over a half list (sorted indices), both sides of every
    pair; fills ``ncontact`` and ``max_overlap``."""
    ncontact[:] = 0
    max_overlap[:] = 0.0
    d = np.empty(3)
    for i in range(pos.shape[0]):
        if not all_in and not mask[i]:
            continue
        for m in range(counts[i]):
            j = half[i, m]
            if not all_in and not mask[j]:
                continue
            for a in range(3):
                d[a] = pos[i, a] - pos[j, a]
            min_image(d, lengths, periodic)
            rs = radius[i] + radius[j]
            r = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
            if r < rs:
                ncontact[i] += 1
                ncontact[j] += 1
                ov = 2.0 * (rs - r) / rs
                max_overlap[i] = max(max_overlap[i], ov)
                max_overlap[j] = max(max_overlap[j], ov)


@njit(parallel=True, cache=True)
def die_wall_forces(
    pos, vel, radius, cx, cy, r_die, z_bottom, z_punch, sigma_n, damping, mask, force, wall_force_i, punch_force_i
):
    """Die wall and punches as external potentials (3.6): F_ext(n) n_hat with n the
    distance of the centre to the wall and F_ext twice the loading law (3.3) at the
    wall overlap delta_w = R - n (a mirror particle at distance 2n):
    F_ext = 2 k_L sigma_N R delta_w, plus normal damping C (n_hat . v). No wall friction.

    Walls: the cylinder of radius ``r_die`` about (cx, cy) (force towards the axis),
    the bottom punch z = z_bottom (force +z) and the top punch z = z_punch (force -z).
    ``wall_force_i[i]``: radial wall force magnitude on i; ``punch_force_i[i]``:
    force of i on the top punch (+z, the powder's reaction).
    """
    n = pos.shape[0]
    for i in prange(n):
        wall_force_i[i] = 0.0
        punch_force_i[i] = 0.0
        if not mask[i]:
            continue
        R = radius[i]
        k = 2.0 * K_L * sigma_n * R
        dx = pos[i, 0] - cx
        dy = pos[i, 1] - cy
        rho = np.sqrt(dx * dx + dy * dy)
        dw = R - (r_die - rho)
        if dw > 0.0 and rho > 0.0:
            ux = dx / rho
            uy = dy / rho
            vn = ux * vel[i, 0] + uy * vel[i, 1]  # outward speed
            f = k * dw + damping * vn
            if f < 0.0:
                f = 0.0
            force[i, 0] -= f * ux
            force[i, 1] -= f * uy
            wall_force_i[i] = f
        db = R - (pos[i, 2] - z_bottom)
        if db > 0.0:
            f = k * db - damping * vel[i, 2]
            if f > 0.0:
                force[i, 2] += f
        dt_ = R - (z_punch - pos[i, 2])
        if dt_ > 0.0:
            f = k * dt_ + damping * vel[i, 2]
            if f > 0.0:
                force[i, 2] -= f
                punch_force_i[i] = f


@njit(parallel=True, cache=True)
def overdamped_step(pos, vel, force, stiff, min_gap, movable, dt, gamma, kT, cap, seed, step):
    """Overdamped (Brownian) step, semi-implicit in the local stiffness k_i:

        dx_i = [dt F_i + sqrt(2 kT gamma dt) xi_i] / (gamma + 2 k_i dt),

    capped at |dx_i| <= cap * g_i with g_i the particle's smallest distance to a
    singularity of its pair potential. With cap <= 1/4 no pair can cross its
    singularity in one step (each gap shrinks by at most half). For k_i dt >> gamma
    it is a damped Jacobi/Newton step dx = F/(2k) (large time steps in the stiff,
    dense limit); for k_i -> 0 plain Brownian dynamics with mobility 1/gamma.
    Velocities are set to dx/dt. xi keyed by (seed, step, i).
    """
    n = pos.shape[0]
    for i in prange(n):
        if not movable[i]:
            vel[i, 0] = 0.0
            vel[i, 1] = 0.0
            vel[i, 2] = 0.0
            continue
        den = gamma + 2.0 * stiff[i] * dt
        sd = np.sqrt(2.0 * kT * gamma * dt) if kT > 0.0 else 0.0
        dx = np.empty(3)
        for a in range(3):
            dx[a] = dt * force[i, a]
            if sd > 0.0:
                dx[a] += sd * gaussian(seed, step, i, 0, a)
            dx[a] /= den
        m = np.sqrt(dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2])
        lim = cap * min_gap[i]
        if m > lim:
            sc = lim / m
            dx[0] *= sc
            dx[1] *= sc
            dx[2] *= sc
        for a in range(3):
            pos[i, a] += dx[a]
            vel[i, a] = dx[a] / dt


@njit(parallel=True, cache=True)
def damped_step(pos, vel, force, invm, min_gap, movable, dt, gamma, cap, kT, seed, step):
    """Damped Newtonian step (symplectic Euler, damping semi-implicit):

        v <- [v (1 - gamma dt/2) + F dt / m + sqrt(2 gamma kT dt / m) xi] / (1 + gamma dt/2),   dx = v dt,

    with |dx| <= cap * g_i (g_i the distance to the nearest singularity; the
    velocity is scaled with it), so that no pair crosses the singularity of
    (3.2) in a step whatever the speed.
    """
    n = pos.shape[0]
    c1 = 1.0 - 0.5 * gamma * dt
    c2 = 1.0 / (1.0 + 0.5 * gamma * dt)
    for i in prange(n):
        if not movable[i]:
            vel[i, 0] = 0.0
            vel[i, 1] = 0.0
            vel[i, 2] = 0.0
            continue
        sd = np.sqrt(2.0 * gamma * kT * dt * invm[i]) if kT > 0.0 else 0.0
        for a in range(3):
            xi = sd * gaussian(seed, step, i, 1, a) if sd > 0.0 else 0.0
            vel[i, a] = (vel[i, a] * c1 + force[i, a] * dt * invm[i] + xi) * c2
        m = dt * np.sqrt(vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2)
        lim = cap * min_gap[i]
        if m > lim:
            sc = lim / m
            vel[i, 0] *= sc
            vel[i, 1] *= sc
            vel[i, 2] *= sc
        for a in range(3):
            pos[i, a] += dt * vel[i, a]


@njit(cache=True)
def fire_power(force, vel, movable):
    """FIRE's global sums over the movable particles: (P = sum F.v [energy/time],
    |F|^2 [force^2], |v|^2 [length^2/time^2], max_i |F_i|^2 [force^2]). Serial, so
    the same bits for any thread count."""
    p = 0.0
    f2 = 0.0
    v2 = 0.0
    fmax2 = 0.0
    for i in range(force.shape[0]):
        if not movable[i]:
            continue
        fi = force[i, 0] * force[i, 0] + force[i, 1] * force[i, 1] + force[i, 2] * force[i, 2]
        p += force[i, 0] * vel[i, 0] + force[i, 1] * vel[i, 1] + force[i, 2] * vel[i, 2]
        v2 += vel[i, 0] * vel[i, 0] + vel[i, 1] * vel[i, 1] + vel[i, 2] * vel[i, 2]
        f2 += fi
        fmax2 = max(fmax2, fi)
    return p, f2, v2, fmax2


@njit(parallel=True, cache=True)
def fire_step(pos, vel, force, invm, stiff, min_gap, movable, dt, c_v, c_f, cap, mass_scaling):
    """One FIRE step after the global decisions (see :class:`frame_dem.integrators.Fire`):
    v <- c_v v + c_f F (mixing: c_v = 1 - alpha, c_f = alpha |v|/|F|; c_v = c_f = 0
    after an uphill step), v <- v + dt F/m_i, dx = dt v with |dx_i| <= cap g_i (g_i the
    distance to the nearest singularity; v_i scaled with dx_i). Mass scaling s > 0:
    m_i = max(m_i, s k_i dt^2) with k_i the particle's stiffness estimate, so that
    k_i dt^2 / m_i <= 1/s (stable whatever the contact stiffness; 0: off)."""
    n = pos.shape[0]
    for i in prange(n):
        if not movable[i]:
            vel[i, 0] = 0.0
            vel[i, 1] = 0.0
            vel[i, 2] = 0.0
            continue
        w = invm[i]
        ks = mass_scaling * stiff[i] * dt * dt
        if ks * w > 1.0:
            w = 1.0 / ks
        for a in range(3):
            vel[i, a] = c_v * vel[i, a] + c_f * force[i, a] + dt * force[i, a] * w
        m = dt * np.sqrt(vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2)
        lim = cap * min_gap[i]
        if m > lim:
            sc = lim / m
            vel[i, 0] *= sc
            vel[i, 1] *= sc
            vel[i, 2] *= sc
        for a in range(3):
            pos[i, a] += dt * vel[i, a]


@njit(inline="always", cache=True)
def _sinter_rows(
    i0,
    i1,
    pos,
    vel,
    rad,
    box,
    counts,
    half,
    phi,
    eta,
    c_min,
    gamma_s,
    diffusion,
    r_bond,
    r_break,
    mask,
    all_in,
    slot_start,
    bonded,
    force,
    virial_i,
    nbond,
    min_r,
    need_virial,
):
    """Rows i0..i1-1 of :func:`sinter_half_par`."""
    cphi = np.cos(phi)
    sphi = np.sin(phi)
    for i in range(i0, i1):
        if not all_in and not mask[i]:
            continue
        xi = pos[i, 0]
        yi = pos[i, 1]
        zi = pos[i, 2]
        vxi = vel[i, 0]
        vyi = vel[i, 1]
        vzi = vel[i, 2]
        fx = 0.0
        fy = 0.0
        fz = 0.0
        rmin = 1e300
        s0 = slot_start[i]
        for m in range(counts[i]):
            j = half[i, m]
            dx, dy, dz = min_image_delta(xi, yi, zi, pos, j, box)
            r = np.sqrt(dx * dx + dy * dy + dz * dz)
            was = bonded[s0 + m] > 0.0
            on = ((was and r <= r_break) or r < r_bond) and (all_in or mask[j])
            bonded[s0 + m] = 1.0 if on else 0.0
            if not on:
                continue
            nbond[i] += 1
            nbond[j] += 1
            rmin = min(rmin, r)
            ex = dx / r
            ey = dy / r
            ez = dz / r
            c2 = max(2.0 * rad * (2.0 * rad - r), c_min * c_min)
            c = np.sqrt(c2)
            fs = np.pi * gamma_s * (4.0 * rad * (1.0 - cphi) + c * sphi)
            fv = np.pi * c2 * c2 / (8.0 * diffusion)
            ft = eta * np.pi * c2 * rad * rad / (8.0 * diffusion)
            wx = vxi - vel[j, 0]
            wy = vyi - vel[j, 1]
            wz = vzi - vel[j, 2]
            vn = ex * wx + ey * wy + ez * wz
            a = -fs - (fv - ft) * vn
            gx = a * ex - ft * wx
            gy = a * ey - ft * wy
            gz = a * ez - ft * wz
            fx += gx
            fy += gy
            fz += gz
            force[j, 0] -= gx
            force[j, 1] -= gy
            force[j, 2] -= gz
            if need_virial:  # half of the symmetrised F (x) r_ij to each of i and j
                w0 = 0.5 * gx * dx
                w3 = 0.5 * gy * dy
                w5 = 0.5 * gz * dz
                w1 = 0.25 * (gx * dy + gy * dx)
                w2 = 0.25 * (gx * dz + gz * dx)
                w4 = 0.25 * (gy * dz + gz * dy)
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
        force[i, 0] += fx
        force[i, 1] += fy
        force[i, 2] += fz
        min_r[i] = rmin


@njit(parallel=True, cache=True)
def sinter_half_par(
    pos,
    vel,
    rad,
    lengths,
    periodic,
    cell_start,
    class_start,
    unit_start,
    class_cells,
    counts,
    half,
    phi,
    eta,
    c_min,
    gamma_s,
    diffusion,
    r_bond,
    r_break,
    mask,
    all_in,
    slot_start,
    bonded,
    force,
    virial_i,
    nbond,
    min_r,
    need_virial,
):
    """Sintering pair law (3.14, 3.20) over the engine's cell-sorted half list, colour
    classes in parallel (race-free, the same bits for any thread count). Force on i of
    a bonded pair, e = r_ij / r, v_ij = v_i - v_j:

        F = -f_s e - f_v (e . v_ij) e - f_t (v_ij - (e . v_ij) e)
        f_s = pi gamma_s [4R (1 - cos phi) + c sin phi],  c^2 = max(2R (2R - r), c_min^2)
        f_v = pi c^4 / (8 D),  f_t = eta pi c^2 R^2 / (8 D),  D = Omega delta D_b / (k_B T)

    ``bonded[slot_start[s] + m]`` (0/1, the pair history of slot (s, m)) is updated in
    place: a pair bonds when r < r_bond, a bond breaks when r > r_break. ``nbond``:
    bonds per particle; ``min_r[s]``: the smallest bonded distance in row s. Sorted order."""
    box = box_scalars(lengths, periodic)
    nbond[:] = 0
    for k in range(class_start.shape[0] - 1):
        for u in prange(class_start[k], class_start[k + 1]):
            for q in range(unit_start[u], unit_start[u + 1]):
                c = class_cells[q]
                if all_in:
                    _sinter_rows(
                        cell_start[c],
                        cell_start[c + 1],
                        pos,
                        vel,
                        rad,
                        box,
                        counts,
                        half,
                        phi,
                        eta,
                        c_min,
                        gamma_s,
                        diffusion,
                        r_bond,
                        r_break,
                        mask,
                        True,
                        slot_start,
                        bonded,
                        force,
                        virial_i,
                        nbond,
                        min_r,
                        need_virial,
                    )
                else:
                    _sinter_rows(
                        cell_start[c],
                        cell_start[c + 1],
                        pos,
                        vel,
                        rad,
                        box,
                        counts,
                        half,
                        phi,
                        eta,
                        c_min,
                        gamma_s,
                        diffusion,
                        r_bond,
                        r_break,
                        mask,
                        False,
                        slot_start,
                        bonded,
                        force,
                        virial_i,
                        nbond,
                        min_r,
                        need_virial,
                    )
