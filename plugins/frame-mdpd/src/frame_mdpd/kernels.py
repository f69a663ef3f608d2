"""numba kernels of the MDPD plugin.

Production path: the two pair passes over the engine's cell-sorted *half*
list with Newton's third law, colour class by colour class (``*_half_par``;
``*_half_ser`` for one thread), race-free and bit-identical for any thread
count. Cross-check path: ``density_pass``/``force_pass`` over a *full* list in
``prange``, writing only to particle i; pair quantities (forces, noise) are
computed from both sides with the same operations on exactly negated
displacements, so f_ji = −f_ij to the last bit.
The O(N) per-particle kernels (integrator halves, gathers) are serial: a
thread launch costs more than they do, and on a loaded machine every
parallel region waits for its slowest thread.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from frame.api import add_pair_virial, box_scalars, uniform

WARREN = 0
LUCY = 1
C_WARREN = 15.0 / (2.0 * np.pi)  # w = C/r_d^3 (1 - r/r_d)^2
C_LUCY = 105.0 / (16.0 * np.pi)  # w = C/r_d^3 (1 + 3 r/r_d)(1 - r/r_d)^3
SQRT3 = np.sqrt(3.0)


# Acklam's rational approximation of the standard normal quantile (|rel. error| < 1.2e-9)
_A = (
    -3.969683028665376e01,
    2.209460984245205e02,
    -2.759285104469687e02,
    1.383577518672690e02,
    -3.066479806614716e01,
    2.506628277459239e00,
)
_B = (-5.447609879822406e01, 1.615858368580409e02, -1.556989798598866e02, 6.680131188771972e01, -1.328068155288572e01)
_C = (
    -7.784894002430293e-03,
    -3.223964580411365e-01,
    -2.400758277161838e00,
    -2.549732539343734e00,
    4.374664141464968e00,
    2.938163982698783e00,
)
_D = (7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e00, 3.754408661907416e00)
_P_LOW = 0.02425


@njit(inline="always", cache=True)
def normal_ppf(p):
    """Standard normal quantile Φ⁻¹(p), p in (0, 1) (Acklam; no log in the
    central 95 %): one keyed uniform gives one Gaussian deviate, ~4x cheaper
    than Box–Muller."""
    if p < _P_LOW or p > 1.0 - _P_LOW:
        q = np.sqrt(-2.0 * np.log(p if p < 0.5 else 1.0 - p))
        x = (((((_C[0] * q + _C[1]) * q + _C[2]) * q + _C[3]) * q + _C[4]) * q + _C[5]) / (
            (((_D[0] * q + _D[1]) * q + _D[2]) * q + _D[3]) * q + 1.0
        )
        return x if p < 0.5 else -x
    q = p - 0.5
    r = q * q
    return (
        (((((_A[0] * r + _A[1]) * r + _A[2]) * r + _A[3]) * r + _A[4]) * r + _A[5])
        * q
        / (((((_B[0] * r + _B[1]) * r + _B[2]) * r + _B[3]) * r + _B[4]) * r + 1.0)
    )


@njit(cache=True)
def normal_ppf_array(p):
    out = np.empty(p.shape[0])
    for k in range(p.shape[0]):
        out[k] = normal_ppf(p[k])
    return out


@njit(inline="always", cache=True)
def _mi(d, L, per):
    """Minimum image of one component, for |d| < 1.5 L (positions are wrapped
    at every list build and move less than skin/2 in between). Sign-symmetric:
    _mi(-d) == -_mi(d) exactly."""
    if per:
        if d > 0.5 * L:
            d -= L
        elif d < -0.5 * L:
            d += L
    return d


@njit(parallel=True, fastmath=False, cache=True)
def density_pass(pos, lengths, periodic, start, nbrs, mask, all_in, rd, rc, kernel, rho, near, n_near):
    """Pass 1 (4.8): ρ̄_i = Σ_{j≠i, r<r_d} w_ρ(r_ij) [r_c⁻³] for the particles in
    ``mask``. Also keeps, per particle, the list neighbours closer than ``rc``
    (``near[start[i]:start[i]+n_near[i]]``), so that pass 2 skips the skin shell."""
    n = pos.shape[0]
    rd * rd
    rc2 = rc * rc
    ird = 1.0 / rd
    cw = (C_WARREN if kernel == WARREN else C_LUCY) / (rd * rd * rd)
    L0, L1, L2 = lengths[0], lengths[1], lengths[2]
    p0, p1, p2 = periodic[0], periodic[1], periodic[2]
    for i in prange(n):
        if not all_in and not mask[i]:
            rho[i] = 0.0
            n_near[i] = 0
            continue
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        s = 0.0
        c = start[i]
        for k in range(start[i], start[i + 1]):
            j = nbrs[k]
            if not all_in and not mask[j]:
                continue
            dx = _mi(xi - pos[j, 0], L0, p0)
            dy = _mi(yi - pos[j, 1], L1, p1)
            dz = _mi(zi - pos[j, 2], L2, p2)
            r2 = dx * dx + dy * dy + dz * dz
            # branch-free: always write the slot, advance only inside r_c;
            # u = 0 beyond r_d, so the kernel adds nothing there
            near[c] = j
            c += 1 if r2 < rc2 else 0
            u = max(1.0 - np.sqrt(r2) * ird, 0.0)
            if kernel == WARREN:
                s += u * u
            else:
                s += (4.0 - 3.0 * u) * u * u * u  # (1 + 3r/r_d) = 4 - 3u
        n_near[i] = c - start[i]
        rho[i] = cw * s


@njit(inline="always", cache=True)
def _pair_force(
    dx,
    dy,
    dz,
    r2,
    a_ij,
    rc_ij,
    b,
    rho_sum,
    ird,
    plain_weight,
    thermo,
    dvx,
    dvy,
    dvz,
    gamma,
    sigma_dt,
    seed,
    step,
    id_i,
    id_j,
    gaussian_noise,
):
    """One pair of pass 2 (see :func:`force_pass`): returns (f/r with the
    thermostat, f_C/r conservative only, f_D/r dissipative only, ω_C, 1/r) for
    0 < r < r_c (the random part is f − f_C − f_D);
    ``rho_sum`` = ρ̄_i + ρ̄_j, (dvx, dvy, dvz) = v_i − v_j."""
    r = np.sqrt(r2)
    ir = 1.0 / r
    wc = 1.0 - r / rc_ij
    fc = a_ij * wc
    u = max(1.0 - r * ird, 0.0)  # branch-free: 0 beyond r_d
    if plain_weight:
        fc += b * rho_sum * u
    else:
        fc += b * rho_sum * 5.25 * (1.0 - u) * u * u
    f = fc
    fd = 0.0
    if thermo:
        dot = (dx * dvx + dy * dvy + dz * dvz) * ir
        lo = id_i if id_i < id_j else id_j
        hi = id_j if id_i < id_j else id_i
        if gaussian_noise:
            z = normal_ppf(uniform(seed, step, lo, hi, 0))
        else:
            z = SQRT3 * (2.0 * uniform(seed, step, lo, hi, 0) - 1.0)
        fd = -gamma * wc * wc * dot
        f += fd + sigma_dt * wc * z
    return f * ir, fc * ir, fd * ir, wc, ir


@njit(inline="always", cache=True)
def _add_thermo_virial(vt, i, j, f, fc, fd, dx, dy, dz):
    """Half of the pair virials r_ij ⊗ f_D and r_ij ⊗ f_R to each of i and j:
    ``vt[:, 0:6]`` dissipative, ``vt[:, 6:12]`` random (xx xy xz yy yz zz)."""
    hd = 0.5 * fd
    hr = 0.5 * (f - fc - fd)
    xx = dx * dx
    xy = dx * dy
    xz = dx * dz
    yy = dy * dy
    yz = dy * dz
    zz = dz * dz
    for k in range(2):
        p = i if k == 0 else j
        vt[p, 0] += hd * xx
        vt[p, 1] += hd * xy
        vt[p, 2] += hd * xz
        vt[p, 3] += hd * yy
        vt[p, 4] += hd * yz
        vt[p, 5] += hd * zz
        vt[p, 6] += hr * xx
        vt[p, 7] += hr * xy
        vt[p, 8] += hr * xz
        vt[p, 9] += hr * yy
        vt[p, 10] += hr * yz
        vt[p, 11] += hr * zz


@njit(parallel=True, fastmath=False, cache=True)
def force_pass(
    pos,
    vel,
    types,
    lengths,
    periodic,
    start,
    near,
    n_near,
    A,
    B,
    rc,
    rd,
    kernel,
    lammps_weight,
    rho,
    thermo,
    gamma,
    sigma_dt,
    seed,
    step,
    gaussian_noise,
    ids,
    force,
    energy_i,
    virial_i,
    virial_t,
    need_energy,
    need_virial,
):
    """Pass 2: pair forces f_ij e_ij added to ``force`` [k_BT/r_c]:

    f_ij = A_ij ω_C + B (ρ̄_i+ρ̄_j) ω_B                       (4.8)
           − γ ω_C² (v_ij·e_ij) + σ ω_C ζ_ij / √δt   (thermo; 4.3–4.5, σ² = 2γk_BT)

    with ω_B = 1 − r/r_d (Warren; ``lammps_weight`` for Lucy), or for the Lucy
    kernel with the gradient weight ω_B = (21/4)(r/r_d)(1 − r/r_d)²
    (= −(π r_d⁴/15) w_ρ'(r)). ``sigma_dt`` = σ/√δt; ζ_ij symmetric, keyed by
    (seed, step, min(id_i,id_j), max(id_i,id_j)) with id = ``ids`` (the original
    particle index when the arrays are cell-sorted): Gaussian (Φ⁻¹ of one keyed
    uniform), or uniform with unit variance.

    Loops over the ``near`` lists of pass 1 (all pairs within max r_c, both
    particles in the term's groups). Per particle (when asked): energy (π r_d⁴ B/30) ρ̄_i² + ½ Σ_j A r_c ω_C²/2,
    virial ½ Σ_j r_ij ⊗ f_C,ij (conservative part) into ``virial_i``; with the
    thermostat, ½ Σ_j r_ij ⊗ f_D,ij and ½ Σ_j r_ij ⊗ f_R,ij added into
    ``virial_t[:, 0:6]`` and ``virial_t[:, 6:12]`` (the caller zeroes them).
    """
    n = pos.shape[0]
    ird = 1.0 / rd
    plain_weight = kernel == WARREN or lammps_weight
    ce = np.pi * rd**4 * B / 30.0
    L0, L1, L2 = lengths[0], lengths[1], lengths[2]
    p0, p1, p2 = periodic[0], periodic[1], periodic[2]
    for i in prange(n):
        ti = types[i]
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        vxi, vyi, vzi = vel[i, 0], vel[i, 1], vel[i, 2]
        rhoi = rho[i]
        fx = 0.0
        fy = 0.0
        fz = 0.0
        e = 0.0
        w00 = 0.0
        w01 = 0.0
        w02 = 0.0
        w11 = 0.0
        w12 = 0.0
        w22 = 0.0
        for k in range(start[i], start[i] + n_near[i]):
            j = near[k]
            tj = types[j]
            rcij = rc[ti, tj]
            dx = _mi(xi - pos[j, 0], L0, p0)
            dy = _mi(yi - pos[j, 1], L1, p1)
            dz = _mi(zi - pos[j, 2], L2, p2)
            r2 = dx * dx + dy * dy + dz * dz
            if r2 >= rcij * rcij or r2 == 0.0:
                continue
            f, fc, fd, wc, ir = _pair_force(
                dx,
                dy,
                dz,
                r2,
                A[ti, tj],
                rcij,
                B,
                rhoi + rho[j],
                ird,
                plain_weight,
                thermo,
                vxi - vel[j, 0],
                vyi - vel[j, 1],
                vzi - vel[j, 2],
                gamma,
                sigma_dt,
                seed,
                step,
                ids[i],
                ids[j],
                gaussian_noise,
            )
            fx += f * dx
            fy += f * dy
            fz += f * dz
            if need_energy:
                e += 0.25 * A[ti, tj] * rcij * wc * wc
            if need_virial:
                h = 0.5 * fc
                w00 += h * dx * dx
                w01 += h * dx * dy
                w02 += h * dx * dz
                w11 += h * dy * dy
                w12 += h * dy * dz
                w22 += h * dz * dz
                if thermo:
                    hd = 0.5 * fd
                    hr = 0.5 * (f - fc - fd)
                    d6 = (dx * dx, dx * dy, dx * dz, dy * dy, dy * dz, dz * dz)
                    for c in range(6):
                        virial_t[i, c] += hd * d6[c]
                        virial_t[i, 6 + c] += hr * d6[c]
        force[i, 0] += fx
        force[i, 1] += fy
        force[i, 2] += fz
        if need_energy:
            energy_i[i] = e + ce * rhoi * rhoi
        if need_virial:
            virial_i[i, 0] = w00
            virial_i[i, 1] = w01
            virial_i[i, 2] = w02
            virial_i[i, 3] = w11
            virial_i[i, 4] = w12
            virial_i[i, 5] = w22


# ------------------------------------------------------------------------------
# Half-list passes (the production path): every pair once, Newton's third law.
# Cells are taken colour class by colour class (frame.backends.neighbors.
# colour_classes): units of cells of one class have disjoint neighbourhoods, so the
# scattered writes to partners j never race, and each particle receives its
# contributions in the same order whatever the thread count (bit-identical
# results). One thread runs the same cell sequence without parallel regions.


@njit(inline="always", cache=True)
def _density_cell(
    c, pos, lengths, periodic, cell_start, counts, half, mask, all_in, ird, rc2, kernel, rho, near, n_near
):
    L0, L1, L2 = lengths[0], lengths[1], lengths[2]
    p0, p1, p2 = periodic[0], periodic[1], periodic[2]
    for i in range(cell_start[c], cell_start[c + 1]):
        if not all_in and not mask[i]:
            n_near[i] = 0
            continue
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        s = 0.0
        cnt = 0
        for m in range(counts[i]):
            j = half[i, m]
            if not all_in and not mask[j]:
                continue
            dx = _mi(xi - pos[j, 0], L0, p0)
            dy = _mi(yi - pos[j, 1], L1, p1)
            dz = _mi(zi - pos[j, 2], L2, p2)
            r2 = dx * dx + dy * dy + dz * dz
            near[i, cnt] = j  # branch-free: always write, advance inside r_c
            cnt += 1 if r2 < rc2 else 0
            u = max(1.0 - np.sqrt(r2) * ird, 0.0)
            if kernel == WARREN:
                w = u * u
            else:
                w = (4.0 - 3.0 * u) * u * u * u  # (1 + 3r/r_d) = 4 - 3u
            s += w
            rho[j] += w
        rho[i] += s
        n_near[i] = cnt


@njit(parallel=True, fastmath=False, cache=True)
def density_half_par(
    pos,
    lengths,
    periodic,
    cell_start,
    class_start,
    unit_start,
    class_cells,
    counts,
    half,
    mask,
    all_in,
    rd,
    rc,
    kernel,
    rho,
    near,
    n_near,
):
    """Pass 1 (4.8) over the half list, colour classes in parallel: ρ̄_i = Σ_{j≠i} w_ρ(r_ij)
    (unnormalised here: the caller multiplies by C/r_d³ and must zero ``rho`` first).
    ``near[i, :n_near[i]]``: the half-list partners closer than ``rc`` (for pass 2)."""
    ird = 1.0 / rd
    for k in range(class_start.shape[0] - 1):
        for u in prange(class_start[k], class_start[k + 1]):
            for q in range(unit_start[u], unit_start[u + 1]):
                _density_cell(
                    class_cells[q],
                    pos,
                    lengths,
                    periodic,
                    cell_start,
                    counts,
                    half,
                    mask,
                    all_in,
                    ird,
                    rc * rc,
                    kernel,
                    rho,
                    near,
                    n_near,
                )


@njit(cache=True)
def density_half_ser(
    pos,
    lengths,
    periodic,
    cell_start,
    class_start,
    unit_start,
    class_cells,
    counts,
    half,
    mask,
    all_in,
    rd,
    rc,
    kernel,
    rho,
    near,
    n_near,
):
    """:func:`density_half_par` on one thread (same cell order, same bits)."""
    ird = 1.0 / rd
    for q in range(class_cells.shape[0]):
        _density_cell(
            class_cells[q],
            pos,
            lengths,
            periodic,
            cell_start,
            counts,
            half,
            mask,
            all_in,
            ird,
            rc * rc,
            kernel,
            rho,
            near,
            n_near,
        )


@njit(inline="always", cache=True)
def _force_cell(
    c,
    pos,
    vel,
    types,
    lengths,
    periodic,
    cell_start,
    near,
    n_near,
    A,
    B,
    rc,
    ird,
    plain_weight,
    rho,
    thermo,
    gamma,
    sigma_dt,
    seed,
    step,
    gaussian_noise,
    ids,
    force,
    energy_i,
    virial_i,
    virial_t,
    need_energy,
    need_virial,
):
    L0, L1, L2 = lengths[0], lengths[1], lengths[2]
    p0, p1, p2 = periodic[0], periodic[1], periodic[2]
    for i in range(cell_start[c], cell_start[c + 1]):
        ti = types[i]
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        vxi, vyi, vzi = vel[i, 0], vel[i, 1], vel[i, 2]
        rhoi = rho[i]
        gi = ids[i]
        fx = 0.0
        fy = 0.0
        fz = 0.0
        for m in range(n_near[i]):
            j = near[i, m]
            tj = types[j]
            rcij = rc[ti, tj]
            dx = _mi(xi - pos[j, 0], L0, p0)
            dy = _mi(yi - pos[j, 1], L1, p1)
            dz = _mi(zi - pos[j, 2], L2, p2)
            r2 = dx * dx + dy * dy + dz * dz
            if r2 >= rcij * rcij or r2 == 0.0:
                continue
            f, fc, fd, wc, ir = _pair_force(
                dx,
                dy,
                dz,
                r2,
                A[ti, tj],
                rcij,
                B,
                rhoi + rho[j],
                ird,
                plain_weight,
                thermo,
                vxi - vel[j, 0],
                vyi - vel[j, 1],
                vzi - vel[j, 2],
                gamma,
                sigma_dt,
                seed,
                step,
                gi,
                ids[j],
                gaussian_noise,
            )
            gx = f * dx
            gy = f * dy
            gz = f * dz
            fx += gx
            fy += gy
            fz += gz
            force[j, 0] -= gx
            force[j, 1] -= gy
            force[j, 2] -= gz
            if need_energy:
                eh = 0.25 * A[ti, tj] * rcij * wc * wc
                energy_i[i] += eh
                energy_i[j] += eh
            if need_virial:
                add_pair_virial(virial_i, i, j, 0.5 * fc, dx, dy, dz)
                if thermo:
                    _add_thermo_virial(virial_t, i, j, f, fc, fd, dx, dy, dz)
        force[i, 0] += fx
        force[i, 1] += fy
        force[i, 2] += fz


@njit(parallel=True, fastmath=False, cache=True)
def force_half_par(
    pos,
    vel,
    types,
    lengths,
    periodic,
    cell_start,
    class_start,
    unit_start,
    class_cells,
    near,
    n_near,
    A,
    B,
    rc,
    rd,
    kernel,
    lammps_weight,
    rho,
    thermo,
    gamma,
    sigma_dt,
    seed,
    step,
    gaussian_noise,
    ids,
    force,
    energy_i,
    virial_i,
    virial_t,
    need_energy,
    need_virial,
):
    """Pass 2 over the half list (same pair force as :func:`force_pass`, each pair
    computed once: f_ji = −f_ij exactly, one noise draw per pair). Adds to
    ``force``, ``energy_i`` (pair part, ½ to each side) and ``virial_i``."""
    ird = 1.0 / rd
    plain_weight = kernel == WARREN or lammps_weight
    for k in range(class_start.shape[0] - 1):
        for u in prange(class_start[k], class_start[k + 1]):
            for q in range(unit_start[u], unit_start[u + 1]):
                _force_cell(
                    class_cells[q],
                    pos,
                    vel,
                    types,
                    lengths,
                    periodic,
                    cell_start,
                    near,
                    n_near,
                    A,
                    B,
                    rc,
                    ird,
                    plain_weight,
                    rho,
                    thermo,
                    gamma,
                    sigma_dt,
                    seed,
                    step,
                    gaussian_noise,
                    ids,
                    force,
                    energy_i,
                    virial_i,
                    virial_t,
                    need_energy,
                    need_virial,
                )


@njit(cache=True)
def force_half_ser(
    pos,
    vel,
    types,
    lengths,
    periodic,
    cell_start,
    class_start,
    unit_start,
    class_cells,
    near,
    n_near,
    A,
    B,
    rc,
    rd,
    kernel,
    lammps_weight,
    rho,
    thermo,
    gamma,
    sigma_dt,
    seed,
    step,
    gaussian_noise,
    ids,
    force,
    energy_i,
    virial_i,
    virial_t,
    need_energy,
    need_virial,
):
    """:func:`force_half_par` on one thread (same cell order, same bits)."""
    ird = 1.0 / rd
    plain_weight = kernel == WARREN or lammps_weight
    for q in range(class_cells.shape[0]):
        _force_cell(
            class_cells[q],
            pos,
            vel,
            types,
            lengths,
            periodic,
            cell_start,
            near,
            n_near,
            A,
            B,
            rc,
            ird,
            plain_weight,
            rho,
            thermo,
            gamma,
            sigma_dt,
            seed,
            step,
            gaussian_noise,
            ids,
            force,
            energy_i,
            virial_i,
            virial_t,
            need_energy,
            need_virial,
        )


#: profiles of ``body_force``: +g everywhere, ±g in the two halves, g cos(2π x_grad / L_grad)
BODY_FORCE_MODES = {"uniform": 0, "double": 1, "cosine": 2}


@njit(cache=True)
def body_force(pos, force, mask, lengths, g, flow, grad, mode):
    """Along ``flow``: +g everywhere (mode 0); +g for x_grad < L_grad/2 and −g above
    (mode 1, double Poiseuille); g cos(2π x_grad / L_grad) (mode 2, periodic perturbation)."""
    half = 0.5 * lengths[grad]
    k = 2.0 * np.pi / lengths[grad]
    for i in range(pos.shape[0]):
        if not mask[i]:
            continue
        x = pos[i, grad] - lengths[grad] * np.floor(pos[i, grad] / lengths[grad])
        if mode == 2:
            force[i, flow] += g * np.cos(k * x)
        elif mode == 1 and x >= half:
            force[i, flow] -= g
        else:
            force[i, flow] += g


@njit(cache=True)
def mvv_first(pos, vel, vest, force, invm, dt, lam, movable):
    """Groot–Warren modified velocity Verlet, first part:
    v_half = v + δt F/(2m) (kept in ``vest``); x += δt v_half;
    v = v + λ δt F/m (the velocity predicted for the dissipative force)."""
    for i in range(pos.shape[0]):
        if not movable[i]:
            continue
        h = 0.5 * dt * invm[i]
        for a in range(3):
            vh = vel[i, a] + h * force[i, a]
            vest[i, a] = vh
            pos[i, a] += dt * vh
            vel[i, a] += lam * dt * invm[i] * force[i, a]


@njit(cache=True)
def mvv_second(vel, vest, force, invm, dt, movable):
    """Second part: v = v_half + δt F(t+δt)/(2m)."""
    for i in range(vel.shape[0]):
        if not movable[i]:
            continue
        h = 0.5 * dt * invm[i]
        for a in range(3):
            vel[i, a] = vest[i, a] + h * force[i, a]


@njit(cache=True)
def gather(src, order, dst):
    """dst[s] = src[order[s]] (rows)."""
    for s in range(order.shape[0]):
        for a in range(src.shape[1]):
            dst[s, a] = src[order[s], a]


@njit(cache=True)
def scatter_add(src, order, dst):
    """dst[order[s]] += src[s] (rows; order is a permutation, so race-free)."""
    for s in range(order.shape[0]):
        for a in range(src.shape[1]):
            dst[order[s], a] += src[s, a]


@njit(cache=True)
def ik_profile(
    pos,
    rho,
    lengths,
    periodic,
    start,
    nbrs,
    axis,
    nbins,
    A,
    B,
    rc,
    rd,
    kernel,
    lammps_weight,
    thermo,
    vpred,
    gamma,
    sigma_dt,
    seed,
    step,
    gaussian_noise,
    pn,
    pt,
    pn_t,
    pt_t,
):
    """Irving–Kirkwood planar pressure profile, pair (virial) part: every pair's
    r_n f_n and ½(r_t1 f_t1 + r_t2 f_t2) is spread uniformly over the bins
    crossed by the segment between the two particles along ``axis`` (the bin
    of the midpoint when the pair is parallel to the plane). Conservative
    forces into ``pn``, ``pt``; with ``thermo`` the DPD thermostat's pair
    forces of the step (dissipative with the predicted velocities ``vpred``,
    random with the step's keyed noise, the same :func:`_pair_force` as the
    dynamics) into ``pn_t``, ``pt_t``. Adds, not divided by the bin volume
    (nbins,); the kinetic part is the caller's. Single type (A scalar)."""
    L = lengths[axis]
    dz_bin = L / nbins
    ird = 1.0 / rd
    n = pos.shape[0]
    t1 = (axis + 1) % 3
    t2 = (axis + 2) % 3
    plain_weight = kernel == WARREN or lammps_weight
    for i in range(n):
        zi = pos[i, axis] - L * np.floor(pos[i, axis] / L)
        for k in range(start[i], start[i + 1]):
            j = nbrs[k]
            if j <= i:
                continue
            d0 = _mi(pos[i, 0] - pos[j, 0], lengths[0], periodic[0])
            d1 = _mi(pos[i, 1] - pos[j, 1], lengths[1], periodic[1])
            d2 = _mi(pos[i, 2] - pos[j, 2], lengths[2], periodic[2])
            r2 = d0 * d0 + d1 * d1 + d2 * d2
            if r2 >= rc * rc or r2 == 0.0:
                continue
            f, fc, fd, wc, ir = _pair_force(
                d0,
                d1,
                d2,
                r2,
                A,
                rc,
                B,
                rho[i] + rho[j],
                ird,
                plain_weight,
                thermo,
                vpred[i, 0] - vpred[j, 0],
                vpred[i, 1] - vpred[j, 1],
                vpred[i, 2] - vpred[j, 2],
                gamma,
                sigma_dt,
                seed,
                step,
                i,
                j,
                gaussian_noise,
            )
            d = (d0, d1, d2)
            gn = d[axis] * d[axis]
            gt = 0.5 * (d[t1] * d[t1] + d[t2] * d[t2])
            ft = f - fc
            dz = d[axis]
            z0 = zi - dz if dz > 0 else zi  # segment [z0, z0 + |dz|] (unwrapped)
            ln = abs(dz)
            if ln < 1e-12 * dz_bin:
                zm = zi - 0.5 * dz
                bm = int(np.floor(zm / dz_bin)) % nbins
                pn[bm] += fc * gn
                pt[bm] += fc * gt
                pn_t[bm] += ft * gn
                pt_t[bm] += ft * gt
                continue
            zs = z0
            ze = z0 + ln
            kb = int(np.floor(zs / dz_bin))
            while kb * dz_bin < ze:
                lo = max(zs, kb * dz_bin)
                hi = min(ze, (kb + 1) * dz_bin)
                if hi > lo:
                    frac = (hi - lo) / ln
                    bb = kb % nbins
                    pn[bb] += fc * gn * frac
                    pt[bb] += fc * gt * frac
                    pn_t[bb] += ft * gn * frac
                    pt_t[bb] += ft * gt * frac
                kb += 1


@njit(cache=True)
def energy_full_list(pos, lengths, periodic, start, nbrs, A, B, rc, rd, kernel):
    """U = Σ_i (π r_d⁴ B/30) ρ̄_i² + Σ_pairs A r_c ω_C²/2 over a full list (each pair
    from both sides), one type (A scalar): the energy alone, for the test-area route."""
    n = pos.shape[0]
    ird = 1.0 / rd
    cw = (C_WARREN if kernel == WARREN else C_LUCY) / (rd * rd * rd)
    upair = 0.0
    urho = 0.0
    for i in range(n):
        s = 0.0
        for k in range(start[i], start[i + 1]):
            j = nbrs[k]
            dx = _mi(pos[i, 0] - pos[j, 0], lengths[0], periodic[0])
            dy = _mi(pos[i, 1] - pos[j, 1], lengths[1], periodic[1])
            dz = _mi(pos[i, 2] - pos[j, 2], lengths[2], periodic[2])
            r = np.sqrt(dx * dx + dy * dy + dz * dz)
            if r < rc:
                wc = 1.0 - r / rc
                upair += 0.25 * A * rc * wc * wc
            u = max(1.0 - r * ird, 0.0)
            if kernel == WARREN:
                s += u * u
            else:
                s += (4.0 - 3.0 * u) * u * u * u
        urho += (cw * s) ** 2
    return upair + np.pi * rd**4 * B / 30.0 * urho


@njit(parallel=True, cache=True)
def tether_forces(pos, tp, tv, t, k_s, mask, lengths, periodic, force, e_i, w_i):
    """(4.13) F_i = −k_s (r_i − r_i⁰ − u_i t) (minimum image) on masked particles;
    e_i = ½ k_s |d|², w_i (6) = d ⊗ F."""
    box = box_scalars(lengths, periodic)
    lx, ly, lz, ilx, ily, ilz = box
    for i in prange(pos.shape[0]):
        e_i[i] = 0.0
        for k in range(6):
            w_i[i, k] = 0.0
        if not mask[i]:
            continue
        dx = pos[i, 0] - (tp[i, 0] + tv[i, 0] * t)
        dy = pos[i, 1] - (tp[i, 1] + tv[i, 1] * t)
        dz = pos[i, 2] - (tp[i, 2] + tv[i, 2] * t)
        dx -= lx * np.rint(dx * ilx)
        dy -= ly * np.rint(dy * ily)
        dz -= lz * np.rint(dz * ilz)
        fx = -k_s * dx
        fy = -k_s * dy
        fz = -k_s * dz
        force[i, 0] += fx
        force[i, 1] += fy
        force[i, 2] += fz
        e_i[i] = 0.5 * k_s * (dx * dx + dy * dy + dz * dz)
        w_i[i, 0] = dx * fx
        w_i[i, 1] = dx * fy
        w_i[i, 2] = dx * fz
        w_i[i, 3] = dy * fy
        w_i[i, 4] = dy * fz
        w_i[i, 5] = dz * fz


@njit(parallel=True, cache=True)
def confinement_forces(pos, axis, z_lo, z_hi, k, mask, force, e_i, w_i):
    """(4.14) F_axis = −k (x_a − x_t) beyond z_hi (x_t = z_hi) or below z_lo
    (x_t = z_lo) on masked particles; e_i = ½ k (x_a − x_t)², w_i[aa] = (x_a − x_t) F."""
    kk = 0 if axis == 0 else (3 if axis == 1 else 5)
    for i in prange(pos.shape[0]):
        e_i[i] = 0.0
        for q in range(6):
            w_i[i, q] = 0.0
        if not mask[i]:
            continue
        z = pos[i, axis]
        d = 0.0
        if z > z_hi:
            d = z - z_hi
        elif z < z_lo:
            d = z - z_lo
        f = -k * d
        force[i, axis] += f
        e_i[i] = 0.5 * k * d * d
        w_i[i, kk] = d * f


@njit(parallel=True, cache=True)
def slit_confinement_forces(pos, x0, x1, z_lo, z_hi, d, k, Lz, zper, mask, force, e_i, w_i):
    """(4.14) for a slit: the walls fill x0 < x < x1 outside the gap z_lo < z < z_hi
    (through the periodic boundary in z when ``zper``). A masked particle inside
    them deeper than d below the nearest wall face (the entrance x0, the exit x1
    or a gap face) is pushed back out through that face, F = −k (δ − d) along its
    outward normal; e_i = ½ k (δ − d)², w_i[aa] = −k (δ − d)² on the face's axis."""
    for i in prange(pos.shape[0]):
        e_i[i] = 0.0
        for q in range(6):
            w_i[i, q] = 0.0
        if not mask[i]:
            continue
        x = pos[i, 0]
        z = pos[i, 2]
        if x <= x0 or x >= x1 or (z > z_lo and z < z_hi):
            continue
        best = x - x0
        axis = 0
        sign = -1.0
        if x1 - x < best:
            best = x1 - x
            sign = 1.0
        if z <= z_lo:
            dz_lo = z_lo - z
            dz_hi = z + Lz - z_hi if zper else 1e300
        else:
            dz_hi = z - z_hi
            dz_lo = z_lo + Lz - z if zper else 1e300
        if dz_lo < best:
            best = dz_lo
            axis = 2
            sign = 1.0
        if dz_hi < best:
            best = dz_hi
            axis = 2
            sign = -1.0
        pen = best - d
        if pen <= 0.0:
            continue
        force[i, axis] += sign * k * pen
        e_i[i] = 0.5 * k * pen * pen
        w_i[i, 0 if axis == 0 else 5] = -k * pen * pen
