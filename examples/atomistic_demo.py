"""frame-atomistic demo: EAM gold through ASE, and propane on gold with frame.

1. A perturbed Au55 icosahedron relaxed by ASE's BFGS and run with ASE's
   velocity Verlet, forces from frame's OpenMM EAM term (ZJW Au, analytic) through
   ``frame.ase.FrameCalculator(units="openmm")`` (eV/Å at the ASE boundary).
2. A small propane-filled Au(100) slit built with the plugin's builders,
   minimised and run for a few picoseconds with the bath on the inner gold only.

Run:  .venv/bin/python examples/atomistic_demo.py
"""

import numpy as np
from ase import units
from ase.cluster import Icosahedron
from ase.md.verlet import VelocityVerlet
from ase.optimize import BFGS

import frame
import frame_atomistic as fa
from frame.ase import FrameCalculator


def gold_cluster():
    atoms = Icosahedron("Au", 3)
    atoms.positions += np.random.default_rng(0).normal(scale=0.05, size=atoms.positions.shape)
    atoms.center(vacuum=8.0)
    atoms.pbc = False
    atoms.calc = FrameCalculator(
        frame.ForceField([fa.eam_term("zjw", group="all")]),
        backend=frame.OpenMMBackend("CPU"),
        units="openmm",
        masses=196.96654,
    )
    print(
        f"Au55 start: E = {atoms.get_potential_energy() / len(atoms):.4f} eV/atom, "
        f"max |F| = {np.abs(atoms.get_forces()).max():.3f} eV/Å"
    )
    BFGS(atoms, logfile=None).run(fmax=0.01, steps=300)
    print(f"Au55 relaxed (BFGS): E = {atoms.get_potential_energy() / len(atoms):.4f} eV/atom")
    atoms.set_momenta(
        np.random.default_rng(1).normal(size=(len(atoms), 3)) * np.sqrt(atoms.get_masses()[:, None] * units.kB * 150.0)
    )
    e0 = atoms.get_total_energy()
    VelocityVerlet(atoms, timestep=2 * units.fs).run(200)
    print(f"Au55 NVE 0.4 ps: total energy change {atoms.get_total_energy() - e0:+.2e} eV")


def propane_slit():
    asm = fa.propane_gold_slit(size=(7, 7), b=2.5, seed=1)
    system = fa.to_system(asm, temperature=150.0)
    print(f"slit: {len(system.group('au'))} Au, {len(system.group('propane')) // 3} propane, box {system.box.lengths}")
    kT = frame.units.BOLTZMANN_KJ_PER_MOL_K * 150.0
    bath = frame.Langevin(dt=0.002, kT=kT, gamma=2.0, group="au_thermostat", fixed="au_fixed", seed=1)
    sim = frame.Simulation(
        system,
        fa.propane_gold_forcefield(),
        bath,
        backend=frame.OpenMMBackend("CPU"),
        observables=[frame.Thermo(every=50)],
    )
    print("minimised:", fa.minimize(sim))
    sim.run(1000)
    print("term energies [kJ/mol]:", {k: round(v, 1) for k, v in sim.engine.term_energies().items()})


if __name__ == "__main__":
    gold_cluster()
    propane_slit()
