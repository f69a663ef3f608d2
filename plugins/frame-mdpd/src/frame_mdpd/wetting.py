"""Static wetting analysis (thesis 4.2, spec/mdpd.md section 4): the two routes
to the equilibrium contact angle θ₀.

**Young** (4.17): γ_sv − γ_sl = γ_lv cos θ₀, the tensions from integrals of the
pressure-tensor anisotropy (4.15) γ = ∫ (p_N − p_T) dz across each interface,
the external-potential term φ (4.16) of the wall confinement included (it is
that term's per-particle virial).

**Meniscus fit** (Fig. 4.4): the time-averaged liquid density in slices parallel
to the meniscus' axis, each slice's interface at half the bulk density, a circle
fitted to the interface points away from the walls, and θ₀ where the circle
meets the nominal interface z_int.

All lengths [r_c], tensions [k_BT/r_c²], angles [deg].

The meniscus geometry (``fit_circle``, ``circle_contact_angle``,
``interface_positions``) is shared with the atomistic scenes and lives in
:mod:`frame.continuum.meniscus`; it is re-exported here.

Example (Young's angle from three tensions):

>>> round(young_angle(10.0, 4.0, 12.0)[0], 3)   # arccos(1/2)
60.0
"""

from __future__ import annotations

import numpy as np

from frame import ValidationError

# the meniscus geometry is shared with the atomistic scenes: it lives in frame.continuum
from frame.continuum.meniscus import circle_contact_angle, fit_circle, interface_positions  # noqa: F401


def young_angle(gamma_sv, gamma_sl, gamma_lv, errors=(0.0, 0.0, 0.0)):
    """θ₀ [deg] by Young (4.17), cos θ₀ = (γ_sv − γ_sl)/γ_lv, with its error by
    propagation (errors of γ_sv, γ_sl, γ_lv independent). cos θ₀ ≥ 1 (spreading
    coefficient S = γ_sv − γ_sl − γ_lv ≥ 0) is complete wetting: θ₀ = 0.
    Returns (θ₀, error, cos θ₀, error of cos θ₀)."""
    if not gamma_lv > 0:
        raise ValidationError(f"young_angle: gamma_lv must be positive, got {gamma_lv}")
    e_sv, e_sl, e_lv = errors
    c = (gamma_sv - gamma_sl) / gamma_lv
    ce = float(np.sqrt(e_sv**2 + e_sl**2 + (c * e_lv) ** 2) / gamma_lv)
    if c >= 1.0:
        return 0.0, float(np.degrees(np.arccos(max(1.0 - ce, -1.0)))), float(c), ce
    if c <= -1.0:
        return 180.0, float(180.0 - np.degrees(np.arccos(min(-1.0 + ce, 1.0)))), float(c), ce
    th = float(np.degrees(np.arccos(c)))
    return th, float(np.degrees(ce / np.sqrt(1 - c * c))), float(c), ce
