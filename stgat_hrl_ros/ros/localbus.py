"""The container's in-process delivery (LocalBus) and the stage publishers / subscriptions built
on it; nodes reach it through ros/transport.py (publisher, subscribe, enable_local_bus)."""
from __future__ import annotations

from typing import Any, Callable, Dict, List

from rclpy.qos import DurabilityPolicy


class LocalBus:
    """In-process delivery between the nodes of one container (ros/nodes/container.py).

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
    """What transport.publisher returns: `publish_value(stamp_ns, value, encode)` encodes and
    publishes (a node process); `publish(msg)` for a ready message."""

    def __init__(self, pub):
        self.pub = pub

    def publish_value(self, stamp_ns: int, value, encode: Callable[[int, Any], Any]) -> None:
        self.pub.publish(encode(stamp_ns, value))

    def publish(self, msg) -> None:
        self.pub.publish(msg)

    def __getattr__(self, name):
        return getattr(self.pub, name)


class BusPublisher(StagePublisher):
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


class BusSubscription:
    """What transport.subscribe returns in a container: readiness of a topic the process takes."""

    def __init__(self, bus: LocalBus, topic: str):
        self.bus, self.topic = bus, topic

    def get_publisher_count(self) -> int:
        ext = self.bus.external.get(self.topic)
        return ext.get_publisher_count() if ext is not None else self.bus.published.get(self.topic, 0)
