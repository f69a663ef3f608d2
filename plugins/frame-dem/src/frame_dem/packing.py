"""Random packing generator (thesis 3.1), three dynamic steps, lengths in units of R:

1. ``fcc_fill``: N = f V / (4/3 pi R^3) particles on randomly chosen sites of
   the box's fcc lattice; diameters halved (R' = R/2); Brownian dynamics
   (``dem_overdamped`` with kT > 0) under the repulsion (3.1)
   ``phi = eps / (4 (r - 2R' + Delta)^4)``: a gas that forgets the lattice.
2. ``grow``: radii grow back to R by ``ds`` per step, without random forces,
   each step followed by one relaxation step of the overdamped integrator
   (in the stiff limit a damped Newton step). If a pair comes closer than
   allowed (gap r - 2R' below ``-overlap_tolerance``), the run stops,
   returns to the coordinates saved at the last checkpoint (every
   ``save_every`` steps), steps the radius back by ``backoff`` times the
   growth since then, and continues with half the time step and half the
   radius increment per step (the radius keeps growing at the same rate per
   unit time, integrated more finely). The dynamics is damped MD
   (``dem_damped``, velocities from kT0, displacement cap) or overdamped.
3. ``form_contacts``: the contact potential (3.2), Theta = 2.0007,
   Delta = 0.001; a contact is r < 2.001 R. Periodic or not. Two methods
   (``method``): ``damped`` (damped dynamics with a displacement cap and
   quenches) or ``fire`` (the FIRE minimiser ``dem_fire`` on the energy of
   (3.2), same cap, one frame.Simulation with checkpoints).

``cut_out`` cuts a sphere, cylinder or gear out of a periodic block; a short
repeat of step 3 (non-periodic) then bonds its surface.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from frame import Box, ForceField, Simulation, SimulationError, System, Term, ValidationError, make_backend

from .integrators import Damped, Fire, Growth, Overdamped
from .terms import DELTA, THETA

RANDOM_CLOSE = 0.64
FCC = np.pi / (3.0 * np.sqrt(2.0))


@dataclass
class PackingLog:
    """What the generator did (counts, time steps, wall times per step)."""

    steps: dict = field(default_factory=dict)
    backoffs: int = 0
    final_ds: float = 0.0
    final_dt: float = 0.0
    wall: dict = field(default_factory=dict)


def fcc_fill(n_particles: int, relative_density: float, seed: int = 0, radius: float = 1.0):
    """Step 1a: N particles on random sites of a cubic box's fcc lattice.

    Box edge L = (N 4/3 pi R^3 / f)^(1/3) [R]; lattice of n^3 cells with the
    smallest n such that 4 n^3 >= N. Returns (positions (N,3), L)."""
    if not (0 < relative_density <= RANDOM_CLOSE + 1e-12):
        raise ValidationError(f"relative_density must be in (0, {RANDOM_CLOSE}], got {relative_density}")
    n = int(n_particles)
    L = (n * 4.0 / 3.0 * np.pi * radius**3 / relative_density) ** (1.0 / 3.0)
    nc = int(np.ceil((n / 4.0) ** (1.0 / 3.0) - 1e-9))
    a = L / nc
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]]) + 0.25
    g = np.stack(np.meshgrid(np.arange(nc), np.arange(nc), np.arange(nc), indexing="ij"), -1).reshape(-1, 1, 3)
    sites = ((g + basis[None]) * a).reshape(-1, 3)
    rng = np.random.default_rng(seed)
    pick = np.sort(rng.choice(len(sites), size=n, replace=False))
    spacing = a / np.sqrt(2.0)
    if spacing <= radius + DELTA:
        raise ValidationError("fcc fill: lattice too dense for halved diameters")
    return sites[pick].copy(), L


def _backend(backend, skin):
    """The backend asked for (a name, class or instance; None: numba), with this
    stage's Verlet ``skin`` where the backend takes one and was built here."""
    return make_backend(backend, prefer={"skin": skin})


def _run(system, ff, integ, backend, n_steps):
    sim = Simulation(system, ff, integ, backend=backend)
    sim.run(n_steps)
    return sim


