"""rosbag2 recording and replay without rosbag2: the pure-Python `rosbags` package writes a real
rosbag2 folder (metadata.yaml + MCAP, standard CDR, the message definitions in the MCAP schemas),
which `ros2 bag info/play`, Foxglove and `rosbags` open.

    stgat-hrl record --out DIR [--topics /sim/ /control/command ...]   # until Ctrl-C / --duration
    stgat-hrl-launch --scenario fiveway --episodes 1 --record DIR       # the whole run
    stgat-hrl bag info DIR
    stgat-hrl bag play DIR [--topics /clock /sim/] [--lockstep]

The recorder takes every topic raw (the serialized bytes, as received) with its schema's type
and QoS and writes them stamped with the receive time, as `ros2 bag record` does. /sim/tf and
/sim/tf_static are also written as /tf and /tf_static tf2_msgs/TFMessage (no PyPI wheel for that
type, so the bridge cannot publish it; a bag can carry it). It reports `ready=1` on /diagnostics
(status `stgat_hrl_recorder`) once it reads /sim/ego/state and /control/command from their
publishers, so a launcher run can make the bridge wait for it before frame 0.

The player publishes the recorded messages with their recorded types and QoS. `--lockstep`
replays a drive into the stage nodes: it publishes one frame's messages (all messages stamped
with that frame, /clock included), then waits for the /control/command stamped with it, like the
bridge in synchronous mode; the commands it gets back are digested per episode as the bridge
does (`command_digests`), so a replay can be compared with the recording exactly.
"""
from __future__ import annotations

import hashlib
import struct
import sys
import time
from collections import OrderedDict
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Sequence

import numpy as np

RECORDER_NODE = "stgat_hrl_recorder"
TF_ALIASES = {"/sim/tf": "/tf", "/sim/tf_static": "/tf_static"}


def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def _select(topics: Iterable[str], wanted: Optional[Sequence[str]]) -> List[str]:
    """topics matching `wanted` (exact names, or prefixes ending in '/'); all when wanted is empty."""
    topics = list(topics)
    if not wanted:
        return topics
    out = [t for t in topics if any(t == w or (w.endswith("/") and t.startswith(w)) for w in wanted)]
    return out


def stamp_ns(raw: bytes) -> Optional[int]:
    """The header stamp of a serialized message that starts with a std_msgs/Header or a
    builtin_interfaces/Time (/clock); None for little-endian CDR it cannot read."""
    if len(raw) < 12 or raw[:2] != b"\x00\x01":
        return None
    sec, nsec = struct.unpack_from("<iI", raw, 4)
    return sec * 1_000_000_000 + nsec


