"""`pmcam setup` on four real CAM toolpaths (a directory of them, given), on seed-dm with
the straight tool and with the tool at 35 deg (samples/seed-dm-tilted-tool.toml).

Run by hand: ``python benchmarks/setup_realpaths.py DIR [--setups-max N] [--plan] [--only TEXT] [--tool straight|tilted]``.
Prints, per file and tool: the share of cut rows feasible with the part's centre at
(0, 0, 2.1) dm and no turn, with the best single placement (and its search time), the best
placement of a search that counts either working mode as the reference model did
(to compare the searches; a plan can use only the rest's mode), the orientation limit (the
most rows the tilt and torsion limits alone allow at any turn of the part, on the
resolution's 5 deg torsion grid: no placement's share in either mode passes it; for the
tilted tool also on a 1.25 deg grid, where the torsion decides the platform's tilt), and
the setups that cover every reachable row (each holding the rows one continuous choice
reaches); with ``--plan`` each setup is then planned as ``pmcam plan -m SETUP.toml`` would
plan it, and the refusals are printed with their reasons. Targets: each single-setup search
within 60 s on the 2-core machine; shares at least those a reference measured with a
reference search.
"""

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from pmcam.machine.rest import load_machine
from pmcam.placement.frame import Bounds, bounding_centre, cut_rows
from pmcam.placement.search import find_placement, orientation_limit, verify
from pmcam.placement.setups import find_setups
from pmcam.resolve import ResolutionSettings
from pmcam.toolpath import read_toolpath

FILES = [("linuxcnc_boat_xyzac.csv", "mm"), ("linuxcnc_impeller7bl_xyzac.csv", "mm"),
         ("nx_mech491_variable_axis.csv", "in"), ("nx_mech491_project2_multiaxis.csv", "in")]
MACHINES = [("straight", "seed-dm"), ("tilted 35", str(Path(__file__).parent.parent / "samples" / "seed-dm-tilted-tool.toml"))]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("dir", help="a directory of the real toolpaths (CSV files)")
    parser.add_argument("--setups-max", type=int, default=6)
    parser.add_argument("--plan", action="store_true", help="plan every setup found")
    parser.add_argument("--only", action="append", default=[], metavar="TEXT",
                        help="only the toolpaths whose file name contains TEXT (repeatable)")
    parser.add_argument("--tool", choices=["straight", "tilted"], help="only the straight or the tilted tool")
    args = parser.parse_args()
    print(f"{'toolpath':<36} {'tool':<10} {'rows':>6} {'centred':>8} {'best':>7} {'either':>7} {'search s':>9} "
          f"{'either search':>14} {'orient. limit':>15} {'setups':>7} {'covered':>8} {'setups s':>9}{'  planned' if args.plan else ''}")
    for name, units in FILES:
        if args.only and not any(text in name for text in args.only):
            continue
        for label, machine_ref in MACHINES:
            if args.tool and not label.startswith(args.tool):
                continue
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
            limit = f"{orientation_limit(machine, toolpath)[0]:.1%}"
            if label.startswith("tilted"):
                limit += f" ({orientation_limit(machine, toolpath, torsion_step_deg=1.25)[0]:.1%})"
            plan = find_setups(machine, toolpath, args.setups_max, Bounds.of(machine), jobs=0)
            covered = 1 - len(plan.unreachable) / len(rows)
            print(f"{name:<36} {label:<10} {len(rows):>6} {centred:>8.1%} {best.share:>7.1%} "
                  f"{best.share_either_mode:>7.1%} {search:>9.1f} "
                  f"{either.share_either_mode:>14.1%} {limit:>15} {len(plan.setups):>7} {covered:>8.1%} {plan.seconds:>9.1f}"
                  + (plan_setups(machine_ref, machine, toolpath, plan) if args.plan else ""), flush=True)


def plan_setups(machine_ref, machine, toolpath, plan) -> str:
    """Each setup planned from its machine file and rows, as `pmcam setup` writes them:
    how many planned, and each refusal's reason."""
    from pmcam.jobs.inputs import InputOptions
    from pmcam.jobs.plan import PlanOptions, run_plan
    from pmcam.placement.setup_file import write_setup_file
    from pmcam.toolpath import write_csv
    refused = []
    with tempfile.TemporaryDirectory() as tmp:
        for k, s in enumerate(plan.setups, start=1):
            machine_file, rows = Path(tmp) / f"setup-{k}.toml", Path(tmp) / f"setup-{k}.csv"
            write_setup_file(machine_file, machine_ref, f"setup-{k}", s.placement)
            write_csv(rows, s.linked(toolpath, machine.retract))
            outcome = run_plan(rows, PlanOptions(InputOptions(machine=str(machine_file)), log=str(Path(tmp) / "log.mcap")))
            if outcome.status != "planned":
                refused.append(f"setup {k}: {outcome.reason}")
    return f" {len(plan.setups) - len(refused):>4}/{len(plan.setups)}" + "".join(f"\n    {r}" for r in refused)


if __name__ == "__main__":
    main()
