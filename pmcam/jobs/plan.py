"""The whole plan of one toolpath: read, check, resolve, time, log and report.

Both ``pmcam plan`` and ``pmcam batch`` run :func:`run_plan`; the front end only prints.
Files (log, JSON report, setpoints, pictures) are written atomically; a refused plan
writes its JSON report (if asked for) and no log.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

from pmcam.files import arrays as store
from pmcam.errors import RefusedError
from pmcam.jobs.inputs import InputOptions
from pmcam.files.atomic import write_json
from pmcam.log import LogSettings, clearance_entry, logged_plan, sample_violations, time_base, write_plan_log
from pmcam.report.rows import plan_report, refusal_reason, timing_report, write_setpoints
from pmcam.resolve import ResolutionSettings, resolve
from pmcam.timing import TimingSettings, time_plan


@dataclass
class PlanOptions:
    """Everything a plan takes: its inputs, the settings of each stage (which hold the
    defaults), the files to write and the command line for the log."""
    inputs: InputOptions = field(default_factory=InputOptions)
    resolution: ResolutionSettings = field(default_factory=ResolutionSettings)
    timing: TimingSettings = field(default_factory=TimingSettings)
    logging: LogSettings = field(default_factory=LogSettings)
    log: str | None = None            # default: the toolpath's name with .mcap, in the current directory
    json: str | None = None
    map: str | None = None
    setpoints: str | None = None
    plot: str | None = None
    layout: str | None = None         # a Foxglove layout for the log
    command: str = "pmcam plan"

    def record(self) -> dict:
        """The settings as the log's metadata keeps them (the options a user sets)."""
        r, t = self.resolution, self.timing
        return {**self.inputs.record(), "objective": r.objective, "smoothness": r.smoothness,
                "torsion_weight": r.torsion_weight, "dexterity_floor": r.dexterity_floor, "feed": t.feed,
                "tolerance": t.tolerance, "angle_tolerance": t.angle_tolerance, "blend_max_deg": t.blend_max_deg,
                "rate": t.rate, "log_rate": self.logging.log_rate, "reconfigure": r.reconfigure}


@dataclass
class PlanOutcome:
    """``status`` is "planned" or "refused"; ``reason`` says why a plan was refused."""
    status: str
    report: dict
    reason: str = ""
    machine: object = None
    toolpath: object = None
    warnings: list = field(default_factory=list)


STAGES = ("read", "resolve", "time", "log")
#: Rough shares of a long plan's time per stage (a million-pose helix: 8, 88, 3, 1 %;
#: 100,000 poses: 10, 63, 24, 3 %), to show one progress bar for the whole plan.
STAGE_SHARES = {"read": 0.08, "resolve": 0.80, "time": 0.09, "log": 0.03}


def overall_progress(stage: str, fraction: float) -> float:
    """The share of the whole plan done at ``fraction`` (0 to 1) of ``stage``."""
    done = sum(STAGE_SHARES[s] for s in STAGES[:STAGES.index(stage)])
    return done + STAGE_SHARES[stage] * min(max(fraction, 0.0), 1.0)


