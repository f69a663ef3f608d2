"""frame's H5MD output read by other tools: MDAnalysis (positions, box per
frame, time, observables in ``ts.data``) and pyh5md (observables as H5MD
time-dependent elements), each compared with an independent h5py read of the
file and with what frame itself recorded.

Reduced-unit files (lj, dpd, dem) carry no ``unit`` on the particle elements
(MDAnalysis rejects unknown unit strings) and are opened with
``convert_units=False``; SI files (``openmm`` units) are converted by
MDAnalysis (nm -> Angstrom). The particle group is ``all``, not MDAnalysis'
default ``trajectory``, and the files end in ``.h5``: MDAnalysis gets
``format="H5MD"``, ``topology_format="MINIMAL"`` and ``n_atoms``.
"""

from __future__ import annotations

import glob
import os

import h5py
import MDAnalysis as mda
import numpy as np
import pyh5md
import pytest

import frame
from frame.io.h5md import H5MDWriter, h5md_unit
from frame.observables import Observable


@pytest.fixture
def recorded(monkeypatch):
    """Every Observable that records during the test (what frame recorded, in memory)."""
    seen = []
    orig = Observable.record

    def record(self, state):
        if not any(o is self for o in seen):
            seen.append(self)
        return orig(self, state)

    monkeypatch.setattr(Observable, "record", record)
    return seen


def universe(path, convert_units=False):
    with h5py.File(path, "r") as f:
        n = f["particles/all/position/value"].shape[1]
    return mda.Universe(str(path), format="H5MD", topology_format="MINIMAL", n_atoms=n, convert_units=convert_units)


def check_trajectory(path, length_factor=1.0, convert_units=False):
    """MDAnalysis reads positions, dimensions, time and step of every frame as
    h5py reads them; box/edges is a time series in step with the positions."""
    with h5py.File(path, "r") as f:
        p = f["particles/all"]
        assert f["h5md"].attrs["version"].tolist() == [1, 1]
        assert f["h5md/modules/units"].attrs["version"].tolist() == [1, 0]
        pos = p["position/value"][()]
        steps, times = p["position/step"][()], p["position/time"][()]
        edges = p["box/edges"]
        assert isinstance(edges, h5py.Group)
        np.testing.assert_array_equal(edges["step"][()], steps)
        np.testing.assert_array_equal(edges["time"][()], times)
        L = edges["value"][()]
        obs = {f"{o}/{k}": f[f"observables/{o}/{k}/value"][()] for o in f["observables"] for k in f[f"observables/{o}"]}
    assert len(pos) >= 2 and L.shape == (len(pos), 3)
    u = universe(path, convert_units)
    assert len(u.trajectory) == len(pos) and u.atoms.n_atoms == pos.shape[1]
    for ts in u.trajectory:
        i = ts.frame
        np.testing.assert_allclose(ts.positions, pos[i] * length_factor, rtol=1e-6, atol=1e-6 * length_factor)
        np.testing.assert_allclose(ts.dimensions[:3], L[i] * length_factor, rtol=1e-6)
        np.testing.assert_array_equal(ts.dimensions[3:], [90.0, 90.0, 90.0])
        assert ts.data["step"] == steps[i]
        assert ts.time == pytest.approx(times[i])
        for key, val in obs.items():  # MDAnalysis maps observable row i to frame i
            if i < len(val):
                np.testing.assert_array_equal(ts.data[key], val[i])
    return pos, steps, L


def check_observable(path, recorded, obs_name, field):
    """pyh5md reads /observables/<obs>/<field> as a time element equal to
    frame's in-memory series (steps, times, values)."""
    o = [x for x in recorded if x.name == obs_name][-1]
    with pyh5md.File(str(path), "r") as f:
        el = pyh5md.element(f[f"observables/{obs_name}"], field)
        assert el.element_type == "TimeElement"
        np.testing.assert_array_equal(el.step[()], np.asarray(o.steps))
        np.testing.assert_array_equal(el.time[()], np.asarray(o.times))
        np.testing.assert_array_equal(el.value[()], np.asarray(o.array(field), dtype=np.float64))
        unit = el.value.attrs.get("unit", "")
    assert unit == h5md_unit(o.units.get(field, ""))
    assert len(o.steps) >= 2


