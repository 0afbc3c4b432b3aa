"""pmcam setup: a part moved away from the workspace is put back, the machine files it writes
inherit and round-trip, and several setups cover a toolpath longer than the workspace."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from pmcam.jobs.check import CheckOptions, run_check
from pmcam.errors import MachineFileError
from pmcam.jobs.inputs import InputOptions
from pmcam.machine.model import read_machine
from pmcam.resolve import ResolutionSettings
from pmcam.machine.rest import load_machine
from pmcam.placement.frame import Bounds, bounding_centre, cut_rows, placement_transform, rotation_z
from pmcam.placement.search import find_placement, verify
from pmcam.placement.setup_file import setup_file
from pmcam.toolpath import read_toolpath
from pmcam_cli.main import cli

from conftest import SAMPLES

FAST = dict(evaluations=80, sample=32, jobs=1, candidates=1, popsize=8)


def test_a_machine_file_inherits_from_a_bundled_machine_and_from_a_file(tmp_path):
    (tmp_path / "a.toml").write_text('inherits = "seed-dm"\nname = "a"\n[workpiece]\norigin = [0.1, 0.2, 2.1]\n')
    (tmp_path / "b.toml").write_text('inherits = "a.toml"\nname = "b"\n[tool]\nretract = 0.2\n')
    b = read_machine(tmp_path / "b.toml")
    assert (b.name, b.length_unit, b.retract) == ("b", "dm", 0.2)
    np.testing.assert_array_equal(b.workpiece_in_base[:3, 3], [0.1, 0.2, 2.1])
    (tmp_path / "c.toml").write_text('inherits = "c.toml"\n')
    with pytest.raises(MachineFileError, match="inherit from each other in a loop"):
        read_machine(tmp_path / "c.toml")
    (tmp_path / "d.toml").write_text("inherits = 3\n")
    with pytest.raises(MachineFileError, match="expected a machine name or file, got 3"):
        read_machine(tmp_path / "d.toml")
    (tmp_path / "e.toml").write_text("[setup]\ncentre_min = [0.0, 0.0, 3.0]\n")
    with pytest.raises(MachineFileError, match=r"setup.centre_min\[2\]"):
        read_machine(tmp_path / "e.toml")


def test_a_part_moved_and_turned_away_is_put_back_and_its_machine_file_round_trips(seed, tmp_path):
    toolpath = read_toolpath(SAMPLES / "helix_5axis.csv", seed)
    rows = cut_rows(toolpath)
    moved = np.array([0.9, -0.5, 2.03, 50.0, 0.0, 0.0])       # every cut row was feasible at (0, 0, 2.03)
    away = seed.with_workpiece(placement_transform(moved, [0.0, 0.0, 2.03], 30.0))
    assert (~find_placement(seed, toolpath, bounds=Bounds(moved, moved, 30.0), **FAST).feasible).sum() > 100
    found = find_placement(away, toolpath, bounds=Bounds.of(seed, yaw=(-90.0, 90.0)), **FAST)
    assert found.feasible.all() and len(found.feasible) == len(rows)
    assert found.continuous is True       # both candidates held every row: the next key was asked
    written = tmp_path / "back.toml"
    written.write_text(setup_file("seed", "back", found))
    back = read_machine(written)
    np.testing.assert_allclose(back.workpiece_in_base, found.workpiece_in_base, atol=1e-12)
    # bit for bit the machine the setups' checks run on (a back-off may pass a limit by 1e-9)
    np.testing.assert_array_equal(back.workpiece_in_base, seed.with_workpiece(found.workpiece_in_base).workpiece_in_base)
    assert back.settings["actuators"] == seed.settings["actuators"] and back.name == "back"
    check = run_check(SAMPLES / "helix_5axis.csv", CheckOptions(InputOptions(machine=str(written))))
    assert check.infeasible == 0                                   # pmcam check agrees, row by row
    again = find_placement(away, toolpath, bounds=Bounds.of(seed, yaw=(-90.0, 90.0)), **FAST)
    np.testing.assert_array_equal(again.q, found.q)                # the same seed, the same placement


def test_a_search_on_two_processes_finds_what_it_finds_in_one(seed):
    """The same seed gives the same placement and the same reports whether the evaluations
    and the winner's check run here or on a pool of two processes."""
    toolpath = read_toolpath(SAMPLES / "helix_5axis.csv", seed)
    rows = cut_rows(toolpath)[::4]
    # off the axis, untilted, where a fifth of the rows fail (a quick search: no candidate
    # holds every row, so none is resolved for continuity); the start (0, 0, 2.1) clipped
    # onto z = 1.95 had scipy refuse it, at 1 + 1e-15 in its unit box
    bounds = Bounds.of(seed, centre_x=(0.45, 0.5), centre_y=(0.45, 0.5), centre_z=(1.85, 1.95), yaw=(-5.0, 5.0),
                       tilt_max=0.0)
    here = find_placement(seed, toolpath, rows, bounds, **FAST)
    pooled = find_placement(seed, toolpath, rows, bounds, **{**FAST, "jobs": 2})
    np.testing.assert_array_equal(pooled.q, here.q)
    assert len(here.reports) > 20 and pooled.reports == here.reports


