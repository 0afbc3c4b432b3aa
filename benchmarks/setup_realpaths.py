"""Issue 15: `pmcam setup` on the four real toolpaths of ../shared/realpaths, on seed-dm with
the straight tool and with the tool at 35 deg (samples/seed-dm-tilted-tool.toml).

Run by hand: ``python benchmarks/setup_realpaths.py [DIR] [--setups-max N]``. Prints, per
file and tool: the share of cut rows feasible with the part's centre at (0, 0, 2.1) dm and no
turn, with the best single placement (and its search time), the best placement of a search that
counts either working mode as the issue's reference model did (to compare the searches; a plan
can use only the rest's mode), and the setups that cover every reachable row. Targets: each single-setup search within 60 s on the 2-core machine; shares
at least those the issue measured with a reference search.
"""

import argparse
import time
from pathlib import Path

import numpy as np

from pmcam.rest import load_machine
from pmcam.setup import Bounds, bounding_centre, cut_rows, find_placement, find_setups, verify
from pmcam.resolve import ResolutionSettings
from pmcam.toolpath import read_toolpath

FILES = [("linuxcnc_boat_xyzac.csv", "mm"), ("linuxcnc_impeller7bl_xyzac.csv", "mm"),
         ("nx_mech491_variable_axis.csv", "in"), ("nx_mech491_project2_multiaxis.csv", "in")]
MACHINES = [("straight", "seed-dm"), ("tilted 35", str(Path(__file__).parent.parent / "samples" / "seed-dm-tilted-tool.toml"))]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("dir", nargs="?", default=str(Path(__file__).parent.parent.parent / "shared" / "realpaths"))
    parser.add_argument("--setups-max", type=int, default=6)
    args = parser.parse_args()
    print(f"{'toolpath':<36} {'tool':<10} {'rows':>6} {'centred':>8} {'best':>7} {'either':>7} {'search s':>9} "
          f"{'either search':>14} {'setups':>7} {'covered':>8} {'setups s':>9}")
    for name, units in FILES:
        for label, machine_ref in MACHINES:
            machine = load_machine(machine_ref)
            toolpath = read_toolpath(Path(args.dir) / name, machine, units)
            rows = cut_rows(toolpath)
            centre = bounding_centre(toolpath, rows)
            centred = verify(machine, toolpath, rows, np.array([0.0, 0.0, 2.1, 0.0, 0.0, 0.0]), centre, 0.0,
                             ResolutionSettings()).share
            t = time.perf_counter()
            best = find_placement(machine, toolpath, jobs=0)
            search = time.perf_counter() - t
            either = find_placement(machine, toolpath, jobs=0, modes="either")
            plan = find_setups(machine, toolpath, args.setups_max, Bounds.of(machine), jobs=0)
            covered = 1 - len(plan.unreachable) / len(rows)
            print(f"{name:<36} {label:<10} {len(rows):>6} {centred:>8.1%} {best.share:>7.1%} "
                  f"{best.share_either_mode:>7.1%} {search:>9.1f} "
                  f"{either.share_either_mode:>14.1%} {len(plan.setups):>7} {covered:>8.1%} {plan.seconds:>9.1f}", flush=True)


if __name__ == "__main__":
    main()