def shake(pos, L, n_steps=500, dt=0.005, kT=1.0, epsilon=1.0, seed=0, backend=None, radius=0.5):
    """Step 1b: Brownian gas of spheres of radius R' = ``radius`` under (3.1)."""
    n = len(pos)
    system = System(pos, Box([L, L, L]), arrays={"radius": np.full(n, radius)}, units="dem")
    ff = ForceField([Term("dem_repulsion", params={"epsilon": epsilon, "gap_cut": 1.0 * radius})])
    sim = _run(system, ff, Overdamped(dt=dt, kT=kT, seed=seed), _backend(backend, 0.3), n_steps)
    return sim.engine.positions.copy()


def grow(
    pos,
    L,
    radius=1.0,
    start_radius=0.5,
    ds=1e-4,
    dt=1e-3,
    epsilon=1.0,
    gap_cut=0.5,
    overlap_tolerance=0.0,
    save_every=20,
    backoff=0.5,
    min_ds=1e-8,
    max_steps=2_000_000,
    periodic=True,
    backend=None,
    log=None,
    dynamics="damped",
    gamma=1.0,
    kT0=1.0,
    seed=0,
):
    """Step 2: grow the radii from ``start_radius`` to ``radius`` (see module doc).

    Returns positions with all radii = ``radius`` and every gap r - 2R >=
    -overlap_tolerance (guaranteed: checked after every step)."""
    n = len(pos)
    system = System(pos, Box([L, L, L], [periodic] * 3), arrays={"radius": np.full(n, start_radius)}, units="dem")
    ff = ForceField([Term("dem_repulsion", params={"epsilon": epsilon, "gap_cut": gap_cut, "max_radius": radius})])
    if dynamics != "overdamped":
        from frame import maxwell_boltzmann

        system.velocities = maxwell_boltzmann(np.ones(n), kT0, seed)
    integ = Growth(
        dt=dt,
        dynamics="overdamped" if dynamics == "overdamped" else "damped",
        gamma=1.0 if dynamics == "overdamped" else gamma,
        radius=radius,
        start_radius=start_radius,
        ds=ds,
        overlap_tolerance=overlap_tolerance,
        save_every=save_every,
        backoff=backoff,
        min_ds=min_ds,
        max_steps=max_steps,
        relax_steps=max(10, save_every),  # relax at the final radius until the gaps have settled
    )
    sim = Simulation(system, ff, integ, backend=_backend(backend, 0.2), label="packing grow")
    growth = sim.engine.providers("radius_growth")[0]
    # one step a block: the criterion sees every state (a resumed run stops at the same step)
    sim.run_until(lambda _sim: growth.done, max_steps=_growth_step_bound(integ), every=1)
    if not growth.done:
        raise SimulationError(
            f"packing growth did not finish in {sim.steps_done} steps", step=sim.step, quantity="radius"
        )
    if log is not None:
        log.steps["grow"] = growth.steps
        log.backoffs += growth.backoffs
        log.final_ds = growth.ds
        log.final_dt = growth.dt
    if float(growth.gap_term.min_gap.min()) < DELTA - overlap_tolerance:
        raise SimulationError(
            "packing growth ended with an overlap beyond the tolerance", step=sim.step, quantity="overlap"
        )
    return sim.engine.positions.copy()


def _growth_step_bound(integ) -> int:
    """Most engine steps of a growth run: growth steps, relaxation, and one step
    per back-off (each halves ds; below ``min_ds`` the run stops with an error)."""
    backoffs = int(np.ceil(np.log2(max(integ.ds / integ.min_ds, 1.0)))) + 1
    return int(integ.max_steps) + 1 + int(integ.relax_steps) + backoffs


def z_converged(history, tolerance: float) -> bool:
    """Convergence criterion of step 3: the mean coordination of the last two
    checks differs by at most ``tolerance`` (absolute, contacts per particle).
    ``history``: the Z values in order. With the geometric checks of
    :func:`form_contacts` (each after twice the steps of the one before) this
    is the change of Z per doubling of the contact-formation time, which a
    series still creeping up logarithmically (Z = a + b ln t) never passes
    while b ln 2 > tolerance, and a plateau soon does."""
    if not tolerance > 0:
        raise ValidationError(f"contact-formation tolerance must be > 0, got {tolerance}")
    return len(history) >= 2 and abs(history[-1] - history[-2]) <= tolerance


