"""Terminal formatting of pmcam's reports (the dictionaries of :mod:`pmcam.report.rows`)."""


def format_ranges(ranges: list[dict]) -> list[str]:
    lines = [f"  {'rows':>13}  {'lines':>13}  {'binding constraint':<24} {'value':>10} {'limit':>8} {'missed by':>10}"]
    for r in ranges:
        rows = f"{r['first_row']}-{r['last_row']}" if r["last_row"] != r["first_row"] else str(r["first_row"])
        lines_ = f"{r['first_line']}-{r['last_line']}" if r["last_line"] != r["first_line"] else str(r["first_line"])
        value = "-" if r["value"] is None else f"{r['value']:.4g}"
        limit = "-" if r["limit"] is None else f"{r['limit']:.4g}"
        by = "-" if r["worst_by"] is None else f"{r['worst_by']:.3g}"
        name = r["constraint"] + (f" ({r['pair']})" if r.get("pair") else "")
        lines.append(f"  {rows:>13}  {lines_:>13}  {name:<24} {value:>10} {limit:>8} {by:>10}")
    return lines


def format_comparison(comparison: dict, unit: str) -> list[str]:
    names = [("chosen", "chosen (DP)"), ("greedy", "per-pose greedy"), ("fixed_alpha", "best fixed alpha")]
    lines = [f"  {'':<18} {'min dex':>8} {'mean dex':>9} {'max|dα/ds|':>12} {'L6 travel':>10} {'L7 travel':>10}",
             f"  {'':<18} {'':>8} {'':>9} {'deg/' + unit:>12} {unit:>10} {unit:>10}"]
    for key, label in names:
        if key not in comparison:
            continue
        m = comparison[key]
        if key == "fixed_alpha" and m.get("alpha_deg") is not None:
            label = f"fixed alpha {m['alpha_deg']:.0f}°"
        lines.append(f"  {label:<18} {m['min_dexterity']:>8.3f} {m['mean_dexterity']:>9.3f} "
                     f"{m['max_dalpha_ds_deg']:>12.1f} {m['travel_L6']:>10.3f} {m['travel_L7']:>10.3f}")
    return lines


def format_timing(t: dict, unit: str) -> list[str]:
    lines = [f"cycle time {t['cycle_time']:.3f} s: cutting {t['cutting_time']:.3f} s "
             f"(velocity- and acceleration-limited optimum {t['cutting_time_optimum']:.3f} s, "
             f"jerk limiting +{100 * t['jerk_overhead']:.1f} %), {t['feed_share']:.0%} of cutting time "
             f"at the commanded feed; largest TCP deviation {t['max_tcp_deviation']:.2g} {unit}, "
             f"tool axis {t['max_axis_deviation_deg']:.2g} deg; {t['blends']} corner(s) blended, "
             f"{t['stops']} stop(s) at corners"]
    reds = t["feed_reductions"]
    if reds:
        lines.append(f"feed reduced in {len(reds)} row range(s)" + (", the first 8:" if len(reds) > 8 else ":")
                     + " (the limits that bound there, most rows first)")
        for r in reds[:8]:
            rows = f"{r['first_row']}-{r['last_row']}" if r["last_row"] != r["first_row"] else str(r["first_row"])
            lines.append(f"  rows {rows:>11}: {r['limit']}")
    reconfigurations = [mv for mv in t["moves"] if mv["kind"] == "reconfiguration"]
    if reconfigurations:
        lines.append(f"{len(reconfigurations)} reconfiguration(s) within the cut, at row(s) "
                     + ", ".join(str(mv["from_row"]) for mv in reconfigurations)
                     + f": each stops, backs off along the tool axis, changes branch and comes back; "
                     f"{t['reconfiguration_time']:.3f} s added")
    for w in t["warnings"]:
        lines.append(f"note: {w}")
    return lines
