"""``pmcam setup TOOLPATH``: place the workpiece so that its toolpath fits the machine, or
share its rows among several setups."""

from pathlib import Path

import click

from .options import LENGTH_UNITS, format_options, machine_option, numbers, toolpath_argument


def _writes_over(toolpath, stem: Path) -> bool:
    """Whether a setup's rows file (STEM.csv, STEM-2.csv, ...) would be the toolpath read."""
    import re
    read = Path(toolpath).resolve()
    return read.parent == stem.resolve().parent and bool(
        re.fullmatch(re.escape(stem.stem) + r"(-\d+)?\.csv", read.name))


_pair = numbers("MIN,MAX", lambda v: v[0] <= v[1], "MIN <= MAX")


def _count(ctx, param, value):
    if value in (None, "auto"):
        return value
    try:
        n = int(value)
    except ValueError:
        raise click.BadParameter(f"expected a whole number or auto, got {value!r}") from None
    if n < 1:
        raise click.BadParameter(f"expected at least 1, got {n}")
    return n


def _within_the_machines(machine, centre_x, centre_y, centre_z, yaw, tilt_max) -> None:
    """The bounds given narrow the machine file's [setup] bounds: one outside them is refused
    (a machine file that inherits from the machine may widen them)."""
    b = machine.setup
    given = [("--x", centre_x, (b.centre_min[0], b.centre_max[0])), ("--y", centre_y, (b.centre_min[1], b.centre_max[1])),
             ("--z", centre_z, (b.centre_min[2], b.centre_max[2])), ("--yaw", yaw, tuple(b.yaw_deg)),
             ("--tilt-max", None if tilt_max is None else (0.0, tilt_max), (0.0, b.tilt_max_deg))]
    for name, value, (low, high) in given:
        if value is not None and not low <= value[0] <= value[1] <= high:
            tilt = name == "--tilt-max"
            shown, allowed = (f"{value[1]:g}", f"at most {high:g}") if tilt else \
                (f"{value[0]:g},{value[1]:g}", f"{low:g},{high:g}")
            raise click.BadParameter(f"{shown} is outside {machine.name}'s [setup] bounds ({allowed}): the option "
                                     f"only narrows them (a machine file that inherits from {machine.name} may "
                                     "widen them)", param_hint=f"'{name}'")


@click.command("setup")
@toolpath_argument
@machine_option
@click.option("--units", type=click.Choice(LENGTH_UNITS), default=None, help="Length unit of the toolpath (default: the machine's).")
@format_options
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None,
              help="The machine file to write (default: the toolpath's name with -setup.toml); more setups "
                   "get -2, -3, ... before .toml.")
@click.option("--setups", "count", callback=_count, default=None, metavar="N|auto",
              help="Share the rows among at most N setups (auto: as many as the reachable rows need).")
@click.option("--x", "centre_x", callback=_pair, metavar="MIN,MAX", help="Where the part's centre may go in x (narrows the machine file's [setup]).")
@click.option("--y", "centre_y", callback=_pair, metavar="MIN,MAX", help="... in y.")
@click.option("--z", "centre_z", callback=_pair, metavar="MIN,MAX", help="... in z.")
@click.option("--yaw", callback=_pair, metavar="MIN,MAX", help="Rotation about the base z axis, deg.")
@click.option("--tilt-max", type=click.FloatRange(min=0, max=90), default=None, help="Largest tilt of the part, deg (0: none).")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the search (same seed, same result).")
@click.option("--evaluations", type=click.IntRange(min=50), default=3000, show_default=True,
              help="Placements the search tries per setup, two thirds of them scored by the peripheral "
                   "limbs alone (the same seed and count, the same result).")
@click.option("--seconds", type=click.FloatRange(min=1), default=None,
              help="Stop each setup's search after so long (then the result depends on the machine's speed).")
@click.option("--sample", type=click.IntRange(min=8), default=64, show_default=True,
              help="Cut rows the search scores a placement on (every cut row is checked at the end).")
