"""``pmcam plan TOOLPATH``: read, check, resolve the redundancy along the path, time it, log it."""

import click

from .options import machine_option, resolution_options, toolpath_argument, units_option, work_offset_option


def timing_options(f):
    f = click.option("--feed", type=click.FloatRange(min=0, min_open=True), default=None,
                     help="Feed, length units per minute (default: the file's feed column, else the machine's).")(f)
    f = click.option("--tolerance", type=click.FloatRange(min=0, min_open=True), default=0.001, show_default=True,
                     help="Largest TCP deviation from the programmed path, length unit.")(f)
    f = click.option("--rate", type=click.FloatRange(min=10, max=100000), default=1000.0, show_default=True,
                     help="Output samples per second.")(f)
    f = click.option("--log-rate", type=click.FloatRange(min=1, max=1000), default=20.0, show_default=True,
                     help="Actuator states, frames and metrics logged per second.")(f)
    return f


@click.command("plan")
@toolpath_argument
@machine_option
@work_offset_option
@units_option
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
@click.pass_context
def command(ctx, toolpath, machine, work_offset, units, objective, smoothness, torsion_weight,
            dexterity_floor, feed, tolerance, rate, log_rate, json_path, map_path, setpoints, output, plot_path):
    """Plan TOOLPATH: choose the centre-limb angle (and the torsion of five-axis input)
    smoothly along the whole path, within every workspace constraint, and time the seven
    actuators within their velocity, acceleration and jerk limits and the feed.

    The plan is logged to an MCAP file that replays in Foxglove; a refused plan leaves no log.
    """
    import shlex
    import sys

    from pmcam.errors import RefusedError
    from pmcam.plan import PlanOptions, run_plan
    from pmcam.report import format_comparison, format_ranges, format_timing, row_ranges

    argv = ctx.meta.get("pmcam.argv", sys.argv[1:])
    options = PlanOptions(machine=machine, work_offset=work_offset, units=units, objective=objective,
                          smoothness=smoothness, torsion_weight=torsion_weight, dexterity_floor=dexterity_floor,
                          feed=feed, tolerance=tolerance, rate=rate, log_rate=log_rate, log=output, json=json_path,
                          map=map_path, setpoints=setpoints, plot=plot_path,
                          command="pmcam " + " ".join(shlex.quote(a) for a in argv))
    from pmcam.plan import overall_progress
    quiet = (ctx.obj or {}).get("quiet") or not sys.stderr.isatty()
    steps = 1000
    with click.progressbar(length=steps, label="plan", file=sys.stderr, hidden=quiet,
                           item_show_func=lambda stage: stage) as bar:
        def progress(stage, fraction):
            bar.update(max(0, int(steps * overall_progress(stage, fraction)) - bar.pos), stage)   # never back
        outcome = run_plan(toolpath, options, progress)
        bar.update(steps - bar.pos, "done")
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
    if outcome.status == "refused":
        raise RefusedError(outcome.reason)
    click.echo(f"minimum dexterity {report['min_dexterity']:.3f} at row {report['min_dexterity_row']}")
    for line in format_timing(report["timing"], m.length_unit):
        click.echo(line)
    total = sum(report["log"]["messages"].values())
    click.echo(f"log: {report['log']['path']} ({total} messages)")
