"""The same MDPD model in LAMMPS (DPD-MESO: ``pair_style hybrid/overlay
mdpd/rhosum mdpd``, ``fix mvv/dpd``), for tests and benchmarks.

LAMMPS conventions matched (src/DPD-MESO/pair_mdpd_rhosum.cpp, pair_mdpd.cpp,
version 22 Jul 2025): density ρ_i = Σ_{j≠i} m_j w_Lucy(r_ij) with no self
term (m = 1 here); force f_ij = A ω_C + B(ρ_i+ρ_j)(1 − r/r_d) − γω_C²(v·e) +
σ ω_C ζ/√δt, σ = sqrt(2 k_BT γ): frame's ``mdpd`` term with
``kernel="lucy", force_weight="lammps"``. LAMMPS' energy tally is pairwise
(A r_c ω_C²/2 + B r_d (ρ_i+ρ_j) ω_d²/2), not the many-body U, so energies are
not compared; forces and the virial are.

The ``lammps`` wheel loads ``libmpi.so.12`` from the venv's ``lib/``: every
LAMMPS call here runs in a child Python process started with that folder on
LD_LIBRARY_PATH (``python -m frame_mdpd.lammps_peer``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

import numpy as np

from frame import peers
from frame.peers import lammps_env  # noqa: F401  (re-exported for the benchmarks)


def lammps_status() -> tuple[bool, str]:
    """(True, version) when the LAMMPS Python module with DPD-MESO loads, else (False, reason)."""
    return peers.lammps_status(packages=("DPD-MESO",))


def setup_commands(lengths, A, B, gamma, kT, r_c, r_d, seed, skin=0.3, dt=0.01, lam=0.5):
    L = lengths
    return [
        "units lj",
        "atom_style mdpd",
        "comm_modify vel yes",
        "atom_modify map array",
        f"region box block 0 {L[0]!r} 0 {L[1]!r} 0 {L[2]!r}",
        "create_box 1 box",
        "mass 1 1.0",
        f"pair_style hybrid/overlay mdpd/rhosum mdpd {kT!r} {r_c!r} {int(seed)}",
        f"pair_coeff 1 1 mdpd/rhosum {r_d!r}",
        f"pair_coeff 1 1 mdpd {A!r} {B!r} {gamma!r} {r_c!r} {r_d!r}",
        f"neighbor {skin!r} bin",
        "neigh_modify every 1 delay 0 check yes",
        f"timestep {dt!r}",
        f"fix 1 all mvv/dpd {lam!r}",
    ]


def _child(task: dict, out: str) -> None:
    from lammps import lammps

    lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    pos = np.load(task["positions"])
    n = len(pos)
    lmp.commands_list(
        setup_commands(
            task["lengths"],
            task["A"],
            task["B"],
            task["gamma"],
            task["kT"],
            task["r_c"],
            task["r_d"],
            task["seed"],
            task.get("skin", 0.3),
            task.get("dt", 0.01),
            task.get("lam", 0.5),
        )
    )
    lmp.create_atoms(n, list(range(1, n + 1)), [1] * n, pos.ravel().tolist())
    if task.get("velocities"):
        v = np.load(task["velocities"])
        vv = lmp.numpy.extract_atom("v")
        ids = lmp.numpy.extract_atom("id")
        vv[:] = v[ids - 1]
    lmp.commands_list(
        ["compute pv all pressure NULL virial", "thermo_style custom step temp c_pv", "thermo_modify norm no"]
    )
    res = {}
    if task["kind"] == "forces":
        lmp.command("run 0")
        ids = np.array(lmp.numpy.extract_atom("id")[:n])
        order = np.argsort(ids)
        res["forces"] = np.array(lmp.numpy.extract_atom("f")[:n])[order]
        res["rho"] = np.array(lmp.numpy.extract_atom("rho")[:n])[order]
        res["virial"] = np.array(lmp.numpy.extract_compute("pv", 0, 1)[:6])
    else:  # sampled run: pressure tensor series
        se = int(task["sample_every"])
        lmp.command(f"run {int(task['n_equil'])}")
        fn = os.path.join(os.path.dirname(out), "p_series.dat")
        lmp.commands_list(
            [
                "compute p all pressure thermo_temp",
                f"fix pav all ave/time {se} 1 {se} c_p[1] c_p[2] c_p[3] c_p[4] c_p[5] c_p[6] c_thermo_temp file {fn}",
                f"run {int(task['n_steps'])}",
            ]
        )
        lmp.command("unfix pav")
        data = np.loadtxt(fn, comments="#")
        res["series"] = data
    np.savez(out, **res)
    lmp.close()


def run(task: dict, positions, velocities=None, timeout=600) -> dict:
    """Run one task (``kind``: 'forces' or 'sample') in a child process; returns its arrays."""
    with tempfile.TemporaryDirectory() as tmp:
        pp = os.path.join(tmp, "pos.npy")
        np.save(pp, np.asarray(positions, float))
        task = dict(task, positions=pp)
        if velocities is not None:
            vp = os.path.join(tmp, "vel.npy")
            np.save(vp, np.asarray(velocities, float))
            task["velocities"] = vp
        out = os.path.join(tmp, "out.npz")
        tp = os.path.join(tmp, "task.json")
        with open(tp, "w") as fh:
            json.dump(task, fh)
        r = subprocess.run(
            [sys.executable, "-m", "frame_mdpd.lammps_peer", tp, out],
            env=lammps_env(),
            capture_output=True,
            text=True,
            timeout=timeout,
        )
        if r.returncode != 0:
            raise RuntimeError(f"LAMMPS child failed: {(r.stderr or r.stdout)[-2000:]}")
        with np.load(out) as d:
            return {k: d[k] for k in d.files}


def forces(positions, lengths, A=-40.0, B=25.0, r_c=1.0, r_d=0.75) -> dict:
    """LAMMPS conservative forces (γ = 0), densities and virial (xx yy zz xy xz yz) of one configuration."""
    return run(
        {
            "kind": "forces",
            "lengths": list(map(float, lengths)),
            "A": A,
            "B": B,
            "gamma": 0.0,
            "kT": 1.0,
            "r_c": r_c,
            "r_d": r_d,
            "seed": 1,
        },
        positions,
    )


def pressure_series(
    positions,
    lengths,
    velocities=None,
    A=-40.0,
    B=25.0,
    gamma=18.0,
    kT=1.0,
    r_c=1.0,
    r_d=0.75,
    dt=0.01,
    n_equil=0,
    n_steps=1000,
    sample_every=10,
    seed=1,
    skin=0.3,
    timeout=600,
) -> np.ndarray:
    """Pressure tensor series (columns step, pxx, pyy, pzz, pxy, pxz, pyz, T) of a LAMMPS run."""
    r = run(
        {
            "kind": "sample",
            "lengths": list(map(float, lengths)),
            "A": A,
            "B": B,
            "gamma": gamma,
            "kT": kT,
            "r_c": r_c,
            "r_d": r_d,
            "seed": seed,
            "dt": dt,
            "n_equil": n_equil,
            "n_steps": n_steps,
            "sample_every": sample_every,
            "skin": skin,
        },
        positions,
        velocities,
        timeout=timeout,
    )
    return r["series"]


if __name__ == "__main__":
    with open(sys.argv[1]) as fh:
        _child(json.load(fh), sys.argv[2])
