"""Options shared by several commands, in one place. Their defaults come from the
library's settings dataclasses (one source of truth); the builders turn a command's
keyword arguments into those settings."""

import dataclasses
import math

import click

LENGTH_UNITS = ("mm", "cm", "dm", "m", "in")


def default(cls, name: str):
    """The default of field ``name`` of the dataclass ``cls``."""
    return next(f.default for f in dataclasses.fields(cls) if f.name == name)


_COUNT_WORDS = {2: "two", 3: "three"}


def numbers(names: str, check=None, problem: str = ""):
    """A click callback for comma-separated finite numbers, one per name of ``names``
    ("X,Y,Z"): a tuple of them, or a tuple of such tuples for a repeatable option;
    ``check(values)`` False refuses them, saying ``problem``."""
    count = names.count(",") + 1

    def parse(ctx, param, value):
        if value is None:
            return None
        items = value if isinstance(value, tuple) else (value,)
        out = []
        for item in items:
            try:
                values = tuple(float(v) for v in item.split(","))
            except ValueError:
                raise click.BadParameter(f"expected {names} numbers, got {item!r}") from None
            expected = f"expected {_COUNT_WORDS.get(count, count)} finite numbers {names}"
            if len(values) != count or not all(math.isfinite(v) for v in values):
                raise click.BadParameter(f"{expected}, got {item!r}")
            if check is not None and not check(values):
                raise click.BadParameter(f"{expected}, {problem}, got {item!r}")
            out.append(values)
        return tuple(out) if isinstance(value, tuple) else out[0]
    return parse


machine_option = click.option(
    "-m", "--machine", default="seed", show_default=True, metavar="MACHINE",
    help="Machine file (TOML) or bundled machine name (seed, seed-dm).")
work_offset_option = click.option(
    "--work-offset", callback=numbers("X,Y,Z"), metavar="X,Y,Z",
    help="Workpiece frame origin in the base frame, machine unit (overrides the machine file).")
units_option = click.option(
    "--units", type=click.Choice(LENGTH_UNITS), default=None,
    help="Length unit of the toolpath (default: the machine's).")
toolpath_argument = click.argument("toolpath", type=click.Path(dir_okay=False))


def _parse_start_time(ctx, param, value):
    """--start-time: seconds since 1970, or an ISO 8601 date and time (UTC unless it says)."""
    if value is None:
        return None
    import datetime
    try:
        return float(value)
    except ValueError:
        pass
    try:
        moment = datetime.datetime.fromisoformat(value)
    except ValueError:
        raise click.BadParameter(f"expected seconds since 1970 or an ISO 8601 date and time, got {value!r}") from None
    if moment.tzinfo is None:
        moment = moment.replace(tzinfo=datetime.timezone.utc)
    return moment.timestamp()


def format_options(f):
    """The toolpath's format, the fixed tool axis of three-axis G-code, the machine a program
    with rotary angles was posted for, and how arcs give their centres."""
    from pmcam.toolpath import FORMATS
    from pmcam.toolpath.gcode import ARC_CENTRES, PRESETS
    f = click.option("--format", "fmt", type=click.Choice(FORMATS), default="auto", show_default=True,
                     help="Toolpath format (auto: by content; gcode: any G-code dialect).")(f)
    f = click.option("--source-kinematics", metavar="KIND|FILE", default=None,
                     help="The five-axis machine a G-code program with rotary angles (A, B, C) was posted for, "
                          "which turns them into tool axes: " + ", ".join(PRESETS) + "; or a TOML file of "
                          "one's own (axes in chain order, directions, signs, TCP words).")(f)
    f = click.option("--arc-centres", type=click.Choice(ARC_CENTRES), default="auto", show_default=True,
                     help="G-code arcs' I, J, K where the file does not say (G90.1, G91.1): offsets from the "
                          "start (incremental) or the centre's coordinates (absolute); auto reads them as "
                          "offsets and refuses, naming this option, arcs that close only as coordinates.")(f)
    nonzero = numbers("I,J,K", lambda v: sum(x * x for x in v) >= 1e-24, "not all 0")
    return click.option("--tool-axis", callback=nonzero, metavar="I,J,K",
                        help="Tool axis of three-axis G-code, workpiece frame (default 0,0,1).")(f)


def obstacle_options(f):
    """The part and fixture meshes the machine's bodies keep clear of."""
    f = click.option("--fixture", type=click.Path(dir_okay=False), default=None,
                     help="The fixture's mesh (STL, workpiece frame, the toolpath's unit): no body but the "
                          "cutting tool comes within the machine's clearance of it.")(f)
    return click.option("--part", type=click.Path(dir_okay=False), default=None,
                        help="The part's mesh (STL, workpiece frame, the toolpath's unit): no body but the "
                             "cutting tool comes within the machine's clearance of it; moves go around it.")(f)


def input_options(f):
    """The machine, the work offset, the toolpath's unit and format."""
    return machine_option(work_offset_option(units_option(format_options(f))))


