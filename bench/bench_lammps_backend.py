"""frame on LAMMPS against the same model as a plain LAMMPS input, side by side
in one run, and strong scaling of frame-on-LAMMPS from 1 to 2 ranks.

- LJ: fcc at rho* = 0.8442, velocities at T* = 1.44, r_c = 2.5 (shifted), skin
  0.3, NVE dt = 0.005; LAMMPS' usual list rule (check every step, rebuild on
  skin/2) in both. frame samples Thermo (T, E, pressure) every ``--every``
  steps; the plain input prints the same thermo at the same interval.
- MDPD: Lucy kernel, A = -40, B = 25, r_d = 0.75, rho = 6, fix mvv/dpd with
  gamma = 18, k_BT = 1, dt = 0.01, thermo every ``--every``.
- Slit: the propane–gold slit of ``atomistic.propane_gold.slit`` (EAM gold
  with fixed back layers and a Langevin bath, propane NVE, 2 fs) on LAMMPS (one
  rank) and on OpenMM's CPU platform (2 threads): atom-steps/s.
- Scaling: the frame LJ run under ``mpiexec -n 1`` and ``-n 2`` (child
  processes, same script), particle-steps/s of each.

Run:  .venv/bin/python bench/bench_lammps_backend.py [--lj-cells 20] [--mdpd-box 12.6] [--steps 500]
      [--out bench/results/lammps_backend.json]
Output: JSON with machine, versions, seconds and particle-steps/s of each, the
overhead (frame/plain - 1, from the best and from the median of the repeats),
the fraction of frame's wall time spent outside LAMMPS' run commands (frame's
own Python work: independent of the machine's run-to-run noise, which on a
shared 2-core VM is +-20 %), and the 2-rank speed-up.
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import time

import numpy as np

import frame
from frame.peers import lammps_env


def _time_plain(lmp, s, steps, warm):
    """Create the system's atoms in a set-up plain LAMMPS instance, warm up, time ``steps``."""
    lmp.create_atoms(
        s.n, list(range(1, s.n + 1)), [1] * s.n, s.positions.ravel().tolist(), s.velocities.ravel().tolist()
    )
    lmp.command(f"run {warm}")
    t0 = time.perf_counter()
    lmp.command(f"run {steps}")
    dt = time.perf_counter() - t0
    lmp.close()
    return {"seconds": dt, "particle_steps_per_second": s.n * steps / dt, "n": s.n}


def lj_system(ncell):
    pos, L = frame.fcc_lattice(ncell, 0.8442)
    return frame.System(pos, frame.Box(L), velocities=frame.maxwell_boltzmann(np.ones(len(pos)), 1.44, 87287))


def frame_lj(ncell, steps, every, warm=100):
    s = lj_system(ncell)
    sim = frame.Simulation(
        s,
        frame.ForceField([frame.lj_term(r_cut=2.5)]),
        frame.VelocityVerlet(dt=0.005),
        backend=frame.make_backend("lammps", skin=0.3),
        observables=[frame.Thermo(every=every, pressure=True)],
    )
    sim.run(warm)
    t0, l0 = time.perf_counter(), sim.engine.lammps_seconds
    sim.run(steps)
    dt = time.perf_counter() - t0
    inside = sim.engine.lammps_seconds - l0
    return {
        "seconds": dt,
        "particle_steps_per_second": s.n * steps / dt,
        "n": s.n,
        "ranks": sim.engine.n_ranks,
        "rank": sim.engine.rank,
        "outside_lammps_fraction": 1.0 - inside / dt,
    }