def run_plan(toolpath_path, options: PlanOptions, progress=None) -> PlanOutcome:
    """Plan one toolpath. Unusable input raises :class:`pmcam.errors.InputError`; a plan
    refused on its merits comes back with status "refused" (and its report).
    ``progress(stage, fraction)`` hears each of :data:`STAGES` begin (fraction 0) and
    reading, resolution and timing go on (fractions rising to 1; see :func:`resolve`
    for how its repairs count)."""
    hear = progress or (lambda stage, fraction: None)

    def stage(name):
        store.release()          # the pages of one stage's long arrays leave the resident set
        hear(name, 0.0)
        return lambda fraction: hear(name, fraction)
    machine, toolpath = options.inputs.load(toolpath_path, stage("read"))
    resolution, timing, logged = _resolve_and_time(machine, toolpath, options, options.resolution, stage)
    violations = sample_violations(machine, logged) if logged is not None else []
    margin = retry_margin(violations, toolpath)
    if margin:
        retry = _resolve_and_time(machine, toolpath, options, replace(options.resolution, torsion_margin_deg=margin),
                                  stage)
        if retry[2] is not None and not sample_violations(machine, retry[2]):
            (resolution, timing, logged), violations = retry, []
            timing.notices.insert(0, (0.0, f"resolved again with the torsion {margin:.3g} deg inside its limit: "
                                           "between the rows the timed path had passed it"))
    report = plan_report(machine, toolpath, resolution)
    outcome = PlanOutcome("planned", report, machine=machine, toolpath=toolpath,
                          warnings=list(toolpath.warnings))
    if options.map:
        from pmcam.report.plots import performance_map
        performance_map(resolution, toolpath, options.map)
    if not resolution.ok:
        outcome.status, outcome.reason = "refused", refusal_reason(report)
        return _finish(outcome, options)
    if isinstance(timing, str):
        outcome.status, outcome.reason = "refused", timing
        report["timing_refused"] = timing
        return _finish(outcome, options)
    report["timing"], report["clearance"] = timing_report(timing), clearance_entry(logged, machine)
    outcome.warnings += list(timing.warnings)
    if options.setpoints:
        write_setpoints(options.setpoints, timing.samples)
    if violations:
        report["sample_violations"] = violations
        outcome.status, outcome.reason = "refused", samples_refusal(violations, logged, machine.length_unit)
        return _finish(outcome, options)
    stage("log")
    log_path = Path(options.log) if options.log else Path(Path(toolpath_path).stem + ".mcap")
    counts = write_plan_log(log_path, machine, toolpath, resolution, timing, command=options.command,
                            settings={**options.record(), "torsion_margin_deg": resolution.settings.torsion_margin_deg},
                            toolpath_file=toolpath_path,
                            warnings=outcome.warnings, log=options.logging, plan=logged, meshes=options.inputs.meshes())
    report["log"] = {"path": str(log_path), "messages": counts}
    if options.plot:
        from pmcam.report.plots import plan_plot_from_log
        plan_plot_from_log(log_path, machine, options.plot)
    if options.layout:
        from pmcam.files.atomic import atomic_output
        from pmcam.log.layout import layout_text
        with atomic_output(options.layout) as handle:
            handle.write(layout_text(machine))
    return _finish(outcome, options)


def _resolve_and_time(machine, toolpath, options: PlanOptions, settings: ResolutionSettings, stage):
    """Resolve and time once: the resolution, the timing (or the text of its refusal, or
    None where the resolution failed) and the plan at its logged samples (or None)."""
    resolution = resolve(machine, toolpath, settings, progress=stage("resolve"))
    if not resolution.ok:
        return resolution, None, None
    try:
        timing = time_plan(machine, toolpath, resolution, options.timing, progress=stage("time"))
    except RefusedError as exc:
        return resolution, str(exc), None
    logged = logged_plan(machine, toolpath, resolution, timing.samples, time_base(options.logging.start_time),
                         options.logging)
    return resolution, timing, logged


def retry_margin(violations: list[dict], toolpath) -> float:
    """The torsion margin (deg) to resolve a five-axis path again with, where its timed
    samples pass nothing but the torsion limit, and by less than 0.05 deg (the splines
    between the rows, not the choice); else 0."""
    if not violations or not toolpath.five_axis or any(v["constraint"] != "torsion" for v in violations):
        return 0.0
    over = max(abs(v["value"]) - v["limit"] for v in violations)
    return round(max(0.01, 4 * over), 4) if over < 0.05 else 0.0


def samples_refusal(violations: list[dict], logged, unit: str) -> str:
    """One line: the constraints the timed samples pass, where and by how much."""
    from pmcam.machine.constraints import CONSTRAINTS, CONSTRAINT_INDEX
    parts = []
    for v in violations:
        kind = CONSTRAINTS[CONSTRAINT_INDEX[v["constraint"]]].unit
        u = {"deg": " deg", "length": f" {unit}"}.get(kind, "")
        t = (logged.stamps[v["sample"]] - logged.stamps[0]) / 1e9
        where = f"row {v['row']}" if v["row"] is not None else "a positioning move"
        name = v["constraint"] + (f" ({v['pair']})" if "pair" in v else "")
        parts.append(f"{name} at {v['samples']} sample(s), worst {v['value']:.6g}{u} against "
                     f"{v['limit']:.6g}{u} at t = {t:.3f} s ({where})")
    return ("the timed path leaves the workspace between the rows it was resolved at: " + "; ".join(parts))


def _finish(outcome: PlanOutcome, options: PlanOptions) -> PlanOutcome:
    outcome.report["status"] = outcome.status
    if outcome.reason:
        outcome.report["reason"] = outcome.reason
    if options.json:
        write_json(options.json, outcome.report)
    return outcome
