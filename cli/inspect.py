"""``pmcam inspect LOG.mcap``: what a plan's log holds; one topic exported as CSV."""

from pathlib import Path

import click


@click.command("inspect")
@click.argument("log", type=click.Path(dir_okay=False))
@click.option("--topic", help="A topic to export (with --csv), e.g. /joints.")
@click.option("--csv", "csv_path", type=click.Path(dir_okay=False), help="Write the topic's fields as CSV columns.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), help="Plot the plan (PNG).")
@click.option("--scene", "scene_path", type=click.Path(dir_okay=False),
              help="Render one frame of the /scene (PNG, isometric view).")
@click.option("--at", "at", type=float, default=None, metavar="SECONDS",
              help="The time of the --scene frame, seconds from the log's start (default: the least dexterity).")
@click.option("-m", "--machine", default=None, help="Machine for the limits in --plot (default: the log's).")
def command(log, topic, csv_path, plot_path, scene_path, at, machine):
    """Summarise LOG: duration, topics and message counts, cycle time, minimum dexterity and
    where, and the plan's warnings."""
    from pmcam.errors import InputError
    from pmcam.log import flatten, iter_messages, read_log

    contents = read_log(log)
    if (topic is None) != (csv_path is None):
        raise click.UsageError("--topic and --csv go together")
    meta = contents.metadata.get("pmcam", {})
    duration = (contents.end_ns - contents.start_ns) / 1e9
    click.echo(f"{log}: pmcam {meta.get('version', '?')} plan on machine {meta.get('machine', '?')}, "
               f"duration {duration:.3f} s, cycle time {float(meta.get('cycle_time', 'nan')):.3f} s")
    click.echo(f"command: {meta.get('command', '?')}")
    for name, (schema, count) in sorted(contents.topics.items()):
        click.echo(f"  {name:<10} {schema:<24} {count:>8} messages")
    worst, where = None, None
    if "/metrics" in contents.topics:
        for t, m in iter_messages(log, "/metrics"):
            if m.get("cutting"):
                value = min(m["kappa_v"], m["kappa_w"])
                if worst is None or value < worst:
                    worst, where = value, (t, m["row"])
        if worst is not None:
            click.echo(f"minimum dexterity min(kappa_v, kappa_w) {worst:.3f} at row {where[1]}, "
                       f"t = {(where[0] - contents.start_ns) / 1e9:.3f} s")
    scene_ns = contents.end_ns if worst is None else where[0]
    warnings = [m["message"] for _, m in iter_messages(log, "/log")] if "/log" in contents.topics else []
    click.echo(f"warnings: {len(warnings)}")
    for w in warnings:
        click.echo(f"  {w}")
    click.echo(f"attachments: {', '.join(contents.attachments) or 'none'}")
    if topic:
        if topic not in contents.topics:
            raise InputError(f"{log}: no topic {topic} (topics: {', '.join(sorted(contents.topics))})")
        from pmcam.files.atomic import atomic_output
        rows = [dict(flatten(m), log_time_s=(t - contents.start_ns) / 1e9) for t, m in iter_messages(log, topic)]
        columns = ["log_time_s"] + [k for k in rows[0] if k != "log_time_s"] if rows else ["log_time_s"]
        with atomic_output(csv_path) as handle:
            handle.write(",".join(columns) + "\n")
            for r in rows:
                handle.write(",".join("" if r.get(c) is None else str(r.get(c)) for c in columns) + "\n")
        click.echo(f"wrote {len(rows)} rows of {topic} to {csv_path}")
    if plot_path:
        from pmcam.report.plots import plan_plot_from_log
        from pmcam.machine.rest import load_machine
        plan_plot_from_log(log, load_machine(machine or meta.get("machine", "seed")), plot_path)
    if scene_path:
        from pmcam.log.reader import scene_at
        from pmcam.report.plots import scene_picture
        ns = scene_ns if at is None else contents.start_ns + int(round(at * 1e9))
        state = scene_at(log, min(max(ns, contents.start_ns), contents.end_ns))
        seconds = (state.ns - contents.start_ns) / 1e9
        scene_picture(state, scene_path, f"{Path(log).name} at t = {seconds:.3f} s")
        click.echo(f"wrote the scene at t = {seconds:.3f} s to {scene_path}")
