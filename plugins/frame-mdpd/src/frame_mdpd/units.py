"""Reduced MDPD units (m = r_c = k_BT = 1) mapped to SI for a liquid the user names
(thesis 4.10–4.12; Groot and Rabone, Biophys. J. 81, 725, 2001).

Coarse-graining N_m molecules into one particle at the model's particle density ρ
[r_c⁻³] fixes the length, mass and energy units:

    r_c = (V_m ρ N_m)^(1/3)         V_m = M / (N_A ρ_mass) the molecular volume   (4.10)
    m   = N_m M / N_A               k_BT at the liquid's temperature

The time unit is not fixed by these: τ₀ = r_c (m / k_BT)^(1/2) is the model's own,
but a DPD liquid is far more diffusive for its viscosity than a real one (its
Schmidt number Sc = η / (ρ_mass D) is of order 10, water's about 400), so no τ
matches both transport coefficients (the two routes' τ differ by N_m Sc_liquid / Sc_model).
``route`` picks which one is matched:

- ``viscosity``: η_SI = η* m / (r_c τ)  ->  τ = η* m / (r_c η_SI)                   (4.11)
- ``diffusion``: a particle of N_m molecules diffuses as D_SI / N_m (Groot and
  Rabone), D_SI / N_m = D* r_c² / τ  ->  τ = N_m D* r_c² / D_SI

Static quantities keep k_BT as their energy unit (surface tension k_BT/r_c²,
pressure k_BT/r_c³); dynamic ones use τ (velocity r_c/τ, viscosity m/(r_c τ),
diffusion r_c²/τ). The dimensionless compressibility κ⁻¹ = (1/k_BT) ∂p/∂n of a
particle is N_m times the molecule's (4.12); S(0) = 1/κ⁻¹.

Example (water, three molecules per particle, the viscosity route)
-------------------------------------------------------------------
>>> u = map_units(WATER, n_m=3)
>>> round(u.length * 1e9, 4)          # r_c [nm]
0.8144
>>> round(u.surface_tension(7.56) * 1e3, 1)   # the liquid's sigma* = 7.56 -> [mN/m]
46.9
>>> round(u.to_reduced(u.time_si(12.5), "time"), 12)   # round trip
12.5
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from frame import ValidationError

from .constants import DIFFUSION, DP_DRHO, ETA, SIGMA

#: Boltzmann constant [J/K] and Avogadro's number [1/mol] (SI 2019, exact)
K_B = 1.380649e-23
N_A = 6.02214076e23
ROUTES = ("viscosity", "diffusion")


@dataclass(frozen=True)
class Liquid:
    """A real liquid at one state point, SI units: molar mass [kg/mol], density
    [kg/m³], temperature [K], shear viscosity [Pa s], molecular self-diffusion
    [m²/s], surface tension [N/m] and isothermal compressibility [1/Pa]."""

    name: str
    molar_mass: float
    density: float
    temperature: float
    viscosity: float
    diffusion: float
    surface_tension: float
    compressibility: float
    source: str = ""

    @property
    def molecular_volume(self) -> float:
        """V_m = M / (N_A ρ_mass) [m³]."""
        return self.molar_mass / (N_A * self.density)

    @property
    def schmidt(self) -> float:
        """Sc = η / (ρ_mass D) [-]."""
        return self.viscosity / (self.density * self.diffusion)

    @property
    def inverse_compressibility(self) -> float:
        """κ⁻¹ = 1 / (n k_BT κ_T) per molecule [-], n the number density of molecules."""
        n = self.density * N_A / self.molar_mass
        return 1.0 / (n * K_B * self.temperature * self.compressibility)


#: water at 25 °C, 1 atm
WATER = Liquid(
    "water",
    molar_mass=18.015e-3,
    density=997.05,
    temperature=298.15,
    viscosity=0.8900e-3,
    diffusion=2.299e-9,
    surface_tension=0.07197,
    compressibility=4.524e-10,
    source="CRC Handbook of Chemistry and Physics (density, viscosity, surface tension, compressibility); "
    "Mills, J. Phys. Chem. 77, 685 (1973) (self-diffusion)",
)
LIQUIDS = {"water": WATER}


@dataclass(frozen=True)
class UnitMap:
    """SI values of the reduced units for one liquid: ``length`` r_c [m], ``mass`` m
    [kg], ``energy`` k_BT [J], ``time`` τ [s] (by ``route``), and the model's
    dimensionless numbers beside the liquid's."""

    liquid: Liquid
    n_m: float
    rho: float
    route: str
    length: float
    mass: float
    energy: float
    time: float
    model_schmidt: float
    model_inverse_compressibility: float

    #: reduced quantity -> (power of r_c, of m, of k_BT, of τ)
    DIMENSIONS = {
        "length": (1, 0, 0, 0),
        "mass": (0, 1, 0, 0),
        "energy": (0, 0, 1, 0),
        "time": (0, 0, 0, 1),
        "velocity": (1, 0, 0, -1),
        "viscosity": (-1, 1, 0, -1),
        "diffusion": (2, 0, 0, -1),
        "surface_tension": (-2, 0, 1, 0),
        "pressure": (-3, 0, 1, 0),
    }

    @property
    def natural_time(self) -> float:
        """τ₀ = r_c (m / k_BT)^(1/2) [s], the model's own time unit."""
        return self.length * math.sqrt(self.mass / self.energy)

    def factor(self, quantity: str) -> float:
        """SI value of one reduced unit of ``quantity`` (a key of DIMENSIONS)."""
        if quantity not in self.DIMENSIONS:
            raise ValidationError(f"units: unknown quantity {quantity!r}; one of {sorted(self.DIMENSIONS)}")
        a, b, c, d = self.DIMENSIONS[quantity]
        return self.length**a * self.mass**b * self.energy**c * self.time**d

    def to_si(self, value: float, quantity: str) -> float:
        return value * self.factor(quantity)

    def to_reduced(self, value: float, quantity: str) -> float:
        return value / self.factor(quantity)

    def time_si(self, t: float) -> float:
        """t [τ] -> [s]."""
        return self.to_si(t, "time")

    def surface_tension(self, sigma: float) -> float:
        """σ* [k_BT/r_c²] -> [N/m]."""
        return self.to_si(sigma, "surface_tension")

    def table(self) -> dict:
        """The mapping and its checks as plain numbers (SI), for a README or summary."""
        return {
            "liquid": self.liquid.name,
            "n_m": self.n_m,
            "route": self.route,
            "r_c [nm]": self.length * 1e9,
            "m [kg]": self.mass,
            "tau [ps]": self.time * 1e12,
            "tau_0 [ps]": self.natural_time * 1e12,
            "viscosity [mPa s]": self.to_si(ETA.value, "viscosity") * 1e3,
            "diffusion of a particle [m^2/s]": self.to_si(DIFFUSION.value, "diffusion"),
            "surface tension [mN/m]": self.surface_tension(SIGMA.value) * 1e3,
            "surface tension liquid [mN/m]": self.liquid.surface_tension * 1e3,
            "Sc model": self.model_schmidt,
            "Sc liquid": self.liquid.schmidt,
            "1/kappa model": self.model_inverse_compressibility,
            "1/kappa liquid x N_m": self.n_m * self.liquid.inverse_compressibility,
        }


