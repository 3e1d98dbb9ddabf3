"""Codec round trips (bit-exact) and rejection of malformed messages, driven by msg_schemas/."""
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from stgat_hrl_ros.core.perception.features import FEATURE_FIELDS, Graph
from stgat_hrl_ros.core.planning.trajectory import PlannedTrajectory
from stgat_hrl_ros.core.risk import RiskAssessment
from stgat_hrl_ros.core.types import CMD_FIELDS, EGO_FIELDS, OBJ_FIELDS, AdjacentLane, ConflictZone, Route
from stgat_hrl_ros.ros import codecs as codec
from stgat_hrl_ros.ros.codecs import CodecError

REPO = Path(__file__).resolve().parents[2]
RNG = np.random.default_rng(0)
STAMP = 7 * codec.NS_PER_S + 300_000_000

DESIGN_TOPICS = {  # the node/topic table of DESIGN.md (+ the exact companions documented in the schemas)
    "/clock", "/diagnostics", "/sim/ego/odometry", "/sim/ego/route", "/sim/objects", "/sim/camera/image",
    "/sim/status", "/perception/graph", "/prediction/trajectories", "/prediction/latent",
    "/prediction/markers", "/risk/assessment", "/planning/trajectory", "/control/command",
    "/sim/ego/state", "/sim/ego/route_info", "/planning/trajectory/points",
    "/sim/tf", "/sim/tf_static", "/sim/camera/info",          # frames (bags: /tf, /tf_static) and the camera model
}
COMMON_INTERFACES = {"std_msgs", "geometry_msgs", "nav_msgs", "sensor_msgs", "visualization_msgs",
                     "diagnostic_msgs", "trajectory_msgs", "shape_msgs", "rosgraph_msgs"}


def _ego(t=0.0):
    e = RNG.normal(size=len(EGO_FIELDS))
    e[EGO_FIELDS.index("speed")] = abs(e[EGO_FIELDS.index("speed")])
    e[EGO_FIELDS.index("length")], e[EGO_FIELDS.index("width")] = 4.5, 1.8
    e[EGO_FIELDS.index("turn_signal")] = 1.0
    return e


def _objects(n):
    o = RNG.normal(size=(n, len(OBJ_FIELDS))) * 10
    o[:, 0] = np.arange(n) * 3 + 1
    o[:, OBJ_FIELDS.index("length")] = 4.0
    o[:, OBJ_FIELDS.index("width")] = 2.0
    o[:, OBJ_FIELDS.index("turn_signal")] = RNG.integers(-1, 2, n)
    return o


def _graph(T_h=10, N=21):
    mask = RNG.random((T_h, N)) > 0.3
    mask[:, 0] = True
    feats = RNG.normal(size=(T_h, N, 10)) * np.where(mask, 1.0, 0.0)[..., None]
    ids = np.concatenate([[-1], np.arange(1, N) * 2]).astype(np.int64)
    return Graph(t=0.30000000000000004, ids=ids, feats=feats, mask=mask, sizes=RNG.random((N, 2)) + 1)


# ------------------------------------------------------------------------------ schemas
def test_every_topic_has_a_schema_with_common_interfaces_type_and_qos():
    s = codec.load_schemas()
    assert set(s) == DESIGN_TOPICS
    for topic, sch in s.items():
        pkg, kind, name = sch.type.split("/")
        assert pkg in COMMON_INTERFACES and kind == "msg", topic
        assert sch.msg_class().__name__ == name
        assert sch.qos.reliability in ("reliable", "best_effort") and sch.qos.depth >= 1
        assert sch.qos.durability in ("volatile", "transient_local")
        assert (sch.rate_hz_sim or sch.rate_hz_wall or sch.per_episode), topic
        if sch.type not in ("rosgraph_msgs/msg/Clock", "diagnostic_msgs/msg/DiagnosticArray"):
            assert sch.frame, topic            # every data message carries a header + frame
        for f in sch.fields:
            assert f.unit, (topic, f.name)     # units documented
    assert s["/sim/ego/route"].qos.durability == "transient_local"
    assert s["/control/command"].qos.reliability == "reliable"
    assert s["/sim/ego/odometry"].frame == "map" and s["/sim/ego/odometry"].child_frame == "ego_vehicle"


