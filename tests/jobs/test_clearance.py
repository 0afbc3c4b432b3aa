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
from pmcam.log import iter_messages, read_log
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


def box_stl(path, centre, half: float, binary: bool = False):
    """A cube's mesh, ASCII or binary STL."""
    import struct
    v = np.array([[x, y, z] for x in (-half, half) for y in (-half, half) for z in (-half, half)]) + centre
    faces = [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6], [0, 2, 6],
             [0, 6, 4], [1, 5, 7], [1, 7, 3]]
    if binary:
        data = b"\0" * 80 + struct.pack("<I", len(faces)) + b"".join(
            struct.pack("<12fH", 0, 0, 0, *v[f].ravel(), 0) for f in faces)
        path.write_bytes(data)
    else:
        path.write_text("solid cube\n" + "".join(
            " facet normal 0 0 0\n  outer loop\n" + "".join("   vertex %.17g %.17g %.17g\n" % tuple(v[i]) for i in f)
            + "  endloop\n endfacet\n" for f in faces) + "endsolid cube\n")
    return path


def test_a_positioning_move_goes_around_the_part(tmp_path):
    """The swing's first 40 rows: the move from rest is straight in joint space. A cube
    put where the spindle passes half way through that move makes the straight move cut
    it: the plan goes around, and every logged sample keeps the spindle clear of the cube
    (an independent distance: points along the spindle's axis against the cube)."""
    from pmcam.jobs.inputs import InputOptions
    from pmcam.log.writer import sample_poses
    from pmcam.machine.bodies import body_segments
    from pmcam.machine.kinematics import platform_geometry
    from pmcam.timing import time_plan
    rows = tmp_path / "swing.csv"
    rows.write_text("\n".join((SAMPLES / "reconfigure_6axis.csv").read_text().splitlines()[:41]) + "\n")
    slim = tmp_path / "slim.toml"
    slim.write_text('name = "slim"\ninherits = "seed"\n[bodies]\nspindle_radius = 0.02\n')
    machine, tp = InputOptions(machine=str(slim)).load(rows)
    r = resolve(machine, tp, compare=False)
    timing = time_plan(machine, tp, r)
    assert timing.moves[0].kind == "positioning" and not timing.moves[0].replaced
    half_way = int(round(timing.moves[0].duration * 500))
    poses, _ = sample_poses(machine, timing.samples.take(np.array([half_way])), r)
    starts, ends = body_segments(machine, platform_geometry(machine.geometry, poses))
    centre = (starts[0, 8] + ends[0, 8]) / 2
    part = box_stl(tmp_path / "cube.stl", centre, 0.04)
    log, report = tmp_path / "around.mcap", tmp_path / "around.json"
    result = CliRunner().invoke(cli, ["plan", str(rows), "-m", str(slim), "--part", str(part), "-o", str(log),
                                      "--json", str(report), "--log-rate", "500"])
    assert result.exit_code == 0, result.output
    planned = json.loads(report.read_text())
    first = planned["timing"]["moves"][0]
    assert first["kind"] == "positioning" and first["replaced"]
    assert planned["clearance"]["pair"] == "spindle / part" and planned["clearance"]["least"] >= 0.01
    lo, hi = centre - 0.04, centre + 0.04
    t = np.linspace(0.0, 1.0, 2001)[:, None]
    least = math.inf
    for bodies in logged_bodies(load_machine(str(slim)), log):
        _, a, b, radius = bodies[8]
        points = np.asarray(a) + t * (np.asarray(b) - np.asarray(a))
        least = min(least, float(np.linalg.norm(points - np.clip(points, lo, hi), axis=1).min()) - radius)
    assert least >= 0.01 - 1e-4                        # (the axis sampled 0.0004 apart)
    # the log carries the mesh: the plan is made again from the log alone, cube and all
    assert "part.stl" in read_log(log).attachments
    part.unlink()
    exported = CliRunner().invoke(cli, ["export", str(log), "-o", str(tmp_path / "out"), "--form", "csv"])
    assert exported.exit_code == 0, exported.output


def test_stl_files_binary_and_ascii_read_alike_and_bad_ones_are_named(tmp_path):
    from pmcam.errors import InputError
    from pmcam.machine.obstacles import read_stl
    a = read_stl(box_stl(tmp_path / "a.stl", np.array([1.0, 2.0, 3.0]), 0.5), "part", 2.0)
    b = read_stl(box_stl(tmp_path / "b.stl", np.array([1.0, 2.0, 3.0]), 0.5, binary=True), "part", 2.0)
    assert len(a.vertices) == 8 and len(a.faces) == 12
    np.testing.assert_allclose(a.vertices, b.vertices, atol=1e-6)          # (binary STL holds float32)
    np.testing.assert_allclose(a.vertices.min(axis=0), [1.0, 3.0, 5.0])
    bad = tmp_path / "bad.stl"
    bad.write_text("solid x\n facet normal 0 0 0\n  outer loop\n   vertex 0 0 zero\n")
    with pytest.raises(InputError, match=r"bad.stl:4:4: a vertex needs three numbers, got 'vertex 0 0 zero'"):
        read_stl(bad, "part")
    short = tmp_path / "short.stl"
    short.write_bytes(b"\0" * 80 + (3).to_bytes(4, "little") + b"\0" * 10)
    with pytest.raises(InputError, match=r"short.stl: a binary STL of 3 triangles is 234 bytes, this one 94"):
        read_stl(short, "part")
