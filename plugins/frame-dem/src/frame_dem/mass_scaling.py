"""Mass-scaled DEM sintering (thesis 3.3.2): the pair law of
:mod:`frame_dem.sintering` (term ``dem_sintering``) with an artificial particle
mass m, integrated by velocity Verlet on the numba engine (the force is
evaluated with the half-step velocities).

The real mass is 10^-26..10^-32 in the reduced units of
:mod:`frame_dem.sintering` [(k_B T)^2 R^8 / (gamma_s Omega^2 delta^2 D_b^2)];
scaled up, it must not change the dynamics. A sudden pull of the bonds starts
a contraction wave that crosses the body at a speed ~ 1/sqrt(m), so the
allowed mass falls with the body's size as m ~ 1/L^2 (spec section 4):
:func:`propose_mass` scales the thesis' value (m = 8.6e-11 for its
381-particle green body, edge L_ref = 13.9 R) by (L_ref / L)^2.

Time step: velocity Verlet with a dashpot of total coefficient zeta per
particle is stable for zeta dt / m < 2; :func:`stable_dt` takes zeta from
the largest neck the run will see.

Example
-------
>>> import numpy as np
>>> g = np.stack(np.meshgrid(*[np.arange(4) * 2.0] * 3, indexing="ij"), -1).reshape(-1, 3)
>>> body_size(g), float(f"{propose_mass(g):.2e}")     # box extent measure: 8 R; 8.6e-11 (13.9/8)^2
(8.0, 2.58e-10)
"""

from __future__ import annotations

import math

import numpy as np

from frame import ValidationError

from .sintering import SinteringLaw

#: the thesis' indistinguishable mass for its 381-particle green body (eta = 0)
THESIS_MASS = 8.6e-11
#: edge of that body: a cube of 381 particles at 60 % [R]
THESIS_EDGE = (381 * 4.0 / 3.0 * math.pi / 0.60) ** (1.0 / 3.0)


def body_size(pos) -> float:
    """The body's largest dimension L [R]: the largest edge of its box extent measure (3.26)."""
    from .extent import box_lengths

    return float(np.max(box_lengths(pos)))


def propose_mass(pos, m_ref: float = THESIS_MASS, l_ref: float = THESIS_EDGE) -> float:
    """m = m_ref (l_ref / L)^2 for a body of largest dimension L (the m ~ 1/L^2 rule)."""
    L = body_size(pos)
    if not L > 0:
        raise ValidationError("propose_mass: the body has no extent")
    return m_ref * (l_ref / L) ** 2


def stable_dt(
    mass: float, law: SinteringLaw, c_max: float = 0.6, bonds_per_particle: float = 12.0, safety: float = 0.5
) -> float:
    """dt = safety * 2 m / zeta, zeta = Z (f_v + f_t) at neck c_max [R] with Z bonds per particle."""
    c2 = c_max**2
    zeta = bonds_per_particle * math.pi * c2 * (c2 + law.eta * law.radius**2) / (8.0 * law.diffusion)
    return safety * 2.0 * mass / zeta


def mass_scaled_model(pos, law: SinteringLaw, mass: float, dt: float, bonds=None):
    """(System, ForceField, integrator) of mass-scaled sintering: particles of mass m at rest,
    radius R, in a free (non-periodic) box; one ``dem_sintering`` term with the law's
    parameters (bonds from ``bonds`` keys i N + j, else r < r_bond at the first step);
    velocity Verlet with time step dt."""
    import frame

    if law.model != "parhami_mcmeeking":
        raise ValidationError("mass-scaled DEM: the dem_sintering term implements parhami_mcmeeking only")
    if law.break_rule != "gap":
        raise ValidationError("mass-scaled DEM: the dem_sintering term implements break_rule='gap' only")
    if not (mass > 0 and math.isfinite(mass)):
        raise ValidationError(f"mass-scaled DEM: mass must be > 0, got {mass}")
    if not (dt > 0 and math.isfinite(dt)):
        raise ValidationError(f"mass-scaled DEM: dt must be > 0, got {dt}")
    pos = np.asarray(pos, float)
    lo = pos.min(0) - 5.0
    span = pos.max(0) - lo + 5.0
    system = frame.System(
        pos - lo,
        frame.Box(span, [False] * 3),
        velocities=np.zeros_like(pos),
        masses=mass,
        arrays={"radius": np.full(len(pos), law.radius)},
        units="dem",
    )
    params = {
        "phi": law.phi,
        "eta": law.eta,
        "c_min": law.c_min,
        "gamma_s": law.gamma_s,
        "diffusion": law.diffusion,
        "r_bond": law.r_bond,
        "break_gap": law.break_gap,
    }
    state = {"bonds": {"keys": np.asarray(bonds, np.int64)}} if bonds is not None else {}
    term = frame.Term("dem_sintering", params=params, state=state)
    return system, frame.ForceField([term]), frame.VelocityVerlet(dt=dt), lo


def mass_dt(
    mass: float, law: SinteringLaw, t_end: float, c_max: float = 0.6, safety: float = 0.5, min_steps: int = 2000
) -> float:
    """The velocity-Verlet step of a mass-scaled run to ``t_end``: :func:`stable_dt`, and at
    least ``min_steps`` steps."""
    return min(stable_dt(mass, law, c_max, safety=safety), t_end / min_steps)


def run_mass_scaled(
    pos,
    law: SinteringLaw,
    mass: float,
    times,
    backend="numba",
    c_max: float = 0.6,
    safety: float = 0.5,
    label: str = "mass-scaled sintering",
    progress: bool = False,
):
    """Mass-scaled DEM of the body ``pos`` from rest, sampled at ``times`` (increasing) [t0].
    Returns (dt, steps, [(positions, velocities) at each time]) in the frame of ``pos``."""
    import frame

    times = np.asarray(times, float)
    dt = mass_dt(mass, law, float(times[-1]), c_max, safety)
    system, ff, integ, lo = mass_scaled_model(pos, law, mass, dt)
    sim = frame.Simulation(system, ff, integ, backend=backend, label=label, progress=progress)
    out, done = [], 0
    try:
        for t in times:
            k = int(round(t / dt)) - done
            sim.run(k)
            done += k
            st = sim.to_system()
            out.append((st.positions + lo, st.velocities))
    finally:
        sim.close()
    return dt, done, out
