"""What every node of the graph shares: typed parameters with descriptors and ranges, the
/diagnostics reporter, reject counting, lockstep frame assembly and the ros2/examples main().

No algorithm lives here (core/stack.py has them); this is plumbing only.
"""
from __future__ import annotations

import dataclasses
import os
import sys
import time
from typing import Any, Callable, Dict, Iterable, List, Optional, Sequence

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterUninitializedException,
)
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy

from . import codec
from .codec import CodecError
from .dataloop import LoopNode, data_loop, spin_node

os.environ.setdefault("OMP_NUM_THREADS", "1")

STAGE_NODES = ("perception_node", "prediction_node", "planner_node", "risk_node", "controller_node")


class ParameterError(Exception):
    """A parameter value refused at start. The node exits non-zero with this message."""

    def __init__(self, name: str, reason: str):
        self.name, self.reason = name, reason
        super().__init__(f"invalid parameter '{name}': {reason}")


# ============================================================================ parameters
_PTYPE = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
          float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}


def create_publisher(node: Node, topic: str, msg_class=None, qos=None):
    """node.create_publisher with the schema's type and QoS and no QoS-event handlers. rclpy gives
    every publisher two (incompatible QoS / type) that the executor puts in every wait set and
    polls on every wake-up, the larger part of a wake-up's Python cost with a container's 30 or so
    entities. The subscriber side keeps its handlers, so a tool attaching with incompatible QoS
    still warns there, where the user is looking."""
    from rclpy.event_handler import PublisherEventCallbacks

    sch = codec.schema(topic) if msg_class is None or qos is None else None
    return node.create_publisher(msg_class or sch.msg_class(), topic, qos or sch.qos_profile(),
                                 event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))


def declare(node: Node, name: str, default: Any, description: str, *, lo: Optional[float] = None,
            hi: Optional[float] = None, choices: Optional[Sequence[str]] = None, step: float = 0.0,
            read_only: bool = True) -> Any:
    """Declare one typed parameter with a descriptor (and range / choices) and return its value.
    Out-of-range, wrong-type or unknown-choice values raise ParameterError naming the parameter."""
    desc = ParameterDescriptor(name=name, description=description, read_only=read_only)
    kind = type(default)
    if isinstance(default, (list, tuple)):
        desc.type = ParameterType.PARAMETER_STRING_ARRAY
        default = list(default)
    else:
        desc.type = _PTYPE[kind]
    if choices:
        desc.additional_constraints = f"one of: {', '.join(choices)}"
    if kind is float and (lo is not None or hi is not None):
        desc.floating_point_range = [FloatingPointRange(from_value=float(-1e300 if lo is None else lo),
                                                        to_value=float(1e300 if hi is None else hi), step=float(step))]
    if kind is int and (lo is not None or hi is not None):
        desc.integer_range = [IntegerRange(from_value=int(-(2 ** 62) if lo is None else lo),
                                           to_value=int(2 ** 62 if hi is None else hi), step=int(step))]
    try:
        value = node.declare_parameter(name, default, desc).value
    except InvalidParameterValueException as e:
        rng = f" (allowed range [{lo}, {hi}])" if (lo is not None or hi is not None) else ""
        raise ParameterError(name, f"{_why(e)}{rng}") from None
    except (InvalidParameterTypeException, ParameterUninitializedException) as e:
        raise ParameterError(name, f"wrong type, expected {kind.__name__}: {_why(e)}") from None
    if kind is float and isinstance(value, int):  # tolerate 5 for 5.0 in YAML is NOT done by rclpy; keep exact type
        value = float(value)
    if choices and value not in choices:
        raise ParameterError(name, f"{value!r} is not one of {list(choices)}")
    return value


def _why(e: Exception) -> str:
    s = str(e).strip()
    return s.splitlines()[-1] if s else type(e).__name__


def declare_busy_poll(node: Node) -> int:
    """The `busy_poll_us` parameter: how long the process's event loop polls before it blocks
    (DataLoop.busy_poll; the largest value of the process's nodes counts)."""
    us = declare(node, "busy_poll_us", 0, "[us] poll for the next message this long before blocking: keeps a "
                 "core awake between frames (DataLoop.busy_poll; stgat-hrl-launch --busy-poll-us)",
                 lo=0, hi=1_000_000)
    data_loop().busy_poll(us * 1e-6)
    return us


