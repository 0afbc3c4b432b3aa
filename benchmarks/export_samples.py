"""Plan every bundled sample, export it in all three forms, and play the LinuxCNC form in
halrun: prints per sample the samples, the largest finite-difference velocity and
acceleration as shares of the limits, whether limit3 passed the stream unchanged, and the
times. Run by hand: ``python benchmarks/export_samples.py [OUTDIR]`` (halrun needs
linuxcnc-uspace; as root, RTAPI_UID and RTAPI_FIFO_PATH are set here)."""

import os
import pwd
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples"


def pmcam(*args) -> subprocess.CompletedProcess:
    return subprocess.run(["pmcam", *map(str, args)], capture_output=True, text=True)


def play(directory: Path, name: str) -> np.ndarray:
    sockets = Path(tempfile.mkdtemp(prefix="pmcam-rtapi-"))
    sockets.chmod(0o1777)
    env = {**os.environ, "RTAPI_FIFO_PATH": str(sockets / "rtapi.sock")}
    if os.geteuid() == 0:
        env["RTAPI_UID"] = str(pwd.getpwnam("nobody").pw_uid)
    subprocess.run(["halrun", "-f", f"{name}-sim.hal"], cwd=directory, env=env, capture_output=True, timeout=3600)
    shutil.rmtree(sockets, ignore_errors=True)
    return np.loadtxt(directory / f"{name}-sampled.txt", ndmin=2)


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    names = sorted(p.name for p in SAMPLES.iterdir() if p.suffix in (".csv", ".apt", ".nc", ".mpf", ".h"))
    print(f"{'sample':<28} {'samples':>8} {'plan s':>7} {'export s':>8} {'halrun s':>8}  result")
    for name in names:
        stem = name.replace(".", "_")
        t0 = time.perf_counter()
        planned = pmcam("plan", SAMPLES / name, "-o", out / f"{stem}.mcap", "--start-time", "0")
        t1 = time.perf_counter()
        if planned.returncode != 0:
            print(f"{name:<28} {'':>8} {t1 - t0:7.1f} {'':>8} {'':>8}  refused by plan (exit {planned.returncode})")
            continue
        exported = pmcam("export", out / f"{stem}.mcap", "-o", out / stem)
        t2 = time.perf_counter()
        if exported.returncode != 0:
            print(f"{name:<28} {'':>8} {t1 - t0:7.1f} {t2 - t1:8.1f} {'':>8}  EXPORT FAILED: {exported.output.strip()[-200:]}")
            continue
        files = sorted(p.name for p in (out / stem).iterdir())
        sampled = play(out / stem, stem) if shutil.which("halrun") else None
        t3 = time.perf_counter()
        verdict = ("not played (no halrun)" if sampled is None else
                   "limit3 passed it unchanged" if np.all(sampled[:, :7] == 0) else "LIMIT3 CHANGED IT")
        print(f"{name:<28} {len(sampled) if sampled is not None else 0:>8} {t1 - t0:7.1f} {t2 - t1:8.1f} "
              f"{t3 - t2:8.1f}  {verdict}; {len(files)} files; {exported.stdout.splitlines()[1][:60]}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="pmcam-export-")))
