"""The one place where ROS messages and the stack's numpy data meet.

Every topic's type, frame, field layout, units, rate and QoS live in ``msg_schemas/<topic>.yaml``
(installed to ``share/stgat_hrl_ros/msg_schemas``). This module loads those files and derives the
PointCloud2 field tables, numpy dtypes, validation rules and QoS profiles from them, so a schema
change is a code change and the two cannot drift apart.

Record topics (PointCloud2 with named float fields) encode with one ``ndarray.tobytes()`` and
decode with one ``np.frombuffer`` view; float64 end to end, so a decoded array is bit-identical
to the one that was encoded (the node graph reproduces the in-process run exactly).

Decoding validates and raises `CodecError` (kind: type | layout | frame | nonfinite | range |
value) naming the topic, the field and what is wrong; nodes count rejects, report them on
``/diagnostics`` and keep running.

Time: every data message is stamped with the run-global stamp of the frame it derives from
(integer nanoseconds, monotonic over the episodes of one bridge run, see ``clock.yaml``). Exact
episode-local float times travel as float64 fields (``t`` of /sim/ego/state and /perception/graph,
``t0`` of the plan), because a float -> nanoseconds -> float round trip is not exact.
"""
from __future__ import annotations

import importlib
import math
import os
import struct
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Dict, Iterable, List, NamedTuple, Optional, Tuple

import numpy as np
import yaml

from ..core.types import CMD_FIELDS, EGO_FIELDS, OBJ_FIELDS, OUTCOMES, ConflictZone, Route

PACKAGE = "stgat_hrl_ros"
NS_PER_S = 1_000_000_000


# ============================================================================ errors
class CodecError(ValueError):
    """A message that does not match its schema. kind: type | layout | frame | nonfinite | range | value."""

    KINDS = ("type", "layout", "frame", "nonfinite", "range", "value")

    def __init__(self, topic: str, kind: str, detail: str):
        self.topic, self.kind, self.detail = topic, kind, detail
        super().__init__(f"{topic}: {kind}: {detail}")


# ============================================================================ schemas
_DTYPES = {  # schema dtype -> (PointField datatype, numpy dtype)
    "int8": (1, "i1"), "uint8": (2, "u1"), "int16": (3, "<i2"), "uint16": (4, "<u2"),
    "int32": (5, "<i4"), "uint32": (6, "<u4"), "float32": (7, "<f4"), "float64": (8, "<f8"),
}


@dataclass(frozen=True)
class FieldSpec:
    name: str
    dtype: str
    unit: str
    doc: str = ""
    integer: bool = False
    allow_inf: bool = False
    nullable: bool = False   # the whole column may be NaN (= field absent, decoded as None)
    lo: float = -math.inf
    hi: float = math.inf


@dataclass(frozen=True)
class QoSSpec:
    history: str
    depth: int
    reliability: str
    durability: str


class TopicSchema:
    """One msg_schemas/*.yaml file, with everything derived from it for records topics."""

    def __init__(self, raw: dict, path: Path):
        self.raw, self.path = raw, path
        self.topic: str = raw["topic"]
        self.type: str = raw["type"]
        self.encoding: str = raw["encoding"]
        self.frame: Optional[str] = raw.get("frame")
        self.child_frame: Optional[str] = raw.get("child_frame")
        rate = raw.get("rate") or {}
        self.rate_hz_sim: Optional[float] = rate.get("hz_sim")
        self.rate_hz_wall: Optional[float] = rate.get("hz_wall")
        self.per_episode: bool = bool(rate.get("per_episode", False))
        q = raw["qos"]
        self.qos = QoSSpec(q.get("history", "keep_last"), int(q["depth"]), q["reliability"], q["durability"])
        self.fields: Tuple[FieldSpec, ...] = tuple(
            FieldSpec(name=f["name"], dtype=f["dtype"], unit=str(f.get("unit", "")), doc=str(f.get("doc", "")),
                      integer=bool(f.get("integer", False)), allow_inf=bool(f.get("allow_inf", False)),
                      nullable=bool(f.get("nullable", False)),
                      lo=float(f.get("range", [-math.inf, math.inf])[0]),
                      hi=float(f.get("range", [-math.inf, math.inf])[1]))
            for f in raw.get("fields", []))
        self.names: Tuple[str, ...] = tuple(f.name for f in self.fields)
        self.col: Dict[str, int] = {n: i for i, n in enumerate(self.names)}
        if self.encoding == "records":
            self._init_records()

    # ---- records (PointCloud2) -------------------------------------------------------------------
    def _init_records(self) -> None:
        for f in self.fields:
            if f.dtype not in _DTYPES:
                raise ValueError(f"{self.path}: field {f.name}: dtype {f.dtype!r} is not a PointField type")
        self.np_dtype = np.dtype([(f.name, _DTYPES[f.dtype][1]) for f in self.fields])
        offsets = [self.np_dtype.fields[f.name][1] for f in self.fields]
        self.point_fields: Tuple[Tuple[str, int, int, int], ...] = tuple(
            (f.name, off, _DTYPES[f.dtype][0], 1) for f, off in zip(self.fields, offsets))
        self.point_step = self.np_dtype.itemsize
        self.all_f64 = all(f.dtype == "float64" for f in self.fields)
        fl = [f for f in self.fields if f.dtype.startswith("float")]
        self._float_idx = np.array([self.col[f.name] for f in fl], dtype=np.intp)
        self._finite_idx = np.array([self.col[f.name] for f in fl if not (f.allow_inf or f.nullable)],
                                    dtype=np.intp)
        self._nullable_idx = np.array([self.col[f.name] for f in fl if f.nullable], dtype=np.intp)
        self._nan_ok = np.zeros(len(self.fields), dtype=bool)
        self._nan_ok[self._nullable_idx] = True
        self._lo = np.array([f.lo for f in self.fields])
        self._hi = np.array([f.hi for f in self.fields])
        self._has_range = bool(np.any(np.isfinite(self._lo)) or np.any(np.isfinite(self._hi)))
        self._int_idx = np.array([self.col[f.name] for f in self.fields if f.integer], dtype=np.intp)
        # every field float and finite-only (no allow_inf / nullable): _validate_table's fast path applies
        self._plain = len(self._finite_idx) == len(self.fields)

    def from_cdr(self, buf):
        """cloud_from_cdr(self, buf)."""
        return cloud_from_cdr(self, buf)

    def pointfield_msgs(self):
        """The PointField list of this layout, built once and shared by every encoded message
        (message construction dominates encode time otherwise). Treat as read-only."""
        cached = getattr(self, "_pf_cache", None)
        if cached is None:
            from sensor_msgs.msg import PointField

            cached = self._pf_cache = [PointField(name=n, offset=o, datatype=d, count=c)
                                       for n, o, d, c in self.point_fields]
        return cached

    # ---- QoS / type --------------------------------------------------------------------------
    def qos_profile(self):
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST if self.qos.history == "keep_last" else HistoryPolicy.KEEP_ALL,
            depth=self.qos.depth,
            reliability=(ReliabilityPolicy.RELIABLE if self.qos.reliability == "reliable"
                         else ReliabilityPolicy.BEST_EFFORT),
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if self.qos.durability == "transient_local"
                        else DurabilityPolicy.VOLATILE))

    def msg_class(self):
        pkg, _, name = self.type.split("/")
        return getattr(importlib.import_module(f"{pkg}.msg"), name)

    def __repr__(self) -> str:
        return f"TopicSchema({self.topic!r}, {self.type})"


