"""Tests of the Python binding (python/shaketray) over libshaketray.

Run: python3 -m pytest -q python/tests   (after cargo build --release -p shaketray-ffi)

With SHAKETRAY_TEST_INSTALLED=1 they test the package that pip installed instead, with the
checkout's python/ off the path (tests/install.sh).
"""

import ctypes
import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
INSTALLED = os.environ.get("SHAKETRAY_TEST_INSTALLED") == "1"
if not INSTALLED:
    sys.path.insert(0, str(HERE.parent))

import shaketray  # noqa: E402
from shaketray import STATUS, ShaketrayError, Simulation, default_params  # noqa: E402

ROOT = HERE.parent.parent


def golden(key):
    for line in (ROOT / "tests" / "golden" / "values.txt").read_text().splitlines():
        line = line.strip()
        if line and not line.startswith("#") and "=" in line:
            k, v = (s.strip() for s in line.split("=", 1))
            if k == key:
                return v
    raise KeyError(key)


def test_default_case_after_1000_steps_matches_the_golden_hash():
    sim = Simulation().set_area_fractions(0.30, 0.25, seed=1)
    assert len(sim) == 611 + 2037
    assert sim.state_hash == int(golden("paper_2d.placed.hash"), 16)
    sim.step(1000)
    print(f"hash = 0x{sim.state_hash:016x}")
    assert sim.state_hash == int(golden("paper_2d.steps_1000.hash"), 16)
    assert sim.step_count == 1000
    assert sim.time == pytest.approx(0.1)
    assert -1.0 <= sim.order_parameter(40) <= 1.0


def test_arrays_are_numpy_copies_of_the_right_shape():
    sim = Simulation().set_area_fractions(0.05, 0.05, seed=3)
    sim.step(20)
    n = len(sim)
    x, v, s = sim.positions, sim.velocities, sim.species
    assert x.shape == (n, 2) and x.dtype == np.float64
    assert v.shape == (n, 2) and v.dtype == np.float64
    assert s.shape == (n,) and s.dtype == np.uint8
    assert ((x >= 0.0) & (x < 40.0)).all()
    assert (s == shaketray.LARGE).sum() == 102 and (s == shaketray.SMALL).sum() == 407
    assert np.abs(v).max() > 0.0
    x[:] = -1.0  # a copy: the system is unaffected
    assert (sim.positions >= 0.0).all()


def test_errors_are_exceptions_with_the_librarys_message():
    p = default_params(2)
    p.species[shaketray.SMALL].mass = -2.0
    with pytest.raises(ShaketrayError) as e:
        Simulation(p, 3000)
    assert e.value.status == STATUS["INVALID_PARAMS"]
    assert e.value.status_name == "SHAKETRAY_STATUS_INVALID_PARAMS"
    assert e.value.detail == "mass m_S = -2 must be positive (> 0)"
    assert "mass m_S = -2 must be positive" in str(e.value)

    with pytest.raises(ShaketrayError, match="dimension = 5"):
        default_params(5)
    with pytest.raises(ShaketrayError) as e:
        Simulation().set_area_fractions(0.6, 0.5)
    assert e.value.status == STATUS["INVALID_ARGUMENT"]
    assert e.value.detail.startswith("rho_L + rho_S = 0.6 + 0.5 = 1.1")
    with pytest.raises(ShaketrayError) as e:
        Simulation(capacity=300_000)
    assert e.value.status == STATUS["CAPACITY_EXCEEDED"]
    with pytest.raises(ShaketrayError) as e:
        Simulation().set_random(300_000, 0)
    assert e.value.status == STATUS["CAPACITY_EXCEEDED"]
    with pytest.raises(TypeError):
        default_params(2, no_such_field=1)

    sim = Simulation().set_area_fractions(0.05, 0.05, seed=2)
    with pytest.raises(ShaketrayError) as e:
        sim.mean_large_spacing()
    assert e.value.status == STATUS["WRONG_DIMENSION"]
    with pytest.raises(ShaketrayError) as e:
        sim.order_parameter(0)
    assert e.value.status == STATUS["INVALID_ARGUMENT"]
    empty = Simulation(capacity=10)
    with pytest.raises(ShaketrayError) as e:
        empty.step(1)
    assert e.value.status == STATUS["NOT_READY"]
    sim.close()
    with pytest.raises(ValueError):
        sim.step(1)