def declare_dataclass(node: Node, prefix: str, cls, description: str, positive: Iterable[str] = ()) -> Any:
    """Expose every float/int field of a core parameter dataclass as `<prefix>.<field>` (defaults
    from core, so node and in-process defaults cannot differ) and build the dataclass.
    A ValueError from the dataclass's own validation is reported against the parameter it names."""
    pos = set(positive)
    kw = {}
    for f in dataclasses.fields(cls):
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore
        if isinstance(default, bool) or not isinstance(default, (int, float)):
            continue
        lo = 0.0 if f.name in pos else None
        kw[f.name] = declare(node, f"{prefix}.{f.name}", default, f"{description}: {f.name} (see {cls.__module__}."
                             f"{cls.__name__})", lo=(type(default)(lo) if lo is not None else None))
    try:
        return cls(**kw)
    except (ValueError, TypeError) as e:
        name = next((n for n in kw if n in str(e)), next(iter(kw), prefix))
        raise ParameterError(f"{prefix}.{name}", str(e)) from None


def build_stage(param: str, factory: Callable[[], Any]) -> Any:
    """Construct a core stage; a ValueError (e.g. an unknown kind) is refused against `param`."""
    try:
        return factory()
    except ValueError as e:
        raise ParameterError(param, str(e)) from None
    except FileNotFoundError as e:
        raise ParameterError(param, f"model weights not found: {e}") from None
    except RuntimeError as e:  # core's WeightsError / HRLWeightsError: missing, corrupt or mismatched file
        raise ParameterError(param, f"{type(e).__name__}: {e}") from None


def declare_learned(node: Node, prefix: str, default_context: str) -> Dict[str, str]:
    """The parameters of a trained stage (planner `sac.*`, controller `wcsac.*`) and the scenario:
    {"scenario", "weights" ('' = packaged for scenario + context), "context"}."""
    return {
        "scenario": declare(node, "scenario", "roundabout", "scenario (state one-hot, packaged weights)",
                            choices=("roundabout", "fiveway")),
        "weights": declare(node, f"{prefix}.weights", "", f"{prefix} weights file ('' = packaged for "
                           f"scenario and {prefix}.context)"),
        "context": declare(node, f"{prefix}.context", default_context, "c_t of eq. 7 the weights were trained on",
                           choices=("stgat", "none")),
    }