def resolution_options(f):
    """Options of the redundancy resolution (see pmcam.resolve)."""
    from pmcam.resolve import OBJECTIVES, ResolutionSettings as R
    f = click.option("--objective", type=click.Choice(OBJECTIVES), default=default(R, "objective"),
                     show_default=True, help="Dexterity measure to maximise along the path.")(f)
    f = click.option("--smoothness", type=click.FloatRange(min=0), default=default(R, "smoothness"),
                     show_default=True, help="Weight lambda / r^2 of the (d alpha/ds)^2 penalty.")(f)
    f = click.option("--torsion-weight", type=click.FloatRange(min=0), default=default(R, "torsion_weight"),
                     show_default=True, help="Weight mu of (d tau/ds)^2 relative to (d alpha/ds)^2.")(f)
    f = click.option("--dexterity-floor", type=click.FloatRange(0, 1), default=default(R, "dexterity_floor"),
                     show_default=True, help="Keep at least this share of the best achievable minimum dexterity.")(f)
    return f


def timing_options(f):
    """Options of the time parameterisation and the log (see pmcam.timing, pmcam.log)."""
    from pmcam.log import LogSettings as L
    from pmcam.resolve import ResolutionSettings as R
    from pmcam.timing import TimingSettings as T
    from pmcam.timing.blend import REVERSAL_DEG
    reversal = round(REVERSAL_DEG)
    f = click.option("--feed", type=click.FloatRange(min=0, min_open=True), default=default(T, "feed"),
                     help="Feed, length units per minute (default: the file's feed column, else the machine's).")(f)
    f = click.option("--tolerance", type=click.FloatRange(min=0, min_open=True), default=default(T, "tolerance"),
                     show_default=True, help="Largest TCP deviation from the programmed path, length unit.")(f)
    f = click.option("--angle-tolerance", type=click.FloatRange(min=0, min_open=True, max=90),
                     default=default(T, "angle_tolerance"), show_default=True,
                     help="Largest tool-axis deviation from the programmed path, deg.")(f)
    f = click.option("--blend-max-deg", type=click.FloatRange(min=0, max=reversal), default=default(T, "blend_max_deg"),
                     show_default=True,
                     help="Sharpest corner blended within the tolerances instead of stopping there (turn of "
                          f"the actuator path, deg; a reversal, beyond {reversal}, always stops). Below 45 a blend is "
                          "faster than a stop; beyond, within a few percent either way.")(f)
    f = click.option("--rate", type=click.FloatRange(min=10, max=100000), default=default(T, "rate"),
                     show_default=True, help="Output samples per second.")(f)
    f = click.option("--start-time", callback=_parse_start_time, metavar="TIME",
                     help="The log's time base: seconds since 1970 or an ISO 8601 date and time (default: "
                          "SOURCE_DATE_EPOCH where set, else now); the same input and options then give the "
                          "same bytes.")(f)
    f = click.option("--log-rate", type=click.FloatRange(min=1, max=1000), default=default(L, "log_rate"),
                     show_default=True, help="Actuator states, frames and metrics logged per second.")(f)
    f = click.option("--retract", type=click.FloatRange(min=0, min_open=True), default=None,
                     help="How far the tool backs off along its axis to reconfigure, machine unit "
                          "(default: the machine file's [tool] retract).")(f)
    f = click.option("--reconfigure/--no-reconfigure", default=default(R, "reconfigure"), show_default=True,
                     help="Where no continuous choice passes, stop the cut, back off, change branch and come "
                          "back (--no-reconfigure refuses instead).")(f)
    return f


def inputs_from(kw: dict):
    """InputOptions from (and taken out of) a command's keyword arguments."""
    from pmcam.jobs.inputs import InputOptions
    axis = kw.pop("tool_axis")
    return InputOptions(machine=kw.pop("machine"), work_offset=kw.pop("work_offset"), units=kw.pop("units"),
                        retract=kw.pop("retract", None), fmt=kw.pop("fmt"),
                        tool_axis=None if axis is None else tuple(axis),
                        source_kinematics=kw.pop("source_kinematics"), arc_centres=kw.pop("arc_centres"),
                        part=kw.pop("part", None), fixture=kw.pop("fixture", None))


def resolution_from(kw: dict):
    from pmcam.resolve import ResolutionSettings
    return ResolutionSettings(objective=kw.pop("objective"), smoothness=kw.pop("smoothness"),
                              torsion_weight=kw.pop("torsion_weight"), dexterity_floor=kw.pop("dexterity_floor"))


def plan_options_from(kw: dict, **outputs):
    """PlanOptions from a command's keyword arguments (inputs, resolution and timing
    options) and the given output paths and command line."""
    from pmcam.log import LogSettings
    from pmcam.log.writer import time_base
    from pmcam.jobs.plan import PlanOptions
    from pmcam.timing import TimingSettings
    resolution = dataclasses.replace(resolution_from(kw), reconfigure=kw.pop("reconfigure"))
    timing = TimingSettings(feed=kw.pop("feed"), tolerance=kw.pop("tolerance"),
                            angle_tolerance=kw.pop("angle_tolerance"), blend_max_deg=kw.pop("blend_max_deg"),
                            rate=kw.pop("rate"))
    inputs = dataclasses.replace(inputs_from(kw), tolerance=timing.tolerance)
    return PlanOptions(inputs=inputs, resolution=resolution, timing=timing,
                       logging=LogSettings(log_rate=kw.pop("log_rate"), start_time=time_base(kw.pop("start_time")) / 1e9),
                       **outputs)
