"""``pmcam convert TOOLPATH -o POSES.csv``: the poses as pmcam read them, as a CSV."""

import click

from .options import format_options, inputs_from, machine_option, toolpath_argument, units_option


@click.command("convert")
@toolpath_argument
@machine_option
@units_option
@format_options
@click.option("-o", "--output", type=click.Path(dir_okay=False), required=True, help="The CSV to write.")
def command(toolpath, output, **kw):
    """Write the poses of TOOLPATH as pmcam reads them (the G-code interpreted: variables,
    subprograms, cycles, tilted planes, rotary angles turned into tool axes) in pmcam's CSV
    form, in the program's own unit: x, y, z, i, j, k (or phi, theta, psi), the feed, the
    motion and the source line of every row. Converting that CSV gives it back."""
    from pmcam.jobs.convert import run_convert
    kw.setdefault("work_offset", None)
    read = run_convert(toolpath, output, inputs_from(kw))
    for warning in read.warnings:
        click.echo(f"pmcam: warning: {warning}", err=True)
    kind = "five-axis" if read.five_axis else "six-axis"
    click.echo(f"{toolpath}: {len(read)} poses ({kind}, read as {read.format}, in {read.unit}) written to {output}")
