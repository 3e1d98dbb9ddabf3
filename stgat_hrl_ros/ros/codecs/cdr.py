"""sensor_msgs/PointCloud2 straight from and to its serialized (CDR) bytes, for the records
topics: what the nodes' raw subscriptions take and their publishers send. Written by hand because
nothing maintained reads a CDR sequence into a numpy view; any other encapsulation than
little-endian plain CDR falls back to rclpy's deserializer (the tests check both directions
against rclpy's serialisation)."""
from __future__ import annotations

import struct
from typing import NamedTuple, Tuple

from .primitives import NS_PER_S
from .schema import CodecError, TopicSchema


class CdrStamp(NamedTuple):
    sec: int
    nanosec: int


class CdrHeader(NamedTuple):
    stamp: CdrStamp
    frame_id: str


class CdrField(NamedTuple):
    name: str
    offset: int
    datatype: int
    count: int


class CdrCloud(NamedTuple):
    """A sensor_msgs/PointCloud2 read straight from its serialized (CDR) bytes, as a raw
    subscription takes it: the attributes decode_records and header_ns read, `data` a memoryview
    into the bytes. Why by hand: rclpy's deserialisation builds a Python message (one object per
    PointField): 39 us for a 20-vehicle /sim/objects cloud here against 4 us for this reader, on
    every frame of every stage (nothing maintained reads a CDR sequence into a numpy view)."""
    header: CdrHeader
    height: int
    width: int
    fields: Tuple[CdrField, ...]
    is_bigendian: bool
    point_step: int
    row_step: int
    data: memoryview
    is_dense: bool


_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")          # stamp.sec, stamp.nanosec
_STAMP_LEN = struct.Struct("<iII")     # stamp, then len(frame_id) + 1
_U32X2 = struct.Struct("<II")
_U32X3 = struct.Struct("<III")
_FIELD_TAIL = struct.Struct("<IB")     # offset, datatype (count follows 4-aligned)
_CDR_LE = b"\x00\x01"                 # encapsulation: plain CDR, little endian (what Fast DDS writes)


def _cdr_string(buf, pos: int) -> Tuple[str, int]:
    pos += -pos % 4
    (n,) = _U32.unpack_from(buf, pos)
    if n == 0 or pos + 4 + n > len(buf) or buf[pos + 3 + n] != 0:
        raise ValueError(f"bad string at byte {pos}")
    return bytes(buf[pos + 4:pos + 3 + n]).decode("utf-8"), pos + 4 + n


def _cdr_fields(sch: TopicSchema, buf, pos: int) -> Tuple[Tuple[CdrField, ...], int]:
    """The PointField sequence starting at pos (its length word, always 4-aligned). When it is
    byte for byte the schema's own sequence (what cloud_to_cdr writes) it is not parsed."""
    _, expected, fields = _cdr_layout(sch)
    if buf[pos:pos + len(expected)] == expected:
        return fields, pos + len(expected)
    (n,) = _U32.unpack_from(buf, pos)
    if n > 65535:
        raise ValueError(f"{n} fields")
    p, out = pos + 4, []
    for _ in range(n):
        name, p = _cdr_string(buf, p)
        p += -p % 4
        offset, datatype = _FIELD_TAIL.unpack_from(buf, p)
        p += 5
        p += -p % 4
        (count,) = _U32.unpack_from(buf, p)
        p += 4
        out.append(CdrField(name, offset, datatype, count))
    return tuple(out), p


def _cdr_layout(sch: TopicSchema) -> Tuple[bytes, bytes, Tuple[CdrField, ...]]:
    """The constant parts of this schema's serialized clouds: frame_id (at body offset 8, so its
    padding is fixed), the PointField sequence (always 4-aligned after height and width) and
    that sequence as CdrFields."""
    cached = getattr(sch, "_cdr_layout", None)
    if cached is None:
        def string(x: str) -> bytes:
            b = x.encode("utf-8") + b"\x00"
            return _U32.pack(len(b)) + b + b"\x00" * (-len(b) % 4)

        frame = string(sch.frame or "")
        fields = [_U32.pack(len(sch.point_fields))]
        for name, offset, datatype, count in sch.point_fields:
            fields += [string(name), _FIELD_TAIL.pack(offset, datatype), b"\x00" * 3, _U32.pack(count)]
        cached = sch._cdr_layout = (frame, b"".join(fields), tuple(CdrField(*f) for f in sch.point_fields))
    return cached


def cloud_to_cdr(sch: TopicSchema, stamp_ns: int, data: bytes, height: int, width: int) -> bytes:
    """The serialized PointCloud2 of encode_records: little-endian plain CDR, what rclpy's
    serialize_message writes for that message except the padding bytes (Fast DDS leaves those
    unset; ours are zero). The tests deserialize it with rclpy and compare the messages."""
    frame, fields, _ = _cdr_layout(sch)
    ns = int(stamp_ns)
    return b"".join((_CDR_LE, b"\x00\x00", _STAMP.pack(ns // NS_PER_S, ns % NS_PER_S), frame,
                     _U32X2.pack(height, width), fields, b"\x00\x00\x00\x00",
                     _U32X3.pack(sch.point_step, sch.point_step * width, len(data)), data, b"\x01"))


def cloud_from_cdr(sch: TopicSchema, buf):
    """Serialized sensor_msgs/PointCloud2 -> CdrCloud (little-endian plain CDR, what Fast DDS writes
    on a little-endian machine), or the rclpy message for any other encapsulation.
    Raises CodecError(kind='layout') on bytes that are not a PointCloud2."""
    try:
        if buf[:2] != _CDR_LE:
            from rclpy.serialization import deserialize_message
            from sensor_msgs.msg import PointCloud2

            return deserialize_message(bytes(buf), PointCloud2)
        # offsets count from the end of the 4-byte encapsulation header (CDR alignment origin)
        body = memoryview(buf)[4:]
        sec, nsec, n = _STAMP_LEN.unpack_from(body, 0)
        if n == 0 or 12 + n > len(body) or body[11 + n] != 0:
            raise ValueError("bad frame_id")
        frame_id = bytes(body[12:11 + n]).decode("utf-8")
        p = 12 + n
        p += -p % 4
        height, width = _U32X2.unpack_from(body, p)
        fields, p = _cdr_fields(sch, body, p + 8)
        is_bigendian = body[p]
        p += 1
        p += -p % 4
        point_step, row_step, ndata = _U32X3.unpack_from(body, p)
        p += 12
        if p + ndata + 1 > len(body):
            raise ValueError(f"data of {ndata} bytes runs past the end ({len(body)} bytes)")
        data = body[p:p + ndata]
        is_dense = body[p + ndata]
    except (ValueError, IndexError, struct.error, UnicodeDecodeError, RuntimeError) as e:
        # RuntimeError: rclpy's RMWError from the fallback deserialisation
        raise CodecError(sch.topic, "layout", f"not a serialized sensor_msgs/PointCloud2 ({e})") from None
    return CdrCloud(CdrHeader(CdrStamp(sec, nsec), frame_id), height, width, fields, bool(is_bigendian),
                    point_step, row_step, data, bool(is_dense))
