"""The dome raster: a five-axis finishing raster over a spherical patch, the
tool normal to the surface (tilted about 40 deg), zig-zag passes joined by one step-over
chord each, one segment. Planned end to end by ``pmcam plan``: wall time, the cycle, and
the jerk-limited cutting time against the velocity- and acceleration-limited optimum.

Run by hand: ``python benchmarks/dome_raster.py [PASSES POINTS] [--saddle]`` (default
250 x 400 = 100,000 poses; ``--saddle``: the same raster over a saddle, whose choice
fails between knots at first and is repaired). Target: 100,000 poses planned in at most 15 s end to end, the
jerk-limited time within 5 % of the optimum, the tolerance held at every corner.

It also prints what stopping costs at the least: each pass is a rest-to-rest move along
a line at the feed, and each step-over a rest-to-rest chord. The jerk-limited optimum of
each (ruckig, in one dimension for a pass: the path parameter with the tightest
actuator's limits over the pass, its largest gain from TCP length to actuator; in seven
for a chord) against the velocity- and acceleration-limited optimum of the same move
(a trapezoid, or a triangle) is the overhead that no jerk-limited profile of a path that
stops there avoids.
"""

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

#: The sphere: radius and centre (seed's unit); the patch: polar angles of the passes
#: (deg, their tool tilt) and the azimuth range each pass sweeps (deg).
RADIUS, CENTRE = 0.3, np.array([-0.19, 0.0, 1.77])
POLAR, AZIMUTH = (33.0, 47.0), (-14.0, 14.0)


def dome_raster(passes: int = 250, points: int = 400) -> np.ndarray:
    """(passes * points, 6) rows x, y, z, i, j, k: pass p at polar angle POLAR[0] + p
    step, sweeping AZIMUTH forward on even passes and back on odd ones; the tool axis is
    the outward normal."""
    polar = np.radians(np.linspace(*POLAR, passes))
    azimuth = np.radians(np.linspace(*AZIMUTH, points))
    rows = []
    for p, th in enumerate(polar):
        az = azimuth if p % 2 == 0 else azimuth[::-1]
        normal = np.column_stack([np.sin(th) * np.cos(az), np.sin(th) * np.sin(az), np.full(points, np.cos(th))])
        rows.append(np.column_stack([CENTRE + RADIUS * normal, normal]))
    return np.vstack(rows)


#: The saddle (a second surface of the kind, ``--saddle``): z = SADDLE_Z + SADDLE_K (x^2 - y^2)
#: over |x|, |y| <= SADDLE_HALF, the tool's normal tilted SADDLE_TILT deg further about y.
SADDLE_Z, SADDLE_K, SADDLE_HALF, SADDLE_TILT = 2.0, 0.8, 0.06, 40.0


def saddle_raster(passes: int = 250, points: int = 400) -> np.ndarray:
    """(passes * points, 6) rows x, y, z, i, j, k: pass p along x at y = -SADDLE_HALF + p
    step, forward on even passes and back on odd ones; the tool axis is the surface normal
    turned SADDLE_TILT deg about y (so that the raster fits seed)."""
    xs = np.linspace(-SADDLE_HALF, SADDLE_HALF, points)
    c, s = np.cos(np.radians(SADDLE_TILT)), np.sin(np.radians(SADDLE_TILT))
    rows = []
    for p, y in enumerate(np.linspace(-SADDLE_HALF, SADDLE_HALF, passes)):
        x = xs if p % 2 == 0 else xs[::-1]
        n = np.column_stack([-2 * SADDLE_K * x, np.full(points, 2 * SADDLE_K * y), np.ones(points)])
        n /= np.linalg.norm(n, axis=1)[:, None]
        n = np.column_stack([c * n[:, 0] + s * n[:, 2], n[:, 1], c * n[:, 2] - s * n[:, 0]])
        rows.append(np.column_stack([x, np.full(points, y), SADDLE_Z + SADDLE_K * (x ** 2 - y ** 2), n]))
    return np.vstack(rows)


