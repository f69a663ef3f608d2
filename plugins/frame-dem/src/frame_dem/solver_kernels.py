"""numba kernels of the inertia-free solver: a threaded preconditioned
conjugate-gradient loop on a 3 x 3 block-sparse (BSR) matrix (the force balance
M v = b) or, unpreconditioned, on a scalar CSR matrix (the bond-space system
B B^T w = c of eta = 0).

Every reduction (dot product) sums fixed chunks of ``CHUNK`` entries in
parallel and then the chunk sums in order, so the result has the same bits
for any thread count; the block rows of the matrix-vector product are
independent. The preconditioner is a 3 x 3 block-diagonal inverse (block
Jacobi) or none.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

CHUNK = 2048


@njit(parallel=True, cache=True)
def dot(a, b):
    """sum a_k b_k over flat arrays, chunked (thread-count independent)."""
    n = a.size
    nc = (n + CHUNK - 1) // CHUNK
    part = np.zeros(nc)
    for c in prange(nc):
        s = 0.0
        for k in range(c * CHUNK, min(n, (c + 1) * CHUNK)):
            s += a[k] * b[k]
        part[c] = s
    tot = 0.0
    for c in range(nc):
        tot += part[c]
    return tot


@njit(parallel=True, cache=True)
def bsr_matvec(indptr, indices, data, x, y):
    """y = A x for A in BSR form with 3 x 3 blocks; x, y flat (3n,)."""
    n = indptr.size - 1
    for i in prange(n):
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = 3 * indices[k]
            x0 = x[j]
            x1 = x[j + 1]
            x2 = x[j + 2]
            s0 += data[k, 0, 0] * x0 + data[k, 0, 1] * x1 + data[k, 0, 2] * x2
            s1 += data[k, 1, 0] * x0 + data[k, 1, 1] * x1 + data[k, 1, 2] * x2
            s2 += data[k, 2, 0] * x0 + data[k, 2, 1] * x1 + data[k, 2, 2] * x2
        y[3 * i] = s0
        y[3 * i + 1] = s1
        y[3 * i + 2] = s2


@njit(parallel=True, cache=True)
def csr_matvec(indptr, indices, data, x, y):
    """y = A x for a scalar CSR matrix A."""
    n = indptr.size - 1
    for i in prange(n):
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            s += data[k] * x[indices[k]]
        y[i] = s


@njit(parallel=True, cache=True)
def precondition(dinv, use, r, z):
    """z = D^-1 r with 3 x 3 blocks (``use``) or z = r (any length)."""
    if not use:
        for k in prange(r.size):
            z[k] = r[k]
        return
    n = dinv.shape[0]
    for i in prange(n):
        a = 3 * i
        r0 = r[a]
        r1 = r[a + 1]
        r2 = r[a + 2]
        z[a] = dinv[i, 0, 0] * r0 + dinv[i, 0, 1] * r1 + dinv[i, 0, 2] * r2
        z[a + 1] = dinv[i, 1, 0] * r0 + dinv[i, 1, 1] * r1 + dinv[i, 1, 2] * r2
        z[a + 2] = dinv[i, 2, 0] * r0 + dinv[i, 2, 1] * r1 + dinv[i, 2, 2] * r2


@njit(parallel=True, cache=True)
def _update(x, r, p, ap, alpha):
    """x += alpha p, r -= alpha A p."""
    for k in prange(x.size):
        x[k] += alpha * p[k]
        r[k] -= alpha * ap[k]


@njit(parallel=True, cache=True)
def _direction(p, z, beta):
    for k in prange(p.size):
        p[k] = z[k] + beta * p[k]


@njit(cache=True)
def _matvec(blocks, indptr, indices, data3, data1, x, y):
    if blocks:
        bsr_matvec(indptr, indices, data3, x, y)
    else:
        csr_matvec(indptr, indices, data1, x, y)


@njit(cache=True)
def _cg(blocks, indptr, indices, data3, data1, dinv, use_pre, b, x, rtol, max_iter):
    """The CG loop for either matrix format (``blocks``: BSR 3 x 3 in data3, else CSR in
    data1); see :func:`pcg`."""
    n3 = b.size
    r = np.empty(n3)
    z = np.empty(n3)
    ap = np.empty(n3)
    _matvec(blocks, indptr, indices, data3, data1, x, ap)
    for k in range(n3):
        r[k] = b[k] - ap[k]
    nb = np.sqrt(dot(b, b))
    if nb == 0.0:
        return 0, 0.0, 0
    precondition(dinv, use_pre, r, z)
    p = z.copy()
    rz = dot(r, z)
    for it in range(max_iter):
        rr = np.sqrt(dot(r, r))
        if rr <= rtol * nb:
            return it, rr / nb, 0
        _matvec(blocks, indptr, indices, data3, data1, p, ap)
        pap = dot(p, ap)
        if not pap > 0.0:
            return it, rr / nb, -1
        alpha = rz / pap
        _update(x, r, p, ap, alpha)
        precondition(dinv, use_pre, r, z)
        rz_new = dot(r, z)
        _direction(p, z, rz_new / rz)
        rz = rz_new
    return max_iter, np.sqrt(dot(r, r)) / nb, 1


@njit(cache=True)
def pcg(indptr, indices, data, dinv, use_pre, b, x, rtol, max_iter):
    """Preconditioned CG for A x = b (A symmetric positive semi-definite in BSR 3 x 3
    form, b in its range), from the initial guess x (overwritten). Stops when
    |r| <= rtol |b|. Returns (iterations, |r|/|b|, flag): flag 0 converged, 1 iteration
    cap, -1 breakdown."""
    return _cg(True, indptr, indices, data, np.zeros(0), dinv, use_pre, b, x, rtol, max_iter)


@njit(cache=True)
def cg_csr(indptr, indices, data, b, x, rtol, max_iter):
    """Unpreconditioned CG for a scalar CSR A x = b; as :func:`pcg`."""
    return _cg(False, indptr, indices, np.zeros((0, 3, 3)), data, np.zeros((0, 3, 3)), False, b, x, rtol, max_iter)
