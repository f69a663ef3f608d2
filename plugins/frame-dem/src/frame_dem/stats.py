"""Statistics of packings (NumPy/SciPy, independent of the force kernels):
contacts, coordination Z and p(Z), g(r), largest connected cluster,
relative density (exact and by Monte Carlo point sampling).

Lengths in units of R unless stated; contacts are pairs with
r < (CONTACT / 2) (R_i + R_j), CONTACT = 2.001 (section 3.1 of the spec).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .terms import CONTACT


def _tree(pos, box):
    if box is not None and np.all(box.periodic):
        L = box.lengths
        p = np.mod(pos, L)
        p[p >= L] = 0.0
        return cKDTree(p, boxsize=L), p
    if box is not None and np.any(box.periodic):
        raise NotImplementedError("stats for mixed periodicity are not implemented")
    return cKDTree(pos), pos


def pair_distances(pos, box, r_max):
    """All pairs (i < j) closer than r_max and their distances."""
    tree, p = _tree(np.asarray(pos, float), box)
    pairs = tree.query_pairs(r_max, output_type="ndarray")
    if len(pairs) == 0:
        return pairs.reshape(0, 2), np.zeros(0)
    d = p[pairs[:, 0]] - p[pairs[:, 1]]
    if box is not None and np.all(box.periodic):
        d = box.minimum_image(d)
    return pairs, np.sqrt((d**2).sum(1))


def contact_pairs(pos, radius, box, factor: float = CONTACT):
    """Pairs in contact: r < (factor/2) (R_i + R_j)."""
    radius = np.asarray(radius, float)
    pairs, r = pair_distances(pos, box, factor * float(radius.max()))
    if len(pairs) == 0:
        return pairs
    keep = r < 0.5 * factor * (radius[pairs[:, 0]] + radius[pairs[:, 1]])
    return pairs[keep]


def coordination(n, pairs):
    """Contacts per particle Z_i."""
    z = np.zeros(n, dtype=np.int64)
    np.add.at(z, pairs[:, 0], 1)
    np.add.at(z, pairs[:, 1], 1)
    return z


def p_of_z(z, z_max: int = 14):
    """Distribution p(Z) for Z = 0..z_max."""
    return np.bincount(np.minimum(z, z_max), minlength=z_max + 1) / max(len(z), 1)


def connected_fraction(n, pairs):
    """Fraction of particles in the largest cluster of the contact network."""
    if n == 0:
        return 0.0
    g = (
        coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
        if len(pairs)
        else coo_matrix((n, n))
    )
    k, lab = connected_components(g, directed=False)
    return float(np.bincount(lab).max()) / n


def rdf(pos, box, r_max: float = 5.0, dr: float = 0.02, return_counts: bool = False):
    """g(r) of a periodic packing: (r centres, g), and the pair count of each
    bin with ``return_counts`` (its Poisson error is g / sqrt(count))."""
    pairs, r = pair_distances(pos, box, r_max)
    edges = np.arange(0.0, r_max + 0.5 * dr, dr)
    h, _ = np.histogram(r, bins=edges)
    n = len(pos)
    rho = n / box.volume
    shell = 4.0 / 3.0 * np.pi * (edges[1:] ** 3 - edges[:-1] ** 3)
    g = 2.0 * h / (n * rho * shell)
    centres = 0.5 * (edges[1:] + edges[:-1])
    return (centres, g, h) if return_counts else (centres, g)


#: significance (Poisson errors) of the dip after a raw sub-peak in :func:`rdf_peaks`
NSIG = 5.0


def rdf_peaks(r, g, radius: float = 1.0, smooth: int = 5, half_width: int = 3, counts=None):
    """Peak positions of g(r) [length]: the contact peak (maximum in 1.9..2.3 R);
    the first sub-peak of the split second peak near 2 sqrt(3) R: the first
    local maximum (over +-``half_width`` bins) of g smoothed by a running mean
    of ``smooth`` bins, searched from 3.2 R up to 3.75 R (a split peak whose
    first part is a shoulder followed by a plateau has its position at the
    shoulder, not at a plateau fluctuation); the second sub-peak near 4 R: the
    maximum of the smoothed g in 3.8..4.3 R. Also ``second_a_argmax``: the
    plain maximum in 3.2..3.75 R.

    With ``counts`` (pairs per bin, :func:`rdf` ``return_counts``) the first
    sub-peak is looked for in the raw g first: the first bin in 3.2..3.75 R
    that is the maximum of its +-2 bins, with g > 1, followed within 0.15 R by
    a dip deeper than NSIG = 5 combined Poisson errors (g/sqrt(count));
    on synthetic plateaus with Poisson noise 0 of 200 false positives. Large
    packings resolve a sharp 2 sqrt(3) R spike on the rising plateau that a
    running mean smears out; small ones fall back to the smoothed rule."""
    r = np.asarray(r)
    g = np.asarray(g)
    k = np.ones(smooth) / smooth
    gs = np.convolve(g, k, mode="same") if smooth > 1 else g
    raw_peak = None
    if counts is not None:
        c = np.maximum(np.asarray(counts, float), 1.0)
        sig = g / np.sqrt(c)
        dr = float(r[1] - r[0]) if len(r) > 1 else 1.0
        ahead = max(1, int(round(0.15 * radius / dr)))
        for i in np.flatnonzero((r >= 3.2 * radius) & (r <= 3.75 * radius)):
            if not (g[i] > 1.0 and g[i] >= g[max(0, i - 2) : i + 3].max()):
                continue
            seg = slice(i + 1, min(len(g), i + 1 + ahead))
            if g[seg].size == 0:
                continue
            jmin = i + 1 + int(np.argmin(g[seg]))
            if g[i] - g[jmin] > NSIG * np.hypot(sig[i], sig[jmin]):
                raw_peak = float(r[i])
                break

    def peak(lo, hi, gg):
        sel = (r >= lo * radius) & (r <= hi * radius)
        return float(r[sel][np.argmax(gg[sel])])

    first_local = None
    idx = np.flatnonzero((r >= 3.2 * radius) & (r <= 3.75 * radius))
    for i in idx:
        lo, hi = max(0, i - half_width), min(len(gs), i + half_width + 1)
        if gs[i] >= gs[lo:hi].max() and gs[i] > 1.0:
            first_local = float(r[i])
            break
    arg = peak(3.2, 3.75, gs)
    if raw_peak is not None:
        first_local = raw_peak
    return {
        "first": peak(1.9, 2.3, g),
        "second_a": first_local if first_local is not None else arg,
        "second_a_argmax": arg,
        "second_b": peak(3.8, 4.3, gs),
    }


def relative_density_exact(radius, volume):
    """Sum of sphere volumes / volume."""
    return float(4.0 / 3.0 * np.pi * np.sum(np.asarray(radius, float) ** 3) / volume)


def covered_fraction(pos, radius, box, n_samples: int = 200_000, seed: int = 0):
    """Monte Carlo relative density of a periodic packing: the fraction of
    uniform random points of the box inside at least one sphere (overlaps are
    counted once). Standard error sqrt(f (1 - f) / n_samples)."""
    rng = np.random.default_rng(seed)
    pts = rng.random((n_samples, 3)) * box.lengths
    tree, p = _tree(np.asarray(pos, float), box)
    radius = np.asarray(radius, float)
    k = 8
    dist, idx = tree.query(pts, k=min(k, len(p)))
    dist = np.atleast_2d(dist)
    idx = np.atleast_2d(idx)
    inside = (dist < radius[idx]).any(axis=1)
    f = float(inside.mean())
    return f, float(np.sqrt(f * (1 - f) / n_samples))


def contact_statistics(pos, radius, box, volume=None):
    """Z per particle, its mean and p(Z), the connected fraction and, with
    ``volume``, the relative density: the statistics that need no g(r)."""
    n = len(pos)
    pairs = contact_pairs(pos, radius, box)
    z = coordination(n, pairs)
    out = {
        "n_particles": n,
        "n_contacts": len(pairs),
        "z": z,
        "mean_coordination": float(z.mean()),
        "p_z": p_of_z(z),
        "connected_fraction": connected_fraction(n, pairs),
    }
    if volume is not None:
        out["relative_density"] = relative_density_exact(radius, volume)
    return out


def packing_statistics(pos, radius, box, volume=None, rdf_r_max=None):
    """Relative density, Z, p(Z), connected fraction (:func:`contact_statistics`),
    g(r) (periodic only) and the largest overlap."""
    out = contact_statistics(pos, radius, box, volume)
    if box is not None and np.all(box.periodic):
        r_max = rdf_r_max or min(5.0 * float(np.max(radius)), 0.499 * float(box.lengths.min()))
        out["rdf_r"], out["rdf"], out["rdf_counts"] = rdf(pos, box, r_max=r_max, return_counts=True)
    _, d = pair_distances(pos, box, 2.0 * float(np.max(radius)))
    out["max_overlap"] = float(max(0.0, 2.0 * float(np.max(radius)) - d.min())) if len(d) else 0.0
    return out