def test_placements_rank_by_rows_then_one_continuous_choice_then_dexterity():
    from pmcam.placement.search import Placement
    every, most = np.ones(10, dtype=bool), np.r_[np.ones(9, dtype=bool), False]

    def placement(feasible, continuous, least):
        return Placement(np.zeros(6), np.eye(4), np.arange(10), feasible, least, least, continuous=continuous)
    ranked = sorted([placement(most, None, 0.9), placement(every, False, 0.8), placement(every, True, 0.3),
                     placement(every, True, 0.5)], key=Placement.rank, reverse=True)
    assert [(p.continuous, p.min_dexterity) for p in ranked] == [(True, 0.5), (True, 0.3), (False, 0.8), (None, 0.9)]


def test_the_either_mode_count_adds_the_rows_only_the_other_working_mode_reaches(seed):
    """At this placement some helix rows are feasible only in the mode the rest is not in:
    the count that ignores the modes (the reference model) takes them, the rest's
    count does not, and the detailed check names their mode."""
    toolpath = read_toolpath(SAMPLES / "helix_5axis.csv", seed)
    rows = cut_rows(toolpath)[::4]
    centre, q = bounding_centre(toolpath, rows), np.array([0.3, 0.3, 1.9, 0.0, 20.0, 0.0])
    rest = verify(seed, toolpath, rows, q, centre, 30.0, ResolutionSettings(), detail=False)
    either = verify(seed, toolpath, rows, q, centre, 30.0, ResolutionSettings(), detail=False, modes="either")
    detail = verify(seed, toolpath, rows, q, centre, 30.0, ResolutionSettings())
    assert not (rest.feasible & ~either.feasible).any()              # a rest-mode row is an either-mode row
    other = {int(r.row) for r in detail.reports if r.modes}
    assert other and all(r.modes == (-1,) and r.violations[0]["constraint"] == "working_mode"
                         for r in detail.reports if r.modes)
    gained = set(np.flatnonzero(either.feasible & ~rest.feasible).tolist())
    assert gained and gained <= other                                 # only the other mode's rows are gained
    assert either.feasible.sum() <= detail.share_either_mode * len(rows)
    fixed = Bounds(q, q, 30.0)
    assert find_placement(seed, toolpath, rows, fixed, modes="either", **FAST).share_either_mode == detail.share_either_mode
    with pytest.raises(ValueError, match="modes must be 'rest' or 'either', got 'both'"):
        find_placement(seed, toolpath, rows, fixed, modes="both", **FAST)


def test_the_check_shared_among_workers_reports_as_the_check_in_one_process(seed, monkeypatch):
    """verify's search of the near misses on the finest grid, split among a pool's workers
    (here in this process, one row a part), gives the same verdicts and the same reports."""
    import pmcam.resolve.diagnostics
    from pmcam.batch.executors import Mapper
    toolpath = read_toolpath(SAMPLES / "helix_5axis.csv", seed)
    rows = cut_rows(toolpath)[::4]
    centre, q = bounding_centre(toolpath, rows), np.array([0.3, 0.3, 1.9, 0.0, 20.0, 0.0])
    parts = []

    def pool_map(f, *xs):
        parts.append(len(xs[0]))
        return list(map(f, *xs))
    monkeypatch.setattr(pmcam.resolve.diagnostics, "SHARED_PART", 1)
    alone = verify(seed, toolpath, rows, q, centre, 30.0, ResolutionSettings())
    shared = verify(seed, toolpath, rows, q, centre, 30.0, ResolutionSettings(), pool=Mapper(pool_map, 3))
    assert parts == [12]                     # 4 parts a worker: there are more near misses
    assert np.array_equal(shared.feasible, alone.feasible) and shared.reports == alone.reports
    assert (shared.min_dexterity, shared.mean_dexterity) == (alone.min_dexterity, alone.mean_dexterity)


