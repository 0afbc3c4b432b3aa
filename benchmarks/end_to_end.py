"""End-to-end ``pmcam plan`` on 10,000, 100,000 and 1,000,000 poses: wall time and peak memory.

Run by hand: ``python benchmarks/end_to_end.py [N ...]``. Each toolpath is the bundled
five-axis helix resampled to N rows along the same path (written as CSV once, in a
temporary directory); ``pmcam plan`` runs as a separate process and its peak resident
memory is read from the operating system. Targets (issue 7): 100,000 poses in at most
15 s; 1,000,000 in at most 150 s with peak memory under 4 GiB; time growing linearly.
"""

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pmcam.machine import load_machine
from pmcam.toolpath import read_toolpath

sys.path.insert(0, str(Path(__file__).parent))
from resolve_speed import resample  # noqa: E402

SAMPLES = Path(__file__).parent.parent / "samples"


def main():
    sizes = [int(a) for a in sys.argv[1:]] or [10_000, 100_000, 1_000_000]
    tp = read_toolpath(SAMPLES / "helix_5axis.csv", load_machine("seed"))
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            big = resample(tp, n)
            path = Path(tmp) / f"helix_{n}.csv"
            with open(path, "w") as f:
                f.write("x,y,z,i,j,k,feed\n")
                np.savetxt(f, np.column_stack([big.positions, big.axes, np.full(n, 30.0)]), fmt="%.9f", delimiter=",")
            before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
            t0 = time.perf_counter()
            done = subprocess.run(["pmcam", "-q", "plan", str(path), "-o", str(Path(tmp) / f"helix_{n}.mcap")],
                                  capture_output=True, text=True)
            wall = time.perf_counter() - t0
            peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
            status = "ok" if done.returncode == 0 else f"exit {done.returncode}: {done.stderr.strip()[:200]}"
            note = "" if peak > before / 1024 else " (peak not above an earlier run's)"
            print(f"{n:>9} poses: {wall:7.1f} s, peak memory {peak:7.0f} MiB{note}, {status}", flush=True)
    print("targets: 100,000 poses <= 15 s; 1,000,000 poses <= 150 s and < 4 GiB; linear growth")


if __name__ == "__main__":
    main()
