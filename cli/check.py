"""``pmcam check TOOLPATH``: every pose against every workspace constraint."""

import click

from .options import (machine_option, resolution_options, toolpath_argument, units_option,
                      work_offset_option)


@click.command("check")
@toolpath_argument
@machine_option
@work_offset_option
@units_option
@resolution_options
@click.option("--json", "json_path", type=click.Path(dir_okay=False), help="Write the report as JSON.")
@click.option("--all-rows", is_flag=True, help="Report every row, not only infeasible ones.")
@click.pass_context
def command(ctx, toolpath, machine, work_offset, units, objective, smoothness, torsion_weight,
            dexterity_floor, json_path, all_rows):
    """Check every pose of TOOLPATH against the workspace constraints.

    A pose is feasible when some centre-limb angle (and, for five-axis input, some
    torsion within the limit) satisfies every constraint. Exit status 1 when any pose
    is infeasible.
    """
    from pmcam.plan import PlanOptions, load_inputs
    from pmcam.redundancy import resolve
    from pmcam.report import check_report, format_ranges, row_ranges, write_json

    options = PlanOptions(machine=machine, work_offset=work_offset, units=units, objective=objective,
                          smoothness=smoothness, torsion_weight=torsion_weight, dexterity_floor=dexterity_floor)
    m, path = load_inputs(toolpath, options)
    for warning in path.warnings:
        click.echo(f"pmcam: warning: {warning}", err=True)
    settings = options.resolution_settings()
    resolution = resolve(m, path, settings, compare=False)
    report = check_report(m, path, resolution.resolver, resolution, all_rows=all_rows)
    if json_path:
        write_json(json_path, report)
    bad = report["poses"] - report["feasible"]
    kind = "five-axis" if path.five_axis else "six-axis"
    click.echo(f"{toolpath}: {report['poses']} poses ({kind}) on machine {m.name}: "
               f"{report['feasible']} feasible, {bad} infeasible")
    if bad:
        click.echo("infeasible rows:")
        for line in format_ranges(row_ranges(report["rows"])):
            click.echo(line)
        ctx.exit(1)
