"""Every logged sample against every workspace constraint, as ``pmcam check`` states them.

The resolution holds the constraints where the path was resolved (its rows, knots and
knot midpoints); the samples lie between, on the actuators' timed splines. Here the
platform pose of each logged sample (forward kinematics of its actuator values, as the log
shows it) is checked against every constraint, so that what the log shows and a machine
plays is what the check allows. Units: the constraints' own (machine length unit, deg).
"""

from __future__ import annotations

import numpy as np

from pmcam.machine.constraints import CLEARANCE, CONSTRAINTS, evaluate_constraints

#: Normalised margin a sample may pass a limit by (forward kinematics' own rounding).
SAMPLE_SLACK = 1e-6


def sample_violations(machine, plan) -> list[dict]:
    """The constraints a logged plan (:class:`pmcam.log.messages.LoggedPlan`) passes at its
    samples: per constraint, how many samples, the worst one's time index, row (1-based,
    None while positioning), value and limit; worst first."""
    values = evaluate_constraints(machine, plan.poses, plan.alphas[:, None])
    norm = values.normalised[:, 0, :]
    bad = norm < -SAMPLE_SLACK
    out = []
    for k in np.flatnonzero(bad.any(axis=0)):
        j = int(np.argmin(norm[:, k]))
        out.append({"constraint": CONSTRAINTS[k].name, "samples": int(bad[:, k].sum()), "sample": j,
                    "row": int(plan.row[j]) + 1 if plan.row[j] >= 0 else None,
                    "value": float(values.values[j, 0, k]), "limit": float(values.limits[k]),
                    "margin": float(norm[j, k])})
        if k == CLEARANCE and values.pair is not None and values.pair[j, 0] >= 0:
            out[-1]["pair"] = values.pair_names[int(values.pair[j, 0])]
    return sorted(out, key=lambda v: v["margin"])
