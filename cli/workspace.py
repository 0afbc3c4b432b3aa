"""``pmcam workspace``: the machine's whole usable workspace with its boundary, in the kinds
a parallel-robot designer compares, and the paper's dexterity maps."""

from pathlib import Path

import click

from .options import machine_option, numbers


_RANGE = numbers("MIN,MAX,STEP", lambda v: v[2] > 0 and v[1] >= v[0], "MIN <= MAX and STEP > 0")


def range_option(name, what):
    return click.option(f"--{name}", callback=_RANGE, metavar="MIN,MAX,STEP", help=what)


@click.command("workspace")
@machine_option
@range_option("x", "A fixed box in x instead of the grown one (machine unit; STEP is ignored).")
@range_option("y", "A fixed box in y (with --x and --z).")
@range_option("z", "A fixed box in z (with --x and --y).")
@click.option("--step", type=click.FloatRange(min=0, min_open=True), default=None,
              help="First lattice spacing, machine unit (default 0.2 of the seed size, scaled).")
@click.option("--levels", type=click.IntRange(0, 5), default=1, show_default=True,
              help="Refinements near the boundary, each halving the spacing.")
@click.option("--orientation", "orientations", multiple=True, callback=numbers("TILT,AZIMUTH,TORSION"),
              metavar="TILT,AZIMUTH,TORSION", help="A constant-orientation workspace, deg (repeatable; default three "
                                                   "near the rest configuration).")
@range_option("total-tilt", "Tilts of the total-orientation set, deg (default 40,40,10).")
@range_option("total-torsion", "Torsions of the total-orientation set, deg (default 40 to 50 on the rest's side).")
@click.option("--total-azimuth-step", type=click.FloatRange(min=1, max=360), default=45.0, show_default=True,
              help="Azimuths of the total-orientation set, every so many deg.")
@click.option("--orientation-step", type=click.FloatRange(min=1, max=60), default=30.0, show_default=True,
              help="The maximal workspace's orientation grid in tilt and torsion, deg (azimuth twice that).")
@click.option("--alpha-step", type=click.FloatRange(min=0.5, max=90), default=10.0, show_default=True,
              help="Centre-limb angle step, deg (must divide 360).")
@click.option("--map-z", multiple=True, type=float, help="Heights of the dexterity maps (default 2 and 2.2, scaled).")
@click.option("--map-step", type=click.FloatRange(min=0, min_open=True), default=None,
              help="Spacing of the dexterity maps (default 0.02 of the seed size, scaled).")
@click.option("--jobs", type=click.IntRange(min=1), default=None, help="Parallel processes (default: all cores).")
@click.option("--scheduler", metavar="ADDRESS", help="Run on an existing Dask distributed cluster.")
@click.option("-o", "--output", type=click.Path(file_okay=False), default="workspace", show_default=True,
              help="Directory for the report, CSV and PLY files and pictures.")
