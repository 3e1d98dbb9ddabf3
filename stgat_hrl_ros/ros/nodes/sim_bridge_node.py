"""sim_bridge_node: runs a scenario (stgat_hrl_ros.sim.make_env) and is the graph's clock.

Publishes per frame /clock, /sim/objects, /sim/ego/state (exact ego record), /sim/ego/odometry,
/sim/status and (every `camera_period` frames) /sim/camera/image; per episode the latched
/sim/ego/route + /sim/ego/route_info. Applies /control/command.

mode = synchronous (default, like CARLA's synchronous mode with fixed_delta_seconds = env.dt):
publish frame k, wait for the command stamped k, then step. Time never advances without the
frame's command: after `sync_timeout_s` (wall) without it the frame is published again (a stage
node the launcher restarted picks it up; counted as sync_timeouts), and after `sync_fault_s`
(wall) the graph is taken as unable to recover: the episode ends with outcome `fault`
(core.types.OUTCOMES), counted in the record like any other outcome.
mode = real_time: step every env.dt / real_time_factor of wall time with the newest command,
under the command watchdog (CommandWatchdog). A frame whose deadline has already passed when it
goes out (the bridge itself was stalled: frozen, overloaded) gets a full period from now instead
of a burst of frames to catch up, which would step the car ahead of its commands (counted:
graph.tick_overruns); a take-over event records the sim time control was handed back.

Command watchdog (the vehicle interface's minimal-risk manoeuvre, MRM). The age of the newest
valid command is the sim time of the current frame minus the sim time of the frame it answers.
- age <= one frame: the command is applied as sent (state OK).
- one frame < age < `command_timeout_s` (default 0.2 s sim time): the newest command is held
  with its throttle cut to 0 (steer and brake kept) -- a stale throttle is never applied for
  more than one frame (state WARN "command stale").
- age >= `command_timeout_s` (no valid command newer than it): take-over (counted: takeovers, takeover_frames; state ERROR with the
  reason on /diagnostics). Steered along the episode's route lane (`mrm_follow_lane`; Stanley on
  the route the bridge published, false: wheels straight), throttle 0, turn signal 0 (the command
  has no hazard light), brake `mrm_brake` (comfortable, 0.375 = 3 m/s^2) or `mrm_emergency_brake`
  (1.0 = 8 m/s^2) when the ego is faster than `mrm_fast_speed_mps` or another vehicle is within
  `mrm_conflict_gap_m` (centre to centre, from the frame's objects -- the bridge's stand-in for
  the radar a vehicle interface's AEB would read); once slower than 0.1 m/s the brake is held at
  1.0 (standstill). Conflict zones of the route (`mrm_clear_zones`, off by default: rolling clear
  delays braking by seconds and avoided no collision in `stgat-hrl bench outage`): a take-over too fast to stop
  before one at the comfortable rate stops short of it at the emergency rate if that suffices;
  one with the ego's body in a zone, or unable to stop before it even so, rolls clear of it first
  at `mrm_clear_speed_mps`, unless a vehicle within `mrm_conflict_gap_m` is ahead: then the
  emergency brake, and it stays stopped.
- hand-back: only after valid commands (age <= one frame) have arrived for `command_resume_s`
  of sim time in a row (default 0.3 s); until then the MRM stays in force.
- a take-over that lasts `realtime_fault_s` (default 30 s sim): the graph is taken as unable to
  recover and the episode ends with outcome `fault` (a stopped car, held, is safe, but a run
  that never moves again is no timeout).

After a `fault` episode (either mode) the bridge either drives on with the next episode in this
process (default) or, with `fault_exit` (stgat-hrl-launch sets it), exits with
FAULT_RESTART_EXIT once the record so far is written: the supervisor starts a fresh bridge -- a new
DDS participant, which clears a participant that stopped taking in data (FINDINGS §21) -- with
`resume`, and it continues the record of the same run (`run_id`) at the next episode. The record
is written after every episode (`incomplete` until the last), so a bridge that is killed loses
no finished episode either.
The record's `graph.episodes` keeps per episode the take-overs, the take-over frames and the
wall-clock span (the launcher adds the node restarts inside it).

Runs `episodes` episodes with seeds seed_start, seed_start + 1, ... through the evaluation runner
(evaluation.runner.drive_episode, with the graph as its driver: GraphDriver) and writes the same
record as `stgat-hrl evaluate` (evaluation.records.summarise, run_conditions; `weights` from the files the
learned stage nodes report on /diagnostics) atomically to `results_json`, plus `mode` and `graph` (per-seed command_sha256 among it), then exits 0.
"""
from __future__ import annotations

import math
import sys
import time
from typing import Dict, List, Optional

import numpy as np

from ...config import BRIDGE_NODE, POLICIES, SCENARIOS, SENSORS, STAGE_NODES, TEST_SEED_START
from ...core.perception.sensor import TRACK_MEMORY_S
from ...core.types import CMD, EGO
from ..codecs.control import decode_command
from ..codecs.frames import (TF_MODES, TF_TOPICS, encode_ego_transform, encode_sensor_transform,
                             encode_tf_message, resolve_tf_mode, tf_qos)
