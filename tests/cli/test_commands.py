import json
import re

import pytest
from click.testing import CliRunner

from pmcam_cli.main import cli

from conftest import SAMPLES, write_zigzag


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def test_check_feasible_sample_exits_0(tmp_path):
    out = tmp_path / "report.json"
    result = run("check", SAMPLES / "raster_5axis.csv", "--json", out)
    assert result.exit_code == 0, result.output
    assert "427 poses (five-axis) on machine seed: 427 feasible, 0 infeasible" in result.output
    report = json.loads(out.read_text())
    assert report["poses"] == report["feasible"] == 427 and report["rows"] == []
    assert report["machine"] == "seed" and report["toolpath"].endswith("raster_5axis.csv")


def test_check_refuses_with_rows_constraints_and_json(tmp_path):
    out = tmp_path / "report.json"
    result = run("check", SAMPLES / "crossing_6axis.csv", "--json", out)
    assert result.exit_code == 1
    assert "0 feasible, 201 infeasible" in result.output
    assert "binding constraint" in result.output
    report = json.loads(out.read_text())
    assert len(report["rows"]) == 201
    row = report["rows"][0]
    assert set(row) == {"row", "line", "feasible", "alpha_deg", "torsion_deg", "kappa_v", "kappa_w", "violations",
                        "modes"}
    assert report["machine_mode"] == 1 and all(r["modes"] == [] for r in report["rows"])   # singular in both
    assert row["row"] == 1 and row["line"] == 3 and row["feasible"] is False
    assert row["violations"] and set(row["violations"][0]) == {"constraint", "value", "limit"}


def test_check_all_rows_reports_every_row(tmp_path):
    out = tmp_path / "report.json"
    assert run("check", SAMPLES / "rapids_5axis.csv", "--json", out, "--all-rows").exit_code == 0
    rows = json.loads(out.read_text())["rows"]
    assert len(rows) == 123 and all(r["feasible"] and r["violations"] == [] for r in rows)
    assert all(r["kappa_v"] >= 0.1 and r["kappa_w"] >= 0.1 for r in rows)


def test_plan_reports_the_comparison_and_writes_json_and_map(tmp_path):
    out, png = tmp_path / "plan.json", tmp_path / "map.png"
    result = run("plan", SAMPLES / "circle_6axis.csv", "--json", out, "--map", png, "-o", tmp_path / "c.mcap")
    assert result.exit_code == 0, result.output
    assert "per-pose greedy" in result.output and "fixed alpha" in result.output
    report = json.loads(out.read_text())
    assert set(report["comparison"]) == {"chosen", "greedy", "fixed_alpha"}
    assert report["feasible"] is True
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert report["log"]["path"] == str(tmp_path / "c.mcap") and (tmp_path / "c.mcap").exists()
    assert report["timing"]["cycle_time"] > report["timing"]["cutting_time"] > 0


