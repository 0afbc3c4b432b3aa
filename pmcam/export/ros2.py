"""A stream as ROS 2 takes it: ``trajectory_msgs/msg/JointTrajectory`` messages and one
``control_msgs/action/FollowJointTrajectory`` goal, CDR-encoded in an MCAP file (written
with ``mcap-ros2-support``; no ROS install needed).

Topics: ``/joint_trajectory_controller/joint_trajectory`` carries the trajectory in pieces
of at most :data:`PIECE` points (ros2_control's joint trajectory controller takes a new
trajectory from its header stamp on, so the pieces play one after the other); each
header stamp is the plan's start plus the piece's first point's time, and each point's
``time_from_start`` counts from that stamp. ``/joint_trajectory_controller/follow_joint_trajectory/goal``
carries the whole trajectory as one goal. Positions in the machine unit (the unit of its
limits), velocities per second, accelerations per second squared: the plan's own at each
point (a controller's quintic interpolation between the points then follows the plan), or
the stream's finite differences where the stream does not carry them.
"""

from __future__ import annotations

import numpy as np

from pmcam.export.stream import ServoStream
from pmcam.files.atomic import atomic_output

TRAJECTORY_TOPIC = "/joint_trajectory_controller/joint_trajectory"
GOAL_TOPIC = "/joint_trajectory_controller/follow_joint_trajectory/goal"
#: Points per JointTrajectory message (10 s at 1 ms).
PIECE = 10_000

_TIME = "int32 sec\nuint32 nanosec"
_POINT = ("float64[] positions\nfloat64[] velocities\nfloat64[] accelerations\nfloat64[] effort\n"
          "builtin_interfaces/Duration time_from_start")
_TRAJECTORY = "std_msgs/Header header\nstring[] joint_names\nJointTrajectoryPoint[] points"
_SEP = "=" * 80


def _definition(top: str, deps: list[tuple[str, str]]) -> str:
    return "\n".join([top] + [f"{_SEP}\nMSG: {name}\n{text}" for name, text in deps])


_TRAJECTORY_DEPS = [("std_msgs/Header", "builtin_interfaces/Time stamp\nstring frame_id"),
                    ("builtin_interfaces/Time", _TIME),
                    ("trajectory_msgs/JointTrajectoryPoint", _POINT),
                    ("builtin_interfaces/Duration", _TIME)]
TRAJECTORY_DEFINITION = _definition(_TRAJECTORY, _TRAJECTORY_DEPS)
GOAL_DEFINITION = _definition(
    "trajectory_msgs/JointTrajectory trajectory\n"
    "trajectory_msgs/MultiDOFJointTrajectory multi_dof_trajectory\n"
    "control_msgs/JointTolerance[] path_tolerance\n"
    "control_msgs/JointComponentTolerance[] component_path_tolerance\n"
    "control_msgs/JointTolerance[] goal_tolerance\n"
    "control_msgs/JointComponentTolerance[] component_goal_tolerance\n"
    "builtin_interfaces/Duration goal_time_tolerance",
    [("trajectory_msgs/JointTrajectory", _TRAJECTORY), *_TRAJECTORY_DEPS,
     ("trajectory_msgs/MultiDOFJointTrajectory",
      "std_msgs/Header header\nstring[] joint_names\nMultiDOFJointTrajectoryPoint[] points"),
     ("trajectory_msgs/MultiDOFJointTrajectoryPoint",
      "geometry_msgs/Transform[] transforms\ngeometry_msgs/Twist[] velocities\n"
      "geometry_msgs/Twist[] accelerations\nbuiltin_interfaces/Duration time_from_start"),
     ("geometry_msgs/Transform", "Vector3 translation\nQuaternion rotation"),
     ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z"),
     ("geometry_msgs/Quaternion", "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1"),
     ("geometry_msgs/Twist", "Vector3 linear\nVector3 angular"),
     ("control_msgs/JointTolerance", "string name\nfloat64 position\nfloat64 velocity\nfloat64 acceleration"),
     ("control_msgs/JointComponentTolerance",
      "uint16 X_AXIS=1\nuint16 Y_AXIS=2\nuint16 Z_AXIS=3\nuint16 TRANSLATION=4\nuint16 ROTATION=5\n"
      "uint16 ALL=6\nstring joint_name\nuint16 component\nfloat64 position\nfloat64 velocity\nfloat64 acceleration")])