def schema_dir() -> Path:
    """msg_schemas/ of the installed package (ament index) when present, else of this source tree."""
    env = os.environ.get("STGAT_HRL_SCHEMA_DIR")
    if env:
        return Path(env)
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

        try:
            p = Path(get_package_share_directory(PACKAGE)) / "msg_schemas"
            if p.is_dir() and any(p.glob("*.yaml")):
                return p
        except (PackageNotFoundError, LookupError, ValueError, KeyError, OSError):
            pass
    except ImportError:  # pragma: no cover - ament_index_python ships with rclpy
        pass
    return Path(__file__).resolve().parents[2] / "msg_schemas"


@lru_cache(maxsize=None)
def load_schemas(directory: Optional[str] = None) -> Dict[str, TopicSchema]:
    d = Path(directory) if directory else schema_dir()
    out: Dict[str, TopicSchema] = {}
    for p in sorted(d.glob("*.yaml")):
        with open(p) as fh:
            raw = yaml.safe_load(fh)
        s = TopicSchema(raw, p)
        if s.topic in out:
            raise ValueError(f"topic {s.topic} described twice ({out[s.topic].path}, {p})")
        out[s.topic] = s
    if not out:
        raise FileNotFoundError(f"no msg_schemas/*.yaml found in {d}")
    return out


def schema(topic: str) -> TopicSchema:
    try:
        return load_schemas()[topic]
    except KeyError:
        raise KeyError(f"no schema for topic {topic!r} in {schema_dir()}") from None


