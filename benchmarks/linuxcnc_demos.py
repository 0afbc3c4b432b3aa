"""LinuxCNC's five-axis demos read with the kinematics they were posted for, against a
reference CSV of the same program: run by hand with the demos' paths (they are LinuxCNC's,
GPL-2.0, and stay out of this project).

    python benchmarks/linuxcnc_demos.py BOAT_XYZAC.ngc BOAT_XYZBC.ngc REFERENCE.csv [IMPELLER.ngc]

Prints: how many of the reference's rows (x, y, z, i, j, k; in mm) the xyzac boat gives, in
order, with the largest position and axis differences; the axes of the xyzbc boat against the
xyzac one at the cutting positions both reach; and the rows and reading time of each file.
"""

import argparse
import time

import numpy as np

from pmcam.machine import load_machine
from pmcam.toolpath import read_toolpath
from pmcam.toolpath.gcode import GcodeOptions, load_source_kinematics


def read(path, kinematics):
    started = time.perf_counter()
    tp = read_toolpath(path, load_machine("seed"), units="mm",
                       gcode=GcodeOptions(kinematics=load_source_kinematics(kinematics)))
    return tp, time.perf_counter() - started


def in_order(tp, positions, axes):
    """The reference rows found in order among ``tp``'s (same position, axis within 1e-8)."""
    j, found, worst = 0, 0, 0.0
    for p, a in zip(positions, axes):
        k = j
        while k < len(tp) and not (np.abs(tp.positions[k] - p).max() <= 1e-12 and np.abs(tp.axes[k] - a).max() <= 1e-8):
            k += 1
        if k < len(tp):
            found, worst, j = found + 1, max(worst, np.abs(tp.axes[k] - a).max()), k
    return found, worst


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("xyzac")
    parser.add_argument("xyzbc")
    parser.add_argument("reference")
    parser.add_argument("impeller", nargs="?")
    args = parser.parse_args()
    ac, t_ac = read(args.xyzac, "linuxcnc-xyzac-trt")
    bc, t_bc = read(args.xyzbc, "linuxcnc-xyzbc-trt")
    ref = np.genfromtxt(args.reference, delimiter=",", names=True, dtype=None, encoding=None)
    positions, axes = np.c_[ref["x"], ref["y"], ref["z"]], np.c_[ref["i"], ref["j"], ref["k"]]
    found, worst = in_order(ac, positions, axes)
    print(f"boat-xyzac: {len(ac)} rows in {t_ac:.2f} s; {found} of the reference's {len(ref)} rows in order, "
          f"positions exact, axes within {worst:.1e}")
    cut = {tuple(np.round(p, 9)): a for p, a, r in zip(ac.positions, ac.axes, ac.rapid) if not r}
    angles = np.array([np.degrees(np.arccos(np.clip(a @ cut[key], -1, 1))) for p, a, r in
                       zip(bc.positions, bc.axes, bc.rapid) if not r and (key := tuple(np.round(p, 9))) in cut])
    print(f"boat-xyzbc: {len(bc)} rows in {t_bc:.2f} s; at the {len(angles)} cutting positions both reach, axes "
          f"apart by median {np.median(angles):.1e} deg, 99th percentile {np.percentile(angles, 99):.1e} deg, "
          f"{np.sum(angles > 0.01)} beyond 0.01 deg")
    if args.impeller:
        imp, t_imp = read(args.impeller, "linuxcnc-xyzac-trt")
        tilt = np.degrees(np.arccos(np.clip(imp.axes[:, 2], -1, 1)))
        print(f"impeller-7bl-xyzac: {len(imp)} rows in {t_imp:.2f} s; tilt {tilt.min():.1f} to {tilt.max():.1f} deg")


if __name__ == "__main__":
    main()