# ============================================================================ diagnostics
class Diagnostics:
    """Counters + /diagnostics publisher (1 Hz steady clock, and at once on readiness change and on
    the first reject). Level: ERROR if the stage raised, WARN on rejects / timeouts since last report."""

    def __init__(self, node: Node, period_s: float = 1.0, warn_keys: Sequence[str] = ()):
        from diagnostic_msgs.msg import DiagnosticArray

        self.node = node
        sch = codec.schema("/diagnostics")
        self.pub = create_publisher(node, sch.topic, DiagnosticArray, sch.qos_profile())
        self.counters: Dict[str, int] = {"frames": 0, "rejected_total": 0, "stage_errors": 0}
        self.values: Dict[str, str] = {}
        self.rejected: Dict[str, int] = {}
        self.last_reject = ""
        self.last_error = ""
        self.ready = False
        self.warn_keys = tuple(warn_keys)
        self._reported: Dict[str, int] = {}
        self._ready_fn: Optional[Callable[[], bool]] = None
        # steady-clock hooks of the data loop, not rclpy timers: an executor wake costs more than
        # the report (ros/dataloop.py)
        loop = data_loop()
        self.timer = loop.every(period_s, self.publish, owner=node)
        self._ready_timer = loop.every(0.1, self._check_ready, owner=node)

    def set_ready_fn(self, fn: Callable[[], bool]) -> None:
        self._ready_fn = fn

    def _check_ready(self) -> None:
        if self._ready_fn is None:
            return
        r = bool(self._ready_fn())
        if r != self.ready:
            self.ready = r
            self.node.get_logger().info("ready: all inputs and outputs matched" if r else "not ready")
            self.publish()

    def count(self, key: str, n: int = 1) -> None:
        self.counters[key] = self.counters.get(key, 0) + n

    def reject(self, topic: str, err: Exception) -> None:
        first = self.counters["rejected_total"] == 0
        self.counters["rejected_total"] += 1
        self.rejected[topic] = self.rejected.get(topic, 0) + 1
        self.last_reject = str(err)
        self.node.get_logger().warning(f"rejected message: {err}", throttle_duration_sec=1.0)
        if first:
            self.publish()

    def stage_error(self, err: BaseException) -> None:
        self.counters["stage_errors"] += 1
        self.last_error = f"{type(err).__name__}: {err}"
        self.node.get_logger().error(f"stage raised, frame skipped: {self.last_error}", throttle_duration_sec=1.0)

    def publish(self) -> None:
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

        st = DiagnosticStatus(name=self.node.get_name(), hardware_id=codec.PACKAGE)
        warn_now = any(self.counters.get(k, 0) > self._reported.get(k, 0)
                       for k in ("rejected_total",) + self.warn_keys)
        if self.counters["stage_errors"] > self._reported.get("stage_errors", 0):
            st.level, st.message = DiagnosticStatus.ERROR, f"stage error: {self.last_error}"
        elif warn_now:
            st.level, st.message = DiagnosticStatus.WARN, (f"rejected: {self.last_reject}" if self.last_reject
                                                           else "timeouts / stale inputs")
        else:
            st.level, st.message = DiagnosticStatus.OK, "running" if self.ready else "waiting for peers"
        kv = [KeyValue(key="ready", value=str(int(self.ready)))]
        kv += [KeyValue(key=k, value=str(v)) for k, v in self.counters.items()]
        kv += [KeyValue(key=f"rejected/{t}", value=str(n)) for t, n in sorted(self.rejected.items())]
        kv += [KeyValue(key="last_reject", value=self.last_reject)]
        kv += [KeyValue(key=k, value=v) for k, v in self.values.items()]
        st.values = kv
        self._reported = dict(self.counters)
        msg = DiagnosticArray(status=[st])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(msg)


def all_matched(subs: Sequence, pubs: Sequence) -> bool:
    """True when every subscription has a publisher and every publisher a subscriber."""
    return all(s.get_publisher_count() > 0 for s in subs) and all(p.get_subscription_count() > 0 for p in pubs)