# ============================================================================ time
def ns_to_stamp(ns: int):
    from builtin_interfaces.msg import Time

    ns = int(ns)
    return Time(sec=ns // NS_PER_S, nanosec=ns % NS_PER_S)


def stamp_to_ns(stamp) -> int:
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def seconds_to_ns(s: float) -> int:
    return int(round(float(s) * NS_PER_S))


def _header(stamp_ns: int, frame: Optional[str]):
    from std_msgs.msg import Header

    return Header(stamp=ns_to_stamp(stamp_ns), frame_id=frame or "")


# ============================================================================ records (PointCloud2)
def encode_records(sch: TopicSchema, stamp_ns: int, table: np.ndarray, height: int = 1,
                   width: Optional[int] = None, cdr: bool = False):
    """table: (height * width, n_fields) float array in schema field order (all-float64 schemas),
    or a structured array with dtype sch.np_dtype. Returns a PointCloud2, or with cdr=True its
    serialized bytes (what rclpy's serialize_message gives, ~10 times faster; publish(bytes))."""
    from sensor_msgs.msg import PointCloud2

    if table.dtype.names is None:
        if not sch.all_f64:
            arr = np.empty(table.shape[0], dtype=sch.np_dtype)
            for i, n in enumerate(sch.names):
                arr[n] = table[:, i]
            table = arr
        else:
            table = np.ascontiguousarray(table, dtype=np.float64)
            if table.ndim != 2 or table.shape[1] != len(sch.names):
                raise ValueError(f"{sch.topic}: table must be (n, {len(sch.names)}), got {table.shape}")
    n = table.shape[0]
    if width is None:
        width = n // height if height else 0
    if height * width != n:
        raise ValueError(f"{sch.topic}: {n} records do not fill {height} x {width}")
    if cdr:
        return cloud_to_cdr(sch, stamp_ns, table.tobytes(), int(height), int(width))
    msg = PointCloud2()
    msg.header = _header(stamp_ns, sch.frame)
    msg.height, msg.width = int(height), int(width)
    msg.fields = sch.pointfield_msgs()
    msg.is_bigendian = False
    msg.point_step = sch.point_step
    msg.row_step = sch.point_step * int(width)
    msg.is_dense = True
    msg.data = table.tobytes()
    return msg


# ---------------------------------------------------------------------------- records from CDR bytes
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


@lru_cache(maxsize=None)
def as_cdr(encode):
    """encode(stamp_ns, value, cdr=True): a records encoder that returns the serialized bytes
    (what the nodes publish; one cached object per encoder)."""
    def run(stamp_ns: int, value):
        return encode(stamp_ns, value, cdr=True)
    run.__name__ = f"{encode.__name__}_cdr"
    return run


def takes_raw(sch: TopicSchema) -> bool:
    """Subscribers of this topic take serialized bytes and read them with cloud_from_cdr."""
    return sch.encoding == "records" and sch.type == "sensor_msgs/msg/PointCloud2"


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


def check_frame(sch: TopicSchema, header) -> None:
    if sch.frame is not None and header.frame_id != sch.frame:
        raise CodecError(sch.topic, "frame", f"header.frame_id {header.frame_id!r}, expected {sch.frame!r}")


def decode_records(sch: TopicSchema, msg, height: Optional[int] = None, width: Optional[int] = None) -> np.ndarray:
    """Validate a PointCloud2 against its schema. Returns (height*width, n_fields) float64 for
    all-float64 schemas, else a structured array. Raises CodecError."""
    from sensor_msgs.msg import PointCloud2

    t = sch.topic
    if isinstance(msg, (bytes, memoryview)):
        msg = cloud_from_cdr(sch, msg)
    if isinstance(msg, CdrCloud):
        got = msg.fields          # CdrField tuples compare equal to plain tuples
    elif isinstance(msg, PointCloud2):
        got = tuple((f.name, f.offset, f.datatype, f.count) for f in msg.fields)
    else:
        raise CodecError(t, "type", f"expected sensor_msgs/PointCloud2, got {type(msg).__name__}")
    check_frame(sch, msg.header)
    if got != sch.point_fields:
        want = [p[0] for p in sch.point_fields]
        have = [g[0] for g in got]
        detail = (f"fields {have} != {want}" if have != want
                  else f"field offsets/datatypes/counts {got} != {sch.point_fields}")
        raise CodecError(t, "layout", detail)
    if msg.is_bigendian:
        raise CodecError(t, "layout", "is_bigendian must be false")
    if msg.point_step != sch.point_step:
        raise CodecError(t, "layout", f"point_step {msg.point_step} != {sch.point_step}")
    h, w = int(msg.height), int(msg.width)
    if msg.row_step != sch.point_step * w:
        raise CodecError(t, "layout", f"row_step {msg.row_step} != point_step * width = {sch.point_step * w}")
    if len(msg.data) != msg.row_step * h:
        raise CodecError(t, "layout", f"data has {len(msg.data)} bytes, expected row_step * height = {msg.row_step * h}")
    if height is not None and h != height:
        raise CodecError(t, "layout", f"height {h}, expected {height}")
    if width is not None and w != width:
        raise CodecError(t, "layout", f"width {w}, expected {width}")
    if sch.all_f64:
        a = np.frombuffer(msg.data, dtype=np.float64).reshape(h * w, len(sch.names))
        _validate_table(sch, a)
        return a.copy()
    s = np.frombuffer(msg.data, dtype=sch.np_dtype).copy()
    if s.size:
        _validate_table(sch, np.stack([s[n].astype(np.float64) for n in sch.names], axis=1))
    return s


def _validate_table(sch: TopicSchema, a: np.ndarray) -> None:
    """a: (n, n_fields) float64 in schema order. Finite (NaN never, inf only where allow_inf),
    inside [lo, hi], integral where integer."""
    if a.size == 0:
        return
    if sch._plain and np.isfinite(a).all() and (a >= sch._lo).all() and (a <= sch._hi).all():
        # the common case in a few whole-array passes; anything wrong is located below
        ii = sch._int_idx
        if not len(ii):
            return
        v = a[:, ii]
        if (v == np.rint(v)).all():
            return
    fin = sch._finite_idx
    if len(fin) and not np.isfinite(a[:, fin]).all():
        bad = ~np.isfinite(a[:, fin])
        r, c = np.argwhere(bad)[0]
        raise CodecError(sch.topic, "nonfinite", f"field {sch.names[fin[c]]!r} = {a[r, fin[c]]} at point {r}")
    nan = np.isnan(a)
    if nan.any():  # allow_inf fields may not be NaN; nullable ones only as a whole column
        bad = nan & ~sch._nan_ok
        if bad.any():
            r, c = np.argwhere(bad)[0]
            raise CodecError(sch.topic, "nonfinite", f"field {sch.names[c]!r} = nan at point {r}")
        for c in sch._nullable_idx:
            col = a[:, c]
            if np.isnan(col).any() and not np.isnan(col).all():
                raise CodecError(sch.topic, "nonfinite", f"field {sch.names[c]!r}: NaN (absent) in some points only")
            if np.isinf(col).any():
                raise CodecError(sch.topic, "nonfinite", f"field {sch.names[c]!r} is infinite")
        a = np.where(nan, 0.0, a)  # range / integer checks below see absent columns as 0
    if sch._has_range:
        bad = (a < sch._lo) | (a > sch._hi)
        if bad.any():
            r, c = np.argwhere(bad)[0]
            raise CodecError(sch.topic, "range", f"field {sch.names[c]!r} = {a[r, c]} at point {r} outside "
                                                 f"[{sch._lo[c]}, {sch._hi[c]}]")
    ii = sch._int_idx
    if len(ii):
        v = a[:, ii]
        bad = v != np.rint(v)
        if bad.any():
            r, c = np.argwhere(bad)[0]
            raise CodecError(sch.topic, "value", f"field {sch.names[ii[c]]!r} = {v[r, c]} at point {r} is not an integer")


def header_ns(msg) -> int:
    return stamp_to_ns(msg.header.stamp)


# ============================================================================ /clock
def encode_clock(stamp_ns: int):
    from rosgraph_msgs.msg import Clock

    return Clock(clock=ns_to_stamp(stamp_ns))


# ============================================================================ /sim/ego/state
class EgoState(NamedTuple):
    stamp_ns: int
    t: float            # [s] episode-local
    frame: int
    episode: int
    ego: np.ndarray     # (len(EGO_FIELDS),) float64


_EGO_STATE = "/sim/ego/state"


def encode_ego_state(stamp_ns: int, t: float, frame: int, episode: int, ego: np.ndarray, cdr: bool = False):
    sch = schema(_EGO_STATE)
    row = np.empty((1, len(sch.names)))
    row[0, 0], row[0, 1], row[0, 2] = t, frame, episode
    row[0, 3:] = ego
    return encode_records(sch, stamp_ns, row, cdr=cdr)


def decode_ego_state(msg) -> EgoState:
    sch = schema(_EGO_STATE)
    a = decode_records(sch, msg, height=1, width=1)[0]
    return EgoState(header_ns(msg), float(a[0]), int(a[1]), int(a[2]), a[3:].copy())


# ============================================================================ /sim/objects
_OBJECTS = "/sim/objects"


def encode_objects(stamp_ns: int, objects: np.ndarray, cdr: bool = False):
    obj = np.asarray(objects, dtype=np.float64).reshape(-1, len(OBJ_FIELDS))
    return encode_records(schema(_OBJECTS), stamp_ns, obj, height=1, width=obj.shape[0], cdr=cdr)


def decode_objects(msg) -> np.ndarray:
    """(N, len(OBJ_FIELDS)) float64, rows sorted by id (checked)."""
    sch = schema(_OBJECTS)
    a = decode_records(sch, msg, height=1)
    if len(a) > 1 and (a[1:, 0] <= a[:-1, 0]).any():
        raise CodecError(sch.topic, "value", "ids must be strictly ascending")
    return a


# ============================================================================ /sim/ego/odometry
def yaw_to_quaternion(yaw: float):
    from geometry_msgs.msg import Quaternion

    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))