def map_units(
    liquid: Liquid | str,
    n_m: float,
    rho: float = 6.0,
    route: str = "viscosity",
    eta: float = ETA.value,
    diffusion: float = DIFFUSION.value,
    dp_drho: float = DP_DRHO.value,
) -> UnitMap:
    """The SI values of the reduced units when ``n_m`` molecules of ``liquid`` make one
    particle at number density ``rho`` [r_c⁻³] (4.10–4.12); the model's measured
    viscosity ``eta`` [m/(r_c τ)], particle self-diffusion ``diffusion`` [r_c²/τ] and
    ∂p/∂ρ ``dp_drho`` [k_BT] default to the plugin's measured constants
    (:mod:`frame_mdpd.constants`)."""
    if isinstance(liquid, str):
        if liquid not in LIQUIDS:
            raise ValidationError(f"units: unknown liquid {liquid!r}; known: {sorted(LIQUIDS)} (or pass a Liquid)")
        liquid = LIQUIDS[liquid]
    for name, x in (("n_m", n_m), ("rho", rho), ("eta", eta), ("diffusion", diffusion), ("dp_drho", dp_drho)):
        if not (math.isfinite(x) and x > 0):
            raise ValidationError(f"units: {name} must be a positive number, got {x}")
    if route not in ROUTES:
        raise ValidationError(f"units: route must be one of {list(ROUTES)}, got {route!r}")
    length = (liquid.molecular_volume * rho * n_m) ** (1.0 / 3.0)
    mass = n_m * liquid.molar_mass / N_A
    energy = K_B * liquid.temperature
    if route == "viscosity":
        time = eta * mass / (length * liquid.viscosity)
    else:
        time = n_m * diffusion * length**2 / liquid.diffusion
    return UnitMap(liquid, n_m, rho, route, length, mass, energy, time, eta / (rho * diffusion), dp_drho)


def compressibility_matched_n_m(liquid: Liquid | str, dp_drho: float = DP_DRHO.value) -> float:
    """The N_m at which a particle's κ⁻¹ = ∂p/∂ρ [k_BT] equals N_m times the molecule's
    (4.12; Groot and Warren's matching of the compressibility): N_m = κ⁻¹_model / κ⁻¹_liquid.

    >>> round(compressibility_matched_n_m("water"), 2)
    2.77
    """
    if isinstance(liquid, str):
        liquid = map_units(liquid, 1.0).liquid
    return dp_drho / liquid.inverse_compressibility
