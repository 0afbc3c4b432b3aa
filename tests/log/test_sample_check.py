"""Logged samples against every constraint: a sample beyond a limit is named with its
constraint, count, row and value, and a plan with one is refused by that message."""

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from pmcam.jobs.plan import samples_refusal
from pmcam.log import sample_violations
from pmcam.log.sample_check import SAMPLE_SLACK
from pmcam.machine.frames import torsion


def rest_plan(machine, k=3):
    """A logged plan that sits at the rest pose for k samples, the first two positioning."""
    return SimpleNamespace(poses=np.tile(machine.rest_pose, (k, 1)), alphas=np.full(k, machine.rest_alpha),
                           row=np.array([-1, -1] + list(range(k - 2))), stamps=np.arange(k) * 50_000_000)


def limited_at(seed, degrees):
    """seed with its torsion limit at ``degrees``."""
    return dataclasses.replace(seed, torsion_max=math.radians(degrees))


def test_a_torsion_past_its_limit_at_a_sample_is_named_and_refused(seed):
    rest = abs(float(np.degrees(torsion(seed.rest_pose[3], seed.rest_pose[5]))))
    assert sample_violations(seed, rest_plan(seed)) == []
    machine = limited_at(seed, rest - 0.0006)
    plan = rest_plan(machine)
    found = sample_violations(machine, plan)
    assert [(v["constraint"], v["samples"], v["sample"], v["row"]) for v in found] == [("torsion", 3, 0, None)]
    assert found[0]["value"] == pytest.approx(rest, abs=1e-9)
    assert samples_refusal(found, plan, "mm") == (
        "the timed path leaves the workspace between the rows it was resolved at: torsion at 3 sample(s), "
        f"worst {rest:.6g} deg against {rest - 0.0006:.6g} deg at t = 0.000 s (a positioning move)")


def test_the_slack_is_forward_kinematics_rounding_not_a_tolerance(seed):
    """A torsion past its limit by 1.5e-6 of its scale is refused; by 1e-12 deg it is not."""
    rest = abs(float(np.degrees(torsion(seed.rest_pose[3], seed.rest_pose[5]))))
    over = limited_at(seed, rest / (1 + 1.5 * SAMPLE_SLACK))
    assert [v["constraint"] for v in sample_violations(over, rest_plan(over))] == ["torsion"]
    within = limited_at(seed, rest - 1e-12)
    assert sample_violations(within, rest_plan(within)) == []
