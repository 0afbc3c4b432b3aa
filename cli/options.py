"""Options shared by several commands, in one place."""

import click

LENGTH_UNITS = ("mm", "cm", "dm", "m", "in")


def _parse_offset(ctx, param, value):
    if value is None:
        return None
    parts = value.split(",")
    try:
        numbers = [float(p) for p in parts]
    except ValueError:
        raise click.BadParameter(f"expected X,Y,Z numbers, got {value!r}") from None
    if len(numbers) != 3 or not all(abs(v) < float("inf") for v in numbers):
        raise click.BadParameter(f"expected three finite numbers X,Y,Z, got {value!r}")
    return numbers


machine_option = click.option(
    "-m", "--machine", default="seed", show_default=True, metavar="MACHINE",
    help="Machine file (TOML) or bundled machine name (seed, seed-dm).")
work_offset_option = click.option(
    "--work-offset", callback=_parse_offset, metavar="X,Y,Z",
    help="Workpiece frame origin in the base frame, machine unit (overrides the machine file).")
units_option = click.option(
    "--units", type=click.Choice(LENGTH_UNITS), default=None,
    help="Length unit of the toolpath (default: the machine's).")
toolpath_argument = click.argument("toolpath", type=click.Path(dir_okay=False))


def resolution_options(f):
    """Options of the redundancy resolution (see pmcam.redundancy)."""
    from pmcam.dexterity import DEXTERITY_MEASURES
    f = click.option("--objective", type=click.Choice(DEXTERITY_MEASURES), default="min_kappa",
                     show_default=True, help="Dexterity measure to maximise along the path.")(f)
    f = click.option("--smoothness", type=click.FloatRange(min=0), default=1.0, show_default=True,
                     help="Weight lambda / r^2 of the (d alpha/ds)^2 penalty.")(f)
    f = click.option("--torsion-weight", type=click.FloatRange(min=0), default=1.0, show_default=True,
                     help="Weight mu of (d tau/ds)^2 relative to (d alpha/ds)^2.")(f)
    f = click.option("--dexterity-floor", type=click.FloatRange(0, 1), default=0.9, show_default=True,
                     help="Keep at least this share of the best achievable minimum dexterity.")(f)
    return f
