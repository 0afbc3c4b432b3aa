"""Time-parameterising a 100,000-pose path (target: at most 10 s here).

Run by hand: ``python benchmarks/timing_speed.py [N]``. The bundled six-axis circle and
five-axis helix, resampled to N poses along the same path, are resolved and then timed
rest to rest; the printed time is the time parameterisation alone.
"""

import sys
import time
from pathlib import Path

from pmcam.machine.rest import load_machine
from pmcam.resolve import resolve
from pmcam.timing import time_plan
from pmcam.toolpath import read_toolpath

sys.path.insert(0, str(Path(__file__).parent))
from resolve_speed import resample  # noqa: E402

SAMPLES = Path(__file__).parent.parent / "samples"


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 100_000
    machine = load_machine("seed")
    for name in ("circle_6axis.csv", "helix_5axis.csv"):
        tp = resample(read_toolpath(SAMPLES / name, machine), n)
        res = resolve(machine, tp, compare=False)
        t0 = time.perf_counter()
        timing = time_plan(machine, tp, res)
        t1 = time.perf_counter()
        print(f"{name} resampled to {n} poses: time parameterisation {t1 - t0:.2f} s; cycle "
              f"{timing.cycle_time:.2f} s, cutting {timing.cutting_time:.2f} s against the optimum "
              f"{timing.cutting_optimum:.2f} s (+{100 * (timing.cutting_time / timing.cutting_optimum - 1):.0f} %), "
              f"TCP deviation {timing.max_tcp_deviation:.2g}")
    print("target: time-parameterising 100,000 poses in at most 10 s")


if __name__ == "__main__":
    main()
