"""A stream as ROS 2 takes it: ``trajectory_msgs/msg/JointTrajectory`` messages and one
``control_msgs/action/FollowJointTrajectory`` goal, CDR-encoded in an MCAP file (no ROS install
needed; ``mcap-ros2-support`` reads it back).

Topics: ``/joint_trajectory_controller/joint_trajectory`` carries the trajectory in pieces
of at most :data:`PIECE` points (ros2_control's joint trajectory controller takes a new
trajectory from its header stamp on, so the pieces play one after the other); each
header stamp is the plan's start plus the piece's first point's time, and each point's
``time_from_start`` counts from that stamp. ``/joint_trajectory_controller/follow_joint_trajectory/goal``
carries the whole trajectory as one goal. The messages are encoded by :mod:`pmcam.export.cdr`,
byte for byte as mcap-ros2-support's encoder writes them (tested) and twelve times faster
(an hour at 1 ms in about a minute, not eleven). Positions in the machine unit (the unit of its
limits), velocities per second, accelerations per second squared: the plan's own at each
point (a controller's quintic interpolation between the points then follows the plan), or
the stream's finite differences where the stream does not carry them.
"""

from __future__ import annotations

import numpy as np

from pmcam import __version__
from pmcam.export.cdr import goal_message, trajectory_message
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


def write_ros2(path, stream: ServoStream) -> dict:
    """Write the MCAP file (profile ``ros2``, schemas ``ros2msg``, messages CDR, encoded
    by :mod:`pmcam.export.cdr`); returns message counts per topic."""
    from mcap.writer import CompressionType, Writer
    v, a = derivatives(stream)
    n, T_ns = len(stream.position), stream.period_ns
    times = np.arange(n, dtype=np.int64) * T_ns
    counts = {TRAJECTORY_TOPIC: 0, GOAL_TOPIC: 0}
    with atomic_output(path, "wb") as handle:
        writer = Writer(handle, compression=CompressionType.ZSTD, chunk_size=1 << 20)
        writer.start(profile="ros2", library=f"pmcam {__version__}")
        channels = {}
        for topic, (name, definition) in ((GOAL_TOPIC, ("control_msgs/action/FollowJointTrajectory_Goal", GOAL_DEFINITION)),
                                          (TRAJECTORY_TOPIC, ("trajectory_msgs/msg/JointTrajectory", TRAJECTORY_DEFINITION))):
            schema = writer.register_schema(name=name, encoding="ros2msg", data=definition.encode())
            channels[topic] = writer.register_channel(topic=topic, message_encoding="cdr", schema_id=schema)
        start, names, x = stream.start_ns, list(stream.names), stream.position
        writer.add_message(channels[GOAL_TOPIC], log_time=start, publish_time=start, sequence=0,
                           data=goal_message(start, names, x, v, a, times))
        counts[GOAL_TOPIC] += 1
        for first in range(0, n, PIECE):
            last, stamp = min(first + PIECE, n), start + first * T_ns
            writer.add_message(channels[TRAJECTORY_TOPIC], log_time=stamp, publish_time=stamp, sequence=first // PIECE,
                               data=trajectory_message(stamp, names, x[first:last], v[first:last], a[first:last],
                                                       times[first:last] - times[first]))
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