def _duration(ns: int) -> dict:
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def derivatives(stream: ServoStream) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and acceleration (n, 7): the plan's, else backward differences of the
    positions (zero at the first sample, where the stream starts from rest)."""
    if stream.velocity is not None and stream.acceleration is not None:
        return stream.velocity, stream.acceleration
    x, T = stream.position, stream.period
    v = np.zeros_like(x)
    v[1:] = np.diff(x, axis=0) / T
    a = np.zeros_like(x)
    a[1:] = np.diff(v, axis=0) / T
    return v, a


def _trajectory(stream, v, a, first: int, last: int, stamp_ns: int) -> dict:
    T_ns = stream.period_ns
    points = [{"positions": stream.position[k].tolist(), "velocities": v[k].tolist(),
               "accelerations": a[k].tolist(), "effort": [],
               "time_from_start": _duration((k - first) * T_ns)} for k in range(first, last)]
    return {"header": {"stamp": _duration(stamp_ns), "frame_id": ""},
            "joint_names": list(stream.names), "points": points}


def write_ros2(path, stream: ServoStream) -> dict:
    """Write the MCAP file; returns message counts per topic."""
    from mcap_ros2.writer import Writer
    v, a = derivatives(stream)
    n, T_ns = len(stream.position), stream.period_ns
    counts = {TRAJECTORY_TOPIC: 0, GOAL_TOPIC: 0}
    with atomic_output(path, "wb") as handle:
        writer = Writer(handle)
        trajectory = writer.register_msgdef("trajectory_msgs/msg/JointTrajectory", TRAJECTORY_DEFINITION)
        goal = writer.register_msgdef("control_msgs/action/FollowJointTrajectory_Goal", GOAL_DEFINITION)
        start = stream.start_ns
        whole = _trajectory(stream, v, a, 0, n, start)
        writer.write_message(GOAL_TOPIC, goal, {
            "trajectory": whole, "multi_dof_trajectory": {"header": whole["header"], "joint_names": [], "points": []},
            "path_tolerance": [], "component_path_tolerance": [], "goal_tolerance": [],
            "component_goal_tolerance": [], "goal_time_tolerance": _duration(0)}, log_time=start, publish_time=start)
        counts[GOAL_TOPIC] += 1
        for first in range(0, n, PIECE):
            stamp = start + first * T_ns
            writer.write_message(TRAJECTORY_TOPIC, trajectory, _trajectory(stream, v, a, first, min(first + PIECE, n), stamp),
                                 log_time=stamp, publish_time=stamp, sequence=first // PIECE)
            counts[TRAJECTORY_TOPIC] += 1
        writer.add_metadata("pmcam", {"unit": stream.unit, "period_ns": str(T_ns), "samples": str(n)})
        writer.finish()
    return counts


def read_ros2_points(path, topic: str = TRAJECTORY_TOPIC) -> tuple[np.ndarray, np.ndarray, list]:
    """Times (s from the first stamp) and positions (n, 7) of the points on ``topic``,
    and the joint names, decoded with ``mcap-ros2-support``'s reader."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    times, positions, names, first = [], [], [], None
    with open(path, "rb") as f:
        for _, _, _, msg in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=[topic]):
            traj = msg.trajectory if topic == GOAL_TOPIC else msg
            stamp = traj.header.stamp.sec * 1_000_000_000 + traj.header.stamp.nanosec
            first = stamp if first is None else first
            names = list(traj.joint_names)
            for p in traj.points:
                times.append((stamp - first + p.time_from_start.sec * 1_000_000_000 + p.time_from_start.nanosec) / 1e9)
                positions.append(list(p.positions))
    return np.array(times), np.array(positions), names
