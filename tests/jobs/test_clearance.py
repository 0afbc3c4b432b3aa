"""Limbs thick enough to meet on a sample path: the plan turns the centre limb away from
contact where it can (an independent distance check of every logged sample agrees), and
the check refuses, naming the rows and the pair, where it cannot."""

import dataclasses
import json
import math

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.spatial.transform import Rotation

from conftest import SAMPLES
from pmcam.log import iter_messages
from pmcam.machine import evaluate_constraints, load_machine
from pmcam.machine.constraints import ALPHA_DEPENDENT, CLEARANCE
from pmcam.resolve import resolve
from pmcam.toolpath import read_toolpath
from pmcam_cli.main import cli


def thick_machine(tmp_path, radius: float):
    path = tmp_path / f"thick-{radius}.toml"
    path.write_text(f'name = "thick"\ninherits = "seed"\n[bodies]\ncentre_radius = {radius}\nstrut_radius = {radius}\n')
    return path


def point_segment(x, q, v):
    """Distance (k,) from points x (k, 3) to segments q + t v, t in [0, 1] (k, 3)."""
    t = np.clip(np.einsum("ki,ki->k", x - q, v) / np.maximum(np.einsum("ki,ki->k", v, v), 1e-300), 0.0, 1.0)
    return np.linalg.norm(x - q - t[:, None] * v, axis=1)


def segment_distance(p, u, q, v):
    """Least distance (k,) between segments p + s u and q + t v: the interior critical point
    where it lies in the unit square, else the least of the four end-to-segment distances."""
    a, b, c = (np.einsum("ki,ki->k", x, y) for x, y in ((u, u), (u, v), (v, v)))
    w = p - q
    d, e = np.einsum("ki,ki->k", u, w), np.einsum("ki,ki->k", v, w)
    den = a * c - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s, t = (b * e - c * d) / den, (a * e - b * d) / den
    inside = (den > 1e-12 * a * c) & (s >= 0) & (s <= 1) & (t >= 0) & (t <= 1)
    interior = np.where(inside, np.linalg.norm(w + np.nan_to_num(s)[:, None] * u - np.nan_to_num(t)[:, None] * v, axis=1), np.inf)
    ends = [point_segment(p, q, v), point_segment(p + u, q, v), point_segment(q, p, u), point_segment(q + v, p, u)]
    return np.minimum(interior, np.min(ends, axis=0))


def logged_bodies(machine, log):
    """The bodies' segments (start, end) and radii at every logged sample, from the log's
    /tf (platform in base) and /joints alone, by the model's own definitions."""
    g, scale = machine.geometry, 1e-3                              # the log is in metres; seed is in mm
    frames = {ns: m for ns, m in iter_messages(log, "/tf") if m["child_frame_id"] == "platform"}
    joints = {ns: [j["position"] / scale for j in m["joints"]] for ns, m in iter_messages(log, "/joints")}
    beta = 2 * np.pi * np.arange(5) / 5
    A = np.column_stack([g.R * np.cos(beta), g.R * np.sin(beta), np.zeros(5)])
    p = np.vstack([np.column_stack([g.r * np.cos(beta), g.r * np.sin(beta), np.zeros(5)]), [0, 0, -g.b]])
    b, act = machine.bodies, machine.actuators
    out = []
    for ns in sorted(joints):
        tf, L = frames[ns], joints[ns]
        R = Rotation.from_quat([tf["rotation"][k] for k in "xyzw"]).as_matrix()
        origin = np.array([tf["translation"][k] for k in "xyz"]) / scale
        N = origin + p @ R.T
        bodies = []
        for i in range(5):
            start = np.array([A[i, 0], A[i, 1], L[i]]) if i in (0, 1, 3) else A[i]
            bodies.append((f"L{i + 1}", start, N[i], b.link if i in (0, 1, 3) else b.strut))
        for i in (0, 1, 3):
            bodies.append((f"rail{i + 1}", [A[i, 0], A[i, 1], act.stroke_min[i]], [A[i, 0], A[i, 1], act.stroke_max[i]],
                           b.rail))
        tcp = origin + R @ machine.tool_in_platform[:3, 3]
        axis = R @ machine.tool_in_platform[:3, 2]
        bodies.append(("spindle", tcp + b.spindle_from * axis, tcp + b.spindle_to * axis, b.spindle))
        bodies.append(("centre", [L[5], L[6], 0.0], N[5], b.centre))
        out.append(bodies)
    return out