# ============================================================================ lockstep
class FrameSync:
    """Collects the inputs of one frame (keyed by header stamp, integer ns) and fires `on_frame`
    once, when all `names` for that stamp have arrived and `extra_ready(slot)` agrees.
    Older incomplete frames are dropped (counted) when a newer one fires."""

    REWIND_NS = codec.NS_PER_S  # a stamp this far before the last frame = the clock restarted

    def __init__(self, names: Sequence[str], on_frame: Callable[[int, Dict[str, Any]], None],
                 extra_ready: Optional[Callable[[Dict[str, Any]], bool]] = None, max_pending: int = 64,
                 on_rewind: Optional[Callable[[], None]] = None):
        self.names = tuple(names)
        self.on_rewind = on_rewind
        self.rewinds = 0
        self.on_frame = on_frame
        self.extra_ready = extra_ready
        self.max_pending = max_pending
        self.pending: Dict[int, Dict[str, Any]] = {}
        self.arrived_wall: Dict[int, float] = {}
        self.last_fired: Optional[int] = None
        self.dropped = 0
        self.fired = 0
        self.busy_s = 0.0   # wall time spent in on_frame (decode of the last input not included)

    def put(self, name: str, stamp_ns: int, value: Any) -> None:
        if self.last_fired is not None and stamp_ns <= self.last_fired:
            if stamp_ns >= self.last_fired - self.REWIND_NS:
                return  # late duplicate of a frame already processed
            # the bridge was restarted (its run clock starts again at 1 s): start over
            self.pending.clear()
            self.arrived_wall.clear()
            self.last_fired = None
            self.rewinds += 1
            if self.on_rewind is not None:
                self.on_rewind()
        slot = self.pending.get(stamp_ns)
        if slot is None:
            slot = self.pending[stamp_ns] = {}
            self.arrived_wall[stamp_ns] = time.monotonic()
            if len(self.pending) > self.max_pending:
                oldest = min(self.pending)
                self._drop(oldest)
        slot[name] = value
        self._try(stamp_ns)

    def retry(self) -> None:
        for s in sorted(self.pending):
            self._try(s)

    def _try(self, stamp_ns: int) -> None:
        slot = self.pending.get(stamp_ns)
        if slot is None or len(slot) < len(self.names):
            return
        if self.extra_ready is not None and not self.extra_ready(slot):
            return
        for old in [s for s in self.pending if s < stamp_ns]:
            self._drop(old)
        del self.pending[stamp_ns]
        self.arrived_wall.pop(stamp_ns, None)
        self.last_fired = stamp_ns
        t0 = time.perf_counter()
        self.on_frame(stamp_ns, slot)
        self.busy_s += time.perf_counter() - t0
        self.fired += 1

    def _drop(self, stamp_ns: int) -> None:
        self.pending.pop(stamp_ns, None)
        self.arrived_wall.pop(stamp_ns, None)
        self.dropped += 1

    def take(self, stamp_ns: int) -> Optional[Dict[str, Any]]:
        """Remove a pending frame (e.g. answered by a watchdog) and mark it processed."""
        slot = self.pending.pop(stamp_ns, None)
        self.arrived_wall.pop(stamp_ns, None)
        if slot is not None:
            self.last_fired = max(stamp_ns, self.last_fired or stamp_ns)
        return slot


class RouteBook:
    """The latched route of the current episode (both halves of it: /sim/ego/route + route_info)."""

    def __init__(self):
        self.path = None
        self.info = None
        self.current: Optional[codec.RouteMsg] = None

    def put_path(self, msg) -> Optional[codec.RouteMsg]:
        self.path = msg
        return self._combine()

    def put_info(self, msg) -> Optional[codec.RouteMsg]:
        self.info = msg
        return self._combine()

    def _combine(self) -> Optional[codec.RouteMsg]:
        if self.path is None or self.info is None:
            return None
        if codec.header_ns(self.path) != codec.header_ns(self.info):
            return None  # the other half of this episode's route is on its way
        rm = codec.decode_route(self.path, self.info)  # may raise CodecError
        self.current = rm
        return rm

    def for_episode(self, episode: int, stamp_ns: Optional[int] = None) -> Optional[codec.RouteMsg]:
        """The route of `episode`, published at or before the frame stamp (not a previous run's)."""
        c = self.current
        if c is None or c.episode != episode or (stamp_ns is not None and c.stamp_ns > stamp_ns):
            return None
        return c


class PlanCache:
    """Decode /planning/trajectory/points; a re-published held plan (same layout and bytes) decodes
    to the same PlannedTrajectory object, exactly as the in-process stack hands it on."""

    def __init__(self):
        self.key, self.plan = None, None

    def decode(self, msg):
        key = (bytes(msg.data), msg.height, msg.width, msg.point_step, msg.row_step, msg.is_bigendian,
               tuple((f.name, f.offset, f.datatype, f.count) for f in msg.fields))
        if key == self.key:
            codec.check_frame(codec.schema("/planning/trajectory/points"), msg.header)
            return self.plan
        plan = codec.decode_plan(msg)
        self.key, self.plan = key, plan
        return plan


