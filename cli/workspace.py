"""``pmcam workspace``: the paper's workspace and dexterity analysis of a machine."""

from pathlib import Path

import click

from .options import machine_option


def _range(ctx, param, value):
    if value is None:
        return None
    try:
        low, high, step = (float(v) for v in value.split(","))
    except ValueError:
        raise click.BadParameter(f"expected MIN,MAX,STEP, got {value!r}") from None
    if not (step > 0 and high >= low):
        raise click.BadParameter(f"expected MIN <= MAX and STEP > 0, got {value!r}")
    return low, high, step


def range_option(name, what):
    return click.option(f"--{name}", callback=_range, metavar="MIN,MAX,STEP", help=f"{what} (default: the seed working region, scaled).")


@click.command("workspace")
@machine_option
@range_option("x", "x range, machine unit")
@range_option("y", "y range, machine unit")
@range_option("z", "z range, machine unit")
@range_option("azimuth", "tilt azimuth range, deg")
@range_option("tilt", "tilt range, deg")
@range_option("torsion", "torsion range, deg")
@click.option("--alpha-step", type=click.FloatRange(min=0.5, max=90), default=10.0, show_default=True,
              help="Centre-limb angle step, deg (must divide 360).")
@click.option("--map-z", multiple=True, type=float, help="Heights of the dexterity maps (default 2 and 2.2, scaled).")
@click.option("-o", "--output", type=click.Path(file_okay=False), default="workspace", show_default=True,
              help="Directory for the report, CSV files and pictures.")
@click.pass_context
def command(ctx, machine, x, y, z, azimuth, tilt, torsion, alpha_step, map_z, output):
    """Workspace and dexterity analysis: feasible volume with the adaptive centre limb,
    with the best fixed alpha and with the peripheral limbs only; dexterity maps at two
    heights (Figure 3) and the feasible workspace in 3D (Figure 4)."""
    import numpy as np

    from pmcam.io import write_csv, write_json
    from pmcam.plots import dexterity_maps, workspace_3d
    from pmcam.rest import load_machine
    from pmcam.workspace import PoseGrid, analyse, axis_values, dexterity_map

    if abs(360 / alpha_step - round(360 / alpha_step)) > 1e-9:
        raise click.BadParameter(f"--alpha-step must divide 360, got {alpha_step}")
    m = load_machine(machine)
    grid = PoseGrid.default(m)
    overrides = {k: axis_values(*v) for k, v in dict(x=x, y=y, z=z, azimuth=azimuth, tilt=tilt,
                                                      torsion=torsion).items() if v is not None}
    from dataclasses import replace
    grid = replace(grid, alpha_step_deg=alpha_step, **overrides)
    out = Path(output)
    out.mkdir(parents=True, exist_ok=True)
    from .progress import progress_bar
    total = grid.positions().shape[0] * grid.orientations().shape[0]
    with progress_bar(ctx, "workspace", total) as update:
        result = analyse(m, grid, lambda n, _total: update(n))
    summary = result.summary()
    heights = list(map_z) or [2.0 * m.geometry.c / 2.0, 2.2 * m.geometry.c / 2.0]
    maps = [dexterity_map(m, grid, h) for h in heights]
    for dmap in maps:
        yy, xx = np.meshgrid(dmap.y, dmap.x, indexing="ij")
        write_csv(out / f"dexterity_z{dmap.z:g}.csv", ["x", "y", "z", "kappa_v_max", "kappa_w_max"],
                  [xx.ravel(), yy.ravel(), np.full(xx.size, dmap.z), dmap.kappa_v.ravel(), dmap.kappa_w.ravel()])
    dexterity_maps(maps, out / "dexterity.png")
    share = result.adaptive.mean(axis=1)
    keep = share > 0
    write_csv(out / "workspace_points.csv", ["x", "y", "z", "feasible_orientations", "share", "fixed_alpha_feasible"],
              [result.positions[keep, 0], result.positions[keep, 1], result.positions[keep, 2],
               result.adaptive.sum(axis=1)[keep], share[keep], result.fixed.any(axis=1)[keep].astype(int)],
              ["%.10g", "%.10g", "%.10g", "%d", "%.6f", "%d"])
    workspace_3d(result, out / "workspace.png")
    summary.update(machine=m.name, grid={k: [float(v[0]), float(v[-1]), float(v[1] - v[0]) if len(v) > 1 else 0.0]
                                         for k, v in (("x", grid.x), ("y", grid.y), ("z", grid.z), ("azimuth", grid.azimuth),
                                                      ("tilt", grid.tilt), ("torsion", grid.torsion))})
    write_json(out / "workspace.json", summary)
    a, f, p = summary["adaptive"], summary["fixed_alpha"], summary["peripheral_only"]
    click.echo(f"machine {m.name}: {summary['sampled_poses']} poses sampled "
               f"({summary['position_cells']} positions x {summary['orientations']} orientations), "
               f"alpha every {alpha_step:g} deg")
    click.echo(f"  {'':<28} {'poses':>9} {'share':>7} {'position cells':>15} {'volume':>10}")
    for label, e in (("adaptive centre limb", a), (f"best fixed alpha ({f['alpha_deg']:.0f} deg)", f),
                     ("peripheral limbs only", p)):
        click.echo(f"  {label:<28} {e['poses']:>9} {e['fraction']:>7.1%} {e['position_cells']:>15} {e['volume']:>10.4g}")
    ratio = a["poses"] / f["poses"] if f["poses"] else float("inf")
    click.echo(f"  the adaptive centre limb makes {ratio:.2f} times as many poses feasible as the best fixed alpha")
    click.echo(f"written to {out}/: workspace.json, workspace_points.csv, workspace.png, dexterity.png, "
               + ", ".join(f"dexterity_z{d.z:g}.csv" for d in maps))