def test_plan_refusal_exits_1_and_names_rows(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = run("plan", SAMPLES / "crossing_6axis.csv")
    assert result.exit_code == 1
    assert "infeasible rows:" in result.output
    assert ("pmcam: refused: 201 of 201 poses cannot be made feasible on grids refined down to 1.25 deg; "
            "nothing was planned") in result.output
    assert "singular crossing at rows 144-148" in result.output


@pytest.mark.parametrize("content, message", [
    ("x,y,z,i,j,k\n1,2,oops,0,0,1\n", "bad.csv:2:5: 'oops' is not a number (column z)"),
    ("x,y\n", "bad.csv:1: missing column 'z'"),
    ("", "bad.csv: empty toolpath: no header row and no data"),
], ids=["not-a-number", "missing-column", "empty"])
def test_bad_input_is_one_line_and_exit_2(tmp_path, content, message):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    for command in ("check", "plan"):
        result = run(command, path)
        assert result.exit_code == 2
        lines = [l for l in result.output.splitlines() if l.strip()]
        assert lines == [f"pmcam: error: {tmp_path}/{message}"]


def test_bad_machine_file_names_the_key(tmp_path):
    machine = tmp_path / "m.toml"
    machine.write_text("[geometry]\nR = -1\n")
    result = run("check", SAMPLES / "raster_5axis.csv", "-m", machine)
    assert result.exit_code == 2
    assert result.output.strip() == f"pmcam: error: {machine}: geometry.R: must be positive, got -1"


@pytest.mark.parametrize("args", [["--work-offset", "1,2"], ["--units", "furlong"], ["--smoothness", "-1"]],
                         ids=["offset", "units", "smoothness"])
def test_bad_options_exit_2(args):
    assert run("check", SAMPLES / "raster_5axis.csv", *args).exit_code == 2


def test_missing_toolpath_exit_2(tmp_path):
    result = run("check", tmp_path / "absent.csv")
    assert result.exit_code == 2
    assert "cannot read toolpath" in result.output


def test_work_offset_and_units_place_the_part(tmp_path):
    """The raster written in cm relative to a workpiece origin at z = 2 mm: with --units cm
    and --work-offset 0,0,2 it is the same path; without the offset it sits 2 mm too low."""
    src = (SAMPLES / "raster_5axis.csv").read_text().splitlines()
    rows = [src[1]]
    for line in src[2:]:
        v = [float(x) for x in line.split(",")]
        rows.append(",".join(f"{x:.7f}" for x in [v[0] / 10, v[1] / 10, (v[2] - 2.0) / 10, *v[3:]]))
    path = tmp_path / "cm.csv"
    path.write_text("\n".join(rows) + "\n")
    placed = run("check", path, "--units", "cm", "--work-offset", "0,0,2.0")
    assert placed.exit_code == 0, placed.output
    assert "427 feasible, 0 infeasible" in placed.output
    unplaced = run("check", path, "--units", "cm")
    assert unplaced.exit_code == 1
    assert "0 feasible, 427 infeasible" in unplaced.output


def test_json_is_not_left_behind_on_failure(tmp_path):
    out = tmp_path / "report.json"
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y,z,i,j,k\n1,2,x,0,0,1\n")
    assert run("check", bad, "--json", out).exit_code == 2
    assert not out.exists() and list(tmp_path.iterdir()) == [bad]


def test_warnings_of_apt_reach_stderr():
    result = CliRunner(mix_stderr=False).invoke(cli, ["check", str(SAMPLES / "helix_5axis.apt")]) \
        if "mix_stderr" in CliRunner.__init__.__code__.co_varnames else \
        CliRunner().invoke(cli, ["check", str(SAMPLES / "helix_5axis.apt")])
    assert result.exit_code == 0
    assert "skipped APT word PARTNO" in (result.stderr if hasattr(result, "stderr") else result.output)


def test_plan_reports_its_stages_as_they_begin(tmp_path):
    from pmcam.jobs.plan import PlanOptions, run_plan
    for name, stages, status in (("circle_6axis.csv", ["read", "resolve", "time", "log"], "planned"),
                                 ("crossing_6axis.csv", ["read", "resolve"], "refused")):
        seen = []
        outcome = run_plan(SAMPLES / name, PlanOptions(log=str(tmp_path / "out.mcap")),
                           lambda stage, fraction: seen.append(stage) if fraction == 0 else None)
        assert (seen, outcome.status) == (stages, status)


def test_no_reconfigure_refuses_where_the_branch_must_change(tmp_path, monkeypatch):
    """reconfigure_6axis.csv plans only by stopping to change branch: with
    --no-reconfigure it is refused (exit 1, no log) naming the rows and the option."""
    monkeypatch.chdir(tmp_path)
    result = run("plan", SAMPLES / "reconfigure_6axis.csv", "--no-reconfigure")
    assert result.exit_code == 1
    assert ("no continuous choice of the centre-limb angle passes rows 44-46 (lines 46-48), where the reachable "
            "set dies, though every row there is feasible on its own (--no-reconfigure: the cut may not stop "
            "there to change branch); nothing was planned") in result.output
    assert not list(tmp_path.glob("*.mcap"))


@pytest.mark.parametrize("value", ["0", "-0.01", "x"])
def test_retract_must_be_a_positive_length(value):
    result = run("plan", SAMPLES / "reconfigure_6axis.csv", "--retract", value)
    assert result.exit_code == 2 and "--retract" in result.output


@pytest.mark.parametrize("value", ["0", "-0.1", "91", "x"])
def test_angle_tolerance_must_be_an_angle_above_zero_up_to_90_deg(value):
    result = run("plan", SAMPLES / "raster_5axis.csv", "--angle-tolerance", value)
    assert result.exit_code == 2 and "Invalid value for '--angle-tolerance'" in result.output


def test_three_axis_gcode_plans_with_the_tool_axis_it_is_given_within_a_tighter_angle_tolerance(tmp_path):
    """pocket_3axis.nc (ISO G-code, arcs): with the tool vertical (the default) 69 of its
    131 poses are outside the workspace; tilted 45 deg by --tool-axis it plans, its
    blends within --angle-tolerance 0.02 deg (0.024 deg at the default 0.1): the JSON
    report's largest tool-axis deviation is within it, and the terminal says how many
    corners were blended."""
    vertical = run("check", SAMPLES / "pocket_3axis.nc")
    assert vertical.exit_code == 1 and "131 poses (five-axis) on machine seed: 62 feasible, 69 infeasible" in vertical.output
    log = tmp_path / "pocket.mcap"
    tilted = run("plan", SAMPLES / "pocket_3axis.nc", "--tool-axis", "0.707107,0,0.707107", "-o", log,
                 "--json", tmp_path / "pocket.json", "--angle-tolerance", "0.02")
    assert tilted.exit_code == 0, tilted.output
    report = json.loads((tmp_path / "pocket.json").read_text())
    timing = report["timing"]
    assert report["poses"] == 131 and timing["max_tcp_deviation"] <= 1e-3
    assert 0 < timing["max_axis_deviation_deg"] <= 0.02 and timing["blends"] > 0
    assert f"{timing['blends']} corner(s) blended, {timing['stops']} stop(s) at corners" in tilted.output
    from pmcam.log import read_log
    settings = json.loads(read_log(log).metadata["pmcam"]["settings"])
    assert settings["format"] == "auto" and settings["tool_axis"] == [0.707107, 0.0, 0.707107]


@pytest.mark.parametrize("args, message", [
    (["--tool-axis", "0,0,0"], "Invalid value for '--tool-axis': expected three finite numbers I,J,K, not all 0, "
                               "got '0,0,0'"),
    (["--format", "dxf"], "Invalid value for '--format': 'dxf' is not one of 'auto', 'csv', 'apt', 'gcode', "
                          "'sinumerik', 'heidenhain', 'fanuc', 'linuxcnc', 'iso'."),
])
def test_bad_format_options_are_usage_errors(args, message):
    result = run("check", SAMPLES / "pocket_3axis.nc", *args)
    assert result.exit_code == 2 and message in result.output


def _spiral_csv(tmp_path, peak_deg, n=800):
    """tests/resolve/test_thin.py's passage as a CSV file: the tool axis over the centre
    leaning from tilt 46 to ``peak_deg`` and back."""
    import numpy as np
    tilt = np.radians(46.0 + (peak_deg - 46.0) * np.sin(np.pi * np.linspace(0.0, 1.0, n)) ** 2)
    rows = np.column_stack([np.zeros(n), np.zeros(n), np.full(n, 2.0), np.sin(tilt), np.zeros(n), np.cos(tilt)])
    path = tmp_path / "spiral.csv"
    np.savetxt(path, rows, fmt="%.9f", delimiter=",", header="x,y,z,i,j,k", comments="")
    return path


def test_check_answers_per_row_and_check_path_adds_the_continuity_question(tmp_path):
    """reconfigure_6axis.csv: every row feasible on its own, and the path followed with
    one reconfiguration; the closed passage at tilt 52.7: its rows 363-438 fail per row
    already (feasible only in the other working mode), and --path says why it cannot be
    followed."""
    rows = run("check", SAMPLES / "reconfigure_6axis.csv")
    assert rows.exit_code == 0 and "60 feasible, 0 infeasible" in rows.output and "path:" not in rows.output
    whole = run("check", SAMPLES / "reconfigure_6axis.csv", "--path", "--json", tmp_path / "r.json")
    assert whole.exit_code == 0, whole.output
    assert f"path: {SAMPLES / 'reconfigure_6axis.csv'} can be followed, with 1 reconfiguration(s)" in whole.output
    assert json.loads((tmp_path / "r.json").read_text())["path"] == {"followed": True, "reconfigurations": 1,
                                                                     "reason": None}
    spiral = _spiral_csv(tmp_path, 52.7)
    per_row = run("check", spiral, "--json", tmp_path / "s.json")
    assert per_row.exit_code == 1 and "724 feasible, 76 infeasible" in per_row.output
    report = json.loads((tmp_path / "s.json").read_text())
    assert [r["row"] for r in report["rows"]] == list(range(363, 439)) and "path" not in report
    followed = run("check", spiral, "--path")
    assert followed.exit_code == 1
    assert (f"path: {spiral} cannot be followed: 76 of 800 poses cannot be made feasible on grids refined down "
            "to 1.25 deg; 76 of them (rows 363-438) are feasible only in the other working mode") in followed.output


def test_the_same_input_and_options_give_the_same_bytes(tmp_path, monkeypatch):
    """With SOURCE_DATE_EPOCH (or --start-time) two runs write a byte-identical log,
    report and setpoints file; the time base is the one given; a malformed
    SOURCE_DATE_EPOCH is refused before any work (the reproducible-builds convention)."""
    lines = (SAMPLES / "circle_6axis.csv").read_text().splitlines()
    src = tmp_path / "arc.csv"
    src.write_text("\n".join(lines[:62]) + "\n")
    out = [tmp_path / "arc.mcap", tmp_path / "arc.json", tmp_path / "arc.csv.setpoints"]
    args = ["plan", src, "-o", out[0], "--json", out[1], "--setpoints", out[2]]
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1800000000")
    runs = []
    for _ in range(2):
        assert run(*args).exit_code == 0
        runs.append([p.read_bytes() for p in out])
    assert runs[0] == runs[1]
    from pmcam.log import read_log
    assert read_log(out[0]).metadata["pmcam"]["time_base_ns"] == "1800000000000000000"
    assert read_log(out[0]).start_ns == 1_800_000_000 * 10 ** 9
    assert run(*args, "--start-time", "2027-01-01T00:00:00Z").exit_code == 0
    assert read_log(out[0]).metadata["pmcam"]["time_base_ns"] == str(1_798_761_600 * 10 ** 9)
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "yesterday")
    bad = run(*args)
    assert bad.exit_code == 2
    assert bad.output.splitlines()[-1] == ("pmcam: error: SOURCE_DATE_EPOCH must be a whole number of seconds since "
                                           "1970, got 'yesterday'")


