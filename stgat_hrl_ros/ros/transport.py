"""How a node process moves messages: its one event loop and, in a container, the in-process bus.
Nodes reach both through this module only.

The event loop (`event_loop()`, one per process) is chosen by every node's `executor` parameter:
- "dataloop" (the default): ros/dataloop.py takes the frame-carrying subscriptions from one fixed
  rclpy wait set and answers parameter services from a second one (its docstring says why there is
  a custom loop at all);
- "rclpy": `ExecutorLoop`, rclpy's own SingleThreadedExecutor spinning the process's nodes (the
  standard way; the same callbacks, in the same thread, in arrival order).
Both run steady-clock hooks between waits (`every`: Diagnostics' reports and readiness checks, the
controller's stale-input watchdog), so a node is the same code on either, and both can poll before
they block (`busy_poll`). A user's own `node.create_timer` / `node.create_subscription` on a node
run on either loop (the DataLoop serves them, ros/dataloop.py); steady-clock work of the project
uses `event_loop().every(period_s, fn, owner=node)`.

The local bus (ros/localbus.py) exists only in a container (ros/nodes/container.py calls
`enable_local_bus()` before it builds the nodes): `publisher` and `subscribe` below then hand a
stage's output to the process's other stages as the value itself; without a bus they are ordinary
DDS publishers and subscriptions.
"""
from __future__ import annotations

import math
import time
from typing import Any, Callable, List, Optional

import rclpy
from rclpy.node import Node

from .codecs.primitives import header_ns
from .codecs.schema import CodecError, schema, takes_raw

EXECUTORS = ("dataloop", "rclpy")


# ============================================================================ event loop
class _Hook:
    __slots__ = ("period", "fn", "due", "owner", "active")

    def __init__(self, period: float, fn: Callable[[], None], owner):
        self.period, self.fn, self.owner, self.active = period, fn, owner, True
        self.due = time.monotonic() + period

    def cancel(self) -> None:
        self.active = False


