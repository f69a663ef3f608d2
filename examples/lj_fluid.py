"""LJ fluid end to end, three ways: the scene, the Python API by hand, and ASE.

Run:  .venv/bin/python examples/lj_fluid.py [--out runs/example-lj]
"""

import argparse

import numpy as np

import frame
from frame.ase import FrameCalculator


def main(out):
    # 1. the registered scene (thermostatted start, NVE, H5MD + summary.json + PNG)
    res = frame.scene("lj.fluid", n_cells=5, n_equil=1000, n_steps=2000).run(out=f"{out}/scene", overwrite=True)
    print("scene:", {k: res[k] for k in ("temperature", "pressure", "energy_drift")})

    # 2. the same model by hand, on two backends
    pos, L = frame.fcc_lattice(4, 0.8442)
    system = frame.System(pos, frame.Box(L), velocities=frame.maxwell_boltzmann(np.ones(len(pos)), 1.44, seed=1))
    ff = frame.ForceField([frame.lj_term(epsilon=1.0, sigma=1.0, r_cut=2.5)])
    for backend in ("numba", frame.OpenMMBackend(platform="CPU")):
        sim = frame.Simulation(
            system,
            ff,
            frame.Langevin(dt=0.005, kT=0.72, gamma=1.0, seed=2),
            backend=backend,
            observables=[frame.Thermo(every=50, pressure=True, skip=10)],
        )
        sim.run(2000)
        r = sim.results()
        print(f"{sim.engine.backend_name:>8s}: T = {r['temperature']}, p = {r['pressure']}")

    # 3. as an ASE calculator (argon: sigma 3.405 Å, epsilon 0.0103 eV)
    from ase.build import bulk
    from ase.optimize import FIRE

    atoms = bulk("Ar", "fcc", a=5.4, cubic=True).repeat(3)
    atoms.rattle(0.05, seed=1)
    atoms.calc = FrameCalculator(
        frame.ForceField([frame.lj_term(types=("Ar",), r_cut=2.0)]), length_scale=3.405, energy_scale=0.0103
    )
    FIRE(atoms, logfile=None).run(fmax=1e-4)
    print(
        f"ASE: relaxed Ar crystal, E/atom = {atoms.get_potential_energy() / len(atoms):.5f} eV, "
        f"stress = {atoms.get_stress()[:3]} eV/Å^3"
    )


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="runs/example-lj")
    main(ap.parse_args().out)
