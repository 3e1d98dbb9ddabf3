"""The records topics: a table of named, typed fields in a PointCloud2, written with one
ndarray.tobytes() and read with one np.frombuffer view, float64 end to end (a decoded array is
bit-identical to the encoded one); decoding validates it against the topic's schema."""
from __future__ import annotations

from functools import lru_cache
from typing import Optional

import numpy as np

from .cdr import CdrCloud, cloud_from_cdr, cloud_to_cdr
from .primitives import make_header
from .schema import CodecError, TopicSchema, check_frame


def encode_records(sch: TopicSchema, stamp_ns: int, table: np.ndarray, height: int = 1,
                   width: Optional[int] = None, cdr: bool = False):
    """table: (height * width, n_fields) float array in schema field order (all-float64 schemas),
    or a structured array with dtype sch.np_dtype. Returns a PointCloud2, or with cdr=True its
    serialized bytes (what rclpy's serialize_message gives, ~10 times faster; publish(bytes)).
    A "named" topic (one record as a JointState) goes to named.encode_named."""
    from sensor_msgs.msg import PointCloud2

    if sch.encoding == "named":
        from .named import encode_named

        return encode_named(sch, stamp_ns, table, cdr=cdr)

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
    msg.header = make_header(stamp_ns, sch.frame)
    msg.height, msg.width = int(height), int(width)
    msg.fields = sch.pointfield_msgs()
    msg.is_bigendian = False
    msg.point_step = sch.point_step
    msg.row_step = sch.point_step * int(width)
    msg.is_dense = True
    msg.data = table.tobytes()
    return msg


@lru_cache(maxsize=None)
def as_cdr(encode):
    """encode(stamp_ns, value, cdr=True): a records encoder that returns the serialized bytes
    (what the nodes publish; one cached object per encoder)."""
    def run(stamp_ns: int, value):
        return encode(stamp_ns, value, cdr=True)
    run.__name__ = f"{encode.__name__}_cdr"
    return run


def decode_records(sch: TopicSchema, msg, height: Optional[int] = None, width: Optional[int] = None) -> np.ndarray:
    """Validate a PointCloud2 against its schema. Returns (height*width, n_fields) float64 for
    all-float64 schemas, else a structured array. Raises CodecError. A "named" topic (one
    record as a JointState) goes to named.decode_named."""
    from sensor_msgs.msg import PointCloud2

    if sch.encoding == "named":
        from .named import decode_named

        return decode_named(sch, msg)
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
