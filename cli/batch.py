"""``pmcam batch TOOLPATH... -o DIR``: plan many toolpaths in parallel, one log and report each."""

import click

from .options import obstacle_options, input_options, plan_options_from, resolution_options, timing_options


@click.command("batch")
@click.argument("toolpaths", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("-o", "--output", "out_dir", required=True, type=click.Path(file_okay=False),
              help="Directory for the logs, the reports and summary.csv.")
@input_options
@obstacle_options
@resolution_options
@timing_options
@click.option("--jobs", type=click.IntRange(min=1), default=None, help="Parallel plans (default: all cores).")
@click.option("--scheduler", metavar="ADDRESS", help="Run on an existing Dask distributed cluster.")
@click.pass_context
def command(ctx, toolpaths, out_dir, jobs, scheduler, **kw):
    """Plan every TOOLPATH; a summary table (printed and DIR/summary.csv) gives each one's
    status, poses, cycle time, minimum dexterity and the reason for any refusal. Exit
    status 0 when every plan succeeded, 1 otherwise."""
    from pathlib import Path

    from pmcam.jobs.batch import run_batch, write_summary
    from pmcam.machine.rest import load_machine

    from .progress import progress_bar
    options = plan_options_from(kw, command="pmcam batch")
    load_machine(options.inputs.machine)     # a bad machine file fails once, here, not once per toolpath
    with progress_bar(ctx, "batch", len(toolpaths)) as update:
        rows = run_batch(list(toolpaths), out_dir, options, jobs=jobs, scheduler=scheduler,
                         progress=lambda n, _total: update(n))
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
