"""The node base every stage node builds on and the ros2/examples main() every node runs.

A stage node reads its parameters, converts messages (ros/codecs/) and calls the one core stage it
hosts; this module gives it decoding subscriptions with rejects counted (transport.subscribe), a
Diagnostics reporter, readiness from matched publishers and subscribers, and a guarded stage call.
"""
from __future__ import annotations

import os
import sys
import time
from typing import Any, Callable, List, Optional, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from . import transport
from .codecs.sim import decode_route_info, decode_route_path
from .diagnostics import Diagnostics, all_matched
from .framesync import RouteBook, stale_frame
from .params import ParameterError, declare
from .transport import LoopNode

os.environ.setdefault("OMP_NUM_THREADS", "1")


def declare_event_loop(node: Node) -> None:
    """The process's event-loop parameters, declared before anything uses the loop: `executor`
    (ros/transport.py) and `busy_poll_us` (the largest value of the process's nodes counts)."""
    kind = declare(node, "executor", transport.EXECUTORS[0], "event loop of this process: dataloop (ros/dataloop.py) "
                   "or rclpy (rclpy's SingleThreadedExecutor); the nodes of one process must agree",
                   choices=transport.EXECUTORS)
    try:
        transport.use_executor(kind)
    except ValueError as e:
        raise ParameterError("executor", str(e)) from None
    us = declare(node, "busy_poll_us", 0, "[us] poll for the next message this long before blocking: keeps a "
                 "core awake between frames (EventLoop.busy_poll; stgat-hrl-launch --busy-poll-us)",
                 lo=0, hi=1_000_000)
    transport.event_loop().busy_poll(us * 1e-6)


class PipelineNode(LoopNode):
    """A stage node: subscriptions that decode (rejects counted, never raised), a FrameSync, a
    Diagnostics reporter and readiness from matched publishers/subscribers."""

    def __init__(self, name: str):
        super().__init__(name)
        declare_event_loop(self)
        bus = transport.local_bus()
        if bus is not None:
            bus.share_clock(self)
        self.adopt_clock()
        period = declare(self, "diagnostics_period_s", 1.0, "[s] wall-clock period of /diagnostics", lo=0.05, hi=60.0)
        self.diag = Diagnostics(self, period_s=period, warn_keys=self.warn_keys())
        self._data_subs: List = []
        self._data_pubs: List = []
        self.diag.set_ready_fn(lambda: all_matched(self._data_subs, self._data_pubs))
        if self.INPUT_WATCHDOG:
            self._input_wd = transport.event_loop().every(0.2, self._check_inputs, owner=self)

    # the inputs' watchdog on /diagnostics (watchdog/inputs: WARN naming the missing inputs); the
    # controller has its own, which brakes (controller_node)
    INPUT_WATCHDOG = True
    INPUT_STALE_SIM_S = 0.3     # [s sim] newer inputs this far ahead of an incomplete frame
    INPUT_STALE_WALL_S = 1.0    # [s wall] an incomplete frame waiting this long

    def _check_inputs(self) -> None:
        sync = getattr(self, "sync", None)
        if sync is None:
            return
        r = stale_frame(sync, self.INPUT_STALE_SIM_S, self.INPUT_STALE_WALL_S)
        if r is None:
            if self.diag.watchdog.get("inputs", ("",))[0] != "OK":
                self.diag.set_watchdog("inputs", "OK", "inputs complete")
        else:
            self.diag.set_watchdog("inputs", "WARN", f"frame at stamp {r[0]} lacks {', '.join(r[1])}: {r[2]}")

    def warn_keys(self) -> Sequence[str]:
        return ()

    def sim_clock_ns(self) -> Optional[int]:
        """The node's clock [ns] while it follows /clock (use_sim_time) and has received one, else
        None: what FrameSync checks input stamps against."""
        c = self.get_clock()
        if not getattr(c, "ros_time_is_active", False):
            return None
        return c.now().nanoseconds or None

    # ---- helpers ---------------------------------------------------------------------------
    def publisher(self, topic: str, data: bool = True):
        pub = transport.publisher(self, topic, data)
        if data:
            self._data_pubs.append(pub)
        return pub

    def subscribe(self, topic: str, decode: Callable[[Any], Any], on_value: Callable[[int, Any], None],
                  depth: Optional[int] = None):
        """Subscribe with the schema's type and QoS (a deeper reader history: depth); decode;
        on_value(stamp_ns, value); count rejects; never raise (transport.subscribe)."""
        sub = transport.subscribe(self, topic, decode, on_value, self.diag.reject, depth=depth)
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


ROUTE_READER_DEPTH = 16