# ============================================================================ intra-process
class LocalBus:
    """In-process delivery between the nodes of one container (ros/container.py).

    rclcpp has intra-process communication; rclpy does not, so in a container every hop would
    still serialize, go through DDS and wake the node loop (five hops per frame). With the bus, a
    stage's output is handed to the process's subscribers of that topic synchronously, as the
    value itself (publish_value: no encode, no decode -- the objects the in-process stack passes
    from stage to stage), and its DDS message is encoded only when it goes to DDS: always for the
    container's output (/control/command), for an intermediate topic only while another process
    subscribes (RViz, Foxglove, `ros2 topic echo`), and published after the frame's cascade, so
    the command of frame k goes out first. Subscriptions to a topic some node of the process
    publishes are local only (an outside publisher on such a topic is not heard in a container);
    a topic from outside (the bridge's) has one DDS subscription per process, fanned out to the
    nodes and decoded once per decoder: /sim/ego/state is taken and decoded once, not four times.
    Measured (four interleaved A/B pairs, container p50): 3.0-3.7 ms with messages, 2.4-2.8 ms
    with values."""

    def __init__(self):
        self.subs: Dict[str, List[Callable[[Any], None]]] = {}
        self.published: Dict[str, int] = {}
        self.external: Dict[str, Any] = {}   # topic -> the process's one DDS subscription
        self.depth = 0                       # > 0 while a frame cascades through the local nodes
        self.deferred: List = []             # (DDS publisher, msg) held until the cascade ends
        self.time_source = None              # the one rclpy TimeSource that takes /clock here
        self.vsubs: Dict[str, List[Callable[[int, Any], None]]] = {}   # topic -> value callbacks
        self.decoded: Dict = {}                   # (id(msg), decoder) -> (msg, value), one cascade

    def share_clock(self, node) -> None:
        """One /clock subscription per process: rclpy gives every node with use_sim_time its own,
        and the bridge's /clock of frame k then costs five executor wake-ups in a container
        before the frame's data is taken. The first node's TimeSource keeps its subscription; a
        later node's is dropped and its clock attached to the first (TimeSource.attach_clock,
        rclpy's own mechanism for several clocks on one source). Node-private rclpy attributes:
        if they are not there (another rclpy), the node keeps its own subscription."""
        ts = getattr(node, "_time_source", None)
        if ts is None or getattr(ts, "_clock_sub", None) is None:
            return
        if self.time_source is None:
            self.time_source = ts
            return
        node.destroy_subscription(ts._clock_sub)
        ts._clock_sub = None
        self.time_source.attach_clock(node.get_clock())

    def _cascade(self, callbacks, *args) -> None:
        """Run local callbacks (a frame cascades through the nodes inside them); when the
        outermost cascade ends, drop its decode memo and publish the DDS copies it deferred."""
        self.depth += 1
        try:
            for cb in callbacks:
                cb(*args)
        finally:
            self.depth -= 1
        if self.depth == 0:
            self.decoded.clear()
            self.flush()

    def deliver(self, topic: str, msg) -> None:
        self._cascade(self.subs.get(topic, ()), msg)

    def deliver_value(self, topic: str, stamp_ns: int, value) -> None:
        """A local topic's value to its local subscribers, as the in-process stack hands it on
        (the same object: no encode, no decode)."""
        self._cascade(self.vsubs.get(topic, ()), stamp_ns, value)

    def decode_once(self, msg, decode):
        """A bridge message fanned out to several nodes is decoded once per decoder (the same
        codec function), not once per node; valid for the cascade the message started."""
        key = (id(msg), decode)
        if key not in self.decoded:
            self.decoded[key] = (msg, decode(msg))   # msg kept: its id stays unique meanwhile
        return self.decoded[key][1]

    @staticmethod
    def _wanted_on_dds(pub) -> bool:
        """Another process listens, or the topic is latched. Like rclcpp's intra-process manager,
        no DDS copy (serialisation, ~0.1 ms each) otherwise: a late joiner of a volatile topic
        would miss it anyway."""
        return pub.get_subscription_count() > 0 or pub.qos_profile.durability != DurabilityPolicy.VOLATILE

    def _send(self, pub, msg, local, data: bool) -> None:
        """The DDS copy goes out at once when nobody in this process consumes the topic and it is a
        data output (the container's output: /control/command); every other DDS publish made
        during a cascade waits for its end, so serializing the observability topics (Path, graph,
        markers, ...) never delays the command."""
        if self.depth > 0 and (local or not data):
            self.deferred.append((pub, msg))
        else:
            pub.publish(msg)

    def publish_value(self, topic: str, pub, stamp_ns: int, value, encode, data: bool) -> None:
        """Like publish(), for a stage's output value: the local subscribers get the value itself;
        the message is encoded only when it goes to DDS -- always for a topic nobody in this
        process consumes (the command), else only while another process subscribes."""
        local = self.vsubs.get(topic)
        # encoded before the local subscribers can touch the value
        msg = encode(stamp_ns, value) if (not local or self._wanted_on_dds(pub)) else None
        if local:
            self.deliver_value(topic, stamp_ns, value)
        if msg is not None:
            self._send(pub, msg, local, data)

    def publish(self, topic: str, pub, msg, data: bool) -> None:
        """A ready message: local subscribers first, then the DDS copy (_send)."""
        local = self.subs.get(topic)
        if local:
            self.deliver(topic, msg)
        self._send(pub, msg, local, data)

    def flush(self) -> None:
        while self.deferred:
            pub, msg = self.deferred.pop(0)
            if self._wanted_on_dds(pub):
                pub.publish(msg)


