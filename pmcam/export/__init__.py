"""A plan in the forms controllers play: the seven actuator positions at a servo period
for LinuxCNC (``halstreamer`` and HAL), ROS 2 (``trajectory_msgs/JointTrajectory`` in
MCAP) and plain CSV, with the check that a controller's limiter would pass them."""

from pmcam.export.linuxcnc import write_linuxcnc
from pmcam.export.ros2 import read_ros2_points, write_ros2
from pmcam.export.stream import Limited, ServoStream, limiter_check, limiter_passes, peak_shares, refuse_limited, servo_stream

__all__ = ["ServoStream", "servo_stream", "Limited", "limiter_check", "limiter_passes", "peak_shares",
           "refuse_limited", "write_linuxcnc", "write_ros2", "read_ros2_points"]
