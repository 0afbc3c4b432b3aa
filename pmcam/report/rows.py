"""Check and plan reports: JSON-ready dictionaries built from results; no solver is
called here and nothing is formatted for a terminal (that is :mod:`pmcam_cli.format`).

Angles in reports are degrees; lengths in the machine unit; rows are 1-based data rows of
the toolpath and ``line`` the file line.
"""

from __future__ import annotations

import math

import numpy as np

from pmcam.machine.constraints import machine_mode
from pmcam.machine.frames import torsion, wrap_angle
from pmcam.files.atomic import write_csv
from pmcam.machine.model import Machine
from pmcam.resolve.results import Resolution, RowReport
from pmcam.toolpath import Toolpath


def _num(value, digits=6):
    """A finite number rounded, else None (JSON has no NaN): a verdict with no value, such
    as a refused reconfiguration's, has None."""
    if value is None:
        return None
    value = float(value)
    return round(value, digits) if math.isfinite(value) else None


def tool_torsion_deg(toolpath: Toolpath, row: int, tau: float) -> float:
    """Torsion about the tool axis (deg): the chosen tau for five-axis input, the given
    tool frame's phi + psi for six-axis input."""
    if toolpath.five_axis:
        return float(np.degrees(wrap_angle(tau)))
    return float(np.degrees(torsion(toolpath.euler[row, 0], toolpath.euler[row, 2])))


def row_entry(toolpath: Toolpath, report: RowReport) -> dict:
    return {
        "row": report.row + 1,
        "line": int(toolpath.lines[report.row]),
        "feasible": report.feasible,
        "alpha_deg": _num(np.degrees(wrap_angle(report.alpha)), 4),
        "torsion_deg": _num(tool_torsion_deg(toolpath, report.row, report.tau), 4),
        "kappa_v": _num(report.kappa_v),
        "kappa_w": _num(report.kappa_w),
        "violations": [{"constraint": v["constraint"], "value": _num(v["value"]), "limit": _num(v["limit"]),
                        **({"pair": v["pair"]} if "pair" in v else {})} for v in report.violations],
        "modes": list(report.modes),
    }


def check_report(machine: Machine, toolpath: Toolpath, rows: list[RowReport], all_rows: bool = False) -> dict:
    """The ``pmcam check`` report: every pose, feasible when some state in the machine's
    working mode satisfies all. ``rows``: the rows searched (every row with ``all_rows``,
    else the failing ones); a row not among them is feasible. Each row lists its working
    modes (signs of det(J_a) with a feasible state)."""
    infeasible = [r for r in rows if not r.feasible]
    return {
        "toolpath": toolpath.source,
        "machine": machine.name,
        "machine_mode": int(machine_mode(machine)),
        "poses": len(toolpath),
        "feasible": len(toolpath) - len(infeasible),
        "rows": [row_entry(toolpath, r) for r in (rows if all_rows else infeasible)],
        "warnings": list(toolpath.warnings),
    }


def row_list(rows: list[int]) -> str:
    """1-based rows as ranges: "3-7, 12"."""
    out = []
    for row in sorted(rows):
        if out and row == out[-1][1] + 1:
            out[-1][1] = row
        else:
            out.append([row, row])
    return ", ".join(f"{a}-{b}" if b > a else f"{a}" for a, b in out)


def _sign(mode: int) -> str:
    return "det(J_a) > 0" if mode > 0 else "det(J_a) < 0"


def other_mode_reason(report: dict) -> str:
    """What the report's rows feasible only in the other working mode mean, or ""."""
    mode = report["machine_mode"]
    other = [e["row"] for e in report["rows"] if e["modes"] and mode not in e["modes"]]
    if not other:
        return ""
    return (f"{len(other)} of them (rows {row_list(other)}) are feasible only in the other working mode, "
            f"with {_sign(-mode)} where the rest configuration has {_sign(mode)}: no motion from the rest "
            "configuration reaches them without crossing a singularity (a machine file whose [rest] lies in "
            "that mode could reach them)")


def refusal_reason(report: dict) -> str:
    """Why a plan whose rows cannot all be made feasible is refused."""
    rows = report["rows"]
    alone = sum(r["feasible"] for r in rows)
    finest = report.get("finest_step_deg")
    parts = [f"{len(rows)} of {report['poses']} poses cannot be made feasible"
             + (f" on grids refined down to {finest:g} deg" if finest else "")
             + (f" ({alone} of them are feasible alone, but no continuous choice reaches them)" if alone else "")]
    if other := other_mode_reason(report):
        parts.append(other)
    for c in report.get("closed_passages", []):
        parts.append(f"no continuous choice of the centre-limb angle{' and torsion' if report['five_axis'] else ''} "
                     f"passes rows {c['first_row']}-{c['last_row']} (lines {c['first_line']}-{c['last_line']}), "
                     f"where the reachable set dies, though every row there is feasible on its own"
                     + (", and no branch goes on from there, so a reconfiguration cannot pass it either"
                        if report.get("reconfigure", True) else
                        " (--no-reconfigure: the cut may not stop there to change branch)"))
    return "; ".join(parts + ["nothing was planned"])


#: The binding "constraint" of a row that is feasible on its own but that no continuous
#: choice along the path reaches (its feasible centre-limb angles are cut off from its
#: neighbours').
DISCONNECTED = "no continuous choice"


