"""Propane / propane–gold force field and builders: hand-computed single terms,
per-pair cut-and-shift continuity, forces = −∇E, LAMMPS on the same system,
NVE drift bound."""

import numpy as np
import pytest

import frame
import frame_atomistic as fa
from frame_atomistic.builders import molecules_per_nm3, propane_molecule
from frame_atomistic.forcefield import PROPANE
from frame_atomistic.lammps_ref import lammps_available, lammps_propane

REF = frame.OpenMMBackend("Reference")


def engine(system, ff, backend=REF):
    return backend.compile(system, ff, frame.VelocityVerlet(dt=0.002))


def energies(system, ff):
    eng = engine(system, ff)
    return eng.term_energies(), eng


# ------------------------------------------------------------ builders
def test_propane_geometry_and_packing():
    m = propane_molecule()
    assert np.isclose(np.linalg.norm(m[0] - m[1]), 0.154) and np.isclose(np.linalg.norm(m[2] - m[1]), 0.154)
    u, v = m[0] - m[1], m[2] - m[1]
    assert np.isclose(np.degrees(np.arccos(u @ v / (np.linalg.norm(u) * np.linalg.norm(v)))), 112.4)
    L = np.array([3.0, 3.0, 3.0])
    x = fa.pack_propane([0, 0, 0], L, L, density=600.0, seed=5)
    n = len(x) // 3
    assert n == round(molecules_per_nm3(600.0) * 27.0)
    s = fa.to_system(propane=x, box=L)
    d = s.box.minimum_image(x[:, None, :] - x[None, :, :])
    r = np.sqrt((d**2).sum(-1))
    mol = s.topology.molecules
    r[mol[:, None] == mol[None, :]] = np.inf
    assert r.min() >= 0.3
    # intramolecular geometry preserved, orientations random (mean CH3-CH3 direction ~ isotropic)
    xs = s.unwrapped_positions().reshape(n, 3, 3)
    assert np.allclose(np.linalg.norm(xs[:, 0] - xs[:, 1], axis=1), 0.154)
    ee = xs[:, 2] - xs[:, 0]
    ee /= np.linalg.norm(ee, axis=1)[:, None]
    assert np.abs((ee**2).mean(0) - 1 / 3).max() < 0.1
    assert s.topology.bonds.shape == (2 * n, 2) and s.topology.angles.shape == (n, 3)
    assert len(s.group("propane")) == 3 * n


def test_packing_refuses_impossible_density():
    L = np.array([2.0, 2.0, 2.0])
    with pytest.raises(frame.ValidationError, match="too high"):
        fa.pack_propane([0, 0, 0], L, L, density=1400.0, max_iter=20)


def test_gold_slab_and_slit_groups():
    slab = fa.gold_slab(size=(8, 8), layers=4)
    assert len(slab) == 256 and np.allclose(np.diag(slab.cell.array)[:2], 8 * 4.08 / np.sqrt(2))
    asm = fa.propane_gold_slit(size=(7, 7), b=3.0, seed=2)
    s = fa.to_system(asm)
    au = s.group("au")
    assert len(au) == 2 * 4 * 49
    assert len(s.group("au_fixed")) == len(s.group("au_thermostat")) == 4 * 49
    z = s.positions[:, 2]
    lo, hi = asm.info["surface_z"]
    # fixed atoms are the back layers, thermostatted ones face the liquid
    zf, zt = z[s.group("au_fixed")], z[s.group("au_thermostat")]
    dist_f = np.minimum(np.abs(zf - lo), np.abs(zf - hi))
    dist_t = np.minimum(np.abs(zt - lo), np.abs(zt - hi))
    assert dist_f.min() > dist_t.max() - 1e-9
    zp = z[s.group("propane")]
    assert zp.min() > lo + 0.2 and zp.max() < hi - 0.2


# ----------------------------------------------------- single terms vs hand
def two_molecules(sep=0.6):
    m = propane_molecule()
    a = m + np.array([2.0, 2.0, 2.0])
    b = m + np.array([2.0 + sep, 2.0, 2.0])
    return np.vstack([a, b])