def quaternion_to_yaw(q) -> float:
    return 2.0 * math.atan2(q.z, q.w)


def encode_odometry(stamp_ns: int, ego: np.ndarray):
    from nav_msgs.msg import Odometry

    from ..core.types import EGO

    sch = schema("/sim/ego/odometry")
    m = Odometry()
    m.header = _header(stamp_ns, sch.frame)
    m.child_frame_id = sch.child_frame
    yaw = float(ego[EGO["yaw"]])
    m.pose.pose.position.x = float(ego[EGO["x"]])
    m.pose.pose.position.y = float(ego[EGO["y"]])
    m.pose.pose.orientation = yaw_to_quaternion(yaw)
    c, s = math.cos(yaw), math.sin(yaw)
    vx, vy = float(ego[EGO["vx"]]), float(ego[EGO["vy"]])
    m.twist.twist.linear.x = c * vx + s * vy
    m.twist.twist.linear.y = -s * vx + c * vy
    m.twist.twist.angular.z = float(ego[EGO["yaw_rate"]])
    return m


def decode_odometry(msg) -> np.ndarray:
    """(6,) [x, y, yaw, v_forward, v_left, yaw_rate] (tools; the stack reads /sim/ego/state)."""
    from nav_msgs.msg import Odometry

    sch = schema("/sim/ego/odometry")
    if not isinstance(msg, Odometry):
        raise CodecError(sch.topic, "type", f"expected nav_msgs/Odometry, got {type(msg).__name__}")
    check_frame(sch, msg.header)
    if msg.child_frame_id != sch.child_frame:
        raise CodecError(sch.topic, "frame", f"child_frame_id {msg.child_frame_id!r}, expected {sch.child_frame!r}")
    p, tw = msg.pose.pose, msg.twist.twist
    v = np.array([p.position.x, p.position.y, quaternion_to_yaw(p.orientation), tw.linear.x, tw.linear.y,
                  tw.angular.z])
    if not np.isfinite(v).all():
        raise CodecError(sch.topic, "nonfinite", f"pose/twist {v.tolist()}")
    return v


# ============================================================================ /sim/ego/route + route_info
def _yaws_of_polyline(xy: np.ndarray) -> np.ndarray:
    if len(xy) < 2:
        return np.zeros(len(xy))
    seg = np.diff(xy, axis=0)
    yaw = np.arctan2(seg[:, 1], seg[:, 0])
    return np.concatenate([yaw, yaw[-1:]])


def _poses(stamp_ns_list: Iterable[int], xy: np.ndarray, yaw: np.ndarray, frame: str):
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