def test_schema_file_names_follow_topics_and_match_core_tables():
    for p in (REPO / "msg_schemas").glob("*.yaml"):
        topic = yaml.safe_load(p.read_text())["topic"]
        assert p.stem == topic.strip("/").replace("/", "."), p
    codec.check_schema_matches_core()
    assert codec.schema("/sim/objects").names == OBJ_FIELDS
    assert codec.schema("/control/command").names == CMD_FIELDS
    assert codec.schema("/perception/graph").names[4:14] == FEATURE_FIELDS


# ------------------------------------------------------------------------------ round trips
def test_ego_state_and_objects_round_trip_bit_exact():
    ego = _ego()
    m = codec.encode_ego_state(STAMP, 0.30000000000000004, 3, 2, ego)
    d = codec.decode_ego_state(m)
    assert d.stamp_ns == STAMP and d.t == 0.30000000000000004 and d.frame == 3 and d.episode == 2
    assert d.ego.tobytes() == ego.tobytes()
    assert m.header.frame_id == "map" and list(m.name) == ["t", "frame", "episode", *EGO_FIELDS]
    obj = _objects(20)
    back = codec.decode_objects(codec.encode_objects(STAMP, obj))
    assert back.shape == (20, 12) and back.tobytes() == obj.tobytes()
    empty = codec.decode_objects(codec.encode_objects(STAMP, np.zeros((0, 12))))
    assert empty.shape == (0, 12)


def test_graph_round_trip_bit_exact():
    g = _graph()
    m = codec.encode_graph(STAMP, g)
    assert (m.height, m.width) == (10, 21)
    b = codec.decode_graph(m, T_h=10)
    assert b.t == g.t
    assert b.ids.dtype == np.int64 and np.array_equal(b.ids, g.ids)
    assert b.feats.tobytes() == g.feats.tobytes() and b.mask.dtype == bool and np.array_equal(b.mask, g.mask)
    assert b.sizes.tobytes() == g.sizes.tobytes()


