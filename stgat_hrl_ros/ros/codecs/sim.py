"""The bridge's topics: /clock, /sim/ego/state (the exact ego record), /sim/objects,
/sim/ego/odometry (for tools), the latched /sim/ego/route + /sim/ego/route_info pair,
/sim/camera/image and /sim/status."""
from __future__ import annotations

import math
from typing import List, NamedTuple, Optional

import numpy as np

from ...config import PACKAGE
from ...core.types import OBJ_FIELDS, OUTCOMES, AdjacentLane, ConflictZone, Route
from .primitives import header_ns, make_header, ns_to_stamp, pose_list, quaternion_to_yaw, yaw_to_quaternion
from .records import decode_records, encode_records
from .schema import CodecError, check_frame, schema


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
def encode_odometry(stamp_ns: int, ego: np.ndarray):
    from nav_msgs.msg import Odometry

    from ...core.types import EGO

    sch = schema("/sim/ego/odometry")
    m = Odometry()
    m.header = make_header(stamp_ns, sch.frame)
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
    path = Path(header=make_header(stamp_ns, sp.frame))
    path.poses = pose_list([stamp_ns] * len(xy), xy, _yaws_of_polyline(xy), sp.frame)
    info = DiagnosticArray(header=make_header(stamp_ns, si.frame))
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
    lanes = []
    for a in route.adjacent_lanes:
        st = DiagnosticStatus(name="adjacent_lane", hardware_id=PACKAGE, message="")
        st.values = [_kv("s_start", float(a.s_start)), _kv("s_end", float(a.s_end)), _kv("offset", float(a.offset))]
        lanes.append(st)
    info.status = [head] + zones + lanes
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
    """Validate /sim/ego/route_info. Returns {'stamp_ns', 'head': {...}, 'zones': [ConflictZone], 'lanes': [AdjacentLane]}."""
    from diagnostic_msgs.msg import DiagnosticArray

    si = schema("/sim/ego/route_info")
    if not isinstance(msg, DiagnosticArray):
        raise CodecError(si.topic, "type", f"expected diagnostic_msgs/DiagnosticArray, got {type(msg).__name__}")
    check_frame(si, msg.header)
    if not msg.status or msg.status[0].name != "route":
        raise CodecError(si.topic, "layout", "status[0] must be the 'route' record")
    head = _kv_dict(si.topic, msg.status[0], si.raw["route_status"]["values"])
    zones, lanes = [], []
    for st in msg.status[1:]:
        if st.name == "adjacent_lane":
            a = _kv_dict(si.topic, st, si.raw["adjacent_status"]["values"])
            lanes.append(AdjacentLane(s_start=a["s_start"], s_end=a["s_end"], offset=a["offset"]))
            continue
        if st.name != "conflict_zone" or lanes:
            raise CodecError(si.topic, "layout", f"status name {st.name!r}, expected 'conflict_zone' entries, "
                                                 f"then 'adjacent_lane' ones")
        z = _kv_dict(si.topic, st, si.raw["zone_status"]["values"])
        if z["kind"] not in _ZONE_KINDS:
            raise CodecError(si.topic, "value", f"conflict_zone.kind {z['kind']!r} not in {_ZONE_KINDS}")
        zones.append(ConflictZone(s_start=z["s_start"], s_end=z["s_end"], ego_has_priority=bool(z["ego_has_priority"]),
                                  kind=z["kind"]))
    return {"stamp_ns": header_ns(msg), "head": head, "zones": zones, "lanes": lanes}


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
                  conflict_zones=info["zones"], adjacent_lanes=info["lanes"])
    return RouteMsg(info["stamp_ns"], head["episode"], head["seed"], route)


# ============================================================================ /sim/camera/image
def encode_image(stamp_ns: int, rgb: np.ndarray):
    from sensor_msgs.msg import Image

    sch = schema("/sim/camera/image")
    rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"image must be (H, W, 3) uint8, got {rgb.shape}")
    m = Image(header=make_header(stamp_ns, sch.frame), height=rgb.shape[0], width=rgb.shape[1], encoding="rgb8",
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