@click.pass_context
def command(ctx, machine, x, y, z, step, levels, orientations, total_tilt, total_torsion, total_azimuth_step,
            orientation_step, alpha_step, map_z, map_step, jobs, scheduler, output):
    """The usable workspace of a machine, found by a search for its boundary: the maximal
    workspace (some orientation within the tilt and torsion limits), constant-orientation
    workspaces and a total-orientation workspace, each with the adaptive centre limb, the best
    fixed alpha and the peripheral limbs only, and split by working mode; volumes with their
    error, boundary meshes (PLY), sections and the 3D surface (Figure 4); dexterity maps at two
    heights (Figure 3)."""
    import numpy as np

    from pmcam.files.atomic import write_json
    from pmcam.jobs.workspace import write_dexterity_maps, write_lattice
    from pmcam.machine.rest import load_machine
    from pmcam.report.plots import dexterity_maps, workspace_figure
    from pmcam.workspace import axis_values
    from pmcam.workspace.kinds import orientation_set
    from pmcam.workspace.survey import SurveySettings, resolution_statement, survey

    from .progress import progress_bar
    if abs(360 / alpha_step - round(360 / alpha_step)) > 1e-9:
        raise click.BadParameter(f"--alpha-step must divide 360, got {alpha_step}")
    if (x is None) != (y is None) or (y is None) != (z is None):
        raise click.UsageError("--x, --y and --z give a box together")
    m = load_machine(machine)
    total = None
    if total_tilt or total_torsion:
        side = -1.0 if m.rest_pose[3] + m.rest_pose[5] < 0 else 1.0
        tilt = axis_values(*(total_tilt or (40.0, 40.0, 10.0)))
        torsion = axis_values(*total_torsion) if total_torsion else np.sort(side * axis_values(40.0, 50.0, 10.0))
        total = orientation_set(tilt, axis_values(0.0, 360.0 - total_azimuth_step, total_azimuth_step), torsion)
    box = None if x is None else ((x[0], y[0], z[0]), (x[1], y[1], z[1]))
    settings = SurveySettings(step=step, levels=levels, box=box, alpha_step_deg=alpha_step,
                              orientation_step_deg=orientation_step, constant=orientations or None, total=total,
                              jobs=jobs or 0, scheduler=scheduler)
    out = Path(output)
    out.mkdir(parents=True, exist_ok=True)
    with progress_bar(ctx, "workspace", 10_000, grow=True) as update:
        result = survey(m, settings, update)
    summary = result.summary()
    summary["resolution_statement"] = resolution_statement(result)
    meshes = write_lattice(out, result, m)
    summary["meshes"] = meshes
    heights = list(map_z) or [2.0 * m.geometry.c / 2.0, 2.2 * m.geometry.c / 2.0]
    maps = write_dexterity_maps(out, m, heights, map_step, alpha_step)
    dexterity_maps(maps, out / "dexterity.png")
    workspace_figure(result, out / "workspace.png", heights=[1.6 * m.geometry.c / 2.0, *heights])
    write_json(out / "workspace.json", summary)
    _print(summary, result, m, out, maps)


def _print(summary, result, machine, out, maps):
    unit = machine.length_unit
    click.echo(f"machine {machine.name}: {summary['positions_evaluated']} positions evaluated on a lattice of "
               f"{summary['resolution']:g} {unit} (first {summary['first_step']:g}, refined {summary['levels']} time(s) "
               f"near the boundary), alpha every {summary['alpha_step_deg']:g} deg, in {summary['seconds']:.1f} s")
    lo, hi = summary["box"]
    grown = "grown until no feasible position lay on its faces" if summary["box_grown"] else "as given"
    click.echo(f"box x {lo[0]:g} to {hi[0]:g}, y {lo[1]:g} to {hi[1]:g}, z {lo[2]:g} to {hi[2]:g} ({grown})")
    if summary["runs_past_box"]:
        click.echo(f"the workspace runs past the box at {', '.join(summary['runs_past_box'])}: its volumes are "
                   "those inside the box")
    click.echo(f"  {'kind':<14} {'adaptive':>16} {'rest mode':>15} {'other mode':>15} {'fixed alpha':>20} "
               f"{'peripheral':>15} {'gain':>6}")
    for name, e in summary["kinds"].items():
        def v(key):
            return f"{e[key]['volume']:.3g}±{e[key]['error']:.2g}"
        gain = f"{e['adaptive_over_fixed']:.2f}" if e["adaptive_over_fixed"] else "-"
        click.echo(f"  {name:<14} {v('adaptive'):>16} {v('adaptive_rest_mode'):>15} {v('adaptive_other_mode'):>15} "
                   f"{v('fixed_alpha') + ' @' + format(e['fixed_alpha_deg'], '.0f'):>20} {v('peripheral_only'):>15} "
                   f"{gain:>6}")
    for name, e in summary["kinds"].items():
        extent = e["extent"]
        where = (f"x {extent[0][0]:g} to {extent[1][0]:g}, y {extent[0][1]:g} to {extent[1][1]:g}, "
                 f"z {extent[0][2]:g} to {extent[1][2]:g}") if extent else "empty"
        click.echo(f"  {name}: {e['label']}; adaptive region {where}")
    click.echo(f"volumes in {unit}^3 ± half the boundary band; gain: adaptive over the best fixed alpha")
    click.echo(f"written to {out}/: workspace.json, workspace_points.csv, mesh/ ({len(summary['meshes'])} PLY), "
               f"workspace.png, dexterity.png, " + ", ".join(f"dexterity_z{d.z:g}.csv" for d in maps))