def test_the_orientation_bound_is_the_grids_prune_at_every_turn_of_the_part():
    """The bound's closed-form tilt and torsion are the grid's: at random turns of the part,
    with the straight tool and with the tilted one, it allows exactly the rows at which the
    grid evaluates some state; the rows the alpha-free constraints allow lie within those
    and hold every feasible row; and with every row in the sample the score's correction
    is 0."""
    from pmcam.resolve import PathPoses, StateSpace
    from pmcam.placement.row_bounds import OrientationBound, free_rows
    from pmcam.placement.search import _rows_on_grid, _sparse, score
    rng = np.random.default_rng(3)
    for machine_ref in ("seed", str(SAMPLES / "seed-dm-tilted-tool.toml")):
        machine = load_machine(machine_ref)
        toolpath = read_toolpath(SAMPLES / "helix_5axis.csv", machine)
        rows = cut_rows(toolpath)[::3]
        sub, centre = toolpath.take(rows), bounding_centre(toolpath, rows)
        settings = _sparse(ResolutionSettings())
        bound = OrientationBound.of(machine, sub, settings)
        allowed, limbs = [], []
        for q in rng.uniform([0, 0, 2.0, -180, -60, -60], [0, 0, 2.0, 180, 60, 60], (6, 6)):
            transform = placement_transform(q, centre, 60.0)
            placed = machine.with_workpiece(transform)
            path = PathPoses(placed, sub)
            space = StateSpace(placed, path, settings)
            _, ok = space.limited_poses(path.positions[:], path.rotations[:], None, space.taus)
            np.testing.assert_array_equal(bound.allowed(transform[:3, :3]), ok.any(axis=1))
            allowed.append(ok.any(axis=1).mean())
            free = free_rows(placed, sub, settings)                 # the first search's count: a bound too
            feasible = np.isfinite(_rows_on_grid(placed, sub, settings, "either")[0])
            assert not (free & ~ok.any(axis=1)).any() and not (feasible & ~free).any()
            limbs.append((ok.any(axis=1) & ~free).sum())
            every = np.arange(len(rows))
            assert score(q, machine, sub, centre, 60.0, settings, bound=bound, picked=every) == \
                score(q, machine, sub, centre, 60.0, settings)
        assert 0.0 < min(allowed) < max(allowed)                   # the turns bind here, some rows only
        assert max(limbs) > 0                                       # and the limbs at some turns


JUMP_ROWS = """x,y,z,i,j,k,motion
0.37882,-0.0988,-0.0623,0.695806681701,-0.204351646912,0.688544454704,rapid
0.37997,-0.09319,-0.0619,0.700858960859,-0.184076108963,0.689139102861,cut
0.38072,-0.08908,-0.0616,0.7037819049,-0.170991058976,0.689531063902,cut
0.38165,-0.08322,-0.06117,0.707090680114,-0.154506855025,0.690036522111,cut
0.38257,-0.07616,-0.06063,0.710071251842,-0.137599492969,0.690554267847,cut
0.38335,-0.06878,-0.06004,0.712328744949,-0.122861298991,0.691008581951,cut
0.3842,-0.05888,-0.0592,0.714456255809,-0.106674219971,0.691500447815,cut
0.38449,-0.05468,-0.05885,0.714456255809,-0.106674219971,0.691500447815,cut
0.38775,-0.05457,-0.06268,0.796336486246,-0.104076244032,0.595832473184,cut
0.39053,-0.05441,-0.06688,0.865587342877,-0.0998303849858,0.49070606893,cut
0.39025,-0.05861,-0.06723,0.865587342877,-0.0998303849858,0.49070606893,cut
0.3898,-0.06442,-0.06769,0.864333998087,-0.110831072011,0.490553986049,cut
0.38931,-0.0698,-0.06812,0.862870440161,-0.122374460023,0.490386679092,cut
0.38866,-0.07593,-0.06859,0.860731184283,-0.137373787045,0.490173715161,cut
"""


