"""The named-values topics: one record of named float64 values as a sensor_msgs/JointState
(`name` = the schema's field names, `position` = the values, velocity / effort empty), so that
`ros2 topic echo` prints the numbers under their names. float64 end to end: the decoded values
are bit-identical to the encoded ones. Used for the one-record streams (/control/command,
/risk/assessment, /sim/ego/state, /sim/status); arrays of records stay PointCloud2 (records.py).

Encoding with cdr=True patches the stamp and the values into the topic's serialized template
(rclpy's own serialisation of the message, made once; a test checks equality with
serialize_message), decoding reads rclpy's JointState."""
from __future__ import annotations

import struct
from functools import lru_cache

import numpy as np

from .primitives import NS_PER_S, make_header
from .schema import CodecError, TopicSchema, check_frame

_MARK = 0.123456789012345678   # distinct from anything a header or a name serialises to


@lru_cache(maxsize=None)
def _template(topic: str, names: tuple, frame: str):
    """(serialized bytes with stamp 0 and zero values, byte offset of the values)."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    m = JointState(header=make_header(0, frame), name=list(names))
    marks = np.array([_MARK * (i + 1) for i in range(len(names))], dtype=np.float64)
    m.position = marks.tolist()
    b = serialize_message(m)
    off = b.find(marks.tobytes())
    if b[:4] != b"\x00\x01\x00\x00" or off < 0:
        raise RuntimeError(f"{topic}: unexpected JointState serialisation (not little-endian CDR)")
    buf = bytearray(b)
    buf[off:off + marks.nbytes] = bytes(marks.nbytes)
    return bytes(buf), off


def encode_named(sch: TopicSchema, stamp_ns: int, values, cdr: bool = False):
    """values: (n_fields,) or (1, n_fields) float64 in schema field order. A JointState, or with
    cdr=True its serialized bytes (publish(bytes))."""
    v = np.ascontiguousarray(values, dtype=np.float64).reshape(-1)
    if v.shape[0] != len(sch.names):
        raise ValueError(f"{sch.topic}: {len(sch.names)} values expected, got {v.shape[0]}")
    if cdr:
        tpl, off = _template(sch.topic, sch.names, sch.frame or "")
        buf = bytearray(tpl)
        ns = int(stamp_ns)
        struct.pack_into("<iI", buf, 4, ns // NS_PER_S, ns % NS_PER_S)
        buf[off:off + v.nbytes] = v.tobytes()
        return bytes(buf)
    from sensor_msgs.msg import JointState

    m = JointState(header=make_header(stamp_ns, sch.frame), name=list(sch.names))
    m.position = v
    return m


def decode_named(sch: TopicSchema, msg) -> np.ndarray:
    """Validate a JointState against its schema. Returns (1, n_fields) float64 (decode_records'
    shape for a one-record topic). Raises CodecError."""
    from sensor_msgs.msg import JointState

    t = sch.topic
    if isinstance(msg, (bytes, memoryview)):
        from rclpy.serialization import deserialize_message

        msg = deserialize_message(bytes(msg), JointState)
    if not isinstance(msg, JointState):
        raise CodecError(t, "type", f"expected sensor_msgs/JointState, got {type(msg).__name__}")
    check_frame(sch, msg.header)
    if tuple(msg.name) != sch.names:
        raise CodecError(t, "layout", f"names {list(msg.name)} != {list(sch.names)}")
    if len(msg.position) != len(sch.names):
        raise CodecError(t, "layout", f"{len(msg.position)} positions for {len(sch.names)} names")
    if len(msg.velocity) or len(msg.effort):
        raise CodecError(t, "layout", "velocity and effort must be empty")
    a = np.array(msg.position, dtype=np.float64).reshape(1, len(sch.names))
    from .records import _validate_table

    _validate_table(sch, a)
    return a