def test_single_terms_against_hand_values():
    x = two_molecules(0.6)
    x[0] += np.array([-0.01, -0.02, 0.0])  # stretch/bend molecule 0
    L = np.array([4.5, 4.5, 4.5])
    s = fa.to_system(propane=x, box=L)
    e, _ = energies(s, fa.propane_forcefield())
    kb, r0 = PROPANE["bond_k"], PROPANE["bond_r0"]
    ka, th0 = PROPANE["angle_k"], np.deg2rad(PROPANE["angle_theta0_deg"])
    eb = sum(0.5 * kb * (np.linalg.norm(x[i] - x[j]) - r0) ** 2 for i, j in ((0, 1), (1, 2), (3, 4), (4, 5)))
    u, v = x[0] - x[1], x[2] - x[1]
    ea = 0.5 * ka * (np.arccos(u @ v / np.linalg.norm(u) / np.linalg.norm(v)) - th0) ** 2
    assert np.isclose(e["harmonic_bond"], eb, rtol=1e-10)
    assert np.isclose(e["harmonic_angle"], ea, rtol=1e-8, atol=1e-12)
    # LJ: only the 9 intermolecular pairs, each with its own parameters and shift
    lj = 0.0
    for i in range(3):
        for j in range(3, 6):
            ti, tj = ("CH2" if i == 1 else "CH3"), ("CH2" if j == 4 else "CH3")
            e3, e2 = PROPANE["lj"][("CH3", "CH3")][0], PROPANE["lj"][("CH2", "CH2")][0]
            eps = {("CH3", "CH3"): e3, ("CH2", "CH2"): e2}.get((ti, tj), np.sqrt(e3 * e2))
            sig = 0.3905
            r = np.linalg.norm(x[i] - x[j])
            rc = 2.5 * sig
            if r < rc:
                lj += 4 * eps * ((sig / r) ** 12 - (sig / r) ** 6) - 4 * eps * ((sig / rc) ** 12 - (sig / rc) ** 6)
    assert np.isclose(e["lj_molecular"], lj, rtol=1e-10)


def test_no_intramolecular_lj():
    x = propane_molecule() + 2.0
    x[2] = x[0] + np.array([0.05, 0.0, 0.0])  # 1-3 sites nearly on top of each other
    s = fa.to_system(propane=x, box=np.array([4.0, 4.0, 4.0]))
    e, _ = energies(s, frame.ForceField([fa.lj_term_molecular()]))
    assert e["lj_molecular"] == 0.0


def test_au_ch_pair_energy_and_no_au_au_lj():
    gold = np.array([[1.0, 1.0, 1.0], [1.3, 1.0, 1.0]])
    prop = propane_molecule() + np.array([1.0, 1.0, 1.4])
    s = fa.to_system(gold=gold, propane=prop, box=np.array([3.0, 3.0, 3.0]))
    e, _ = energies(s, frame.ForceField([fa.lj_term_molecular(gold=True)]))
    eps, sig = PROPANE["au_ch"]
    rc = 2.5 * sig
    ref = 0.0
    for g in gold:
        for p in prop:
            r = np.linalg.norm(g - p)
            if r < rc:
                ref += 4 * eps * ((sig / r) ** 12 - (sig / r) ** 6 - (sig / rc) ** 12 + (sig / rc) ** 6)
    assert np.isclose(e["lj_molecular"], ref, rtol=1e-10)


@pytest.mark.parametrize("pair", [("CH3", "CH3"), ("CH2", "CH2"), ("CH3", "CH2"), ("Au", "CH3"), ("Au", "CH2")])
def test_lj_continuous_at_each_pairs_cutoff(pair):
    sig = PROPANE["au_ch"][1] if "Au" in pair else 0.3905
    rc = 2.5 * sig
    L = np.array([4.0, 4.0, 4.0])

    def energy(r):
        # one site of each type: a molecule supplies CH3/CH2, gold the Au
        m = propane_molecule() + np.array([1.0, 1.0, 1.0])
        site = {"CH3": 0, "CH2": 1}
        if pair[0] == "Au":
            g = m[site[pair[1]]] + np.array([0.0, 0.0, r])
            s = fa.to_system(gold=g[None], propane=m, box=L)
            # only the chosen pair within range: place the other sites far by construction check
        else:
            m2 = m + np.array([0.0, 0.0, r]) - m[site[pair[1]]] + m[site[pair[0]]]
            s = fa.to_system(propane=np.vstack([m, m2]), box=L)
        e, _ = energies(s, frame.ForceField([fa.lj_term_molecular(gold=pair[0] == "Au")]))
        return e["lj_molecular"]

    # the pair's own contribution jumps by nothing across its cut-off: U(rc - δ) − U(rc + δ) → 0 as δ → 0
    d1 = energy(rc - 1e-6) - energy(rc + 1e-6)
    d2 = energy(rc - 1e-4) - energy(rc + 1e-4)
    assert abs(d1) < 1e-6 and abs(d2) < 1e-3 * 4 * 2 and abs(d1) < abs(d2) + 1e-12