def test_prediction_plan_risk_command_round_trip_bit_exact():
    from stgat_hrl_ros.core.prediction.stage import Prediction

    n, T_f = 7, 30
    pred = Prediction(t=1.5, ids=np.arange(n) + 4, traj=RNG.normal(size=(n, T_f, 3)), sizes=RNG.random((n, 2)) + 1,
                      latent=RNG.normal(size=16).astype(np.float32))
    mt, ml = codec.encode_prediction(STAMP, pred)
    assert (mt.height, mt.width) == (n, T_f)
    lat = codec.decode_latent(ml)
    back = codec.decode_prediction(mt, t=1.5, latent=lat, T_f=T_f)
    assert back.traj.tobytes() == pred.traj.tobytes() and np.array_equal(back.ids, pred.ids)
    assert back.sizes.tobytes() == pred.sizes.tobytes() and lat.tobytes() == pred.latent.tobytes()
    # no neighbours and no latent (cv / ctrv): still well-formed
    none = Prediction(t=1.5, ids=np.zeros(0, np.int64), traj=np.zeros((0, T_f, 3)), sizes=np.zeros((0, 2)))
    mt, ml = codec.encode_prediction(STAMP, none)
    b0 = codec.decode_prediction(mt, t=1.5, latent=codec.decode_latent(ml))
    assert b0.traj.shape == (0, T_f, 3) and b0.latent.shape == (0,)
    # markers: one strip + one box per agent after DELETEALL
    mk = codec.encode_markers(STAMP, pred)
    assert len(mk.markers) == 1 + 2 * n and len(mk.markers[1].points) == T_f

    K = 31
    plan = PlannedTrajectory(t0=1.0000000000000002, times=np.arange(K) * 0.1, xy=RNG.normal(size=(K, 2)),
                             yaw=RNG.normal(size=K), v=RNG.random(K) * 10)
    bp = codec.decode_plan(codec.encode_plan(STAMP, plan))
    assert bp.t0 == plan.t0 and bp.s is None and bp.d is None and bp.a is None
    for k in ("times", "xy", "yaw", "v"):
        assert getattr(bp, k).tobytes() == np.asarray(getattr(plan, k), np.float64).tobytes()
    plan_sd = PlannedTrajectory(t0=0.0, times=np.arange(K) * 0.1, xy=np.zeros((K, 2)), yaw=np.zeros(K),
                                v=np.ones(K), s=np.arange(K) * 1.0, d=np.zeros(K), a=None)
    b2 = codec.decode_plan(codec.encode_plan(STAMP, plan_sd))
    assert np.array_equal(b2.s, plan_sd.s) and np.array_equal(b2.d, plan_sd.d) and b2.a is None
    assert bp.manoeuvre == b2.manoeuvre == "route"
    for kind in ("pass", "hold"):
        other = PlannedTrajectory(t0=0.0, times=np.arange(K) * 0.1, xy=np.zeros((K, 2)), yaw=np.zeros(K),
                                  v=np.ones(K), manoeuvre=kind)
        assert codec.decode_plan(codec.encode_plan(STAMP, other)).manoeuvre == kind
    path = codec.encode_plan_path(STAMP, 1.5, plan)
    pa = codec.decode_plan_path(path)
    assert pa.shape == (K, 4)
    # pose k is stamped at t0 + times[k] on the run-global clock (frame time 1.5 s <-> STAMP)
    assert abs(pa[5, 0] - (STAMP / 1e9 + plan.t0 + 0.5 - 1.5)) < 1e-9
    assert np.allclose(pa[:, 3], np.arctan2(np.sin(plan.yaw), np.cos(plan.yaw)))

    r = RiskAssessment(t=1.5, risk=0.25, first_conflict_time=1.2, first_conflict_index=3, first_conflict_id=9,
                       first_conflict_step=12, min_distance=3.5, min_gap=-0.1)
    br = codec.decode_risk(codec.encode_risk(STAMP, r), t=1.5)
    assert br.conflict and (br.risk, br.first_conflict_time, br.first_conflict_id, br.min_gap) == (0.25, 1.2, 9, -0.1)
    assert br.motion_conflict_queued is False
    free = codec.decode_risk(codec.encode_risk(STAMP, RiskAssessment(t=1.5)), t=1.5)
    assert free.first_conflict_time == math.inf and free.min_distance == math.inf and not free.conflict
    queue = RiskAssessment(t=1.5, motion_conflict_time=0.4, motion_conflict_queued=True)
    bq = codec.decode_risk(codec.encode_risk(STAMP, queue), t=1.5)
    assert bq.motion_conflict_time == 0.4 and bq.motion_conflict_queued is True
    assert free.crossing_conflict_time == math.inf
    gate = codec.decode_risk(codec.encode_risk(STAMP, RiskAssessment(t=1.5, crossing_conflict_time=2.7,
                                                                     crossing_conflict_standing=True)), t=1.5)
    assert gate.crossing_conflict_time == 2.7 and gate.crossing_conflict_standing is True
    assert free.crossing_conflict_standing is False

    cmd = np.array([-0.3, 0.2, 0.0, -1.0])
    mc = codec.encode_command(STAMP, cmd)
    assert mc.header.frame_id == "ego_vehicle" and codec.header_ns(mc) == STAMP
    assert codec.decode_command(mc).tobytes() == cmd.tobytes()


def test_route_odometry_image_status_round_trip():
    xy = np.cumsum(RNG.random((50, 2)), axis=0)
    route = Route(centerline=xy, lane_width=4.0, speed_limit=8.333333333333334, route_id=3, turn=-1,
                  entry="n", exit="e", conflict_zones=[ConflictZone(10.1, 20.2, False, "merge"),
                                                       ConflictZone(30.0, 31.7, True, "diverge")],
                  adjacent_lanes=[AdjacentLane(0.0, 50.0, -4.0)])
    path, info = codec.encode_route(STAMP, route, episode=4, seed=1234)
    rm = codec.decode_route(path, info)
    assert (rm.episode, rm.seed, rm.stamp_ns) == (4, 1234, STAMP)
    r = rm.route
    assert r.centerline.tobytes() == xy.tobytes() and r.speed_limit == route.speed_limit
    assert (r.route_id, r.turn, r.entry, r.exit, r.lane_width) == (3, -1, "n", "e", 4.0)
    assert r.conflict_zones == route.conflict_zones and r.adjacent_lanes == route.adjacent_lanes
    info.status = [info.status[0], info.status[3], info.status[1]]     # a lane before a zone: refused
    assert _kind(codec.decode_route, path, info).kind == "layout"

    ego = _ego()
    odo = codec.decode_odometry(codec.encode_odometry(STAMP, ego))
    yaw = ego[EGO_FIELDS.index("yaw")]
    assert np.isclose(np.cos(odo[2]), np.cos(yaw)) and np.isclose(np.sin(odo[2]), np.sin(yaw))
    assert np.isclose(np.hypot(odo[3], odo[4]), np.hypot(ego[3], ego[4]))

    img = RNG.integers(0, 255, (60, 80, 3), dtype=np.uint8)
    assert np.array_equal(codec.decode_image(codec.encode_image(STAMP, img)), img)
    st = codec.decode_status(codec.encode_status(STAMP, 1, 77, 12, 1.2, "collision", 1, 5, 2))
    assert st == {"episode": 1, "seed": 77, "frame": 12, "sim_time": 1.2, "outcome": "collision",
                  "episodes_done": 1, "episodes_total": 5, "sync_timeouts": 2}


