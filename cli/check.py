"""``pmcam check TOOLPATH``: every pose against every workspace constraint."""

import click

from .options import input_options, inputs_from, resolution_from, resolution_options, toolpath_argument


@click.command("check")
@toolpath_argument
@input_options
@resolution_options
@click.option("--json", "json_path", type=click.Path(dir_okay=False), help="Write the report as JSON.")
@click.option("--all-rows", is_flag=True, help="Report every row, not only infeasible ones.")
@click.pass_context
def command(ctx, toolpath, json_path, all_rows, **kw):
    """Check every pose of TOOLPATH against the workspace constraints.

    A pose is feasible when some centre-limb angle (and, for five-axis input, some
    torsion within the limit) satisfies every constraint. Exit status 1 when any pose
    is infeasible.
    """
    from pmcam.check import CheckOptions, run_check
    from pmcam.report import row_ranges

    from .format import format_ranges
    outcome = run_check(toolpath, CheckOptions(inputs=inputs_from(kw), resolution=resolution_from(kw),
                                               all_rows=all_rows, json=json_path))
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
        ctx.exit(1)
