"""The nodes' event loop: frame subscriptions, /clock and the nodes' periodic checks on one fixed
wait set, in the main thread; parameter services polled on a second one. No rclpy executor.

Why not rclpy's executor for the data path: every wake-up of `SingleThreadedExecutor.spin_once`
rebuilds its wait set in Python from every entity of every node it spins (six parameter services
per node, timers, guard conditions, ...). Measured on this machine under load: 0.53 ms per wake for
one bare node, 2.75 ms for the container's five stage nodes, against 0.13-0.19 ms for rclpy's own
wait set (the one `rclpy.wait_for_message` uses) holding five subscriptions. A frame wakes every
process of the graph once or twice, so the executor was most of the graph's latency.

`DataLoop` (one per process, `data_loop()`):
- takes the subscriptions that carry frames (PipelineNode.subscribe, LocalBus's external
  subscriptions, the bridge's /control/command and /diagnostics) and the process's /clock
  subscription. They are created on their node as usual, so `ros2 node info` / `ros2 topic info`
  show them under that node; `LoopNode.subscriptions` hides them from executors, so exactly one
  party ever takes from them;
- runs periodic hooks on the steady clock between waits (Diagnostics' 1 Hz report and readiness
  check, the controller's stale-input watchdog), so every callback of the data path runs in one
  thread, in arrival order, with no locks;
- when several messages are ready at once, runs the callbacks of `late` subscriptions (the
  /clock of every LoopNode) after the others, so a frame's data is not kept waiting;
- optionally polls before it blocks (`busy_poll`, the nodes' `busy_poll_us`), off by default;
- answers the nodes' parameter services every 0.1 s from their own small wait set
  (`serve`, `spin_node`). There is no rclpy executor in a node process any more: a user's
  rclpy timer added to one of these nodes would not fire (use `data_loop().every`).
"""
from __future__ import annotations

import math
import time
from typing import Callable, Iterable, List, Optional

import rclpy
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerGuardCondition

SERVICE_PERIOD_S = 0.1   # [s] how often the loop answers parameter-service requests


class _Hook:
    __slots__ = ("period", "fn", "due", "owner", "active")

    def __init__(self, period: float, fn: Callable[[], None], owner):
        self.period, self.fn, self.owner, self.active = period, fn, owner, True
        self.due = time.monotonic() + period

    def cancel(self) -> None:
        self.active = False


