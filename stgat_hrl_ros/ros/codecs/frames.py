"""The coordinate frames: map -> ego_vehicle every frame and ego_vehicle -> sim_camera, the sensor
mount (latched), as geometry_msgs/TransformStamped on /sim/tf and /sim/tf_static; the same
transforms on the standard /tf and /tf_static (tf2_msgs/TFMessage) wherever that type is
installed; and the sensor_msgs/CameraInfo beside /sim/camera/image.

Why both: tf2_msgs has no PyPI wheel, so a PyPI-only install cannot publish a TFMessage (rclpy
needs the type's compiled type support). A ROS installation has it (`/opt/ros/jazzy`, any
workspace that `ros2 run`s this package): there the bridge publishes /tf and /tf_static too
(`publish_tf:=auto`, the default), under the node's namespace like every topic (`tf`, `tf_static`:
/car1/tf in a namespaced stack, tf2's multi-robot convention), with tf2_ros's QoS (dynamic: reliable,
keep last 100; static: reliable, transient local, keep last 1). The /sim/* pair stays on every
install; the bag recorder (ros/bag.py) writes them as /tf and /tf_static TFMessages, which RViz,
Foxglove and `ros2 bag play` read as TF.
"""
from __future__ import annotations

import numpy as np

from ...core.types import EGO
from .primitives import make_header, yaw_to_quaternion
from .schema import CodecError, check_frame, schema

_TF = "/sim/tf"
_TF_STATIC = "/sim/tf_static"
TF_TOPICS = {_TF: "/tf", _TF_STATIC: "/tf_static"}   # the standard topic of each /sim/ transform
TF_MODES = ("auto", "always", "never")   # not on/off: YAML (ros-args) reads those as booleans


def tf_message_class():
    """tf2_msgs/TFMessage, or None where that package is not installed (a PyPI-only install)."""
    try:
        from tf2_msgs.msg import TFMessage
    except ImportError:
        return None
    return TFMessage


def tf_qos(topic: str):
    """tf2_ros's broadcaster QoS for /tf (keep last 100) and /tf_static (transient local, depth 1)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    static = topic == TF_TOPICS[_TF_STATIC]
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1 if static else 100,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if static else DurabilityPolicy.VOLATILE)


def resolve_tf_mode(mode: str):
    """The TFMessage class to publish /tf with under `publish_tf` mode, or None (not published).
    ValueError for "always" where tf2_msgs is missing, naming what to install."""
    if mode not in TF_MODES:
        raise ValueError(f"publish_tf must be one of {', '.join(TF_MODES)}, got {mode!r}")
    if mode == "never":
        return None
    cls = tf_message_class()
    if cls is None and mode == "always":
        raise ValueError("publish_tf is 'always' but tf2_msgs is not installed (no PyPI wheel: source a ROS 2 "
                         "Jazzy installation, e.g. /opt/ros/jazzy/setup.bash, or use publish_tf:=auto)")
    return cls


def encode_tf_message(cls, *transforms):
    """A tf2_msgs/TFMessage (`cls`) holding these TransformStamped."""
    return cls(transforms=list(transforms))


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
