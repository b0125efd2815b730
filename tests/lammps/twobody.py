#!/usr/bin/env python3
"""Two-body validation of the LAMMPS setup (in.crosscheck) before trusting it.

Runs in.crosscheck (tray friction and drive switched off: -var muL 0 -var muS 0
-var A 0) on four isolated pairs in a 40 cm box, dumping every step:
  SS, LS, LL head-on (relative speed 20 cm/s along x) and one SS oblique
  collision (impact parameter R/2), then checks against the damped linear
  spring  m_ij x'' = -k x - gamma_ij x'  (Eq. 1 inverts to e = e_ij exactly
  at the continuum level; contact lasts pi/omega_d, omega_d = omega0 sqrt(1-zeta^2),
  zeta = -ln e / sqrt(pi^2 + ln^2 e)):
  * LAMMPS' pair gammas equal Eq. 1 (read back from the log),
  * measured restitution and contact duration vs the continuum values
    (relative differences must be below omega0*dt: time-discretisation
    effects, the contact starts and ends between steps),
  * maximum overlap vs the continuum value (checks F = k * overlap),
  * the full trajectories of all 8 particles vs reference.py (round-off).

Usage: twobody.py [workdir]   (needs `lmp` on PATH; apt-get install lammps)
"""
import math
import os
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import reference as R  # noqa: E402

W = 40.0
V0 = 10.0
NSTEPS = 1200


def pairs():
    # (type_a, type_b, y, impact parameter as a fraction of R)
    return [(1, 1, 5.0, 0.0), (0, 1, 15.0, 0.0), (0, 0, 25.0, 0.0), (1, 1, 35.0, 0.5)]


def write_state(path):
    sp, pos, vel = [], [], []
    for a, b, y, b_frac in pairs():
        rr = 0.5 * (R.DIAM[a] + R.DIAM[b])
        # start with a 0.02 cm gap
        dx = math.sqrt((rr + 0.02) ** 2 - (b_frac * rr) ** 2)
        sp += [a, b]
        pos += [[10.0, y], [10.0 + dx, y + b_frac * rr]]
        vel += [[V0, 0.0], [-V0, 0.0]]
    sp, pos, vel = np.array(sp), np.array(pos), np.array(vel)
    with open(path, "w") as fh:
        fh.write("two-body validation\n\n%d atoms\n2 atom types\n\n" % len(sp))
        fh.write("0 %r xlo xhi\n0 %r ylo yhi\n-0.5 0.5 zlo zhi\n\nAtoms # sphere\n\n" % (W, W))
        for i in range(len(sp)):
            fh.write("%d %d %.17g 1 %.17g %.17g 0\n" % (i + 1, sp[i] + 1, R.DIAM[sp[i]], *pos[i]))
        fh.write("\nVelocities\n\n")
        for i in range(len(sp)):
            fh.write("%d %.17g %.17g 0 0 0 0\n" % (i + 1, *vel[i]))
    return sp


def main():
    work = sys.argv[1] if len(sys.argv) > 1 else "."
    os.makedirs(work, exist_ok=True)
    data = os.path.join(work, "twobody.data")
    dump = os.path.join(work, "dump.twobody")
    log = os.path.join(work, "log.twobody")
    sp = write_state(data)
    subprocess.run(["lmp", "-in", os.path.join(HERE, "in.crosscheck"), "-screen", "none",
                    "-log", log, "-var", "data", data, "-var", "dumpfile", dump,
                    "-var", "nsteps", str(NSTEPS), "-var", "dumpevery", "1",
                    "-var", "A", "0", "-var", "muL", "0", "-var", "muS", "0"], check=True)
    frames = R.read_dump(dump)
    steps = sorted(frames)
    ok = True

    # gammas as LAMMPS received them (pair_coeff lines echoed in the log)
    g = R.gamma_table()
    got = {}
    for ln in open(log):
        f = ln.split()
        if len(f) > 5 and f[0] == "pair_coeff" and f[3] == "hooke" and "$" not in ln:
            got[(int(f[1]) - 1, int(f[2]) - 1)] = float(f[5])
    for (a, b), val in sorted(got.items()):
        print("gamma[%d][%d]: LAMMPS %.17g  Eq.1 %.17g  rel.diff %.1e"
              % (a, b, val, g[a, b], abs(val / g[a, b] - 1)))
        ok &= abs(val / g[a, b] - 1) < 1e-15  # round-off only (a few ulp)

    print("%-8s %9s %9s %9s | %6s %7s | %10s %10s" % (
        "pair", "e_meas", "e_model", "rel.err", "tc/dt", "pi/wd/dt", "max_ovl", "continuum"))
    for p, (a, b, y, bf) in enumerate(pairs()):
        i, j = 2 * p, 2 * p + 1
        ma, mb = R.MASS[a], R.MASS[b]
        mij = ma * mb / (ma + mb)
        rr = 0.5 * (R.DIAM[a] + R.DIAM[b])
        dists, vrel = [], []
        for s in steps:
            x, v = frames[s][3], frames[s][4]
            dists.append(np.linalg.norm(x[j] - x[i]))
            vrel.append(v[j] - v[i])
        dists = np.array(dists)
        inc = dists < rr
        tc = inc.sum()
        w0 = math.sqrt(R.K / mij)
        le = math.log(R.REST[a, b])
        zeta = -le / math.sqrt(math.pi ** 2 + le ** 2)
        wd = w0 * math.sqrt(1 - zeta ** 2)
        tstar = math.atan2(math.sqrt(1 - zeta ** 2), zeta) / wd
        xmax = (2 * V0 / wd) * math.exp(-zeta * w0 * tstar) * math.sin(wd * tstar)
        if bf == 0.0:
            e_meas = vrel[-1][0] / vrel[0][0] * -1.0
            rel = abs(e_meas / R.REST[a, b] - 1)
            print("%-8s %9.6f %9.6f %9.2e | %6d %7.1f | %10.6f %10.6f" % (
                "LS"[a] + "LS"[b] + " head", e_meas, R.REST[a, b], rel, tc,
                math.pi / wd / R.DT, rr - dists.min(), xmax))
            # time discretisation (contact starts/ends between steps; the
            # damping force switches on/off at step boundaries): all relative
            # deviations from the continuum must be O(omega0 dt)
            eps = w0 * R.DT
            ok &= rel < eps
            ok &= abs(tc * R.DT * wd / math.pi - 1) < eps + R.DT * wd / math.pi
            ok &= abs((rr - dists.min()) / xmax - 1) < eps
        else:
            print("%-8s oblique: relative velocity before %s after %s, %d steps in contact" % (
                "LS"[a] + "LS"[b], vrel[0], vrel[-1], tc))

    # full trajectory vs the reference integrator
    w, sp2, x0, v0 = R.read_data(data)
    model = R.Model(w, sp2, mu=np.zeros(2), amp=0.0)
    worst = (0.0, 0.0)
    for s, x, v in model.run(x0, v0, NSTEPS, 1):
        dx = np.abs(R.min_image(x - frames[s][3], w)).max()
        dv = np.abs(v - frames[s][4]).max()
        worst = (max(worst[0], dx), max(worst[1], dv))
    print("LAMMPS vs reference over %d steps: max|dx| %.2e cm, max|dv| %.2e cm/s" % (NSTEPS, *worst))
    ok &= worst[0] < 1e-12 and worst[1] < 1e-10
    print("two-body check:", "PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
