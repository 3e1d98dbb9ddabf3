"""/prediction/trajectories (per agent and step), /prediction/latent (c_t, float32) and the RViz
/prediction/markers."""
from __future__ import annotations

from typing import Optional, Tuple

import numpy as np

from .primitives import NS_PER_S, make_header, yaw_to_quaternion
from .records import decode_records, encode_records
from .schema import CodecError, schema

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
    """-> core.prediction.stage.Prediction. t: the frame's exact episode-local time (from /sim/ego/state)."""
    from ...core.prediction.stage import Prediction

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
    hdr = make_header(stamp_ns, sch.frame)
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
