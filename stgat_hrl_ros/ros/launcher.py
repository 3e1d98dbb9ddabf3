"""`stgat-hrl-launch`: start the six nodes as separate processes and run N episodes.

    stgat-hrl-launch --scenario roundabout --episodes 20 --seed-start 100000 --json out.json
    stgat-hrl-launch --scenario roundabout --policy classical ...     # the rule-based stack

The policy is gat-hrl (config.DEFAULT_POLICY) unless --policy names another of config.GRAPH_POLICIES;
its stage parameters come from the in-process driver of that name (ros/policy_params.py).
Each node runs as its own process (`python -m stgat_hrl_ros.ros.nodes.<node> --ros-args --params-file
params/<scenario>.yaml --params-file <overrides>`), in its own session so that a terminal's
Ctrl-C reaches only the launcher, which then stops the nodes: SIGINT to each process group,
SIGKILL after a timeout, never by name. A stage node that dies is restarted (counted; more than
`--max-restarts` per node is a failure). The run ends when the bridge has written the JSON. A
bridge that ended an episode as `fault` (the graph did not recover) exits with FAULT_RESTART_EXIT;
the launcher then replaces every stage unit as well (one of them may be alive and silent) and starts
a fresh bridge, a new DDS participant that resumes the run's record at the next episode (counted as
restarts of each; a killed bridge -- the simulator -- ends the run).

DDS stays on this machine by default: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST unless the user
set it. The ROS domain is the user's ROS_DOMAIN_ID, or one derived from the pid (printed).
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

import yaml

from ..config import (
    BRIDGE_NODE,
    CONTAINER_NODE,
    DEFAULT_POLICY,
    GRAPH_POLICIES,
    NODES,
    PACKAGE,
    PERCEPTION_NODE,
    SCENARIOS,
    SENSORS,
    STAGE_NODES,
    TEST_SEED_START,
    params_file,
    private_domain_id,
)
from ..drivers.registry import AEB_HOLDS, check_options, switches
from .node import FAULT_RESTART_EXIT, STANDBY_ENV, STANDBY_GO
from .policy_params import policy_params
from .transport import EXECUTORS

RECORDER = "recorder"    # the bag recorder's key among a launcher's processes (its node: bag.RECORDER_NODE)


def graph_env(base: Optional[Dict[str, str]] = None) -> Dict[str, str]:
    env = dict(os.environ if base is None else base)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if not env.get("ROS_DOMAIN_ID"):
        env["ROS_DOMAIN_ID"] = str(private_domain_id(os.getpid()))
    env.setdefault("OMP_NUM_THREADS", "1")
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


def use_graph_env() -> None:
    """This process's ROS_DOMAIN_ID and discovery range as graph_env() gives them, so an observer
    node made here (a benchmark's) sees the graph that start_launcher() starts."""
    os.environ.update({k: v for k, v in graph_env().items() if k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")})


def start_launcher(args: Sequence[str]) -> Tuple[subprocess.Popen, List[str]]:
    """`stgat-hrl-launch ARGS` as a child in its own session (stop it with stop_process), its output
    collected line by line by a reader thread: (process, the list of lines so far)."""
    import threading

    p = subprocess.Popen([sys.executable, "-m", "stgat_hrl_ros.ros.launcher", *args], start_new_session=True,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: List[str] = []
    threading.Thread(target=lambda: lines.extend(iter(p.stdout.readline, "")), daemon=True).start()
    return p, lines


def node_pids(lines: Sequence[str]) -> Dict[str, int]:
    """{node: pid} from a launcher's output: its "started ..." line, then any restart's
    "restarted <node> (pid N)" line."""
    import re

    pids: Dict[str, int] = {}
    for ln in list(lines):
        if "started " in ln or "restarted " in ln:
            pids.update({n: int(p) for n, p in re.findall(r"(\w+_node|\w+_container) \(pid (\d+)\)", ln)})
    return pids


def interrupt_on_stop_signals() -> None:
    """SIGTERM raises KeyboardInterrupt in the main thread, as Ctrl-C does, so that the `finally`
    blocks of a tool stop what it started in process groups of their own (launchers, shards).
    SIGINT is set to raise it too, explicitly: a process started in the background of a
    non-interactive shell (`cmd &` in a script, nohup) inherits SIGINT ignored, Python then
    installs no handler, and the SIGINT that stops a launcher or a node did nothing (a stopped
    fault bench left its graphs driving). Its children inherit the handler's default, not the
    ignore."""
    def _raise(*_):
        raise KeyboardInterrupt()
    signal.signal(signal.SIGTERM, _raise)
    signal.signal(signal.SIGINT, signal.default_int_handler)


def stop_process(proc: subprocess.Popen, timeout: float = 5.0) -> Optional[int]:
    """stop_processes for one. Returns the exit code."""
    stop_processes([proc], timeout)
    return proc.returncode


def _signal_group(proc: subprocess.Popen, sig: int) -> bool:
    """`sig` to the process group `proc` leads, or to `proc` alone where it leads none (it was
    started in another's group, as a launch parent's children are); never by name. False once
    the process is gone."""
    try:
        os.killpg(proc.pid, sig)
        return True
    except ProcessLookupError:
        pass
    if proc.poll() is not None:
        return False
    try:
        os.kill(proc.pid, sig)
        return True
    except ProcessLookupError:
        return False


def stop_processes(procs: Sequence[subprocess.Popen], timeout: float = 5.0) -> None:
    """SIGINT (and SIGCONT, so that a frozen one can take it) to each process group, then SIGKILL
    to those still running `timeout` [s] later, all together. A process that leads no group of
    its own is signalled alone (before, the group signal's ESRCH left it running and the wait for
    it hung)."""
    live = [p for p in procs if p.poll() is None]
    for p in live:
        for sig in (signal.SIGINT, signal.SIGCONT):
            if not _signal_group(p, sig):
                break
    end = time.monotonic() + timeout
    for p in live:
        try:
            p.wait(timeout=max(end - time.monotonic(), 0.0))
        except subprocess.TimeoutExpired:
            _signal_group(p, signal.SIGKILL)
            p.wait()


# ---------------------------------------------------------------- the node table (launcher and launch file)
@dataclass(frozen=True)
class NodeSpec:
    """One node of the graph as both stgat-hrl-launch and launch/graph.launch.py start it: the
    console script `executable` (= the node module), its node `name`, the parameter files in
    order, then `parameters` (the launcher's overrides) on top."""
    executable: str
    name: str
    params_files: Tuple[str, ...]
    parameters: Dict[str, object] = field(default_factory=dict)
    namespace: str = ""     # '' = none; else '/car1': topics, /clock and /diagnostics move with it

    def ros_args(self) -> List[str]:
        """The namespace as ROS arguments: the node's namespace, and the sim clock the bridge
        publishes in it (rclpy's time source subscribes to the absolute /clock)."""
        if not self.namespace:
            return []
        return ["-r", f"__ns:={self.namespace}", "-r", f"/clock:={self.namespace}/clock"]


def node_overrides(scenario: str, policy: str = DEFAULT_POLICY, episodes: int = 1, seed_start: int = TEST_SEED_START,
                   json_path: str = "", sensor: str = "front", vehicles: Optional[int] = None,
                   busy_poll_us: Optional[int] = None, executor: Optional[str] = None,
                   memory_s: Optional[float] = None, fov_deg: Optional[float] = None, mode: Optional[str] = None,
                   camera: Optional[bool] = None, record: bool = False,
                   overrides: Optional[Dict[str, Dict[str, object]]] = None,
                   options: Optional[Dict[str, object]] = None) -> Dict[str, Dict[str, object]]:
    """{node: {parameter: value}} the graph sets on top of params/<scenario>.yaml: the policy's stage
    parameters (policy_params) and the run's (episodes, seeds, record path, sensor, ...). record:
    a bag recorder runs beside (ros/bag.py): the bridge waits for it to report ready before frame 0.
    options: the policy's options (drivers.registry.make_driver), e.g. {"risk_response": True}."""
    node_params: Dict[str, Dict[str, object]] = {n: {} for n in NODES}
    for node, kv in policy_params(policy, scenario, sensor, options).items():
        node_params[node].update(kv)
    node_params[BRIDGE_NODE].update(scenario=scenario, episodes=int(episodes), seed_start=int(seed_start),
                                    results_json=json_path, policy=policy, sensor=sensor)
    if vehicles is not None:
        node_params[BRIDGE_NODE]["vehicles"] = int(vehicles)
    node_params[PERCEPTION_NODE]["sensor"] = sensor
    if busy_poll_us is not None:
        for n in STAGE_NODES:
            node_params[n]["busy_poll_us"] = int(busy_poll_us)
    if executor is not None:
        for n in NODES:
            node_params[n]["executor"] = executor
    if memory_s is not None:
        node_params[PERCEPTION_NODE]["memory_s"] = float(memory_s)
        node_params[BRIDGE_NODE]["memory_s"] = float(memory_s)
    if fov_deg is not None:
        node_params[PERCEPTION_NODE]["fov_deg"] = float(fov_deg)
        node_params[BRIDGE_NODE]["fov_deg"] = float(fov_deg)   # recorded in the evaluation record
    if mode is not None:
        node_params[BRIDGE_NODE]["mode"] = mode
    if camera is not None:
        node_params[BRIDGE_NODE]["camera_enabled"] = bool(camera)
    if record:
        from .bag import RECORDER_NODE

        node_params[BRIDGE_NODE]["require_nodes"] = list(STAGE_NODES) + [RECORDER_NODE]
    for node, kv in (overrides or {}).items():
        node_params.setdefault(node, {}).update(kv)
    return node_params


def check_namespace(namespace: str) -> str:
    """'' or an absolute ROS namespace ('/car1'); ValueError otherwise."""
    ns = (namespace or "").rstrip("/")
    if ns and (not ns.startswith("/") or not all(p and (p[0].isalpha() or p[0] == "_") and
                                                  all(c.isalnum() or c == "_" for c in p) for p in ns[1:].split("/"))):
        raise ValueError(f"namespace must be '' or absolute like '/car1', got {namespace!r}")
    return ns


def node_table(params_files: Sequence[str], node_params: Dict[str, Dict[str, object]],
               units: Sequence[str] = STAGE_NODES, namespace: str = "") -> List[NodeSpec]:
    """The graph's processes in start order: the stage nodes, then the bridge (it starts the
    episodes once every stage reports ready). params_files: params/<scenario>.yaml + the user's."""
    files = tuple(str(p) for p in params_files)
    ns = check_namespace(namespace)
    return [NodeSpec(n, n, files, dict(node_params.get(n, {})), ns) for n in tuple(units) + (BRIDGE_NODE,)]


def graph_table(scenario: str, params_files: Sequence[str] = (), namespace: str = "", **run) -> List[NodeSpec]:
    """node_table for a run given by its arguments (node_overrides' keywords): what
    launch/graph.launch.py starts."""
    files = [str(params_file(f"{scenario}.yaml"))] + [str(Path(p).resolve()) for p in params_files]
    return node_table(files, node_overrides(scenario, **run), namespace=namespace)


def recorder_command(out_dir: str, namespace: str = "") -> List[str]:
    """The bag recorder process of a recorded run (ros/bag.py), every topic of msg_schemas/."""
    return [sys.executable, "-m", f"{PACKAGE}.ros.bag", "record", "--out", str(out_dir)] + (
        ["--namespace", namespace] if namespace else [])


def write_overrides(node_params: Dict[str, Dict[str, object]], path) -> str:
    """The overrides as a ROS parameter file (one section per node that has any, keyed `/**/<node>`:
    any namespace)."""
    doc = {f"/**/{n}": {"ros__parameters": kv} for n, kv in node_params.items() if kv}
    Path(path).write_text(yaml.safe_dump(doc, sort_keys=True))
    return str(path)


class GraphLauncher:
    """Start, supervise and stop the node graph for one evaluation run."""

    def __init__(self, scenario: str, episodes: int, seed_start: int, json_path: Optional[str],
                 policy: str = DEFAULT_POLICY, params_files: Sequence[str] = (), vehicles: Optional[int] = None,
                 sensor: str = "front", overrides: Optional[Dict[str, Dict[str, object]]] = None,
                 max_restarts: int = 3, log_dir: Optional[str] = None, env: Optional[Dict[str, str]] = None,
                 verbose: bool = True, stop_timeout: float = 5.0, container: bool = False,
                 memory_s: Optional[float] = None, busy_poll_us: Optional[int] = None,
                 fov_deg: Optional[float] = None, executor: Optional[str] = None, record_dir: Optional[str] = None,
                 namespace: str = "", options: Optional[Dict[str, object]] = None, warm_standby: bool = False):
        if policy not in GRAPH_POLICIES:
            raise ValueError(f"policy {policy!r} has no node graph; available: {', '.join(GRAPH_POLICIES)}")
        if executor is not None and executor not in EXECUTORS:
            raise ValueError(f"executor must be one of {EXECUTORS}, got {executor!r}")
        self.executor = executor
        self.namespace = check_namespace(namespace)
        self.record_dir = str(Path(record_dir).resolve()) if record_dir else None
        if self.record_dir and Path(self.record_dir).exists():
            raise ValueError(f"--record: {self.record_dir} exists (a bag is written to a new directory)")
        self.scenario, self.episodes, self.seed_start = scenario, int(episodes), int(seed_start)
        self.json_path = str(Path(json_path).resolve()) if json_path else ""
        self.policy, self.vehicles, self.sensor, self.memory_s = policy, vehicles, sensor, memory_s
        from ..core.perception.sensor import check_front_fov

        # [deg] None: the parameter files' (90)
        self.fov_deg = None if fov_deg is None else check_front_fov(sensor, fov_deg)
        self.params_files = [str(params_file(f"{scenario}.yaml"))] + [str(Path(p).resolve()) for p in params_files]
        self.overrides = overrides or {}
        self.options = dict(options or {})     # the policy's options (make_driver), e.g. risk_response
        self.max_restarts = int(max_restarts)
        self.log_dir = Path(log_dir) if log_dir else None
        self.env = graph_env(env)
        self.verbose = verbose
        self.stop_timeout = stop_timeout
        self.procs: Dict[str, subprocess.Popen] = {}
        # container: the five stage nodes in one process (ros/nodes/container.py), the bridge apart
        self.units = ((CONTAINER_NODE,) if container else STAGE_NODES)
        # the stage nodes' busy_poll_us (transport.EventLoop.busy_poll): off unless asked for
        if busy_poll_us is not None and busy_poll_us < 0:
            raise ValueError(f"busy_poll_us must be >= 0, got {busy_poll_us}")
        self.busy_poll_us = busy_poll_us
        self.restarts: Dict[str, int] = {n: 0 for n in self.units + (BRIDGE_NODE,)}
        # warm_standby: a second process per stage unit, torch imported, waiting outside ROS
        # (ros/node.py wait_as_standby); a unit that dies is replaced by it, and a new one is started
        self.warm_standby = bool(warm_standby)
        self.standbys: Dict[str, subprocess.Popen] = {}
        self.standby_restarts: Dict[str, int] = {n: 0 for n in self.units}
        self.restart_log: List[tuple] = []    # (node, wall time) of each restart
        self._tmp = tempfile.TemporaryDirectory(prefix="stgat_hrl_launch_")
        self._logs: List = []
        # the bridge always writes the record (a restarted bridge resumes it): --json, or one of our own
        self.record_path = self.json_path or str(Path(self._tmp.name) / "record.json")
        self.run_id = uuid.uuid4().hex

    def say(self, msg: str) -> None:
        if self.verbose:
            print(f"[stgat-hrl-launch] {msg}", flush=True)

    # ---------------------------------------------------------------- parameters
    def node_params(self) -> Dict[str, Dict[str, object]]:
        """{node: {parameter: value}}: what the launcher sets on top of the parameter files."""
        return node_overrides(self.scenario, self.policy, self.episodes, self.seed_start, self.json_path,
                              sensor=self.sensor, vehicles=self.vehicles, busy_poll_us=self.busy_poll_us,
                              executor=self.executor, memory_s=self.memory_s, fov_deg=self.fov_deg,
                              record=bool(self.record_dir), overrides=self.overrides, options=self.options)

    def table(self) -> List[NodeSpec]:
        """The node table this launcher starts (node_table, the launch file's too)."""
        return node_table(self.params_files, self.node_params(), units=self.units, namespace=self.namespace)

    def _override_file(self, resume: bool = False) -> str:
        """The run's parameters over the parameter files; resume: for a bridge started again after a
        fault (it continues the run's record)."""
        node_params = self.node_params()
        # what supervising adds on top of the graph's table (not part of it: the launch file has no
        # supervisor): the bridge exits after a fault and is started again, resuming the run's
        # record (the user's overrides win)
        sup = {"fault_exit": True, "run_id": self.run_id, "results_json": self.record_path, "resume": resume}
        mine = self.overrides.get(BRIDGE_NODE, {})
        node_params[BRIDGE_NODE].update({k: v for k, v in sup.items() if k not in mine})
        return write_overrides(node_params, Path(self._tmp.name) / f"overrides{'-resume' if resume else ''}.yaml")

    # ---------------------------------------------------------------- processes
    def start_stages(self) -> None:
        """Start the stage nodes of this launcher's table without the bridge (`stgat-hrl bag play
        --stages`: the bag is the simulator); `shutdown` stops them."""
        override = self._override_file()
        for spec in self.table():
            if spec.name != BRIDGE_NODE:
                self._start(spec.name, override)

    def command(self, node: str, override: str) -> List[str]:
        if node == CONTAINER_NODE:
            cmd = [sys.executable, "-m", f"{PACKAGE}.ros.nodes.container", *STAGE_NODES, "--ros-args"]
        else:
            cmd = [sys.executable, "-m", f"{PACKAGE}.ros.nodes.{node}", "--ros-args"]
        for p in self.params_files + [override]:
            cmd += ["--params-file", p]
        return cmd + NodeSpec(node, node, (), {}, self.namespace).ros_args()

    def _start(self, node: str, override: str, standby: bool = False) -> None:
        out = None
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            out = open(self.log_dir / f"{node}.log", "ab")
            self._logs.append(out)
        proc = subprocess.Popen(self.command(node, override), start_new_session=True,
                                env=dict(self.env, **{STANDBY_ENV: "1"}) if standby else self.env,
                                stdin=subprocess.PIPE if standby else None,
                                stdout=out, stderr=subprocess.STDOUT if out else None)
        (self.standbys if standby else self.procs)[node] = proc

    def _restart(self, node: str, override: str) -> None:
        """A stage unit that died: its warm standby takes over where there is one alive (it only has
        to join ROS), otherwise a new process; then a new standby waits behind it."""
        sb = self.standbys.pop(node, None)
        taken = False
        if sb is not None and sb.poll() is None:
            try:
                sb.stdin.write(f"{STANDBY_GO}\n".encode())
                sb.stdin.close()
                taken = True
            except OSError:          # it died just now
                stop_process(sb, self.stop_timeout)
        if taken:
            self.procs[node] = sb
            self.standby_restarts[node] += 1
        else:
            self._start(node, override)
        self.say(f"restarted {node} (pid {self.procs[node].pid}){' from its warm standby' if taken else ''}")
        if self.warm_standby:
            self._start(node, override, standby=True)
            self.say(f"warm standby {node} (pid {self.standbys[node].pid})")

    def _replace_stage_units(self, override: str) -> None:
        """After a `fault` episode every stage unit is replaced too, not the bridge alone: a unit
        can be alive and silent (a hung process, or a reader that stopped taking data -- seen in the
        fault campaigns: risk_node stopped at one frame while every process ran), and no check
        from outside tells which one; the car is stopped and the episode over, so the whole graph
        starts fresh (from the warm standbys where there are some). Counted as restarts."""
        stop_processes([self.procs[n] for n in self.units], self.stop_timeout)
        for n in self.units:
            self._count_restart(n)
            self._restart(n, override)

    def _count_restart(self, node: str) -> int:
        """One restart of `node` counted (per node, and with its wall time for the per-episode
        counts of the record); returns how many it has had."""
        self.restarts[node] += 1
        self.restart_log.append((node, time.time()))
        return self.restarts[node]

    def run(self) -> int:
        """Start everything, supervise until the bridge exits; returns the exit status."""
        override = self._override_file()
        self.say(f"{self.scenario}: {self.episodes} episode(s) from seed {self.seed_start}, policy {self.policy}, "
                 f"ROS_DOMAIN_ID={self.env['ROS_DOMAIN_ID']} "
                 f"ROS_AUTOMATIC_DISCOVERY_RANGE={self.env['ROS_AUTOMATIC_DISCOVERY_RANGE']}")
        rc = 1
        try:
            if self.record_dir:   # first: the bridge waits for it (require_nodes), it stops last
                self.procs[RECORDER] = subprocess.Popen(recorder_command(self.record_dir, self.namespace), env=self.env,
                                                          start_new_session=True)
            for spec in self.table():   # the stage nodes (or their container), then the bridge
                self._start(spec.name, override)
            self.say(f"started {', '.join(f'{n} (pid {p.pid})' for n, p in self.procs.items())}")
            if self.warm_standby:
                for n in self.units:
                    self._start(n, override, standby=True)
                self.say(f"warm standbys: {', '.join(f'{n} (pid {p.pid})' for n, p in self.standbys.items())}")
            while True:
                time.sleep(0.2)
                b = self.procs[BRIDGE_NODE].poll()
                if b == FAULT_RESTART_EXIT and self.restarts[BRIDGE_NODE] < self.max_restarts:
                    k = self._count_restart(BRIDGE_NODE)
                    self.say(f"{BRIDGE_NODE} ended an episode as fault; restart {k}/"
                             f"{self.max_restarts}: a fresh bridge resumes the run")
                    self._replace_stage_units(override)
                    self._start(BRIDGE_NODE, self._override_file(resume=True))
                    self.say(f"restarted {BRIDGE_NODE} (pid {self.procs[BRIDGE_NODE].pid})")
                    continue
                if b is not None:
                    rc = b
                    if b == 0:
                        self.say("episodes done")
                    else:
                        self.say(f"{BRIDGE_NODE} exited with {b}: failure")
                    break
                failed = False
                for n in self.units:
                    c = self.procs[n].poll()
                    if c is None:
                        continue
                    if c == 2:  # refused its parameters: restarting cannot help
                        self.say(f"{n} refused its parameters (exit 2): failure")
                        failed = True
                        break
                    k = self._count_restart(n)
                    if k > self.max_restarts:
                        self.say(f"{n} died (exit {c}) more than {self.max_restarts} times: failure")
                        failed = True
                        break
                    self.say(f"{n} died (exit {c}); restart {k}/{self.max_restarts}")
                    self._restart(n, override)
                if failed:
                    rc = 1
                    break
        except KeyboardInterrupt:
            self.say("interrupted: stopping the graph")
            rc = 130
        finally:
            self.shutdown()
        if rc == 0 and self.json_path and not Path(self.json_path).is_file():
            self.say(f"bridge exited 0 but {self.json_path} is missing")
            rc = 1
        if self.json_path and Path(self.json_path).is_file():
            self._add_restarts()
        return rc

    def _add_restarts(self) -> None:
        """The node restarts into the bridge's record: graph.restarts per node, and per episode
        (graph.episodes[i].restarts: those whose wall time falls in the episode's span)."""
        from ..core.files import atomic_write_json

        try:
            rec = json.loads(Path(self.json_path).read_text())
        except (OSError, ValueError):
            return
        g = rec.setdefault("graph", {})
        g["restarts"] = dict(self.restarts)
        if self.warm_standby:
            g["standby_restarts"] = dict(self.standby_restarts)    # of those, taken over by a warm standby
        for ep in g.get("episodes", []):
            ep["restarts"] = {}
            for n, t in self.restart_log:
                if ep.get("wall_start", 0) <= t <= ep.get("wall_end", 0) + 0.5:
                    ep["restarts"][n] = ep["restarts"].get(n, 0) + 1
        atomic_write_json(self.json_path, rec)

    def shutdown(self) -> None:
        """The bridge first (it stops producing frames), then the stage nodes and the standbys
        together (one stop timeout for all of them, not one each), the bag recorder last (it takes
        what they publish to the end)."""
        if BRIDGE_NODE in self.procs:
            stop_process(self.procs[BRIDGE_NODE], self.stop_timeout)
        for sb in self.standbys.values():     # never joined: stdin closed, they exit 0
            try:
                sb.stdin.close()
            except OSError:
                pass
        stop_processes([p for n, p in self.procs.items() if n not in (BRIDGE_NODE, RECORDER)]
                       + list(self.standbys.values()), self.stop_timeout)
        if RECORDER in self.procs:
            stop_process(self.procs[RECORDER], self.stop_timeout)
        self.standbys.clear()
        for f in self._logs:
            f.close()
        self._logs.clear()

    def __del__(self):
        try:
            self._tmp.cleanup()
        except Exception:  # noqa: BLE001
            pass


# ---------------------------------------------------------------- API for `stgat-hrl evaluate --graph`
def run_graph(scenario: str, policy: str, episodes: int, seed_start: int, json_path: str,
              vehicles: Optional[int] = None, sensor: str = "front", params_files: Sequence[str] = (),
              overrides: Optional[Dict[str, Dict[str, object]]] = None, camera: bool = False,
              log_dir: Optional[str] = None, verbose: bool = True, max_restarts: int = 3,
              container: bool = False, memory_s: Optional[float] = None, fov_deg: Optional[float] = None,
              executor: Optional[str] = None, options: Optional[Dict[str, object]] = None,
              stress: Optional[Dict[str, float]] = None) -> dict:
    """Run the evaluation through the node graph; returns the record the bridge wrote to json_path
    (the same record as the in-process `stgat_hrl_ros.evaluation.evaluate`). The camera is off
    by default (nothing consumes it in an evaluation). container: the five stage nodes share one
    process (ros/nodes/container.py). executor: the nodes' event loop (transport.EXECUTORS; None = the
    parameter files'). options: the policy's options (make_driver). stress: {name: level}
    (stress_overrides). Raises RuntimeError on failure."""
    ov = {BRIDGE_NODE: {"camera_enabled": bool(camera)}}
    for node, kv in stress_overrides(stress or {}).items():
        ov.setdefault(node, {}).update(kv)
    for n, kv in (overrides or {}).items():
        ov.setdefault(n, {}).update(kv)
    lau = GraphLauncher(scenario, episodes, seed_start, json_path, policy=policy, params_files=params_files,
                        vehicles=vehicles, sensor=sensor, overrides=ov, log_dir=log_dir, verbose=verbose,
                        max_restarts=max_restarts, container=container, memory_s=memory_s, fov_deg=fov_deg,
                        executor=executor, options=options)
    rc = lau.run()
    if rc != 0:
        raise RuntimeError(f"node graph run failed (exit {rc}); restarts: {lau.restarts}")
    with open(json_path) as fh:
        rec = json.load(fh)
    rec.setdefault("graph", {})["restarts"] = dict(lau.restarts)
    rec.update(check_options(policy, **(options or {})))   # recorded as the in-process evaluation records them
    rec.update(switches(policy, options))
    return rec


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="stgat-hrl-launch", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", required=True, choices=SCENARIOS)
    p.add_argument("--episodes", type=int, default=1)
    p.add_argument("--seed-start", type=int, default=TEST_SEED_START)
    p.add_argument("--json", default="", help="evaluation record path (written atomically by the bridge)")
    p.add_argument("--policy", default=DEFAULT_POLICY, choices=GRAPH_POLICIES,
                   help=f"the in-process policy the graph runs (default {DEFAULT_POLICY}; classical: the rule-based stack)")
    p.add_argument("--params-file", action="append", default=[], help="extra ROS parameter file(s), applied last")
    p.add_argument("--vehicles", type=int, default=None)
    p.add_argument("--sensor", default="front", choices=SENSORS)
    p.add_argument("--memory-s", type=float, default=None,
                   help="[s] perception track coasting (default: the parameter file's, 2.0; 0 = off)")
    p.add_argument("--fov-deg", type=float, default=None,
                   help="[deg] front camera field of view, in (0, 360] (default: the parameter file's, 90)")
    p.add_argument("--mode", default=None, choices=("synchronous", "real_time"))
    p.add_argument("--no-camera", action="store_true", help="do not render /sim/camera/image")
    p.add_argument("--max-restarts", type=int, default=3)
    p.add_argument("--warm-standby", action="store_true",
                   help="keep a second process per stage node, torch imported, outside ROS: a node that dies is "
                        "replaced by it (it only joins), cutting a learned node's restart from the seconds its "
                        "imports take")
    p.add_argument("--log-dir", default=None, help="write each node's output to <dir>/<node>.log")
    p.add_argument("--container", action="store_true",
                   help="run the five stage nodes in one process (ros/nodes/container.py); the bridge stays separate")
    p.add_argument("--busy-poll-us", type=int, default=None,
                   help="[us] stage nodes poll this long for the next frame before they block (keeps their "
                        "core awake; try 3000 with --container, which has a core to itself; default: the "
                        "parameter files' 0)")
    p.add_argument("--namespace", default="", help="run the graph under this namespace (e.g. /car1): its topics, "
                   "/clock and /diagnostics move with it, so several graphs share one ROS domain")
    p.add_argument("--record", default=None, metavar="DIR",
                   help="record every topic into a new rosbag2 (MCAP) directory DIR (ros/bag.py; needs rosbags)")
    p.add_argument("--risk-response", default=None, choices=("on", "off"),
                   help="the learned stacks' risk-constrained response: vehicles that do not move as predicted "
                        "checked at constant velocity too (core.anomaly; risk_node anomaly.enabled) and the AEB's "
                        "brake held behind a queued car (controller_node wcsac.aeb_hold_queue); default off")
    p.add_argument("--aeb-hold", default=None, choices=AEB_HOLDS,
                   help="the AEB hold of the learned stacks with the AEB (controller_node wcsac.aeb_hold_s / "
                        "aeb_hold_queue): after every act (always) or behind a queued car (queue); default off, "
                        "queue with --risk-response on")
    p.add_argument("--yield-gate", default=None, choices=("on", "off"),
                   help="gap acceptance at yield lines for gat-hrl / hrl-mlp (core.control.shield.YieldGate: "
                        "risk_node crossing_check, controller_node wcsac.yield_gate_s); default: the policy's")
    p.add_argument("--stress", action="append", metavar="NAME[=LEVEL]",
                   help="a seeded stress of the run (repeatable; evaluation/stress.py): traffic violators=p, "
                        "hard_brake=p, stalled=p, speeders=p (the bridge's `stress` parameter); sensing noise=sigma, "
                        "misses=p, latency=k, occlusion (perception_node's); recorded as evaluate records it")
    p.add_argument("--executor", default=None, choices=EXECUTORS,
                   help="every node's event loop: dataloop (ros/dataloop.py, the default) or rclpy (rclpy's "
                        "SingleThreadedExecutor)")
    return p


def stress_overrides(levels: Dict[str, float]) -> Dict[str, Dict[str, object]]:
    """{name: level} (evaluation.stress.parse_stress) as the nodes' `stress` parameters: the traffic
    stresses the bridge's, the sensing ones perception_node's."""
    from ..evaluation.stress import stress_by_node, stress_param

    return {node: {"stress": stress_param(part)} for node, part in stress_by_node(levels).items()}


def launch_options(risk_response: Optional[str] = None, aeb_hold: Optional[str] = None,
                   yield_gate: Optional[str] = None) -> Optional[Dict[str, object]]:
    """The policy options (make_driver) from the strings stgat-hrl-launch's flags and
    graph.launch.py's arguments give ('' or None = not set); None for none. aeb_hold's value is
    checked where every policy option is (drivers.registry.check_options)."""
    options: Dict[str, object] = {}
    for name, value in (("risk_response", risk_response), ("yield_gate", yield_gate)):
        if value not in (None, "", "on", "off"):
            raise ValueError(f"{name} must be on or off, got {value!r}")
        if value:
            options[name] = value == "on"
    if aeb_hold:
        options["aeb_hold"] = aeb_hold
    return options or None


def main(argv: Optional[List[str]] = None) -> int:
    args = build_parser().parse_args(argv)
    if args.episodes < 1:
        print("--episodes must be >= 1", file=sys.stderr)
        return 2
    ov: Dict[str, Dict[str, object]] = {BRIDGE_NODE: {}}
    if args.mode:
        ov[BRIDGE_NODE]["mode"] = args.mode
    if args.no_camera:
        ov[BRIDGE_NODE]["camera_enabled"] = False
    interrupt_on_stop_signals()
    try:
        if args.stress:
            from ..evaluation.stress import parse_stress

            for node, kv in stress_overrides(parse_stress(args.stress)).items():
                ov.setdefault(node, {}).update(kv)
        lau = GraphLauncher(args.scenario, args.episodes, args.seed_start, args.json or None, policy=args.policy,
                            params_files=args.params_file, vehicles=args.vehicles, sensor=args.sensor, overrides=ov,
                            max_restarts=args.max_restarts, log_dir=args.log_dir, container=args.container,
                            memory_s=args.memory_s, busy_poll_us=args.busy_poll_us, fov_deg=args.fov_deg,
                            executor=args.executor, record_dir=args.record, namespace=args.namespace,
                            options=launch_options(args.risk_response, args.aeb_hold, args.yield_gate),
                            warm_standby=args.warm_standby)
    except ValueError as e:
        print(f"stgat-hrl-launch: {e}", file=sys.stderr)
        return 2
    rc = lau.run()
    if rc == 0 and args.json:
        with open(args.json) as fh:
            rec = json.load(fh)
        from ..evaluation.records import format_table

        print(format_table([rec]))
        lost = sum(lau.restarts.values())
        print(f"sync timeouts: {rec.get('graph', {}).get('sync_timeouts')}, node restarts: {lost}")
    return rc


if __name__ == "__main__":
    sys.exit(main())