def _jump(tmp_path):
    """The machine (the boat's setup 1 on the tilted tool) and toolpath of JUMP_ROWS."""
    from pmcam.jobs.inputs import InputOptions
    (tmp_path / "jump.csv").write_text(JUMP_ROWS)
    (tmp_path / "setup.toml").write_text(
        f'inherits = "{SAMPLES / "seed-dm-tilted-tool.toml"}"\nname = "boat-setup-1"\n[workpiece]\n'
        "origin = [-0.191628778, 0.273643357, 2.07247321]\nzyz_deg = [37.7548763, 14.9120403, -94.7012967]\n")
    return InputOptions(machine=str(tmp_path / "setup.toml")).load(tmp_path / "jump.csv", lambda f: None)


def test_a_setup_stops_before_a_closed_passage_and_moves_to_the_row_after_it(tmp_path):
    """Fourteen rows of the LinuxCNC boat as setup 1 placed it on the tilted tool: every row
    feasible, but at rows 9 and 10 (1-based) the tool axis swings about 7 deg a row (0.3 mm) and the
    feasible torsion band jumps from about -77 deg to above -50: no continuous choice
    passes. The setup keeps the rows either side (the cut backs off the retract along the
    tool axis before the passage, and comes back after it: both runs plan) and leaves the
    two rows of the passage to another setup."""
    from pmcam.resolve import resolve
    from pmcam.placement.continuity import plannable_rows
    machine, toolpath = _jump(tmp_path)
    whole = resolve(machine, toolpath, compare=False)
    assert not whole.ok and [(c["first_row"], c["last_row"]) for c in whole.closed] == [(8, 9)]
    rows = np.arange(len(toolpath))
    kept, dropped = plannable_rows(machine, toolpath, rows)
    np.testing.assert_array_equal(kept, np.delete(rows, [8, 9]))
    assert [(r.row, r.feasible) for r in dropped] == [(8, True), (9, True)]
    linked, origin, backed = toolpath.linked(kept, machine.retract)
    np.testing.assert_array_equal(origin, [0, *range(8), 7, 10, *range(10, 14), 13])
    np.testing.assert_array_equal(np.flatnonzero(linked.rapid), [0, 10])     # a rapid to each run's entry
    np.testing.assert_allclose(np.linalg.norm(linked.positions - toolpath.positions[origin], axis=1),
                               np.where(backed, machine.retract, 0.0), atol=1e-12)
    np.testing.assert_allclose(np.einsum("ij,ij->i", linked.positions[backed] - toolpath.positions[origin[backed]],
                                         toolpath.axes[origin[backed]]), machine.retract)   # along the tool axis
    assert resolve(machine, linked, compare=False).ok


def test_rows_no_round_resolved_again_are_not_kept(tmp_path, monkeypatch):
    """The rows a setup keeps are those of a resolution that went through: with no round
    left to resolve the rows again after the passage's are dropped, none is kept; the
    passage's rows go back with their own reports, the others as not shown."""
    import pmcam.placement.continuity
    machine, toolpath = _jump(tmp_path)
    monkeypatch.setattr(pmcam.placement.continuity, "PLAN_ROUNDS", 0)
    kept, dropped = pmcam.placement.continuity.plannable_rows(machine, toolpath, np.arange(len(toolpath)))
    assert len(kept) == 0 and [r.row for r in dropped] == list(range(14))
    assert {r.row for r in dropped if r.violations} == set(range(14)) - {8, 9}
    assert all(r.violations == [{"constraint": "no continuous choice shown in 0 rounds", "value": None, "limit": None}]
               for r in dropped if r.row not in (8, 9))
    monkeypatch.setattr(pmcam.placement.continuity, "PLAN_ROUNDS", 1)
    assert len(pmcam.placement.continuity.plannable_rows(machine, toolpath, np.arange(len(toolpath)))[0]) == 12


