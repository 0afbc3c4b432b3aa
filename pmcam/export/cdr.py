"""CDR (XCDR1, little endian) encoding of the two messages the export writes, a point at a
time with precompiled structs: mcap-ros2-support's dynamic encoder took about 90 us a point.
Alignment is relative to the payload after the 4-byte encapsulation header, as ROS 2's
serialisation has it; rosbags' decoder, with ROS 2's own definitions, reads the bytes back
in the tests."""

from __future__ import annotations

import struct

import numpy as np

ENCAPSULATION = b"\x00\x01\x00\x00"        # CDR, little endian


class _Buffer:
    def __init__(self):
        self.parts, self.size = [], 0

    def align(self, n: int):
        pad = (-self.size) % n
        if pad:
            self.add(b"\0" * pad)

    def add(self, data: bytes):
        self.parts.append(data)
        self.size += len(data)

    def u32(self, value: int):
        self.align(4)
        self.add(struct.pack("<I", value))

    def time(self, sec: int, nanosec: int):
        self.align(4)
        self.add(struct.pack("<iI", sec, nanosec))

    def string(self, text: str):
        data = text.encode() + b"\0"
        self.u32(len(data))
        self.add(data)

    def bytes(self) -> bytes:
        return ENCAPSULATION + b"".join(self.parts)


def _point_structs(joints: int) -> dict:
    """Per start offset modulo 8, the struct of one JointTrajectoryPoint with ``joints``
    positions, velocities and accelerations and no effort (and its padding)."""
    out = {}
    for start in (0, 4):
        fmt, at = "<", start
        for _ in range(3):
            fmt += "I"
            at += 4
            if at % 8:
                fmt += "4x"
                at += 4
            fmt += f"{joints}d"
            at += 8 * joints
        fmt += "IiI"                         # effort's count (0), time_from_start
        out[start] = struct.Struct(fmt)
    return out


def trajectory_into(buffer: _Buffer, stamp_ns: int, names, position, velocity, acceleration, times_ns) -> None:
    """trajectory_msgs/msg/JointTrajectory: its header stamp, no frame, the joint names and
    a point per row of position, velocity, acceleration (k, j), at times_ns (k,) from the stamp."""
    buffer.time(stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)
    buffer.string("")
    buffer.u32(len(names))
    for name in names:
        buffer.string(name)
    buffer.u32(len(position))
    structs = _point_structs(position.shape[1])
    rows = np.concatenate([position, velocity, acceleration], axis=1).tolist()
    sec, nsec = (np.asarray(times_ns) // 1_000_000_000).tolist(), (np.asarray(times_ns) % 1_000_000_000).tolist()
    j = position.shape[1]
    for k, row in enumerate(rows):
        s = structs[buffer.size % 8]
        buffer.add(s.pack(j, *row[:j], j, *row[j:2 * j], j, *row[2 * j:], 0, sec[k], nsec[k]))


def trajectory_message(*args) -> bytes:
    buffer = _Buffer()
    trajectory_into(buffer, *args)
    return buffer.bytes()


def goal_message(stamp_ns: int, names, position, velocity, acceleration, times_ns) -> bytes:
    """control_msgs/action/FollowJointTrajectory_Goal: the trajectory, an empty
    multi-DOF trajectory, no tolerances, a goal time tolerance of 0."""
    buffer = _Buffer()
    trajectory_into(buffer, stamp_ns, names, position, velocity, acceleration, times_ns)
    buffer.time(stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)    # multi_dof_trajectory.header
    buffer.string("")
    buffer.u32(0)                                                       # joint_names
    buffer.u32(0)                                                       # points
    for _ in range(4):                                                  # the four tolerance lists
        buffer.u32(0)
    buffer.time(0, 0)                                                   # goal_time_tolerance
    return buffer.bytes()
