"""``pmcam check TOOLPATH``: every pose against every workspace constraint."""

import click

from .options import obstacle_options, input_options, inputs_from, resolution_from, resolution_options, toolpath_argument


@click.command("check")
@toolpath_argument
@input_options
@obstacle_options
@resolution_options
@click.option("--json", "json_path", type=click.Path(dir_okay=False), help="Write the report as JSON.")
@click.option("--all-rows", is_flag=True, help="Report every row, not only infeasible ones.")
@click.option("--path", "whole_path", is_flag=True,
              help="Also resolve the path: can one continuous choice hold every row (as plan needs)?")
@click.pass_context
def command(ctx, toolpath, json_path, all_rows, whole_path, **kw):
    """Check every pose of TOOLPATH against the workspace constraints.

    A pose is feasible when some centre-limb angle (and, for five-axis input, some
    torsion within the limit) satisfies every constraint; each row is searched on its
    own. With --path the path is resolved too, as plan does, and the rows that no
    continuous choice holds are reported. Exit status 1 when any pose is infeasible (or,
    with --path, when the path cannot be followed).
    """
    from pmcam.jobs.check import CheckOptions, run_check
    from pmcam.report.rows import row_ranges

    from .format import format_ranges
    from .progress import progress_bar
    steps = 1000
    with progress_bar(ctx, "check", steps) as update:
        outcome = run_check(toolpath, CheckOptions(inputs=inputs_from(kw), resolution=resolution_from(kw),
                                                   all_rows=all_rows, path=whole_path, json=json_path),
                            lambda fraction: update(steps * fraction))
    report, path = outcome.report, outcome.toolpath
    for warning in path.warnings:
        click.echo(f"pmcam: warning: {warning}", err=True)
    kind = "five-axis" if path.five_axis else "six-axis"
    click.echo(f"{toolpath}: {report['poses']} poses ({kind}) on machine {outcome.machine.name}: "
               f"{report['feasible']} feasible, {outcome.infeasible} infeasible")
    if outcome.infeasible:
        click.echo("infeasible rows:")
        for line in format_ranges(row_ranges(report["rows"])):
            click.echo(line)
    if "path" in report:
        done = report["path"]
        switches = done["reconfigurations"]
        click.echo(f"path: {toolpath} can be followed" + (f", with {switches} reconfiguration(s)" if switches else "")
                   if done["followed"] else f"path: {toolpath} cannot be followed: {done['reason']}")
    if outcome.infeasible or not report.get("path", {}).get("followed", True):
        ctx.exit(1)