def least_clearance(samples) -> float:
    skip = {("L1", "rail1"), ("L2", "rail2"), ("L4", "rail4")}
    best = math.inf
    for bodies in samples:
        pairs = [(x, y) for i, x in enumerate(bodies) for y in bodies[i + 1:]
                 if (x[0], y[0]) not in skip and not (x[0].startswith("rail") and y[0].startswith("rail"))]
        p = np.array([x[1] for x, _ in pairs], float)
        q = np.array([y[1] for _, y in pairs], float)
        d = segment_distance(p, np.array([x[2] for x, _ in pairs], float) - p, q, np.array([y[2] for _, y in pairs], float) - q)
        best = min(best, float(np.min(d - [x[3] + y[3] for x, y in pairs])))
    return best


def test_the_plan_turns_the_centre_limb_away_from_contact(tmp_path):
    path = thick_machine(tmp_path, 0.1)
    thick = load_machine(str(path))
    lines = load_machine("seed")
    lines = dataclasses.replace(lines, bodies=None)
    tp = read_toolpath(SAMPLES / "helix_5axis.csv", lines)
    j = ALPHA_DEPENDENT.index(CLEARANCE)
    line_choice = resolve(lines, tp, compare=False)        # the choice of the limbs as lines ...
    at_it = evaluate_constraints(thick, line_choice.poses, line_choice.alpha[:, None]).dependent[j][:, 0]
    assert (at_it < thick.bodies.clearance).sum() > 50     # ... would bring the thick ones into contact
    log = tmp_path / "helix.mcap"
    result = CliRunner().invoke(cli, ["plan", str(SAMPLES / "helix_5axis.csv"), "-m", str(path), "-o", str(log),
                                      "--log-rate", "200"])
    assert result.exit_code == 0, result.output
    samples = logged_bodies(thick, log)
    assert len(samples) > 500
    assert least_clearance(samples) >= thick.bodies.clearance - 1e-6


def test_where_no_centre_limb_angle_keeps_clear_the_rows_and_the_pair_are_named(tmp_path):
    path = thick_machine(tmp_path, 0.2)
    report = tmp_path / "check.json"
    result = CliRunner().invoke(cli, ["check", str(SAMPLES / "helix_5axis.csv"), "-m", str(path), "--json", str(report)])
    assert result.exit_code == 1
    assert "165-184        167-186  clearance (centre link / L5 strut)" in result.output
    rows = {r["row"]: r for r in json.loads(report.read_text())["rows"]}
    binding = rows[170]["violations"][0]
    assert binding["constraint"] == "clearance" and binding["pair"] == "centre link / L5 strut"
    assert binding["limit"] == 0.01 and binding["value"] < 0.0


def test_the_independent_distance_agrees_with_the_kernel():
    """The test's own segment distance against the kernel's, on random and special segments."""
    from pmcam.machine.bodies import _segment_distance
    rng = np.random.default_rng(11)
    p, u, q, v = rng.normal(size=(4, 300, 3))
    u[:20] = 0.0                                   # points
    v[20:40] = u[20:40] * 2.0                      # parallel
    kernel = [_segment_distance(*p[k], *(p[k] + u[k]), *q[k], *(q[k] + v[k])) for k in range(300)]
    np.testing.assert_allclose(segment_distance(p, u, q, v), kernel, atol=1e-12)
    assert segment_distance(np.zeros((1, 3)), np.array([[1.0, 0, 0]]), np.array([[2.0, 1, 1]]),
                            np.array([[0.0, 0, 1]]))[0] == pytest.approx(math.sqrt(3.0))
