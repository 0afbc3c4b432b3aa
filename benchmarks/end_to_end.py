"""End-to-end ``pmcam plan`` on 10,000, 100,000 and 1,000,000 poses: wall time and peak memory.

Run by hand: ``python benchmarks/end_to_end.py [N ...]``. Each toolpath is the bundled
five-axis helix resampled to N rows along the same path (written as CSV once, in a
temporary directory); ``pmcam plan`` runs as a separate process and its peak resident
memory is read from the operating system (the peak resident set, and the peak of its
anonymous part, polled every 20 ms: the rest is page cache of the row store and of the
libraries, which the kernel reclaims). Targets: 100,000 poses in at most
15 s; 1,000,000 in at most 150 s with peak memory under 4 GiB; time growing linearly.
"""

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pmcam.machine.rest import load_machine
from pmcam.toolpath import read_toolpath

sys.path.insert(0, str(Path(__file__).parent))
from resolve_speed import resample  # noqa: E402

SAMPLES = Path(__file__).parent.parent / "samples"


def _anonymous_mib(pid) -> float:
    try:
        with open(f"/proc/{pid}/status") as f:
            fields = dict(line.split(":", 1) for line in f if ":" in line)
        return int(fields["RssAnon"].split()[0]) / 1024
    except (OSError, KeyError, ValueError):
        return 0.0


def write_toolpath(n: int, path: Path):
    big = resample(read_toolpath(SAMPLES / "helix_5axis.csv", load_machine("seed")), n)
    with open(path, "w") as f:
        f.write("x,y,z,i,j,k,feed\n")
        np.savetxt(f, np.column_stack([big.positions, big.axes, np.full(n, 30.0)]), fmt="%.9f", delimiter=",")


def main():
    if sys.argv[1:2] == ["--write"]:
        return write_toolpath(int(sys.argv[2]), Path(sys.argv[3]))
    sizes = [int(a) for a in sys.argv[1:]] or [10_000, 100_000, 1_000_000]
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            path = Path(tmp) / f"helix_{n}.csv"
            # in another process: a child's peak counts its parent's pages until it execs
            subprocess.run([sys.executable, __file__, "--write", str(n), str(path)], check=True)
            t0 = time.perf_counter()
            child = subprocess.Popen(["pmcam", "-q", "plan", str(path), "-o", str(Path(tmp) / f"helix_{n}.mcap")],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            anon = 0.0
            while True:                        # RssAnon has no peak counter: poll it
                pid, status, usage = os.wait4(child.pid, os.WNOHANG)
                if pid:
                    break
                anon = max(anon, _anonymous_mib(child.pid))
                time.sleep(0.02)
            wall = time.perf_counter() - t0
            child.returncode = os.waitstatus_to_exitcode(status)
            peak = usage.ru_maxrss / 1024      # this child's own peak resident set
            stderr = child.stderr.read()
            status = "ok" if child.returncode == 0 else f"exit {child.returncode}: {stderr.strip()[:200]}"
            print(f"{n:>9} poses: {wall:7.1f} s, peak memory {peak:7.0f} MiB "
                  f"(anonymous {anon:5.0f} MiB), {status}", flush=True)
    print("targets: 100,000 poses <= 15 s; 1,000,000 poses <= 150 s and < 4 GiB; linear growth")


if __name__ == "__main__":
    main()
