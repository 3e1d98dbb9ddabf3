"""/planning/trajectory/points (the exact plan the stack consumes) and /planning/trajectory
(nav_msgs/Path, poses stamped at their plan times, for RViz and other stacks)."""
from __future__ import annotations

from typing import Optional

import numpy as np

from ...core.planning.trajectory import MANOEUVRES
from .primitives import NS_PER_S, make_header, pose_list, quaternion_to_yaw, stamp_to_ns
from .records import decode_records, encode_records
from .schema import CodecError, check_frame, schema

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
    tab[:, 9] = MANOEUVRES.index(plan.manoeuvre)
    return encode_records(sch, stamp_ns, tab, height=1, width=K, cdr=cdr)


def decode_plan(msg):
    """-> core.planning.trajectory.PlannedTrajectory."""
    from ...core.planning.trajectory import PlannedTrajectory

    sch = schema(_PLAN)
    a = decode_records(sch, msg, height=1)
    if len(a) < 1:
        raise CodecError(sch.topic, "layout", "a plan needs >= 1 point")
    if np.any(a[:, 0] != a[0, 0]):
        raise CodecError(sch.topic, "value", "field 't0' differs between points")
    if len(a) > 1 and np.any(np.diff(a[:, 1]) <= 0):
        raise CodecError(sch.topic, "value", "field 'time' must be strictly increasing")
    if np.any(a[:, 9] != a[0, 9]):        # an index of MANOEUVRES (the schema checks its range)
        raise CodecError(sch.topic, "value", "field 'manoeuvre' differs between points")
    opt = {name: (None if np.isnan(a[0, i]) else a[:, i].copy()) for i, name in enumerate(("s", "d", "a"), start=6)}
    return PlannedTrajectory(t0=float(a[0, 0]), times=a[:, 1].copy(), xy=a[:, 2:4].copy(), yaw=a[:, 4].copy(),
                             v=a[:, 5].copy(), manoeuvre=MANOEUVRES[int(a[0, 9])], **opt)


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
        poses = pose_list(stamps, np.asarray(plan.xy, dtype=np.float64), np.asarray(plan.yaw, dtype=np.float64), sch.frame)
        if cache is not None:
            cache["key"], cache["poses"], cache["plan"] = key, poses, plan
    return Path(header=make_header(stamp_ns, sch.frame), poses=poses)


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


class PlanCache:
    """Decode /planning/trajectory/points; a re-published held plan (same layout and bytes) decodes
    to the same PlannedTrajectory object, exactly as the in-process stack hands it on."""

    def __init__(self):
        self.key, self.plan = None, None

    def decode(self, msg):
        key = (bytes(msg.data), msg.height, msg.width, msg.point_step, msg.row_step, msg.is_bigendian,
               tuple((f.name, f.offset, f.datatype, f.count) for f in msg.fields))
        if key == self.key:
            check_frame(schema(_PLAN), msg.header)
            return self.plan
        plan = decode_plan(msg)
        self.key, self.plan = key, plan
        return plan
