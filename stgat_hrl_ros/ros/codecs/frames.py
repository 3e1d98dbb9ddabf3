"""The coordinate frames: map -> ego_vehicle every frame (/sim/tf) and ego_vehicle -> sim_camera,
the sensor mount (/sim/tf_static, latched), as geometry_msgs/TransformStamped; and the
sensor_msgs/CameraInfo beside /sim/camera/image.

Why not /tf and /tf_static themselves: their type, tf2_msgs/TFMessage, has no PyPI wheel (no
type support for rclpy to publish it). A TFMessage is a list of exactly these TransformStamped,
so the bag recorder (ros/bag.py) writes them as /tf and /tf_static TFMessages, which RViz,
Foxglove and `ros2 bag play` read as TF.
"""
from __future__ import annotations

import numpy as np

from ...core.types import EGO
from .primitives import make_header, yaw_to_quaternion
from .schema import CodecError, check_frame, schema

_TF = "/sim/tf"
_TF_STATIC = "/sim/tf_static"


def _transform(stamp_ns: int, parent: str, child: str, x: float, y: float, yaw: float):
    from geometry_msgs.msg import TransformStamped

    m = TransformStamped(header=make_header(stamp_ns, parent), child_frame_id=child)
    m.transform.translation.x, m.transform.translation.y = float(x), float(y)
    m.transform.rotation = yaw_to_quaternion(float(yaw))
    return m


def encode_ego_transform(stamp_ns: int, ego: np.ndarray):
    """map -> ego_vehicle at the ego's pose (x, y, yaw)."""
    sch = schema(_TF)
    return _transform(stamp_ns, sch.frame, sch.child_frame, ego[EGO["x"]], ego[EGO["y"]], ego[EGO["yaw"]])


def encode_sensor_transform(stamp_ns: int, mount_x_m: float = 0.0):
    """ego_vehicle -> sim_camera: the sensor rig's mount point, looking along the heading."""
    sch = schema(_TF_STATIC)
    return _transform(stamp_ns, sch.frame, sch.child_frame, mount_x_m, 0.0, 0.0)


def decode_transform(msg, topic: str = _TF) -> np.ndarray:
    """(3,) [x, y, yaw] of a TransformStamped on `topic`, frames checked."""
    from geometry_msgs.msg import TransformStamped

    from .primitives import quaternion_to_yaw

    sch = schema(topic)
    if not isinstance(msg, TransformStamped):
        raise CodecError(topic, "type", f"expected geometry_msgs/TransformStamped, got {type(msg).__name__}")
    check_frame(sch, msg.header)
    if msg.child_frame_id != sch.child_frame:
        raise CodecError(topic, "frame", f"child_frame_id {msg.child_frame_id!r}, expected {sch.child_frame!r}")
    t = msg.transform
    return np.array([t.translation.x, t.translation.y, quaternion_to_yaw(t.rotation)])