def _kv(key: str, value) -> "object":
    from diagnostic_msgs.msg import KeyValue

    if isinstance(value, (bool, np.bool_)):
        value = int(value)
    if isinstance(value, (float, np.floating)):
        return KeyValue(key=key, value=repr(float(value)))
    return KeyValue(key=key, value=str(value))


_ZONE_KINDS = ("merge", "cross", "diverge")


def encode_route(stamp_ns: int, route: Route, episode: int, seed: int):
    """-> (nav_msgs/Path for /sim/ego/route, DiagnosticArray for /sim/ego/route_info)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from nav_msgs.msg import Path

    sp, si = schema("/sim/ego/route"), schema("/sim/ego/route_info")
    xy = np.asarray(route.centerline, dtype=np.float64)
    path = Path(header=_header(stamp_ns, sp.frame))
    path.poses = _poses([stamp_ns] * len(xy), xy, _yaws_of_polyline(xy), sp.frame)
    info = DiagnosticArray(header=_header(stamp_ns, si.frame))
    head = DiagnosticStatus(name="route", hardware_id=PACKAGE, message=f"{route.entry} -> {route.exit}")
    head.values = [_kv("episode", int(episode)), _kv("seed", int(seed)), _kv("route_id", int(route.route_id)),
                   _kv("turn", int(route.turn)), _kv("lane_width", float(route.lane_width)),
                   _kv("speed_limit", float(route.speed_limit)), _kv("entry", route.entry),
                   _kv("exit", route.exit), _kv("n_points", len(xy))]
    zones = []
    for z in route.conflict_zones:
        st = DiagnosticStatus(name="conflict_zone", hardware_id=PACKAGE, message=z.kind)
        st.values = [_kv("s_start", float(z.s_start)), _kv("s_end", float(z.s_end)),
                     _kv("ego_has_priority", int(bool(z.ego_has_priority))), _kv("kind", z.kind)]
        zones.append(st)
    info.status = [head] + zones
    return path, info


def _kv_dict(topic: str, status, spec: List[dict]) -> dict:
    got = {kv.key: kv.value for kv in status.values}
    want = {v["key"]: v["dtype"] for v in spec}
    if set(got) != set(want):
        raise CodecError(topic, "layout", f"{status.name}: keys {sorted(got)} != {sorted(want)}")
    out = {}
    for k, dt in want.items():
        s = got[k]
        try:
            if dt == "float":
                v = float(s)
                if not math.isfinite(v):
                    raise CodecError(topic, "nonfinite", f"{status.name}.{k} = {s}")
            elif dt == "int":
                v = int(s)
            else:
                v = s
        except ValueError:
            raise CodecError(topic, "value", f"{status.name}.{k} = {s!r} is not a {dt}") from None
        out[k] = v
    return out


class RouteMsg(NamedTuple):
    stamp_ns: int
    episode: int
    seed: int
    route: Route


def decode_route_info(msg) -> dict:
    """Validate /sim/ego/route_info. Returns {'stamp_ns', 'head': {...}, 'zones': [ConflictZone]}."""
    from diagnostic_msgs.msg import DiagnosticArray

    si = schema("/sim/ego/route_info")
    if not isinstance(msg, DiagnosticArray):
        raise CodecError(si.topic, "type", f"expected diagnostic_msgs/DiagnosticArray, got {type(msg).__name__}")
    check_frame(si, msg.header)
    if not msg.status or msg.status[0].name != "route":
        raise CodecError(si.topic, "layout", "status[0] must be the 'route' record")
    head = _kv_dict(si.topic, msg.status[0], si.raw["route_status"]["values"])
    zones = []
    for st in msg.status[1:]:
        if st.name != "conflict_zone":
            raise CodecError(si.topic, "layout", f"status name {st.name!r}, expected 'conflict_zone'")
        z = _kv_dict(si.topic, st, si.raw["zone_status"]["values"])
        if z["kind"] not in _ZONE_KINDS:
            raise CodecError(si.topic, "value", f"conflict_zone.kind {z['kind']!r} not in {_ZONE_KINDS}")
        zones.append(ConflictZone(s_start=z["s_start"], s_end=z["s_end"], ego_has_priority=bool(z["ego_has_priority"]),
                                  kind=z["kind"]))
    return {"stamp_ns": header_ns(msg), "head": head, "zones": zones}


def decode_route_path(msg) -> np.ndarray:
    from nav_msgs.msg import Path

    sp = schema("/sim/ego/route")
    if not isinstance(msg, Path):
        raise CodecError(sp.topic, "type", f"expected nav_msgs/Path, got {type(msg).__name__}")
    check_frame(sp, msg.header)
    if len(msg.poses) < 2:
        raise CodecError(sp.topic, "layout", f"{len(msg.poses)} poses, a route needs >= 2")
    xy = np.array([(p.pose.position.x, p.pose.position.y) for p in msg.poses], dtype=np.float64)
    if not np.isfinite(xy).all():
        raise CodecError(sp.topic, "nonfinite", "pose position")
    return xy


def decode_route(path_msg, info_msg) -> RouteMsg:
    """Both halves of the route (same header.stamp) -> core.types.Route."""
    xy = decode_route_path(path_msg)
    info = decode_route_info(info_msg)
    head = info["head"]
    if info["stamp_ns"] != header_ns(path_msg):
        raise CodecError("/sim/ego/route_info", "value",
                         f"stamp {info['stamp_ns']} does not match /sim/ego/route stamp {header_ns(path_msg)}")
    if head["n_points"] != len(xy):
        raise CodecError("/sim/ego/route_info", "value", f"n_points {head['n_points']} != {len(xy)} route poses")
    route = Route(centerline=xy, lane_width=head["lane_width"], speed_limit=head["speed_limit"],
                  route_id=head["route_id"], turn=head["turn"], entry=head["entry"], exit=head["exit"],
                  conflict_zones=info["zones"])
    return RouteMsg(info["stamp_ns"], head["episode"], head["seed"], route)


# ============================================================================ /sim/camera/image
def encode_image(stamp_ns: int, rgb: np.ndarray):
    from sensor_msgs.msg import Image

    sch = schema("/sim/camera/image")
    rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"image must be (H, W, 3) uint8, got {rgb.shape}")
    m = Image(header=_header(stamp_ns, sch.frame), height=rgb.shape[0], width=rgb.shape[1], encoding="rgb8",
              is_bigendian=0, step=3 * rgb.shape[1])
    m.data = rgb.tobytes()
    return m


def decode_image(msg) -> np.ndarray:
    from sensor_msgs.msg import Image

    sch = schema("/sim/camera/image")
    if not isinstance(msg, Image):
        raise CodecError(sch.topic, "type", f"expected sensor_msgs/Image, got {type(msg).__name__}")
    check_frame(sch, msg.header)
    if msg.encoding != "rgb8" or msg.step != 3 * msg.width or len(msg.data) != msg.step * msg.height:
        raise CodecError(sch.topic, "layout", f"encoding {msg.encoding!r}, {msg.width}x{msg.height}, step {msg.step}, "
                                              f"{len(msg.data)} bytes (rgb8, step = 3 W expected)")
    return np.frombuffer(msg.data, dtype=np.uint8).reshape(msg.height, msg.width, 3)


# ============================================================================ /sim/status
def encode_status(stamp_ns: int, episode: int, seed: int, frame: int, sim_time: float, outcome: Optional[str],
                  episodes_done: int, episodes_total: int, sync_timeouts: int):
    code = -1 if outcome is None else OUTCOMES.index(outcome)
    row = np.array([[episode, seed, frame, sim_time, code, episodes_done, episodes_total, sync_timeouts]],
                   dtype=np.float64)
    return encode_records(schema("/sim/status"), stamp_ns, row)


def decode_status(msg) -> dict:
    sch = schema("/sim/status")
    a = decode_records(sch, msg, height=1, width=1)[0]
    d = {n: (float(v) if n == "sim_time" else int(v)) for n, v in zip(sch.names, a)}
    d["outcome"] = None if d["outcome"] < 0 else OUTCOMES[d["outcome"]]
    return d


# ============================================================================ /perception/graph
_GRAPH = "/perception/graph"


def encode_graph(stamp_ns: int, graph, cdr: bool = False) -> "object":
    sch = schema(_GRAPH)
    feats = np.asarray(graph.feats, dtype=np.float64)
    T_h, N, F = feats.shape
    if F != 10:
        raise ValueError(f"graph feats must be (T_h, N, 10), got {feats.shape}")
    tab = np.empty((T_h, N, len(sch.names)))
    tab[..., 0] = graph.t
    tab[..., 1] = np.arange(T_h)[:, None]
    tab[..., 2] = np.asarray(graph.ids, dtype=np.float64)[None, :]
    tab[..., 3] = graph.mask
    tab[..., 4:14] = feats
    tab[..., 14:16] = np.asarray(graph.sizes, dtype=np.float64)[None, :, :]
    return encode_records(sch, stamp_ns, tab.reshape(T_h * N, len(sch.names)), height=T_h, width=N, cdr=cdr)


def decode_graph(msg, T_h: Optional[int] = None):
    """-> core.features.Graph (feats float64, mask bool, ids int64, sizes float64)."""
    from ..core.perception.features import Graph

    sch = schema(_GRAPH)
    a = decode_records(sch, msg, height=T_h)
    h, w = int(msg.height), int(msg.width)
    if h < 1 or w < 1:
        raise CodecError(sch.topic, "layout", f"graph is {h} x {w}; needs >= 1 history slot and the ego node")
    a = a.reshape(h, w, len(sch.names))
    if np.any(a[..., 0] != a[0, 0, 0]):
        raise CodecError(sch.topic, "value", "field 't' differs between points")
    if np.any(a[:, :, 1] != np.arange(h)[:, None]):
        raise CodecError(sch.topic, "value", "field 't_index' is not the row index")
    ids = a[0, :, 2]
    if np.any(a[:, :, 2] != ids[None, :]) or ids[0] != -1:
        raise CodecError(sch.topic, "value", "field 'node_id' must be constant per column with column 0 = ego (-1)")
    sizes = a[0, :, 14:16]
    if np.any(a[:, :, 14:16] != sizes[None]):
        raise CodecError(sch.topic, "value", "fields 'length'/'width' must be constant per column")
    return Graph(t=float(a[0, 0, 0]), ids=ids.astype(np.int64), feats=np.ascontiguousarray(a[..., 4:14]),
                 mask=a[..., 3].astype(bool), sizes=np.ascontiguousarray(sizes))


# ============================================================================ /prediction/*
_TRAJ, _LATENT = "/prediction/trajectories", "/prediction/latent"


def encode_prediction(stamp_ns: int, pred, cdr: bool = False) -> Tuple[object, object]:
    """-> (PointCloud2 /prediction/trajectories, PointCloud2 /prediction/latent), or their bytes."""
    st, sl = schema(_TRAJ), schema(_LATENT)
    traj = np.asarray(pred.traj, dtype=np.float64)
    n = len(pred.ids)
    T_f = traj.shape[1] if traj.ndim == 3 else 0
    tab = np.empty((n, T_f, len(st.names)))
    tab[..., 0] = np.asarray(pred.ids, dtype=np.float64)[:, None]
    tab[..., 1] = np.arange(1, T_f + 1)[None, :]
    tab[..., 2:5] = traj.reshape(n, T_f, 3)
    tab[..., 5:7] = np.asarray(pred.sizes, dtype=np.float64).reshape(n, 1, 2)
    m_traj = encode_records(st, stamp_ns, tab.reshape(n * T_f, len(st.names)), height=n, width=T_f, cdr=cdr)
    lat = np.asarray(pred.latent, dtype=np.float32).reshape(-1)
    rec = np.empty(lat.shape[0], dtype=sl.np_dtype)
    rec["c"] = lat
    m_lat = encode_records(sl, stamp_ns, rec, height=1, width=lat.shape[0], cdr=cdr)
    return m_traj, m_lat


def decode_latent(msg) -> np.ndarray:
    """(D,) float32 (D = 0 allowed)."""
    sch = schema(_LATENT)
    s = decode_records(sch, msg, height=1)
    return np.ascontiguousarray(s["c"], dtype=np.float32)


def decode_prediction(traj_msg, t: float, latent: Optional[np.ndarray] = None, T_f: Optional[int] = None):
    """-> core.stack.Prediction. t: the frame's exact episode-local time (from /sim/ego/state)."""
    from ..core.prediction.stage import Prediction

    sch = schema(_TRAJ)
    a = decode_records(sch, traj_msg, width=T_f)
    n, w = int(traj_msg.height), int(traj_msg.width)
    a = a.reshape(n, w, len(sch.names))
    if n:
        ids = a[:, 0, 0]
        if np.any(a[:, :, 0] != ids[:, None]):
            raise CodecError(sch.topic, "value", "field 'agent_id' must be constant per row")
        if np.any(a[:, :, 1] != np.arange(1, w + 1)[None, :]):
            raise CodecError(sch.topic, "value", "field 'step' must be 1..T_f along each row")
        sizes = a[:, 0, 5:7]
        if np.any(a[:, :, 5:7] != sizes[:, None]):
            raise CodecError(sch.topic, "value", "fields 'length'/'width' must be constant per row")
    else:
        ids, sizes = np.zeros(0), np.zeros((0, 2))
    lat = np.zeros(0, np.float32) if latent is None else latent
    return Prediction(t=float(t), ids=ids.astype(np.int64), traj=np.ascontiguousarray(a[..., 2:5]),
                      sizes=np.ascontiguousarray(sizes), latent=lat)


