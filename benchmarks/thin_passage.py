"""How long a thin-passage file takes to decide: the bundled 8,000-row spiral (its band
about 1.5 deg wide in torsion, thinner than the 5 deg grid), planned on grids refined
down to 1.25 deg, and the same spiral leaning to 52.7 deg, whose band closes in the rest's
working mode (refused). Target: each decided within 30 s on the 2-core machine. Also
``pmcam check``'s per-row answer on both.

    python benchmarks/thin_passage.py
"""

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent.parent / "samples"))

import numpy as np  # noqa: E402

from make_samples import thin  # noqa: E402
from pmcam.jobs.check import CheckOptions, run_check  # noqa: E402
from pmcam.report.rows import plan_report, refusal_reason  # noqa: E402
from pmcam.resolve import resolve  # noqa: E402
from pmcam.machine.rest import load_machine  # noqa: E402
from pmcam.timing import time_plan  # noqa: E402
from pmcam.toolpath import Toolpath  # noqa: E402


def toolpath(peak_deg: float) -> Toolpath:
    rows = np.array(thin(peak_deg))
    n = len(rows)
    return Toolpath(f"thin {peak_deg}", rows[:, :3], rows[:, 3:6], None, None, rows[:, 6], np.zeros(n, bool),
                    np.arange(n) + 3)


def main():
    machine = load_machine("seed")
    resolve(machine, toolpath(52.55))                      # numba's first compile out of the figures
    for peak in (52.55, 52.7):
        tp = toolpath(peak)
        start = time.perf_counter()
        res = resolve(machine, tp)
        decided = time.perf_counter() - start
        if res.ok:
            timing = time_plan(machine, tp, res)
            total = time.perf_counter() - start
            print(f"tilt {peak}: planned (finest step {res.finest_step_deg} deg, min dexterity "
                  f"{res.dex.min():.3f}), resolved in {decided:.1f} s, timed too in {total:.1f} s "
                  f"(cycle {timing.cycle_time:.2f} s)")
        else:
            reason = refusal_reason(plan_report(machine, tp, res))
            print(f"tilt {peak}: refused in {decided:.1f} s: {reason}")
    with tempfile.TemporaryDirectory() as tmp:
        for peak in (52.55, 52.7):
            path = Path(tmp) / f"thin{peak}.csv"
            np.savetxt(path, np.array(thin(peak)), fmt="%.6f", delimiter=",", header="x,y,z,i,j,k,feed", comments="")
            start = time.perf_counter()
            outcome = run_check(path, CheckOptions())
            print(f"tilt {peak}: pmcam check per row in {time.perf_counter() - start:.1f} s: "
                  f"{outcome.report['feasible']} of {outcome.report['poses']} rows feasible")


if __name__ == "__main__":
    main()