from ..codecs.primitives import NS_PER_S, header_ns, seconds_to_ns
from ..codecs.schema import CodecError, schema, takes_raw
from ..codecs.sim import (
    encode_clock,
    encode_ego_state,
    encode_image,
    encode_objects,
    encode_odometry,
    encode_route,
    encode_status,
)
from ..diagnostics import Diagnostics, all_matched, reported_sensor, reported_weights
from ..node import FAULT_RESTART_EXIT, declare_event_loop, run_node
from ..params import ParameterError, declare
from ..transport import LoopNode, create_publisher, event_loop


class GraphDriver:
    """The node graph as the driver of evaluation.runner.drive_episode: reset(route, seed) publishes
    the episode's latched route, act(obs) publishes frame `obs` and returns the command the graph
    sends for it (synchronous mode: waits for it; real_time: waits for the episode's first one --
    the stack engages -- then the newest at the end of each tick).
    With the bridge's latency_baseline, `shadow` -- the in-process driver of the recorded policy,
    built by the runner -- is timed on each frame just before the frame is published, and frames
    where its command differs from the graph's are counted."""

    def __init__(self, bridge: "SimBridgeNode"):
        self.bridge = bridge
        self.shadow = None
        self.shadow_ms: List[float] = []            # in-process act() per frame [ms]
        self.shadow_mismatches = 0                  # frames whose in-process command != the graph's
        self.tick = 0.0
        self.engaged = False                        # real_time: the episode's first frame was answered

    def reset(self, route, seed: int) -> None:
        b = self.bridge
        b.watchdog.reset(route)          # the MRM steers along this route and clears its conflict zones
        b.publish_route(route, seed)
        if b.latency_log and b.latency_baseline:
            from ...evaluation.runner import EpisodeSpec, build_driver

            self.shadow = build_driver(EpisodeSpec(b.scenario, b.policy, seed, sensor=b.sensor, memory_s=b.memory_s,
                                                   fov_deg=b.fov_deg or None))
            self.shadow.reset(route, seed)
        self.tick = time.monotonic()
        self.engaged = False

    def _time_shadow(self, obs) -> Optional[np.ndarray]:
        if self.shadow is None:
            return None
        t0 = time.perf_counter()
        cmd = self.shadow.act(obs)
        self.shadow_ms.append((time.perf_counter() - t0) * 1e3)
        return np.asarray(cmd, dtype=np.float64)

    def act(self, obs) -> np.ndarray:
        b = self.bridge
        stamp = b.stamp(obs)
        shadow_cmd = self._time_shadow(obs)
        b.publish_frame(stamp, obs)
        if b.mode == "synchronous":
            cmd = b.command_sync(stamp, obs)
        elif not self.engaged:
            # real_time: the stack engages on its answer to the episode's first frame (the world waits
            # for it as in synchronous mode); from then on the clock runs and the world does not wait
            cmd = b.command_sync(stamp, obs)
            self.engaged = True
            self.tick = time.monotonic()
        else:
            period = b.dt / b.real_time_factor
            self.tick += period
            now = time.monotonic()
            if self.tick < now:   # this frame's deadline passed before it went out (the bridge was stalled:
                b.diag.count("tick_overruns")    # frozen, overloaded): no burst of frames to catch up, which
                self.tick = now + period        # would run the car ahead of its commands
            cmd = b.command_real_time(stamp, self.tick, obs)
        if shadow_cmd is not None and not np.array_equal(shadow_cmd, cmd):
            self.shadow_mismatches += 1
        b.commands = {s: c for s, c in b.commands.items() if s > stamp}
        return cmd


class GraphFault(Exception):
    """The graph did not answer a frame within sync_fault_s (synchronous) or held the watchdog's
    take-over for realtime_fault_s (real time): the episode ends with outcome `fault`."""


# [s] the route again while no command came for this long (real-time mode, sim time), after a
# synchronous frame timeout, or when a stage node reports missing inputs; at most once per this
# much wall time
ROUTE_RESEND_S = 1.0