def test_snapshots_round_trip_and_damage_is_refused():
    straight = Simulation().set_area_fractions(0.05, 0.05, seed=5)
    split = Simulation().set_area_fractions(0.05, 0.05, seed=5)
    split.step(100)
    snap = split.snapshot()
    assert len(snap) == 176 + 49 * len(split)

    other = Simulation().set_area_fractions(0.05, 0.05, seed=6)
    before = other.state_hash
    damaged = bytearray(snap)
    damaged[300] ^= 0x01
    with pytest.raises(ShaketrayError) as e:
        other.restore(damaged)
    assert e.value.status == STATUS["SNAPSHOT_CORRUPT"]
    assert "checksum" in e.value.detail
    with pytest.raises(ShaketrayError) as e:
        other.restore(snap[:-10])
    assert e.value.status == STATUS["SNAPSHOT_TRUNCATED"]
    with pytest.raises(ShaketrayError) as e:
        Simulation(dimension=1).set_block(8, 16).restore(snap)
    assert e.value.status == STATUS["SNAPSHOT_INCOMPATIBLE"]
    assert other.state_hash == before

    other.restore(snap)
    other.step(100)
    straight.step(200)
    assert other.state_hash == straight.state_hash

    again = Simulation.from_snapshot(snap)
    assert again.state_hash == split.state_hash and again.step_count == 100


def test_the_1d_meter():
    p = default_params(1, meter_start=0.002, meter_end=0.005)
    sim = Simulation(p).set_block(8, 16)
    assert sim.dimension == 1
    assert sim.large_spacing() == pytest.approx(1.0)
    with pytest.raises(ShaketrayError) as e:
        sim.mean_large_spacing()
    assert e.value.status == STATUS["NO_VALUE"]
    sim.step(100)
    assert sim.meter_samples == 31
    assert 0.9 < sim.mean_large_spacing() < 1.1
    assert sim.msd() >= 0.0
    assert sim.positions.shape == (24, 1)
    with pytest.raises(ShaketrayError) as e:
        sim.order_parameter(40)
    assert e.value.status == STATUS["WRONG_DIMENSION"]


def test_a_1d_run_stopped_inside_the_window_continues_with_its_meter():
    p = default_params(1, meter_start=0.002, meter_end=0.005)  # steps 20..=50
    whole = Simulation(p).set_block(8, 16)
    whole.step(100)
    part = Simulation(p).set_block(8, 16)
    part.step(35)
    snap, meter = part.snapshot(), part.meter_state()
    part.step(1)
    late = part.meter_state()

    resumed = Simulation.from_snapshot(snap, params=p)
    restarted = resumed.meter_samples
    with pytest.raises(ShaketrayError) as e:
        resumed.restore_meter(late)
    assert e.value.status == STATUS["SNAPSHOT_INCOMPATIBLE"]
    assert "another step" in e.value.detail
    assert resumed.meter_samples == restarted
    resumed.restore_meter(meter)
    resumed.step(65)
    assert resumed.state_hash == whole.state_hash
    assert resumed.meter_samples == whole.meter_samples == 31
    assert resumed.mean_large_spacing() == whole.mean_large_spacing()
    assert resumed.msd() == whole.msd()


def test_explicit_states():
    species = [0, 1, 1]
    pos = [[1.0, 1.0], [5.0, 5.0], [-3.0, 41.5]]
    vel = [[0.5, 0.0], [0.0, -0.5], [1.0, 1.0]]
    sim = Simulation().set_state(species, pos, vel, step=42)
    assert sim.step_count == 42
    assert np.allclose(sim.positions, [[1.0, 1.0], [5.0, 5.0], [37.0, 1.5]])
    assert (sim.velocities == np.array(vel)).all()
    with pytest.raises(ShaketrayError, match=r"species\[1\] = 3"):
        sim.set_state([0, 3, 1], pos, vel)
    with pytest.raises(ValueError):
        sim.set_state(species, pos[:2], vel)
    sim.step(5)
    assert sim.step_count == 47


def test_distinct_simulations_step_on_different_threads_at_once():
    def run(seed):
        sim = Simulation().set_area_fractions(0.05, 0.05, seed=seed)
        sim.step(100)
        return sim.state_hash

    alone = [run(s) for s in (1, 2, 3)]
    together = [None] * 3

    def work(i):
        together[i] = run(i + 1)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert together == alone


