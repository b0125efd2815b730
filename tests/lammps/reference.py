#!/usr/bin/env python3
"""Independent O(N^2) numpy reference integrator of the shaketray model,
used to check that the LAMMPS setup (in.crosscheck) integrates exactly the
model and to size the tolerance of kernel/tests/lammps_crosscheck.rs.

Model (cgs), 2D periodic box [0, W)^2, no rotation, no gravity, no noise:
  m_i r_i'' = sum_j f_ij - mu_i (r_i' - v_tray(t)),  v_tray = (2 pi A nu sin(2 pi nu t), 0)
  f_ij = k (dr/d)(R_ij - d) - gamma_ij (v_i - v_j)  if d <= R_ij else 0
         (dr = r_i - r_j minimum image, R_ij = (D_i + D_j)/2)
  gamma_ij = -2 ln(e_ij) sqrt(k m_ij) / sqrt(pi^2 + ln(e_ij)^2)
  velocity Verlet: v += dt/2 F/m; r += dt v; F(r_{n+1}, v_{n+1/2}, t_{n+1}); v += dt/2 F/m

Usage:
  reference.py STATE.data DUMP [--nsteps N] [--every E] [variant flags]
prints, for every frame of the LAMMPS dump DUMP, the max |dx| (minimum image)
and max |dv| between LAMMPS and this integrator started from STATE.data.
The variant flags deliberately break the model (to show the comparison is
sensitive to them):
  --drive-at-tn      evaluate v_tray at t_n instead of t_{n+1} in the force
  --normal-damping   damp only the normal relative velocity
  --clip             clip attractive normal forces to zero
"""
import argparse
import math
import sys

import numpy as np

MASS = np.array([1.0, 0.025])
DIAM = np.array([1.0, 0.5])
MU = np.array([1.0, 1.0])
REST = np.array([[0.2, 0.5], [0.5, 0.9]])
K = 1.0e4
AMP = 10.0
FREQ = 2.0
DT = 1.0e-4


def gamma_table(mass=MASS, rest=REST, k=K):
    g = np.zeros((2, 2))
    for a in range(2):
        for b in range(2):
            mij = mass[a] * mass[b] / (mass[a] + mass[b])
            le = math.log(rest[a, b])
            g[a, b] = -2.0 * le * math.sqrt(k * mij) / math.sqrt(math.pi * math.pi + le * le)
    return g


def read_data(path):
    """LAMMPS data file (atom_style sphere) as written by make_state.py.
    Returns (box, species[0/1], pos (N,2), vel (N,2)) sorted by atom id."""
    lines = open(path).read().splitlines()
    box = None
    atoms, vels = {}, {}
    sec = None
    for ln in lines[1:]:
        s = ln.split("#")[0].strip()
        if not s:
            continue
        if s.endswith("xlo xhi"):
            lo, hi = map(float, s.split()[:2])
            box = (lo, hi)
            continue
        if s in ("Atoms", "Velocities"):
            sec = s
            continue
        if sec == "Atoms":
            f = s.split()
            atoms[int(f[0])] = (int(f[1]) - 1, float(f[4]), float(f[5]))
        elif sec == "Velocities":
            f = s.split()
            vels[int(f[0])] = (float(f[1]), float(f[2]))
    assert box[0] == 0.0
    ids = sorted(atoms)
    sp = np.array([atoms[i][0] for i in ids])
    pos = np.array([atoms[i][1:] for i in ids])
    vel = np.array([vels[i] for i in ids])
    return box[1], sp, pos, vel


def read_dump(path):
    """LAMMPS dump custom (id type mass diameter x y vx vy), sorted by id.
    Returns {step: (type0, mass, diam, pos, vel)}."""
    frames = {}
    with open(path) as fh:
        lines = fh.read().splitlines()
    i = 0
    while i < len(lines):
        if lines[i].startswith("ITEM: TIMESTEP"):
            step = int(lines[i + 1])
            n = int(lines[i + 3])
            cols = lines[i + 8].split()[2:]
            rows = np.array([[float(x) for x in l.split()] for l in lines[i + 9:i + 9 + n]])
            c = {name: rows[:, j] for j, name in enumerate(cols)}
            order = np.argsort(c["id"])
            frames[step] = (c["type"][order].astype(int) - 1, c["mass"][order],
                            c["diameter"][order],
                            np.stack([c["x"][order], c["y"][order]], 1),
                            np.stack([c["vx"][order], c["vy"][order]], 1))
            i += 9 + n
        else:
            i += 1
    return frames


