"""Issue 15 on parts of its kind beyond the real four: a bundled five-axis sample (each one
plans where it is) moved and turned away from the workspace at random, then `pmcam setup`
with its defaults, then `pmcam plan` on what it wrote.

Run by hand: ``python benchmarks/setup_moved.py [--cases N] [--shift D] [--tilt DEG] [--plan]
[SAMPLE...]`` (default: helix, raster, crossing and thin passage, 2 cases each, on seed).
Each case moves the sample's rows by a random translation of at most ``--shift`` in each
coordinate (seed's unit) and turns them about their bounding-box centre by a random yaw and a
random tilt of at most ``--tilt`` deg (below the machine's tilt_max of 30, so that a placement
exists that puts every row back). Prints per case the share of cut rows the setup holds, the
setups, the time, and with ``--plan`` whether each setup then plans (exit status of `pmcam
plan`). Target: every row back, every setup planned.
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

SAMPLES = Path(__file__).parent.parent / "samples"
DEFAULT = ["helix_5axis.csv", "raster_5axis.csv", "crossing_5axis.csv", "thin_passage_5axis.csv"]


def moved(text: str, rng: np.random.Generator, shift: float, tilt: float) -> tuple[str, str]:
    """The CSV ``text`` (columns x, y, z, i, j, k first) with its rows moved and turned, and
    what was done, as a line."""
    lines = [line for line in text.splitlines() if not line.startswith("#")]
    header, rows = lines[0], np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    yaw = rng.uniform(-180.0, 180.0)
    towards = rng.uniform(0.0, 2 * np.pi)
    lean = np.radians(rng.uniform(0.0, tilt)) * np.array([np.cos(towards), np.sin(towards), 0.0])
    turn = Rotation.from_euler("z", yaw, degrees=True) * Rotation.from_rotvec(lean)
    offset = rng.uniform(-shift, shift, 3)
    centre = (rows[:, :3].min(axis=0) + rows[:, :3].max(axis=0)) / 2
    rows[:, :3] = turn.apply(rows[:, :3] - centre) + centre + offset
    rows[:, 3:6] = turn.apply(rows[:, 3:6])
    body = "\n".join(",".join(f"{v:.9g}" for v in row) for row in rows)
    what = (f"shift ({offset[0]:+.2f}, {offset[1]:+.2f}, {offset[2]:+.2f}), yaw {yaw:+.0f}, "
            f"tilt {np.degrees(np.linalg.norm(lean)):.0f} deg")
    return f"{header}\n{body}\n", what


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("samples", nargs="*", default=DEFAULT)
    parser.add_argument("--cases", type=int, default=2)
    parser.add_argument("--shift", type=float, default=5.0)
    parser.add_argument("--tilt", type=float, default=28.0)
    parser.add_argument("--machine", default="seed")
    parser.add_argument("--plan", action="store_true", help="plan every setup written")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    failed = 0
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.samples:
            for case in range(args.cases):
                text, what = moved((SAMPLES / name).read_text(), rng, args.shift, args.tilt)
                src = Path(tmp) / f"{Path(name).stem}-{case}.csv"
                src.write_text(text)
                report = src.with_suffix(".json")
                started = time.perf_counter()
                run = subprocess.run(["pmcam", "setup", str(src), "-m", args.machine, "--setups", "auto",
                                      "-o", str(src.with_name(src.stem + "-setup.toml")), "--json", str(report)],
                                     capture_output=True, text=True)
                seconds = time.perf_counter() - started
                if not report.exists():
                    print(f"{name} {what}: setup exited {run.returncode}: {run.stderr.strip()[-300:]}")
                    failed += 1
                    continue
                result = json.loads(report.read_text())
                planned = ""
                if args.plan:
                    codes = [subprocess.run(["pmcam", "plan", s["toolpath"], "-m", s["machine_file"],
                                             "-o", str(Path(s["toolpath"]).with_suffix(".mcap"))],
                                            capture_output=True, text=True).returncode for s in result["setups"]]
                    planned = f"; plans: {sum(c == 0 for c in codes)} of {len(codes)}"
                    failed += any(codes)
                failed += result["share"] < 1.0
                print(f"{name:<24} {what}: {result['share']:.1%} of {result['cut_rows']} cut rows in "
                      f"{len(result['setups'])} setup(s), {seconds:.0f} s{planned}", flush=True)
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
