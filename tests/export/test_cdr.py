"""pmcam's CDR encoding of the exported messages is byte for byte what
mcap-ros2-support's encoder (from the messages' definitions) writes."""

import numpy as np
import pytest
from mcap_ros2._dynamic import serialize_dynamic

from pmcam.export.cdr import goal_message, trajectory_message
from pmcam.export.ros2 import GOAL_DEFINITION, TRAJECTORY_DEFINITION

NAMES = [f"L{i}" for i in range(1, 8)]


def duration(ns):
    return {"sec": int(ns // 10 ** 9), "nanosec": int(ns % 10 ** 9)}


def reference(kind, definition, message):
    return bytes(serialize_dynamic(kind, definition)[kind](message))


@pytest.mark.parametrize("points", [0, 1, 2, 7])
def test_the_trajectory_and_the_goal_are_mcap_ros2_supports_bytes(points):
    rng = np.random.default_rng(points)
    x, v, a = rng.normal(size=(3, points, 7))
    times = np.arange(points, dtype=np.int64) * 1_000_000 + 3
    stamp = 1_797_000_000_123_456_789
    trajectory = {"header": {"stamp": duration(stamp), "frame_id": ""}, "joint_names": NAMES,
                  "points": [{"positions": x[k].tolist(), "velocities": v[k].tolist(), "accelerations": a[k].tolist(),
                              "effort": [], "time_from_start": duration(times[k])} for k in range(points)]}
    assert trajectory_message(stamp, NAMES, x, v, a, times) == reference(
        "trajectory_msgs/msg/JointTrajectory", TRAJECTORY_DEFINITION, trajectory)
    goal = {"trajectory": trajectory, "multi_dof_trajectory": {"header": trajectory["header"], "joint_names": [], "points": []},
            "path_tolerance": [], "component_path_tolerance": [], "goal_tolerance": [], "component_goal_tolerance": [],
            "goal_time_tolerance": duration(0)}
    assert goal_message(stamp, NAMES, x, v, a, times) == reference(
        "control_msgs/action/FollowJointTrajectory_Goal", GOAL_DEFINITION, goal)