def test_a_switch_the_tool_cannot_back_off_from_is_a_stuck_switch(seed):
    """The six-axis swing changes branch at row 44 (1-based). With a retract of 0.05 the
    tool backs off there; with 0.16 it cannot (pmcam plan refuses the reconfiguration), and
    the setups' check names that row, feasible, with the leg that fails, so that the run
    splits there."""
    from pmcam.resolve import ResolutionSettings, resolve
    from pmcam.placement.continuity import _stuck_switches
    from pmcam.timing import refused_stages
    from pmcam.timing import time_plan
    from pmcam.errors import RefusedError
    toolpath = read_toolpath(SAMPLES / "reconfigure_6axis.csv", seed)
    for retract, stuck in ((0.05, []), (0.16, [43])):
        machine = seed.with_retract(retract)
        resolution = resolve(machine, toolpath, compare=False)
        assert resolution.ok and resolution.reconfigurations == [43]
        rows, reports = _stuck_switches(refused_stages(machine, resolution, ResolutionSettings()))
        assert rows.tolist() == stuck
    assert reports[43].feasible and reports[43].violations[0]["constraint"] == "reconfiguration: the tool cannot back off"
    with pytest.raises(RefusedError, match="^the reconfiguration at row 44: the tool cannot back off 0.16 "):
        time_plan(machine, toolpath, resolution)


def test_a_switch_whose_change_of_branch_plan_refuses_is_a_stuck_switch(seed, monkeypatch):
    """With a retract of 0.05 the tool backs off at the swing's switch (row 44, 1-based);
    where no move joins the branches beyond the retract plane (scripted: the positioning
    move refused), the row is stuck all the same, named for the move, not a leg."""
    import pmcam.timing.reconfigure
    from pmcam.errors import RefusedError
    from pmcam.placement.continuity import _stuck_switches
    from pmcam.timing import refused_stages
    from pmcam.resolve import ResolutionSettings, resolve

    def refused(*args, **kwargs):
        raise RefusedError("scripted")
    machine = seed.with_retract(0.05)
    resolution = resolve(machine, read_toolpath(SAMPLES / "reconfigure_6axis.csv", seed), compare=False)
    monkeypatch.setattr(pmcam.timing.reconfigure, "positioning", refused)
    rows, reports = _stuck_switches(refused_stages(machine, resolution, ResolutionSettings()))
    assert rows.tolist() == [43]
    assert reports[43].feasible and reports[43].violations[0]["constraint"] == "reconfiguration: no move joins the branches"


def line(path, length=3.0, n=121):
    """A five-axis line along x at z 2, the tool tilted 30 deg: longer than the workspace."""
    x = np.linspace(-length / 2, length / 2, n)
    axis = [np.sin(np.radians(30.0)), 0.0, np.cos(np.radians(30.0))]
    with open(path, "w") as f:
        f.write("x,y,z,i,j,k\n")
        for v in x:
            f.write(f"{v:.6f},0,2.0,{axis[0]:.9f},{axis[1]:.9f},{axis[2]:.9f}\n")
    return path



def test_a_run_ends_only_where_the_tool_can_back_off(seed, tmp_path):
    """The line's rows 35-102 (1-based) are feasible; backing off 0.2 along the tilted
    axis from its last three leaves the workspace (L4's stroke), so the run ends three
    rows sooner, and those rows' reports name the back-off's binding constraint."""
    from pmcam.resolve import ResolutionSettings
    from pmcam.placement.continuity import _backing_off
    toolpath = read_toolpath(line(tmp_path / "line.csv"), seed)
    dropped = {}
    kept, sub, origin = _backing_off(seed.with_retract(0.2), toolpath, np.arange(34, 102), ResolutionSettings(), dropped)
    np.testing.assert_array_equal(kept, np.arange(34, 99))
    assert {row: (r.feasible, r.violations[0]["constraint"]) for row, r in dropped.items()} == \
        {row: (True, "back-off: real_L4") for row in (99, 100, 101)}
    # the kept rows' run, entered and left backed off: what the resolution then reads
    assert len(sub.positions) == len(origin) == 65 + 2 and origin[0] == origin[1] == 34 and origin[-1] == 98
    assert len(_backing_off(seed.with_retract(0.05), toolpath, np.arange(34, 102), ResolutionSettings(), {})[0]) == 68