def encode_markers(stamp_ns: int, pred, lifetime_s: float = 1.0):
    """MarkerArray: DELETEALL, one LINE_STRIP per agent trajectory, one CUBE per agent's current box."""
    from builtin_interfaces.msg import Duration
    from geometry_msgs.msg import Point
    from visualization_msgs.msg import Marker, MarkerArray

    sch = schema("/prediction/markers")
    hdr = _header(stamp_ns, sch.frame)
    life = Duration(sec=int(lifetime_s), nanosec=int((lifetime_s % 1) * NS_PER_S))
    out = [Marker(header=hdr, action=Marker.DELETEALL)]
    traj = np.asarray(pred.traj, dtype=np.float64)
    for i, oid in enumerate(np.asarray(pred.ids).tolist()):
        m = Marker(header=hdr, ns="prediction", id=int(oid), type=Marker.LINE_STRIP, action=Marker.ADD, lifetime=life)
        m.pose.orientation.w = 1.0
        m.scale.x = 0.3
        m.color.r, m.color.g, m.color.b, m.color.a = 1.0, 0.5, 0.0, 0.9
        m.points = [Point(x=x, y=y, z=0.1) for x, y in traj[i, :, :2].tolist()]
        out.append(m)
        if traj.shape[1]:
            b = Marker(header=hdr, ns="agents", id=int(oid), type=Marker.CUBE, action=Marker.ADD, lifetime=life)
            b.pose.position.x, b.pose.position.y = float(traj[i, 0, 0]), float(traj[i, 0, 1])
            b.pose.orientation = yaw_to_quaternion(float(traj[i, 0, 2]))
            b.scale.x, b.scale.y, b.scale.z = float(pred.sizes[i][0]), float(pred.sizes[i][1]), 1.5
            b.color.r, b.color.g, b.color.b, b.color.a = 0.2, 0.4, 1.0, 0.6
            out.append(b)
    return MarkerArray(markers=out)


