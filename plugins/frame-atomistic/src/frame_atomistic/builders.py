"""Structure builders (ASE for gold) and conversion to a frame System.

* :func:`gold_slab` — Au(100) slab of ``layers`` layers, ``ase.build.fcc100``
  orthogonal, lattice constant a = 4.08 Å (ZJW's own) by default. ASE tags
  layers 1 (top) .. layers (bottom).
* :func:`propane_molecule` — united-atom CH3–CH2–CH3 with r₀ = 0.154 nm and
  φ₀ = 112.4° (end-to-end 2 r₀ sin(φ₀/2) = 0.2563 nm), centred on its CH2.
* :func:`pack_propane` — molecules at a target mass density [kg/m³] in a
  region: centres on a near-cubic grid, random orientations, then
  overlapping molecules are re-oriented until every intermolecular site
  distance (and the distance to ``avoid`` sites, e.g. gold) exceeds
  ``min_distance``; if that fails the density is too high and it raises.
* :func:`propane_gold_slit` — two Au(100) walls (``layers`` each; the
  ``fixed_layers`` farthest from the liquid fixed, the rest thermostatted)
  enclosing propane across a gap b along z, periodic in x and y, with a
  vacuum gap behind the walls larger than every cut-off. ``prewet`` first
  lays one monolayer of flat molecules on each wall.
* :func:`to_system` — a frame System (units ``openmm``: nm, ps, amu,
  kJ/mol) with types CH3, CH2, Au, topology (bonds, angles, molecule index;
  −1 for gold) and groups ``propane``, ``au``, ``au_fixed``,
  ``au_thermostat``.

Interpretation: "the two outermost layers fixed" is read as the two layers
of each wall farthest from the liquid (the back of the wall); the layers
facing the liquid are dynamic and Langevin-thermostatted.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

import frame
from frame import ValidationError

from .forcefield import PROPANE

PROPANE_BOND_NM = PROPANE["bond_r0"]
PROPANE_ANGLE_DEG = PROPANE["angle_theta0_deg"]
PROPANE_MOLAR_MASS = 2 * PROPANE["mass"]["CH3"] + PROPANE["mass"]["CH2"]  # 44.097 g/mol
AMU_KG = 1.66053906660e-27
TYPE_NAMES = ["CH3", "CH2", "Au"]


def molecules_per_nm3(density_kg_m3: float) -> float:
    """Number density of propane molecules [1/nm³] at mass density ρ [kg/m³]."""
    return density_kg_m3 / (PROPANE_MOLAR_MASS * AMU_KG) * 1e-27


def gold_slab(size=(8, 8), layers: int = 4, a: float = 4.08, vacuum: float | None = None):
    """Au(100) slab (ASE Atoms, Å) of ``size`` = (nx, ny) surface cells, orthogonal cell."""
    from ase.build import fcc100

    if layers < 1:
        raise ValidationError(f"gold_slab: layers must be >= 1, got {layers}")
    return fcc100(
        "Au", size=(int(size[0]), int(size[1]), int(layers)), a=a, orthogonal=True, vacuum=vacuum, periodic=True
    )


def random_rotations(n: int, rng) -> np.ndarray:
    """n uniformly random rotation matrices (3, 3) from unit quaternions."""
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    w, x, y, z = q.T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        1,
    )


def propane_molecule(r0: float = PROPANE_BOND_NM, theta0_deg: float = PROPANE_ANGLE_DEG) -> np.ndarray:
    """Body-frame sites (3, 3) [nm]: CH3, CH2, CH3 in the xy plane, CH2 at the origin."""
    h = 0.5 * np.deg2rad(theta0_deg)
    return np.array([[-r0 * np.sin(h), -r0 * np.cos(h), 0.0], [0.0, 0.0, 0.0], [r0 * np.sin(h), -r0 * np.cos(h), 0.0]])


def _min_dist_per_site(x, mol, L, periodic, r):
    """Per site: distance to the nearest site of another molecule (inf if none within r)."""
    from scipy.spatial import cKDTree

    xw = np.where(periodic, np.mod(x, L), x)
    tree = (
        cKDTree(xw, boxsize=np.where(periodic, L, 1e9) if periodic.any() else None) if periodic.any() else cKDTree(xw)
    )
    pairs = tree.query_pairs(r, output_type="ndarray")
    dmin = np.full(len(x), np.inf)
    if len(pairs) == 0:
        return dmin
    d = xw[pairs[:, 0]] - xw[pairs[:, 1]]
    d -= np.where(periodic, L * np.round(d / L), 0.0)
    rr = np.sqrt((d**2).sum(1))
    inter = mol[pairs[:, 0]] != mol[pairs[:, 1]]
    p, rr = pairs[inter], rr[inter]
    np.minimum.at(dmin, p[:, 0], rr)
    np.minimum.at(dmin, p[:, 1], rr)
    return dmin


def pack_propane(
    region_lo,
    region_hi,
    box,
    n_molecules: int | None = None,
    density: float = 650.0,
    avoid=None,
    min_distance: float = 0.3,
    seed: int = 1,
    periodic=(True, True, True),
    max_iter: int = 400,
) -> np.ndarray:
    """Propane sites (3 n, 3) [nm] packed without overlaps in the box region [lo, hi) [nm].

    ``density`` [kg/m³] sets n_molecules = ρ V / M when not given. ``avoid``
    (M, 3) [nm] are sites the propane must keep ``min_distance`` from.
    """
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(region_lo, float), np.asarray(region_hi, float)
    L = np.asarray(box, float)
    per = np.asarray(periodic, bool)
    ext = hi - lo
    if np.any(ext <= 0):
        raise ValidationError(f"pack_propane: empty region {lo.tolist()}..{hi.tolist()}")
    if n_molecules is None:
        n_molecules = int(round(molecules_per_nm3(density) * np.prod(ext)))
    if n_molecules < 1:
        raise ValidationError("pack_propane: region holds no molecule at this density")
    # centres on an fcc lattice (largest nearest-neighbour distance at this density), random subset used
    a = (4 * np.prod(ext) / n_molecules) ** (1 / 3)
    base = np.floor(ext / a).astype(int)
    best, counts = -1.0, None
    for dx in range(-1, 3):  # cell counts with the largest fcc nearest-neighbour distance
        for dy in range(-1, 3):
            for dz in range(-1, 3):
                c = np.maximum(1, base + np.array([dx, dy, dz]))
                if 4 * np.prod(c) < n_molecules:
                    continue
                sp_ = ext / c
                nn = min(np.hypot(sp_[0], sp_[1]), np.hypot(sp_[0], sp_[2]), np.hypot(sp_[1], sp_[2])) / 2
                if nn > best + 1e-12:
                    best, counts = nn, c
    sp = ext / counts
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]]) + 0.25
    g = np.stack(np.meshgrid(*[np.arange(c) for c in counts], indexing="ij"), -1).reshape(-1, 1, 3)
    centres = lo + ((g + basis[None]) * sp).reshape(-1, 3)
    centres = centres[rng.permutation(len(centres))[:n_molecules]]
    body = propane_molecule()
    body = body - body.mean(0)
    jitter = 0.03 * sp.min()
    nav = 0 if avoid is None else len(avoid)

    def place(idx, c, rot):
        return c[idx, None, :] + np.einsum("mab,sb->msa", rot[idx], body)

    rot = random_rotations(n_molecules, rng)
    sites = place(np.arange(n_molecules), centres, rot).reshape(-1, 3)
    mol = np.repeat(np.arange(n_molecules), 3)
    all_mol = np.concatenate([mol, -1 - np.arange(nav)]) if nav else mol
    for _it in range(max_iter):
        x = sites if not nav else np.vstack([sites, np.asarray(avoid, float)])
        dmin = _min_dist_per_site(x, all_mol, L, per, min_distance)[: 3 * n_molecules]
        bad = np.unique(mol[dmin < min_distance])
        if len(bad) == 0:
            return sites
        rot[bad] = random_rotations(len(bad), rng)
        centres[bad] = np.clip(centres[bad] + rng.uniform(-jitter, jitter, (len(bad), 3)), lo + 0.13, hi - 0.13)
        sites.reshape(n_molecules, 3, 3)[bad] = place(bad, centres, rot)
    raise ValidationError(
        f"pack_propane: {len(bad)} of {n_molecules} molecules still closer than min_distance={min_distance} nm "
        f"after {max_iter} re-orientations: the density is too high for this spacing; lower the density or "
        "min_distance and minimise the energy before dynamics"
    )


def flat_monolayer(
    x_range, Ly: float, z_surface: float, side: int, density: float, rng, distance: float = 0.37
) -> np.ndarray:
    """Flat propane molecules (n, 3, 3) [nm] on a square grid over x in ``x_range`` and
    y in [0, Ly), their plane ``distance`` [nm] (the Au–CH minimum, 2^(1/6) σ) from
    the surface atoms at ``z_surface`` on the ``side`` (+1: above, -1: below), at
    ``density`` [molecules/nm²], random in-plane orientations."""
    body = propane_molecule() - propane_molecule().mean(0)
    x0, x1 = float(x_range[0]), float(x_range[1])
    n = max(1, int(round(density * (x1 - x0) * Ly)))
    nx = max(1, int(round(np.sqrt(n * (x1 - x0) / Ly))))
    ny = int(np.ceil(n / nx))
    g = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij"), -1).reshape(-1, 2)[:n]
    c = np.column_stack(
        [x0 + (g[:, 0] + 0.5) * (x1 - x0) / nx, (g[:, 1] + 0.5) * Ly / ny, np.full(len(g), z_surface + side * distance)]
    )
    ang = rng.uniform(0, 2 * np.pi, len(g))
    R = np.zeros((len(g), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = np.cos(ang), -np.sin(ang), np.sin(ang), np.cos(ang), 1
    return c[:, None, :] + np.einsum("mab,sb->msa", R, body)


@dataclass
class Assembly:
    """A built configuration: gold positions [nm] with layer index, propane sites [nm], box [nm]."""

    box: np.ndarray
    gold: np.ndarray  # (M, 3) nm
    gold_layer: np.ndarray  # (M,) 0 = layer farthest from the liquid ... layers-1 facing it
    gold_fixed: np.ndarray  # (M,) bool
    propane: np.ndarray  # (3 n, 3) nm
    info: dict
    #: extra site groups, indices into ``propane`` (e.g. reservoir, monolayer, propane_fixed)
    groups: dict = field(default_factory=dict)


def propane_gold_slit(
    size=(8, 8),
    b: float = 4.0,
    layers: int = 4,
    fixed_layers: int = 2,
    a: float = 4.08,
    density: float = 650.0,
    prewet: bool = False,
    monolayer_density: float = 2.2,
    back_vacuum: float = 1.2,
    seed: int = 1,
    min_distance: float = 0.25,
) -> Assembly:
    """Two Au(100) walls with a propane-filled gap of width ``b`` [nm] along z.

    The liquid region starts 0.30 nm from each wall's surface atoms; the
    number of molecules is ``density`` [kg/m³] times that volume. With
    ``prewet``, ``monolayer_density`` [molecules/nm²] flat molecules are laid at
    0.37 nm (the Au–CH minimum, 2^(1/6) σ) from each surface first.
    """
    slab = gold_slab(size, layers, a)
    x = slab.positions / 10.0
    Lx, Ly = np.diag(slab.cell.array)[:2] / 10.0
    dz = a / 20.0  # layer spacing [nm]
    tags = slab.get_tags()  # 1 = top ... layers = bottom
    x[:, 2] -= x[:, 2].min()
    thick = (layers - 1) * dz
    z0 = back_vacuum / 2
    # bottom wall: back (fixed) at low z, surface at z0 + thick
    bot = x.copy()
    bot[:, 2] += z0
    bot_layer = layers - tags  # top tag (1) faces the liquid -> layer index layers-1
    surf_bot = z0 + thick
    surf_top = surf_bot + b
    top = x.copy()
    top[:, 2] = surf_top + (thick - x[:, 2])  # mirrored: surface at surf_top
    top_layer = bot_layer.copy()
    Lz = surf_top + thick + back_vacuum / 2
    box = np.array([Lx, Ly, Lz])
    gold = np.vstack([bot, top])
    layer = np.concatenate([bot_layer, top_layer])
    fixed = layer < fixed_layers
    rng_seed = seed
    pieces = []
    info = {"b": b, "surface_z": (surf_bot, surf_top), "layer_spacing_gold": dz, "prewet": prewet}
    if prewet:
        rng = np.random.default_rng(seed + 7)
        for zs, sgn in ((surf_bot, 1), (surf_top, -1)):
            pieces.append(flat_monolayer((0.0, Lx), Ly, zs, sgn, monolayer_density, rng).reshape(-1, 3))
        info["n_monolayer"] = sum(len(q) for q in pieces) // 3
    gap = 0.30 + (0.45 if prewet else 0.0)
    lo = np.array([0.0, 0.0, surf_bot + gap])
    hi = np.array([Lx, Ly, surf_top - gap])
    avoid = np.vstack([gold] + pieces)
    bulk = pack_propane(lo, hi, box, density=density, avoid=avoid, min_distance=min_distance, seed=rng_seed)
    prop = np.vstack(pieces + [bulk]) if pieces else bulk
    info["n_molecules"] = len(prop) // 3
    return Assembly(box, gold, layer, fixed, prop, info)


#: closest approach of the first adsorbed propane layer to the Au surface plane [nm] and the
#: layer thickness: a slit needs room for one such layer on each wall and liquid between them
FIRST_LAYER_NM = 0.37
LAYER_THICKNESS_NM = 0.45


def propane_gold_filling(
    cells_y: int = 8,
    b: float = 4.0,
    slit_length: float = 8.0,
    reservoir_length: float = 6.0,
    reservoir_height: float | None = None,
    layers: int = 4,
    fixed_layers: int = 2,
    a: float = 4.08,
    density: float = 615.0,
    prewet: bool = False,
    monolayer_density: float = 2.2,
    fixed_end: float = 3.5,
    vacuum: float = 2.0,
    seed: int = 1,
    min_distance: float = 0.25,
) -> Assembly:
    """Slit + reservoir of the capillary filling (spec/atomistic.md section 5), closed-slit start.

    Axes: x along the slit (the filling direction; non-periodic in the model, a
    vacuum of ``vacuum`` [nm] at both ends of the periodic box, more than every
    cut-off), y periodic (``cells_y`` Au(100) cells, a/√2 each), z across the
    gap (periodic: the reservoir spans the whole height). Two Au(100) walls of
    ``layers`` layers (the ``fixed_layers`` farthest from the gap fixed) face
    each other across ``b`` [nm] (surface atom planes) for x in [0, L_s), L_s =
    ``slit_length`` rounded to whole cells. The reservoir is a propane block at
    ``density`` [kg/m³] over x in [-``reservoir_length``, -0.3) and the whole
    height ``reservoir_height`` (default: b + both walls + a, so that the walls'
    back layers meet one lattice constant apart through the periodic boundary
    and form one plate: no second channel behind them), pressed against
    the slit's entrance plane x = 0, which it does not cross: the slit is empty
    (dry) or holds one flat monolayer per wall (``prewet``), whose molecules
    within ``fixed_end`` [nm] of the far end x = L_s are fixed.

    ``info`` holds the geometry (entrance x, far end, surfaces, z centre, the
    reservoir's volume) and ``groups`` the site groups reservoir, monolayer,
    propane_fixed. Refused: a slit narrower than the first adsorbed layers
    plus liquid between them; a reservoir holding less liquid than the slit takes.
    """
    need = 2 * (FIRST_LAYER_NM + LAYER_THICKNESS_NM) + (2 * LAYER_THICKNESS_NM if prewet else 0.0)
    if b < need:
        raise ValidationError(
            f"slit width b = {b} nm is narrower than the first adsorbed layers and a liquid "
            f"between them ({need:.2f} nm{' with the pre-wetting monolayers' if prewet else ''})"
        )
    if fixed_end < 0 or (prewet and fixed_end >= slit_length):
        raise ValidationError(f"fixed_end = {fixed_end} nm must lie in [0, slit_length = {slit_length} nm)")
    cell = a / 10.0 / np.sqrt(2.0)  # Au(100) surface cell [nm]
    nx = max(1, int(round(slit_length / cell)))
    slab = gold_slab((nx, cells_y), layers, a)
    xg = slab.positions / 10.0
    Ls, Ly = np.diag(slab.cell.array)[:2] / 10.0
    tags = slab.get_tags()
    xg[:, 2] -= xg[:, 2].min()
    thick = (layers - 1) * a / 20.0
    plate = a / 10.0  # back layers one lattice constant apart: one fcc plate
    H = b + 2 * thick + plate if reservoir_height is None else float(reservoir_height)
    gap = H - (b + 2 * thick)
    if gap < plate - 1e-9:
        raise ValidationError(
            f"reservoir_height = {H} nm must exceed the slit assembly (b + walls = "
            f"{b + 2 * thick:.3f} nm) by at least a = {plate:.3f} nm (the walls' back layers "
            f"meet through the periodic boundary)"
        )
    if gap >= 2 * FIRST_LAYER_NM:
        raise ValidationError(
            f"reservoir_height = {H} nm leaves a {gap:.2f} nm channel behind the walls (through "
            f"the periodic boundary in z) that the liquid would fill besides the slit: keep "
            f"it below {2 * FIRST_LAYER_NM:.2f} nm (default: a = {plate:.3f} nm, one plate)"
        )
    zc = H / 2
    s_bot, s_top = zc - b / 2, zc + b / 2
    bot = xg.copy()
    bot[:, 2] = s_bot - thick + xg[:, 2]  # surface (top tag) at s_bot
    top = xg.copy()
    top[:, 2] = s_top + thick - xg[:, 2]  # mirrored: surface at s_top
    layer = np.concatenate([layers - tags, layers - tags])  # layers-1 faces the gap
    x_lo = -float(reservoir_length)
    shift = vacuum - x_lo  # box coordinates: x + shift
    Lx = shift + Ls + vacuum
    gold = np.vstack([bot, top])
    gold[:, 0] += shift
    box = np.array([Lx, Ly, H])
    fixed = layer < fixed_layers
    slit_volume = Ls * Ly * b
    res_volume = (reservoir_length - 0.3) * Ly * H
    if res_volume < 1.1 * slit_volume:
        raise ValidationError(
            f"the reservoir ({res_volume:.1f} nm³) is too small to feed the rise into the slit "
            f"({slit_volume:.1f} nm³): make reservoir_length at least "
            f"{1.1 * slit_volume / (Ly * H) + 0.3:.1f} nm"
        )
    rng = np.random.default_rng(seed + 7)
    mono = []
    if prewet:
        for zs, sgn in ((s_bot, 1), (s_top, -1)):
            mono.append(flat_monolayer((shift, shift + Ls), Ly, zs, sgn, monolayer_density, rng))
    mono = np.concatenate(mono) if mono else np.zeros((0, 3, 3))
    lo = np.array([shift + x_lo, 0.0, 0.0])
    hi = np.array([shift - 0.3, Ly, H])
    res = pack_propane(
        lo,
        hi,
        box,
        density=density,
        avoid=np.vstack([gold, mono.reshape(-1, 3)]),
        min_distance=min_distance,
        seed=seed,
        periodic=(False, True, True),
    )
    prop = np.vstack([mono.reshape(-1, 3), res])
    n_mono, n_res = len(mono), len(res) // 3
    mol_fixed = np.zeros(n_mono + n_res, bool)
    if prewet:
        mol_fixed[:n_mono] = mono[:, 1, 0] > shift + Ls - fixed_end
    sites = np.arange(3 * (n_mono + n_res))
    groups = {
        "monolayer": sites[: 3 * n_mono],
        "reservoir": sites[3 * n_mono :],
        "propane_fixed": sites[np.repeat(mol_fixed, 3)],
    }
    info = {
        "b": b,
        "slit_length": float(Ls),
        "entrance_x": float(shift),
        "far_end_x": float(shift + Ls),
        "surface_z": (float(s_bot), float(s_top)),
        "z_centre": float(zc),
        "wall_thickness": float(thick),
        "reservoir_x": (float(shift + x_lo), float(shift - 0.3)),
        "reservoir_height": float(H),
        "reservoir_volume": float(res_volume),
        "slit_volume": float(slit_volume),
        "prewet": prewet,
        "n_monolayer": int(n_mono),
        "n_fixed_molecules": int(mol_fixed.sum()),
        "n_reservoir": int(n_res),
        "n_molecules": int(n_mono + n_res),
        "density": density,
        "fixed_end": fixed_end,
    }
    return Assembly(box, gold, layer, fixed, prop, info, groups)


def propane_gold_slug(
    cells_y: int = 8,
    b: float = 4.0,
    wall_length: float = 14.0,
    slug_length: float = 8.0,
    layers: int = 4,
    fixed_layers: int = 2,
    a: float = 4.08,
    density: float = 650.0,
    prewet: bool = False,
    monolayer_density: float = 2.2,
    fixed_length: float = 3.5,
    seed: int = 1,
    min_distance: float = 0.25,
) -> Assembly:
    """A propane slug between two long Au(100) walls (spec/atomistic.md section 6).

    Axes: x along the walls, periodic (the walls are ``wall_length`` [nm] rounded to
    whole a/√2 cells and continue through the boundary: walls without ends), y
    periodic (``cells_y`` cells), z across the gap, periodic with the walls' back
    layers one lattice constant apart (one plate, as in
    :func:`propane_gold_filling`). The slug fills the gap of width ``b`` (surface
    atom planes) over ``slug_length`` centred at x = L_x/2, packed at ``density``
    [kg/m³] from 0.30 nm off each surface (0.75 nm with the monolayers); the rest of the gap is empty (dry) or, with ``prewet``, the whole of
    both walls carries one flat monolayer (``monolayer_density`` molecules/nm²), of
    which the molecules within ``fixed_length``/2 of x = 0 (the middle of the dry
    stretch, opposite the slug) are held — the monolayer is anchored, as the
    thesis anchors it at the slit's end.

    ``info``: b, surface_z, z_centre, slug_x (its initial ends), wall_length, Ly.
    ``groups``: slug, monolayer, propane_fixed (indices into the propane sites).
    Refused: a gap narrower than the first adsorbed layers plus liquid between
    them; a dry stretch shorter than 2 nm + the cut-off (the slug's two menisci
    would feel each other through the periodic boundary).
    """
    need = 2 * (FIRST_LAYER_NM + LAYER_THICKNESS_NM) + (2 * LAYER_THICKNESS_NM if prewet else 0.0)
    if b < need:
        raise ValidationError(
            f"slit width b = {b} nm is narrower than the first adsorbed layers and a liquid "
            f"between them ({need:.2f} nm{' with the pre-wetting monolayers' if prewet else ''})"
        )
    cell = a / 10.0 / np.sqrt(2.0)
    nx = max(1, int(round(wall_length / cell)))
    Lx = nx * cell
    if Lx - slug_length < 3.0:
        raise ValidationError(
            f"wall_length = {Lx:.2f} nm leaves {Lx - slug_length:.2f} nm of dry wall beside a "
            f"{slug_length} nm slug: at least 3 nm are needed so that its two menisci do not "
            f"interact through the periodic boundary"
        )
    if prewet and not 0 <= fixed_length < Lx - slug_length - 1.0:
        raise ValidationError(
            f"fixed_length = {fixed_length} nm must lie in [0, {Lx - slug_length - 1.0:.1f}) nm "
            f"(the dry stretch beside the slug, less 1 nm)"
        )
    slab = gold_slab((nx, cells_y), layers, a)
    xg = slab.positions / 10.0
    Ly = float(np.diag(slab.cell.array)[1] / 10.0)
    tags = slab.get_tags()
    xg[:, 2] -= xg[:, 2].min()
    thick = (layers - 1) * a / 20.0
    H = b + 2 * thick + a / 10.0
    zc = H / 2
    s_bot, s_top = zc - b / 2, zc + b / 2
    bot = xg.copy()
    bot[:, 2] = s_bot - thick + xg[:, 2]
    top = xg.copy()
    top[:, 2] = s_top + thick - xg[:, 2]
    layer = np.concatenate([layers - tags, layers - tags])
    gold = np.vstack([bot, top])
    box = np.array([Lx, Ly, H])
    rng = np.random.default_rng(seed + 11)
    mono = []
    if prewet:
        for zs, sgn in ((s_bot, 1), (s_top, -1)):
            mono.append(flat_monolayer((0.0, Lx), Ly, zs, sgn, monolayer_density, rng))
    mono = np.concatenate(mono) if mono else np.zeros((0, 3, 3))
    x0, x1 = 0.5 * (Lx - slug_length), 0.5 * (Lx + slug_length)
    gap = 0.30 + (0.45 if prewet else 0.0)
    slug = pack_propane(
        np.array([x0, 0.0, s_bot + gap]),
        np.array([x1, Ly, s_top - gap]),
        box,
        density=density,
        avoid=np.vstack([gold, mono.reshape(-1, 3)]),
        min_distance=min_distance,
        seed=seed,
        periodic=(False, True, False),
    )
    prop = np.vstack([mono.reshape(-1, 3), slug])
    n_mono, n_slug = len(mono), len(slug) // 3
    mol_fixed = np.zeros(n_mono + n_slug, bool)
    if prewet:
        xm = np.mod(mono[:, 1, 0] + 0.5 * Lx, Lx) - 0.5 * Lx  # distance from x = 0 through the boundary
        mol_fixed[:n_mono] = np.abs(xm) < 0.5 * fixed_length
    sites = np.arange(3 * (n_mono + n_slug))
    groups = {
        "monolayer": sites[: 3 * n_mono],
        "slug": sites[3 * n_mono :],
        "propane_fixed": sites[np.repeat(mol_fixed, 3)],
    }
    info = {
        "b": b,
        "surface_z": (float(s_bot), float(s_top)),
        "z_centre": float(zc),
        "slug_x": (float(x0), float(x1)),
        "wall_length": float(Lx),
        "Ly": Ly,
        "wall_thickness": float(thick),
        "prewet": prewet,
        "n_monolayer": int(n_mono),
        "n_fixed_molecules": int(mol_fixed.sum()),
        "n_slug": int(n_slug),
        "density": density,
        "fixed_length": fixed_length,
    }
    return Assembly(box, gold, layer, layer < fixed_layers, prop, info, groups)


# ------------------------------------------------------------------ counts
# The particle counts of the builders above from their arguments alone (nothing is built):
# what the scenes' memory estimates (frame.memory) start from. Each follows its builder's
# geometry: Au(100) slabs of nx x ny cells x layers (one atom per a/√2 cell per layer), two
# walls; propane packed at ``density`` in the builder's region (3 sites a molecule);
# monolayers of max(1, round(monolayer_density x area)) molecules per wall.


def au_cell_nm(a: float = 4.08) -> float:
    """Edge of the Au(100) surface cell, a/√2 [nm] (``a`` in Å)."""
    return a / 10.0 / np.sqrt(2.0)


def _propane_sites(volume_nm3: float, density: float) -> int:
    """Sites of the molecules :func:`pack_propane` places in ``volume_nm3`` at ``density`` [kg/m³]."""
    return 3 * int(round(molecules_per_nm3(density) * volume_nm3))


def _monolayer_sites(area_nm2: float, prewet: bool, monolayer_density: float) -> int:
    """Sites of the two flat monolayers (one per wall) of :func:`flat_monolayer`."""
    return 2 * 3 * max(1, int(round(monolayer_density * area_nm2))) if prewet else 0


def slit_counts(size=(8, 8), b=4.0, layers=4, density=650.0, prewet=False, monolayer_density=2.2, a=4.08) -> dict:
    """{"gold", "propane"} particles of :func:`propane_gold_slit` with these arguments."""
    cell = au_cell_nm(a)
    Lx, Ly = size[0] * cell, size[1] * cell
    gap = 0.30 + (0.45 if prewet else 0.0)
    sites = _propane_sites(Lx * Ly * (b - 2 * gap), density) + _monolayer_sites(Lx * Ly, prewet, monolayer_density)
    return {"gold": 2 * int(size[0]) * int(size[1]) * int(layers), "propane": sites}


def filling_counts(
    cells_y=8,
    b=4.0,
    slit_length=8.0,
    reservoir_length=6.0,
    layers=4,
    density=615.0,
    prewet=False,
    monolayer_density=2.2,
    a=4.08,
) -> dict:
    """{"gold", "propane"} particles of :func:`propane_gold_filling` (default reservoir height)."""
    cell = au_cell_nm(a)
    nx = max(1, int(round(slit_length / cell)))
    Ls, Ly = nx * cell, cells_y * cell
    H = b + 2 * (layers - 1) * a / 20.0 + a / 10.0
    sites = _propane_sites((reservoir_length - 0.3) * Ly * H, density)
    sites += _monolayer_sites(Ls * Ly, prewet, monolayer_density)
    return {"gold": 2 * nx * int(cells_y) * int(layers), "propane": sites}


def slug_counts(
    cells_y=8,
    b=4.0,
    wall_length=14.0,
    slug_length=8.0,
    layers=4,
    density=650.0,
    prewet=False,
    monolayer_density=2.2,
    a=4.08,
) -> dict:
    """{"gold", "propane"} particles of :func:`propane_gold_slug` with these arguments."""
    cell = au_cell_nm(a)
    nx = max(1, int(round(wall_length / cell)))
    Lx, Ly = nx * cell, cells_y * cell
    gap = 0.30 + (0.45 if prewet else 0.0)
    sites = _propane_sites(slug_length * Ly * (b - 2 * gap), density)
    sites += _monolayer_sites(Lx * Ly, prewet, monolayer_density)
    return {"gold": 2 * nx * int(cells_y) * int(layers), "propane": sites}


def to_system(
    gold=None,
    propane=None,
    box=None,
    gold_fixed=None,
    gold_layer=None,
    thermostat_layers=None,
    temperature: float | None = None,
    seed: int = 1,
    propane_groups: dict | None = None,
) -> frame.System:
    """A frame System (units ``openmm``) of gold and/or propane.

    ``gold``: ASE Atoms (Å; the slab's cell is the box unless ``box`` is given,
    ASE layer tags give the layers, tag 1 = top) or an (M, 3) array [nm];
    or an :class:`Assembly` as first argument. ``propane``: (3 n, 3) sites [nm]
    in CH3, CH2, CH3 order. ``gold_fixed``: bool mask of fixed gold atoms
    (default none). ``propane_groups``: extra groups of propane sites (indices
    into ``propane``); ``propane_fixed`` among them is held, and ``held`` is
    then au_fixed ∪ propane_fixed. ``temperature`` [K]: Maxwell–Boltzmann
    velocities of all non-held particles.
    """
    if isinstance(gold, Assembly):
        asm = gold
        return to_system(
            asm.gold,
            asm.propane,
            asm.box,
            asm.gold_fixed,
            asm.gold_layer,
            temperature=temperature,
            seed=seed,
            propane_groups=asm.groups,
        )
    if gold is not None and hasattr(gold, "get_positions"):
        atoms = gold
        if box is None:
            box = np.diag(atoms.cell.array) / 10.0
        gpos = atoms.get_positions() / 10.0
        if gold_layer is None:
            tags = atoms.get_tags()
            gold_layer = tags.max() - tags if tags.any() else np.zeros(len(atoms), int)
    else:
        gpos = np.zeros((0, 3)) if gold is None else np.asarray(gold, float).reshape(-1, 3)
    ppos = np.zeros((0, 3)) if propane is None else np.asarray(propane, float).reshape(-1, 3)
    if len(ppos) % 3:
        raise ValidationError("to_system: propane sites must come in molecules of 3 (CH3, CH2, CH3)")
    if box is None:
        raise ValidationError("to_system: give the box [nm]")
    n_mol, ng = len(ppos) // 3, len(gpos)
    pos = np.vstack([ppos, gpos])
    names = (["CH3", "CH2"] if n_mol else []) + (["Au"] if ng else [])
    types = np.concatenate([np.tile([0, 1, 0], n_mol), np.full(ng, len(names) - 1)]).astype(int)
    m = PROPANE["mass"]
    masses = np.concatenate([np.tile([m["CH3"], m["CH2"], m["CH3"]], n_mol), np.full(ng, 196.96654)])
    base = 3 * np.arange(n_mol)
    bonds = (
        np.concatenate([np.stack([base, base + 1], 1), np.stack([base + 1, base + 2], 1)])
        if n_mol
        else np.zeros((0, 2), int)
    )
    angles = np.stack([base, base + 1, base + 2], 1) if n_mol else np.zeros((0, 3), int)
    molecules = np.concatenate([np.repeat(np.arange(n_mol), 3), np.full(ng, -1)])
    topo = frame.Topology(bonds=bonds, angles=angles, molecules=molecules)
    gidx = 3 * n_mol + np.arange(ng)
    fixed = np.zeros(ng, bool) if gold_fixed is None else np.asarray(gold_fixed, bool)
    groups = {"propane": np.arange(3 * n_mol), "au": gidx, "au_fixed": gidx[fixed], "au_thermostat": gidx[~fixed]}
    for k, idx in (propane_groups or {}).items():
        idx = np.asarray(idx, int)
        if len(idx) and (idx.min() < 0 or idx.max() >= 3 * n_mol):
            raise ValidationError(f"to_system: propane group {k!r} indexes beyond the {3 * n_mol} propane sites")
        groups[k] = idx
    held = np.union1d(gidx[fixed], groups.get("propane_fixed", np.zeros(0, int))).astype(int)
    if "propane_fixed" in groups:
        groups["held"] = held
    b = frame.Box(np.asarray(box, float), [True, True, True])
    wrapped, images = b.wrap(pos)
    vel = np.zeros_like(pos)
    if temperature:
        kT = frame.units.BOLTZMANN_KJ_PER_MOL_K * temperature
        movable = np.ones(len(pos), bool)
        movable[held] = False
        vel[movable] = frame.maxwell_boltzmann(masses[movable], kT, seed)
    arrays = {}
    if gold_layer is not None and ng:
        arrays["gold_layer"] = np.concatenate([np.full(3 * n_mol, -1.0), np.asarray(gold_layer, float)])
    s = frame.System(
        wrapped,
        b,
        velocities=vel,
        masses=masses,
        types=types,
        type_names=names,
        groups=groups,
        topology=topo,
        arrays=arrays,
        units="openmm",
        images=images,
    )
    return s