class EventLoop:
    """What both event loops share: steady-clock hooks, optional polling before a blocking wait,
    spin_once / spin. A subclass says how messages are waited for and taken (_wait_and_take) and
    how subscriptions and nodes join the loop (subscribe, adopt, serve, _forget_entities)."""

    kind = ""

    def __init__(self, context=None):
        self.context = context or rclpy.get_default_context()
        self._handle = self.context.handle
        self._hooks: List[_Hook] = []
        self.busy_poll_s = 0.0                # [s] poll this long before blocking (busy_poll)

    def busy_poll(self, seconds: float) -> None:
        """Poll (zero-timeout waits) for up to `seconds` [s] before each blocking wait, the largest
        value any node of the process asked for. A process that blocks sleeps its CPU between
        frames; on the development machine, when the host was quiet, the wake-up and the cold caches after it cost
        ~0.6 ms per frame in the container (bench graph); on a contended host polling gained
        nothing measurable, and six polling processes on two cores lost 1.3-1.9 ms. Off by default
        (`busy_poll_us` parameter, launcher option)."""
        if not (seconds >= 0 and math.isfinite(seconds)):
            raise ValueError(f"busy-poll time must be >= 0 s, got {seconds}")
        self.busy_poll_s = max(self.busy_poll_s, float(seconds))

    def stale(self) -> bool:
        """The rclpy context this loop was made for is gone (shut down / re-initialised)."""
        return not self.context.ok() or self.context.handle is not self._handle

    def every(self, period_s: float, fn: Callable[[], None], owner=None) -> _Hook:
        """Call fn every period_s [s] of steady time (first call one period from now)."""
        if not (period_s > 0 and math.isfinite(period_s)):
            raise ValueError(f"hook period must be a positive number of seconds, got {period_s}")
        h = _Hook(float(period_s), fn, owner)
        self._hooks.append(h)
        return h

    def forget(self, node=None, sub=None) -> None:
        """Drop a subscription, or everything a node registered (before it is destroyed)."""
        self._forget_entities(node, sub)
        if node is not None:
            for h in self._hooks:
                if h.owner is node:
                    h.cancel()
        self._hooks = [h for h in self._hooks if h.active]

    def spin_once(self, timeout_sec: float) -> int:
        """Wait up to timeout_sec [s] (less if a hook is due), run the callbacks of the messages
        that arrived and the hooks that are due. Returns the number of messages taken."""
        now = time.monotonic()
        due = min((h.due for h in self._hooks if h.active), default=math.inf)
        wait = max(0.0, min(float(timeout_sec), due - now))
        n = self._poll(min(wait, self.busy_poll_s)) if self.busy_poll_s > 0 else 0
        if not n:
            n = self._wait_and_take(max(0.0, wait - self.busy_poll_s))
        if self._hooks:
            now = time.monotonic()
            for h in list(self._hooks):
                if h.active and now >= h.due:
                    # fixed rate without bursts after a long callback
                    h.due = max(h.due + h.period, now)
                    h.fn()
            self._hooks = [h for h in self._hooks if h.active]
        return n

    def _poll(self, seconds: float) -> int:
        """Poll (see busy_poll): zero-timeout waits until something came or `seconds` [s] passed.
        A zero-timeout rmw wait still parks the thread for the kernel's timer slack (~60 us a call
        here, ~25 % on-CPU), which keeps the process from a deep sleep without starving the DDS
        threads; a tight loop of takes instead (100 % CPU) gave a worse p99 (bench graph, 2 runs each)."""
        end = time.perf_counter() + seconds
        while True:
            n = self._wait_and_take(0.0)
            if n or time.perf_counter() >= end:
                return n

    def spin(self) -> None:
        """Until the context shuts down (Ctrl-C, rclpy.shutdown)."""
        while self.context.ok():
            self.spin_once(0.5)

    # ---------------------------------------------------------------- per loop kind
    def subscribe(self, node: "LoopNode", msg_class, topic: str, callback: Callable, qos, raw: bool = False):
        """node.create_subscription(...), taken by this loop (raw: the callback gets the bytes)."""
        raise NotImplementedError

    def adopt(self, node: "LoopNode", sub, late: bool = False):
        """Take over an existing subscription of `node` (e.g. its TimeSource's /clock)."""
        raise NotImplementedError

    def serve(self, node: Node) -> None:
        """Answer `node`'s services (its parameter services) from this loop."""
        raise NotImplementedError

    @property
    def subscriptions(self) -> List:
        raise NotImplementedError

    def _forget_entities(self, node, sub) -> None:
        raise NotImplementedError

    def _wait_and_take(self, wait: float) -> int:
        raise NotImplementedError


class ExecutorLoop(EventLoop):
    """executor "rclpy": rclpy's SingleThreadedExecutor takes every subscription, service and
    timer of the process's nodes (they stay visible to it), one callback per spin_once, with this
    loop's steady-clock hooks run between its waits."""

    kind = "rclpy"

    def __init__(self, context=None):
        super().__init__(context)
        from rclpy.executors import SingleThreadedExecutor

        self.executor = SingleThreadedExecutor(context=self.context)
        self._subs: List = []                 # (subscription, owner node)
        self._taken = 0                       # messages delivered through subscribe()

    def _add(self, node: Node) -> None:
        if node not in self.executor.get_nodes():
            self.executor.add_node(node)

    def subscribe(self, node, msg_class, topic, callback, qos, raw=False):
        def counted(msg, _cb=callback):
            self._taken += 1
            _cb(msg)

        return self.adopt(node, node.create_subscription(msg_class, ros_name(topic), counted, qos, raw=raw))

    def adopt(self, node, sub, late=False):
        # `late` (run after a frame's data when both are ready): the executor keeps its own order
        if all(s is not sub for s, _ in self._subs):
            self._subs.append((sub, node))
        self._add(node)
        return sub

    def serve(self, node) -> None:
        self._add(node)

    @property
    def subscriptions(self) -> List:
        return [s for s, _ in self._subs]

    def _forget_entities(self, node, sub) -> None:
        self._subs = [(s, o) for s, o in self._subs if s is not sub and (node is None or o is not node)]
        if node is not None and node in self.executor.get_nodes():
            self.executor.remove_node(node)

    def _wait_and_take(self, wait: float) -> int:
        n0 = self._taken
        self.executor.spin_once(timeout_sec=wait)
        return self._taken - n0


