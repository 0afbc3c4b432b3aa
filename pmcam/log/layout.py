"""A Foxglove layout for pmcam's logs, built with Foxglove's own SDK (``foxglove.layouts``).

The 3D panel on ``/scene`` and ``/tcp`` in frame ``base``, its camera on the machine (lengths
in metres, as logged); plots of the actuators' stroke positions, speeds and accelerations as
shares of their limits (the limits are the lines at 0 and 1), of the dexterity with its
thresholds and of the commanded feed against the TCP speed; and the Log panel on ``/log``.
Opening a log with this layout shows the whole plan.
"""

from __future__ import annotations

import json

from pmcam.machine.model import ACTUATOR_NAMES, LENGTH_UNITS_M, Machine


def _shares(fl, field: str, title: str, colours):
    series = [fl.PlotSeries(value=f"/metrics.{field}[{k}]", label=name, color=colours[k], enabled=True,
                            timestamp_method="receiveTime") for k, name in enumerate(ACTUATOR_NAMES)]
    return fl.PlotPanel(title=title, config=fl.PlotConfig(paths=series, min_y_value=0.0, max_y_value=1.05,
                                                          show_legend=True, legend_display="top", is_synced=True))


def layout(machine: Machine) -> dict:
    """The layout as JSON data, for the size of ``machine``."""
    import foxglove.layouts as fl

    size = machine.geometry.R * LENGTH_UNITS_M[machine.length_unit]
    height = 2.0 * machine.geometry.c / 2.0 * LENGTH_UNITS_M[machine.length_unit]
    colours = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2"]
    three_d = fl.ThreeDeePanel(title="machine", config=fl.ThreeDeeConfig(
        follow_tf="base", fixed_frame="base",
        camera_state=fl.ThreeDeeCameraState(distance=5.0 * size, perspective=True, phi=60.0, theta_offset=45.0,
                                            target=(0.0, 0.0, 0.5 * height), near=0.001 * size, far=100.0 * size),
        topics={"/scene": fl.BaseRendererSceneUpdateTopicSettings(visible=True),
                "/tcp": fl.BaseRendererPoseTopicSettings(visible=True, type="axis", axis_scale=0.5 * machine.geometry.r * LENGTH_UNITS_M[machine.length_unit])}))

    def series(field, label, colour, style="solid"):
        return fl.PlotSeries(value=f"/metrics.{field}", label=label, color=colour, line_style=style, enabled=True,
                             timestamp_method="receiveTime")
    dexterity = fl.PlotPanel(title="dexterity and its thresholds", config=fl.PlotConfig(paths=[
        series("kappa_v", "kappa_v", colours[0]), series("kappa_w", "kappa_w", colours[1]),
        series("sigma_min_ja", "sigma_min(J_a)", colours[2]),
        series("kappa_v_min", "kappa_v min", colours[0], "dashed"), series("kappa_w_min", "kappa_w min", colours[1], "dashed"),
        series("sigma_min_ja_min", "sigma_min(J_a) min", colours[2], "dashed")],
        min_y_value=0.0, show_legend=True, legend_display="top", is_synced=True))
    feed = fl.PlotPanel(title=f"feed and TCP speed ({machine.length_unit}/min)", config=fl.PlotConfig(paths=[
        series("feed", "commanded feed", colours[0]), series("tcp_speed", "TCP speed", colours[3])],
        min_y_value=0.0, show_legend=True, legend_display="top", is_synced=True))
    plots = fl.TabContainer(selected_tab_index=0, tabs=[
        fl.TabItem(title="stroke", content=_shares(fl, "stroke_use", "stroke position (0 and 1: the stroke ends)", colours)),
        fl.TabItem(title="speed", content=_shares(fl, "velocity_use", "speed, share of the limit", colours)),
        fl.TabItem(title="acceleration", content=_shares(fl, "acceleration_use", "acceleration, share of the limit", colours))])
    right = fl.SplitContainer(direction="column", items=[
        fl.SplitItem(proportion=1.2, content=plots), fl.SplitItem(proportion=1, content=dexterity),
        fl.SplitItem(proportion=1, content=feed),
        fl.SplitItem(proportion=0.8, content=fl.LogPanel(title="plan", config=fl.LogConfig(
            topic_to_render="/log", min_log_level=1, show_level=True, show_time=True)))])
    whole = fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=1.4, content=three_d), fl.SplitItem(proportion=1, content=right)]))
    return json.loads(whole.to_json())


def layout_text(machine: Machine) -> str:
    """The layout as a JSON document (indented, keys in order: the same bytes every time)."""
    return json.dumps(layout(machine), indent=2, sort_keys=True) + "\n"