def plain_lj(ncell, steps, every, warm=100):
    from frame_lammps.runtime import load_lammps

    s = lj_system(ncell)
    lmp = load_lammps()(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    L = [float(x) for x in s.box.lengths]
    lmp.commands_string(f"""
units lj
atom_style atomic
atom_modify map array
region box block 0 {L[0]!r} 0 {L[1]!r} 0 {L[2]!r}
create_box 1 box
mass 1 1.0
pair_style lj/cut 2.5
pair_coeff 1 1 1.0 1.0 2.5
pair_modify shift yes
neighbor 0.3 bin
neigh_modify every 1 delay 0 check yes
timestep 0.005
fix 1 all nve
thermo_style custom step temp pe etotal press
thermo {every}
""")
    return _time_plain(lmp, s, steps, warm)


def mdpd_system(edge):
    rng = np.random.default_rng(3)
    L = np.array([edge] * 3)
    n = int(round(6 * L.prod()))
    return frame.System(rng.random((n, 3)) * L, frame.Box(L), velocities=rng.normal(0, 1, (n, 3)), units="dpd")


def frame_mdpd(edge, steps, every, warm=100):
    from frame_mdpd import DPDVelocityVerlet, mdpd_term

    s = mdpd_system(edge)
    sim = frame.Simulation(
        s,
        frame.ForceField([mdpd_term(kernel="lucy", force_weight="lammps")]),
        DPDVelocityVerlet(dt=0.01, gamma=18.0, seed=1),
        backend=frame.make_backend("lammps"),
        observables=[frame.Thermo(every=every, pressure=True)],
    )
    sim.run(warm)
    t0, l0 = time.perf_counter(), sim.engine.lammps_seconds
    sim.run(steps)
    dt = time.perf_counter() - t0
    inside = sim.engine.lammps_seconds - l0
    return {
        "seconds": dt,
        "particle_steps_per_second": s.n * steps / dt,
        "n": s.n,
        "outside_lammps_fraction": 1.0 - inside / dt,
    }


def plain_mdpd(edge, steps, every, warm=100):
    from frame_lammps.runtime import load_lammps

    s = mdpd_system(edge)
    L = [float(x) for x in s.box.lengths]
    lmp = load_lammps()(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    lmp.commands_string(f"""
units lj
atom_style mdpd
comm_modify vel yes
atom_modify map array
region box block 0 {L[0]!r} 0 {L[1]!r} 0 {L[2]!r}
create_box 1 box
mass 1 1.0
pair_style hybrid/overlay mdpd/rhosum mdpd 1.0 1.0 1234
pair_coeff 1 1 mdpd/rhosum 0.75
pair_coeff 1 1 mdpd -40.0 25.0 18.0 1.0 0.75
neighbor 0.3 bin
neigh_modify every 1 delay 0 check yes
timestep 0.01
fix 1 all mvv/dpd 0.5
compute pv all pressure NULL virial
thermo_style custom step temp pe c_pv[1] c_pv[2] c_pv[3]
thermo {every}
""")
    return _time_plain(lmp, s, steps, warm)


def slit(backend, cells, width, steps, every, warm=20):
    """The propane–gold slit (EAM gold, fixed back layers, Langevin bath on the gold,
    propane NVE) on one backend: atom-steps/s."""
    from frame.units import BOLTZMANN_KJ_PER_MOL_K as KB
    from frame_atomistic.builders import propane_gold_slit, to_system
    from frame_atomistic.forcefield import propane_gold_forcefield

    asm = propane_gold_slit(size=(cells, cells), b=width, seed=1)
    s = to_system(asm, temperature=150.0, seed=1)
    be = (
        frame.make_backend("lammps") if backend == "lammps" else frame.make_backend("openmm", platform="CPU", threads=2)
    )
    sim = frame.Simulation(
        s,
        propane_gold_forcefield(),
        frame.Langevin(dt=0.002, kT=KB * 150, gamma=2.0, group="au_thermostat", fixed="au_fixed", seed=1),
        backend=be,
        observables=[frame.Thermo(every=every)],
    )
    sim.engine.minimize(50.0)
    sim.run(warm)
    t0 = time.perf_counter()
    sim.run(steps)
    dt = time.perf_counter() - t0
    return {
        "seconds": dt,
        "atom_steps_per_second": s.n * steps / dt,
        "n": s.n,
        "steps": steps,
        "n_gold": int(len(s.group("au"))),
    }


def ranks_run(n_ranks, ncell, steps, every):
    mpiexec = os.path.join(os.path.dirname(sys.executable), "mpiexec")
    r = subprocess.run(
        [mpiexec, "-n", str(n_ranks), sys.executable, os.path.abspath(__file__), "--child", f"{ncell},{steps},{every}"],
        env=lammps_env(),
        capture_output=True,
        text=True,
        timeout=3600,
    )
    if r.returncode != 0:
        raise RuntimeError(r.stderr[-3000:])
    return json.loads(r.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--lj-cells", type=int, default=20, help="fcc cells per edge (N = 4 n^3; 20 -> 32 000)")
    ap.add_argument("--mdpd-box", type=float, default=12.6, help="MDPD box edge (N = 6 L^3; 12.6 -> 12 000)")
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--every", type=int, default=50, help="sampling / thermo interval [steps]")
    ap.add_argument("--repeats", type=int, default=4, help="repeats of each, in alternating order (best and median)")
    ap.add_argument("--slit-cells", type=int, default=25, help="propane-gold slit: Au(100) cells per edge (0: skip)")
    ap.add_argument("--slit-width", type=float, default=4.0, help="slit width [nm]")
    ap.add_argument("--slit-steps", type=int, default=100)
    ap.add_argument("--out", default="bench/results/lammps_backend.json")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        ncell, steps, every = map(int, a.child.split(","))
        r = frame_lj(ncell, steps, every)
        if r["rank"] == 0:
            print(json.dumps(r))
        return
    from frame_lammps.runtime import available

    ok, version = available()
    if not ok:
        sys.exit(f"LAMMPS unavailable: {version}")
    res = {
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "python": platform.python_version()},
        "lammps": version,
        "frame": frame.__version__,
        "steps": a.steps,
        "every": a.every,
    }
    for name, (fr, pl, size) in {
        "lj": (frame_lj, plain_lj, a.lj_cells),
        "mdpd": (frame_mdpd, plain_mdpd, a.mdpd_box),
    }.items():
        runs_f, runs_p = [], []
        for k in range(a.repeats):  # alternate the order: the machine's drift falls on both
            order = ((pl, runs_p), (fr, runs_f)) if k % 2 == 0 else ((fr, runs_f), (pl, runs_p))
            for fn, runs in order:
                runs.append(fn(size, a.steps, a.every))
        tf = np.array([r["seconds"] for r in runs_f])
        tp = np.array([r["seconds"] for r in runs_p])
        res[name] = {
            "frame_on_lammps": min(runs_f, key=lambda r: r["seconds"]),
            "plain_lammps": min(runs_p, key=lambda r: r["seconds"]),
            "seconds_frame": tf.tolist(),
            "seconds_plain": tp.tolist(),
            "overhead": float(tf.min() / tp.min() - 1.0),
            "overhead_median": float(np.median(tf) / np.median(tp) - 1.0),
            # the noise-free part: frame's own Python time around LAMMPS' run commands
            "outside_lammps_fraction": float(np.median([r["outside_lammps_fraction"] for r in runs_f])),
            "run_to_run_spread": float((max(tp.max(), tf.max()) - min(tp.min(), tf.min())) / tp.min()),
        }
        print(name, json.dumps(res[name]), flush=True)
    if a.slit_cells:
        ln = slit("lammps", a.slit_cells, a.slit_width, a.slit_steps, a.every)
        om = slit("openmm", a.slit_cells, a.slit_width, a.slit_steps, a.every)
        res["slit"] = {
            "lammps_1_rank": ln,
            "openmm_cpu_2_threads": om,
            "ratio_lammps_over_openmm": ln["atom_steps_per_second"] / om["atom_steps_per_second"],
        }
        print("slit", json.dumps(res["slit"]), flush=True)
    one = ranks_run(1, a.lj_cells, a.steps, a.every)
    two = ranks_run(2, a.lj_cells, a.steps, a.every)
    res["scaling_lj"] = {"one_rank": one, "two_ranks": two, "speedup": one["seconds"] / two["seconds"]}
    print("scaling", json.dumps(res["scaling_lj"]), flush=True)
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    with open(a.out, "w") as fh:
        json.dump(res, fh, indent=2)
    print("wrote", a.out)


if __name__ == "__main__":
    main()
