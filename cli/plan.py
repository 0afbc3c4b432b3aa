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
@click.option("--feed", type=click.FloatRange(min=0, min_open=True), default=None,
              help="Feed, length units per minute (default: the file's feed column, else the machine's).")
@click.option("--tolerance", type=click.FloatRange(min=0, min_open=True), default=0.001, show_default=True,
              help="Largest TCP deviation from the programmed path, length unit.")
@click.option("--rate", type=click.FloatRange(min=10, max=100000), default=1000.0, show_default=True,
              help="Output samples per second.")
@click.option("--setpoints", type=click.Path(dir_okay=False),
              help="Write the sampled actuator trajectory (t, positions, velocities, accelerations) as CSV.")
@click.option("-o", "--output", type=click.Path(dir_okay=False),
              help="The MCAP log (default: the toolpath's name with .mcap, in the current directory).")
@click.option("--log-rate", type=click.FloatRange(min=1, max=1000), default=20.0, show_default=True,
              help="Actuator states, frames and metrics logged per second.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False),
              help="Write a plot of the actuators (with their limits), dexterity, alpha and feed as PNG.")
@click.pass_context
def command(ctx, toolpath, machine, work_offset, units, objective, smoothness, torsion_weight,
            dexterity_floor, json_path, map_path, feed, tolerance, rate, setpoints, output, log_rate,
            plot_path):
    """Plan TOOLPATH: choose the centre-limb angle (and the torsion of five-axis input)
    smoothly along the whole path, within every workspace constraint, and time the seven
    actuators within their velocity, acceleration and jerk limits and the feed.

    The plan is logged to an MCAP file that replays in Foxglove; a refused plan leaves no log.
    """
    from pmcam.errors import RefusedError
    from pmcam.redundancy import resolve
    from pmcam.report import (format_comparison, format_ranges, format_timing, plan_report, row_ranges,
                              timing_report, write_json, write_setpoints)

    m, path = load_inputs(machine, work_offset, toolpath, units)
    for warning in path.warnings:
        click.echo(f"pmcam: warning: {warning}", err=True)
    resolution = resolve(m, path, settings_from(objective, smoothness, torsion_weight, dexterity_floor))
    report = plan_report(m, path, resolution)
    timing = None
    if resolution.ok:
        from pmcam.timing import TimingSettings, time_plan
        try:
            timing = time_plan(m, path, resolution, TimingSettings(feed=feed, tolerance=tolerance, rate=rate))
        except RefusedError as exc:
            report["timing_refused"] = str(exc)
            if json_path:
                write_json(json_path, report)
            raise
        report["timing"] = timing_report(timing)
        if setpoints:
            write_setpoints(setpoints, timing.samples)
        import sys
        from pathlib import Path

        from pmcam.log import LogSettings, write_plan_log
        log_path = Path(output) if output else Path(Path(toolpath).stem + ".mcap")
        settings = {"objective": objective, "smoothness": smoothness, "torsion_weight": torsion_weight,
                    "dexterity_floor": dexterity_floor, "feed": feed, "tolerance": tolerance, "rate": rate,
                    "units": units, "work_offset": work_offset, "log_rate": log_rate}
        import shlex
        command_line = "pmcam " + " ".join(shlex.quote(a) for a in ctx.meta.get("pmcam.argv", sys.argv[1:]))
        counts = write_plan_log(log_path, m, path, resolution, timing, command=command_line,
                                settings=settings, toolpath_bytes=Path(toolpath).read_bytes(),
                                warnings=list(path.warnings) + list(timing.warnings),
                                log=LogSettings(log_rate=log_rate))
        report["log"] = {"path": str(log_path), "messages": counts}
        if plot_path:
            from pmcam.plots import plan_plot_from_log
            plan_plot_from_log(log_path, m, plot_path)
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
    for line in format_timing(report["timing"], m.length_unit):
        click.echo(line)
    total = sum(report["log"]["messages"].values())
    click.echo(f"log: {report['log']['path']} ({total} messages)")
