"""The one place where ROS messages and the stack's numpy data meet.

Every topic's type, frame, field layout, units, rate and QoS live in ``msg_schemas/<topic>.yaml``
(installed to ``share/stgat_hrl_ros/msg_schemas``). `schema` loads those files and derives the
PointCloud2 field tables, numpy dtypes, validation rules and QoS profiles from them, so a schema
change is a code change and the two cannot drift apart.

    schema      TopicSchema, load_schemas / schema(topic), CodecError, check_frame
    primitives  stamps (integer ns), headers, yaw <-> quaternion, pose lists
    cdr         PointCloud2 from / to serialized CDR bytes (the nodes' raw subscriptions)
    records     PointCloud2 records tables: encode_records / decode_records (validated)
    sim         /clock, /sim/ego/state, /sim/objects, /sim/ego/odometry, /sim/ego/route(+_info),
                /sim/camera/image, /sim/status
    perception  /perception/graph
    prediction  /prediction/trajectories, /prediction/latent, /prediction/markers
    planning    /planning/trajectory/points, /planning/trajectory, PlanCache
    risk        /risk/assessment
    control     /control/command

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

This package's namespace gathers the public names of its modules (``from stgat_hrl_ros.ros import
codecs; codecs.decode_objects(...)``) for tools and tests; the nodes import the module of each
topic family.
"""
from .cdr import CdrCloud, cloud_from_cdr, cloud_to_cdr
from .control import decode_command, encode_command
from .perception import decode_graph, encode_graph
from .planning import PlanCache, decode_plan, decode_plan_path, encode_plan, encode_plan_path
from .prediction import decode_latent, decode_prediction, encode_markers, encode_prediction
from .primitives import (
    NS_PER_S,
    header_ns,
    make_header,
    ns_to_stamp,
    quaternion_to_yaw,
    seconds_to_ns,
    stamp_to_ns,
    yaw_to_quaternion,
)
from .records import as_cdr, decode_records, encode_records
from .risk import decode_risk, encode_risk
from .schema import CodecError, TopicSchema, check_frame, check_schema_matches_core, load_schemas, schema, takes_raw
from .sim import (
    EgoState,
    RouteMsg,
    decode_ego_state,
    decode_image,
    decode_objects,
    decode_odometry,
    decode_route,
    decode_route_info,
    decode_route_path,
    decode_status,
    encode_clock,
    encode_ego_state,
    encode_image,
    encode_objects,
    encode_odometry,
    encode_route,
    encode_status,
)

__all__ = [
    "CdrCloud", "cloud_from_cdr", "cloud_to_cdr", "decode_command", "encode_command", "decode_graph", "encode_graph",
    "PlanCache", "decode_plan", "decode_plan_path", "encode_plan", "encode_plan_path", "decode_latent",
    "decode_prediction", "encode_markers", "encode_prediction", "NS_PER_S", "header_ns", "make_header",
    "ns_to_stamp", "quaternion_to_yaw", "seconds_to_ns", "stamp_to_ns", "yaw_to_quaternion", "as_cdr",
    "decode_records", "encode_records", "decode_risk", "encode_risk", "CodecError", "TopicSchema", "check_frame",
    "check_schema_matches_core", "load_schemas", "schema", "takes_raw", "EgoState", "RouteMsg", "decode_ego_state",
    "decode_image", "decode_objects", "decode_odometry", "decode_route", "decode_route_info", "decode_route_path",
    "decode_status", "encode_clock", "encode_ego_state", "encode_image", "encode_objects", "encode_odometry",
    "encode_route", "encode_status",
]