def row_ranges(entries: list[dict], include_feasible: bool = False) -> list[dict]:
    """Group consecutive rows with the same binding constraint: the infeasible rows, and
    with ``include_feasible`` also rows the plan could not reach continuously."""
    out = []
    for e in entries:
        if e["feasible"] and not include_feasible:
            continue
        binding = (e["violations"][0] if e["violations"] else
                   {"constraint": DISCONNECTED if e["feasible"] else "?", "value": None, "limit": None})
        margin = (None if binding["value"] is None or binding["limit"] is None
                  else abs(binding["value"] - binding["limit"]))
        if (out and out[-1]["last_row"] == e["row"] - 1 and out[-1]["constraint"] == binding["constraint"]
                and out[-1].get("pair") == binding.get("pair")):
            r = out[-1]
            r["last_row"], r["last_line"] = e["row"], e["line"]
            if margin is not None and (r["worst_by"] is None or margin > r["worst_by"]):
                r["worst_by"], r["value"], r["limit"] = margin, binding["value"], binding["limit"]
        else:
            out.append({"first_row": e["row"], "last_row": e["row"], "first_line": e["line"],
                        "last_line": e["line"], "constraint": binding["constraint"],
                        "value": binding["value"], "limit": binding["limit"], "worst_by": margin,
                        **({"pair": binding["pair"]} if "pair" in binding else {})})
    return out


def plan_report(machine: Machine, toolpath: Toolpath, resolution: Resolution) -> dict:
    """The redundancy part of the plan report: what was chosen and how it compares."""
    toolpath_rows = len(toolpath)
    worst_row = int(np.argmin(resolution.dex)) if toolpath_rows else 0
    crossings = [{"first_row": a + 1, "last_row": b + 1, "first_line": int(toolpath.lines[a]),
                  "last_line": int(toolpath.lines[b])} for a, b in resolution.singular_crossings]
    return {
        "toolpath": toolpath.source,
        "machine": machine.name,
        "machine_mode": int(machine_mode(machine)),
        "poses": toolpath_rows,
        "five_axis": toolpath.five_axis,
        "segments": len(resolution.segments) - len(resolution.reconfigurations),
        "reconfigure": resolution.settings.reconfigure,
        "reconfigurations": [{"row": row + 1, "line": int(toolpath.lines[row])} for row in resolution.reconfigurations],
        "knots": int(sum(len(s.s) for s in resolution.segments)),
        "path_length": _num(resolution.s[-1] if toolpath_rows else 0.0),
        "objective": resolution.settings.objective,
        "feasible": bool(resolution.ok),
        "min_dexterity": _num(resolution.dex.min()),
        "min_dexterity_row": worst_row + 1,
        "comparison": {name: {k: None if v is None else _num(v) for k, v in metrics.items()}
                       for name, metrics in resolution.comparison.items()},
        "singular_crossings": crossings,
        "closed_passages": [{"first_row": c["first_row"] + 1, "last_row": c["last_row"] + 1,
                             "first_line": int(toolpath.lines[c["first_row"]]),
                             "last_line": int(toolpath.lines[c["last_row"]]),
                             "finest_step_deg": c["finest_step_deg"]} for c in resolution.closed],
        "finest_step_deg": resolution.finest_step_deg,
        "rows": [row_entry(toolpath, r) for r in resolution.infeasible
                 if not r.feasible or _cut_off(resolution, r.row)],
        "warnings": list(toolpath.warnings),
    }


def _cut_off(resolution: Resolution, row: int) -> bool:
    """A row the choice fails, feasible alone, in a segment where every failing row is
    feasible alone: it is cut off from its neighbours (no continuous choice reaches it).
    In a segment broken by a row infeasible alone it is only collateral."""
    for seg in resolution.segments:
        if seg.lo <= row < seg.hi:
            return all(r.feasible for r in resolution.infeasible if seg.lo <= r.row < seg.hi)
    return False


def timing_report(timing) -> dict:
    """The time parameterisation part of the plan report (seconds)."""
    return {
        "cycle_time": _num(timing.cycle_time), "cutting_time": _num(timing.cutting_time),
        "cutting_time_optimum": _num(timing.cutting_optimum),
        "jerk_overhead": _num(timing.cutting_time / timing.cutting_optimum - 1.0) if timing.cutting_optimum > 0 else 0.0,
        "feed_share": _num(timing.feed_share), "max_tcp_deviation": _num(timing.max_tcp_deviation, 9),
        "max_axis_deviation_deg": _num(timing.max_axis_deviation, 6),
        "blends": int(timing.blends), "stops": int(timing.stops),
        "samples": int(len(timing.samples.t)),
        "reconfiguration_time": _num(sum(mv.duration for mv in timing.moves if mv.kind == "reconfiguration")),
        "moves": [{"kind": mv.kind, "from_row": None if mv.first_row is None else mv.first_row + 1,
                   "to_row": None if mv.last_row is None else mv.last_row + 1, "duration": _num(mv.duration),
                   "optimum": _num(mv.optimum), "replaced": mv.replaced} for mv in timing.moves],
        "feed_reductions": [{"first_row": r["first_row"] + 1, "last_row": r["last_row"] + 1, "limit": r["limit"]}
                            for r in timing.reductions],
        "warnings": list(timing.warnings),
        "notices": [{"time": _num(t), "message": text} for t, text in timing.notices],
    }


def write_setpoints(path, samples) -> None:
    """t, L1..L7 positions, velocities and accelerations at the output rate, as CSV."""
    names = [f"L{i}" for i in range(1, 8)]
    header = ["t"] + names + [f"{n}_vel" for n in names] + [f"{n}_acc" for n in names]
    write_csv(path, header, [samples.t, *samples.position.T, *samples.velocity.T, *samples.acceleration.T],
              ["%.6f"] + ["%.9g"] * 21)