def test_several_setups_cover_a_toolpath_longer_than_the_workspace_each_in_a_file_check_takes(tmp_path):
    path = line(tmp_path / "line.csv")
    one = CliRunner().invoke(cli, ["setup", str(path), "-o", str(tmp_path / "one.toml"), "--tilt-max", "0",
                                   "--evaluations", "80", "--sample", "40", "--jobs", "1"])
    assert one.exit_code == 1                                      # one setup cannot hold it
    assert ("cut rows stay out (no setup makes them feasible, or none reaches them in a continuous plan; the last "
            "search's verdict on them):") in one.output
    out = tmp_path / "line-setup.toml"
    result = CliRunner().invoke(cli, ["setup", str(path), "--setups", "auto", "-o", str(out), "--tilt-max", "0",
                                      "--evaluations", "120", "--sample", "40", "--jobs", "1",
                                      "--json", str(tmp_path / "setup.json")])
    assert result.exit_code == 0, result.output
    report = json.loads((tmp_path / "setup.json").read_text())
    assert report["covered"] == report["cut_rows"] == 121 and report["share"] == 1.0 and len(report["setups"]) >= 2
    assert f"{len(report['setups'])} setup(s) cover 121 of 121 cut rows (100.0%)" in result.output
    for entry in report["setups"]:
        machine, rows = entry["machine_file"], entry["toolpath"]
        assert f"pmcam plan {rows} -m {machine}" in result.output
        assert f"{entry['rows']} of 121 cut rows in {entry['runs']} run(s);" in result.output
        assert sum(line.endswith(",rapid") for line in open(rows).read().splitlines()) == entry["runs"] >= 1
        check = CliRunner().invoke(cli, ["check", rows, "-m", machine])
        assert check.exit_code == 0, check.output
        assert read_machine(machine).settings["geometry"] == read_machine("seed").settings["geometry"]
    assert sum(e["rows"] for e in report["setups"]) == 121            # every row once, in one setup
    bad = CliRunner().invoke(cli, ["setup", str(path), "--setups", "0"])
    assert bad.exit_code == 2 and "expected at least 1, got 0" in bad.output


def test_one_setup_that_holds_every_row_writes_the_rows_its_check_planned(tmp_path):
    """One setup holds the short line: its rows are written too, linked as the setups' check
    resolved them (backed off at the run's ends), and the printed command plans that file."""
    path = line(tmp_path / "short.csv", length=0.4, n=21)
    over = CliRunner().invoke(cli, ["setup", str(path), "-o", str(tmp_path / "short.toml")])
    assert over.exit_code == 2 and (f"Invalid value for '-o' / '--output': {tmp_path / 'short.toml'} would write the "
                                    f"setups' rows over the toolpath {path} (short.csv, short-2.csv, ...); choose "
                                    "another name") in " ".join(over.output.split())
    original = path.read_text()
    out = tmp_path / "placed.toml"
    result = CliRunner().invoke(cli, ["setup", str(path), "-o", str(out), "--tilt-max", "0", "--evaluations", "80",
                                      "--sample", "21", "--jobs", "1"])
    assert result.exit_code == 0, result.output
    assert f"pmcam plan {out.with_suffix('.csv')} -m {out}\n" in result.output
    assert "tilt (0.0, 0.0) deg" in result.output and "tilt (0, 0) deg" in out.read_text()   # not -0
    written = read_toolpath(out.with_suffix(".csv"), read_machine(out))
    assert len(written) == 21 + 2 and int(np.sum(written.rapid)) == 1    # a rapid to the approach, a back-off
    plan = CliRunner().invoke(cli, ["plan", str(out.with_suffix(".csv")), "-m", str(out), "-o", str(tmp_path / "s.mcap")])
    assert plan.exit_code == 0, plan.output
    assert path.read_text() == original                               # the toolpath read is left as it was


