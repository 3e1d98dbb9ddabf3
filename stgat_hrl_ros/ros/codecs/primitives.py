"""The small ROS pieces every topic family builds on: stamps (integer nanoseconds on the run
clock), headers, yaw <-> quaternion, stamped pose lists."""
from __future__ import annotations

import math
from typing import Iterable, Optional

import numpy as np

NS_PER_S = 1_000_000_000


def ns_to_stamp(ns: int):
    from builtin_interfaces.msg import Time

    ns = int(ns)
    return Time(sec=ns // NS_PER_S, nanosec=ns % NS_PER_S)


def stamp_to_ns(stamp) -> int:
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def seconds_to_ns(s: float) -> int:
    return int(round(float(s) * NS_PER_S))


def make_header(stamp_ns: int, frame: Optional[str]):
    from std_msgs.msg import Header

    return Header(stamp=ns_to_stamp(stamp_ns), frame_id=frame or "")


def header_ns(msg) -> int:
    return stamp_to_ns(msg.header.stamp)


def yaw_to_quaternion(yaw: float):
    from geometry_msgs.msg import Quaternion

    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))


def quaternion_to_yaw(q) -> float:
    return 2.0 * math.atan2(q.z, q.w)


def pose_list(stamp_ns_list: Iterable[int], xy: np.ndarray, yaw: np.ndarray, frame: str):
    from geometry_msgs.msg import Pose, PoseStamped, Quaternion
    from std_msgs.msg import Header

    out = []
    for ns, (x, y), th in zip(stamp_ns_list, xy.tolist(), yaw.tolist()):
        p = PoseStamped(header=Header(stamp=ns_to_stamp(ns), frame_id=frame))
        p.pose = Pose()
        p.pose.position.x, p.pose.position.y = x, y
        p.pose.orientation = Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * th), w=math.cos(0.5 * th))
        out.append(p)
    return out
