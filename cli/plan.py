"""``pmcam plan TOOLPATH``: read, check, resolve the redundancy along the path, report."""

import click

from .options import (load_inputs, machine_option, resolution_options, settings_from,
                      toolpath_argument, units_option, work_offset_option)


@click.command("plan")
@toolpath_argument
@machine_option
@work_offset_option
@units_option
@resolution_options
@click.option("--json", "json_path", type=click.Path(dir_okay=False), help="Write the plan report as JSON.")
@click.option("--map", "map_path", type=click.Path(dir_okay=False),
              help="Write a performance map (path length x alpha, dexterity as colour) as PNG.")
@click.pass_context
def command(ctx, toolpath, machine, work_offset, units, objective, smoothness, torsion_weight,
            dexterity_floor, json_path, map_path):
    """Plan TOOLPATH: choose the centre-limb angle (and the torsion of five-axis input)
    smoothly along the whole path, within every workspace constraint.

    This version resolves the redundancy and reports; time parameterisation and the
    MCAP log are not implemented yet, so no log is written.
    """
    from pmcam.errors import RefusedError
    from pmcam.redundancy import resolve
    from pmcam.report import format_comparison, format_ranges, plan_report, row_ranges, write_json

    m, path = load_inputs(machine, work_offset, toolpath, units)
    for warning in path.warnings:
        click.echo(f"pmcam: warning: {warning}", err=True)
    resolution = resolve(m, path, settings_from(objective, smoothness, torsion_weight, dexterity_floor))
    report = plan_report(m, path, resolution)
    if json_path:
        write_json(json_path, report)
    if map_path:
        from pmcam.plots import performance_map
        performance_map(resolution, path, map_path)
    kind = "five-axis" if path.five_axis else "six-axis"
    click.echo(f"{toolpath}: {report['poses']} poses ({kind}), {report['segments']} segment(s), "
               f"path length {report['path_length']:.4g} {m.length_unit}, {report['knots']} knots")
    click.echo(f"dexterity ({objective}) along the path:")
    for line in format_comparison(report["comparison"], m.length_unit):
        click.echo(line)
    for c in report["singular_crossings"]:
        click.echo(f"singular crossing at rows {c['first_row']}-{c['last_row']} (lines {c['first_line']}-"
                   f"{c['last_line']}): J_a is singular for every centre-limb angle"
                   + (" and torsion" if path.five_axis else "") + "; no choice avoids it")
    if not resolution.ok:
        click.echo("infeasible rows:")
        for line in format_ranges(row_ranges(report["rows"], include_feasible=True)):
            click.echo(line)
        alone = sum(r["feasible"] for r in report["rows"])
        raise RefusedError(f"{len(report['rows'])} of {report['poses']} poses cannot be made feasible"
                           + (f" ({alone} of them are feasible alone, but no continuous choice "
                              "reaches them)" if alone else "") + "; nothing was planned")
    click.echo(f"minimum dexterity {report['min_dexterity']:.3f} at row {report['min_dexterity_row']}")
    click.echo("pmcam plan: time parameterisation and the MCAP log are not implemented yet: no log written",
               err=True)
