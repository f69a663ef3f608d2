"""Atomistic capillary filling: propane at 150 K rising into a dry Au(100) slit
(frozen gold), on a slit small enough to run in about a minute (2.6 nm wide, 2.5 nm
long, 20 ps at 4 fs). The scene writes trajectory.h5, summary.json and the plots
(x_S(t) with (5.6) and Lucas–Washburn, θ_D(t), p_R(t), T(t); the density-field frame
strip) to runs/example-atomistic-filling/. The default preset (b = 4 nm, 50 ps, 8
minutes) is `frame run atomistic.capillary_filling`; on the CPU the LAMMPS backend
(`--backend lammps`) runs it several times faster than OpenMM.

Run:  .venv/bin/python examples/atomistic_filling.py
"""

import numpy as np

import frame

scene = frame.scene(
    "atomistic.capillary_filling",
    width=2.6,
    cells_y=7,
    slit_length=2.5,
    reservoir_length=4.0,
    dt=4.0,
    n_relax=1000,
    n_steps=5000,
    sample_every=10,
    block=25,
    theta_window=3,
)
r = scene.run(out="runs/example-atomistic-filling", overwrite=True)
t, xs = r["rise_height_t"].value, r["rise_height_series"].value
print(
    f"x_S from {np.nanmin(xs):.2f} to {xs[-1]:.2f} nm over {t[-1]:.0f} ps; the slit took up "
    f"{r['slit_gain'].value:.0f} molecules (mass balance off by {r['mass_balance_error'].value:.1g})"
)
print(
    f"liquid temperature {r['liquid_temperature_start'].value:.0f} -> {r['liquid_temperature_end'].value:.0f} K "
    f"(no thermostat on the liquid, frozen gold: no bath), energy drift {r['energy_drift'].value:.1e} kJ/mol/ps"
)
print(
    f"Oh = {r['ohnesorge'].value:.2f}, tau_Men = {r['tau_meniscus'].value:.1f} ps, "
    f"tau_vis = {r['tau_viscous'].value:.1f} ps; (5.6) at theta = 0: {r['early_speed_56_theta0'].value:.3f} nm/ps"
)
