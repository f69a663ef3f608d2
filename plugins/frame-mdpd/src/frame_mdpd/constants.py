"""Measured properties of the thesis' MDPD liquid (A = −40, B = 25, r_d = 0.75, ρ ≈ 6.06,
k_BT = 1, δt = 0.01), each with its error and the run that produced it: the one place a
model default or a dimensionless number (Ca, Oh) takes them from, instead of retyping.

Reproduce each with the command in its ``run``; the numbers and their tables are in the
plugin README ("Calibration").

>>> ETA.value, SIGMA.value
(7.63, 7.56)
>>> "mdpd.poiseuille" in ETA.run
True
"""

from __future__ import annotations

from frame.params import Measured

#: shear viscosity η [m/(r_c τ)]: double Poiseuille, mean of two seeds at g = 0.1
ETA = Measured(
    7.63,
    0.07,
    "m/(r_c tau)",
    "frame run mdpd.poiseuille --set g2=0.1 (6 x 6 x 16, N = 3456, 2000 + 40 000 steps, seeds 1 and 2)",
    "the paper preset (10 x 10 x 40, N = 24 000, 100 000 steps) gives 7.61 +- 0.04, within 0.3 sigma; "
    "the cosine-acceleration route (mdpd.cosine_viscosity, same box, 3 runs) 7.589 +- 0.026 "
    "(bench/mdpd_viscosity_routes.py)",
)

#: liquid–vapour surface tension σ [k_BT/r_c²]: virial anisotropy (4.15), conservative virial
SIGMA = Measured(
    7.56,
    0.06,
    "k_BT/r_c^2",
    "frame run mdpd.slab --preset paper (10 x 10 x 40, N = 12 000, 5000 + 50 000 steps, seed 1)",
    "test area 7.615 +- 0.091, Irving-Kirkwood 7.619 +- 0.097 on the same run",
)

#: self-diffusion of a particle D [r_c²/τ], infinite-system value (Yeh–Hummer correction
#: with ETA, +0.0025 at L = 8): Einstein slope of the MSD (frame.MSD), error over 8 particle sets
DIFFUSION = Measured(
    0.0423,
    0.0012,
    "r_c^2/tau",
    "frame run mdpd.bulk --set L=8 --set n_equil=2000 --set n_steps=20000 --set scan=5.6,6.0,6.4 --set seed=1 "
    "(N = 3072 at rho = 6, 200 tau)",
    "D(L = 8) = 0.0398 +- 0.0012 before the correction",
)

#: ∂p/∂ρ at ρ = 6 [k_BT] (the dimensionless inverse compressibility of a particle): the slope
#: of a weighted line through p(5.6), p(6.0), p(6.4), conservative virial
DP_DRHO = Measured(
    44.67,
    0.02,
    "k_BT",
    "frame run mdpd.bulk --set L=8 --set n_equil=2000 --set n_steps=20000 --set scan=5.6,6.0,6.4 --set seed=1",
    "all-force virial 44.28 +- 0.06; Warren's empirical fit 45.3",
)

#: pressure of the liquid at liquid–vapour coexistence [k_BT/r_c³], conservative virial at
#: δt = 0.01 (the vapour's is 0; the difference is the thermostat's δt-dependent offset of
#: the conservative route, spec section 2): the trace in the interior of mdpd.young's films
#: (2 to 8 r_c above the wall), weighted mean of two seeds. The reference of the Laplace
#: route of mdpd.meniscus (p_coex − p_liquid = γ_lv / R).
COEX_PRESSURE = Measured(
    -0.774,
    0.011,
    "k_BT/r_c^3",
    "frame run mdpd.young --preset paper --set L_y=6 --set A_sl=-37.5 --set seed=S, S = 1, 2 "
    "(film 10, 20 x 6 lateral, N = 10 074, 5000 + 40 000 steps): film_pressure",
    "seed 1: -0.776 +- 0.011, seed 2: -0.762 +- 0.029",
)