@dataclass
class ContactHistory:
    """Z after each quenched check of step 3: ``steps`` (phase-A steps done
    before the check), ``z`` (mean coordination, contacts r < 2.001 R),
    ``connected`` (largest contact cluster / N); ``converged``: the criterion
    was met (False: the cap ended step 3)."""

    steps: list = field(default_factory=list)
    z: list = field(default_factory=list)
    connected: list = field(default_factory=list)
    converged: bool | None = None
    #: max |F_i| [eps/R] at each check (``fire`` only)
    max_force: list = field(default_factory=list)
    #: called as ``report(history)`` after each check (progress display)
    report: object = None


def form_contacts(
    pos,
    box,
    radius,
    n_steps=10000,
    dt=1e-3,
    gamma=1.0,
    epsilon=1.0,
    theta=THETA,
    r_cut=3.0,
    n_quench=500,
    dt_quench=2e-5,
    gamma_quench=5000.0,
    max_steps=40000,
    check_every=5000,
    target_connected=0.99,
    tolerance=None,
    backend=None,
    log=None,
    history=None,
    cap=0.25,
    method="damped",
    force_tolerance=1.0,
    dt_fire=1e-5,
    dt_max=1e-3,
    mass_scaling=0.0,
):
    """Step 3: contact formation under (3.2); ``method`` ``damped`` (below) or
    ``fire`` (:func:`_fire_contacts`: FIRE on the energy of (3.2), checks after
    ``n_steps``, 2 ``n_steps``, 4 ``n_steps`` ... steps; stops when max |F_i| <
    ``force_tolerance`` [eps/R], Z changed by at most ``tolerance`` since the
    check before and ``target_connected`` is reached, or at ``max_steps``;
    ``dt_fire``, ``dt_max`` [time]: FIRE's initial and largest step; ``mass_scaling``
    as in :class:`frame_dem.integrators.Fire`, 0: plain FIRE).

    ``damped``: damped dynamics of unit masses, no random forces.

    Phase A: ``n_steps`` steps of ``dt`` with weak damping ``gamma``
    (far larger than the well of (3.2) could be integrated with, which is
    allowed because the displacement cap of ``dem_damped`` keeps every pair
    outside the singularity); contacts close and clusters aggregate. Phase B
    (quench): ``n_quench`` steps of ``dt_quench`` with strong damping settle
    each contact into the minimum r = Theta R. Then phase A starts again from
    the quenched packing at rest, ``check_every`` steps at a time (a small
    cluster caged by the attraction of its neighbours from all sides is in a
    force balance that continued damped motion does not leave; the quench and
    the restart break it), followed by a quench. With ``tolerance`` the checks
    are geometric: the block after a check is as long as all phase-A steps
    before it (checks after n, 2n, 4n, ... steps; ``check_every`` is then
    unused) so that the criterion measures the change of Z per doubling of
    the time; without, blocks of ``check_every``. Step 3 stops when

    - with ``tolerance`` (contacts per particle): the mean coordination Z of
      the quenched packing has stopped changing (:func:`z_converged`: the last
      two checks within ``tolerance``) and at least ``target_connected`` of
      the particles are in the largest contact cluster; or
    - without: the connected fraction alone reaches ``target_connected``;

    or ``max_steps`` of phase A in all (the cap; ``history.converged`` False).
    ``cap``: displacement cap of phase A (|dx_i| <= cap g_i, g_i the distance to
    the nearest singularity of (3.2)); it, not ``dt`` or ``gamma``, sets how
    fast the network forms (see the plugin README).
    ``radius`` (N,); ``history``: a :class:`ContactHistory` to fill."""
    from .stats import connected_fraction, contact_pairs

    if method not in STEP3_METHODS:
        raise ValidationError(f"contact formation: method must be one of {STEP3_METHODS}, got {method!r}")
    if not (0 < cap <= 1):
        raise ValidationError(f"contact formation: cap must be in (0, 1], got {cap}")
    if tolerance is not None and not tolerance > 0:
        raise ValidationError(f"contact-formation tolerance must be > 0, got {tolerance}")
    if max_steps < 1 or check_every < 1:
        raise ValidationError(
            f"contact formation needs max_steps >= 1 and check_every >= 1 (got {max_steps}, {check_every})"
        )
    if method == "fire" and not force_tolerance > 0:
        raise ValidationError(f"contact formation: force_tolerance must be > 0, got {force_tolerance}")
    radius = np.asarray(radius, float)
    ff = ForceField([Term("dem_contact", params={"epsilon": epsilon, "theta": theta, "r_cut": r_cut})])
    be = _backend(backend, 0.2)
    hist = history if history is not None else ContactHistory()
    if method == "fire":
        fire = FireSettings(dt_fire, dt_max, cap, force_tolerance, mass_scaling)
        q = _fire_contacts(
            pos, box, radius, ff, be, min(n_steps, max_steps), max_steps, tolerance, target_connected, hist, fire
        )
        if log is not None:
            log.steps["contacts"] = hist.steps[-1] if hist.steps else 0
        return q
    q, done, steps = np.asarray(pos, float), 0, min(n_steps, max_steps)
    pbox = box if box.periodic.all() else None
    while True:
        system = System(q, box, arrays={"radius": radius.copy()}, units="dem")
        sim = _run(system, ff, Damped(dt=dt, gamma=gamma, cap=cap), be, steps)
        doubled = steps == done  # this block doubled the steps (a block cut short by the cap did not)
        done += steps
        q = (
            _run(sim.to_system(), ff, Damped(dt=dt_quench, gamma=gamma_quench), be, n_quench).engine.positions.copy()
            if n_quench > 0
            else sim.engine.positions.copy()
        )
        if box.periodic.all():
            q = np.mod(q, box.lengths)
        if tolerance is None and target_connected <= 0:
            break
        pairs = contact_pairs(q, radius, pbox)
        conn = connected_fraction(len(q), pairs)
        hist.steps.append(done)
        hist.z.append(2.0 * len(pairs) / len(q))
        hist.connected.append(conn)
        if callable(hist.report):
            hist.report(hist)
        if tolerance is None:
            ok = conn >= target_connected
        else:
            ok = conn >= target_connected and doubled and z_converged(hist.z, tolerance)
        if ok:
            hist.converged = True
            break
        if done >= max_steps:
            hist.converged = False
            break
        steps = min(done if tolerance is not None else check_every, max_steps - done)
    if log is not None:
        log.steps["contacts"] = done
    return q