class DataLoop:
    """Subscriptions taken from one rclpy wait set plus steady-clock hooks (see module doc)."""

    def __init__(self, context=None):
        self.context = context or rclpy.get_default_context()
        self._handle = self.context.handle
        self._subs: List = []                 # (subscription, callback, owner node); late ones last
        self._late = set()                    # subscriptions whose callbacks run after the others
        self._hooks: List[_Hook] = []
        self._ws = None
        self._gc: Optional[SignalHandlerGuardCondition] = None
        self._served: List[Node] = []         # nodes whose services this loop answers
        self._service_hook: Optional[_Hook] = None
        self.busy_poll_s = 0.0                # [s] poll this long before blocking (busy_poll)

    def busy_poll(self, seconds: float) -> None:
        """Poll the wait set (wait(0)) for up to `seconds` [s] before each blocking wait, the
        largest value any node of the process asked for. A process that blocks sleeps its CPU
        between frames; on this VM, when the host was quiet, the wake-up and the cold caches after
        it cost ~0.6 ms per frame in the container (bench graph); on a contended host polling
        gained nothing measurable, and six polling processes on two cores lost 1.3-1.9 ms. Off by
        default (`busy_poll_us` parameter, launcher option)."""
        if not (seconds >= 0 and math.isfinite(seconds)):
            raise ValueError(f"busy-poll time must be >= 0 s, got {seconds}")
        self.busy_poll_s = max(self.busy_poll_s, float(seconds))

    def stale(self) -> bool:
        """The rclpy context this loop was made for is gone (shut down / re-initialised)."""
        return not self.context.ok() or self.context.handle is not self._handle

    # ---------------------------------------------------------------- registration
    def subscribe(self, node: "LoopNode", msg_class, topic: str, callback: Callable, qos, raw: bool = False):
        """node.create_subscription(...), taken by this loop instead of an executor (raw: the
        callback gets the serialized bytes)."""
        return self.adopt(node, node.create_subscription(msg_class, topic, callback, qos, raw=raw))

    def adopt(self, node: "LoopNode", sub, late: bool = False):
        """Take over an existing subscription of `node` (e.g. its TimeSource's /clock). late: when
        several messages are ready at once, this one's callback runs after the others' (the bridge
        publishes /clock right after a frame's data; the frame should not wait for it)."""
        node.loop_subs.add(sub)
        entry = (sub, sub.callback, node)
        if late:
            self._late.add(sub)
            self._subs.append(entry)
        else:
            first_late = next((i for i, (s, _, _) in enumerate(self._subs) if s in self._late), len(self._subs))
            self._subs.insert(first_late, entry)
        self._ws = None
        return sub

    def every(self, period_s: float, fn: Callable[[], None], owner=None) -> _Hook:
        """Call fn every period_s [s] of steady time (first call one period from now)."""
        if not (period_s > 0 and math.isfinite(period_s)):
            raise ValueError(f"hook period must be a positive number of seconds, got {period_s}")
        h = _Hook(float(period_s), fn, owner)
        self._hooks.append(h)
        return h

    def forget(self, node=None, sub=None) -> None:
        """Drop a subscription, or everything a node registered (before it is destroyed)."""
        keep = [(s, cb, o) for s, cb, o in self._subs if s is not sub and (node is None or o is not node)]
        if len(keep) != len(self._subs):
            self._subs, self._ws = keep, None
            self._late &= {s for s, _, _ in keep}
        if node is not None:
            self._served = [n for n in self._served if n is not node]
            for h in self._hooks:
                if h.owner is node:
                    h.cancel()
        self._hooks = [h for h in self._hooks if h.active]

    def serve(self, node: Node, period_s: float = SERVICE_PERIOD_S) -> None:
        """Answer `node`'s services (its parameter services: `ros2 param get/set/list`) from this
        loop, polled every period_s [s] on their own wait set, so the frame path's wait set stays
        small and no second thread is needed (an idle executor thread beside the loop still cost
        p99 30-50 ms here, GIL hand-overs)."""
        if node not in self._served:
            self._served.append(node)
        if self._service_hook is None or not self._service_hook.active:
            self._service_hook = self.every(period_s, self._serve_services)

    def _serve_services(self) -> None:
        srvs = [srv for n in self._served for srv in n.services]
        if not srvs:
            return
        ws = _rclpy.WaitSet(0, 0, 0, 0, len(srvs), 0, self.context.handle)
        ws.clear_entities()
        for srv in srvs:
            ws.add_service(srv.handle)
        ws.wait(0)
        ready = ws.get_ready_entities("service")
        for srv in srvs:
            if srv.handle.pointer in ready:
                with srv.handle:
                    request, header = srv.handle.service_take_request(srv.srv_type.Request)
                if header is not None:
                    srv.send_response(srv.callback(request, srv.srv_type.Response()), header)

    @property
    def subscriptions(self) -> List:
        return [s for s, _, _ in self._subs]

    # ---------------------------------------------------------------- running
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

    def _take(self, s, cb) -> int:
        with s.handle:
            got = s.handle.take_message(s.msg_type, s.raw)
        if got is None:
            return 0
        cb(got[0])
        return 1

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

    def _wait_and_take(self, wait: float) -> int:
        if self._ws is None:
            if self._gc is None:
                self._gc = SignalHandlerGuardCondition(self.context)
            self._ws = _rclpy.WaitSet(len(self._subs), 1, 0, 0, 0, 0, self.context.handle)
        ws = self._ws
        ws.clear_entities()
        subs = self._subs
        for s, _, _ in subs:
            ws.add_subscription(s.handle)
        ws.add_guard_condition(self._gc.handle)
        ws.wait(int(wait * 1e9))
        n = 0
        ready = ws.get_ready_entities("subscription")
        if ready:
            for s, cb, _ in subs:
                if s.handle.pointer in ready:
                    n += self._take(s, cb)
        return n

    def spin(self) -> None:
        """Until the context shuts down (Ctrl-C, rclpy.shutdown)."""
        while self.context.ok():
            self.spin_once(0.5)


class LoopNode(Node):
    """A Node whose loop-taken subscriptions are invisible to rclpy executors (the executor
    iterates `node.subscriptions` to build its wait set)."""

    def __init__(self, *args, **kwargs):
        self.loop_subs = set()
        super().__init__(*args, **kwargs)

    @property
    def subscriptions(self):
        hidden = getattr(self, "loop_subs", ())
        return [s for s in super().subscriptions if s not in hidden]

    def adopt_clock(self) -> None:
        """Take this node's /clock subscription (TimeSource, use_sim_time) into the data loop."""
        ts = getattr(self, "_time_source", None)
        sub = getattr(ts, "_clock_sub", None)
        if sub is not None and sub not in self.loop_subs:
            data_loop().adopt(self, sub, late=True)

    def destroy_subscription(self, subscription) -> bool:
        if subscription in self.loop_subs:
            self.loop_subs.discard(subscription)
            data_loop().forget(sub=subscription)
        return super().destroy_subscription(subscription)

    def destroy_node(self) -> None:
        if _LOOP is not None:
            _LOOP.forget(node=self)
        self.loop_subs = set()
        super().destroy_node()


_LOOP: Optional[DataLoop] = None


def data_loop() -> DataLoop:
    """The process's DataLoop (a new one after rclpy was shut down and initialised again)."""
    global _LOOP
    if _LOOP is None or _LOOP.stale():
        _LOOP = DataLoop()
    return _LOOP


def spin_node(nodes: Iterable[Node], body: Optional[Callable[[], int]] = None) -> int:
    """Run `nodes` on the process's data loop: their services answered from it, then the loop
    until shutdown -- or `body` (the bridge's episode loop, which spins the data loop itself)."""
    loop = data_loop()
    nodes = list(nodes)
    for n in nodes:
        loop.serve(n)
    try:
        if body is not None:
            return int(body() or 0)
        loop.spin()
        return 0
    finally:
        for n in nodes:
            loop.forget(node=n)
