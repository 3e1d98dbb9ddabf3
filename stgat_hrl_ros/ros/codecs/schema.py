"""The topic schemas: msg_schemas/<topic>.yaml loaded (config.share_dir("msg_schemas")) into
TopicSchema objects with everything derived from them -- the PointCloud2 field table and numpy
dtype of a records topic, its validation rules, its QoS profile and message class -- and the
CodecError every decoder raises."""
from __future__ import annotations

import importlib
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Dict, Optional, Tuple

import numpy as np
import yaml

from ...config import share_dir
from ...core.types import CMD_FIELDS, EGO_FIELDS, OBJ_FIELDS


class CodecError(ValueError):
    """A message that does not match its schema. kind: type | layout | frame | nonfinite | range | value."""

    KINDS = ("type", "layout", "frame", "nonfinite", "range", "value")

    def __init__(self, topic: str, kind: str, detail: str):
        self.topic, self.kind, self.detail = topic, kind, detail
        super().__init__(f"{topic}: {kind}: {detail}")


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
        if self.encoding in ("records", "named"):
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
        if self.encoding == "named" and not self.all_f64:
            raise ValueError(f"{self.path}: a named (JointState) topic carries float64 fields only")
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
        """cdr.cloud_from_cdr(self, buf)."""
        from .cdr import cloud_from_cdr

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


@lru_cache(maxsize=None)
def load_schemas(directory: Optional[str] = None) -> Dict[str, TopicSchema]:
    d = Path(directory) if directory else share_dir("msg_schemas")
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
        raise KeyError(f"no schema for topic {topic!r} in {share_dir('msg_schemas')}") from None


def check_frame(sch: TopicSchema, header) -> None:
    if sch.frame is not None and header.frame_id != sch.frame:
        raise CodecError(sch.topic, "frame", f"header.frame_id {header.frame_id!r}, expected {sch.frame!r}")


def takes_raw(sch: TopicSchema) -> bool:
    """Subscribers of this topic take serialized bytes and read them with cloud_from_cdr."""
    return sch.encoding == "records" and sch.type == "sensor_msgs/msg/PointCloud2"


def check_schema_matches_core() -> None:
    """Raise if the record schemas and core.types / core.perception.features field tables disagree."""
    from ...core.perception.features import FEATURE_FIELDS

    s = load_schemas()
    pairs = (("/sim/ego/state", s["/sim/ego/state"].names[3:], EGO_FIELDS, "EGO_FIELDS"),
             ("/sim/objects", s["/sim/objects"].names, OBJ_FIELDS, "OBJ_FIELDS"),
             ("/control/command", s["/control/command"].names, CMD_FIELDS, "CMD_FIELDS"),
             ("/perception/graph", s["/perception/graph"].names[4:14], FEATURE_FIELDS, "FEATURE_FIELDS"))
    problems = [f"{topic} fields {have} != {name}" for topic, have, want, name in pairs if have != want]
    if problems:
        raise AssertionError("; ".join(problems))
