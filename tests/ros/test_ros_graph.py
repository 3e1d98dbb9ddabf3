"""The whole graph in real processes (launcher), watched by outside plain rclpy subscriptions.

* every topic of msg_schemas/ arrives with its documented type, frame and rate;
* synchronous mode reproduces the in-process `classical` episodes bit for bit (the sha256 of the
  applied commands per seed) and the evaluation record has the in-process fields;
* use_sim_time works (stage nodes' diagnostics are stamped on the bridge's /clock).
"""
import json
import subprocess
import sys
import time

import numpy as np
import pytest
from ros_helpers import command_digest  # noqa: E402

from stgat_hrl_ros.ros import codecs as codec

pytestmark = pytest.mark.slow      # runs the node graph

SCENARIO, SEEDS, VEHICLES, TIME_LIMIT = "roundabout", (3, 4), 20, 8.0
PER_FRAME = ("/sim/ego/state", "/sim/objects", "/sim/ego/odometry", "/perception/graph",
             "/prediction/trajectories", "/prediction/latent", "/planning/trajectory/points",
             "/planning/trajectory", "/risk/assessment", "/control/command")


def _in_process_digests():
    from stgat_hrl_ros.drivers.classical import ClassicalStack
    from stgat_hrl_ros.sim import make_env

    env = make_env(SCENARIO, vehicles=VEHICLES, time_limit_s=TIME_LIMIT)
    return {seed: command_digest(env, ClassicalStack(scenario=SCENARIO, sensor="front"), seed) for seed in SEEDS}


