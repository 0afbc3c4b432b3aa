"""Checking and resolving a 100,000-pose toolpath (target: at most 10 s here).

Run by hand: ``python benchmarks/resolve_speed.py [N]``. The toolpath is the bundled
five-axis helix resampled to N poses (default 100,000) along the same path, and a
six-axis circle likewise; each is resolved (DP over the whole path, refinement,
verification at every pose) and checked, and the wall times are printed.
"""

import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from pmcam.machine.rest import load_machine
from pmcam.resolve import resolve
from pmcam.report.rows import check_report
from pmcam.toolpath import read_toolpath

SAMPLES = Path(__file__).parent.parent / "samples"


def resample(tp, n):
    """n poses along the same piecewise-linear path (positions and axes interpolated)."""
    u = np.linspace(0, len(tp) - 1, n)
    i = np.minimum(u.astype(int), len(tp) - 2)
    t = (u - i)[:, None]
    pos = tp.positions[i] * (1 - t) + tp.positions[i + 1] * t
    out = dict(positions=pos, rapid=np.zeros(n, bool), feed=np.full(n, np.nan), lines=np.arange(n) + 2)
    if tp.axes is not None:
        ax = tp.axes[i] * (1 - t) + tp.axes[i + 1] * t
        out["axes"] = ax / np.linalg.norm(ax, axis=1)[:, None]
    else:
        out["euler"] = tp.euler[i] * (1 - t) + tp.euler[i + 1] * t
    return replace(tp, **out)


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 100_000
    machine = load_machine("seed")
    for name in ("helix_5axis.csv", "circle_6axis.csv"):
        tp = resample(read_toolpath(SAMPLES / name, machine), n)
        resolve(machine, resample(tp, 500))                 # warm up numba's cache
        t0 = time.perf_counter()
        res = resolve(machine, tp)
        t1 = time.perf_counter()
        report = check_report(machine, tp, res.infeasible)
        t2 = time.perf_counter()
        print(f"{name} resampled to {n} poses: resolve (with baselines) {t1 - t0:.2f} s, "
              f"check report {t2 - t1:.2f} s, total {t2 - t0:.2f} s; "
              f"feasible {report['feasible']}/{n}, knots {sum(len(s.s) for s in res.segments)}, "
              f"min dexterity {res.dex.min():.3f}")
    print("target: checking and resolving 100,000 poses in at most 10 s")


if __name__ == "__main__":
    main()