def test_plan_setup_auto_places_the_part_and_plans_with_the_written_file(tmp_path):
    """The helix moved 0.9 along x by its machine file: infeasible as it stands, planned
    after --setup auto, with the setup file beside the log."""
    (tmp_path / "moved.toml").write_text('inherits = "seed"\nname = "moved"\n[workpiece]\norigin = [0.9, 0.0, 0.0]\n')
    rows = [r for r in (SAMPLES / "helix_5axis.csv").read_text().splitlines() if not r.startswith("#")]
    short = tmp_path / "helix.csv"
    short.write_text("\n".join(rows[:31]) + "\n")                 # the header and 30 rows
    assert run_check(short, CheckOptions(InputOptions(machine=str(tmp_path / "moved.toml")))).infeasible > 10
    result = CliRunner().invoke(cli, ["plan", str(short), "-m", str(tmp_path / "moved.toml"), "--setup", "auto",
                                      "--setup-evaluations", "50", "-o", str(tmp_path / "b.mcap")])
    assert result.exit_code == 0, result.output
    assert f"written to {tmp_path / 'helix-setup.toml'}" in result.output and (tmp_path / "b.mcap").exists()
    written = read_machine(tmp_path / "helix-setup.toml")
    assert written.settings["workpiece"]["origin"] != [0.9, 0.0, 0.0]
    bad = CliRunner().invoke(cli, ["plan", str(short), "--setup", "auto", "--work-offset", "0,0,0"])
    assert bad.exit_code == 2 and "does not take --work-offset" in bad.output


def test_setups_search_on_past_a_placement_whose_rows_no_run_reaches(seed, tmp_path, monkeypatch):
    """A search whose feasible rows no continuous choice reaches sets them aside: the next
    search is for the other open rows, and the aside rows stay out with their verdicts;
    EMPTY_SEARCHES such searches in a row end the setups. The searches and the plannable
    rows are scripted (the loop is under test, not the search)."""
    import types

    import pmcam.placement.setups
    from pmcam.resolve.results import RowReport
    toolpath = read_toolpath(line(tmp_path / "line.csv", n=10), seed)
    feasible = {(): [0, 1, 2], (0, 1, 2): [3, 4, 5], (0, 1, 2, 3, 4): [5, 6], (0, 1, 2, 3, 4, 5, 6): [7]}
    keeps = {(0, 1, 2): [], (3, 4, 5): [3, 4], (5, 6): [], (7,): []}
    searched = []

    def search(machine, toolpath, rows, *args, **kwargs):
        searched.append(rows.tolist())
        covered = feasible[tuple(sorted(set(range(10)) - set(rows.tolist())))]
        return types.SimpleNamespace(feasible=np.isin(rows, covered), workpiece_in_base=np.eye(4))

    def plannable(machine, toolpath, rows, settings):
        kept = keeps[tuple(rows.tolist())]
        return np.array(kept, dtype=int), [RowReport(r, True, 0.0, 0.0, 0.0, 0.0, []) for r in rows if r not in kept]

    monkeypatch.setattr(pmcam.placement.setups, "find_placement", search)
    monkeypatch.setattr(pmcam.placement.setups, "plannable_rows", plannable)
    result = pmcam.placement.setups.find_setups(seed, toolpath)
    assert searched == [list(range(10)), list(range(3, 10)), [5, 6, 7, 8, 9], [7, 8, 9]]
    assert [s.rows.tolist() for s in result.setups] == [[3, 4]]
    assert result.unreachable.tolist() == [0, 1, 2, 5, 6, 7, 8, 9]
    assert sorted(result.cut_off) == [0, 1, 2, 5, 6, 7]


def test_a_positioning_move_plan_refuses_drops_the_shorter_run_beside_it(seed, tmp_path, monkeypatch):
    """Three runs of the line (rows 41-45, 56-58, 66-75, 1-based): when the move from the
    first run to the second is refused (scripted: the second move planned), the second,
    the shorter, goes back with that move named, and the move from the first to the third
    plans, so the first and third are kept."""
    import importlib

    import pmcam.placement.continuity
    from pmcam.errors import RefusedError
    moves = importlib.import_module("pmcam.timing.positioning")     # (pmcam.timing.positioning: the function)
    toolpath = read_toolpath(line(tmp_path / "line.csv"), seed)
    real, calls = moves.positioning, []

    def positioning(*args, **kwargs):
        calls.append(len(calls))
        if len(calls) == 2:
            raise RefusedError("scripted")
        return real(*args, **kwargs)
    monkeypatch.setattr(moves, "positioning", positioning)
    rows = np.concatenate([np.arange(40, 45), np.arange(55, 58), np.arange(65, 75)])
    kept, dropped = pmcam.placement.continuity.plannable_rows(seed.with_retract(0.05), toolpath, rows)
    np.testing.assert_array_equal(kept, np.concatenate([np.arange(40, 45), np.arange(65, 75)]))
    assert [r.row for r in dropped] == list(range(55, 58)) and all(r.feasible for r in dropped)
    assert {r.violations[0]["constraint"] for r in dropped} == {
        "positioning move from row 45 to row 56: no path through feasible states"}
    assert len(calls) == 4 + 3                      # rest, three runs, rest; then rest, two runs, rest