class StagePublisher:
    """What PipelineNode.publisher returns: `publish_value(stamp_ns, value, encode)` encodes and
    publishes (a node process); `publish(msg)` for a ready message."""

    def __init__(self, pub):
        self.pub = pub

    def publish_value(self, stamp_ns: int, value, encode: Callable[[int, Any], Any]) -> None:
        self.pub.publish(encode(stamp_ns, value))

    def publish(self, msg) -> None:
        self.pub.publish(msg)

    def __getattr__(self, name):
        return getattr(self.pub, name)


class _BusPublisher(StagePublisher):
    """In a container: values go to the process-local subscribers first (LocalBus)."""

    def __init__(self, bus: LocalBus, topic: str, pub, data: bool):
        super().__init__(pub)
        self.bus, self.topic, self.data = bus, topic, data
        bus.published[topic] = bus.published.get(topic, 0) + 1

    def publish_value(self, stamp_ns: int, value, encode: Callable[[int, Any], Any]) -> None:
        self.bus.publish_value(self.topic, self.pub, stamp_ns, value, encode, self.data)

    def publish(self, msg) -> None:
        self.bus.publish(self.topic, self.pub, msg, self.data)

    def get_subscription_count(self) -> int:
        return self.pub.get_subscription_count() + len(self.bus.subs.get(self.topic, ()))


class _BusSubscription:
    def __init__(self, bus: LocalBus, topic: str):
        self.bus, self.topic = bus, topic

    def get_publisher_count(self) -> int:
        ext = self.bus.external.get(self.topic)
        return ext.get_publisher_count() if ext is not None else self.bus.published.get(self.topic, 0)


_BUS: Optional[LocalBus] = None


def enable_local_bus() -> LocalBus:
    """Process-wide: nodes created after this call deliver to each other in-process."""
    global _BUS
    if _BUS is None:
        _BUS = LocalBus()
    return _BUS


