"""Atomistic contact line: a propane slug driven along two long dry Au(100) walls by a
uniform acceleration (core term ``body_force``), on a system small enough to run in
about a minute (b = 3.5 nm, 9 nm of wall, a 5 nm slug, 6 ps sampled). The scene writes
trajectory.h5, summary.json, the maps behind its analysis (contact_line_maps.npz) and
two plots (density and flow field in the slug's rest frame; layer velocities, slip
length L_s(ξ) with the (5.16) fit, the virial shear stress P_xz) to
runs/example-atomistic-contact-line/. The default preset (b = 4 nm, 40 ps, 10 minutes)
is `frame run atomistic.contact_line`; the Ca sweep is
`frame run atomistic.dynamic_contact_angle`. At this size every contact-line quantity
is noise-dominated: the README's study-size runs are what to read.

Run:  .venv/bin/python examples/atomistic_contact_line.py
"""

import frame

scene = frame.scene(
    "atomistic.contact_line",
    width=3.5,
    wall_length=9.0,
    slug_length=5.0,
    n_relax=500,
    n_spinup=1500,
    n_steps=3000,
    blocks=4,
    ca=0.3,
)
r = scene.run(out="runs/example-atomistic-contact-line", overwrite=True)
print(
    f"wall speed U = {r['wall_speed'].value:.1f} ± {r['wall_speed'].error:.1f} m/s, "
    f"Ca = {r['capillary_number'].value:.3f} (target {r['capillary_number_target'].value:g})"
)
print(
    f"layers at {', '.join(f'{d:.2f}' for d in r['layer_distances'].value)} nm from the gold; first layer "
    f"U_M = {r['monolayer_speed'].value:.0f} m/s (negative: it spreads ahead of the meniscus)"
)
print(
    f"advancing angle {r['contact_angle_advancing'].value:.0f} ± {r['contact_angle_advancing'].error:.0f} deg, "
    f"receding {r['contact_angle_receding'].value:.0f} deg; liquid at {r['liquid_temperature'].value:.0f} K "
    f"(y-velocity thermostat)"
)
