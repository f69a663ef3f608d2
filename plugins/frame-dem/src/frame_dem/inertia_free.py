"""Inertia-free sintering dynamics (thesis 3.21, 3.22): the force balance
``M v = b`` of the bonded network, solved sparse, then Euler steps.

Dropping the mass from the equations of motion with the pair law (3.14, 3.20)
of :class:`frame_dem.sintering.SinteringLaw` leaves, for every particle i,

    sum_j P_ij (v_i - v_j) = b_i = -sum_j f_s e_ij,     P_ij = (f_v - f_t) e_ij (x) e_ij + f_t I     (3.21)

i.e. ``M v = b`` with the symmetric positive semi-definite 3N x 3N matrix M
of 3 x 3 blocks M_ii = sum_j P_ij, M_ij = -P_ij (rows and columns sum to
zero: Newton's third law). Then r += v dt (3.22).

M is singular: each connected body may translate freely, and with eta = 0
(f_t = 0) also rotate. b lies in the range of M (it is a sum of bond
forces), so the system is consistent. frame projects the rigid modes of
every body out of the solution, so that the centre of mass of every body
stays put (and, with eta = 0, it does not rotate).

With eta = 0 the network has, besides, floppy modes: motions that stretch
no bond (Maxwell counting: a packing with Z < 6 has at least (3 - Z/2) N of
them; the 304-particle sphere cut from a 60 % packing has 261 null
directions, 6 of them rigid). The force balance does not fix their
velocity. The physical choice is none (the m -> 0 limit of mass-scaled DEM
never accelerates them: the force has no component along them), i.e. the
minimum-norm solution, which is the thesis' SVD pseudo-inverse. frame gets
it exactly in two stages that never leave the range of M (a preconditioner on
M would): at eta = 0, M = B^T F B and b = B^T s with B the bond operator
((B v)_a = e_a . (v_i - v_j)), F = diag(f_v) and s = -f_s, so with no state of
self-stress every bond approaches at f_s / f_v and v = B^T w with
B B^T w = -f_s / f_v (an m x m system, m bonds, free of the f_v ~ c^4 spread
that makes M ill-conditioned); then CG on M, unpreconditioned, started from
that v polishes it (and supplies what a state of self-stress changes). Both
iterates lie in range(B^T) = range(M). Or approximately (error ~ drag / smallest non-zero
eigenvalue) from a Tikhonov drag ``regularization`` x mean diagonal added to
M for the preconditioned and direct methods. With eta > 0 the solution is
unique up to translations and every method gives it. ``method``:

- ``cg``  conjugate gradients in numba (threaded, the same bits for any thread
  count, :mod:`frame_dem.solver_kernels`): 3 x 3 block-Jacobi preconditioner and
  warm start (eta > 0); at eta = 0 the bond-space stage and then unpreconditioned
  CG on M (minimum norm) (default)
- ``jacobi``  SciPy's conjugate gradients, point Jacobi (the naive baseline)
- ``minres``  MINRES, block-Jacobi
- ``amg``  conjugate gradients preconditioned by pyamg smoothed aggregation
  with the rigid-body modes as near-null-space candidates (hierarchy rebuilt
  every ``amg_reuse`` solves)
- ``splu``  SciPy's SuperLU on M + eps I (eps = ``regularization`` x mean diagonal)
- ``svd``  the dense pseudo-inverse by SVD (the thesis' method; O(N^3), <= a few
  thousand particles)

Iterative solves warm-start from the previous step's velocities (not ``cg`` at eta = 0).

Example
-------
>>> import numpy as np
>>> from frame_dem.sintering import Bonds, SinteringLaw
>>> law = SinteringLaw(eta=0.1)
>>> pos = np.array([[0.0, 0, 0], [1.99, 0, 0]])
>>> bonds = Bonds(2)
>>> pairs, rij, r = bonds.update(pos, law)
>>> M, b = assemble(2, pairs, rij, r, law)
>>> v, info = solve_velocities(M, b, pos, pairs, law)
>>> fs, fv, ft, c = law.coefficients(r)
>>> bool(np.isclose(v[1, 0] - v[0, 0], -fs[0] / fv[0]))      # approach rate f_s / f_v
True
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import connected_components

from frame import SimulationError, ValidationError

from .sintering import Bonds, SinteringLaw, separation

METHODS = ("cg", "jacobi", "minres", "amg", "splu", "svd")
#: below this many particles the numba CG runs on one thread: waking the pool for a
#: few microseconds of work per kernel costs more than it saves (88 ms against 5 ms a step
#: for a pair on busy cores); the bits are the same for any thread count
SERIAL_BELOW = 5000
#: b is taken as zero (v = 0) when |b| <= BALANCED |f_s|: the bond forces cancel at every
#: particle to round-off (a periodic bcc crystal: |b| = 1.1e-15 |f_s|), where a Krylov method
#: on the noise breaks down or wanders (the solution is noise over f_v, no motion)
BALANCED = 1e-12
_BLAS = []


def _one_blas_thread():
    """A context limiting BLAS to one thread (the controller is built once: it scans the
    loaded libraries, about 4 ms)."""
    if not _BLAS:
        from threadpoolctl import ThreadpoolController

        _BLAS.append(ThreadpoolController())
    return _BLAS[0].limit(limits=1, user_api="blas")


def projectors(rij, r, law: SinteringLaw):
    """P_ij (m, 3, 3) of (3.21), the driving forces f_s (m,), unit vectors e_ij (m, 3)."""
    e = rij / r[:, None]
    fs, fv, ft, _ = law.coefficients(r)
    P = (fv - ft)[:, None, None] * e[:, :, None] * e[:, None, :] + ft[:, None, None] * np.eye(3)[None]
    return P, fs, e


def assemble(n, pairs, rij, r, law: SinteringLaw, fmt: str = "bsr"):
    """M (3n x 3n sparse, 3 x 3 blocks) and b (n, 3) of (3.21) for bonds ``pairs``."""
    P, fs, e = projectors(rij, r, law)
    i, j = pairs[:, 0], pairs[:, 1]
    b = np.zeros((n, 3))
    np.add.at(b, i, -fs[:, None] * e)
    np.add.at(b, j, fs[:, None] * e)
    D = np.zeros((n, 3, 3))
    np.add.at(D, i, P)
    np.add.at(D, j, P)
    rows = np.concatenate([np.arange(n), i, j])
    cols = np.concatenate([np.arange(n), j, i])
    data = np.concatenate([D, -P, -P])
    order = np.lexsort((cols, rows))
    rows, cols, data = rows[order], cols[order], data[order]
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.add.at(indptr, rows + 1, 1)
    indptr = np.cumsum(indptr)
    M = sp.bsr_matrix((data, cols, indptr), shape=(3 * n, 3 * n))
    if fmt == "csr":
        M = M.tocsr()
    return M, b


def bond_operator(n, pairs, e):
    """B (m x 3n CSR) with (B v)_a = e_a . (v_i - v_j) for bond a = (i, j): at eta = 0,
    M = B^T diag(f_v) B and b = B^T (-f_s) of :func:`assemble`."""
    m = len(pairs)
    i, j = pairs[:, 0], pairs[:, 1]
    cols = np.concatenate([3 * i[:, None] + np.arange(3), 3 * j[:, None] + np.arange(3)], 1)
    data = np.concatenate([e, -e], 1)
    indptr = np.arange(0, 6 * m + 1, 6, dtype=np.int64)
    return sp.csr_matrix((data.ravel(), cols.ravel().astype(np.int64), indptr), shape=(m, 3 * n))


def bond_space_velocities(n, pairs, rij, law: SinteringLaw, rtol: float, max_iter: int, coefficients=None):
    """eta = 0: v = B^T w with B B^T w = -f_s / f_v by CG (numba, from zero): the minimum-norm
    velocities for which every bond approaches at f_s / f_v (exact without states of
    self-stress; in range(M) always). ``coefficients``: (f_s, f_v) of the bonds if already
    computed. Returns (v flat (3n,), iterations, relative residual of the bond system, flag).
    (A warm start from the last step's w saves next to nothing: f_s/f_v of the young necks
    changes by tens of percent per step.)"""
    from .solver_kernels import cg_csr

    r = np.sqrt((rij**2).sum(1))
    e = rij / r[:, None]
    fs, fv = law.coefficients(r)[:2] if coefficients is None else coefficients
    B = bond_operator(n, pairs, e)
    G = (B @ B.T).tocsr()
    G.sort_indices()
    w = np.zeros(len(pairs))
    its, res, flag = cg_csr(
        G.indptr.astype(np.int64),
        G.indices.astype(np.int64),
        G.data,
        np.ascontiguousarray(-fs / fv),
        w,
        float(rtol),
        int(max_iter),
    )
    return B.T @ w, int(its), float(res), int(flag)


def driving_norm(pos, pairs, law: SinteringLaw, rij=None):
    """|f_s| (2-norm over the bonds) [gamma_s R]: the scale of b = B^T (-f_s) (3.21); ``rij``
    the bond vectors (minimum image), from ``pos`` if None."""
    from .sintering import separation

    if len(pairs) == 0:
        return 0.0
    d = separation(pos, pairs) if rij is None else np.asarray(rij, float)
    return float(np.linalg.norm(law.coefficients(np.sqrt((d**2).sum(1)))[0]))


def components(n, pairs):
    """(number, labels) of the connected bodies of the bond network."""
    if len(pairs) == 0:
        return n, np.arange(n)
    g = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(g, directed=False)


def rotation_axes(box):
    """Axes a body may rotate about without breaking its periodic images: those whose two
    other axes are both free (all three for a free body; x only for a body periodic in x)."""
    if box is None or not np.any(box.periodic):
        return (True, True, True)
    per = np.asarray(box.periodic, bool)
    return tuple(bool(not per[(a + 1) % 3] and not per[(a + 2) % 3]) for a in range(3))


def remove_rigid(v, pos, labels, ncomp, rotations):
    """v minus its rigid-body part per body: the mean velocity (translation) and, if
    ``rotations`` (True, or three flags: the axes allowed, see :func:`rotation_axes`), the
    best-fit rotation omega x (r - r_cm) (orthogonal projection; centred positions make the
    two parts orthogonal)."""
    axes = np.array([True] * 3 if rotations is True else [False] * 3 if rotations is False else rotations, bool)
    v = np.array(v, float, copy=True).reshape(-1, 3)
    cnt = np.bincount(labels, minlength=ncomp).astype(float)
    vm = np.stack([np.bincount(labels, v[:, a], ncomp) for a in range(3)], 1) / cnt[:, None]
    v -= vm[labels]
    if axes.any():
        cm = np.stack([np.bincount(labels, pos[:, a], ncomp) for a in range(3)], 1) / cnt[:, None]
        d = pos - cm[labels]
        L = np.stack([np.bincount(labels, x, ncomp) for x in np.cross(d, v).T], 1)
        dd = (d**2).sum(1)
        inertia = np.zeros((ncomp, 3, 3))
        outer = dd[:, None, None] * np.eye(3)[None] - d[:, :, None] * d[:, None, :]
        np.add.at(inertia, labels, outer)
        big = cnt > 1
        omega = np.zeros((ncomp, 3))
        if big.any():
            sub = np.ix_(np.flatnonzero(big), np.flatnonzero(axes), np.flatnonzero(axes))
            w = np.einsum("kab,kb->ka", np.linalg.pinv(inertia[sub], rcond=1e-10, hermitian=True), L[big][:, axes])
            omega[np.ix_(np.flatnonzero(big), np.flatnonzero(axes))] = w
        v -= np.cross(omega[labels], d)
    return v


def rigid_norm(v, pos, labels, ncomp, rotations=True):
    """|rigid-body part of v| / |v| (0: none)."""
    v = np.asarray(v, float).reshape(-1, 3)
    w = v - remove_rigid(v, pos, labels, ncomp, rotations)
    nv = np.linalg.norm(v)
    return float(np.linalg.norm(w) / nv) if nv > 0 else 0.0


def _bsr3(M):
    Mb = M if sp.isspmatrix_bsr(M) and M.blocksize == (3, 3) else sp.bsr_matrix(M, blocksize=(3, 3))
    Mb.sort_indices()
    return Mb


def block_diagonal_inverse(M, n, eps=1e-10):
    """Inverses (n, 3, 3) of the 3 x 3 diagonal blocks of M, each regularised by eps x trace/3."""
    Mb = _bsr3(M)
    D = np.zeros((n, 3, 3))
    rows = np.repeat(np.arange(n), np.diff(Mb.indptr))
    diag = Mb.indices == rows
    D[rows[diag]] = Mb.data[diag]
    tr = np.trace(D, axis1=1, axis2=2)
    scale = np.where(tr > 0, tr / 3.0, 1.0)
    return np.linalg.inv(D + (eps * scale + (tr <= 0))[:, None, None] * np.eye(3)[None])


def _block_jacobi(M, n, eps=1e-10):
    """Block-Jacobi preconditioner as a SciPy LinearOperator."""
    Dinv = block_diagonal_inverse(M, n, eps)

    def apply(x):
        return np.einsum("kab,kb->ka", Dinv, x.reshape(n, 3)).ravel()

    return spla.LinearOperator(M.shape, matvec=apply, dtype=float)


def _point_jacobi(M):
    d = M.diagonal()
    inv = np.where(d > 0, 1.0 / np.where(d > 0, d, 1.0), 1.0)
    return spla.LinearOperator(M.shape, matvec=lambda x: inv * x, dtype=float)


def rigid_candidates(pos):
    """Translations and rotations of the whole set as (3n, 6) near-null-space vectors (pyamg B)."""
    n = len(pos)
    c = pos - pos.mean(0)
    B = np.zeros((n, 3, 6))
    for a in range(3):
        B[:, a, a] = 1.0
    for k, w in enumerate(np.eye(3)):
        B[:, :, 3 + k] = np.cross(w, c)
    return B.reshape(3 * n, 6)


@dataclass
class SolverState:
    """What a solve did: method, iterations, relative residual, seconds (assembly, setup, solve)."""

    method: str = ""
    iterations: int = 0
    residual: float = 0.0
    seconds_assembly: float = 0.0
    seconds_setup: float = 0.0
    seconds_solve: float = 0.0
    n_components: int = 0
    n_bonds: int = 0
    memory_bytes: int = 0
    extra: dict = field(default_factory=dict)


def solve_velocities(
    M,
    b,
    pos,
    pairs,
    law: SinteringLaw,
    method: str = "cg",
    x0=None,
    rtol: float = 1e-10,
    max_iter: int = 20000,
    regularization: float = 1e-8,
    amg=None,
    info: SolverState | None = None,
    strict: bool = True,
    rotation_axes=(True, True, True),
    rij=None,
    bond_space="auto",
):
    """Solve M v = b (3.21) for the velocities (n, 3), rigid modes of every body projected out.

    ``rij`` (m, 3): the bond vectors r_i - r_j (minimum image) for the eta = 0 bond-space
    stage of ``cg`` and the scale |f_s| (default: from ``pos`` without periodic images);
    v = 0 when |b| <= :data:`BALANCED` |f_s| (the bond forces cancel to round-off: a
    periodic crystal in its fixed box); ``bond_space``: True,
    False (plain CG on M from zero: the same minimum-norm solution) or ``auto`` (the stage
    when f_v spreads over more than a decade, where plain CG slows down: 6 600 against 1 000
    iterations on a sintered 10^5 body; on a green body, every neck c_min, plain CG is
    faster).

    ``rtol``: relative residual |M v - b| / |b| of iterative methods; ``amg``: a pyamg
    hierarchy to reuse (or None). Returns (v, info); ``info.extra['amg']`` holds the
    hierarchy used. Raises SimulationError if the solve fails to converge (``strict``;
    otherwise ``info.residual`` says how far it got). SciPy's MINRES stops early on a
    singular M (its least-squares test fires at relative residuals near 1e-4): it is
    offered for the comparison, not as a default."""
    if method not in METHODS:
        raise ValidationError(f"inertia-free solver: method {method!r} is not one of {list(METHODS)}")
    n = len(pos)
    info = info or SolverState()
    info.method = method
    ncomp, labels = components(n, pairs)
    info.n_components = int(ncomp)
    info.n_bonds = int(len(pairs))
    rotations = tuple(rotation_axes) if law.eta == 0.0 else False
    bf = b.ravel()
    nb = float(np.linalg.norm(bf))
    if nb <= BALANCED * driving_norm(pos, pairs, law, rij):
        info.residual = 0.0
        return np.zeros((n, 3)), info
    t0 = time.perf_counter()
    floppy = law.eta == 0.0
    x_init = None if (x0 is None or (floppy and method == "cg")) else np.asarray(x0, float).ravel()
    md = float(np.mean(M.diagonal()))
    it = [0]

    def count(_):
        it[0] += 1

    if method == "svd":
        t1 = time.perf_counter()
        Md = M.toarray()
        with _one_blas_thread():  # 2x faster than threaded next to numba's pool
            u, s, vt = np.linalg.svd(Md)
        keep = s > 1e-12 * s.max()
        x = vt[keep].T @ ((u[:, keep].T @ bf) / s[keep])
        info.memory_bytes = int(Md.nbytes * 3)
        info.seconds_setup = t1 - t0
        info.extra["selection"] = "pseudo-inverse (minimum norm)"
    elif method == "splu":
        Mc = sp.csc_matrix(M)
        eps = (regularization if floppy else 1e-13) * md
        lu = spla.splu(Mc + eps * sp.identity(3 * n, format="csc"), permc_spec="MMD_AT_PLUS_A")
        t1 = time.perf_counter()
        x = lu.solve(bf)
        info.memory_bytes = int((lu.L.nnz + lu.U.nnz) * 12)
        info.seconds_setup = t1 - t0
        info.extra["selection"] = f"Tikhonov, drag {eps / md:.1e} x mean diagonal"
    else:
        A = M
        if floppy and method != "cg":
            A = (M + regularization * md * sp.identity(3 * n, format="bsr")).tobsr(blocksize=(3, 3))
            info.extra["selection"] = f"Tikhonov, drag {regularization:.1e} x mean diagonal"
        elif floppy:
            info.extra["selection"] = "Krylov space of b (minimum norm): unpreconditioned CG from zero"
        else:
            info.extra["selection"] = "unique up to translations (eta > 0)"
        if method == "amg":
            if amg is None:
                import pyamg

                # pyamg estimates spectral radii from numpy's global random stream: a fixed
                # seed, then the caller's stream back, makes the hierarchy a function of A alone
                # (so a restarted run rebuilds the same one)
                rng_state = np.random.get_state()
                np.random.seed(0)
                try:
                    amg = pyamg.smoothed_aggregation_solver(
                        sp.csr_matrix(A),
                        B=rigid_candidates(pos),
                        symmetry="symmetric",
                        strength="symmetric",
                        max_coarse=500,
                    )
                finally:
                    np.random.set_state(rng_state)
            pre = amg.aspreconditioner(cycle="V")
            info.extra["amg"] = amg
        elif method == "jacobi":
            pre = _point_jacobi(A)
        elif method == "cg":
            from .solver_kernels import pcg

            Mb = _bsr3(A)
            dinv = np.zeros((n, 3, 3)) if floppy else block_diagonal_inverse(Mb, n)
            x = np.zeros(3 * n) if x_init is None else x_init.copy()
            t1 = time.perf_counter()
            info.seconds_setup = t1 - t0
            import numba

            threads = numba.get_num_threads()
            if n < SERIAL_BELOW:
                numba.set_num_threads(1)
            try:
                if floppy and bond_space and len(pairs):
                    from .sintering import separation

                    d = separation(pos, pairs) if rij is None else np.asarray(rij, float)
                    fs, fv = law.coefficients(np.sqrt((d**2).sum(1)))[:2]
                    use = bond_space is True or float(fv.max()) > 10.0 * float(fv.min())
                    info.extra["bond_space_used"] = bool(use)
                if floppy and bond_space and len(pairs) and use:
                    x, its1, res1, flag1 = bond_space_velocities(
                        n, pairs, d, law, max(1e-2 * rtol, 1e-13), max_iter, coefficients=(fs, fv)
                    )
                    info.extra.update(bond_space_iterations=its1, bond_space_residual=res1, bond_space_flag=flag1)
                    info.extra["selection"] = (
                        "minimum norm: bond-space CG (B B^T w = -f_s/f_v, v = B^T w), then "
                        "unpreconditioned CG on M from it (both in the range of M)"
                    )
                its, _, flag = pcg(
                    Mb.indptr.astype(np.int64),
                    Mb.indices.astype(np.int64),
                    Mb.data,
                    dinv,
                    not floppy,
                    np.ascontiguousarray(bf),
                    x,
                    float(rtol),
                    int(max_iter),
                )
            finally:
                numba.set_num_threads(threads)
            it[0] = int(its) + int(info.extra.get("bond_space_iterations", 0))
        else:
            pre = _block_jacobi(A, n)
        if method != "cg":
            t1 = time.perf_counter()
            info.seconds_setup = t1 - t0
        # the Krylov loop is vector operations of length 3N: a threaded BLAS only adds overhead
        # there (6x slower on 2 busy cores: 9.1 s against 1.5 s at N = 10^4)
        with _one_blas_thread():
            if method == "cg":
                pass  # solved above by the numba kernel
            elif method == "minres":
                x, flag = spla.minres(A, bf, x0=x_init, rtol=rtol, maxiter=max_iter, M=pre, callback=count)
            else:
                x, flag = spla.cg(A, bf, x0=x_init, rtol=rtol, maxiter=max_iter, M=pre, callback=count)
        info.memory_bytes = int(M.data.nbytes + M.indices.nbytes + M.indptr.nbytes + 8 * 3 * n * 6)
        if flag < 0:
            raise SimulationError(f"inertia-free solver ({method}): breakdown (flag {flag})")
    info.iterations = it[0]
    v = remove_rigid(x.reshape(n, 3), pos, labels, ncomp, rotations)
    res = float(np.linalg.norm(M @ v.ravel() - bf) / nb)
    info.residual = res
    info.seconds_solve = time.perf_counter() - t1
    if not np.all(np.isfinite(v)):
        raise SimulationError(f"inertia-free solver ({method}): non-finite velocities")
    if strict and method in ("cg", "jacobi", "minres", "amg") and res > max(100 * rtol, 1e-6):
        raise SimulationError(
            f"inertia-free solver ({method}): no convergence in {it[0]} iterations "
            f"(relative residual {res:.2e} > tolerance {rtol:g}); raise max_iter or use "
            f"method='amg'"
        )
    return v, info


@dataclass
class InertiaFreeDynamics:
    """Euler steps r += v dt (3.22) of the inertia-free force balance.

    law : the pair law; method, rtol, max_iter : the solver (see module doc)
    max_disp : step control: no particle moves more than this per step [R]
    dt_max : largest step [time]; box : frame.Box for periodic axes (None: free body)
    amg_reuse : solves between rebuilds of the AMG hierarchy
    """

    law: SinteringLaw
    method: str = "cg"
    rtol: float = 1e-8
    max_iter: int = 20000
    max_disp: float = 2e-3
    dt_max: float = math.inf
    box: object = None
    amg_reuse: int = 10
    warm: bool = True

    def __post_init__(self):
        if self.method not in METHODS:
            raise ValidationError(f"inertia-free dynamics: method {self.method!r} is not one of {list(METHODS)}")
        if not (self.max_disp > 0 and math.isfinite(self.max_disp)):
            raise ValidationError(f"inertia-free dynamics: max_disp must be > 0, got {self.max_disp}")
        if not self.dt_max > 0:
            raise ValidationError(f"inertia-free dynamics: dt_max must be > 0, got {self.dt_max}")
        self._amg = None
        self._amg_age = 0
        self._amg_anchor = None  # what the hierarchy in use was built from (for restarts)

    def amg_state(self) -> dict:
        """What rebuilds the AMG hierarchy in use exactly (positions, bonds and their
        separations at the solve that built it) and its age: a checkpoint holds this
        instead of the hierarchy, and :meth:`restore_amg` rebuilds the same one, so a
        restarted run reuses it for the same solves as the uninterrupted run."""
        if self._amg_anchor is None:
            return {}
        return {**{f"amg_{k}": v.copy() for k, v in self._amg_anchor.items()}, "amg_age": np.int64(self._amg_age)}

    def restore_amg(self, d) -> None:
        """Rebuild the hierarchy of :meth:`amg_state` (an empty dict: none in use)."""
        self._amg, self._amg_age, self._amg_anchor = None, 0, None
        if "amg_pos" not in d or self.method != "amg":
            return
        anchor = {k: np.asarray(d[f"amg_{k}"]).copy() for k in ("pos", "pairs", "rij", "r")}
        self._solve(anchor["pos"], anchor["pairs"], anchor["rij"], anchor["r"], None, None)
        self._amg_age = int(d["amg_age"])

    def velocities(self, pos, bonds: Bonds, v0=None, info: SolverState | None = None):
        """Bond update, assembly and solve: (v (n, 3), pairs, rij, r, info). With the law's
        force rule (``break_rule="force"``, :mod:`frame_dem.sintering`) the bonds whose
        tension exceeds their strength at the solved v break, and the balance is solved again
        without them (from zero), until no bond is over its strength; ``info.extra``
        ``force_broken`` counts them, ``force_rounds`` the solves after the first."""
        pairs, rij, r = bonds.update(pos, self.law, self.box)
        v, info = self._solve(pos, pairs, rij, r, v0, info)
        if self.law.break_rule != "force":
            return v, pairs, rij, r, info
        broken, rounds, seconds = 0, 0, np.zeros(3)
        while len(pairs):
            k = bonds.break_overloaded(rij, v, self.law)
            if k == 0:
                break
            broken, rounds = broken + k, rounds + 1
            seconds += (info.seconds_assembly, info.seconds_setup, info.seconds_solve)
            pairs = bonds.pairs()
            rij = separation(pos, pairs, self.box)
            r = np.sqrt((rij**2).sum(1))
            v, info = self._solve(pos, pairs, rij, r, None, info)
        info.seconds_assembly += seconds[0]  # every round's seconds
        info.seconds_setup += seconds[1]
        info.seconds_solve += seconds[2]
        info.extra.update(force_broken=broken, force_rounds=rounds)
        return v, pairs, rij, r, info

    def _solve(self, pos, pairs, rij, r, v0, info):
        """Assembly and solve (3.21) of the bonds ``pairs``: (v, info)."""
        info = info or SolverState()
        t0 = time.perf_counter()
        M, b = assemble(len(pos), pairs, rij, r, self.law)
        info.seconds_assembly = time.perf_counter() - t0
        amg = None
        if (
            self.method == "amg"
            and self._amg is not None
            and self._amg_age < self.amg_reuse
            and self._amg.levels[0].A.shape == M.shape
        ):
            amg = self._amg
        v, info = solve_velocities(
            M,
            b,
            pos,
            pairs,
            self.law,
            self.method,
            x0=v0 if self.warm else None,
            rtol=self.rtol,
            max_iter=self.max_iter,
            amg=amg,
            info=info,
            rotation_axes=rotation_axes(self.box),
            rij=rij,
        )
        if self.method == "amg":
            if amg is None:
                self._amg, self._amg_age = info.extra["amg"], 0
                self._amg_anchor = {"pos": pos.copy(), "pairs": pairs.copy(), "rij": rij.copy(), "r": r.copy()}
            self._amg_age += 1
        info.extra.pop("amg", None)
        return v, info

    def step(self, pos, bonds: Bonds, v0=None, step: int = 0):
        """One Euler step; returns (new positions, v, dt, info). Raises SimulationError
        (naming the step) if a bonded pair would pass through itself."""
        v, pairs, rij, r, info = self.velocities(pos, bonds, v0)
        vmax = float(np.sqrt((v**2).sum(1)).max()) if len(v) else 0.0
        dt = self.dt_max if vmax == 0 else min(self.dt_max, self.max_disp / vmax)
        if not math.isfinite(dt):
            raise SimulationError(f"inertia-free dynamics, step {step}: no motion and no dt_max to advance by")
        new = pos + v * dt
        check_passage(pos, new, pairs, self.box, step)
        return new, v, dt, info


def check_passage(old, new, pairs, box, step):
    """Refuse a step after which a bonded pair's separation vector has turned by more than
    90 degrees or its centre distance is below R: the step let the pair pass through itself."""
    from .sintering import separation

    if len(pairs) == 0:
        return
    a = separation(old, pairs, box)
    b = separation(new, pairs, box)
    bad = ((a * b).sum(1) <= 0) | ((b**2).sum(1) < 1.0)
    if bad.any():
        k = int(np.argmax(bad))
        raise SimulationError(
            f"step {step}: bonded pair ({pairs[k, 0]}, {pairs[k, 1]}) passed through itself "
            f"(centre distance {math.sqrt(float((b[k] ** 2).sum())):.4g} R): the time step is "
            f"too large; lower max_disp / dt"
        )
