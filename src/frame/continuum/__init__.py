"""Continuum models the particle results are compared with (thesis 4.3, 4.4,
5.2, 5.4): imbibition laws, dynamic contact angle laws and fits, and the
lubrication equation with slip, monolayer and structural disjoining pressure.

Pure NumPy/SciPy and unit-agnostic (SI in the examples). See
``examples/continuum_demo.py``.
"""

from .contact_angle import (
    FitResult,
    blake_ca,
    blake_theta,
    cox_g,
    cox_g_derivative,
    cox_theta,
    cox_theta_cubic,
    eggers_theta,
    eggers_theta_cubed,
    fit_blake,
    fit_cox,
    fit_cox_exact,
    fit_eggers,
    fit_generalized_eggers,
    generalized_eggers_ca_min,
    generalized_eggers_theta,
    generalized_eggers_theta_cubed,
)
from .meniscus import (circle_contact_angle, equimolar_positions, fit_circle, fit_symmetric_meniscus,
                       interface_positions, symmetric_contact_angle)
from .imbibition import (
    ImbibitionResult,
    SlipFit,
    fit_linear_slip,
    inertial_early,
    inertial_imbibition,
    inertial_speed,
    linear_slip_length,
    lucas_washburn,
    lucas_washburn_velocity,
    modified_lucas_washburn,
    modified_lucas_washburn_linear,
    ohnesorge,
    slip_constant_i,
    slip_length_from_layers,
    tau_meniscus,
    tau_viscous,
)
from .lubrication import (
    DisjoiningPressureResult,
    GapScanResult,
    LayeredProfile,
    MeniscusResult,
    disjoining_pressure_from_profile,
    fermi_step,
    fit_layered_profile,
    scan_gap_widths,
    similarity_profile,
    similarity_scales,
    solve_meniscus,
    static_meniscus_angle,
    thin_film_profile,
)

__all__ = [
    "FitResult", "blake_ca", "blake_theta", "cox_g", "cox_g_derivative", "cox_theta", "cox_theta_cubic",
    "eggers_theta", "eggers_theta_cubed", "fit_blake", "fit_cox", "fit_cox_exact", "fit_eggers",
    "fit_generalized_eggers", "generalized_eggers_ca_min", "generalized_eggers_theta",
    "generalized_eggers_theta_cubed",
    "ImbibitionResult", "SlipFit", "fit_linear_slip", "slip_length_from_layers", "inertial_early", "inertial_imbibition", "inertial_speed", "linear_slip_length",
    "lucas_washburn", "lucas_washburn_velocity", "modified_lucas_washburn", "modified_lucas_washburn_linear",
    "ohnesorge", "slip_constant_i", "tau_meniscus", "tau_viscous",
    "circle_contact_angle", "equimolar_positions", "fit_circle", "fit_symmetric_meniscus", "interface_positions",
    "symmetric_contact_angle",
    "DisjoiningPressureResult", "GapScanResult", "LayeredProfile", "MeniscusResult",
    "disjoining_pressure_from_profile", "fermi_step", "fit_layered_profile", "scan_gap_widths",
    "similarity_profile", "similarity_scales", "solve_meniscus", "static_meniscus_angle", "thin_film_profile",
]