def write(path: Path, passes: int, points: int, feed: float = 30.0, surface: str = "dome"):
    rows = (saddle_raster if surface == "saddle" else dome_raster)(passes, points)
    with open(path, "w") as f:
        f.write(f"# {surface} raster, {passes} passes of {points} points, tool normal to the surface\n")
        f.write("x,y,z,i,j,k,feed\n")
        np.savetxt(f, np.column_stack([rows, np.full(len(rows), feed)]), fmt="%.9f", delimiter=",")


def _rest_to_rest(length, v, a, j) -> tuple[float, float]:
    """Jerk-limited (ruckig) and velocity- and acceleration-limited durations of a
    one-dimensional rest-to-rest move of ``length``."""
    from ruckig import InputParameter, Ruckig, Trajectory
    from pmcam.timing.path_timing import rest_to_rest
    inp, trajectory = InputParameter(1), Trajectory(1)
    inp.current_position, inp.target_position = [0.0], [float(length)]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [float(v)], [float(a)], [float(j)]
    Ruckig(1).calculate(inp, trajectory)
    return trajectory.duration, rest_to_rest(length, v, a)


def stopping_cost(path: Path, points: int, feed: float = 30.0) -> tuple[float, float]:
    """(jerk-limited, velocity- and acceleration-limited) least durations of the passes
    and step-overs as stops make them (module docstring), in seconds."""
    from pmcam.jobs.inputs import InputOptions
    from pmcam.resolve import ResolutionSettings, resolve
    from pmcam.timing import ruckig_move
    from pmcam.timing.path_timing import line_optimum
    machine, toolpath = InputOptions().load(path, lambda fraction: None)
    res = resolve(machine, toolpath, ResolutionSettings())
    q, p = np.asarray(res.actuators), np.asarray(res.path.positions)
    act = machine.actuators
    jerk = va = 0.0
    for start in range(0, len(q), points):
        qq, pp = q[start:start + points], p[start:start + points]
        step = np.linalg.norm(np.diff(pp, axis=0), axis=1)
        gain = (np.abs(np.diff(qq, axis=0)) / step[:, None]).max(axis=0)
        moves = [_rest_to_rest(step.sum(), min(feed / 60, np.min(act.velocity_max / gain)),
                               np.min(act.acceleration_max / gain), np.min(act.jerk_max / gain))]
        if start + points < len(q):                 # the step-over chord to the next pass
            a, b = q[start + points - 1], q[start + points]
            chord = ruckig_move(machine, a, b, 1e6)
            moves.append((float(chord.t[-1]), line_optimum(np.abs(b - a), act.velocity_max, act.acceleration_max)))
        jerk += sum(m[0] for m in moves)
        va += sum(m[1] for m in moves)
    return jerk, va


def main():
    args = [a for a in sys.argv[1:] if a != "--saddle"]
    surface = "saddle" if "--saddle" in sys.argv[1:] else "dome"
    passes, points = (int(a) for a in args[:2]) if len(args) > 1 else (250, 400)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "dome.csv"
        write(path, passes, points, surface=surface)
        t0 = time.perf_counter()
        run = subprocess.run(["pmcam", "-q", "plan", str(path), "-o", str(Path(tmp) / "dome.mcap"),
                              "--json", str(Path(tmp) / "dome.json")], capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if run.returncode:
            print(f"exit {run.returncode}: {run.stderr.strip()[:300]}")
            return
        timing = json.loads((Path(tmp) / "dome.json").read_text())["timing"]
        least_jerk, least_va = stopping_cost(path, points)
    print(f"{surface} raster, {passes} x {points} = {passes * points} poses: {wall:.1f} s end to end")
    print(json.dumps({k: v for k, v in timing.items() if not isinstance(v, (list, dict))}, indent=1))
    print(f"stopping at every pass end costs at least +{100 * (least_jerk / least_va - 1):.1f} % "
          f"({least_jerk:.2f} s jerk-limited against {least_va:.2f} s)")
    print("target: 100,000 poses in at most 15 s; jerk-limited within 5 % of the optimum")


if __name__ == "__main__":
    main()