@pytest.mark.parametrize("command, args, message", [
    ("check", ["--work-offset", "0,0"], "Invalid value for '--work-offset': expected three finite numbers X,Y,Z, "
                                        "got '0,0'"),
    ("check", ["--work-offset", "0,nan,1"], "expected three finite numbers X,Y,Z, got '0,nan,1'"),
    ("check", ["--work-offset", "0,a,1"], "Invalid value for '--work-offset': expected X,Y,Z numbers, got '0,a,1'"),
    ("setup", ["--yaw", "5,1"], "Invalid value for '--yaw': expected two finite numbers MIN,MAX, MIN <= MAX, "
                                "got '5,1'"),
    ("workspace", ["--x", "1,0,0.1"], "Invalid value for '--x': expected three finite numbers MIN,MAX,STEP, "
                                      "MIN <= MAX and STEP > 0, got '1,0,0.1'"),
    ("workspace", ["--orientation", "10,20"], "Invalid value for '--orientation': expected three finite numbers "
                                              "TILT,AZIMUTH,TORSION, got '10,20'"),
])
def test_comma_separated_numbers_are_parsed_alike_by_every_command(command, args, message):
    """One parser serves every option of comma-separated numbers: the count, finite
    values and each option's own condition, each refused as a usage error naming it."""
    result = run(command, *([SAMPLES / "helix_5axis.csv"] if command != "workspace" else []), *args)
    assert result.exit_code == 2 and message in " ".join(result.output.split())


