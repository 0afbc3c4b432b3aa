"""The log's /scene as a viewer shows it, checked against the kinematics and the published
Foxglove schemas; the layout; the rendered frame."""

import json
import re
from importlib import resources

import jsonschema
import numpy as np
import pytest
from click.testing import CliRunner
from mcap.reader import make_reader

from pmcam.log.layout import layout_text
from pmcam.log.scene import CIRCLE_POINTS, NEAR_END, dexterity_colour, stroke_colour
from pmcam.log.schemas import METRICS, SCHEMAS, TOPICS
from pmcam.machine.model import LENGTH_UNITS_M
from pmcam_cli.main import cli

from conftest import SAMPLES

PUBLISHED = resources.files("pmcam.log").joinpath("foxglove")


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    """A five-axis plan (positioning moves from and to rest around the cut), at the default rates."""
    out = tmp_path_factory.mktemp("scene") / "helix.mcap"
    result = CliRunner().invoke(cli, ["plan", str(SAMPLES / "helix_5axis.csv"), "-o", str(out), "--start-time", "0",
                                      "--layout", str(out.with_suffix(".json"))])
    assert result.exit_code == 0, result.output
    return out


def read(path):
    """{topic: [(log time, message)]} and the schemas as registered."""
    out, schemas = {}, {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            out.setdefault(channel.topic, []).append((message.log_time, json.loads(message.data)))
            schemas[channel.topic] = json.loads(schema.data)
    return out, schemas


def test_every_message_validates_against_foxglove_published_schemas(log):
    topics, registered = read(log)
    for topic, name in TOPICS.items():
        if name.startswith("foxglove."):
            published = json.loads(PUBLISHED.joinpath(name.removeprefix("foxglove.") + ".json").read_text())
            assert published["title"] == name and "foxglove-sdk" in published["$comment"]
            assert registered[topic] == published                 # the log carries Foxglove's own schema
        else:
            assert registered[topic] == METRICS
        validator = jsonschema.Draft202012Validator(registered[topic])
        for _, message in topics[topic]:
            validator.validate(message)
    bad = json.loads(json.dumps(topics["/scene"][0][1]))
    del bad["entities"][0]["cylinders"][0]["bottom_scale"]
    with pytest.raises(jsonschema.ValidationError):               # the published schemas do check
        jsonschema.validate(bad, SCHEMAS["foxglove.SceneUpdate"])


def _ends(cylinder):
    """The two end points (3,) of a logged cylinder, metres."""
    from pmcam.log.reader import pose_matrix
    m = pose_matrix(cylinder["pose"])
    half = m[:3, :3] @ [0.0, 0.0, cylinder["size"]["z"] / 2]
    return m[:3, 3] - half, m[:3, 3] + half


def _at(series, t):
    times = [s for s, _ in series]
    return series[times.index(t)][1]


def test_limbs_join_the_kinematics_joints_and_are_coloured_by_stroke_use(log, seed):
    """At every scene frame: each limb runs from its lower joint (PUS carriage at (A_i, L_i),
    SPU base joint A_i, centre U6 = (L6, L7, 0), from /joints) to N_i = O' + R p_i (the
    platform from /tf); PUS links are a long, SPU limbs L_i long, the centre link c long;
    each limb's colour is that of its stroke use; the chosen base point lies on the alpha
    circle about (X_N6, Y_N6, 0)."""
    topics, _ = read(log)
    unit = LENGTH_UNITS_M[seed.length_unit]
    g, act = seed.geometry, seed.actuators
    frames = 0
    for t, update in topics["/scene"]:
        ents = {e["id"]: e for e in update["entities"]}
        L = np.array([j["position"] for j in _at(topics["/joints"], t)["joints"]]) / unit
        tf = [m for s, m in topics["/tf"] if s == t and m["child_frame_id"] == "platform"][0]
        from pmcam.log.reader import _transform
        T = _transform(tf["translation"], tf["rotation"])
        N = (T[:3, :3] @ g.platform_points.T).T + T[:3, 3] / unit
        for i in range(5):
            cylinders = ents[f"limb{i + 1}"]["cylinders"]
            low, _ = _ends(cylinders[0])
            _, high = _ends(cylinders[-1])
            lower = np.array([g.base_points[i, 0], g.base_points[i, 1], L[i] if i in (0, 1, 3) else 0.0])
            np.testing.assert_allclose(low / unit, lower, atol=2e-6)
            np.testing.assert_allclose(high / unit, N[i], atol=2e-6)
            length = g.a if i in (0, 1, 3) else L[i]
            assert np.linalg.norm(N[i] - lower) == pytest.approx(length, rel=1e-6)
            use = (L[i] - act.stroke_min[i]) / (act.stroke_max[i] - act.stroke_min[i])
            colour = cylinders[0]["color"]
            assert [colour[k] for k in "rgba"] == pytest.approx(stroke_colour(use), abs=1e-4)
        u6, n6 = _ends(ents["centre"]["cylinders"][0])
        np.testing.assert_allclose(u6 / unit, [L[5], L[6], 0.0], atol=2e-6)
        np.testing.assert_allclose(n6 / unit, N[5], atol=2e-6)
        assert np.linalg.norm(N[5] - u6 / unit) == pytest.approx(g.c, rel=1e-6)
        circle = ents["alpha_circle"]["lines"][0]
        points = np.array([[p[k] for k in "xyz"] for p in circle["points"]]) / unit
        assert len(points) == len(circle["colors"]) == CIRCLE_POINTS and circle["type"] == 1
        centre = np.array([N[5, 0], N[5, 1], 0.0])
        rho = np.sqrt(g.c ** 2 - N[5, 2] ** 2)
        np.testing.assert_allclose(np.linalg.norm(points - centre, axis=1), rho, rtol=1e-5)
        assert np.linalg.norm(u6 / unit - centre) == pytest.approx(rho, rel=1e-5)
        assert ents["platform"]["frame_id"] == "platform" and ents["platform"]["frame_locked"]
        frames += 1
    assert frames == len(topics["/scene"]) > 10


def test_the_trail_is_the_cut_part_of_the_tcp_path_in_time_order(log, seed):
    """Every trail point is the TCP of a cutting sample logged by then (to the scene's
    precision), in time order, and the trail covers the cut samples."""
    topics, _ = read(log)
    unit = LENGTH_UNITS_M[seed.length_unit]
    times = np.array([t for t, _ in topics["/tcp"]])
    tcp = np.array([[m["pose"]["position"][k] for k in "xyz"] for _, m in topics["/tcp"]]) / unit
    cutting = np.array([m["cutting"] for _, m in topics["/metrics"]])
    covered = np.zeros(len(times), dtype=bool)
    last = -1
    for t, update in topics["/scene"]:
        for e in update["entities"]:
            for line in e["lines"] if e["id"].startswith("trail/") else []:
                points = np.array([[p[k] for k in "xyz"] for p in line["points"]]) / unit
                assert len(points) >= 2
                for point in points:
                    d = np.linalg.norm(tcp - point, axis=1)
                    d[(times > t) | ~cutting] = np.inf
                    j = int(np.argmin(d))
                    assert d[j] < 2e-6 and j >= last
                    covered[j], last = True, j
    assert covered[cutting].mean() > 0.9


def test_the_scene_is_small_per_minute_of_cycle(log):
    topics, _ = read(log)
    duration = (topics["/joints"][-1][0] - topics["/joints"][0][0]) / 1e9
    sizes = [len(json.dumps(m, separators=(",", ":"))) for _, m in topics["/scene"]]
    # bytes per minute of cycle, before compression, beyond the first frame (every entity
    # once: 45 kB, a sixth of the whole on this 2.7 s cycle)
    assert sum(sizes[1:]) / (duration / 60) < 8e6
    with open(log, "rb") as f:
        compressed = sum(c.compressed_size for c in make_reader(f).get_summary().chunk_indexes)
    assert compressed / (duration / 60) < 3e6                      # every message, compressed


def test_colours_follow_the_stroke_and_the_dexterity():
    red = stroke_colour(0.5 * NEAR_END)
    assert red == stroke_colour(1 - 0.5 * NEAR_END) and red[0] > 0.8 > 0.2 > red[1]
    mid = stroke_colour(0.5)
    assert mid[1] > 0.7 and mid[0] < 0.3                      # green at mid-stroke
    greens = [stroke_colour(u)[1] for u in np.linspace(NEAR_END, 0.5, 10)]
    assert np.all(np.diff(greens) > 0)                        # greener with more stroke left
    assert stroke_colour([0.5, 0.01]) == red                  # a two-actuator limb: the nearer end
    assert dexterity_colour(0.9)[:3] == red[:3] and dexterity_colour(float("nan"))[:3] == red[:3]
    assert dexterity_colour(3.0)[2] > 0.9 and dexterity_colour(1.0)[0] == 1.0


def test_the_layout_shows_the_log(log, seed):
    written = log.with_suffix(".json").read_text()
    assert written == (SAMPLES / "pmcam.foxglove-layout.json").read_text() == layout_text(seed)
    layout = json.loads(written)
    text = json.dumps(layout)
    fields = set(re.findall(r'"/metrics\.(\w+)', text))
    assert fields and fields <= set(METRICS["properties"])
    for name in ("stroke_use", "velocity_use", "acceleration_use", "kappa_v", "feed", "tcp_speed"):
        assert name in fields
    panels = re.findall(r'"panelType": "(\w+)"', text)
    assert {"ThreeDee", "Plot", "Log"} <= set(panels)
    assert '"/scene"' in text and '"topicToRender": "/log"' in text


def test_inspect_renders_a_frame_of_the_scene(log, tmp_path):
    out = tmp_path / "scene.png"
    result = CliRunner().invoke(cli, ["inspect", str(log), "--scene", str(out), "--at", "2.5"])
    assert result.exit_code == 0, result.output
    assert "wrote the scene at t = 2.500 s" in result.output
    import matplotlib.image
    image = matplotlib.image.imread(out)
    assert image.shape[:2] == (800, 800)
    drawn = np.any(image[..., :3] < 0.9, axis=-1)
    assert 0.03 < drawn.mean() < 0.6                          # a mechanism, not a blank or a blot
    result = CliRunner().invoke(cli, ["inspect", str(log), "--scene", str(out)])
    assert result.exit_code == 0 and "wrote the scene at t = " in result.output   # at the least dexterity


def test_a_cylinders_faces_are_quads_that_tile_its_side_and_caps():
    """Faces of one length (matplotlib pads unequal ones with uninitialised memory and
    projects it): the side's 12 quads and each 12-gon cap as a fan of 5 quads whose areas
    add up to the cap's."""
    from pmcam.report.plots import _cylinder_mesh

    points, faces = _cylinder_mesh({"x": 0.2, "y": 0.1, "z": 0.5})
    assert len(points) == 24 and {len(f) for f in faces} == {4} and len(faces) == 12 + 2 * 5

    def area(poly):                                   # a planar polygon's, by its vector area
        p = points[poly]
        return np.linalg.norm(sum(np.cross(p[i], p[(i + 1) % len(p)]) for i in range(len(p)))) / 2
    gon = 12 / 2 * np.sin(2 * np.pi / 12) * 0.1 * 0.05              # the ellipse's inscribed 12-gon
    for base in (0, 12):
        caps = [f for f in faces[12:] if f[0] == base]
        assert len(caps) == 5 and sum(area(f) for f in caps) == pytest.approx(gon, rel=1e-12)
        assert set().union(*caps) == set(range(base, base + 12))
    assert points[:12, 2] == pytest.approx(-0.25) and points[12:, 2] == pytest.approx(0.25)