STEP3_METHODS = ("damped", "fire")


@dataclass
class FireSettings:
    """FIRE for step 3: dt, dt_max [time], cap (|dx_i| <= cap g_i), force_tolerance [eps/R],
    mass_scaling (see :class:`frame_dem.integrators.Fire`)."""

    dt: float = 1e-5
    dt_max: float = 1e-3
    cap: float = 0.25
    force_tolerance: float = 1.0
    mass_scaling: float = 0.0


def _fire_contacts(pos, box, radius, ff, backend, first, max_steps, tolerance, target_connected, hist, fire):
    """Step 3 by FIRE (``dem_fire``) in one frame.Simulation labelled ``packing contacts``
    (checkpoints and resume as the growth stage): checks after ``first`` x 1, 2, 4 ...
    steps (and at ``max_steps``) record (steps, Z, connected fraction, max |F|) in the
    integrator's checkpointed state; the run stops at the first check that meets
    :func:`_fire_done`. Fills ``hist``; returns the positions (wrapped if periodic)."""
    system = System(np.asarray(pos, float), box, arrays={"radius": radius.copy()}, units="dem")
    integ = Fire(dt=fire.dt, dt_max=max(fire.dt_max, fire.dt), cap=fire.cap, mass_scaling=fire.mass_scaling)
    sim = Simulation(system, ff, integ, backend=backend, label="packing contacts")
    impl = sim.engine.providers("fire")[0]
    pbox = box if box.periodic.all() else None

    def check(s):
        done = s.steps_done
        k = done // first
        geometric = done % first == 0 and k & (k - 1) == 0
        if not geometric and done < max_steps:
            return False  # not a check: checks after first x 2^k steps and at the cap
        if not impl.checks or impl.checks[-1][0] != done:
            impl.checks.append(_fire_check(s, radius, pbox, impl.max_force))
            _add_check(hist, impl.checks[-1])
        return _fire_done(impl.checks, fire.force_tolerance, tolerance, target_connected, first)

    for row in impl.checks:  # restored from a checkpoint
        _add_check(hist, row)
    # resumed from a checkpoint written at a check before the check was recorded: record it,
    # and stop there if it meets the criterion (an uninterrupted run stopped there)
    stopped = bool(sim.restored and sim.steps_done and check(sim))
    if not stopped:
        sim.run_until(check, max_steps=max_steps, every=min(first, max_steps))
    if not impl.checks or impl.checks[-1][0] != sim.steps_done:
        impl.checks.append(_fire_check(sim, radius, pbox, impl.max_force))
        _add_check(hist, impl.checks[-1])
    hist.converged = bool(_fire_done(impl.checks, fire.force_tolerance, tolerance, target_connected, first))
    q = sim.engine.positions.copy()
    return np.mod(q, box.lengths) if box.periodic.all() else q


