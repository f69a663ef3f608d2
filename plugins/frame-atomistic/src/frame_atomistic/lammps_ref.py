"""LAMMPS as the peer engine (optional ``lammps`` extra), run in a subprocess.

LAMMPS' Python module loads ``libmpi.so.12`` from the virtual environment's
``lib/`` at import, so it runs in a child process with that folder on
``LD_LIBRARY_PATH``. Data go through an ``.npz`` file.

* :func:`lammps_available` — whether ``import lammps`` works in such a child.
* :func:`lammps_eam` — energy [eV] and forces [eV/Å] of ``pair_style eam``
  (funcfl) or ``eam/alloy`` (setfl) on a configuration [Å]; optionally a timed
  NVE run of ``n_steps`` (steps/s).
* :func:`lammps_propane` — the united-atom propane model (``units real``:
  Å, kcal/mol, fs): ``bond_style``/``angle_style harmonic`` with K = k/2,
  ``pair_style lj/cut`` with each pair's own cut-off and ``pair_modify shift
  yes``, ``special_bonds lj 0 0 0`` (no 1-2/1-3 LJ = no intramolecular LJ for
  propane); energy, forces and an optional timed NVE run.
"""

from __future__ import annotations

import glob
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

from frame.peers import lammps_env

KCAL_PER_KJ = 1.0 / 4.184


def lammps_potential(name: str = "Au_u3.eam") -> str | None:
    """Path of a potential shipped in the lammps wheel, or None."""
    for base in sys.path:
        hits = glob.glob(os.path.join(base, "lammps", "share", "lammps", "potentials", name))
        if hits:
            return hits[0]
    return None


def lammps_available() -> bool:
    try:
        r = subprocess.run(
            [sys.executable, "-c", "import lammps; lammps.lammps(cmdargs=['-log','none','-screen','none']).close()"],
            env=lammps_env(),
            capture_output=True,
            timeout=60,
        )
        return r.returncode == 0
    except Exception:  # noqa: BLE001
        return False


_CHILD = r"""
import json, sys, time, numpy as np
from lammps import lammps
d = np.load(sys.argv[1]); cfg = json.load(open(sys.argv[2]))
lmp = lammps(cmdargs=["-log", "none", "-screen", "none"])
for c in cfg["commands"]:
    lmp.command(c)
lmp.command("run 0")
nat = lmp.extract_setting("nlocal")
ids = np.array(lmp.numpy.extract_atom("id")).ravel()[:nat]
f = np.array(lmp.numpy.extract_atom("f"))[:len(ids)]
order = np.argsort(ids)
out = {"energy": lmp.get_thermo("pe"), "forces": f[order].tolist()}
if cfg.get("n_steps"):
    for c in cfg["run_setup"]:
        lmp.command(c)
    lmp.command("run %d" % cfg.get("warmup", 10))
    t0 = time.perf_counter()
    lmp.command("run %d" % cfg["n_steps"])
    out["seconds"] = time.perf_counter() - t0
    out["steps_per_second"] = cfg["n_steps"] / out["seconds"]
json.dump(out, open(sys.argv[3], "w"))
lmp.close()
"""


def _run(commands, data_text, n_steps=0, run_setup=(), timeout=1200):
    with tempfile.TemporaryDirectory() as tmp:
        data = os.path.join(tmp, "data.lmp")
        with open(data, "w") as fh:
            fh.write(data_text)
        cmds = [c.replace("{DATA}", data) for c in commands]
        cfgp, outp, npz, child = (os.path.join(tmp, n) for n in ("cfg.json", "out.json", "x.npz", "child.py"))
        np.savez(npz, dummy=np.zeros(1))
        json.dump({"commands": cmds, "n_steps": int(n_steps), "run_setup": list(run_setup)}, open(cfgp, "w"))
        with open(child, "w") as fh:
            fh.write(_CHILD)
        r = subprocess.run(
            [sys.executable, child, npz, cfgp, outp], env=lammps_env(), capture_output=True, text=True, timeout=timeout
        )
        if r.returncode != 0:
            raise RuntimeError(f"LAMMPS child failed: {r.stderr[-2000:]}")
        out = json.load(open(outp))
    out["forces"] = np.asarray(out["forces"])
    return out


def _box_lines(cell):
    L = np.asarray(cell, float)
    return f"0 {L[0]:.17g} xlo xhi\n0 {L[1]:.17g} ylo yhi\n0 {L[2]:.17g} zlo zhi\n"