def test_params_and_counters():
    p = default_params(2)
    assert (p.box_size, p.dt, p.species[0].diameter, p.restitution[0][1]) == (40.0, 1e-4, 1.0, 0.5)
    assert shaketray.counts_for_area_fractions(0.30, 0.25) == (611, 2037)
    sim = Simulation(p).set_area_fractions(0.05, 0.05)
    sim.step(10)
    got = sim.params
    assert got.box_size == 40.0 and got.meter_end == 200.0
    assert got.size == ctypes.sizeof(shaketray.Params)
    c = sim.counters
    assert c["neighbour_builds"] >= 1 and c["placement_iterations"] >= 0
    info = sim.info
    assert (info["dimension"], info["ready"], info["step"]) == (2, True, 10)
    assert info["large"] + info["small"] == info["particles"] == len(sim) == 102 + 407
    assert info["capacity"] == 8192 and info["meter_samples"] == 0
    sim.order_parameter(40)
    t = sim.profile
    assert (t["steps"], t["order_parameter_calls"]) == (10, 1)
    phases = t["neighbour_seconds"] + t["force_seconds"] + t["integration_seconds"]
    assert 0.0 < phases <= t["step_seconds"] and t["placement_seconds"] > 0.0
    assert "Simulation 2D" in repr(sim)
    assert shaketray.version()


def _library_in_a_fresh_process(env, cwd):
    code = "import shaketray; print(shaketray.library_path())"
    if not INSTALLED:
        env["PYTHONPATH"] = str(HERE.parent)
    return subprocess.run(
        [sys.executable, "-c", code], cwd=cwd, env=env, capture_output=True, text=True
    )


def test_the_environment_variable_overrides_where_the_library_is_found(tmp_path):
    copy = tmp_path / "elsewhere" / "libshaketray.so"
    copy.parent.mkdir()
    copy.write_bytes(Path(shaketray.library_path()).read_bytes())
    env = {k: v for k, v in os.environ.items() if k != "SHAKETRAY_LIB"}
    out = _library_in_a_fresh_process(dict(env), tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == str(shaketray.library_path())
    for given in (copy, copy.parent):  # the file, or the folder holding it
        out = _library_in_a_fresh_process(dict(env, SHAKETRAY_LIB=str(given)), tmp_path)
        assert out.returncode == 0, out.stderr
        assert out.stdout.strip() == str(copy)
    out = _library_in_a_fresh_process(
        dict(env, SHAKETRAY_LIB="/nonexistent/libshaketray.so"), tmp_path
    )
    assert out.returncode != 0
    assert "SHAKETRAY_LIB" in out.stderr


def test_an_older_smaller_params_struct_gets_the_defaults_for_the_rest():
    # As a program built against an older header: its struct ends before the placement
    # fields, and says so in its size; the library reads only those bytes.
    class OldParams(ctypes.Structure):
        _fields_ = [f for f in shaketray.Params._fields_ if not f[0].startswith("placement")]

    old = OldParams(size=ctypes.sizeof(OldParams))
    assert ctypes.sizeof(OldParams) + 16 == ctypes.sizeof(shaketray.Params)
    lib = shaketray._lib
    as_params = ctypes.cast(ctypes.pointer(old), ctypes.POINTER(shaketray.Params))
    assert lib.shaketray_params_default(2, as_params) == 0
    assert (old.size, old.box_size) == (ctypes.sizeof(OldParams), 40.0)
    old.box_size = 30.0
    handle = ctypes.c_void_p()
    assert lib.shaketray_new(as_params, 100, ctypes.byref(handle)) == 0
    now = shaketray.Params()
    assert lib.shaketray_get_params(handle, ctypes.byref(now)) == 0
    assert (now.box_size, now.placement_tolerance, now.placement_max_iterations) == (30.0, 0.01, 100000)
    lib.shaketray_free(handle)
    # A larger, newer struct is refused.
    p = default_params(2)
    p.size += 8
    with pytest.raises(ShaketrayError) as e:
        Simulation(p)
    assert e.value.status == STATUS["UNKNOWN_STRUCT_SIZE"]


@pytest.mark.skipif(not INSTALLED, reason="tests the package pip installed")
def test_the_installed_package_carries_its_library_and_type_marker():
    package = Path(shaketray.__file__).resolve().parent
    assert HERE.parent not in package.parents and package != HERE.parent / "shaketray"
    assert "SHAKETRAY_LIB" not in os.environ
    assert Path(shaketray.library_path()).parent == package
    assert (package / "py.typed").is_file()
    from importlib.metadata import requires, version

    assert version("shaketray") == shaketray.version()
    assert any(r.split(";")[0].strip() == "numpy" for r in requires("shaketray") or [])