def _add_check(hist, row):
    """One FIRE check (steps, Z, connected, max |F|) into the :class:`ContactHistory`."""
    hist.steps.append(int(row[0]))
    hist.z.append(float(row[1]))
    hist.connected.append(float(row[2]))
    hist.max_force.append(float(row[3]))
    if callable(hist.report):
        hist.report(hist)


def _fire_check(sim, radius, pbox, max_force):
    """(steps, Z, connected fraction, max |F_i|) of the current state (contacts r < 2.001 R)."""
    from .stats import connected_fraction, contact_pairs

    q = sim.engine.positions
    q = np.mod(q, pbox.lengths) if pbox is not None else q
    pairs = contact_pairs(q, radius, pbox)
    return (float(sim.steps_done), 2.0 * len(pairs) / len(q), connected_fraction(len(q), pairs), float(max_force))


def _fire_done(checks, force_tolerance, tolerance, target_connected, first) -> bool:
    """FIRE's stop: max |F_i| < ``force_tolerance``, the connected fraction reached and
    (with ``tolerance``) Z within it of the check before, a doubling of the steps earlier."""
    if not checks:
        return False
    st, z, conn, fmax = checks[-1]
    if fmax >= force_tolerance or conn < target_connected:
        return False
    if tolerance is None:
        return True
    doubled = len(checks) >= 2 and checks[-1][0] == 2 * checks[-2][0]
    return doubled and z_converged([c[1] for c in checks], tolerance)


def generate_packing(
    n_particles: int,
    relative_density: float,
    seed: int = 0,
    periodic: bool = True,
    n_shake: int = 500,
    ds: float = 1e-4,
    n_contact: int = 30000,
    overlap_tolerance: float = 0.0,
    log: PackingLog | None = None,
    backend=None,
    contact_tolerance: float | None = None,
    contact_check_every: int = 5000,
    n_contact_max: int = 40000,
    contact_history: ContactHistory | None = None,
    step3: str = "damped",
    force_tolerance: float = 1.0,
):
    """The three-step generator. Returns (positions, radii, box) in units of R
    with the packing in a cubic box of edge L (periodic or not for step 3).
    ``n_contact``: steps of contact formation (step 3); Z and the split second
    peak of g(r) grow with it: 30 000 (default) gives Z = 5.4 and the 2 sqrt(3) R
    sub-peak at 0.60; 10 000 gives Z = 4.6 and only a shoulder there.
    ``step3``: ``damped`` or ``fire`` (see :func:`form_contacts`), ``force_tolerance``
    [eps/R] the FIRE stop on max |F_i|."""
    if step3 not in STEP3_METHODS:
        raise ValidationError(f"step3 must be one of {STEP3_METHODS}, got {step3!r}")
    import time

    log = log if log is not None else PackingLog()
    t0 = time.perf_counter()
    pos, L = fcc_fill(n_particles, relative_density, seed)
    pos = shake(pos, L, n_steps=n_shake, seed=seed, backend=backend)
    log.steps["shake"] = n_shake
    t1 = time.perf_counter()
    pos = grow(pos, L, ds=ds, overlap_tolerance=overlap_tolerance, backend=backend, log=log, seed=seed)
    t2 = time.perf_counter()
    box = Box([L, L, L], [periodic] * 3)
    radius = np.ones(len(pos))
    if periodic:
        pos = np.mod(pos, L)
    pos = form_contacts(
        pos,
        box,
        radius,
        n_steps=n_contact,
        backend=backend,
        log=log,
        tolerance=contact_tolerance,
        check_every=contact_check_every,
        max_steps=max(n_contact_max, n_contact),
        history=contact_history,
        method=step3,
        force_tolerance=force_tolerance,
    )
    if periodic:
        pos = np.mod(pos, L)
    t3 = time.perf_counter()
    log.wall = {"shake": t1 - t0, "grow": t2 - t1, "contacts": t3 - t2}
    return pos, radius, box