def lammps_eam(
    positions_A,
    cell_A,
    potential: str,
    n_steps: int = 0,
    temperature: float = 300.0,
    dt_ps: float = 0.002,
    mass: float = 196.96654,
    threads: int = 1,
) -> dict:
    """LAMMPS ``pair_style eam`` (``.eam``) or ``eam/alloy`` energy [eV], forces [eV/Å], steps/s."""
    x = np.mod(np.asarray(positions_A, float), np.asarray(cell_A, float))
    n = len(x)
    text = f"LAMMPS data from frame_atomistic\n\n{n} atoms\n1 atom types\n\n" + _box_lines(cell_A)
    text += f"\nMasses\n\n1 {mass:.17g}\n\nAtoms # atomic\n\n"
    text += "".join(f"{i + 1} 1 {p[0]:.17g} {p[1]:.17g} {p[2]:.17g}\n" for i, p in enumerate(x))
    alloy = not potential.endswith(".eam")
    cmds = [
        "units metal",
        "atom_style atomic",
        "boundary p p p",
        "atom_modify map array",
        "read_data {DATA}",
        f"pair_style {'eam/alloy' if alloy else 'eam'}",
        f"pair_coeff * * {potential} Au" if alloy else f"pair_coeff 1 1 {potential}",
        "neighbor 1.0 bin",
        "neigh_modify delay 0 every 10 check yes",
        "thermo_style custom step pe",
    ]
    setup = [
        f"velocity all create {temperature} 4928459 loop geom",
        "fix 1 all nve",
        f"timestep {dt_ps}",
        "thermo 1000000",
    ]
    return _run(cmds, text, n_steps, setup)


def lammps_propane(positions_nm, box_nm, n_steps: int = 0, temperature: float = 150.0, dt_fs: float = 2.0) -> dict:
    """LAMMPS united-atom propane: energy [kJ/mol], forces [kJ/(mol nm)], steps/s of NVE."""
    from .forcefield import PROPANE

    x = np.mod(np.asarray(positions_nm, float) * 10.0, np.asarray(box_nm, float) * 10.0)
    n = len(x)
    nm_ = n // 3
    text = (
        f"LAMMPS data from frame_atomistic\n\n{n} atoms\n{2 * nm_} bonds\n{nm_} angles\n2 atom types\n"
        f"1 bond types\n1 angle types\n\n" + _box_lines(np.asarray(box_nm) * 10.0)
    )
    text += f"\nMasses\n\n1 {PROPANE['mass']['CH3']}\n2 {PROPANE['mass']['CH2']}\n\nAtoms # molecular\n\n"
    text += "".join(
        f"{i + 1} {i // 3 + 1} {1 if i % 3 != 1 else 2} {p[0]:.17g} {p[1]:.17g} {p[2]:.17g}\n" for i, p in enumerate(x)
    )
    text += "\nBonds\n\n" + "".join(
        f"{2 * m + 1} 1 {3 * m + 1} {3 * m + 2}\n{2 * m + 2} 1 {3 * m + 2} {3 * m + 3}\n" for m in range(nm_)
    )
    text += "\nAngles\n\n" + "".join(f"{m + 1} 1 {3 * m + 1} {3 * m + 2} {3 * m + 3}\n" for m in range(nm_))
    kb = 0.5 * PROPANE["bond_k"] * KCAL_PER_KJ / 100.0  # kcal/(mol Å²), LAMMPS E = K (r - r0)²
    ka = 0.5 * PROPANE["angle_k"] * KCAL_PER_KJ  # kcal/(mol rad²)
    (e3, s3), (e2, s2) = PROPANE["lj"][("CH3", "CH3")], PROPANE["lj"][("CH2", "CH2")]
    e32, s32 = np.sqrt(e3 * e2), 0.5 * (s3 + s2)
    kc = PROPANE["r_cut_sigma"]
    cmds = [
        "units real",
        "atom_style molecular",
        "boundary p p p",
        "atom_modify map array",
        "read_data {DATA}",
        "bond_style harmonic",
        f"bond_coeff 1 {kb:.17g} {PROPANE['bond_r0'] * 10:.17g}",
        "angle_style harmonic",
        f"angle_coeff 1 {ka:.17g} {PROPANE['angle_theta0_deg']:.17g}",
        f"pair_style lj/cut {kc * 10 * max(s3, s2):.17g}",
        f"pair_coeff 1 1 {e3 * KCAL_PER_KJ:.17g} {s3 * 10:.17g} {kc * s3 * 10:.17g}",
        f"pair_coeff 2 2 {e2 * KCAL_PER_KJ:.17g} {s2 * 10:.17g} {kc * s2 * 10:.17g}",
        f"pair_coeff 1 2 {e32 * KCAL_PER_KJ:.17g} {s32 * 10:.17g} {kc * s32 * 10:.17g}",
        "pair_modify shift yes",
        "special_bonds lj 0.0 0.0 0.0",
        "neighbor 2.0 bin",
        "neigh_modify delay 0 every 5 check yes",
        "thermo_style custom step pe",
    ]
    setup = [
        f"velocity all create {temperature} 4928459 loop geom",
        "fix 1 all nve",
        f"timestep {dt_fs}",
        "thermo 1000000",
    ]
    out = _run(cmds, text, n_steps, setup)
    out["energy"] = out["energy"] / KCAL_PER_KJ
    out["forces"] = out["forces"] / KCAL_PER_KJ * 10.0
    return out
