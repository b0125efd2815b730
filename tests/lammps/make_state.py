#!/usr/bin/env python3
"""Deterministic dense initial state for the LAMMPS cross-check.

Writes a LAMMPS data file (atom_style sphere, 2D, periodic box [0, W)^2).

* species L (LAMMPS type 1): mass 1 g, diameter 1 cm
* species S (LAMMPS type 2): mass 0.025 g, diameter 0.5 cm
* N_a = round(rho_a * 4 W^2 / (pi D_a^2)); W = 10, rho_L = 0.30, rho_S = 0.50
  -> 38 L + 255 S (total area fraction 0.80)
* atom ids: L first (1..N_L), then S; fixture id = LAMMPS id - 1.

Method: uniform random placement (fixed seed), then FIRE minimisation of the
harmonic overlap energy  U = sum_pairs (R_ij*(1+INFLATE) - d_ij)^2 / 2  with
contact distances inflated by INFLATE = 0.5 %, until every inflated overlap is
below INFLATE*R_ij/2; so with the true diameters every pair has a gap of at
least INFLATE*R_ij/2 (no overlap at all at step 0). Velocities: Gaussian, std VSTD
cm/s per component, fixed seed, centre-of-mass velocity NOT removed (the
tray friction acts on absolute velocities anyway).

Only numpy is needed. Output is bit-reproducible for a given numpy version
(the generator is numpy.random.default_rng(seed), PCG64), and the data file
holds every float with 17 significant digits, so LAMMPS reads exactly these
doubles.
"""
import argparse
import math
import sys

import numpy as np

MASS = (1.0, 0.025)
DIAM = (1.0, 0.5)
INFLATE = 5.0e-3


def counts(w, rho_l, rho_s):
    n_l = round(rho_l * 4.0 * w * w / (math.pi * DIAM[0] ** 2))
    n_s = round(rho_s * 4.0 * w * w / (math.pi * DIAM[1] ** 2))
    return n_l, n_s


def min_image(d, w):
    return d - w * np.round(d / w)


def overlaps(pos, diam, w, scale):
    dr = min_image(pos[:, None, :] - pos[None, :, :], w)
    d = np.sqrt((dr ** 2).sum(-1))
    np.fill_diagonal(d, np.inf)
    rr = 0.5 * (diam[:, None] + diam[None, :]) * scale
    return dr, d, rr


def relax(pos, diam, w, max_iter=200000):
    """FIRE minimisation of the inflated harmonic overlap energy.

    Stops once every inflated overlap is below INFLATE*R_ij/2, i.e. every
    pair has a true gap of at least INFLATE*R_ij/2 > 0.
    """
    scale = 1.0 + INFLATE
    dt, dt_max = 0.05, 0.3
    alpha0, alpha = 0.1, 0.1
    n_pos = 0
    v = np.zeros_like(pos)
    for it in range(max_iter):
        dr, d, rr = overlaps(pos, diam, w, scale)
        ov = np.where(d < rr, rr - d, 0.0)
        if (ov <= 0.5 * INFLATE * rr / scale).all():
            return pos, it
        f = ((ov / np.where(d > 0, d, 1.0))[:, :, None] * dr).sum(1)
        p = (f * v).sum()
        fn = math.sqrt((f * f).sum())
        vn = math.sqrt((v * v).sum())
        if p > 0.0:
            v = (1.0 - alpha) * v + alpha * vn * f / fn
            n_pos += 1
            if n_pos > 5:
                dt = min(dt * 1.1, dt_max)
                alpha *= 0.99
        else:
            v[:] = 0.0
            dt *= 0.5
            alpha = alpha0
            n_pos = 0
        v = v + dt * f
        pos = pos + dt * v
        pos = pos - w * np.floor(pos / w)
    raise RuntimeError("relaxation did not converge, max overlap %g" % ov.max())


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--box", type=float, default=10.0, help="box side W (cm)")
    ap.add_argument("--rho-l", type=float, default=0.30)
    ap.add_argument("--rho-s", type=float, default=0.50)
    ap.add_argument("--seed", type=int, default=20240611)
    ap.add_argument("--vstd", type=float, default=5.0,
                    help="std of each initial velocity component (cm/s)")
    ap.add_argument("--out", default="state.data")
    a = ap.parse_args()

    w = a.box
    n_l, n_s = counts(w, a.rho_l, a.rho_s)
    n = n_l + n_s
    species = np.array([0] * n_l + [1] * n_s)
    diam = np.array([DIAM[s] for s in species])
    rng = np.random.default_rng(a.seed)
    pos = rng.uniform(0.0, w, size=(n, 2))
    pos, iters = relax(pos, diam, w)
    # make sure every coordinate lies in [0, W) exactly
    pos = pos - w * np.floor(pos / w)
    pos[pos >= w] = 0.0
    vel = rng.normal(0.0, a.vstd, size=(n, 2))

    _, d, rr = overlaps(pos, diam, w, 1.0)
    gap = (d - rr).min()
    phi = (math.pi / 4.0) * (diam ** 2).sum() / (w * w)

    with open(a.out, "w") as fh:
        fh.write("shaketray LAMMPS cross-check state: W=%r N_L=%d N_S=%d seed=%d "
                 "phi=%.4f min_gap=%.3e\n\n" % (w, n_l, n_s, a.seed, phi, gap))
        fh.write("%d atoms\n2 atom types\n\n" % n)
        fh.write("0 %r xlo xhi\n0 %r ylo yhi\n-0.5 0.5 zlo zhi\n\n" % (w, w))
        # atom_style sphere: id type diameter density x y z
        # density is a placeholder; in.crosscheck sets the per-atom mass
        # explicitly with `set type T mass M` (LAMMPS' 2D density convention
        # differs between versions).
        fh.write("Atoms # sphere\n\n")
        for i in range(n):
            fh.write("%d %d %.17g 1 %.17g %.17g 0\n"
                     % (i + 1, species[i] + 1, diam[i], pos[i, 0], pos[i, 1]))
        fh.write("\nVelocities\n\n")
        for i in range(n):
            fh.write("%d %.17g %.17g 0 0 0 0\n" % (i + 1, vel[i, 0], vel[i, 1]))
    print("wrote %s: N_L=%d N_S=%d phi=%.4f min_gap=%.3e cm (%d descent iters)"
          % (a.out, n_l, n_s, phi, gap, iters), file=sys.stderr)


if __name__ == "__main__":
    main()
