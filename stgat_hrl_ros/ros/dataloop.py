"""executor "dataloop" (the default event loop, ros/transport.py): frame subscriptions, /clock
and the nodes' periodic checks on one fixed wait set, in the main thread; parameter services
polled on a second one. No rclpy executor.

Why a custom loop: every wake-up of rclpy's `SingleThreadedExecutor.spin_once` rebuilds its wait
set in Python from every entity of every node it spins (six parameter services per node, timers,
guard conditions, ...). Measured on this machine under load: 0.53 ms per wake for one bare node,
2.75 ms for the container's five stage nodes, against 0.13-0.19 ms for rclpy's own wait set (the
one `rclpy.wait_for_message` uses) holding five subscriptions. A frame wakes every process of the
graph once or twice, so the executor was most of the graph's latency. The cost: this module is
written against rclpy's private `rclpy.impl` API (its WaitSet and the entities' handles), so an
rclpy release may break it; executor "rclpy" (transport.ExecutorLoop) is the standard executor
for that case and the tests run the graph on both.

`DataLoop` (one per process, transport.event_loop()):
- takes the subscriptions that carry frames (transport.subscribe, the local bus's external
  subscriptions, the bridge's /control/command and /diagnostics) and the process's /clock
  subscription. They are created on their node as usual, so `ros2 node info` / `ros2 topic info`
  show them under that node; `LoopNode.subscriptions` hides them from executors, so exactly one
  party ever takes from them;
- runs the loop's steady-clock hooks between waits (transport.EventLoop.every), so every callback
  of the data path runs in one thread, in arrival order, with no locks;
- when several messages are ready at once, runs the callbacks of `late` subscriptions (the
  /clock of every LoopNode) after the others, so a frame's data is not kept waiting;
- answers the nodes' services (their parameter services, and a user's) every 0.1 s from their
  own small wait set (`serve`);
- serves what a user adds to a node (`node.create_timer`, `node.create_subscription` on a
  LoopNode of this process): found at that 0.1 s poll, the subscriptions are taken like the
  frame's (callback with the message, or with message and MessageInfo), the timers join the main
  wait set, so rcl wakes the loop when one is due (on the node's clock: sim time follows /clock)
  and its callback runs in this thread between messages. Service clients and actions need an
  executor's futures: run such a node with executor "rclpy".
"""
from __future__ import annotations

from typing import Callable, List, Optional

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerGuardCondition

from .transport import EventLoop, LoopNode, _Hook, spin_node
from .transport import event_loop as data_loop

# LoopNode, data_loop (the process's event loop) and spin_node: importable from here for the tools
# that drive this loop directly (stgat-hrl bench graph, the tests' observers)
__all__ = ["SERVICE_PERIOD_S", "DataLoop", "LoopNode", "data_loop", "spin_node"]

SERVICE_PERIOD_S = 0.1   # [s] how often the loop answers parameter-service requests



class _SignalGuard(SignalHandlerGuardCondition):
    """rclpy's SIGINT guard condition, quiet when a signal shut the context down while it was
    being built: the half-built object's __del__ raised AttributeError ("Exception ignored in",
    a traceback on a clean Ctrl-C)."""

    def __del__(self):
        try:
            super().__del__()
        except AttributeError:
            pass