def test_the_orientation_limit_is_the_bound_at_its_turn_and_no_random_turn_passes_it():
    """orientation_limit's share is the orientation bound's at the placement it returns, on
    its torsion grid; no random turn within the bounds allows more rows of a dome whose
    tool normals lean to 85 deg (more than a turn can bring within the tilt limit); with
    the turn fixed it is the bound at that turn, and a finer torsion grid there allows at
    least as many rows (its cells hold the coarser grid's)."""
    from pmcam.resolve import PathPoses
    from pmcam.placement.row_bounds import OrientationBound
    from pmcam.placement.search import orientation_limit
    from pmcam.toolpath import Toolpath
    machine = load_machine(str(SAMPLES / "seed-dm-tilted-tool.toml"))
    t = np.linspace(0.0, 1.0, 150)
    polar, azimuth = np.radians(85.0) * t, 2 * np.pi * 5 * t
    normals = np.column_stack([np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth), np.cos(polar)])
    toolpath = Toolpath("dome", 0.3 * normals, normals, None, None, np.full(150, 30.0), np.zeros(150, bool),
                        np.arange(150) + 2)
    rows, bounds = cut_rows(toolpath), Bounds.of(machine)
    centre = bounding_centre(toolpath, rows)
    share, q = orientation_limit(machine, toolpath, generations=12)
    bound = OrientationBound(machine, PathPoses(machine, toolpath).rotations[:], np.radians(np.arange(-180, 180, 5.0)))
    assert share == bound.allowed(placement_transform(q, centre, bounds.tilt_max)[:3, :3]).mean()
    rng = np.random.default_rng(5)
    shares = [bound.allowed(placement_transform(np.r_[0, 0, 0, turn], centre, bounds.tilt_max)[:3, :3]).mean()
              for turn in rng.uniform([-180, -30, -30], [180, 30, 30], (200, 3))]
    assert 0.0 < max(shares) <= share < 1.0          # the turn binds here, and the search beats chance
    fixed = Bounds(bounds.low.copy(), bounds.high.copy(), 0.0)
    fixed.low[3:] = fixed.high[3:] = [40.0, 0.0, 0.0]
    at_turn, q = orientation_limit(machine, toolpath, bounds=fixed)
    assert q[3] == 40.0 and at_turn == bound.allowed(rotation_z(40.0)).mean() < 1.0
    assert orientation_limit(machine, toolpath, bounds=fixed, torsion_step_deg=1.25)[0] >= at_turn


def test_a_refused_reconfigurations_verdict_without_value_reports_as_null():
    """A row a setup leaves out because its reconfiguration is refused has a violation with
    no value or limit; the report gives them as null (it raised TypeError, exit 3, after a
    whole search)."""
    from pmcam.report.rows import row_entry
    from pmcam.resolve.results import RowReport
    toolpath = read_toolpath(SAMPLES / "helix_5axis.csv", load_machine("seed"))
    verdict = RowReport(row=3, feasible=True, alpha=0.1, tau=-0.5, kappa_v=0.2, kappa_w=0.3,
                        violations=[{"constraint": "reconfiguration: no move joins the branches",
                                     "value": None, "limit": None}])
    entry = row_entry(toolpath, verdict)
    assert entry["violations"] == [{"constraint": "reconfiguration: no move joins the branches",
                                    "value": None, "limit": None}]
    assert (entry["row"], entry["line"]) == (4, int(toolpath.lines[3]))