@pytest.fixture(scope="module")
def graph_run(tmp_path_factory, rclpy_node):
    tmp = tmp_path_factory.mktemp("graph")
    over = tmp / "over.yaml"
    over.write_text(f"sim_bridge_node:\n  ros__parameters:\n    time_limit_s: {TIME_LIMIT}\n"
                    "    diagnostics_period_s: 0.5\n    camera_enabled: true\n    settle_s: 2.0\n")
    from stgat_hrl_ros.ros.dataloop import LoopNode, data_loop

    # plain rclpy subscriptions; taken from one wait set (like a C++ tool would) rather than by
    # rclpy's executor, one callback per ~1 ms wake-up, which falls behind a synchronous-mode graph
    # that runs faster than real time and loses samples beyond the writers' depth of 10
    node = LoopNode(f"test_observer_{rclpy_node.get_name()}", start_parameter_services=False)
    loop = data_loop()
    got = {t: [] for t in codec.load_schemas()}
    for t, sch in codec.load_schemas().items():
        qos = sch.qos_profile()
        qos.depth = max(qos.depth, 50)  # an observer keeps more than the writer's depth (best-effort topics)
        loop.subscribe(node, sch.msg_class(), t, lambda m, _t=t: got[_t].append((time.monotonic(), m)), qos)

    def spin(pred, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end and not pred():
            loop.spin_once(0.02)
    js = tmp / "graph.json"
    cmd = [sys.executable, "-m", "stgat_hrl_ros.ros.launcher", "--scenario", SCENARIO, "--policy", "classical",
           "--episodes", str(len(SEEDS)), "--seed-start", str(SEEDS[0]), "--json", str(js), "--vehicles", str(VEHICLES), "--params-file", str(over),
           "--log-dir", str(tmp / "logs")]
    p = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        spin(lambda: p.poll() is not None, 150)
        spin(lambda: False, 0.5)
    finally:
        from stgat_hrl_ros.ros.launcher import stop_process

        stop_process(p)
        node.destroy_node()
    out = p.stdout.read()
    logs = {f.name: f.read_text()[-3000:] for f in (tmp / "logs").glob("*.log")}
    assert p.returncode == 0, (out, logs)
    return json.loads(js.read_text()), got, out


def test_graph_reproduces_in_process_episodes_bit_for_bit(graph_run):
    rec, _, out = graph_run
    ref = _in_process_digests()
    assert rec["scenario"] == SCENARIO and rec["policy"] == "classical" and rec["episodes"] == len(SEEDS)
    for k in ("success_rate", "collision_rate", "timeout_rate", "offroad_rate", "seed_start", "episodes_detail"):
        assert k in rec
    assert rec["graph"]["sync_timeouts"] == 0 and rec["graph"]["rejected_commands"] == 0
    nodes = rec["graph"]["nodes"]
    assert set(nodes) == {"perception_node", "prediction_node", "planner_node", "risk_node", "controller_node"}
    assert all(v["rejected_total"] == 0 and v["stage_errors"] == 0 for v in nodes.values())
    assert nodes["controller_node"]["stale_brakes"] == 0
    for d in rec["episodes_detail"]:
        digest, outcome, sim_time, steps = ref[d["seed"]]
        assert (d["outcome"], d["sim_time_s"], d["steps"]) == (outcome, sim_time, steps)
        assert rec["graph"]["command_sha256"][str(d["seed"])] == digest, f"seed {d['seed']} diverged"
    assert "episodes done" in out


def test_outside_subscriber_receives_every_topic_with_documented_type_and_rate(graph_run):
    rec, got, _ = graph_run
    schemas = codec.load_schemas()
    for t, sch in schemas.items():
        assert got[t], f"nothing received on {t}"
        cls = sch.msg_class()
        assert all(isinstance(m, cls) for _, m in got[t]), t
        if sch.frame and hasattr(got[t][0][1], "header"):
            assert {m.header.frame_id for _, m in got[t]} == {sch.frame}, t
    # frames the observer saw, from /sim/status (running records)
    status = [codec.decode_status(m) for _, m in got["/sim/status"]]
    frames = {codec.header_ns(m) for (_, m), s in zip(got["/sim/status"], status) if s["outcome"] is None}
    total = sum(d["steps"] for d in rec["episodes_detail"])
    assert len(frames) >= total - 10, (len(frames), total)          # observer may join a few frames late
    first = min(frames)
    for t in PER_FRAME:                                              # 10 Hz sim time: one per frame
        stamps = [codec.header_ns(m) for _, m in got[t]]
        assert len(stamps) == len(set(stamps)), f"{t}: duplicate frames"
        assert {s for s in frames if s >= first} <= set(stamps), f"{t}: missing frames"
        gaps = np.diff(sorted(s for s in stamps if s in frames)) / 1e9
        assert np.isclose(np.min(gaps), 0.1), t                      # 0.1 s sim time apart
    assert {codec.stamp_to_ns(m.clock) for _, m in got["/clock"]} >= frames  # clock ticks every frame (+ episode ends)
    for t, every in (("/sim/camera/image", 5), ("/prediction/markers", 5)):  # 2 Hz sim time, best effort
        n, expected = len(got[t]), len(frames) / every
        assert 0.8 * expected - 2 <= n <= expected + len(SEEDS) + 2, (t, n, expected)
    # latched per-episode topics: the route of each episode, both halves with the same stamp
    routes = [codec.decode_route(p, i) for (_, p), (_, i) in zip(got["/sim/ego/route"], got["/sim/ego/route_info"])]
    assert [r.seed for r in routes] == list(SEEDS) and all(len(r.route.centerline) > 10 for r in routes)
    assert [s["outcome"] for s in status if s["outcome"]] == [d["outcome"] for d in rec["episodes_detail"]]
    # /diagnostics from all six nodes, ready, at >= 1 Hz wall
    names = {}
    for tm, m in got["/diagnostics"]:
        for st in m.status:
            names.setdefault(st.name, []).append((tm, m.header.stamp, {kv.key: kv.value for kv in st.values}))
    assert set(names) >= {"sim_bridge_node", "perception_node", "prediction_node", "planner_node", "risk_node",
                          "controller_node"}
    for n, rows in names.items():
        assert any(v["ready"] == "1" for _, _, v in rows), n
        span = rows[-1][0] - rows[0][0]
        assert len(rows) >= span / 1.0 - 1, (n, len(rows), span)
    # use_sim_time: the stage nodes stamp diagnostics with the bridge's clock (sim time, seconds
    # since the run started), the bridge itself with wall time
    last_clock = max(codec.stamp_to_ns(m.clock) for _, m in got["/clock"])
    for n in ("perception_node", "controller_node"):
        sim = [codec.stamp_to_ns(s) for _, s, _ in names[n] if 0 < codec.stamp_to_ns(s)]
        assert sim and max(sim) <= last_clock and max(sim) > codec.NS_PER_S, n
    assert codec.stamp_to_ns(names["sim_bridge_node"][-1][1]) > 1e9 * 1e9  # wall clock (epoch ns)
    # the Path has poses time-stamped at future plan times
    path = got["/planning/trajectory"][-1][1]
    ps = [codec.stamp_to_ns(q.header.stamp) for q in path.poses]
    assert ps == sorted(ps) and ps[-1] > codec.header_ns(path) and len(ps) > 5


def test_the_record_names_the_sensor_rig_perception_runs(tmp_path):
    """A parameter override that changes perception_node's rig alone (the bridge's sensor
    parameters are only recorded): the record names the rig that ran, and the commands are the
    in-process run's on that rig."""
    from stgat_hrl_ros.config import PERCEPTION_NODE
    from stgat_hrl_ros.drivers.registry import make_driver
    from stgat_hrl_ros.ros.launcher import run_graph
    from stgat_hrl_ros.sim import make_env

    seed, limit = 100012, 10.0        # a seed whose first 10 s each of the three rigs drives differently

    def in_process(sensor, fov_deg=None):
        kw = {"fov_deg": fov_deg} if fov_deg else {}
        return command_digest(make_env("fiveway", time_limit_s=limit),
                              make_driver("classical", scenario="fiveway", sensor=sensor, **kw), seed)[0]

    front = in_process("front")
    for rig, want in (({"sensor": "surround"}, ("surround", None)), ({"fov_deg": 240.0}, ("front", 240.0))):
        rec = run_graph("fiveway", "classical", 1, seed, str(tmp_path / "g.json"), verbose=False,
                        log_dir=str(tmp_path / "logs"),
                        overrides={"sim_bridge_node": {"time_limit_s": limit}, PERCEPTION_NODE: rig})
        assert (rec["sensor"], rec.get("fov_deg")) == want, rec
        ref = in_process(*want)
        assert ref != front and rec["graph"]["command_sha256"][str(seed)] == ref


def test_sensing_and_traffic_stresses_run_in_the_graph_as_in_process(tmp_path):
    """run_graph(stress=) (stgat-hrl-launch --stress, evaluate --graph --stress): the traffic stress
    runs in the bridge's simulator and the sensing ones in perception_node, drawn from the episode's
    seed (which it reads from the route), so the commands equal the in-process run's under the same
    stresses (which differ from the plain run's); the record names every stress, as evaluate's."""
    from stgat_hrl_ros.evaluation.runner import EpisodeSpec, build_driver, build_env
    from stgat_hrl_ros.ros.launcher import run_graph

    seed, limit = 21, 6.0
    stress = {"stalled": 1.0, "noise": 0.5, "misses": 0.2}

    def in_process(levels):
        spec = EpisodeSpec("fiveway", "classical", seed, time_limit_s=limit, stress=tuple(levels.items()))
        return command_digest(build_env(spec), build_driver(spec), seed)[0]

    ref = in_process(stress)
    assert ref != in_process({"stalled": 1.0}) != in_process({}), "the stresses change nothing in this episode"
    rec = run_graph("fiveway", "classical", 1, seed, str(tmp_path / "g.json"), verbose=False,
                    log_dir=str(tmp_path / "logs"), overrides={"sim_bridge_node": {"time_limit_s": limit}},
                    stress=stress)
    assert rec["stress"] == stress and rec["stalled_counts"]["placed"] == 1
    assert rec["pass_blocked"] is True          # the record names the pass it drove with, as evaluate's
    assert rec["graph"]["command_sha256"][str(seed)] == ref
