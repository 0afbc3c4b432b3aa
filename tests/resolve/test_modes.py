"""Working modes: every feasible state has sigma_min(J_a) >= 0.1, so det(J_a) keeps its
sign along any feasible motion; a plan lives in its rest configuration's mode."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from pmcam.machine.constraints import machine_mode
from pmcam.machine.rest import load_machine
from pmcam_cli.main import cli

from conftest import output_modes, write_file

#: seed with its rest configuration in the other working mode (torsion +45, det(J_a) < 0).
OTHER_REST = """name = "seed-other-mode"
[rest]
pose = [0.0, 0.0, 1.95, 0.0, 30.0, 45.0]
alpha_deg = 36.0
"""


def positive_torsion_circle() -> str:
    """Six-axis circle of circle_6axis.csv's kind at torsion +50 instead of -50: every row
    is feasible, but only with det(J_a) < 0."""
    lines = ["x,y,z,phi,theta,psi,feed"]
    for a in np.linspace(0.0, 360.0, 121):
        r = np.radians(a)
        lines.append(f"{0.1 * np.cos(r):.6f},{0.1 * np.sin(r):.6f},2.0,{a:.6f},40.0,{50.0 - a:.6f},20.0")
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def circle(tmp_path_factory):
    return write_file(tmp_path_factory.mktemp("modes"), positive_torsion_circle(), "circle_plus50.csv")


def test_the_machines_mode_is_its_rests(tmp_path):
    assert machine_mode(load_machine("seed")) == 1.0
    assert machine_mode(load_machine(write_file(tmp_path, OTHER_REST, "other.toml"))) == -1.0


def test_a_path_in_the_other_mode_is_refused_for_that_reason(circle, tmp_path):
    result = CliRunner().invoke(cli, ["plan", str(circle), "-o", str(tmp_path / "c.mcap"),
                                      "--json", str(tmp_path / "c.json")])
    assert result.exit_code == 1
    reason = json.loads((tmp_path / "c.json").read_text())["reason"]
    assert reason == ("121 of 121 poses cannot be made feasible on grids refined down to 1.25 deg; "
                      "121 of them (rows 1-121) are feasible only in "
                      "the other working mode, with det(J_a) < 0 where the rest configuration has det(J_a) > 0: "
                      "no motion from the rest configuration reaches them without crossing a singularity (a "
                      "machine file whose [rest] lies in that mode could reach them); nothing was planned")
    assert "working_mode" in result.output and not (tmp_path / "c.mcap").exists()


def test_check_reports_each_rows_modes(circle, tmp_path):
    result = CliRunner().invoke(cli, ["check", str(circle), "--json", str(tmp_path / "c.json")])
    assert result.exit_code == 1
    report = json.loads((tmp_path / "c.json").read_text())
    assert report["machine_mode"] == 1 and report["feasible"] == 0
    assert all(r["modes"] == [-1] for r in report["rows"]) and len(report["rows"]) == 121
    assert {r["violations"][0]["constraint"] for r in report["rows"]} == {"working_mode"}
    assert all(r["violations"][0]["value"] < 0 for r in report["rows"])


def test_the_same_path_plans_from_a_rest_in_its_mode_and_stays_in_it(circle, tmp_path):
    """With [rest] in the other mode the circle plans, and det(J_a) < 0 at every output
    sample (forward kinematics of the executed actuator values), positioning moves
    included."""
    from pmcam.resolve import resolve
    from pmcam.timing import time_plan
    from pmcam.toolpath import read_toolpath
    machine = load_machine(write_file(tmp_path, OTHER_REST, "other.toml"))
    toolpath = read_toolpath(circle, machine)
    resolution = resolve(machine, toolpath, compare=False)
    assert resolution.ok
    timing = time_plan(machine, toolpath, resolution)
    modes = output_modes(machine, resolution, timing)
    assert len(modes) == len(timing.samples.t) and np.all(modes == -1)