class DataLoop(EventLoop):
    """Subscriptions taken from one rclpy wait set plus steady-clock hooks (see module doc)."""

    kind = "dataloop"

    def __init__(self, context=None):
        super().__init__(context)
        self._subs: List = []                 # (subscription, callback, owner node); late ones last
        self._late = set()                    # subscriptions whose callbacks run after the others
        self._ws = None
        self._gc: Optional[SignalHandlerGuardCondition] = None
        self._served: List[Node] = []         # nodes whose services this loop answers
        self._service_hook: Optional[_Hook] = None
        self._timers: List = []               # user timers of the served nodes (in the main wait set)
        self._with_info = set()               # subscriptions whose callback takes (msg, MessageInfo)

    # ---------------------------------------------------------------- registration
    def subscribe(self, node: "LoopNode", msg_class, topic: str, callback: Callable, qos, raw: bool = False):
        """node.create_subscription(...), taken by this loop instead of an executor (raw: the
        callback gets the serialized bytes)."""
        from .transport import ros_name

        return self.adopt(node, node.create_subscription(msg_class, ros_name(topic), callback, qos, raw=raw))

    def adopt(self, node: "LoopNode", sub, late: bool = False):
        """Take over an existing subscription of `node` (e.g. its TimeSource's /clock). late: when
        several messages are ready at once, this one's callback runs after the others' (the bridge
        publishes /clock right after a frame's data; the frame should not wait for it)."""
        node.loop_subs.add(sub)
        if getattr(sub, "_callback_type", None) is not None and sub._callback_type.name != "MessageOnly":
            self._with_info.add(sub)
        entry = (sub, sub.callback, node)
        if late:
            self._late.add(sub)
            self._subs.append(entry)
        else:
            first_late = next((i for i, (s, _, _) in enumerate(self._subs) if s in self._late), len(self._subs))
            self._subs.insert(first_late, entry)
        self._ws = None
        return sub

    def _forget_entities(self, node, sub) -> None:
        keep = [(s, cb, o) for s, cb, o in self._subs if s is not sub and (node is None or o is not node)]
        if len(keep) != len(self._subs):
            self._subs, self._ws = keep, None
            self._late &= {s for s, _, _ in keep}
            self._with_info &= {s for s, _, _ in keep}
        if sub is not None and any(t is sub for t in self._timers):   # a timer (LoopNode.destroy_timer)
            self._timers, self._ws = [t for t in self._timers if t is not sub], None
        if node is not None:
            mine = {id(t) for t in getattr(node, "timers", ())}
            if any(id(t) in mine for t in self._timers):
                self._timers, self._ws = [t for t in self._timers if id(t) not in mine], None
            self._served = [n for n in self._served if n is not node]

    def serve(self, node: Node, period_s: float = SERVICE_PERIOD_S) -> None:
        """Answer `node`'s services (its parameter services: `ros2 param get/set/list`) from this
        loop, polled every period_s [s] on their own wait set, so the frame path's wait set stays
        small and no second thread is needed (an idle executor thread beside the loop still cost
        p99 30-50 ms here, GIL hand-overs)."""
        if node not in self._served:
            self._served.append(node)
        if self._service_hook is None or not self._service_hook.active:
            self._service_hook = self.every(period_s, self._serve_nodes)

    def _serve_nodes(self) -> None:
        self._adopt_user_entities()
        self._serve_services()

    def _adopt_user_entities(self) -> None:
        """A user's own subscriptions and timers on the served nodes join this loop (module doc)."""
        for n in self._served:
            if isinstance(n, LoopNode):
                clock_sub = getattr(getattr(n, "_time_source", None), "_clock_sub", None)
                for sub in n.subscriptions:          # a LoopNode lists only those no loop has taken
                    self.adopt(n, sub, late=sub is clock_sub)
        timers = [t for n in self._served for t in n.timers]
        if len(timers) != len(self._timers) or any(a is not b for a, b in zip(timers, self._timers)):
            self._timers, self._ws = timers, None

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
    def _take(self, s, cb) -> int:
        with s.handle:
            got = s.handle.take_message(s.msg_type, s.raw)
        if got is None:
            return 0
        if s in self._with_info:
            cb(*got)
        else:
            cb(got[0])
        return 1

    def _fire_timers(self, ws) -> None:
        ready = ws.get_ready_entities("timer")
        if not ready:
            return
        for t in list(self._timers):
            if t.handle.pointer in ready:
                try:
                    with t.handle:
                        t.handle.call_timer()
                except Exception:     # cancelled or destroyed since the wait: nothing to run
                    continue
                t.callback()

    def _wait_and_take(self, wait: float) -> int:
        if self._ws is None:
            if self._gc is None:
                self._gc = _SignalGuard(self.context)
            self._ws = _rclpy.WaitSet(len(self._subs), 1, len(self._timers), 0, 0, 0, self.context.handle)
        ws = self._ws
        ws.clear_entities()
        subs = self._subs
        for s, _, _ in subs:
            ws.add_subscription(s.handle)
        ws.add_guard_condition(self._gc.handle)
        timers = self._timers
        for t in timers:
            ws.add_timer(t.handle)
        ws.wait(int(wait * 1e9))
        if timers:
            self._fire_timers(ws)
        n = 0
        ready = ws.get_ready_entities("subscription")
        if ready:
            for s, cb, _ in subs:
                if s.handle.pointer in ready:
                    n += self._take(s, cb)
        return n
