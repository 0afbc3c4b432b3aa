"""Long arrays on disk, walked in chunks: the same numbers as in memory, nothing left
behind, the resident set trimmed; and whole plans that do not depend on either."""

import json
from pathlib import Path

import numpy as np
import pytest

from pmcam.files import arrays as store
from pmcam.jobs.plan import PlanOptions, run_plan
from pmcam.toolpath import read_toolpath

from conftest import SAMPLES


@pytest.fixture
def tmpdir_store(tmp_path, monkeypatch):
    monkeypatch.setenv("PMCAM_TMPDIR", str(tmp_path))
    return tmp_path


def test_long_arrays_go_to_unlinked_files_and_keep_their_values(tmpdir_store):
    with store.limits(memory_rows=10, chunk_rows=4):
        short, long = store.empty((10, 3)), store.empty((11, 3))
        assert not store.on_disk(short)
        assert store.on_disk(long) and store.on_disk(long[2:5]) and long.flags.writeable
        long[:] = np.arange(33.0).reshape(11, 3)
        store.release()                                  # pages leave; the values stay
        np.testing.assert_array_equal(long, np.arange(33.0).reshape(11, 3))
        np.testing.assert_array_equal(store.full(12, 2.5), np.full(12, 2.5))
    assert list(tmpdir_store.iterdir()) == []            # unlinked at once


def test_chunks_cover_the_rows_once_in_order():
    with store.limits(chunk_rows=4):
        assert list(store.chunks(3, 14)) == [(3, 7), (7, 11), (11, 14)]
        assert list(store.chunks(5, 5)) == []


@pytest.mark.parametrize("memory_rows", [0, 6, 1000])
def test_builder_gives_the_concatenation(tmpdir_store, memory_rows):
    blocks = [np.arange(6.0 * k, 6.0 * (k + 1)).reshape(3, 2) for k in range(5)] + [np.zeros((0, 2))]
    with store.limits(memory_rows=memory_rows):
        b = store.Builder((2,))
        for block in blocks:
            b.append(block)
        out = b.finish()
    np.testing.assert_array_equal(out, np.concatenate(blocks))
    assert store.on_disk(out) == (15 > memory_rows)
    assert list(tmpdir_store.iterdir()) == []


def _resident_mib():
    with open("/proc/self/status") as f:
        fields = dict(line.split(":", 1) for line in f)
    return int(fields["VmRSS"].split()[0]) / 1024


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs /proc")
def test_release_takes_on_disk_pages_out_of_the_resident_set(tmpdir_store):
    with store.limits(memory_rows=0):
        big = store.empty((8 << 20,))                     # 64 MiB
        big[:] = 1.0
        touched = _resident_mib()
        store.release()
        assert _resident_mib() < touched - 48
        assert big[::4096].sum() == 2048                   # read back from the file


@pytest.mark.parametrize("name", ["helix_5axis.csv", "helix_5axis.apt", "circle_6axis.csv", "rapids_5axis.csv"])
def test_reading_in_tiny_chunks_to_disk_gives_the_same_toolpath(seed, name):
    whole = read_toolpath(SAMPLES / name, seed)
    with store.limits(memory_rows=5, chunk_rows=7):
        chunked = read_toolpath(SAMPLES / name, seed)
    assert store.on_disk(chunked.positions) and not store.on_disk(whole.positions)
    for field in ("positions", "axes", "euler", "torsion", "feed", "rapid", "lines"):
        a, b = getattr(whole, field), getattr(chunked, field)
        assert (a is None) == (b is None), field
        if a is not None:
            assert a.dtype == b.dtype and a.shape == b.shape, field
            np.testing.assert_array_equal(b, a, err_msg=field)


def _head(tmp_path, name, rows=120):
    """The first ``rows`` rows of a CSV sample (its comment and header kept): every
    array of a plan is walked in chunks of seven all the same, in a third of the time."""
    lines = (SAMPLES / name).read_text().splitlines()
    path = tmp_path / name
    path.write_text("\n".join(lines[:2 + rows]) + "\n")
    return path


def _plan(tmp_path, name, label, monkeypatch):
    monkeypatch.setattr("pmcam.log.writer.time.time", lambda: 1_800_000_000.0)    # the log's time base
    log = tmp_path / label / "plan.mcap"
    log.parent.mkdir()
    options = PlanOptions(log=str(log), json=str(log.with_suffix(".json")),
                          setpoints=str(log.with_suffix(".csv")))
    source = tmp_path / name
    outcome = run_plan(source if source.exists() else SAMPLES / name, options)
    return outcome, log


@pytest.mark.parametrize("name, status", [("helix_5axis.csv", "planned"), ("circle_6axis.csv", "planned"),
                                          ("crossing_6axis.csv", "refused")])
