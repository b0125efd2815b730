#!/usr/bin/env python3
"""The dump files of one `shaketray run`, read by OVITO, ASE and Python's XML parser.

Usage: check.py RUN_DIR RUN_JSON START_DATA

RUN_DIR is a run with --dump lammps,xyz,vtk and snapshots; RUN_JSON what `run --json`
printed on stdout; START_DATA `shaketray export --lammps-data` of the same placement.

What the files must hold, and where the expected values come from:
  * counts, W, dt, diameters, the frame steps: the run's summary (--json);
  * frame 0: the exported data file (read by tests/lammps/reference.py, the cross-check's
    reader), exactly: the same placement, printed in the same shortest form;
  * the frames at the snapshot times: the snapshot CSVs (6 decimals);
  * every frame: the same numbers in all four readings (OVITO: LAMMPS dump, XYZ, PVD;
    ASE: XYZ; XML: VTP), to float64 round-off.
Every check fails loudly; nothing is skipped.
"""
import json
import os
import sys
import xml.etree.ElementTree as ET

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "lammps"))
import reference  # noqa: E402  (the cross-check's LAMMPS data file reader)

import ase  # noqa: E402
import ase.io  # noqa: E402
import ovito  # noqa: E402
from ovito.io import import_file  # noqa: E402

failures = []


def check(ok, what):
    if not ok:
        failures.append(what)
        print("FAIL:", what)


def close(a, b, tol, what):
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape:
        check(False, "%s: shapes %s vs %s" % (what, a.shape, b.shape))
        return
    err = float(np.abs(a - b).max()) if a.size else 0.0
    check(err <= tol, "%s: max difference %.3g > %.3g" % (what, err, tol))


