"""What pmcam tells: the tables and JSON reports of ``check`` and ``plan``, the setpoints
file, and the pictures (plans, scenes, workspace figures).
"""

from pmcam.report.rows import check_report, plan_report, refusal_reason, row_entry, row_ranges, timing_report, write_setpoints
from pmcam.report.plots import dexterity_maps, performance_map, plan_plot_from_log, scene_picture, workspace_figure

__all__ = ["check_report", "dexterity_maps", "performance_map", "plan_plot_from_log", "plan_report", "refusal_reason", "row_entry", "row_ranges", "scene_picture", "timing_report", "workspace_figure", "write_setpoints"]