def test_lj_fluid_trajectory_reads_in_mdanalysis_and_pyh5md(tmp_path, recorded):
    frame.scene("lj.fluid", n_cells=3, n_equil=20, n_steps=60, frame_every=20).run(out=str(tmp_path), progress=False)
    path = tmp_path / "trajectory.h5"
    pos, steps, L = check_trajectory(path)
    np.testing.assert_allclose(L, np.broadcast_to(frame.fcc_lattice(3, 0.8442)[1], L.shape), rtol=1e-12)
    check_observable(path, recorded, "thermo", "temperature")
    with h5py.File(path, "r") as f:
        assert f["h5md/modules/units"].attrs["system"] == "lj"
        assert f["observables/thermo/temperature/time"].attrs["unit"] == "tau"
        assert "unit" not in f["particles/all/position/value"].attrs  # reduced: no unit MDAnalysis could misread
    with pytest.raises(ValueError, match="readable units"):  # MDAnalysis asks for convert_units=False here
        universe(path, convert_units=True)


def test_mdpd_bulk_trajectory_reads_in_mdanalysis_and_pyh5md(tmp_path, recorded):
    pytest.importorskip("frame_mdpd")
    frame.scene("mdpd.bulk", L=3.0, scan="", n_warm=10, n_equil=20, n_steps=60, sample_every=10, frame_every=20).run(
        out=str(tmp_path), progress=False
    )
    path = tmp_path / "trajectory.h5"
    pos, steps, L = check_trajectory(path)
    np.testing.assert_array_equal(L, np.full(L.shape, 3.0))
    check_observable(path, recorded, "thermo", "pressure")


def test_dem_pressing_trajectory_reads_in_mdanalysis_and_pyh5md(tmp_path, recorded):
    pytest.importorskip("frame_dem")
    frame.scene(
        "dem.pressing",
        n_particles=60,
        n_contact=100,
        max_time=40.0,
        sample_every=100,
        frame_every=500,
        punch_speed=0.02,
    ).run(out=str(tmp_path), progress=False)
    path = tmp_path / "trajectory.h5"
    pos, steps, L = check_trajectory(path)
    with h5py.File(path, "r") as f:
        assert [b.decode() for b in f["particles/all/box"].attrs["boundary"]] == ["none"] * 3
    check_observable(path, recorded, "dem_pressing", "z_punch")
    z = [x for x in recorded if x.name == "dem_pressing"][-1].array("z_punch")
    assert z[-1] < z[0]  # the punch moved: the series is not a constant
    assert pos[:, :, 2].max() <= z[0] + 1.0  # particles inside the die (centres below the first punch + R)


def test_atomistic_trajectory_reads_in_mdanalysis(tmp_path, recorded):
    pytest.importorskip("frame_atomistic")
    cls = type(frame.scene("atomistic.propane.slab"))
    if "frame_every" not in {p.name for p in cls.parameters}:
        pytest.skip("atomistic scenes write no H5MD trajectory yet (no frame_every parameter)")
    frame.scene(
        "atomistic.propane.slab",
        n_molecules=120,
        lateral=2.2,
        n_equil=40,
        n_steps=80,
        sample_every=20,
        virial_every=5,
        test_area_every=5,
        frame_every=20,
    ).run(out=str(tmp_path), progress=False)
    files = [
        p for p in glob.glob(os.path.join(tmp_path, "**", "*.h5"), recursive=True) if "particles" in h5py.File(p, "r")
    ]
    assert files, "no H5MD trajectory written"
    check_trajectory(files[0], length_factor=10.0, convert_units=True)  # nm -> Angstrom


def test_si_units_are_converted_by_mdanalysis(tmp_path, recorded):
    """openmm units (nm, ps): units on value and time, converted by MDAnalysis."""
    pos, L = frame.fcc_lattice(3, 0.8442)
    sigma = 0.34
    s = frame.System(
        pos * sigma,
        frame.Box(L * sigma),
        units="openmm",
        masses=np.full(len(pos), 39.95),
        velocities=frame.maxwell_boltzmann(np.full(len(pos), 39.95), 1.0, 3),
    )
    sim = frame.Simulation(
        s,
        frame.ForceField([frame.lj_term(epsilon=1.0, sigma=sigma, r_cut=2.5 * sigma)]),
        frame.VelocityVerlet(dt=0.002),
        observables=[frame.Thermo(every=5, pressure=True)],
        trajectory=str(tmp_path / "t.h5"),
        trajectory_every=5,
    )
    sim.run(20)
    sim.close()
    path = tmp_path / "t.h5"
    with h5py.File(path, "r") as f:
        p = f["particles/all"]
        assert f["h5md/modules/units"].attrs["system"] == "SI"
        assert p["position/value"].attrs["unit"] == "nm" and p["position/time"].attrs["unit"] == "ps"
        assert p["velocity/value"].attrs["unit"] == "nm ps-1" and p["box/edges/value"].attrs["unit"] == "nm"
        assert f["observables/thermo/pressure/value"].attrs["unit"] == "kJ mol-1 nm-3"
        assert f["observables/thermo/temperature/value"].attrs["unit"] == "K"
        vel = p["velocity/value"][()]
    check_trajectory(path, length_factor=10.0, convert_units=True)
    u = universe(path, convert_units=True)
    assert u.trajectory.units["length"] == "nm" and u.trajectory.units["time"] == "ps"
    np.testing.assert_allclose(u.trajectory[1].velocities, vel[1] * 10.0, rtol=1e-6, atol=1e-5)
    check_observable(path, recorded, "thermo", "total_energy")


