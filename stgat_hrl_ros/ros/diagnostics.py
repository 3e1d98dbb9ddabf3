"""The /diagnostics reporter every node runs: counters, rejects, stage errors, readiness."""
from __future__ import annotations

from typing import Callable, Dict, Optional, Sequence

from rclpy.node import Node

from ..config import CONTROLLER_NODE, PACKAGE, PERCEPTION_NODE, PLANNER_NODE, PREDICTION_NODE
from .codecs.schema import schema
from .transport import create_publisher, event_loop


class Diagnostics:
    """Counters + /diagnostics publisher (1 Hz steady clock, and at once on readiness change and on
    the first reject). Level: ERROR if the stage raised, WARN on rejects / timeouts since last report."""

    def __init__(self, node: Node, period_s: float = 1.0, warn_keys: Sequence[str] = ()):
        from diagnostic_msgs.msg import DiagnosticArray

        self.node = node
        sch = schema("/diagnostics")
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
        self.watchdog: Dict[str, tuple] = {}     # name -> (OK | WARN | ERROR, reason)
        # steady-clock hooks of the process's event loop (they run before the first /clock too)
        loop = event_loop()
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

    def set_watchdog(self, name: str, level: str, reason: str) -> None:
        """A watchdog's state (OK / WARN / ERROR with the reason), reported as watchdog/<name> and
        in the status level and message; a change of level is published at once."""
        assert level in ("OK", "WARN", "ERROR"), level
        old = self.watchdog.get(name)
        self.watchdog[name] = (level, reason)
        if old is None or old[0] != level:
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

        st = DiagnosticStatus(name=self.node.get_name(), hardware_id=PACKAGE)
        warn_now = any(self.counters.get(k, 0) > self._reported.get(k, 0)
                       for k in ("rejected_total",) + self.warn_keys)
        if self.counters["stage_errors"] > self._reported.get("stage_errors", 0):
            st.level, st.message = DiagnosticStatus.ERROR, f"stage error: {self.last_error}"
        elif warn_now:
            st.level, st.message = DiagnosticStatus.WARN, (f"rejected: {self.last_reject}" if self.last_reject
                                                           else "timeouts / stale inputs")
        else:
            st.level, st.message = DiagnosticStatus.OK, "running" if self.ready else "waiting for peers"
        levels = {"OK": DiagnosticStatus.OK, "WARN": DiagnosticStatus.WARN, "ERROR": DiagnosticStatus.ERROR}
        for name, (lvl, why) in sorted(self.watchdog.items()):
            if levels[lvl] > st.level:
                st.level, st.message = levels[lvl], f"watchdog {name}: {why}"
        kv = [KeyValue(key="ready", value=str(int(self.ready)))]
        kv += [KeyValue(key=k, value=str(v)) for k, v in self.counters.items()]
        kv += [KeyValue(key=f"rejected/{t}", value=str(n)) for t, n in sorted(self.rejected.items())]
        kv += [KeyValue(key="last_reject", value=self.last_reject)]
        kv += [KeyValue(key=k, value=v) for k, v in self.values.items()]
        kv += [KeyValue(key=f"watchdog/{n}", value=f"{lvl}: {why}") for n, (lvl, why) in sorted(self.watchdog.items())]
        st.values = kv
        self._reported = dict(self.counters)
        msg = DiagnosticArray(status=[st])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(msg)


def all_matched(subs: Sequence, pubs: Sequence) -> bool:
    """True when every subscription has a publisher and every publisher a subscriber."""
    return all(s.get_publisher_count() > 0 for s in subs) and all(p.get_subscription_count() > 0 for p in pubs)


# A learned stage node's weights file on /diagnostics ("<sha256> <path>"), read back by the bridge
# into its evaluation record's `weights` (what the nodes drove on, as `stgat-hrl evaluate` records it)
WEIGHTS_KEY = "weights"
WEIGHTS_PARTS = {PREDICTION_NODE: "stgat", PLANNER_NODE: "planner", CONTROLLER_NODE: "controller"}


def report_weights(diag: Diagnostics, stage) -> None:
    """Put the weights file `stage` drives on (drivers.learned.stage_weights) on /diagnostics."""
    from ..drivers.learned import stage_weights

    found = stage_weights(stage)
    if found is not None:
        diag.values[WEIGHTS_KEY] = f"{found[1]} {found[0]}"


def reported_weights(peer_values: Dict[str, Dict[str, str]]) -> Dict[str, Dict[str, str]]:
    """{part: {path, sha256}} of the weights the stage nodes report (report_weights), paths named
    as evaluation.runner.weights_name names them; {} when no node drives on a weights file."""
    from ..evaluation.runner import weights_name

    out = {}
    for node, vals in peer_values.items():
        sha, _, path = vals.get(WEIGHTS_KEY, "").partition(" ")
        if node in WEIGHTS_PARTS and sha and path:
            out[WEIGHTS_PARTS[node]] = {"path": weights_name(path), "sha256": sha}
    return out


# perception_node's sensor rig on /diagnostics, read back by the bridge: its record names the rig
# that ran, whatever the bridge's own (recorded-only) sensor parameters say
SENSOR_KEYS = ("sensor", "sensor_fov_deg", "sensor_memory_s", "sensor_stress")


def report_sensor(diag: Diagnostics, sensor: str, fov_deg: float, memory_s: float, stress: str = "") -> None:
    """Put perception's rig (kind, front-camera FOV [deg], track memory [s], its sensing stresses as
    its `stress` parameter, '' = none) on /diagnostics."""
    diag.values.update(zip(SENSOR_KEYS, (sensor, repr(float(fov_deg)), repr(float(memory_s)), stress)))


def reported_sensor(peer_values: Dict[str, Dict[str, str]]) -> Optional[tuple]:
    """(sensor, fov_deg, memory_s, sensing stress parameter) perception_node reports (report_sensor),
    None before it has."""
    vals = peer_values.get(PERCEPTION_NODE, {})
    if not all(k in vals for k in SENSOR_KEYS):
        return None
    return vals[SENSOR_KEYS[0]], float(vals[SENSOR_KEYS[1]]), float(vals[SENSOR_KEYS[2]]), vals[SENSOR_KEYS[3]]