_KIND = EXECUTORS[0]
_LOOP: Optional[EventLoop] = None


def use_executor(kind: str) -> None:
    """Make `kind` (EXECUTORS) this process's event loop. ValueError if the process already runs
    the other kind: every node of a process shares its loop."""
    global _KIND
    if kind not in EXECUTORS:
        raise ValueError(f"executor must be one of {EXECUTORS}, got {kind!r}")
    if _LOOP is not None and not _LOOP.stale() and _LOOP.kind != kind:
        raise ValueError(f"this process already runs the {_LOOP.kind!r} event loop; every node of a process "
                         f"must use the same executor")
    _KIND = kind


def event_loop() -> EventLoop:
    """The process's event loop (a new one after rclpy was shut down and initialised again)."""
    global _LOOP
    if _LOOP is None or _LOOP.stale():
        if _KIND == "rclpy":
            _LOOP = ExecutorLoop()
        else:
            from .dataloop import DataLoop

            _LOOP = DataLoop()
    return _LOOP


class LoopNode(Node):
    """A Node whose loop-taken subscriptions are invisible to rclpy executors (an executor iterates
    `node.subscriptions` to build its wait set); with executor "rclpy" none are hidden."""

    def __init__(self, *args, **kwargs):
        self.loop_subs = set()
        super().__init__(*args, **kwargs)

    @property
    def subscriptions(self):
        hidden = getattr(self, "loop_subs", ())
        return [s for s in super().subscriptions if s not in hidden]

    def adopt_clock(self) -> None:
        """Give this node's /clock subscription (TimeSource, use_sim_time) to the event loop."""
        ts = getattr(self, "_time_source", None)
        sub = getattr(ts, "_clock_sub", None)
        if sub is not None and sub not in self.loop_subs:
            event_loop().adopt(self, sub, late=True)

    def destroy_timer(self, timer) -> bool:
        if _LOOP is not None:
            _LOOP.forget(sub=timer)
        return super().destroy_timer(timer)

    def destroy_subscription(self, subscription) -> bool:
        self.loop_subs.discard(subscription)
        if _LOOP is not None:
            _LOOP.forget(sub=subscription)
        return super().destroy_subscription(subscription)

    def destroy_node(self) -> None:
        if _LOOP is not None:
            _LOOP.forget(node=self)
        self.loop_subs = set()
        super().destroy_node()


def ignore_stop_signals() -> None:
    """SIGINT / SIGTERM ignored from here on (main thread only): once a node process stops, a second
    signal (a launch parent signals the process group, then each process) must not interrupt its
    teardown -- it raised out of destroy_node, and could leave the event loop's entities half
    forgotten so that rclpy's destroy_node waited on them for good."""
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)


def spin_node(nodes, body: Optional[Callable[[], int]] = None) -> int:
    """Run `nodes` on the process's event loop: their services answered from it, then the loop
    until shutdown -- or `body` (the bridge's episode loop, which spins the loop itself)."""
    loop = event_loop()
    nodes = list(nodes)
    for n in nodes:
        loop.serve(n)
    try:
        if body is not None:
            return int(body() or 0)
        loop.spin()
        return 0
    finally:
        ignore_stop_signals()      # before the loop forgets the nodes: the stop has begun
        for n in nodes:
            loop.forget(node=n)


