"""``pmcam batch TOOLPATH... -o DIR``: plan many toolpaths in parallel, one log and report each."""

import sys

import click

from .options import machine_option, resolution_options, units_option, work_offset_option
from .plan import timing_options


@click.command("batch")
@click.argument("toolpaths", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("-o", "--output", "out_dir", required=True, type=click.Path(file_okay=False),
              help="Directory for the logs, the reports and summary.csv.")
@machine_option
@work_offset_option
@units_option
@resolution_options
@timing_options
@click.option("--jobs", type=click.IntRange(min=1), default=None, help="Parallel plans (default: all cores).")
@click.option("--scheduler", metavar="ADDRESS", help="Run on an existing Dask distributed cluster.")
@click.pass_context
def command(ctx, toolpaths, out_dir, machine, work_offset, units, objective, smoothness, torsion_weight,
            dexterity_floor, feed, tolerance, rate, log_rate, jobs, scheduler):
    """Plan every TOOLPATH; a summary table (printed and DIR/summary.csv) gives each one's
    status, poses, cycle time, minimum dexterity and the reason for any refusal. Exit
    status 0 when every plan succeeded, 1 otherwise."""
    from pathlib import Path

    from pmcam.batch import run_batch, write_summary
    from pmcam.machine import load_machine
    from pmcam.plan import PlanOptions

    load_machine(machine)          # a bad machine file fails once, here, not once per toolpath
    options = PlanOptions(machine=machine, work_offset=work_offset, units=units, objective=objective,
                          smoothness=smoothness, torsion_weight=torsion_weight, dexterity_floor=dexterity_floor,
                          feed=feed, tolerance=tolerance, rate=rate, log_rate=log_rate, command="pmcam batch")
    quiet = (ctx.obj or {}).get("quiet") or not sys.stderr.isatty()
    with click.progressbar(length=len(toolpaths), label="batch", file=sys.stderr, hidden=quiet) as bar:
        done = [0]

        def progress(n, _total):
            bar.update(n - done[0])
            done[0] = n
        rows = run_batch(list(toolpaths), out_dir, options, jobs=jobs, scheduler=scheduler, progress=progress)
    write_summary(Path(out_dir) / "summary.csv", rows)
    click.echo(f"{'toolpath':<32} {'status':<8} {'poses':>7} {'cycle s':>9} {'min dex':>8}  reason")
    for r in rows:
        cycle = f"{r['cycle_time']:.3f}" if r["cycle_time"] != "" else "-"
        dex = f"{r['min_dexterity']:.3f}" if r["min_dexterity"] != "" else "-"
        click.echo(f"{Path(r['toolpath']).name:<32} {r['status']:<8} {str(r['poses']):>7} {cycle:>9} {dex:>8}  {r['reason']}")
    ok = sum(r["status"] == "planned" for r in rows)
    click.echo(f"{ok} of {len(rows)} planned; summary in {Path(out_dir) / 'summary.csv'}")
    if ok != len(rows):
        ctx.exit(1)