def test_time_stamps_are_integer_nanoseconds():
    ns = 1_234 * codec.NS_PER_S + 999_999_999
    assert codec.stamp_to_ns(codec.ns_to_stamp(ns)) == ns
    assert codec.seconds_to_ns(0.30000000000000004) == 300_000_000


# ------------------------------------------------------------------------------ rejection
def _kind(fn, *a, **k):
    with pytest.raises(CodecError) as e:
        fn(*a, **k)
    return e.value


def test_malformed_messages_raise_typed_errors_naming_the_problem():
    from sensor_msgs.msg import PointField

    good = codec.encode_objects(STAMP, _objects(3))
    # wrong frame
    m = codec.encode_objects(STAMP, _objects(3))
    m.header.frame_id = "odom"
    e = _kind(codec.decode_objects, m)
    assert e.kind == "frame" and "odom" in str(e) and e.topic == "/sim/objects"
    # missing field
    m = codec.encode_objects(STAMP, _objects(3))
    m.fields = list(m.fields)[:-1]
    e = _kind(codec.decode_objects, m)
    assert e.kind == "layout" and "turn_signal" in str(e)
    # truncated data
    m = codec.encode_objects(STAMP, _objects(3))
    m.data = bytes(m.data)[:-8]
    assert _kind(codec.decode_objects, m).kind == "layout"
    # wrong datatype
    m = codec.encode_objects(STAMP, _objects(3))
    f = list(m.fields)
    f[1] = PointField(name="x", offset=8, datatype=PointField.FLOAT32, count=1)
    m.fields = f
    assert _kind(codec.decode_objects, m).kind == "layout"
    # NaN / inf
    o = _objects(3)
    o[1, OBJ_FIELDS.index("vx")] = np.nan
    e = _kind(codec.decode_objects, codec.encode_objects(STAMP, o))
    assert e.kind == "nonfinite" and "'vx'" in str(e) and "point 1" in str(e)
    ego = _ego()
    ego[0] = np.inf
    assert _kind(codec.decode_ego_state, codec.encode_ego_state(STAMP, 0.0, 0, 0, ego)).kind == "nonfinite"
    # out of range command is rejected, not clipped
    e = _kind(codec.decode_command, codec.encode_command(STAMP, np.array([1.5, 0, 0, 0])))
    assert e.kind == "range" and "'steer'" in str(e)
    e = _kind(codec.decode_command, codec.encode_command(STAMP, np.array([0.0, 0, 0, 0.5])))
    assert e.kind == "value" and "turn_signal" in str(e)
    # unsorted ids, wrong message type
    o = _objects(3)[::-1].copy()
    assert _kind(codec.decode_objects, codec.encode_objects(STAMP, o)).kind == "value"
    assert _kind(codec.decode_objects, codec.encode_ego_state(STAMP, 0.0, 0, 0, _ego())).kind == "type"
    from nav_msgs.msg import Path
    assert _kind(codec.decode_objects, Path()).kind == "type"
    # graph: node 0 must be the ego
    g = _graph()
    g.ids[0] = 5
    assert _kind(codec.decode_graph, codec.encode_graph(STAMP, g)).kind == "value"
    # nullable plan columns: NaN only as a whole column
    K = 5
    bad = PlannedTrajectory(t0=0.0, times=np.arange(K) * 0.1, xy=np.zeros((K, 2)), yaw=np.zeros(K), v=np.ones(K),
                            s=np.array([0, 1, np.nan, 3, 4.0]))
    assert _kind(codec.decode_plan, codec.encode_plan(STAMP, bad)).kind == "nonfinite"
    # a plan's manoeuvre: one of MANOEUVRES, the same in every point
    from stgat_hrl_ros.ros.codecs.records import encode_records
    from stgat_hrl_ros.ros.codecs.schema import schema

    sch = schema("/planning/trajectory/points")
    tab = np.zeros((K, len(sch.names)))
    tab[:, sch.names.index("time")] = np.arange(K) * 0.1
    tab[:, sch.names.index("s"):sch.names.index("a") + 1] = np.nan
    col = sch.names.index("manoeuvre")
    assert codec.decode_plan(encode_records(sch, STAMP, tab, width=K)).manoeuvre == "route"
    from stgat_hrl_ros.core.planning.trajectory import MANOEUVRES

    assert sch.fields[col].hi == len(MANOEUVRES) - 1           # every index names one, no more
    for values, kind in (([0, 1, 0, 0, 0], "value"), ([len(MANOEUVRES)] * K, "range"), ([0.5] * K, "value")):
        tab[:, col] = values
        assert _kind(codec.decode_plan, encode_records(sch, STAMP, tab, width=K)).kind == kind, values
    with pytest.raises(ValueError, match="manoeuvre"):
        PlannedTrajectory(t0=0.0, times=np.zeros(1), xy=np.zeros((1, 2)), yaw=np.zeros(1), v=np.zeros(1),
                          manoeuvre="overtake")
    # inf is allowed where documented (no conflict), NaN never
    r = RiskAssessment(t=0.0, first_conflict_time=float("nan"))
    assert _kind(codec.decode_risk, codec.encode_risk(STAMP, r), t=0.0).kind == "nonfinite"
    assert codec.decode_objects(good).shape == (3, 12)