def test_forces_are_minus_gradient():
    asm = fa.propane_gold_slit(size=(7, 7), b=2.2, seed=3)
    s = fa.to_system(asm)
    rng = np.random.default_rng(0)
    s.positions += rng.normal(scale=0.01, size=s.positions.shape)
    eng = engine(s, fa.propane_gold_forcefield())
    st = eng.evaluate(("energy", "forces"))
    x0 = s.unwrapped_positions()
    idx = rng.choice(s.n, 12, replace=False)
    h = 1e-5
    for i in idx:
        for a in range(3):
            e = []
            for sg in (1, -1):
                x = x0.copy()
                x[i, a] += sg * h
                eng.set_positions(x)
                e.append(eng.evaluate(("energy",)).potential_energy)
            fd = -(e[0] - e[1]) / (2 * h)
            assert abs(fd - st.forces[i, a]) < 1e-5 * max(1.0, abs(st.forces[i, a])), (i, a, fd, st.forces[i, a])


@pytest.mark.lammps
def test_propane_energy_and_forces_equal_lammps():
    if not lammps_available():
        pytest.skip("lammps does not import")
    L = np.array([3.0, 3.0, 3.0])
    x = fa.pack_propane([0, 0, 0], L, L, density=600.0, seed=2)
    s = fa.to_system(propane=x, box=L)
    st = engine(s, fa.propane_forcefield()).evaluate(("energy", "forces"))
    out = lammps_propane(s.unwrapped_positions(), L)
    assert abs(st.potential_energy - out["energy"]) < 1e-9 * abs(out["energy"])
    assert np.abs(st.forces - out["forces"]).max() < 1e-8 * np.abs(out["forces"]).max()


def test_nve_drift_liquid_propane_default_dt():
    """Bound: |drift| < 2e-4 kJ/mol/ps per site at dt = 2 fs (measured ~1e-5 here)."""
    L = np.array([2.6, 2.6, 2.6])
    x = fa.pack_propane([0, 0, 0], L, L, density=600.0, seed=4)
    s = fa.to_system(propane=x, box=L, temperature=150.0)
    cpu = frame.OpenMMBackend("CPU", threads=2)
    prep = frame.Simulation(
        s, fa.propane_forcefield(), frame.Langevin(dt=0.002, kT=1.2472, gamma=5.0, seed=1), backend=cpu
    )
    fa.minimize(prep)
    prep.run(1000)
    th = frame.Thermo(every=20)
    sim = frame.Simulation(
        prep.to_system(), fa.propane_forcefield(), frame.VelocityVerlet(dt=0.002), backend=cpu, observables=[th]
    )
    sim.run(2000)
    r = sim.results()
    assert abs(r["energy_drift"].value) < 2e-4, r["energy_drift"]
    assert 110 < r["temperature"].value < 190


def test_prewet_slit_has_a_flat_monolayer_on_each_wall():
    asm = fa.propane_gold_slit(size=(7, 7), b=3.0, prewet=True, seed=4)
    lo, hi = asm.info["surface_z"]
    n_mono = asm.info["n_monolayer"]
    z = asm.propane[: 3 * n_mono, 2]
    d = np.minimum(np.abs(z - lo), np.abs(z - hi))
    assert n_mono >= 2 and np.all((d > 0.3) & (d < 0.45))
    s = fa.to_system(asm)
    assert len(s.group("propane")) == len(asm.propane)


def test_native_and_custom_lj_paths_agree():
    """NonbondedForce + energy-only shift equals the all-custom path: energy, forces, FD virial."""
    asm = fa.propane_gold_slit(size=(7, 7), b=2.2, seed=5)
    s = fa.to_system(asm)
    out = []
    for native in (True, False):
        ff = frame.ForceField([fa.lj_term_molecular(gold=True, native=native)])
        st = engine(s, ff).evaluate(("energy", "forces", "virial"))
        out.append(st)
    a, b = out
    assert np.isclose(a.potential_energy, b.potential_energy, rtol=1e-10)
    assert np.abs(a.forces - b.forces).max() < 1e-8 * np.abs(b.forces).max()
    assert np.allclose(a.virial, b.virial, rtol=1e-6, atol=1e-6 * np.abs(b.virial).max())
