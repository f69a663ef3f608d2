"""The rise predicted, as the thesis does: the modified Lucas–Washburn law (5.14)
with the linear slip law (5.16) measured in ``atomistic.contact_line`` and the
dynamic angle θ_D(Ca) of (5.18) measured in ``atomistic.dynamic_contact_angle``,
σ, η, ρ from the plugin's measured constants, and no parameter of the filling
run it is compared with:

    dx_S/dt ∫₀^{x_S} dx / (1 + 6 L_s(x − x_S)/b) = σ b cos θ_D(Ca) / (6 η),
    L_s(ξ) = m_L (ξ + L_s(0)/m_L) Θ(ξ + L_s(0)/m_L),   Ca = η (dx_S/dt) / σ,
    θ_D³ = 9 Ca ln(α Ca^β)  (θ_D = 0 where the right side is ≤ 0)

(``frame.continuum.modified_lucas_washburn`` solves it for the speed at each
x_S). The fitted (5.15) of a filling run stays a diagnostic beside it.

>>> import numpy as np
>>> inp = RiseInputs(ls0_nm=0.0, m_l=1.0, ln_alpha=None, beta=None)  # no slip, θ_D = 0
>>> x = predict_rise(inp, width_nm=4.0, t_ps=np.array([0.0, 100.0]))
>>> round(float(x[1]), 3)   # Lucas–Washburn: sqrt(σ b t / (3 η)) = 2.5 nm
2.5
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .constants import ETA, RHO, SIGMA


@dataclass(frozen=True)
class RiseInputs:
    """The independently measured inputs of the prediction (nm, -, SI constants).

    ``ls0_nm``, ``m_l``: the slip law (5.16) on the same surface (contact-line run);
    ``ln_alpha``, ``beta``: the dynamic angle (5.18) (dynamic-angle run), or None
    for θ_D = 0 (complete wetting with no dynamic angle); σ [N/m], η [Pa s], ρ
    [kg/m³]: the liquid's measured constants; ``sources``: where each came from."""

    ls0_nm: float
    m_l: float
    ln_alpha: float | None
    beta: float | None
    sigma: float = SIGMA.value * 1e-3
    eta: float = ETA.value * 1e-3
    rho: float = RHO.value
    sources: dict = field(default_factory=dict)

    def theta_of_ca(self):
        """θ_D(Ca) [rad] of (5.18), 0 where θ_D³ ≤ 0; None without a fit."""
        if self.ln_alpha is None or self.beta is None:
            return None
        la, be = float(self.ln_alpha), float(self.beta)

        def theta(ca: float) -> float:
            if ca <= 0:
                return 0.0
            cube = 9.0 * ca * (la + be * math.log(ca))
            return min(cube, math.pi**3 / 8.0) ** (1.0 / 3.0) if cube > 0 else 0.0

        return theta


def inputs_from_summaries(contact_line: dict, dynamic_angle: dict) -> RiseInputs:
    """RiseInputs from the ``results`` of a contact-line run (the slip fit
    ``slip_length_contact_line`` = L_s(0) [nm], ``slip_slope`` = m_L) and of a
    dynamic-angle run (``eggers_generalized_ln_alpha``, ``eggers_generalized_beta``);
    nothing else is read. A slip fit that is not a number is refused."""

    def val(res, key):
        r = res.get(key)
        return None if r is None else r.get("value")

    ls0, m_l = val(contact_line, "slip_length_contact_line"), val(contact_line, "slip_slope")
    if ls0 is None or m_l is None or not (np.isfinite(ls0) and np.isfinite(m_l)):
        raise ValueError("the contact-line run has no slip fit (slip_length_contact_line, slip_slope)")
    la, be = val(dynamic_angle, "eggers_generalized_ln_alpha"), val(dynamic_angle, "eggers_generalized_beta")
    ok = la is not None and be is not None and np.isfinite(la) and np.isfinite(be)
    return RiseInputs(
        ls0_nm=max(float(ls0), 0.0),
        m_l=float(m_l),
        ln_alpha=float(la) if ok else None,
        beta=float(be) if ok else None,
        sources={"slip": "atomistic.contact_line", "theta": "atomistic.dynamic_contact_angle" if ok else "none"},
    )


def predict_rise(inputs: RiseInputs, width_nm: float, t_ps) -> np.ndarray:
    """x_S(t) [nm] at the times ``t_ps`` [ps] from the opening, slit width
    ``width_nm`` [nm], by (5.14) with the measured slip law and θ_D(Ca)."""
    from frame.continuum import linear_slip_length, modified_lucas_washburn

    if inputs.m_l <= 0:
        raise ValueError(f"m_L = {inputs.m_l} must be > 0 for the linear slip law (5.16)")
    t = np.asarray(t_ps, float) * 1e-12
    slip = linear_slip_length(inputs.ls0_nm * 1e-9, inputs.m_l) if inputs.ls0_nm > 0 else 0.0
    x = modified_lucas_washburn(
        t, inputs.sigma, width_nm * 1e-9, inputs.eta, slip=slip, theta_of_ca=inputs.theta_of_ca()
    )
    return np.asarray(x) * 1e9
