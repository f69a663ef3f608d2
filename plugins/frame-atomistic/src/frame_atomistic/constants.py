"""Measured properties of the united-atom propane liquid at 150 K, each with its error and
the run that produced it: the one place every model (Ca, the rise laws (5.6), (5.15), the
drive estimate) takes them from, instead of retyping.

The numbers and their tables are in the plugin README (the slab table, the viscosity runs).

>>> SIGMA.value, ETA.value, RHO.value
(15.0, 0.32, 602.0)
>>> SIGMA.unit
'mN/m'
"""

from __future__ import annotations

from frame.params import Measured

#: liquid–vapour surface tension σ [mN/m] at 150 K: the slab's virial anisotropy
SIGMA = Measured(
    15.0,
    1.5,
    "mN/m",
    "frame run atomistic.propane.slab (the README's slab table: 13.8-16.7 +- 1.5 at dt = 1-4 fs)",
    "a rounded value inside the table's spread; its error the table's per-run error",
)

#: shear viscosity η [mPa s] at 150 K: cosine-acceleration NEMD (periodic perturbation)
ETA = Measured(
    0.32,
    0.018,
    "mPa s",
    "frame run atomistic.propane.viscosity (default: 0.324 +- 0.018 mPa s at 615 kg/m^3, 150.8 K, A = 0.05 nm/ps^2)",
)

#: liquid density ρ [kg/m³] at 150 K: slab coexistence
RHO = Measured(
    602.0,
    2.2,
    "kg/m^3",
    "frame run atomistic.propane.slab (liquid plateau of the slab profile: 602.2 +- 2.2 kg/m^3)",
)