# ============================================================================ /planning/*
_PLAN = "/planning/trajectory/points"


def encode_plan(stamp_ns: int, plan, cdr: bool = False):
    sch = schema(_PLAN)
    times = np.asarray(plan.times, dtype=np.float64)
    K = times.shape[0]
    tab = np.empty((K, len(sch.names)))
    tab[:, 0] = plan.t0
    tab[:, 1] = times
    tab[:, 2:4] = plan.xy
    tab[:, 4] = plan.yaw
    tab[:, 5] = plan.v
    for i, name in enumerate(("s", "d", "a"), start=6):
        val = getattr(plan, name, None)
        tab[:, i] = np.nan if val is None else val
    return encode_records(sch, stamp_ns, tab, height=1, width=K, cdr=cdr)


def decode_plan(msg):
    """-> core.trajectory.PlannedTrajectory."""
    from ..core.planning.trajectory import PlannedTrajectory

    sch = schema(_PLAN)
    a = decode_records(sch, msg, height=1)
    if len(a) < 1:
        raise CodecError(sch.topic, "layout", "a plan needs >= 1 point")
    if np.any(a[:, 0] != a[0, 0]):
        raise CodecError(sch.topic, "value", "field 't0' differs between points")
    if len(a) > 1 and np.any(np.diff(a[:, 1]) <= 0):
        raise CodecError(sch.topic, "value", "field 'time' must be strictly increasing")
    opt = {name: (None if np.isnan(a[0, i]) else a[:, i].copy()) for i, name in enumerate(("s", "d", "a"), start=6)}
    return PlannedTrajectory(t0=float(a[0, 0]), times=a[:, 1].copy(), xy=a[:, 2:4].copy(), yaw=a[:, 4].copy(),
                             v=a[:, 5].copy(), **opt)


