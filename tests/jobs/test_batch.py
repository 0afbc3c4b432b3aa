import csv
import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from pmcam.jobs.batch import run_batch
from pmcam.log import read_log
from pmcam.jobs.plan import PlanOptions, run_plan
from pmcam_cli.main import cli

from conftest import SAMPLES


def _head(src: Path, out: Path, moves: int) -> Path:
    """The sample ``src`` cut to its first ``moves`` rows (CSV) or GOTOs (APT), under its
    own name in ``out``: the batch is tested here, not the planning, on short files."""
    kept, count = [], 0
    for line in src.read_text().splitlines():
        data = line.startswith("GOTO/") if src.suffix == ".apt" else line[:1].isdigit() or line[:1] == "-"
        if data:
            count += 1
            if count > moves:
                continue
        kept.append(line)
    (out / src.name).write_text("\n".join(kept) + "\n")
    return out / src.name


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    out = tmp_path_factory.mktemp("samples")
    return [_head(SAMPLES / "circle_6axis.csv", out, 60), SAMPLES / "crossing_6axis.csv",
            _head(SAMPLES / "helix_5axis.apt", out, 50)]


def key(row):
    return (Path(row["toolpath"]).name, row["status"], row["poses"], row["cycle_time"], row["min_dexterity"],
            row["reason"])


@pytest.fixture(scope="module")
def local_rows(tmp_path_factory, files):
    out = tmp_path_factory.mktemp("batch")
    return out, run_batch([str(f) for f in files], out, PlanOptions(), jobs=2)


def test_batch_results_equal_single_plans(local_rows, files, tmp_path):
    out, rows = local_rows
    assert [r["status"] for r in rows] == ["planned", "refused", "planned"]
    for path, row in zip(files, rows):
        single = run_plan(str(path), PlanOptions(log=str(tmp_path / "single.mcap")))
        assert row["status"] == single.status
        assert row["min_dexterity"] == single.report["min_dexterity"]
        if single.status == "planned":
            assert row["cycle_time"] == single.report["timing"]["cycle_time"]
            assert read_log(row["log"]).topics == read_log(tmp_path / "single.mcap").topics
            report = json.loads(Path(row["report"]).read_text())
            assert report["timing"]["cycle_time"] == single.report["timing"]["cycle_time"]


def test_a_failing_file_is_reported_and_the_others_finish(files, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n1,2\n")
    result = CliRunner().invoke(cli, ["batch", str(files[0]), str(bad), str(files[2]), "-o", str(tmp_path / "out")])
    assert result.exit_code == 1
    with open(tmp_path / "out" / "summary.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["status"] for r in rows] == ["planned", "error", "planned"]
    assert rows[1]["reason"] == f"{bad}:1: missing column 'z'" and rows[1]["report"] == ""
    assert (tmp_path / "out" / "circle_6axis.mcap").exists() and (tmp_path / "out" / "helix_5axis.mcap").exists()
    assert "2 of 3 planned" in result.output


def test_all_planned_exits_0_and_same_names_do_not_collide(files, tmp_path):
    result = CliRunner().invoke(cli, ["batch", str(files[0]), str(files[0]), "-o", str(tmp_path), "--jobs", "1"])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "circle_6axis.mcap").exists() and (tmp_path / "circle_6axis-2.mcap").exists()


def test_a_dask_run_equals_a_local_run(local_rows, files, tmp_path):
    import distributed          # the test extra installs it: a missing install fails here
    _, rows = local_rows
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        dask_rows = run_batch([str(f) for f in files], tmp_path, PlanOptions(), scheduler=cluster.scheduler_address)
    assert [key(r) for r in dask_rows] == [key(r) for r in rows]
    assert all(Path(r["log"]).parent == tmp_path for r in dask_rows if r["status"] == "planned")