# ------------------------------------------------------------------ shapes
def in_shape(
    pos, center, shape: str, size: float, height: float | None = None, teeth: int = 12, tooth_depth: float = 0.2
):
    """Mask of the centres inside a shape about ``center``:
    ``sphere`` (radius ``size``), ``cylinder`` (radius ``size``, axis z, ``height``),
    ``gear`` (cylinder whose outer radius alternates between ``size`` and
    ``(1 - tooth_depth) size`` over ``teeth`` teeth), ``cube`` (half edge ``size``)."""
    d = np.asarray(pos, float) - np.asarray(center, float)
    if shape == "sphere":
        return (d**2).sum(1) < size**2
    if shape == "cube":
        return np.all(np.abs(d) < size, axis=1)
    rho = np.hypot(d[:, 0], d[:, 1])
    h = size * 2 if height is None else height
    inz = np.abs(d[:, 2]) < 0.5 * h
    if shape == "cylinder":
        return inz & (rho < size)
    if shape == "gear":
        phi = np.arctan2(d[:, 1], d[:, 0])
        tooth = np.cos(teeth * phi) > 0
        rout = np.where(tooth, size, (1 - tooth_depth) * size)
        return inz & (rho < rout)
    raise ValidationError(f"unknown shape {shape!r}: use sphere, cylinder, gear or cube")


def cut_out(pos, radius, box, shape: str, size: float, height=None, n_bond: int = 100, backend=None, **kw):
    """Cut a shape out of a periodic block (centred in the box) and bond its surface
    with a short non-periodic repeat of step 3. Returns (positions, radii)."""
    L = box.lengths
    p = np.mod(pos, L)
    m = in_shape(p, 0.5 * L, shape, size, height, **kw)
    if m.sum() < 2:
        raise ValidationError(f"cut-out {shape} of size {size} holds fewer than 2 particles")
    p, r = p[m], np.asarray(radius)[m]
    if n_bond > 0:
        p = form_contacts(
            p, Box(L, [False] * 3), r, n_steps=n_bond, max_steps=4 * n_bond, target_connected=0.995, backend=backend
        )
    return p, r


# ------------------------------------------------------------------- output
def write_packing(out, pos, radius, box, stats: dict, stem="packing"):
    """H5MD (positions, box, radius under /particles/all) and a plain text file
    ``x y z R`` (one particle a line). Returns {name: path}."""
    from frame import State
    from frame.io.h5md import H5MDWriter

    os.makedirs(out, exist_ok=True)
    system = System(pos, box, arrays={"radius": radius}, units="dem")
    h5 = os.path.join(out, f"{stem}.h5")
    w = H5MDWriter(h5, system, write_velocities=False)
    st = State(
        step=0,
        time=0.0,
        box=box,
        masses=system.masses,
        types=system.types,
        positions=system.positions,
        images=system.images,
    )
    w.write_frame(st)
    g = w.f["particles/all"]
    ds = g.create_dataset("radius", data=np.asarray(radius, float))
    ds.attrs["unit"] = "R"
    for k in ("relative_density", "mean_coordination", "connected_fraction"):
        if k in stats:
            w.f["observables"].attrs[k] = stats[k]
    w.close()
    txt = os.path.join(out, f"{stem}.txt")
    np.savetxt(
        txt,
        np.column_stack([pos, radius]),
        fmt="%.10f",
        header=f"x y z R [R]; box {box.lengths.tolist()} periodic {box.periodic.tolist()}",
    )
    return {"packing_h5md": h5, "packing_txt": txt}