# ============================================================================ recording
class BagRecorder:
    """Subscribes to `topics` (schema topics; default all) on `node` and writes them to `out`.
    namespace ('/car1'): reads the stack under it and writes its topics under their own names."""

    def __init__(self, node, out: str, topics: Optional[Sequence[str]] = None, namespace: str = ""):
        from rosbags.rosbag2 import StoragePlugin, Writer

        from .codecs.schema import load_schemas

        self.node, self.out, self.ns = node, Path(out), namespace.rstrip("/")
        schemas = load_schemas()
        self.topics = _select(sorted(schemas), topics)
        unknown = [t for t in (topics or ()) if not t.endswith("/") and t not in schemas]
        if unknown:
            raise ValueError(f"no schema for topic(s) {unknown}; known: {', '.join(sorted(schemas))}")
        self.ts = _typestore()
        self.writer = Writer(self.out, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.conns, self.subs, self.counts = {}, {}, {}
        for t in self.topics:
            sch = schemas[t]
            self.conns[t] = self.writer.add_connection(t, sch.type, typestore=self.ts)
            if t in TF_ALIASES:
                self.conns[TF_ALIASES[t]] = self.writer.add_connection(TF_ALIASES[t], "tf2_msgs/msg/TFMessage",
                                                                       typestore=self.ts)
            self.subs[t] = node.create_subscription(sch.msg_class(), self.ns + t, lambda m, _t=t: self._on(_t, m),
                                                    sch.qos_profile(), raw=True)
            self.counts[t] = 0

    def _on(self, topic: str, raw: bytes) -> None:
        now = time.time_ns()
        self.writer.write(self.conns[topic], now, raw)
        self.counts[topic] += 1
        alias = TF_ALIASES.get(topic)
        if alias:
            msg = self.ts.deserialize_cdr(raw, "geometry_msgs/msg/TransformStamped")
            tf = self.ts.types["tf2_msgs/msg/TFMessage"](transforms=[msg])
            self.writer.write(self.conns[alias], now, self.ts.serialize_cdr(tf, "tf2_msgs/msg/TFMessage"))
            self.counts[alias] = self.counts.get(alias, 0) + 1

    def ready(self) -> bool:
        """Reading the bridge's and the controller's streams (what a run's record needs first)."""
        need = [t for t in ("/sim/ego/state", "/control/command") if t in self.subs]
        return all(self.node.count_publishers(self.ns + t) > 0 for t in need)

    def close(self) -> None:
        for s in self.subs.values():
            self.node.destroy_subscription(s)
        self.subs.clear()
        self.writer.close()


def record(out: str, topics: Optional[Sequence[str]] = None, duration: Optional[float] = None,
           verbose: bool = True, namespace: str = "") -> Dict[str, int]:
    """Record until Ctrl-C / SIGINT / SIGTERM or `duration` wall seconds; returns the counts."""
    import signal

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.executors import SingleThreadedExecutor

    rclpy.init(args=None, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = {"now": False}
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.update(now=True))
    node = rclpy.create_node(RECORDER_NODE)
    rec = BagRecorder(node, out, topics, namespace)
    diag = node.create_publisher(DiagnosticArray, f"{rec.ns}/diagnostics", 10)

    def report():
        st = DiagnosticStatus(level=DiagnosticStatus.OK, name=RECORDER_NODE, message="recording",
                              values=[KeyValue(key="ready", value="1" if rec.ready() else "0")])
        m = DiagnosticArray(status=[st])
        m.header.stamp = node.get_clock().now().to_msg()
        diag.publish(m)

    node.create_timer(0.5, report)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    if verbose:
        print(f"[stgat-hrl record] {len(rec.topics)} topic(s) -> {out}", flush=True)
    t_end = None if duration is None else time.monotonic() + duration
    try:
        while not stop["now"] and (t_end is None or time.monotonic() < t_end):
            ex.spin_once(timeout_sec=0.1)
    finally:
        rec.close()
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    if verbose:
        print(f"[stgat-hrl record] wrote {sum(rec.counts.values())} messages to {out}", flush=True)
    return dict(rec.counts)


# ============================================================================ reading
def read_messages(path: str, topics: Optional[Sequence[str]] = None):
    """(topic, msgtype, bag timestamp ns, raw CDR bytes) in bag order."""
    from rosbags.rosbag2 import Reader

    with Reader(path) as r:
        conns = [c for c in r.connections if c.topic in set(_select([c.topic for c in r.connections], topics))]
        for c, t, raw in r.messages(connections=conns):
            yield c.topic, c.msgtype, t, bytes(raw)


def info(path: str) -> dict:
    """{path, storage, duration_s, start_ns, messages, topics: {topic: (type, count)}}."""
    from rosbags.rosbag2 import Reader

    import yaml

    meta = yaml.safe_load((Path(path) / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    with Reader(path) as r:
        return {"path": str(path), "storage": meta.get("storage_identifier", "?"),
                "duration_s": r.duration / 1e9, "start_ns": r.start_time, "messages": r.message_count,
                "topics": {c.topic: (c.msgtype, c.msgcount) for c in sorted(r.connections, key=lambda c: c.topic)}}


def format_info(d: dict) -> str:
    lines = [f"Files:             {d['path']}", f"Storage id:        {d['storage']}",
             f"Duration:          {d['duration_s']:.3f} s", f"Messages:          {d['messages']}", "Topic information:"]
    w = max((len(t) for t in d["topics"]), default=0)
    for t, (typ, n) in d["topics"].items():
        lines.append(f"  {t:<{w}}  {typ:<40} {n:>7}")
    return "\n".join(lines)


def command_digests(messages) -> Dict[int, str]:
    """{seed: sha256 of the float64 commands, in frame order} from (topic, raw) pairs holding
    /sim/ego/state, /sim/status and /control/command: the bridge's command_sha256 when every
    frame was answered in time (what it applies is what the controller sent)."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from .codecs.control import decode_command
    from .codecs.sim import decode_ego_state, decode_status

    episode_of, seed_of, cmds = {}, {}, OrderedDict()
    for topic, raw in messages:
        if topic == "/sim/ego/state":
            s = decode_ego_state(deserialize_message(raw, JointState))
            episode_of[s.stamp_ns] = s.episode
        elif topic == "/sim/status":
            st = decode_status(deserialize_message(raw, JointState))
            seed_of[int(st["episode"])] = int(st["seed"])
        elif topic == "/control/command":
            cmds.setdefault(stamp_ns(raw), decode_command(deserialize_message(raw, JointState)))
    digests: Dict[int, "hashlib._Hash"] = {}
    for stamp in sorted(cmds):
        if stamp not in episode_of:
            continue
        ep = episode_of[stamp]
        digests.setdefault(seed_of.get(ep, ep), hashlib.sha256()).update(
            np.ascontiguousarray(cmds[stamp], dtype=np.float64).tobytes())
    return {k: v.hexdigest() for k, v in digests.items()}


def bag_command_digests(path: str) -> Dict[int, str]:
    return command_digests((t, raw) for t, _, _, raw in
                           read_messages(path, ["/sim/ego/state", "/sim/status", "/control/command"]))


# ============================================================================ replay
def play(path: str, topics: Optional[Sequence[str]] = None, lockstep: bool = False, rate: float = 1.0,
         command_timeout_s: float = 10.0, startup_timeout_s: float = 60.0, settle_s: float = 1.0,
         verbose: bool = True) -> dict:
    """Publish the bag's `topics` (default all but the derived /tf, /tf_static). lockstep: frame
    by frame, waiting for each frame's /control/command (see the module doc); else paced by the
    recorded receive times / rate. Returns {published, commands, digests, timeouts}."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    from .codecs.schema import load_schemas

    schemas = load_schemas()
    msgs = [(t, typ, ts, raw) for t, typ, ts, raw in read_messages(path, topics)
            if t in schemas and t not in TF_ALIASES.values()]
    if lockstep:
        msgs = [m for m in msgs if m[0] != "/control/command"]
    rclpy.init(args=None)
    node = rclpy.create_node("stgat_hrl_player")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    pubs = {t: node.create_publisher(schemas[t].msg_class(), t, schemas[t].qos_profile())
            for t in OrderedDict.fromkeys(m[0] for m in msgs)}
    got: "OrderedDict[int, bytes]" = OrderedDict()
    if lockstep:
        sch = schemas["/control/command"]
        node.create_subscription(JointState, sch.topic, lambda raw: got.setdefault(stamp_ns(raw), raw),
                                 sch.qos_profile(), raw=True)
    published, timeouts, missed = 0, 0, []
    ready: Dict[str, bool] = {}
    if lockstep:   # as the bridge: every stage node reports ready=1 on /diagnostics before frame 0
        from ..config import STAGE_NODES

        dsch = schemas["/diagnostics"]

        def on_diag(m):
            for st in m.status:
                if st.name in STAGE_NODES:
                    ready[st.name] = any(kv.key == "ready" and kv.value == "1" for kv in st.values)

        node.create_subscription(dsch.msg_class(), dsch.topic, on_diag, dsch.qos_profile())
    try:
        if lockstep:
            t_end = time.monotonic() + startup_timeout_s
            need = [t for t in ("/sim/ego/state", "/sim/objects") if t in pubs]
            while time.monotonic() < t_end and not (
                    all(pubs[t].get_subscription_count() > 0 for t in need)
                    and node.count_publishers("/control/command") > 0
                    and len(ready) == len(STAGE_NODES) and all(ready.values())):
                ex.spin_once(timeout_sec=0.05)
            if time.monotonic() >= t_end:
                raise RuntimeError(f"bag play --lockstep: the stage nodes are not ready (ready: {ready})")
            t_set = time.monotonic() + settle_s
            while time.monotonic() < t_set:
                ex.spin_once(timeout_sec=0.05)
            # frames in stamp order (the run clock is monotonic); the bag's order is the recorder's
            # take order, which interleaves topics (a best-effort image can come before older frames)
            frames: Dict[int, list] = {}
            for m in msgs:
                st = stamp_ns(m[3])
                if st is not None:
                    frames.setdefault(st, []).append(m)
            for stamp, group in sorted(frames.items()):
                group.sort(key=lambda m: m[0] not in ("/sim/ego/route", "/sim/ego/route_info"))  # route first
                for t, _, _, raw in group:
                    pubs[t].publish(raw)
                    published += 1
                if any(t == "/sim/ego/state" for t, *_ in group):
                    t_end = time.monotonic() + command_timeout_s
                    while stamp not in got and time.monotonic() < t_end:
                        ex.spin_once(timeout_sec=0.01)
                    if stamp not in got:
                        timeouts += 1
                        missed.append(stamp)
        else:
            t0_bag, t0 = (msgs[0][2] if msgs else 0), time.monotonic()
            for t, _, ts, raw in msgs:
                wait = (ts - t0_bag) / 1e9 / rate - (time.monotonic() - t0)
                while wait > 0:
                    ex.spin_once(timeout_sec=min(wait, 0.05))
                    wait = (ts - t0_bag) / 1e9 / rate - (time.monotonic() - t0)
                pubs[t].publish(raw)
                published += 1
        # the digests of what came back, with the bag's own frames / episodes
        played = [(t, raw) for t, _, _, raw in msgs if t in ("/sim/ego/state", "/sim/status")]
        digests = command_digests(played + [("/control/command", raw) for raw in got.values()]) if lockstep else {}
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    out = {"published": published, "commands": len(got), "digests": digests, "timeouts": timeouts,
           "missed_frames_ns": missed}
    if verbose:
        print(f"[stgat-hrl bag play] published {published} messages" +
              (f", {len(got)} commands back, {timeouts} timeouts" if lockstep else ""), flush=True)
    return out


if __name__ == "__main__":   # python -m stgat_hrl_ros.ros.bag record --out DIR ... (the launcher's recorder)
    from ..cli.bag_tools import main

    sys.exit(main(sys.argv[1:]))
