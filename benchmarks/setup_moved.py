"""Placement on parts beyond the four real toolpaths: a bundled five-axis sample (each one
plans where it is) moved and turned away from the workspace at random, then `pmcam setup`
with its defaults, then `pmcam plan` on what it wrote.

Run by hand: ``python benchmarks/setup_moved.py [--cases N] [--shift D] [--tilt DEG] [--plan]
[--dome] [SAMPLE...]`` (default: helix, raster, crossing and thin passage, 2 cases each, on seed).
Each case moves the sample's rows by a random translation of at most ``--shift`` in each
coordinate (seed's unit) and turns them about their bounding-box centre by a random yaw and a
random tilt of at most ``--tilt`` deg (below the machine's tilt_max of 30, so that a placement
exists that puts every row back). Prints per case the share of cut rows the setup holds, the
setups, the time, and with ``--plan`` whether each setup then plans (exit status of `pmcam
plan`). Target: every row back, every setup planned. ``--dome`` instead shares a part
larger than one placement can hold among setups: a spiral of 1,800 rows over a dome of
radius 60 mm, the tool normal to it and tilted up to 60 deg, on seed-dm.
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


def dome(radius: float = 60.0, polar_deg: float = 60.0, rows: int = 1800, turns: int = 12) -> str:
    """A five-axis spiral over a dome (mm): from its top down to ``polar_deg``, the tool normal."""
    t = np.linspace(0.0, 1.0, rows)
    polar, azimuth = np.radians(polar_deg) * t, 2 * np.pi * turns * t
    normal = np.column_stack([np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth), np.cos(polar)])
    body = "\n".join(",".join(f"{v:.6f}" for v in (*radius * n, *n)) + ",1500" for n in normal)
    return f"x,y,z,i,j,k,feed\n{body}\n"


def setup_and_plan(src: Path, what: str, machine: str, plan: bool, *options) -> bool:
    """`pmcam setup` on ``src``, then `pmcam plan` on each setup (``plan``); prints a line;
    True where every row is held (and every setup planned)."""
    report = src.with_suffix(".json")
    started = time.perf_counter()
    run = subprocess.run(["pmcam", "setup", str(src), "-m", machine, "--setups", "auto", *options,
                          "-o", str(src.with_name(src.stem + "-setup.toml")), "--json", str(report)],
                         capture_output=True, text=True)
    seconds = time.perf_counter() - started
    if not report.exists():
        print(f"{src.name} {what}: setup exited {run.returncode}: {run.stderr.strip()[-300:]}")
        return False
    result = json.loads(report.read_text())
    planned, ok = "", result["share"] == 1.0
    if plan:
        outcomes = []           # (exit status, seconds) of each setup's plan
        for s in result["setups"]:
            started = time.perf_counter()
            code = subprocess.run(["pmcam", "plan", s["toolpath"], "-m", s["machine_file"],
                                   "-o", str(Path(s["toolpath"]).with_suffix(".mcap"))],
                                  capture_output=True, text=True).returncode
            outcomes.append((code, time.perf_counter() - started))
        planned = "; plans: " + ", ".join(f"{'ok' if code == 0 else 'refused'} {t:.0f} s" for code, t in outcomes)
        ok &= all(code == 0 for code, _ in outcomes)
    held = ", ".join(f"{s['rows']} rows in {s['runs']} runs" for s in result["setups"])
    print(f"{src.name:<24} {what}: {result['share']:.1%} of {result['cut_rows']} cut rows in "
          f"{len(result['setups'])} setup(s) ({held}), {seconds:.0f} s{planned}", flush=True)
    return ok


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("samples", nargs="*", default=DEFAULT)
    parser.add_argument("--cases", type=int, default=2)
    parser.add_argument("--shift", type=float, default=5.0)
    parser.add_argument("--tilt", type=float, default=28.0)
    parser.add_argument("--machine", default="seed")
    parser.add_argument("--plan", action="store_true", help="plan every setup written")
    parser.add_argument("--dome", action="store_true", help="the dome on seed-dm instead")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        if args.dome:
            src = Path(tmp) / "dome.csv"
            src.write_text(dome())
            ok = setup_and_plan(src, "radius 60 mm, tilts to 60 deg", "seed-dm", args.plan, "--units", "mm")
        for name in [] if args.dome else args.samples:
            for case in range(args.cases):
                text, what = moved((SAMPLES / name).read_text(), rng, args.shift, args.tilt)
                src = Path(tmp) / f"{Path(name).stem}-{case}.csv"
                src.write_text(text)
                ok &= setup_and_plan(src, what, args.machine, args.plan)
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