def test_a_plan_in_tiny_chunks_on_disk_equals_the_plan_in_memory(tmp_path, monkeypatch, name, status):
    """Every long array on disk and every walk seven rows at a time (the reader's blocks,
    path poses, arc length, sample evaluation, repairs, feed, trajectory samples): the
    same report, setpoints and log, byte for byte (a refused plan: the same report)."""
    if status == "planned":
        _head(tmp_path, name)
    whole, whole_log = _plan(tmp_path, name, "whole", monkeypatch)
    with store.limits(memory_rows=0, chunk_rows=7):
        chunked, chunked_log = _plan(tmp_path, name, "chunked", monkeypatch)
    assert whole.status == chunked.status == status
    a, b = (json.loads(p.with_suffix(".json").read_text()) for p in (whole_log, chunked_log))
    for report, log in ((a, whole_log), (b, chunked_log)):       # the log paths differ, nothing else
        if status == "planned":
            assert report["log"].pop("path") == str(log)
    assert a == b
    if status == "planned":
        assert chunked_log.with_suffix(".csv").read_bytes() == whole_log.with_suffix(".csv").read_bytes()
        assert chunked_log.read_bytes() == whole_log.read_bytes()
    else:
        assert not chunked_log.exists() and not whole_log.exists()


def test_mapped_attachment_is_the_record_add_attachment_writes(tmp_path):
    """The toolpath goes into the log mapped from its file, not read into a buffer; the
    file is byte for byte the one mcap's add_attachment writes from bytes (same CRC,
    same index and statistics)."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    from pmcam.log import attach_file
    data = (SAMPLES / "helix_5axis.csv").read_bytes()
    out = {}
    for how in ("streamed", "mcap"):
        path = tmp_path / f"{how}.mcap"
        with open(path, "wb") as f:
            writer = Writer(f)
            writer.start()
            if how == "streamed":
                attach_file(writer, 123, "helix.csv", "text/plain", SAMPLES / "helix_5axis.csv")
            else:
                writer.add_attachment(create_time=123, log_time=123, name="helix.csv", media_type="text/plain",
                                      data=data)
            writer.finish()
        out[how] = path.read_bytes()
    assert out["streamed"] == out["mcap"]
    with open(tmp_path / "streamed.mcap", "rb") as f:
        (attachment,) = list(make_reader(f).iter_attachments())
    assert attachment.data == data


def test_an_unusable_temporary_directory_is_one_clear_error(tmp_path, monkeypatch):
    from pmcam.errors import InputError
    missing = tmp_path / "gone"
    monkeypatch.setenv("PMCAM_TMPDIR", str(missing))
    with store.limits(memory_rows=0), pytest.raises(InputError) as info:
        store.empty((1 << 18, 8))
    assert str(info.value) == (f"{missing}: cannot write temporary row data (No such file or directory); "
                               "set PMCAM_TMPDIR to a writable directory with room")


def test_plan_progress_rises_through_the_stages_to_the_end(tmp_path):
    """Each stage begins at 0 and its fractions rise; reading, resolution and timing
    reach 1 (the helix's resolution passes over its rows more than once)."""
    from pmcam.jobs.plan import STAGES, overall_progress
    heard = []
    with store.limits(chunk_rows=64):             # 641 rows: ten chunks a pass
        outcome = run_plan(SAMPLES / "helix_5axis.csv", PlanOptions(log=str(tmp_path / "h.mcap")),
                           lambda stage, fraction: heard.append((stage, fraction)))
    assert outcome.status == "planned"
    assert [s for i, (s, _) in enumerate(heard) if i == 0 or heard[i - 1][0] != s] == list(STAGES)
    for name in STAGES:
        fractions = [f for s, f in heard if s == name]
        assert fractions[0] == 0.0 and all(0 <= f <= 1 for f in fractions)
        assert fractions == sorted(fractions), name
        if name != "log":
            assert fractions[-1] == pytest.approx(1.0), name
    assert len([f for s, f in heard if s == "resolve"]) > 20 and len([f for s, f in heard if s == "read"]) > 10
    whole = [overall_progress(s, f) for s, f in heard]
    assert whole == sorted(whole) and whole[-1] <= 1.0


def test_take_is_fancy_indexing(tmpdir_store):
    with store.limits(memory_rows=10, chunk_rows=7):
        long = store.empty((50, 2))
        long[:] = np.arange(100.0).reshape(50, 2)
        rows = np.array([0, 3, 6, 7, 20, 48, 49])
        np.testing.assert_array_equal(store.take(long, rows), long[rows])
        assert store.take(long, rows[:0]).shape == (0, 2)