def main():
    run, run_json, start_data = sys.argv[1:4]
    summary = json.load(open(run_json))
    check(summary == json.load(open(os.path.join(run, "summary.json"))),
          "run --json printed summary.json")
    s = summary["setup"]
    n_l, n_s = summary["counts"]["large"], summary["counts"]["small"]
    n = n_l + n_s
    w, dt = s["w"], s["dt"]
    radius_of = np.array([s["d_l"] / 2, s["d_s"] / 2])
    check(summary["dumps"] == ["dump.lammpstrj", "particles.xyz", "particles.pvd"],
          "summary lists the dumps: %s" % summary["dumps"])
    every = 2500  # --dump-every 0.25 s
    end = summary["results"]["steps"]
    steps = list(range(0, end + 1, every))
    times = [k * dt for k in steps]

    # What the frames must hold where it is known independently.
    w0, species, pos0, vel0 = reference.read_data(start_data)
    check(w0 == w and len(species) == n and (species == 0).sum() == n_l,
          "the exported placement is the run's tray and population")
    pos0 = np.column_stack([pos0, np.zeros(n)])
    vel0 = np.column_stack([vel0, np.zeros(n)])
    snaps = {}
    for e in summary["snapshots"]:
        rows = np.loadtxt(os.path.join(run, e["csv"]), delimiter=",", skiprows=1)
        check(list(open(os.path.join(run, e["csv"])).readline().strip().split(",")) ==
              ["species", "x_cm", "y_cm", "diameter_cm", "vx_cm_s", "vy_cm_s"],
              "snapshot CSV header")
        snaps[round(e["t"] / dt)] = rows
    check(sorted(snaps) == [0, 10000, 20000], "snapshots at 0, 1 and 2 s")
    radius = radius_of[species]

    # OVITO's number parser is not correctly rounded (1.8e-15 cm off seen at W = 10); the
    # others read every number back to its bits.
    def exact(name):
        return 1e-13 if name.startswith("OVITO") else 0.0

    def against_truth(name, k, step, p, v, r):
        close(r, radius, 1e-6, "%s frame %d: radii" % (name, k))
        if step == 0:
            close(p, pos0, exact(name), "%s frame 0: positions = the exported placement" % name)
            close(v, vel0, exact(name), "%s frame 0: velocities" % name)
        if step in snaps:
            rows = snaps[step]
            close(p[:, :2], rows[:, 1:3], 5e-7, "%s frame %d: positions = snapshot" % (name, k))
            close(v[:, :2], rows[:, 4:6], 5e-7, "%s frame %d: velocities = snapshot" % (name, k))
            close(2 * r, rows[:, 3], 1e-6, "%s frame %d: diameters = snapshot" % (name, k))

    readings = {}

    # OVITO: the LAMMPS dump.
    p = import_file(os.path.join(run, "dump.lammpstrj"))
    frames = p.source.num_frames
    check(frames == len(steps), "OVITO, LAMMPS dump: %d frames, expected %d" % (frames, len(steps)))
    got = []
    for k in range(frames):
        d = p.compute(k)
        check(d.particles.count == n, "OVITO, LAMMPS dump frame %d: %d particles" % (k, d.particles.count))
        check(d.attributes["Timestep"] == steps[k], "OVITO, LAMMPS dump frame %d: timestep" % k)
        check(tuple(d.cell.pbc) == (True, True, True), "OVITO, LAMMPS dump: pbc")
        close(np.diag(np.asarray(d.cell[...])[:, :3]), [w, w, 1.0], 0.0, "OVITO, LAMMPS dump: cell")
        ids = np.asarray(d.particles.identifiers)
        check((ids == np.arange(1, n + 1)).all(), "OVITO, LAMMPS dump: ids 1..N in order")
        check((np.asarray(d.particles.particle_types) - 1 == species).all(),
              "OVITO, LAMMPS dump frame %d: types 1 = L, 2 = S" % k)
        pp, vv, rr = (np.asarray(d.particles.positions), np.asarray(d.particles.velocities),
                      np.asarray(d.particles["Radius"]))
        against_truth("OVITO, LAMMPS dump", k, steps[k], pp, vv, rr)
        got.append((pp, vv, rr))
    readings["OVITO, LAMMPS dump"] = got
    print("OVITO %s read dump.lammpstrj: %d frames of %d particles (Timestep %d..%d), "
          "Position, Velocity, Radius, Particle Type" % (ovito.version_string, frames, n, steps[0], steps[-1]))

    # OVITO: the extended XYZ.
    p = import_file(os.path.join(run, "particles.xyz"))
    frames = p.source.num_frames
    check(frames == len(steps), "OVITO, XYZ: %d frames" % frames)
    got = []
    for k in range(frames):
        d = p.compute(k)
        check(d.particles.count == n, "OVITO, XYZ frame %d: count" % k)
        close(d.attributes["Time"], times[k], 1e-12, "OVITO, XYZ frame %d: Time" % k)
        check(tuple(d.cell.pbc) == (True, True, False), "OVITO, XYZ: pbc T T F")
        types = d.particles.particle_types
        names = [types.type_by_id(t).name for t in np.asarray(types)]
        check(names == [["L", "S"][sp] for sp in species], "OVITO, XYZ frame %d: species L, S" % k)
        pp, vv, rr = (np.asarray(d.particles.positions), np.asarray(d.particles.velocities),
                      np.asarray(d.particles["Radius"]))
        against_truth("OVITO, XYZ", k, steps[k], pp, vv, rr)
        got.append((pp, vv, rr))
    readings["OVITO, XYZ"] = got
    print("OVITO read particles.xyz: %d frames of %d particles, Time %g..%g s, pbc T T F, "
          "types L and S" % (frames, n, times[0], times[-1]))

    # ASE: the extended XYZ.
    images = ase.io.read(os.path.join(run, "particles.xyz"), index=":")
    check(len(images) == len(steps), "ASE: %d frames" % len(images))
    got = []
    for k, a in enumerate(images):
        check(len(a) == n, "ASE frame %d: count" % k)
        check(list(a.pbc) == [True, True, False], "ASE: pbc")
        close(a.cell.lengths(), [w, w, 1.0], 0.0, "ASE: cell")
        close(a.info["Time"], times[k], 1e-12, "ASE frame %d: Time" % k)
        check(a.info["Step"] == steps[k], "ASE frame %d: Step" % k)
        pp, vv, rr = a.get_positions(), a.arrays["velo"], a.arrays["radius"]
        against_truth("ASE", k, steps[k], pp, vv, rr)
        got.append((pp, vv, rr))
    readings["ASE, XYZ"] = got
    print("ASE %s read particles.xyz: %d frames of %d atoms (arrays: %s), info Time and Step"
          % (ase.__version__, len(images), n, ", ".join(sorted(images[0].arrays))))

    # The VTK files: the .pvd and each .vtp, with Python's XML parser.
    pvd = ET.parse(os.path.join(run, "particles.pvd")).getroot()
    check(pvd.get("type") == "Collection", "pvd: a VTK Collection")
    sets = pvd.findall("./Collection/DataSet")
    check([float(e.get("timestep")) for e in sets] == times, "pvd: the frame times")
    got = []
    for k, e in enumerate(sets):
        root = ET.parse(os.path.join(run, e.get("file"))).getroot()
        check(root.get("type") == "PolyData", "vtp %d: PolyData" % k)
        piece = root.find("./PolyData/Piece")
        check(int(piece.get("NumberOfPoints")) == n and int(piece.get("NumberOfVerts")) == n,
              "vtp %d: NumberOfPoints %s" % (k, piece.get("NumberOfPoints")))
        arrays = {}
        for a in piece.iter("DataArray"):
            values = np.array(a.text.split(), float)
            comps = int(a.get("NumberOfComponents", "1"))
            check(values.size == n * comps, "vtp %d: %s holds %d values" % (k, a.get("Name"), values.size))
            arrays[a.get("Name")] = values.reshape(n, comps) if comps > 1 else values
        check(sorted(arrays) == ["Points", "connectivity", "id", "offsets", "radius", "species", "velocity"],
              "vtp %d: arrays %s" % (k, sorted(arrays)))
        check((arrays["species"] == species).all(), "vtp %d: species" % k)
        check((arrays["offsets"] == np.arange(1, n + 1)).all(), "vtp %d: one vertex per point" % k)
        pp, vv, rr = arrays["Points"], arrays["velocity"], arrays["radius"]
        against_truth("VTP", k, steps[k], pp, vv, rr)
        got.append((pp, vv, rr))
    readings["XML, VTP"] = got
    print("Python's XML parser read particles.pvd: %d frames; each .vtp %d points with "
          "radius, species, id, velocity" % (len(sets), n))

    # OVITO: the .pvd collection (ParaView's time series) too.
    p = import_file(os.path.join(run, "particles.pvd"))
    check(p.source.num_frames == len(steps), "OVITO, PVD: %d frames" % p.source.num_frames)
    got = []
    for k in range(p.source.num_frames):
        d = p.compute(k)
        check(d.particles.count == n, "OVITO, PVD frame %d: count" % k)
        close(d.attributes.get("Time", -1), times[k], 1e-12, "OVITO, PVD frame %d: Time" % k)
        pp, rr = np.asarray(d.particles.positions), np.asarray(d.particles["Radius"])
        vv = np.asarray(d.particles["velocity"])
        against_truth("OVITO, PVD", k, steps[k], pp, vv, rr)
        got.append((pp, vv, rr))
    readings["OVITO, PVD"] = got
    print("OVITO read particles.pvd: %d frames of %d particles (Radius, velocity)" % (p.source.num_frames, n))

    # OVITO: the exported LAMMPS data file.
    d = import_file(start_data, atom_style="sphere").compute()
    check(d.particles.count == n, "OVITO, data file: count")
    close(d.particles.positions, pos0, exact("OVITO"), "OVITO, data file: positions")
    close(np.asarray(d.particles["Radius"]), radius, 1e-6, "OVITO, data file: radii")
    print("OVITO read the exported data file (atom_style sphere): %d particles" % d.particles.count)

    # Every reading holds the same frames.
    names = list(readings)
    for name in names[1:]:
        for k in range(len(steps)):
            for q, what, tol in [(0, "positions", 1e-12), (1, "velocities", 1e-12), (2, "radii", 1e-6)]:
                close(readings[name][k][q], readings[names[0]][k][q], tol,
                      "%s vs %s frame %d: %s" % (name, names[0], k, what))
    print("the %d readings agree on every frame" % len(names))
    if failures:
        print("%d checks FAILED" % len(failures))
        sys.exit(1)


if __name__ == "__main__":
    main()