class RoutedPipelineNode(PipelineNode):
    """A stage node that also needs the episode's route (planner, controller): the latched
    /sim/ego/route + /sim/ego/route_info pair, kept per episode in a RouteBook."""

    def subscribe_routes(self) -> None:
        self.routes = RouteBook(clock_ns=self.sim_clock_ns)
        # the route is latched with depth 1 (a late joiner gets the current one); this reader keeps
        # ROUTE_READER_DEPTH, so another writer's burst on the topic cannot overwrite the
        # bridge's route before this node takes it (the bridge also sends it again when a node
        # reports missing inputs)
        self.subscribe("/sim/ego/route", checked(decode_route_path), lambda s, m: self._route(self.routes.put_path(m)),
                       depth=ROUTE_READER_DEPTH)
        self.subscribe("/sim/ego/route_info", checked(decode_route_info),
                       lambda s, m: self._route(self.routes.put_info(m)), depth=ROUTE_READER_DEPTH)

    def _route_for(self, ego):
        return self.routes.for_episode(ego.episode, ego.stamp_ns)

    def _rewind(self) -> None:
        self.episode = None
        self.get_logger().warning("frame stamps went back (the bridge restarted): stage reset at the next frame")

    def _route(self, rm) -> None:
        if rm is not None:        # a complete route arrived: frames waiting for it may fire now
            self.sync.retry()


# ============================================================================ main()
# a node process's exit status asking its supervisor for a fresh process (EX_TEMPFAIL): the bridge
# after a `fault` episode with fault_exit (ros/nodes/sim_bridge_node.py, ros/launcher.py)
FAULT_RESTART_EXIT = 75


# set (to "1") by a supervisor for a warm standby: the process imports what building its nodes
# costs most (torch, for the learned stages) and waits, outside ROS, until a line "go" on its stdin
# makes it the node (ros/launcher.py --warm-standby); EOF or Ctrl-C: it exits 0 without joining
STANDBY_ENV = "STGAT_HRL_STANDBY"
STANDBY_GO = "go"


def wait_as_standby() -> bool:
    """True at once for a plain node process; for a warm standby (STANDBY_ENV): preload, then True
    when the supervisor says STANDBY_GO, False when it closes stdin or the process is interrupted."""
    if os.environ.pop(STANDBY_ENV, "") != "1":
        return True
    try:
        import torch  # noqa: F401 - the learned stages' import, seconds on a loaded core

        line = sys.stdin.readline()
    except KeyboardInterrupt:
        return False
    return line.strip() == STANDBY_GO


def run_nodes(factories: Sequence[Callable[[], Node]], args: Optional[List[str]] = None,
              spin: Optional[Callable[[Node], int]] = None) -> int:
    """ros2/examples pattern for one or more nodes in this process: build them in order, run them
    on the process's event loop (or `spin(first node)`), stop cleanly on Ctrl-C; a refused
    parameter exits 2 with a message naming the node and the parameter. A warm standby
    (wait_as_standby) waits for its supervisor's word before any of that."""
    nodes: List[Node] = []
    rc = 0
    # DDS stays on this machine unless the user explicitly asks for more (network rule)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if not wait_as_standby():
        return 0
    from .nodes import restore_startup_handlers

    try:
        restore_startup_handlers()      # from here Python's and rclpy's handlers stop the node, cleanly
        rclpy.init(args=args)
        for factory in factories:
            try:
                nodes.append(factory())
            except ParameterError as e:
                print(f"[{_node_name(factory)}] {e}", file=sys.stderr, flush=True)
                return 2
        rc = transport.spin_node(nodes, body=None if spin is None else (lambda: spin(nodes[0])))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # rclpy's RCLError: SIGINT shut the context down while the event loop was building its wait
        # set (seen at the end of a launcher run); or the KeyboardInterrupt of a SIGINT raised inside
        # an rclpy call (take_message), which pybind11 turns into a RuntimeError, before rclpy's
        # signal thread has shut the context down (seen under a signalled process group): after a
        # shutdown that is a clean stop
        if not _shut_down_within(STOP_GRACE_S):
            raise
    finally:
        # a second SIGINT / SIGTERM (a launch parent signals the process group, then each process)
        # must not interrupt the teardown: it raised KeyboardInterrupt out of destroy_node before
        transport.ignore_stop_signals()
        for node in nodes:
            try:
                node.destroy_node()
            except Exception:  # noqa: BLE001 - the context may already be shut down
                pass
        rclpy.try_shutdown()
    return rc


STOP_GRACE_S = 1.0     # [s] rclpy's signal handler shuts the context down from a thread of its own


def _shut_down_within(timeout_s: float) -> bool:
    """rclpy's default context is shut down now or within timeout_s [s]."""
    end = time.monotonic() + timeout_s
    while rclpy.ok():
        if time.monotonic() >= end:
            return False
        time.sleep(0.01)
    return True


def run_node(factory: Callable[[], Node], args: Optional[List[str]] = None,
             spin: Optional[Callable[[Node], int]] = None) -> int:
    """run_nodes for the one node of a node process."""
    return run_nodes([factory], args, spin)


def _node_name(factory) -> str:
    return getattr(factory, "NODE_NAME", getattr(factory, "__name__", "node"))