@pytest.mark.parametrize("args, shown", [
    (["--x", "0.5,0.9"], "'--x': 0.5,0.9 is outside seed's [setup] bounds (-0.8,0.8)"),
    (["--z", "1,2"], "'--z': 1,2 is outside seed's [setup] bounds (1.2,2.4)"),
    (["--yaw", "-200,0"], "'--yaw': -200,0 is outside seed's [setup] bounds (-180,180)"),
    (["--tilt-max", "40"], "'--tilt-max': 40 is outside seed's [setup] bounds (at most 30)"),
])
def test_setup_bounds_on_the_command_line_only_narrow_the_machine_files(args, shown):
    result = run("setup", SAMPLES / "helix_5axis.csv", *args)
    assert result.exit_code == 2
    assert f"Invalid value for {shown}: the option only narrows them (a machine file that inherits from seed may " \
           "widen them)" in " ".join(result.output.split())


@pytest.mark.parametrize("path", [False, True])
def test_check_progress_rises_to_the_end_through_the_search_of_the_rows(path):
    """run_check hears the reading, the resolution (with --path) and the search of the
    rows: its fractions rise to 1, through the end of the search on the settings' grid
    (the untwisted crossing: 201 rows, every one searched and refused)."""
    from pmcam.jobs.check import READ_SHARE, CheckOptions, run_check
    heard = []
    outcome = run_check(SAMPLES / "crossing_6axis.csv", CheckOptions(path=path), heard.append)
    assert outcome.infeasible == 201
    assert heard == sorted(heard) and heard[-1] == 1.0
    # after the reading: the search on the settings' grid ends at a tenth of the rest (a
    # block of rows), or the resolution's own search at 95 % of it
    expected = READ_SHARE + (1 - READ_SHARE) * (0.95 + 0.05 * 0.1 if path else 0.1)
    assert any(f == pytest.approx(expected) for f in heard)


