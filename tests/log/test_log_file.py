import json
import math

import numpy as np
import pytest
from click.testing import CliRunner
from mcap.reader import make_reader

from pmcam.errors import LogFileError
from pmcam.log import TOPICS, read_log
from pmcam_cli.main import cli

from conftest import SAMPLES


@pytest.fixture(scope="module")
def plan_log(tmp_path_factory):
    out = tmp_path_factory.mktemp("log") / "circle.mcap"
    result = CliRunner().invoke(cli, ["plan", str(SAMPLES / "circle_6axis.csv"), "-o", str(out), "--log-rate", "100"])
    assert result.exit_code == 0, result.output
    return out


def messages(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            yield schema, channel, message


def test_topics_and_schema_names(plan_log):
    contents = read_log(plan_log)
    assert {t: s for t, (s, _) in contents.topics.items()} == TOPICS
    counts = {t: c for t, (_, c) in contents.topics.items()}
    assert counts["/joints"] == counts["/tcp"] == counts["/metrics"] > 100
    assert counts["/tf"] == 2 * counts["/joints"]
    assert 0 < counts["/scene"] < counts["/joints"]          # decimated to a viewer's rate
    assert counts["/log"] >= 1                                 # the replaced positioning moves


def test_log_times_never_decrease_and_equal_each_timestamp(plan_log):
    last = -1
    for schema, channel, message in messages(plan_log):
        assert message.log_time >= last
        last = message.log_time
        data = json.loads(message.data)
        stamps = [data["timestamp"]] if "timestamp" in data else [e["timestamp"] for e in data["entities"]]
        for stamp in stamps:
            assert stamp["sec"] * 1_000_000_000 + stamp["nsec"] == message.log_time
        assert schema.encoding == "jsonschema" and channel.message_encoding == "json"


def test_no_nan_or_infinity_in_any_message(plan_log):
    def finite(x):
        if isinstance(x, dict):
            return all(finite(v) for v in x.values())
        if isinstance(x, list):
            return all(finite(v) for v in x)
        return not isinstance(x, float) or math.isfinite(x)
    for _, _, message in messages(plan_log):
        assert b"NaN" not in message.data and b"Infinity" not in message.data
        assert finite(json.loads(message.data))


def test_joints_are_named_and_scene_ids_are_stable(plan_log):
    ids, trail = set(), []
    for _, channel, message in messages(plan_log):
        data = json.loads(message.data)
        if channel.topic == "/joints":
            assert [j["name"] for j in data["joints"]] == [f"L{i}" for i in range(1, 8)]
        if channel.topic == "/scene":
            ids |= {e["id"] for e in data["entities"] if not e["id"].startswith("trail/")}
            trail += [e["id"] for e in data["entities"] if e["id"].startswith("trail/")]
    assert ids == {"base", "rails", "toolpath", "tool", "limb1", "limb2", "limb3", "limb4", "limb5", "centre",
                   "platform", "alpha_circle"}
    assert trail and len(trail) == len(set(trail))            # each piece of the trail sent once


def test_metadata_and_attachments_make_the_log_self_contained(plan_log):
    contents = read_log(plan_log)
    meta = contents.metadata["pmcam"]
    assert meta["machine"] == "seed" and "plan" in meta["command"]
    assert json.loads(meta["settings"])["log_rate"] == 100
    assert float(meta["cycle_time"]) > 0
    with open(plan_log, "rb") as f:
        attachments = {a.name: a.data for a in make_reader(f).iter_attachments()}
    assert attachments["circle_6axis.csv"] == (SAMPLES / "circle_6axis.csv").read_bytes()
    assert b'name = "seed"' in attachments["seed.toml"]


def test_chunks_are_compressed_and_indexed(plan_log):
    with open(plan_log, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary.chunk_indexes and all(c.compression == "zstd" for c in summary.chunk_indexes)
    assert summary.statistics.message_count == sum(c for _, c in read_log(plan_log).topics.values())


def test_a_refused_plan_leaves_no_log(tmp_path):
    out = tmp_path / "refused.mcap"
    result = CliRunner().invoke(cli, ["plan", str(SAMPLES / "crossing_6axis.csv"), "-o", str(out)])
    assert result.exit_code == 1
    assert list(tmp_path.iterdir()) == []
    out = tmp_path / "rapids.mcap"
    result = CliRunner().invoke(cli, ["plan", str(SAMPLES / "untwisted_rapid_5axis.csv"), "-o", str(out)])
    assert result.exit_code == 1                               # fails midway, at a positioning move
    assert list(tmp_path.iterdir()) == []


def test_inspect_summarises_and_exports_a_topic(plan_log, tmp_path):
    csv = tmp_path / "joints.csv"
    result = CliRunner().invoke(cli, ["inspect", str(plan_log), "--topic", "/joints", "--csv", str(csv)])
    assert result.exit_code == 0, result.output
    assert "foxglove.JointStates" in result.output and "cycle time" in result.output
    assert "minimum dexterity" in result.output
    lines = csv.read_text().splitlines()
    assert lines[0].split(",")[:5] == ["log_time_s", "timestamp.sec", "timestamp.nsec", "joints.L1.position",
                                       "joints.L1.velocity"]
    assert len(lines) == 1 + read_log(plan_log).topics["/joints"][1]


def test_inspect_plot(plan_log, tmp_path):
    png = tmp_path / "plan.png"
    assert CliRunner().invoke(cli, ["inspect", str(plan_log), "--plot", str(png)]).exit_code == 0
    assert png.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("content, words", [
    (b"", "empty file, not an MCAP log"),
    (b"hello, this is not mcap", "not an MCAP file (bad magic)"),
], ids=["empty", "not-mcap"])
def test_inspect_rejects_bad_files(tmp_path, content, words):
    path = tmp_path / "bad.mcap"
    path.write_bytes(content)
    result = CliRunner().invoke(cli, ["inspect", str(path)])
    assert result.exit_code == 2
    assert result.output.strip() == f"pmcam: error: {path}: {words}"


def test_inspect_rejects_a_truncated_log(plan_log, tmp_path):
    data = plan_log.read_bytes()
    path = tmp_path / "cut.mcap"
    path.write_bytes(data[: len(data) // 2])
    result = CliRunner().invoke(cli, ["inspect", str(path)])
    assert result.exit_code == 2
    assert result.output.startswith(f"pmcam: error: {path}: truncated")
    with pytest.raises(LogFileError):
        read_log(path)


def test_the_scene_shows_at_most_so_many_toolpath_points_with_every_rapid(seed):
    from pmcam.log import preview_rows
    from pmcam.toolpath import read_toolpath
    tp = read_toolpath(SAMPLES / "rapids_5axis.csv", seed)
    np.testing.assert_array_equal(preview_rows(tp, 1000), np.arange(123))
    shown = preview_rows(tp, 20)
    assert len(shown) <= 20 + 3 and shown[0] == 0 and shown[-1] == 122
    assert set(np.flatnonzero(tp.rapid)) <= set(shown)
    assert np.all(np.diff(shown) > 0) and np.max(np.diff(shown)) <= 7


def test_log_tells_what_the_plan_did_in_time_order(plan_log):
    """/log: the replaced moves' warnings, then the summary at the start (poses, cycle
    time, minimum dexterity and its row, as the report gives them), each positioning move
    as it starts, each range of reduced feed where it begins, and the end at the cycle time."""
    with open(plan_log, "rb") as f:
        logs = [(m.log_time, json.loads(m.data)) for _, _, m in make_reader(f).iter_messages(topics=["/log"])]
    contents = read_log(plan_log)
    cycle = float(contents.metadata["pmcam"]["cycle_time"])
    start = int(contents.metadata["pmcam"]["time_base_ns"])
    texts = [entry["message"] for _, entry in logs]
    times = [t for t, _ in logs]
    assert times == sorted(times) and times[0] == start and times[-1] == start + round(cycle * 1e9)
    info = [(t, e["message"]) for t, e in logs if e["level"] == 2]
    warnings = [e["message"] for _, e in logs if e["level"] == 3]
    assert texts[:len(warnings)] == warnings
    summary = info[0][1]
    assert summary.startswith(f"plan: {SAMPLES / 'circle_6axis.csv'} on machine seed: 361 poses, cycle time {cycle:.3f} s, "
                              "minimum dexterity ")
    assert info[-1][1] == f"plan ends: back at rest after {cycle:.3f} s"
    moves = [text for _, text in info if text.startswith("the positioning move")]
    assert moves[0].startswith("the positioning move from the rest configuration to row 1 (")
    assert moves[-1].startswith("the positioning move from row 361 to rest (")
    assert any(text.startswith("rows ") and "the feed is reduced (" in text for _, text in info)