@click.option("--jobs", type=click.IntRange(min=1), default=None, help="Parallel processes (default: all cores).")
@click.option("--scheduler", metavar="ADDRESS", help="Run on an existing Dask distributed cluster.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False), help="Write the result as JSON.")
@click.pass_context
def command(ctx, toolpath, machine, units, fmt, tool_axis, source_kinematics, arc_centres, output, count, centre_x, centre_y, centre_z, yaw,
            tilt_max, seed, evaluations, seconds, sample, jobs, scheduler, json_path):
    """Find where to place the workpiece: the toolpath's centre (x, y, z), a rotation about the
    base z axis and a tilt of the part, within the machine file's [setup] bounds, so that every
    cut row is feasible, or as many as can be, with the best least dexterity. Writes a machine
    file that inherits from MACHINE and sets [workpiece], and the rows of each setup as a
    toolpath of its own (then `pmcam plan SETUP.csv -m SETUP.toml`). Each setup keeps the
    rows one continuous choice reaches, with the reconfigurations and positioning moves that
    plan will make (the others go to the next setup); in its toolpath every run of rows is
    entered and left backed off the machine's retract along the tool axis."""
    from pmcam.files.atomic import write_json
    from pmcam.jobs.inputs import InputOptions
    from pmcam.machine.rest import load_machine
    from pmcam.placement.frame import Bounds
    from pmcam.placement.setups import find_setups
    from pmcam.toolpath import read_toolpath

    from .progress import progress_bar
    m = load_machine(machine)
    reading = InputOptions(machine, units=units, fmt=fmt, tool_axis=tool_axis, source_kinematics=source_kinematics,
                           arc_centres=arc_centres)
    path = read_toolpath(toolpath, m, units, None, fmt, gcode=reading.gcode())
    _within_the_machines(m, centre_x, centre_y, centre_z, yaw, tilt_max)
    bounds = Bounds.of(m, centre_x, centre_y, centre_z, yaw, tilt_max)
    stem = Path(output) if output else Path(Path(toolpath).stem + "-setup.toml")
    if _writes_over(toolpath, stem):
        raise click.BadParameter(f"{stem} would write the setups' rows over the toolpath {toolpath} "
                                 f"({stem.stem}.csv, {stem.stem}-2.csv, ...); choose another name",
                                 param_hint="'-o' / '--output'")
    search = dict(seed=seed, evaluations=evaluations, seconds=seconds, sample=sample, jobs=jobs or 0,
                  scheduler=scheduler)
    with progress_bar(ctx, "setup", evaluations, grow=True) as update:
        result = find_setups(m, path, None if count == "auto" else (count or 1), bounds,
                             progress=lambda done, total: update(done), **search)
    cut = sum(len(s.rows) for s in result.setups) + len(result.unreachable)
    entries = _write_setups(m, machine, toolpath, path, result, stem, cut)
    share = (cut - len(result.unreachable)) / cut if cut else 0.0
    click.echo(f"{len(result.setups)} setup(s) cover {cut - len(result.unreachable)} of {cut} cut rows ({share:.1%}) "
               f"in {result.seconds:.1f} s")
    out_rows = _report_unreachable(path, result)
    if json_path:
        write_json(json_path, {"toolpath": toolpath, "machine": m.name, "cut_rows": cut, "setups": entries,
                               "covered": cut - len(result.unreachable), "share": share,
                               "unreachable": out_rows,
                               "seconds": result.seconds})
    if len(result.unreachable):
        ctx.exit(1)


def _write_setups(m, machine, toolpath, path, result, stem: Path, cut: int) -> list:
    """Each setup's machine file and rows file written, its line printed; their JSON entries."""
    from pmcam.placement.setup_file import write_setup_file
    from pmcam.toolpath import write_csv

    entries = []
    for k, s in enumerate(result.setups, start=1):
        target = stem if k == 1 else stem.with_name(f"{stem.stem}-{k}{stem.suffix}")
        name = f"{m.name}-{Path(toolpath).stem}-setup{'' if len(result.setups) == 1 else k}"
        write_setup_file(target, machine, name, s.placement, f"{Path(toolpath).name}, setup {k} of {len(result.setups)}")
        # the rows as the setup's check resolved them (one setup that holds every row too:
        # the original file's own links between runs were not checked)
        rows_file = target.with_suffix(".csv")
        linked = s.linked(path, m.retract)
        write_csv(rows_file, linked)
        q, runs = s.placement.q, int(linked.rapid.sum())     # a rapid enters each run
        entries.append({"machine_file": str(target), "toolpath": str(rows_file), "rows": len(s.rows), "runs": runs,
                        "centre": q[:3].tolist(), "yaw_deg": float(q[3]), "tilt_deg": q[4:].tolist(),
                        "min_dexterity": s.placement.min_dexterity, "mean_dexterity": s.placement.mean_dexterity})
        click.echo(f"setup {k}: {len(s.rows)} of {cut} cut rows in {runs} run(s); toolpath centre at ({q[0]:.4g}, {q[1]:.4g}, "
                   f"{q[2]:.4g}) {m.length_unit}, yaw {q[3]:.1f} deg, tilt ({q[4]:.1f}, {q[5]:.1f}) deg; least "
                   f"dexterity {s.placement.min_dexterity:.3f}, mean {s.placement.mean_dexterity:.3f}")
        click.echo(f"  pmcam plan {rows_file} -m {target}")     # (the rows file is in the machine unit)
    return entries


def _report_unreachable(path, result) -> list:
    """The rows no setup holds, printed by range with the last search's verdict; their JSON rows."""
    from pmcam.report.rows import row_ranges

    from .format import format_ranges
    out_rows = []
    if len(result.unreachable) and result.last is not None:
        import dataclasses

        from pmcam.report.rows import row_entry
        last = result.last
        verdicts = {**result.cut_off, **{int(last.rows[r.row]): dataclasses.replace(r, row=int(last.rows[r.row]))
                                         for r in last.reports}}
        out_rows = [row_entry(path, verdicts[r]) for r in sorted(int(r) for r in result.unreachable) if r in verdicts]
        click.echo(f"{len(result.unreachable)} cut rows stay out (no setup makes them feasible, or none reaches "
                   "them in a continuous plan; the last search's verdict on them):")
        for line in format_ranges(row_ranges(out_rows, include_feasible=True)):
            click.echo(line)
    return out_rows
