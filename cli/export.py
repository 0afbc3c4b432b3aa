"""``pmcam export LOG.mcap -o DIR``: the logged plan as controllers play it, at a servo period."""

import re

import click

_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "ns": 1e-9}


def parse_period(ctx, param, value: str) -> float:
    """A servo period such as ``1ms``, ``500us`` or ``0.25ms``, in seconds: between 10 us
    and 100 ms and a whole number of nanoseconds (HAL's thread periods are)."""
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(s|ms|us|µs|ns)\s*", value or "")
    if not m:
        raise click.BadParameter(f"{value!r}: a period with its unit, such as 1ms, 500us or 0.25ms")
    seconds = float(m.group(1)) * _UNITS[m.group(2)]
    if not 1e-5 <= seconds <= 0.1:
        raise click.BadParameter(f"{value!r}: a servo period between 10us and 100ms")
    if abs(seconds * 1e9 - round(seconds * 1e9)) > 1e-6:
        raise click.BadParameter(f"{value!r}: not a whole number of nanoseconds")
    return round(seconds * 1e9) / 1e9


@click.command("export")
@click.argument("log", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "directory", type=click.Path(file_okay=False), required=True,
              help="The directory for the exported files (created if missing).")
@click.option("--period", callback=parse_period, default="1ms", show_default=True, metavar="PERIOD",
              help="The controller's servo period: one sample per period (1ms, 500us, ...).")
@click.option("--form", "forms", type=click.Choice(["linuxcnc", "ros2", "csv"]), multiple=True,
              help="Write only these forms (repeatable; default: all three).")
@click.pass_context
def command(ctx, log, directory, period, forms):
    """Export the plan logged in LOG as the seven actuator positions at a servo period,
    in the machine's unit: for LinuxCNC (a halstreamer file, a HAL file wiring streamer
    through limit3 to the joints, and a halrun simulation), for ROS 2 (JointTrajectory and a
    FollowJointTrajectory goal in an MCAP file) and as plain CSV.

    The plan is made again from the log's own toolpath, machine file and options at the
    period, and refused unless it is the logged plan and no joint's velocity or
    acceleration between two samples exceeds its limit.
    """
    from pathlib import Path

    from pmcam.jobs.export import FORMS, run_export

    from .progress import progress_bar
    if not Path(log).exists():
        raise click.BadParameter(f"{log}: no such file", param_hint="LOG")
    steps = 1000
    with progress_bar(ctx, "export", steps) as update:
        outcome = run_export(log, directory, period, forms or FORMS, lambda f: update(steps * f * 0.8))
        update(steps)
    click.echo(f"{log}: {outcome.samples} samples at {period * 1e3:g} ms ({outcome.cycle_time:.3f} s), "
               f"positions in {outcome.unit}")
    v, a = outcome.velocity_share, outcome.acceleration_share
    click.echo(f"largest velocity between samples {v.max() * 100:.1f} % of its limit, acceleration "
               f"{a.max() * 100:.1f} %: no joint's limiter changes the stream")
    for path in outcome.files:
        click.echo(f"  {path}")
