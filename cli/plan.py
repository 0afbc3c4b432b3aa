"""``pmcam plan TOOLPATH``: read, check, resolve the redundancy along the path, time it, log it."""

import click

from .options import obstacle_options, input_options, plan_options_from, resolution_options, timing_options, toolpath_argument


def _print_report(outcome, toolpath: str, objective: str) -> None:
    """The plan's report on standard output (warnings on standard error)."""
    from pmcam.report.rows import row_ranges

    from .format import format_comparison, format_ranges, format_timing
    report, m, path = outcome.report, outcome.machine, outcome.toolpath
    for warning in path.warnings:
        click.echo(f"pmcam: warning: {warning}", err=True)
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
    if report["rows"]:
        click.echo("infeasible rows:")
        for line in format_ranges(row_ranges(report["rows"], include_feasible=True)):
            click.echo(line)
    if outcome.status == "planned":
        click.echo(f"minimum dexterity {report['min_dexterity']:.3f} at row {report['min_dexterity_row']}")
        if report.get("clearance"):
            from pmcam.log import clearance_text
            click.echo(clearance_text(report["clearance"], m.length_unit))
        for line in format_timing(report["timing"], m.length_unit):
            click.echo(line)
        total = sum(report["log"]["messages"].values())
        click.echo(f"log: {report['log']['path']} ({total} messages)")


@click.command("plan")
@toolpath_argument
@input_options
@obstacle_options
@resolution_options
@timing_options
@click.option("--json", "json_path", type=click.Path(dir_okay=False), help="Write the plan report as JSON.")
@click.option("--map", "map_path", type=click.Path(dir_okay=False),
              help="Write a performance map (path length x alpha, dexterity as colour) as PNG.")
@click.option("--setpoints", type=click.Path(dir_okay=False),
              help="Write the sampled actuator trajectory (t, positions, velocities, accelerations) as CSV.")
@click.option("-o", "--output", type=click.Path(dir_okay=False),
              help="The MCAP log (default: the toolpath's name with .mcap, in the current directory).")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False),
              help="Write a plot of the actuators (with their limits), dexterity, alpha and feed as PNG.")
@click.option("--layout", "layout_path", type=click.Path(dir_okay=False),
              help="Write a Foxglove layout for the log (3D scene, actuators against their limits, "
                   "dexterity, feed, the Log panel) as JSON.")
@click.option("--setup", "setup", type=click.Choice(["auto"]), default=None,
              help="Place the workpiece first (as pmcam setup, one setup), write the placement as "
                   "TOOLPATH-setup.toml beside the log, and plan with it.")
@click.option("--setup-evaluations", type=click.IntRange(min=50), default=3000, show_default=True,
              help="Placements --setup auto may try.")
@click.pass_context
def command(ctx, toolpath, json_path, map_path, setpoints, output, plot_path, layout_path, setup, setup_evaluations,
            **kw):
    """Plan TOOLPATH: choose the centre-limb angle (and the torsion of five-axis input)
    smoothly along the whole path, within every workspace constraint, and time the seven
    actuators within their velocity, acceleration and jerk limits and the feed.

    The plan is logged to an MCAP file that replays in Foxglove; a refused plan leaves no log.
    """
    import shlex
    import sys

    from pmcam.errors import RefusedError
    from pmcam.jobs.plan import overall_progress, run_plan

    from .progress import progress_bar
    argv = ctx.meta.get("pmcam.argv", sys.argv[1:])
    options = plan_options_from(kw, log=output, json=json_path, map=map_path, setpoints=setpoints, plot=plot_path,
                                layout=layout_path,
                                command="pmcam " + " ".join(shlex.quote(a) for a in argv))
    if setup == "auto":
        import dataclasses
        from pathlib import Path

        from pmcam.placement.setup_file import place_and_write
        if options.inputs.work_offset is not None:
            raise click.UsageError("--setup auto places the workpiece itself; it does not take --work-offset")
        log_dir = Path(output).parent if output else Path(".")
        target = log_dir / f"{Path(toolpath).stem}-setup.toml"
        i = options.inputs
        placed = place_and_write(i.machine, toolpath, target, units=i.units, fmt=i.fmt, gcode=i.gcode(),
                                 evaluations=setup_evaluations, jobs=0)
        q = placed.q
        click.echo(f"setup: {int(placed.feasible.sum())} of {len(placed.feasible)} cut rows feasible with the toolpath "
                   f"centre at ({q[0]:.4g}, {q[1]:.4g}, {q[2]:.4g}), yaw {q[3]:.1f} deg, tilt ({q[4]:.1f}, {q[5]:.1f}) deg; "
                   f"written to {target}")
        options = dataclasses.replace(options, inputs=dataclasses.replace(i, machine=str(target)))
    steps = 1000
    with progress_bar(ctx, "plan", steps, show_stage=True) as update:
        outcome = run_plan(toolpath, options, lambda stage, fraction: update(steps * overall_progress(stage, fraction),
                                                                             stage))
        update(steps, "done")
    _print_report(outcome, toolpath, options.resolution.objective)
    if outcome.status == "refused":
        raise RefusedError(outcome.reason)