# ------------------------------------------------------------------------------ named values (JointState)
NAMED = ("/control/command", "/risk/assessment", "/sim/ego/state", "/sim/status")


def test_one_record_streams_are_joint_states_that_name_their_numbers():
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState

    for t in NAMED:
        assert codec.schema(t).type == "sensor_msgs/msg/JointState" and codec.schema(t).encoding == "named"
    cmd = np.array([0.1234567890123457, 0.5, 0.0, -1.0])
    m = codec.encode_command(STAMP + 1, cmd)
    assert list(m.name) == list(CMD_FIELDS) and list(m.position) == cmd.tolist() and m.header.frame_id == "ego_vehicle"
    b = codec.encode_command(STAMP + 1, cmd, cdr=True)
    # rclpy's serialisation, field for field (its alignment padding bytes are not initialised, so the
    # byte strings themselves may differ there from run to run)
    ref = serialize_message(m)
    assert len(b) == len(ref)
    fields = lambda x: (x.header.stamp.sec, x.header.stamp.nanosec, x.header.frame_id, list(x.name),  # noqa: E731
                        np.asarray(x.position).tobytes(), list(x.velocity), list(x.effort))
    assert fields(deserialize_message(b, JointState)) == fields(deserialize_message(ref, JointState)) == fields(m)
    back = codec.decode_command(deserialize_message(b, JointState))
    assert back.tobytes() == cmd.tobytes()
    assert codec.decode_command(b).tobytes() == cmd.tobytes()
    ego = _ego()
    for c in (0, 1):
        m = codec.encode_ego_state(STAMP, 0.30000000000000004, 3, 2, ego, cdr=c)
        e = codec.decode_ego_state(deserialize_message(m, JointState) if c else m)   # what a subscription takes
        assert e.ego.tobytes() == ego.tobytes() and e.t == 0.30000000000000004 and e.stamp_ns == STAMP
    r = codec.decode_risk(codec.encode_risk(STAMP, RiskAssessment(t=0.0, risk=0.25)), t=0.0)
    assert r.risk == 0.25 and r.first_conflict_time == float("inf")


def test_named_values_are_checked_by_name_and_count():
    m = codec.encode_command(STAMP, np.array([0.0, 0.5, 0.0, 0.0]))
    m.name = ["steer", "throttle", "brake", "signal"]
    e = _kind(codec.decode_command, m)
    assert e.kind == "layout" and "signal" in str(e)
    m = codec.encode_command(STAMP, np.array([0.0, 0.5, 0.0, 0.0]))
    m.position = [0.0, 0.5, 0.0]
    assert _kind(codec.decode_command, m).kind == "layout"
    m = codec.encode_command(STAMP, np.array([0.0, 0.5, 0.0, 0.0]))
    m.velocity = [1.0, 1.0, 1.0, 1.0]
    assert _kind(codec.decode_command, m).kind == "layout"
    m = codec.encode_command(STAMP, np.array([0.0, 0.5, 0.0, 0.0]))
    m.header.frame_id = "map"
    assert _kind(codec.decode_command, m).kind == "frame"
    assert _kind(codec.decode_command, codec.encode_objects(STAMP, _objects(1))).kind == "type"