class _State:
    def __init__(self, step, box, pos):
        self.step, self.time, self.box, self.positions = step, 0.1 * step, box, pos
        self.images = np.zeros(pos.shape, dtype=np.int32)
        self.velocities = np.ones(pos.shape)


def test_changing_box_is_a_time_series(tmp_path):
    """A box that changes between frames (e.g. pressing or a barostat) is
    recorded per frame, and MDAnalysis gives each frame its own dimensions."""
    rng = np.random.default_rng(0)
    s = frame.System(rng.random((5, 3)) * 4.0, frame.Box([4.0, 4.0, 4.0]))
    w = H5MDWriter(tmp_path / "b.h5", s)
    boxes = [frame.Box([4.0, 4.0, 4.0 - 0.5 * k]) for k in range(4)]
    for k, b in enumerate(boxes):
        w.write_frame(_State(10 * k, b, rng.random((5, 3)) * 3.0))
    w.close()
    u = universe(tmp_path / "b.h5")
    got = np.array([ts.dimensions[:3].copy() for ts in u.trajectory])
    np.testing.assert_allclose(got, [b.lengths for b in boxes], rtol=1e-7)


def test_restart_appends_box_edges_in_step_with_positions(tmp_path, small_liquid, lj_ff):
    def make(restart=False):
        return frame.Simulation(
            small_liquid,
            lj_ff,
            frame.VelocityVerlet(dt=0.005),
            observables=[frame.Thermo(every=10)],
            trajectory=str(tmp_path / "t.h5"),
            trajectory_every=20,
            checkpoint=str(tmp_path / "c.h5"),
            checkpoint_every=100,
            restart=restart,
        )

    a = make()
    a.run(140)
    a.close()  # checkpoint at 100; frames 120, 140 are dropped on restart
    b = make(restart=True)
    b.run(60)
    b.close()
    with h5py.File(tmp_path / "t.h5", "r") as f:
        steps = f["particles/all/position/step"][()]
        np.testing.assert_array_equal(steps, np.arange(0, 161, 20))
        np.testing.assert_array_equal(f["particles/all/box/edges/step"][()], steps)
        np.testing.assert_array_equal(f["observables/thermo/temperature/step"][()], np.arange(0, 161, 10))
    check_trajectory(tmp_path / "t.h5")


def test_append_upgrades_a_file_with_fixed_box_edges(tmp_path):
    """Files of the earlier layout (fixed box/edges dataset, no units module)
    are converted when a run appends to them."""
    rng = np.random.default_rng(1)
    s = frame.System(rng.random((4, 3)) * 3.0, frame.Box([3.0, 3.0, 3.0]))
    path = tmp_path / "old.h5"
    w = H5MDWriter(path, s)
    for k in range(2):
        w.write_frame(_State(k, s.box, rng.random((4, 3))))
    del w.f["particles/all/box/edges"], w.f["h5md/modules"]
    w.f["particles/all/box"].create_dataset("edges", data=s.box.lengths)
    w.close()
    w = H5MDWriter(path, s, mode="a", truncate_step=1)
    w.write_frame(_State(2, s.box, rng.random((4, 3))))
    w.close()
    with h5py.File(path, "r") as f:
        np.testing.assert_array_equal(f["particles/all/box/edges/step"][()], [0, 1, 2])
        np.testing.assert_array_equal(f["particles/all/box/edges/value"][()], np.full((3, 3), 3.0))
        assert "units" in f["h5md/modules"]
    check_trajectory(path)


@pytest.mark.parametrize(
    "unit,expected",
    [
        ("kJ/(mol nm^3)", "kJ mol-1 nm-3"),
        ("nm/ps", "nm ps-1"),
        ("k_BT/r_c^3", "k_BT r_c-3"),
        ("epsilon/k_B", "epsilon k_B-1"),
        ("kg/m^3", "kg m-3"),
        ("(nm/ps)^2", "nm2 ps-2"),
        ("", ""),
        ("sqrt(m sigma_N R)", "sqrt(m sigma_N R)"),
    ],
)
def test_unit_strings_use_the_h5md_notation(unit, expected):
    assert h5md_unit(unit) == expected
