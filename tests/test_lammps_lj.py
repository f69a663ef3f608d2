"""frame's cut-and-shift LJ against LAMMPS ``lj/cut`` + ``pair_modify shift yes``
on the same configuration (optional extra: lammps + mpich)."""

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import frame
from frame.peers import lammps_env, lammps_status

OK, WHY = lammps_status()
pytestmark = pytest.mark.skipif(not OK, reason=WHY)

SCRIPT = textwrap.dedent("""
    import json, sys
    import numpy as np
    from lammps import lammps
    d = json.load(open(sys.argv[1]))
    pos = np.array(d["positions"]); L = d["L"]
    lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    lmp.commands_string(f'''
    units lj
    atom_style atomic
    boundary p p p
    region box block 0 {L[0]} 0 {L[1]} 0 {L[2]}
    create_box 2 box
    mass * 1.0
    pair_style lj/cut 2.5
    pair_coeff 1 1 1.0 1.0 2.5
    pair_coeff 2 2 0.5 1.2 2.2
    pair_coeff 1 2 0.8 1.1 2.0
    pair_modify shift yes
    ''')
    for p, t in zip(pos, d["types"]):
        lmp.command(f"create_atoms {t + 1} single {p[0]:.17g} {p[1]:.17g} {p[2]:.17g} units box")
    lmp.commands_string('''
    compute pa all pressure NULL virial
    thermo_style custom step pe c_pa[1] c_pa[2] c_pa[3] c_pa[4] c_pa[5] c_pa[6]
    run 0
    ''')
    n = lmp.extract_global("nlocal")
    ids = np.array(lmp.numpy.extract_atom("id")[:n])
    f = np.array(lmp.numpy.extract_atom("f")[:n])[np.argsort(ids)]
    pe = lmp.get_thermo("pe") * lmp.get_natoms()  # LAMMPS lj units normalise pe per atom
    from lammps import LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR
    pv = np.array(lmp.numpy.extract_compute("pa", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR)).tolist()
    json.dump({"pe": pe, "forces": f.tolist(), "pressure_virial": pv}, open(sys.argv[2], "w"))
""")


def test_lj_energy_forces_virial_equal_lammps(tmp_path):
    rng = np.random.default_rng(5)
    pos, L = frame.fcc_lattice(4, 0.8)
    pos = (pos + rng.normal(scale=0.05, size=pos.shape)) % L
    types = rng.integers(0, 2, len(pos))
    (tmp_path / "in.json").write_text(json.dumps({"positions": pos.tolist(), "L": L.tolist(), "types": types.tolist()}))
    (tmp_path / "run.py").write_text(SCRIPT)
    subprocess.run(
        [sys.executable, str(tmp_path / "run.py"), str(tmp_path / "in.json"), str(tmp_path / "out.json")],
        env=lammps_env(),
        check=True,
        capture_output=True,
        timeout=300,
    )
    ref = json.loads((tmp_path / "out.json").read_text())
    s = frame.System(pos, frame.Box(L), types=types, type_names=["A", "B"])
    ff = frame.ForceField(
        [
            frame.Term(
                "lj_cut_shift",
                pairs={
                    ("A", "A"): {"epsilon": 1.0, "sigma": 1.0, "r_cut": 2.5},
                    ("B", "B"): {"epsilon": 0.5, "sigma": 1.2, "r_cut": 2.2},
                    ("A", "B"): {"epsilon": 0.8, "sigma": 1.1, "r_cut": 2.0},
                },
            )
        ]
    )
    st = frame.NumbaBackend().compile(s, ff, frame.VelocityVerlet(dt=0.001)).evaluate()
    assert st.potential_energy == pytest.approx(ref["pe"], rel=1e-10)
    np.testing.assert_allclose(st.forces, np.array(ref["forces"]), rtol=0, atol=1e-9 * np.abs(st.forces).max())
    # LAMMPS' virial pressure: W_ab / V in the order xx yy zz xy xz yz
    w = st.virial / s.box.volume
    mine = [w[0, 0], w[1, 1], w[2, 2], w[0, 1], w[0, 2], w[1, 2]]
    np.testing.assert_allclose(mine, ref["pressure_virial"], rtol=1e-8, atol=1e-10)
