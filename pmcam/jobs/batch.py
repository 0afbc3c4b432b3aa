"""Many toolpaths planned in parallel, on this machine's cores or on a Dask cluster.

Each toolpath gets its own log and JSON report in the output directory; the summary has
one row per toolpath: status (planned, refused, error), poses, cycle time (s), minimum
dexterity and the reason for any refusal. One bad toolpath never stops the others.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

from pmcam.jobs.plan import PlanOptions, run_plan

SUMMARY_COLUMNS = ["toolpath", "status", "poses", "cycle_time", "min_dexterity", "reason", "log", "report"]


def outputs_for(toolpath: str, out_dir: Path, index: int, names: dict) -> tuple[Path, Path]:
    """Log and report paths for one toolpath; the same stem twice gets a suffix."""
    stem = Path(toolpath).stem
    count = names.setdefault(stem, 0)
    names[stem] = count + 1
    if count:
        stem = f"{stem}-{count + 1}"
    return out_dir / f"{stem}.mcap", out_dir / f"{stem}.json"


def plan_job(toolpath: str, options: PlanOptions) -> dict:
    """Plan one toolpath and return its summary row; never raises for a bad toolpath.
    Runs in a worker process or on a Dask worker (the function is importable)."""
    from pmcam.errors import PmcamError
    row = {"toolpath": str(toolpath), "status": "error", "poses": "", "cycle_time": "", "min_dexterity": "",
           "reason": "", "log": "", "report": options.json or ""}
    try:
        outcome = run_plan(toolpath, options)
    except PmcamError as exc:
        row.update(reason=str(exc), report="")
        return row
    except Exception as exc:  # noqa: BLE001 - one bad toolpath never stops the others
        row.update(reason=f"internal error: {type(exc).__name__}: {exc}", report="")
        return row
    report = outcome.report
    row.update(status=outcome.status, poses=report["poses"], reason=outcome.reason,
               min_dexterity=report["min_dexterity"] if report["min_dexterity"] is not None else "")
    if outcome.status == "planned":
        row["cycle_time"] = report["timing"]["cycle_time"]
        row["log"] = report["log"]["path"]
    return row


def run_batch(toolpaths, out_dir, options: PlanOptions, jobs: int | None = None,
              scheduler: str | None = None, progress=None) -> list[dict]:
    """Plan every toolpath; rows come back in the order given. ``scheduler``: the address
    of an existing Dask distributed scheduler (the work then runs on its workers)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    names: dict = {}
    tasks = []
    for i, tp in enumerate(toolpaths):
        log, report = outputs_for(tp, out_dir, i, names)
        tasks.append((str(tp), replace(options, log=str(log), json=str(report), map=None, plot=None,
                                       setpoints=None)))
    if scheduler:
        from distributed import Client
        with Client(scheduler) as client:
            futures = client.map(plan_job, [t for t, _ in tasks], [o for _, o in tasks], pure=False)
            return _collect((f.result() for f in futures), len(tasks), progress)
    jobs = jobs or os.cpu_count() or 1
    if jobs == 1 or len(tasks) == 1:
        return _collect((plan_job(t, o) for t, o in tasks), len(tasks), progress)
    with ProcessPoolExecutor(max_workers=min(jobs, len(tasks))) as pool:
        futures = [pool.submit(plan_job, t, o) for t, o in tasks]
        return _collect((f.result() for f in futures), len(tasks), progress)


def _collect(results, total: int, progress) -> list[dict]:
    """Rows in the order given, reporting progress as each one arrives."""
    rows = []
    for row in results:
        rows.append(row)
        if progress:
            progress(len(rows), total)
    return rows


def write_summary(path, rows: list[dict]) -> None:
    """The summary table as CSV (atomically)."""
    import csv
    import io

    from pmcam.files.atomic import atomic_output
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=SUMMARY_COLUMNS)
    writer.writeheader()
    for row in rows:
        writer.writerow(row)
    with atomic_output(path) as handle:
        handle.write(buffer.getvalue())