# ------------------------------------------------------------------------------ CDR bytes (raw take / publish)
def _records_messages():
    """(decoder, message or its CDR bytes) for records topics the nodes exchange, several widths."""
    out = [(codec.decode_objects, codec.encode_objects(STAMP, _objects(n), cdr=c)) for n in (0, 1, 20) for c in (0, 1)]
    out += [(codec.decode_graph, codec.encode_graph(STAMP, _graph(), cdr=c)) for c in (0, 1)]
    return out


def test_cdr_writer_gives_the_bytes_rclpy_would_and_reader_decodes_bit_exact():
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import PointCloud2

    for decode, m in _records_messages():
        if isinstance(m, bytes):
            # our serializer: rclpy reads back the message the object encoder builds
            msg = deserialize_message(m, PointCloud2)
            buf = m
        else:
            msg, buf = m, serialize_message(m)
        cloud = codec.cloud_from_cdr(codec.schema("/sim/objects"), buf)
        assert isinstance(cloud, codec.CdrCloud)
        assert codec.header_ns(cloud) == codec.header_ns(msg)
        assert (cloud.height, cloud.width, cloud.point_step, cloud.row_step, cloud.is_dense) == \
               (msg.height, msg.width, msg.point_step, msg.row_step, msg.is_dense)
        assert bytes(cloud.data) == bytes(msg.data)
        a, b = decode(cloud), decode(msg)
        for x, y in zip(a if isinstance(a, tuple) else (a,), b if isinstance(b, tuple) else (b,)):
            if isinstance(x, np.ndarray):
                assert x.tobytes() == y.tobytes()
            elif not hasattr(x, "feats"):
                assert x == y
        if isinstance(m, bytes):  # the writer's payload equals rclpy's (padding bytes aside: Fast DDS leaves them unset)
            assert len(m) == len(serialize_message(msg))


def test_malformed_cdr_is_a_layout_error_and_bad_content_is_caught_as_for_messages():
    from rclpy.serialization import serialize_message

    sch = codec.schema("/sim/objects")
    good = codec.encode_objects(STAMP, _objects(3), cdr=True)
    for cut in (0, 3, 10, 30, 200, len(good) - 1):
        e = _kind(codec.decode_objects, good[:cut])
        assert e.kind == "layout" and e.topic == "/sim/objects" and "PointCloud2" in str(e)
    # not little-endian CDR: handed to rclpy's deserialiser, which refuses garbage
    assert _kind(codec.decode_objects, b"\x00\x00\x00\x00" + b"\xff" * 40).kind == "layout"
    # content errors are the message path's: wrong frame, NaN
    m = codec.encode_objects(STAMP, _objects(3))
    m.header.frame_id = "odom"
    assert _kind(codec.decode_objects, codec.cloud_from_cdr(sch, serialize_message(m))).kind == "frame"
    o = _objects(3)
    o[2, OBJ_FIELDS.index("x")] = np.nan
    e = _kind(codec.decode_objects, codec.encode_objects(STAMP, o, cdr=True))
    assert e.kind == "nonfinite" and "'x'" in str(e) and "point 2" in str(e)


def test_cdr_field_list_fast_path_never_hides_a_changed_layout():
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import PointField

    sch = codec.schema("/sim/objects")
    codec.decode_objects(codec.encode_objects(STAMP, _objects(2), cdr=True))    # the schema's own layout: fast path
    m = codec.encode_objects(STAMP, _objects(2))
    f = list(m.fields)
    f[1] = PointField(name="q", offset=8, datatype=PointField.FLOAT64, count=1)   # same length, other name
    m.fields = f
    e = _kind(codec.decode_objects, codec.cloud_from_cdr(sch, serialize_message(m)))
    assert e.kind == "layout" and "'q'" in str(e)
    f[1] = PointField(name="x", offset=8, datatype=PointField.FLOAT32, count=1)   # same name, other type
    m.fields = f
    assert _kind(codec.decode_objects, codec.cloud_from_cdr(sch, serialize_message(m))).kind == "layout"
    assert codec.decode_objects(codec.encode_objects(STAMP, _objects(2), cdr=True)).shape == (2, 12)
