#!/usr/bin/env python3
"""Initial lattice of the `paper-bed` benchmark case (standard library only).

Hexagonal monolayer at z = r in the slope frame: rows along Y spaced
s_row = s*sqrt(3)/2 in X, sites in a row spaced s in Y, odd rows offset by s/2.
s is the largest spacing >= 2r (searched downward in 1 um steps from 1.1*2r) for
which the lattice inside [r, L-r] x [r, W-r] holds at least N sites; the first N
sites are filled in row order from x = r (row 0 at x = r, site 0 at y = r).

Writes a LAMMPS / LIGGGHTS `atom_style sphere` data file
(columns: id type diameter density x y z) and prints a one-line summary.

usage: make_bed.py OUT.data [--n 22821] [--types 1]

--types T declares T atom types (all particles are type 1); LIGGGHTS needs
spare types for its walls (2 = base, 3 = side walls).
"""
import math
import sys

R = 0.007  # particle radius, m
M = 0.11e-3  # particle mass, kg
L = 2.7  # bed length along X (fall line), m
W = 1.5  # bed width along Y, m
N_DEFAULT = 22821
UM = 1e-6


def lattice(s, r=R, length=L, width=W):
    """Yield (x, y) sites in row order for spacing s (metres)."""
    s_row = s * math.sqrt(3.0) / 2.0
    x_max = length - r
    y_max = width - r
    eps = 1e-12
    row = 0
    while True:
        x = r + row * s_row
        if x > x_max + eps:
            return
        y = r + (s / 2.0 if row % 2 else 0.0)
        while y <= y_max + eps:
            yield (x, y)
            y += s
        row += 1


def count_sites(s):
    s_row = s * math.sqrt(3.0) / 2.0
    eps = 1e-12
    n_rows = int(math.floor((L - 2 * R) / s_row + eps)) + 1
    even = int(math.floor((W - 2 * R) / s + eps)) + 1
    odd = int(math.floor((W - 2 * R - s / 2.0) / s + eps)) + 1
    n_even = (n_rows + 1) // 2
    n_odd = n_rows // 2
    return n_even * even + n_odd * max(odd, 0)


def choose_spacing(n):
    # integer micrometres avoid float drift in the 1 um search
    s_um = int(round(2 * R * 1.1 / UM))
    s_min_um = int(round(2 * R / UM))
    while s_um >= s_min_um:
        s = s_um * UM
        if count_sites(s) >= n:
            return s
        s_um -= 1
    raise SystemExit("no spacing >= 2r holds %d sites" % n)


def main(argv):
    if len(argv) < 2:
        raise SystemExit(__doc__)
    out = argv[1]
    n = N_DEFAULT
    if "--n" in argv:
        n = int(argv[argv.index("--n") + 1])
    n_types = 1
    if "--types" in argv:
        n_types = int(argv[argv.index("--types") + 1])
    s = choose_spacing(n)
    sites = []
    for xy in lattice(s):
        sites.append(xy)
        if len(sites) == n:
            break
    assert len(sites) == n, (len(sites), n)
    density = M / (4.0 / 3.0 * math.pi * R ** 3)
    x_hi = max(x for x, _ in sites)
    with open(out, "w") as f:
        f.write("paper-bed: %d spheres r=%g m, s=%.6f m (make_bed.py)\n\n" % (n, R, s))
        f.write("%d atoms\n%d atom types\n\n" % (n, n_types))
        # box slightly larger than the walls so that wall contacts, not the box,
        # hold the particles; z up to 0.2 m leaves room for any bouncing.
        f.write("-0.01 2.71 xlo xhi\n-0.01 1.51 ylo yhi\n-0.01 0.2 zlo zhi\n\n")
        f.write("Atoms # sphere\n\n")
        for i, (x, y) in enumerate(sites, start=1):
            f.write("%d 1 %.9g %.12g %.12g %.12g %.12g\n" % (i, 2 * R, density, x, y, R))
    print(
        '{"particles":%d,"spacing_m":%.6f,"row_spacing_m":%.9f,"gap_m":%.6f,'
        '"lattice_sites":%d,"last_row_x_m":%.6f,"density_kg_m3":%.6f}'
        % (n, s, s * math.sqrt(3) / 2, s - 2 * R, count_sites(s), x_hi, density)
    )


if __name__ == "__main__":
    main(sys.argv)