class SimBridgeNode(LoopNode):
    NODE_NAME = BRIDGE_NODE

    def __init__(self):
        super().__init__(self.NODE_NAME)
        declare_event_loop(self)
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        self.scenario = p("scenario", SCENARIOS[0], "scenario to run", choices=SCENARIOS)
        self.vehicles = p("vehicles", -1, "concurrent background vehicles (-1 = the scenario's default)", lo=-1,
                          hi=500)
        self.time_limit_s = p("time_limit_s", 0.0, "[s] episode time limit (0 = the scenario's default)",
                              lo=0.0, hi=3600.0)
        self.episodes = p("episodes", 1, "episodes to run back to back", lo=1, hi=10_000_000)
        stress = p("stress", "", "traffic stresses of the run, 'NAME=LEVEL,...' (evaluation/stress.py: violators, "
                   "hard_brake, stalled, speeders; a bare NAME: its default level; '' = none); recorded with "
                   "perception_node's sensing ones as the in-process evaluation records them")
        self.seed_start = p("seed_start", TEST_SEED_START, "seed of the first episode (then +1 per episode)",
                            lo=0, hi=2 ** 31 - 1)
        self.mode = p("mode", "synchronous", "synchronous: wait for each frame's command; real_time: wall-clock steps",
                      choices=("synchronous", "real_time"))
        self.real_time_factor = p("real_time_factor", 1.0, "real_time mode: sim seconds per wall second",
                                  lo=0.01, hi=100.0, on_set=lambda v: setattr(self, "real_time_factor", v))
        self.command_timeout_s = p("command_timeout_s", 0.2, "[s] real_time: sim time after the newest valid command's "
                                   "frame before the watchdog takes over (minimal-risk manoeuvre)", lo=0.001, hi=600.0)
        self.command_resume_s = p("command_resume_s", 0.3, "[s] real_time: sim time of valid commands in a row before "
                                  "the watchdog hands control back", lo=0.0, hi=600.0)
        self.mrm_brake = p("mrm_brake", 0.375, "watchdog take-over: comfortable brake (x 8 m/s^2)", lo=0.05, hi=1.0)
        self.mrm_emergency_brake = p("mrm_emergency_brake", 1.0, "watchdog take-over: emergency brake", lo=0.05,
                                     hi=1.0)
        self.mrm_fast_speed_mps = p("mrm_fast_speed_mps", 8.0, "[m/s] take-over above this speed: emergency brake",
                                    lo=0.0, hi=100.0)
        self.mrm_conflict_gap_m = p("mrm_conflict_gap_m", 12.0, "[m] take-over with a vehicle this close: emergency "
                                    "brake", lo=0.0, hi=1000.0)
        self.mrm_follow_lane = p("mrm_follow_lane", True, "watchdog take-over: steer along the route's lane (false: "
                                 "straight on)")
        self.mrm_clear_zones = p("mrm_clear_zones", False, "watchdog take-over where the ego would stop inside a "
                                 "conflict zone: roll clear of it at mrm_clear_speed_mps first")
        self.mrm_clear_speed_mps = p("mrm_clear_speed_mps", 2.0, "[m/s] watchdog take-over: speed while rolling clear "
                                     "of a conflict zone", lo=0.5, hi=10.0)
        self.command_watchdog = p("command_watchdog", True, "real_time: the command watchdog (false only for tests' "
                                  "mutation check)")
        self.realtime_fault_s = p("realtime_fault_s", 30.0, "[s] real_time: sim time of one take-over after which the "
                                  "graph is taken as unable to recover: the episode ends with outcome `fault`",
                                  lo=0.1, hi=3600.0)
        self.sync_timeout_s = p("sync_timeout_s", 5.0, "[s] synchronous: wall time to wait for a frame's command "
                                "before publishing the frame again", lo=0.001, hi=600.0)
        self.sync_fault_s = p("sync_fault_s", 60.0, "[s] synchronous: wall time without the frame's command after "
                              "which the episode ends with outcome `fault`", lo=0.001, hi=3600.0)
        self.fault_exit = p("fault_exit", False, "after an episode that ends with outcome `fault`: write the record "
                            f"so far and exit with {FAULT_RESTART_EXIT}, for the supervisor to start a fresh bridge "
                            "(a new DDS participant) with `resume` (stgat-hrl-launch sets it)")
        self.resume = p("resume", False, "continue the incomplete record in results_json of this run (run_id) at "
                        "its next episode")
        self.run_id = p("run_id", "", "the run's token, kept in its record: `resume` continues only a record of "
                        "the same run")
        self.startup_timeout_s = p("startup_timeout_s", 60.0, "[s] wall time to wait for the stage nodes",
                                   lo=0.0, hi=3600.0)
        self.settle_s = p("settle_s", 0.5, "[s] wall time between 'graph ready' and frame 0 (lets the writer side "
                          "of every match settle and outside tools discover the topics)", lo=0.0, hi=600.0)
        self.require_nodes = p("require_nodes", list(STAGE_NODES),
                               "nodes that must report ready on /diagnostics before frame 0 ([''] = none)")
        self.camera_enabled = p("camera_enabled", True, "publish /sim/camera/image (env.render())")
        # the camera only feeds tools: its settings can change while the episodes run
        self.camera_period = p("camera_period", 5, "[frames] camera image every N frames", lo=1, hi=100000,
                               on_set=lambda v: setattr(self, "camera_period", v))
        self.camera_downsample = p("camera_downsample", 2, "publish every N-th pixel row/column (640x480 / 2 = 320x240, "
                                   "small enough for Fast DDS shared memory)", lo=1, hi=16,
                                   on_set=lambda v: setattr(self, "camera_downsample", v))
        self.camera_view = p("camera_view", "ego", "ego: heading-up view around the ego with the sensor's field of "
                             "view and the vehicles it sees (ros/egoview.py); map: env.render()'s top-down map",
                             choices=("ego", "map"), on_set=lambda v: setattr(self, "camera_view", v))
        self.publish_tf = p("publish_tf", "auto", "also publish the transforms on the standard tf / tf_static "
                            "(tf2_msgs/TFMessage): auto = where tf2_msgs is installed (a ROS installation; it has no "
                            "PyPI wheel), always = required (exit 2 without it), never; /sim/tf and /sim/tf_static are always published",
                            choices=TF_MODES)
        self.results_json = p("results_json", "", "path of the evaluation record ('' = do not write)")
        # the stage nodes' own defaults are the classical stages; params/*.yaml and the launcher set the policy
        self.policy = p("policy", "classical", "policy name recorded in the evaluation record (and the "
                        "in-process driver of latency_baseline)", choices=POLICIES)
        self.sensor = p("sensor", SENSORS[0], "sensor rig recorded in the evaluation record (perception_node's "
                        "`sensor` is the one that runs; the launcher sets both)", choices=SENSORS)
        self.memory_s = p("memory_s", TRACK_MEMORY_S, "[s] perception track memory recorded in the evaluation record",
                          lo=0.0, hi=60.0)
        self.fov_deg = p("fov_deg", 0.0, "[deg] front camera FOV recorded in the evaluation record (0 = not given: "
                                          "perception_node's default, 90)", lo=0.0, hi=360.0)
        self.latency_log = p("latency_log", "", "path: per-frame publish->command latencies [ms] as JSON ('' = off)")
        self.latency_baseline = p("latency_baseline", False,
                                  "with latency_log: also time the `policy` stack called in-process on each frame, "
                                  "just before the frame is published (same inputs, same machine load; bench graph)")
        period = p("diagnostics_period_s", 1.0, "[s] wall-clock period of /diagnostics", lo=0.05, hi=60.0)
        self.require_nodes = [n for n in self.require_nodes if n]
        from ...evaluation.runner import run_conditions

        try:   # what the record says about the run: a given FOV is checked against the sensor here
            self.conditions = run_conditions(self.scenario, self.sensor, self.time_limit_s or None,
                                             self.fov_deg or None)
        except ValueError as e:
            raise ParameterError("fov_deg", str(e)) from None

        from ...evaluation.stress import node_stress
        from ...sim import make_env

        try:
            self.stress = node_stress(stress, "traffic")
        except ValueError as e:
            raise ParameterError("stress", str(e)) from None
        self.sensing_stress: dict = {}      # perception_node's, as it reports them (_record_perception_rig)
        try:
            self.env = make_env(self.scenario, vehicles=None if self.vehicles < 0 else self.vehicles,
                                time_limit_s=self.time_limit_s or None,
                                render_mode="rgb_array" if self.camera_enabled else None, stress=self.stress or None)
        except ValueError as e:
            raise ParameterError("scenario", str(e)) from None
        self.dt = float(self.env.dt)

        self.diag = Diagnostics(self, period_s=period, warn_keys=("sync_timeouts",))
        self.diag.counters.update(sync_timeouts=0, episodes_done=0, late_commands=0, takeovers=0, takeover_frames=0,
                                  faults=0)
        from ..watchdog import CommandWatchdog, WatchdogParams

        self.watchdog = CommandWatchdog(WatchdogParams(
            timeout_s=self.command_timeout_s, resume_s=self.command_resume_s, brake=self.mrm_brake,
            emergency_brake=self.mrm_emergency_brake, fast_speed_mps=self.mrm_fast_speed_mps,
            conflict_gap_m=self.mrm_conflict_gap_m, follow_lane=self.mrm_follow_lane,
            clear_zones=self.mrm_clear_zones, clear_speed_mps=self.mrm_clear_speed_mps, enabled=self.command_watchdog))
        self.diag.set_watchdog("command", "OK", "waiting for frame 0")
        pub = lambda t: create_publisher(self, t)  # noqa: E731
        self.pub_clock = pub("/clock")
        self.pub_state = pub("/sim/ego/state")
        self.pub_objects = pub("/sim/objects")
        self.pub_odom = pub("/sim/ego/odometry")
        self.pub_route = pub("/sim/ego/route")
        self.pub_route_info = pub("/sim/ego/route_info")
        self.pub_status = pub("/sim/status")
        self.pub_image = pub("/sim/camera/image")
        self.pub_camera_info = pub("/sim/camera/info")
        self.pub_tf = pub("/sim/tf")
        self.pub_tf_static = pub("/sim/tf_static")
        sensor_tf = encode_sensor_transform(NS_PER_S, self._rig().mount_x_m)
        self.pub_tf_static.publish(sensor_tf)   # latched
        try:
            self.tf_class = resolve_tf_mode(self.publish_tf)
        except ValueError as e:
            raise ParameterError("publish_tf", str(e)) from None
        self.pub_tf2 = self.pub_tf2_static = None
        if self.tf_class is not None:     # the standard TF topics, relative (namespaced like the rest)
            tf, tf_static = TF_TOPICS["/sim/tf"], TF_TOPICS["/sim/tf_static"]
            self.pub_tf2 = create_publisher(self, tf, self.tf_class, tf_qos(tf))
            self.pub_tf2_static = create_publisher(self, tf_static, self.tf_class, tf_qos(tf_static))
            self.pub_tf2_static.publish(encode_tf_message(self.tf_class, sensor_tf))
        self.get_logger().info("tf: " + ("/tf and /tf_static (tf2_msgs) and " if self.tf_class else "") +
                               "/sim/tf, /sim/tf_static" + ("" if self.tf_class or self.publish_tf == "never"
                                                            else " (tf2_msgs not installed)"))
        self._route_xy = None                       # the episode's centreline, for the ego view
        self._route_msgs = None                     # the episode's route pair (republish_route)
        self._route_resent = -math.inf              # [s monotonic] when republish_route last sent it
        sch = schema("/control/command")
        self.sub_cmd = event_loop().subscribe(self, sch.msg_class(), sch.topic, self._on_command, sch.qos_profile(),
                                              raw=takes_raw(sch))
        dsch = schema("/diagnostics")
        self.peer_ready: Dict[str, bool] = {}
        self.peer_values: Dict[str, Dict[str, str]] = {}
        self.sub_diag = event_loop().subscribe(self, dsch.msg_class(), dsch.topic, self._on_diag, dsch.qos_profile())
        self.diag.set_ready_fn(lambda: all_matched([self.sub_cmd], [self.pub_state, self.pub_objects]))

        self.commands: Dict[int, np.ndarray] = {}
        self.latest_cmd: Optional[tuple] = None     # (stamp_ns, cmd, wall time)
        self.published_at: Dict[int, float] = {}
        self.newest_frame_ns: Optional[int] = None  # stamp of the newest frame published (commands must match)
        self.latencies_ms: List[float] = []
        self.base_ns = NS_PER_S                     # run-clock stamp of the current episode's t = 0
        self.episode, self.seed, self.done = 0, self.seed_start, 0   # the current episode, episodes finished
        self.obs = None                             # the env's latest observation
        self.takeover_events: List[dict] = []       # this episode's take-overs (t, last valid t, speed, brake)

    # ---------------------------------------------------------------- callbacks
    def _on_command(self, msg) -> None:
        now = time.perf_counter()
        sch = schema("/control/command")
        try:
            if isinstance(msg, bytes):
                msg = sch.from_cdr(msg)
            cmd = decode_command(msg)
        except CodecError as e:
            self.diag.reject(sch.topic, e)
            return
        s = header_ns(msg)
        # only a command for a frame this bridge published in this episode: a stamp from the future
        # would be applied when that frame comes, one from the past would replace a newer command
        # (and both would pile up in self.commands)
        newest = self.newest_frame_ns
        if newest is None or s > newest:
            self.diag.reject(sch.topic, CodecError(sch.topic, "stamp", f"stamp {s / NS_PER_S:.3f} s is from the "
                                                   f"future: the newest frame is {(newest or 0) / NS_PER_S:.3f} s"))
            return
        if s < self.base_ns or (self.latest_cmd is not None and s < self.latest_cmd[0]):
            self.diag.reject(sch.topic, CodecError(sch.topic, "stamp", f"stamp {s / NS_PER_S:.3f} s is from the "
                                                   f"past: older than this episode or the last command"))
            return
        if s == newest:
            self.commands[s] = cmd
        self.latest_cmd = (s, cmd, time.monotonic())
        t_pub = self.published_at.pop(s, None)
        if t_pub is not None:
            self.latencies_ms.append((now - t_pub) * 1e3)

    def _on_diag(self, msg) -> None:
        for st in msg.status:
            if st.name in self.require_nodes:
                vals = {kv.key: kv.value for kv in st.values}
                self.peer_ready[st.name] = vals.get("ready") == "1"
                self.peer_values[st.name] = vals
                # a stage node waiting for inputs may have lost the latched route
                if not vals.get("watchdog/inputs", "OK").startswith("OK"):
                    self.republish_route()

    # ---------------------------------------------------------------- helpers
    def _spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while True:
            rem = end - time.monotonic()
            if rem <= 0:
                return
            event_loop().spin_once(timeout_sec=min(rem, 0.05))

    def _wait_ready(self) -> bool:
        deadline = time.monotonic() + self.startup_timeout_s
        self.get_logger().info(f"waiting for {self.require_nodes or 'no nodes'} to report ready, a /control/command "
                               f"publisher and readers of /sim/ego/state + /sim/objects")
        while True:
            own = all_matched([self.sub_cmd], [self.pub_state, self.pub_objects])
            peers = all(self.peer_ready.get(n, False) for n in self.require_nodes)
            if own and peers:
                self._spin_for(self.settle_s)  # let the writer side of every match settle
                return True
            if time.monotonic() > deadline:
                missing = [n for n in self.require_nodes if not self.peer_ready.get(n, False)]
                self.get_logger().error(f"stage nodes not ready after {self.startup_timeout_s} s: {missing}"
                                        f"{'' if own else ' (no /control/command publisher)'}")
                return False
            event_loop().spin_once(timeout_sec=0.05)

    def _record_perception_rig(self) -> None:
        """The record names the sensor rig perception_node runs (it reports it on /diagnostics):
        the bridge's sensor / fov_deg / memory_s parameters are only what it records, and a params
        file or `ros2 run` that sets perception_node's alone would otherwise be recorded wrongly."""
        from ...core.perception.sensor import FRONT_FOV_DEG
        from ...evaluation.runner import recorded_rig, run_conditions
        from ...evaluation.stress import node_stress

        seen = reported_sensor(self.peer_values)
        if seen is None:
            return
        sensor, fov, memory_s, stress = seen
        self.sensing_stress = node_stress(stress, "sensing")     # what perception_node runs (recorded)
        # the default camera is recorded with a FOV only where this run gave one (as in-process)
        fov_rec = recorded_rig(sensor, None if fov == FRONT_FOV_DEG and not self.fov_deg else fov)
        mine = (self.sensor, recorded_rig(self.sensor, self.fov_deg or None), self.memory_s)
        if (sensor, fov_rec, memory_s) == mine:
            return
        self.get_logger().warning(f"perception_node runs sensor {sensor!r}, FOV {fov:g} deg, memory {memory_s:g} s: "
                                  f"recorded instead of this node's sensor parameters {mine}")
        self.sensor, self.fov_deg, self.memory_s = sensor, fov_rec or 0.0, memory_s
        self.conditions = run_conditions(self.scenario, sensor, self.time_limit_s or None, fov_rec)

    def _stress_record(self, details: List[dict]) -> dict:
        """The record's stress fields: the bridge's traffic stresses and perception_node's sensing ones."""
        from ...evaluation.stress import stress_record

        levels = {**self.stress, **self.sensing_stress}
        return stress_record(levels, details) if levels else {}

    def stamp(self, obs) -> int:
        """The run-clock stamp [ns] of an observation of the current episode."""
        return self.base_ns + seconds_to_ns(obs.t)

    def publish_route(self, route, seed: int) -> None:
        """The episode's latched route pair, stamped with its first frame (self.obs: the reset's)."""
        path, rinfo = encode_route(self.stamp(self.obs), route, episode=self.episode, seed=seed)
        self._route_xy = getattr(route, "centerline", None)
        self._route_msgs = (path, rinfo)
        self.pub_route.publish(path)
        self.pub_route_info.publish(rinfo)
        self.diag.values.update(episode=str(self.episode), seed=str(seed))

    def republish_route(self) -> None:
        """The episode's route pair again, at most once per ROUTE_RESEND_S of wall time: a stage
        node whose reader lost it (its history overwritten by another writer's burst; transient
        local only serves late joiners) would otherwise wait for it to the end of the episode.
        Nodes that have it pair it again (same stamp, same route)."""
        now = time.monotonic()
        if self._route_msgs is None or now - self._route_resent < ROUTE_RESEND_S:
            return
        self._route_resent = now
        self.pub_route.publish(self._route_msgs[0])
        self.pub_route_info.publish(self._route_msgs[1])

    def publish_frame(self, stamp_ns: int, obs) -> None:
        episode, seed, done = self.episode, self.seed, self.done
        m_obj = encode_objects(stamp_ns, obs.objects, cdr=True)
        m_state = encode_ego_state(stamp_ns, obs.t, obs.frame, episode, obs.ego, cdr=True)
        self.published_at[stamp_ns] = time.perf_counter()
        self.newest_frame_ns = stamp_ns
        self.pub_objects.publish(m_obj)
        self.pub_state.publish(m_state)
        # /clock after the two topics the pipeline starts from: every node's loop would otherwise
        # wake for the clock first (one wait-set round) before it can take the frame. Nothing in the
        # data path reads a node clock (stamps are copied from the inputs); the clock reaches k
        # within the same frame.
        self.pub_clock.publish(encode_clock(stamp_ns))
        self.pub_odom.publish(encode_odometry(stamp_ns, obs.ego))
        ego_tf = encode_ego_transform(stamp_ns, obs.ego)
        self.pub_tf.publish(ego_tf)
        if self.pub_tf2 is not None:
            self.pub_tf2.publish(encode_tf_message(self.tf_class, ego_tf))
        self.pub_status.publish(encode_status(stamp_ns, episode, seed, obs.frame, obs.t, None, done,
                                              self.episodes, self.diag.counters["sync_timeouts"]))
        if self.camera_enabled and obs.frame % self.camera_period == 0:
            self.publish_camera(stamp_ns, obs)

    def _rig(self):
        """The sensor rig perception_node uses (its sensor and FOV as recorded here)."""
        from ...core.perception.sensor import FRONT_FOV_DEG, make_sensor

        return make_sensor(self.sensor, fov_deg=self.fov_deg or FRONT_FOV_DEG)

    def publish_camera(self, stamp_ns: int, obs) -> None:
        """/sim/camera/image (the ego view or the map render) and its /sim/camera/info."""
        k = self.camera_downsample
        if self.camera_view == "ego":
            from ..egoview import render_ego_view, view_scale

            w, h = 640 // k, 480 // k
            rig = self._rig()
            img, mpp = render_ego_view(obs.ego, obs.objects, rig, w, h, route_xy=self._route_xy), view_scale(rig, h)
        else:
            img = self.env.render()
            if img is None:
                return
            img = img[::k, ::k] if k > 1 else img
            mpp = 0.0
        self.pub_image.publish(encode_image(stamp_ns, img))
        from ..egoview import camera_info

        self.pub_camera_info.publish(camera_info(stamp_ns, img.shape[1], img.shape[0], mpp))

    def command_sync(self, stamp_ns: int, obs) -> np.ndarray:
        start = time.monotonic()
        deadline = start + self.sync_timeout_s
        while stamp_ns not in self.commands:
            now = time.monotonic()
            if now - start > self.sync_fault_s:
                self.diag.count("faults")
                self.diag.set_watchdog("command", "ERROR", f"no command for frame {obs.frame} within "
                                       f"{self.sync_fault_s} s: episode ends with outcome fault")
                raise GraphFault(f"no command for frame stamp {stamp_ns} within {self.sync_fault_s} s")
            if now > deadline:   # publish the frame again: a restarted node picks it up (duplicates are ignored)
                self.diag.count("sync_timeouts")
                self.diag.set_watchdog("command", "WARN", f"no command for frame {obs.frame} after "
                                       f"{now - start:.1f} s: frame published again")
                self.get_logger().warning(f"no command for frame stamp {stamp_ns} within "
                                          f"{self.sync_timeout_s} s: frame published again",
                                          throttle_duration_sec=1.0)
                self.republish_route()
                self.publish_frame(stamp_ns, obs)
                deadline = now + self.sync_timeout_s
            event_loop().spin_once(timeout_sec=min(max(deadline - time.monotonic(), 0.0), 0.05))
        self.published_at.pop(stamp_ns, None)
        if self.diag.watchdog.get("command", ("OK",))[0] != "OK":
            self.diag.set_watchdog("command", "OK", "commands arriving")
        return self.commands.pop(stamp_ns)

    def command_real_time(self, stamp_ns: int, tick_end: float, obs) -> np.ndarray:
        self._spin_until(tick_end)
        if stamp_ns not in self.commands:
            self.diag.count("late_commands")
        newest = None
        if self.latest_cmd is not None:
            s = self.latest_cmd[0]
            if self.base_ns <= s <= stamp_ns:        # a command of this episode, not from the future
                newest = ((s - self.base_ns) / NS_PER_S, self.latest_cmd[1])
        self.commands.pop(stamp_ns, None)
        if float(obs.t) - (newest[0] if newest is not None else 0.0) > ROUTE_RESEND_S:
            self.republish_route()     # no command since the episode start or for a while: route lost?
        wd = self.watchdog
        before, was_active = wd.takeovers, wd.active
        cmd = wd.filter(float(obs.t), self.dt, newest, obs.ego, obs.objects)
        if was_active and not wd.active and self.takeover_events:
            self.takeover_events[-1]["handback_t"] = round(float(obs.t), 3)
        if wd.takeovers > before:
            self.diag.count("takeovers")
            gap = float(obs.t) - newest[0] if newest is not None else float("nan")
            ev = {"t": round(float(obs.t), 3), "last_valid_t": None if newest is None else round(newest[0], 3),
                  "speed": round(float(obs.ego[EGO["speed"]]), 3), "brake": float(cmd[CMD["brake"]]),
                  "wall": round(time.time(), 3)}
            self.takeover_events.append(ev)
            self.diag.values.update(last_takeover_t=repr(float(obs.t)), last_takeover_gap_s=repr(gap),
                                    last_takeover_brake=repr(float(cmd[CMD["brake"]])))
            self.get_logger().warning(f"command watchdog: take-over at t = {obs.t:.2f} s ({wd.state[1]})")
        if wd.active:
            self.diag.count("takeover_frames")
            held = float(obs.t) - self.takeover_events[-1]["t"] if self.takeover_events else 0.0
            if held >= self.realtime_fault_s:
                self.diag.count("faults")
                raise GraphFault(f"no valid command for {held:.1f} s of sim time (take-over since t = "
                                 f"{self.takeover_events[-1]['t']:.1f} s)")
        self.diag.set_watchdog("command", *wd.state)
        return cmd

    def _spin_until(self, t_end: float) -> None:
        while True:
            rem = t_end - time.monotonic()
            if rem <= 0:
                return
            event_loop().spin_once(timeout_sec=min(rem, 0.05))

    # ---------------------------------------------------------------- the run
    def _on_obs(self, obs, info) -> None:
        """drive_episode's observer: every observation of the env (the reset's, then each step's)."""
        self.obs = obs
        self.diag.values["frame"] = str(obs.frame)

    def run(self) -> int:
        from rclpy.executors import ExternalShutdownException

        from ...evaluation.records import resumed_graph_run
        from ...evaluation.runner import drive_episode, episode_detail

        log = self.get_logger()
        if not self._wait_ready():
            return 1
        self._record_perception_rig()
        details: List[dict] = []
        digests: Dict[str, str] = {}
        self.graph_episodes: List[dict] = []     # per episode: take-overs, wall span (restarts: the launcher)
        self.base_ns = NS_PER_S
        if self.resume:
            try:
                details, digests, self.graph_episodes, counters, self.base_ns = resumed_graph_run(
                    self.results_json, self.run_id, scenario=self.scenario, policy=self.policy,
                    seed_start=self.seed_start, episodes_planned=self.episodes)
            except ValueError as err:
                log.error(f"resume: {err}")
                return 1
            self.diag.counters.update(counters)
            log.info(f"resuming the run at episode {len(details) + 1} of {self.episodes}")
        # the run clock before the first frame. A new run starts it again at 1 s: stage nodes still
        # running from an earlier bridge see their clock go back first, so they take this run's
        # frames as a restart (FrameSync refuses an older stamp while the clock has not gone back).
        # A resumed run goes on where the bridge before it stopped: to the stage nodes its next
        # episode is the next episode, as if one bridge had driven them all.
        self.pub_clock.publish(encode_clock(self.base_ns - NS_PER_S if self.resume else NS_PER_S))
        self._spin_for(0.1)
        log.info(f"{self.scenario}: {self.episodes} episode(s) from seed {self.seed_start}, mode {self.mode}")
        driver = self.driver = GraphDriver(self)
        try:
            for e in range(len(details), self.episodes):
                self.episode, self.seed, self.done = e, self.seed_start + e, len(details)
                self.takeover_events: List[dict] = []
                wd0 = (self.watchdog.takeovers, self.watchdog.takeover_frames, self.diag.counters["sync_timeouts"])
                wall0 = time.time()
                try:
                    d = drive_episode(self.env, driver, self.seed, on_obs=self._on_obs, command_sha256=True)
                except GraphFault as err:
                    log.error(f"episode {e + 1}: {err}: outcome fault")
                    d = dict(episode_detail(self.seed, "fault", self.obs.t, self.obs.frame), command_sha256="")
                digests[str(self.seed)] = d.pop("command_sha256")
                obs = self.obs
                end_stamp = self.stamp(obs)
                self.pub_clock.publish(encode_clock(end_stamp))
                # in the record before the status announces it: an interrupt right after the status
                # (a tool that stops the run on it) must find the episode among the finished ones
                details.append(d)
                self.pub_status.publish(encode_status(end_stamp, e, self.seed, obs.frame, obs.t, d["outcome"],
                                                      len(details), self.episodes,
                                                      self.diag.counters["sync_timeouts"]))
                self.graph_episodes.append({
                    "seed": self.seed, "takeovers": self.watchdog.takeovers - wd0[0],
                    "takeover_frames": self.watchdog.takeover_frames - wd0[1],
                    "sync_timeouts": self.diag.counters["sync_timeouts"] - wd0[2],
                    "takeover_events": self.takeover_events,
                    "wall_start": round(wall0, 3), "wall_end": round(time.time(), 3)})
                self.diag.count("episodes_done")
                succ = sum(x["outcome"] == "success" for x in details) / len(details)
                log.info(f"[episode {e + 1}/{self.episodes}] seed {self.seed}: {d['outcome']} after "
                         f"{d['sim_time_s']:.1f} s ({d['steps']} frames); success so far {100 * succ:.1f} %; "
                         f"sync timeouts {self.diag.counters['sync_timeouts']}, "
                         f"take-overs {self.graph_episodes[-1]['takeovers']}")
                self.base_ns = end_stamp + NS_PER_S
                if len(details) < self.episodes:
                    self._write_record(details, digests, incomplete=True, latency=False)    # the checkpoint
                    if d["outcome"] == "fault" and self.fault_exit:
                        log.error(f"exiting with {FAULT_RESTART_EXIT} after the fault: a fresh bridge resumes "
                                  f"at episode {len(details) + 1}")
                        return FAULT_RESTART_EXIT
        except (KeyboardInterrupt, ExternalShutdownException):
            # interrupted: the record of the finished episodes, marked incomplete (no ROS calls: the
            # context is shutting down)
            log.info(f"interrupted after {len(details)} episode(s): writing the incomplete record")
            self._write_record(details, digests, incomplete=True)
            return 0
        self._spin_for(1.2)  # deliver the final status; collect the nodes' last 1 Hz diagnostics
        self.diag.publish()
        self._write_record(details, digests, incomplete=False)
        return 0

    def _write_record(self, details: List[dict], digests: Dict[str, str], incomplete: bool,
                      latency: bool = True) -> None:
        """The evaluation record (results_json) and, with `latency`, the latency log: a checkpoint
        after each episode rewrites the record only (the log grows by every frame of the run)."""
        from ...core.files import atomic_write_json
        from ...evaluation.records import summarise

        if not self.results_json and not self.latency_log:
            return
        peers = {n: {k: int(v) for k, v in vals.items() if k in ("frames", "rejected_total", "stage_errors",
                                                                  "stale_brakes") and v.lstrip("-").isdigit()}
                 for n, vals in sorted(self.peer_values.items())}
        c = self.diag.counters
        if self.results_json and (details or not incomplete):
            rec = summarise(self.scenario, self.policy, self.seed_start, details, sensor=self.sensor,
                            memory_s=self.memory_s, vehicles=None if self.vehicles < 0 else self.vehicles,
                            mode=self.mode, **self.conditions,
                            **self._stress_record(details),
                            graph={"sync_timeouts": c["sync_timeouts"],
                                   "late_commands": c["late_commands"],
                                   "rejected_commands": c["rejected_total"],
                                   # the command watchdog (real_time) and graphs that did not recover (synchronous)
                                   "takeovers": c["takeovers"], "takeover_frames": c["takeover_frames"],
                                   "faults": c["faults"],
                                   # real_time frames whose deadline had passed (re-anchored, no catch-up burst)
                                   "tick_overruns": c.get("tick_overruns", 0),
                                   "episodes": getattr(self, "graph_episodes", []),
                                   # per stage node, from its last /diagnostics report (1 Hz)
                                   "nodes": peers,
                                   "frames": int(sum(d["steps"] for d in details)),
                                   # sha256 of the float64 commands applied, per seed: equal digests =
                                   # bit-identical episodes (tests compare them with the in-process run)
                                   "command_sha256": digests})
            weights = reported_weights(self.peer_values)   # what the stage nodes drive on
            if weights:
                rec["weights"] = weights
            if self.run_id:    # what a resumed bridge continues: this run, its clock
                rec["graph"].update(run_id=self.run_id, run_clock_next_ns=int(self.base_ns))
            if incomplete:
                rec["incomplete"] = True
                rec["episodes_planned"] = self.episodes
            atomic_write_json(self.results_json, rec)
            if not incomplete:
                self.get_logger().info(f"wrote {self.results_json}")
        if self.latency_log and latency:
            driver = getattr(self, "driver", None)
            atomic_write_json(self.latency_log, {"latency_ms": self.latencies_ms, "vehicles": self.vehicles,
                                                 "scenario": self.scenario,
                                                 "in_process_ms": driver.shadow_ms if driver else [],
                                                 "in_process_mismatches": driver.shadow_mismatches if driver else 0})


def main(args=None) -> int:
    return run_node(SimBridgeNode, args, spin=lambda node: node.run())


if __name__ == "__main__":
    sys.exit(main())