# ============================================================================ publishers, subscriptions
def ros_name(topic: str) -> str:
    """The name a node publishes / subscribes `topic` (msg_schemas/' absolute names) under: relative,
    so a node started in a namespace (`-r __ns:=/car1`) uses /car1/sim/objects; without one it is
    the same /sim/objects. The schemas, the codecs and the in-process bus keep the absolute name."""
    return topic[1:] if topic.startswith("/") else topic


def create_publisher(node: Node, topic: str, msg_class=None, qos=None):
    """node.create_publisher with the schema's type and QoS and no QoS-event handlers. rclpy gives
    every publisher two (incompatible QoS / type) that an executor puts in every wait set and
    polls on every wake-up, the larger part of a wake-up's Python cost with a container's 30 or so
    entities. The subscriber side keeps its handlers, so a tool attaching with incompatible QoS
    still warns there, where the user is looking."""
    from rclpy.event_handler import PublisherEventCallbacks

    sch = schema(topic) if msg_class is None or qos is None else None
    return node.create_publisher(msg_class or sch.msg_class(), ros_name(topic), qos or sch.qos_profile(),
                                 event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))


_BUS = None   # the process's LocalBus (ros/localbus.py) in a container, else None


def enable_local_bus():
    """Process-wide: stage nodes created after this call deliver to each other in-process."""
    global _BUS
    if _BUS is None:
        from .localbus import LocalBus

        _BUS = LocalBus()
    return _BUS


def local_bus():
    """The process's LocalBus, None outside a container."""
    return _BUS


def publisher(node: Node, topic: str, data: bool = True):
    """A stage output: `publish_value(stamp_ns, value, encode)` / `publish(msg)` (localbus.StagePublisher;
    in a container the process's subscribers get the value first). data: the topic carries frames
    (the container's output goes to DDS at once; observability topics after the frame's cascade)."""
    from .localbus import BusPublisher, StagePublisher

    pub = create_publisher(node, topic)
    return StagePublisher(pub) if _BUS is None else BusPublisher(_BUS, topic, pub, data)


def subscribe(node: LoopNode, topic: str, decode: Callable[[Any], Any], on_value: Callable[[int, Any], None],
              on_reject: Callable[[str, Exception], None], depth: Optional[int] = None):
    """Subscribe with the schema's type and QoS (depth: a deeper reader history than the schema's,
    which is the writer's too) on the process's event loop; decode;
    on_value(stamp_ns, value); a CodecError goes to on_reject(topic, error), never raised. A
    records topic is taken as serialized bytes (codecs.cdr). In a container a topic published in
    the process arrives as the publishing stage's value (no decode), and a topic from outside (the
    bridge's) has one DDS subscription per process, fanned out and decoded once per decoder."""
    sch = schema(topic)
    raw = takes_raw(sch)
    bus = _BUS
    qos = sch.qos_profile()
    if depth is not None:
        qos.depth = max(qos.depth, int(depth))

    def cb(msg):
        try:
            if raw and isinstance(msg, bytes):  # a raw take; a local ready message is a message
                msg = sch.from_cdr(msg) if bus is None else bus.decode_once(msg, sch.from_cdr)
            value = decode(msg) if bus is None else bus.decode_once(msg, decode)
            stamp = header_ns(msg)
        except CodecError as e:
            on_reject(topic, e)
            return
        vcb(stamp, value)

    def vcb(stamp_ns: int, value):
        try:
            on_value(stamp_ns, value)
        except CodecError as e:
            on_reject(topic, e)

    if bus is None:
        return event_loop().subscribe(node, sch.msg_class(), topic, cb, qos, raw=raw)
    from .localbus import BusSubscription

    if not bus.published.get(topic) and topic not in bus.external:
        # one DDS subscription per topic and process, fanned out to the local callbacks
        bus.external[topic] = event_loop().subscribe(
            node, sch.msg_class(), topic, lambda m, _t=topic: bus.deliver(_t, m), qos, raw=raw)
    bus.subs.setdefault(topic, []).append(cb)
    bus.vsubs.setdefault(topic, []).append(vcb)
    return BusSubscription(bus, topic)