class Model:
    def __init__(self, w, species, mass=MASS, diam=DIAM, mu=MU, rest=REST, k=K,
                 amp=AMP, freq=FREQ, dt=DT, drive_at_tn=False,
                 normal_damping=False, clip=False):
        self.w, self.dt, self.k, self.amp, self.freq = w, dt, k, amp, freq
        self.sp = np.asarray(species)
        self.m = mass[self.sp]
        self.mu = mu[self.sp]
        d = diam[self.sp]
        self.R = 0.5 * (d[:, None] + d[None, :])
        self.g = gamma_table(mass, rest, k)[self.sp[:, None], self.sp[None, :]]
        self.drive_at_tn = drive_at_tn
        self.normal_damping = normal_damping
        self.clip = clip
        self.dtfm = (0.5 * dt / self.m)[:, None]

    def vtray(self, t):
        return 2.0 * math.pi * self.amp * self.freq * math.sin(2.0 * math.pi * self.freq * t)

    def force(self, x, v, t):
        w = self.w
        dr = x[:, None, :] - x[None, :, :]
        dr -= w * np.round(dr / w)
        d = np.sqrt((dr * dr).sum(-1))
        np.fill_diagonal(d, 1.0e300)  # never touches itself; finite avoids inf*0
        touch = d <= self.R
        dv = v[:, None, :] - v[None, :, :]
        n = dr / np.where(touch, d, 1.0)[:, :, None]
        fel = self.k * (self.R - d)
        if self.normal_damping:
            vn = (dv * n).sum(-1)
            fn = fel - self.g * vn
            if self.clip:
                fn = np.maximum(fn, 0.0)
            fij = fn[:, :, None] * n
        else:
            if self.clip:
                vn = (dv * n).sum(-1)
                fn = np.maximum(fel - self.g * vn, 0.0)
                vt = dv - vn[:, :, None] * n
                fij = fn[:, :, None] * n - self.g[:, :, None] * vt
            else:
                fij = fel[:, :, None] * n - self.g[:, :, None] * dv
        fij = np.where(touch[:, :, None], fij, 0.0)
        f = fij.sum(1)
        vt = self.vtray(t)
        f[:, 0] -= self.mu * (v[:, 0] - vt)
        f[:, 1] -= self.mu * v[:, 1]
        return f

    def run(self, x, v, nsteps, report_every=None, step0=0):
        """Velocity Verlet; yields (step, x, v) at step0 and every report_every."""
        x = x.copy()
        v = v.copy()
        dt = self.dt
        f = self.force(x, v, step0 * dt)
        if report_every:
            yield step0, x.copy(), v.copy()
        for n in range(step0, step0 + nsteps):
            v += self.dtfm * f
            x += dt * v
            x -= self.w * np.floor(x / self.w)
            t = (n if self.drive_at_tn else n + 1) * dt
            f = self.force(x, v, t)
            v += self.dtfm * f
            if report_every and (n + 1) % report_every == 0:
                yield n + 1, x.copy(), v.copy()


def min_image(d, w):
    return d - w * np.round(d / w)


def compare(data, dump, nsteps=None, every=None, **variant):
    w, sp, x0, v0 = read_data(data)
    frames = read_dump(dump)
    steps = sorted(frames)
    if every is None:
        every = steps[1] - steps[0]
    if nsteps is None:
        nsteps = steps[-1]
    # sanity: LAMMPS read exactly our state and masses/diameters
    t0, m0, d0, xl, vl = frames[steps[0]]
    assert (t0 == sp).all()
    assert (m0 == MASS[sp]).all(), "LAMMPS masses differ from the model"
    assert (d0 == DIAM[sp]).all(), "LAMMPS diameters differ from the model"
    assert (xl == x0).all() and (vl == v0).all(), "step-0 dump != data file"
    model = Model(w, sp, **variant)
    out = []
    for step, x, v in model.run(x0, v0, nsteps, every):
        if step not in frames:
            continue
        _, _, _, xl, vl = frames[step]
        dx = np.abs(min_image(x - xl, w)).max()
        dv = np.abs(v - vl).max()
        out.append((step, dx, dv, np.abs(vl).max()))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("data")
    ap.add_argument("dump")
    ap.add_argument("--nsteps", type=int)
    ap.add_argument("--every", type=int)
    ap.add_argument("--drive-at-tn", action="store_true")
    ap.add_argument("--normal-damping", action="store_true")
    ap.add_argument("--clip", action="store_true")
    a = ap.parse_args()
    res = compare(a.data, a.dump, a.nsteps, a.every, drive_at_tn=a.drive_at_tn,
                  normal_damping=a.normal_damping, clip=a.clip)
    print("%6s %12s %12s %12s" % ("step", "max|dx|cm", "max|dv|cm/s", "max|v|"))
    for step, dx, dv, vmax in res:
        print("%6d %12.3e %12.3e %12.3e" % (step, dx, dv, vmax))


if __name__ == "__main__":
    sys.exit(main())
