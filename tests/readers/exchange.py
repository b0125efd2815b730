#!/usr/bin/env python3
"""A state passed shaketray -> LAMMPS -> shaketray, compared (see run.sh).

Usage: exchange.py DIR, where DIR holds
  state.data   `shaketray export --lammps-data` (a placement at step 0, at rest);
  lammps.dump  LAMMPS, tests/lammps/in.crosscheck, 100 steps from state.data
               (columns id type mass diameter x y vx vy, frames at 0 and 100);
  ours/        `shaketray run --from-lammps state.data`, dumps at steps 0 and 100;
  back/        `shaketray run --from-lammps lammps.dump` (its last frame, step 100), to 200.

The tolerances are the LAMMPS cross-check's, read from kernel/tests/lammps_crosscheck.rs: the
loaded state (its step 0) within 1e-12, and after 100 steps within the tolerance of its
first stored step (500 steps), which bounds 100 steps since the engines' round-off
differences only grow with the steps. The files are read with the cross-check's own
readers (tests/lammps/reference.py).
"""
import json
import os
import re
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..", "..")
sys.path.insert(0, os.path.join(ROOT, "tests", "lammps"))
import reference as R  # noqa: E402


def tolerances():
    text = open(os.path.join(ROOT, "kernel", "tests", "lammps_crosscheck.rs")).read()
    table = text.split("const TOLERANCES")[1].split("];")[0]
    rows = re.findall(r"\((\d+),\s*([0-9.e+-]+),\s*([0-9.e+-]+)\)", table)
    return {int(s): (float(x), float(v)) for s, x, v in rows}


def shaketray_dump(path):
    """{step: (type0, radius, pos (N,2), vel (N,2))} of a shaketray dump.lammpstrj."""
    frames = {}
    lines = open(path).read().splitlines()
    i = 0
    while i < len(lines):
        assert lines[i] == "ITEM: TIMESTEP", lines[i]
        step, n = int(lines[i + 1]), int(lines[i + 3])
        assert lines[i + 8] == "ITEM: ATOMS id type x y z vx vy vz radius", lines[i + 8]
        rows = np.array([[float(x) for x in ln.split()] for ln in lines[i + 9:i + 9 + n]])
        assert (rows[:, 0] == np.arange(1, n + 1)).all()
        frames[step] = (rows[:, 1].astype(int) - 1, rows[:, 8], rows[:, 2:4], rows[:, 5:7])
        i += 9 + n
    return frames


def diff(a, b, w):
    """max |a - b| of positions (minimum image on the W-torus) and velocities."""
    dx = a[2] - b[2]
    dx = dx - w * np.round(dx / w)
    return float(np.abs(dx).max()), float(np.abs(a[3] - b[3]).max())


def main():
    d = sys.argv[1]
    tol = tolerances()
    loaded, stepped = tol[0], tol[min(s for s in tol if s > 0)]
    w, sp, x0, v0 = R.read_data(os.path.join(d, "state.data"))
    lmp = R.read_dump(os.path.join(d, "lammps.dump"))
    assert sorted(lmp) == [0, 100], sorted(lmp)
    t0, m0, d0, xl0, vl0 = lmp[0]
    failures = []

    def check(ok, what):
        print(("ok:   " if ok else "FAIL: ") + what)
        if not ok:
            failures.append(what)

    check((t0 == sp).all() and (xl0 == x0).all() and (vl0 == v0).all(),
          "LAMMPS read the exported data file exactly (%d atoms, W = %g cm)" % (len(sp), w))
    check((m0 == R.MASS[sp]).all() and (d0 == R.DIAM[sp]).all(),
          "LAMMPS has the masses and diameters of Table 1")
    ours = shaketray_dump(os.path.join(d, "ours", "dump.lammpstrj"))
    assert sorted(ours) == [0, 100], sorted(ours)
    lmp_frame = {s: (f[0], f[2] / 2, f[3], f[4]) for s, f in lmp.items()}
    dx, dv = diff(ours[0], lmp_frame[0], w)
    check(dx <= loaded[0] and dv <= loaded[1] and (ours[0][0] == sp).all(),
          "step 0: shaketray loaded the state LAMMPS loaded: |dx| %.2e cm, |dv| %.2e cm/s "
          "(tolerance %g, %g)" % (dx, dv, loaded[0], loaded[1]))
    dx, dv = diff(ours[100], lmp_frame[100], w)
    moved, sped = diff(lmp_frame[100], lmp_frame[0], w)
    check(dx <= stepped[0] and dv <= stepped[1],
          "step 100: shaketray vs LAMMPS: max |dx| %.2e cm, max |dv| %.2e cm/s (tolerance "
          "%g, %g; in these 100 steps the particles moved up to %.2e cm and changed speed by "
          "up to %.2e cm/s)" % (dx, dv, stepped[0], stepped[1], moved, sped))
    check(moved > 1e3 * stepped[0] and sped > 1e3 * stepped[1],
          "the 100 steps are a real test: motion 1000x above the tolerance")

    s = json.load(open(os.path.join(d, "back", "summary.json")))
    init = s["initial_state"]
    check(init["step"] == 100 and init["source"] == "dump frame 2 (the last)"
          and s["results"]["steps"] == 200,
          "shaketray started from LAMMPS's last frame at its step: %s, to step %d"
          % (init, s["results"]["steps"]))
    back = shaketray_dump(os.path.join(d, "back", "dump.lammpstrj"))
    check(sorted(back) == [100, 200], "the run from LAMMPS's frame dumps steps 100 and 200")
    dx, dv = diff(back[100], lmp_frame[100], w)
    check(dx <= loaded[0] and dv <= loaded[1] and (back[100][0] == sp).all(),
          "step 100: the state shaketray read is LAMMPS's: |dx| %.2e cm, |dv| %.2e cm/s"
          % (dx, dv))
    if failures:
        print("%d checks FAILED" % len(failures))
        sys.exit(1)


if __name__ == "__main__":
    main()