def encode_plan_path(stamp_ns: int, t: float, plan, cache: Optional[dict] = None):
    """nav_msgs/Path with poses stamped at plan time t0 + times[k] on the run-global clock.
    t: the frame's episode-local time (stamp_ns <-> t). `cache` (a dict the caller keeps) reuses
    the pose list of a held plan, so re-publishing it costs one header update."""
    from nav_msgs.msg import Path

    sch = schema("/planning/trajectory")
    key = (id(plan), float(plan.t0))
    if cache is not None and cache.get("key") == key:
        poses = cache["poses"]
    else:
        rel = np.asarray(plan.t0 + np.asarray(plan.times, dtype=np.float64) - t)
        stamps = [stamp_ns + int(round(r * NS_PER_S)) for r in rel.tolist()]
        poses = _poses(stamps, np.asarray(plan.xy, dtype=np.float64), np.asarray(plan.yaw, dtype=np.float64), sch.frame)
        if cache is not None:
            cache["key"], cache["poses"], cache["plan"] = key, poses, plan
    return Path(header=_header(stamp_ns, sch.frame), poses=poses)


def decode_plan_path(msg) -> np.ndarray:
    """(K, 4) [stamp_s_global, x, y, yaw] (tools)."""
    from nav_msgs.msg import Path

    sch = schema("/planning/trajectory")
    if not isinstance(msg, Path):
        raise CodecError(sch.topic, "type", f"expected nav_msgs/Path, got {type(msg).__name__}")
    check_frame(sch, msg.header)
    a = np.array([(stamp_to_ns(p.header.stamp) / NS_PER_S, p.pose.position.x, p.pose.position.y,
                   quaternion_to_yaw(p.pose.orientation)) for p in msg.poses]).reshape(-1, 4)
    if not np.isfinite(a).all():
        raise CodecError(sch.topic, "nonfinite", "pose")
    return a


# ============================================================================ /risk/assessment
_RISK = "/risk/assessment"


def encode_risk(stamp_ns: int, risk, cdr: bool = False):
    sch = schema(_RISK)
    row = np.array([[getattr(risk, n) for n in sch.names]], dtype=np.float64)
    return encode_records(sch, stamp_ns, row, cdr=cdr)


def decode_risk(msg, t: float):
    """-> core.risk.RiskAssessment (per_step_cost / agent_risk empty). t: the frame's exact time."""
    from ..core.risk import RiskAssessment

    sch = schema(_RISK)
    a = decode_records(sch, msg, height=1, width=1)[0]
    kw = {}
    for n, v in zip(sch.names, a.tolist()):
        kw[n] = int(v) if sch.fields[sch.col[n]].integer else float(v)
    return RiskAssessment(t=float(t), **kw)


# ============================================================================ /control/command
_CMD = "/control/command"


def encode_command(stamp_ns: int, cmd: np.ndarray, cdr: bool = False):
    c = np.asarray(cmd, dtype=np.float64).reshape(1, len(CMD_FIELDS))
    return encode_records(schema(_CMD), stamp_ns, c, cdr=cdr)


def decode_command(msg) -> np.ndarray:
    """(4,) float64 CMD_FIELDS, ranges checked (rejected, not clipped)."""
    return decode_records(schema(_CMD), msg, height=1, width=1)[0].copy()


# ============================================================================ checks of the contract
def check_schema_matches_core() -> None:
    """Raise if the record schemas and core.types / core.features field tables disagree."""
    from ..core.perception.features import FEATURE_FIELDS

    s = load_schemas()
    problems = []
    if s[_EGO_STATE].names[3:] != EGO_FIELDS:
        problems.append(f"{_EGO_STATE} fields {s[_EGO_STATE].names[3:]} != EGO_FIELDS")
    if s[_OBJECTS].names != OBJ_FIELDS:
        problems.append(f"{_OBJECTS} fields != OBJ_FIELDS")
    if s[_CMD].names != CMD_FIELDS:
        problems.append(f"{_CMD} fields != CMD_FIELDS")
    if s[_GRAPH].names[4:14] != FEATURE_FIELDS:
        problems.append(f"{_GRAPH} feature fields {s[_GRAPH].names[4:14]} != FEATURE_FIELDS")
    if problems:
        raise AssertionError("; ".join(problems))