# ============================================================================ node base
class PipelineNode(LoopNode):
    """A stage node: subscriptions that decode (rejects counted, never raised), a FrameSync, a
    Diagnostics reporter and readiness from matched publishers/subscribers."""

    def __init__(self, name: str):
        super().__init__(name)
        if _BUS is not None:
            _BUS.share_clock(self)
        self.adopt_clock()
        period = declare(self, "diagnostics_period_s", 1.0, "[s] wall-clock period of /diagnostics", lo=0.05, hi=60.0)
        declare_busy_poll(self)
        self.diag = Diagnostics(self, period_s=period, warn_keys=self.warn_keys())
        self._data_subs: List = []
        self._data_pubs: List = []
        self.diag.set_ready_fn(lambda: all_matched(self._data_subs, self._data_pubs))

    def warn_keys(self) -> Sequence[str]:
        return ()

    # ---- helpers ---------------------------------------------------------------------------
    def publisher(self, topic: str, data: bool = True):
        pub = create_publisher(self, topic)
        pub = StagePublisher(pub) if _BUS is None else _BusPublisher(_BUS, topic, pub, data)
        if data:
            self._data_pubs.append(pub)
        return pub

    def subscribe(self, topic: str, decode: Callable[[Any], Any], on_value: Callable[[int, Any], None]):
        """Subscribe with the schema's type and QoS; decode; on_value(stamp_ns, value); count
        rejects; never raise. In a container a topic published in the process arrives as the
        publishing stage's value (no decode), a bridge topic is decoded once per decoder."""
        sch = codec.schema(topic)
        raw = codec.takes_raw(sch)

        def cb(msg, _topic=topic):
            try:
                if raw and isinstance(msg, bytes):  # a raw take; a local ready message is a message
                    msg = sch.from_cdr(msg) if _BUS is None else _BUS.decode_once(msg, sch.from_cdr)
                value = decode(msg) if _BUS is None else _BUS.decode_once(msg, decode)
                stamp = codec.header_ns(msg)
            except CodecError as e:
                self.diag.reject(_topic, e)
                return
            vcb(stamp, value)

        def vcb(stamp_ns: int, value, _topic=topic):
            try:
                on_value(stamp_ns, value)
            except CodecError as e:
                self.diag.reject(_topic, e)

        if _BUS is not None:
            if not _BUS.published.get(topic) and topic not in _BUS.external:
                # one DDS subscription per topic and process, fanned out to the local callbacks
                _BUS.external[topic] = data_loop().subscribe(
                    self, sch.msg_class(), topic, lambda m, _t=topic: _BUS.deliver(_t, m), sch.qos_profile(), raw=raw)
            _BUS.subs.setdefault(topic, []).append(cb)
            _BUS.vsubs.setdefault(topic, []).append(vcb)
            sub = _BusSubscription(_BUS, topic)
        else:
            sub = data_loop().subscribe(self, sch.msg_class(), topic, cb, sch.qos_profile(), raw=raw)
        self._data_subs.append(sub)
        return sub

    def guarded(self, fn: Callable[[], Any]) -> Any:
        """Run a stage call; an exception is counted and reported (ERROR) and the frame skipped."""
        try:
            return fn()
        except Exception as e:  # noqa: BLE001 - a node must keep running
            self.diag.stage_error(e)
            return None


def checked(decode: Callable[[Any], Any]) -> Callable[[Any], Any]:
    """A decoder that only validates (CodecError on bad input) and hands on the message itself."""
    def run(msg):
        decode(msg)
        return msg
    return run


# ============================================================================ main()
class RoutedPipelineNode(PipelineNode):
    """A stage node that also needs the episode's route (planner, controller): the latched
    /sim/ego/route + /sim/ego/route_info pair, kept per episode in a RouteBook."""

    def subscribe_routes(self) -> None:
        self.routes = RouteBook()
        self.subscribe("/sim/ego/route", lambda m: m, lambda s, m: self._route(self.routes.put_path(m)))
        self.subscribe("/sim/ego/route_info", checked(codec.decode_route_info),
                       lambda s, m: self._route(self.routes.put_info(m)))

    def _route_for(self, ego):
        return self.routes.for_episode(ego.episode, ego.stamp_ns)

    def _rewind(self) -> None:
        self.episode = None
        self.get_logger().warning("frame stamps went back (the bridge restarted): stage reset at the next frame")

    def _route(self, rm) -> None:
        if rm is not None:        # a complete route arrived: frames waiting for it may fire now
            self.sync.retry()


def run_node(factory: Callable[[], Node], args: Optional[List[str]] = None, spin: Optional[Callable] = None) -> int:
    """ros2/examples pattern; parameter errors exit 2 with a message naming the parameter."""
    node = None
    rc = 0
    # DDS stays on this machine unless the user explicitly asks for more (network rule)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    try:
        rclpy.init(args=args)
        node = factory()
        rc = spin_node([node], body=None if spin is None else (lambda: spin(node)))
    except ParameterError as e:
        name = getattr(node, "get_name", lambda: factory.__name__)() if node else _node_name(factory)
        print(f"[{name}] {e}", file=sys.stderr, flush=True)
        rc = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # rclpy's RCLError: SIGINT shut the context down while the event loop was building its wait
        # set (seen at the end of a launcher run); after a shutdown that is a clean stop
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return rc


def _node_name(factory) -> str:
    return getattr(factory, "NODE_NAME", getattr(factory, "__name__", "node"))