def test_the_raster_samples_corners_are_blended_and_blend_max_deg_is_bounded_by_a_reversal(tmp_path):
    """The raster sample's twelve corners are rounded within --tolerance and
    --angle-tolerance, none a stop, as its report gives (with --blend-max-deg 45 it stops
    at each: tests/timing/test_timing.py); a bound beyond a reversal's is a usage error."""
    report = tmp_path / "raster.json"
    result = run("plan", SAMPLES / "raster_5axis.csv", "-o", tmp_path / "raster.mcap", "--json", report)
    assert result.exit_code == 0, result.output
    timing = json.loads(report.read_text())["timing"]
    assert (timing["blends"], timing["stops"]) == (12, 0)
    assert 0.5 * 0.001 < timing["max_tcp_deviation"] <= 0.001 and timing["max_axis_deviation_deg"] <= 0.1
    # resolved at the 60 deg torsion limit, its timed samples passed it between the rows (by
    # up to 0.0006 deg): resolved again with a margin, every logged sample is within it
    from pmcam.log import iter_messages
    torsions = [m["torsion_deg"] for _, m in iter_messages(tmp_path / "raster.mcap", "/metrics")]
    assert max(abs(t) for t in torsions) <= 60.0
    assert re.match(r"resolved again with the torsion 0\.0\d+ deg inside its limit", timing["notices"][0]["message"])
    bad = run("plan", SAMPLES / "raster_5axis.csv", "--blend-max-deg", "180")
    assert bad.exit_code == 2
    assert "Invalid value for '--blend-max-deg': 180.0 is not in the range 0<=x<=175." in " ".join(bad.output.split())


def test_blend_max_deg_below_a_corner_makes_it_a_stop(tmp_path):
    """Two 90 deg corners of a zig-zag: blended by default (the raster above), stops with
    --blend-max-deg 45, as the report counts them."""
    path = write_zigzag(tmp_path / "zigzag.csv", [90.0, 90.0])
    result = run("plan", path, "--blend-max-deg", "45", "-o", tmp_path / "z.mcap", "--json", tmp_path / "z.json")
    assert result.exit_code == 0, result.output
    timing = json.loads((tmp_path / "z.json").read_text())["timing"]
    assert (timing["blends"], timing["stops"]) == (0, 2) and timing["max_tcp_deviation"] < 1e-6
