"""The learned stack (`gat-hrl`: ST-GAT prediction + SAC planner + WCSAC controller) hosted by the
graph's nodes reproduces the in-process GatHrlStack bit for bit, and a bad weights parameter is
refused at start naming it.

torch's float results differ between CPUs and a learned episode is chaotic, so every expectation
here comes from the in-process run of the same episode in the same test (digest, outcome, steps,
standoff releases), never from a value recorded on one machine."""
import json
import subprocess
import sys

import pytest
from ros_helpers import command_digest  # noqa: E402

from stgat_hrl_ros.drivers.learned import WEIGHTS_DIR
from stgat_hrl_ros.ros.launcher import stop_process

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not (WEIGHTS_DIR / "hrl_planner_stgat_both.pt").is_file(),
                                 reason="trained gat-hrl weights not present")]


def _in_process(scenario, seed, time_limit, sensor, fov_deg=None, controller_weights=None, policy="gat-hrl"):
    """(digest, outcome, sim time, steps, StallBreaker releases) of the in-process episode of a learned policy."""
    from stgat_hrl_ros.drivers.registry import make_driver
    from stgat_hrl_ros.sim import make_env

    env = make_env(scenario, time_limit_s=time_limit)
    kw = {} if fov_deg is None else {"fov_deg": fov_deg}
    if controller_weights is not None:
        kw["controller_weights"] = str(controller_weights)
    drv = make_driver(policy, scenario=scenario, sensor=sensor, **kw)
    return command_digest(env, drv, seed) + (drv.controller.breaker.releases,)


def _check_graph_record(rec, seed, fov_deg, ref, policy="gat-hrl", weights=None):
    """weights: the record's expected `weights` (the files the in-process run names)."""
    digest, outcome, _, steps, _ = ref
    assert rec["policy"] == policy and rec.get("fov_deg") == fov_deg
    if weights is not None:
        assert rec["weights"] == weights
    assert rec["graph"]["sync_timeouts"] == 0 and rec["graph"]["nodes"]["controller_node"]["stale_brakes"] == 0
    d = rec["episodes_detail"][0]
    assert (d["outcome"], d["steps"]) == (outcome, steps)
    assert rec["graph"]["command_sha256"][str(seed)] == digest


# (scenario, seed, time limit [s], sensor, front camera FOV [deg], policy): a plain episode, the same
# with a 240 deg camera (checked below to change the in-process commands within these 6 s, so the
# equal digest shows that the graph applied the FOV), the surround rig's own weights and the
# mapless stack (its planner file and a StallBreaker that reads no map, through controller_node)
@pytest.mark.parametrize("scenario,seed,time_limit,sensor,fov_deg,policy", [
    ("fiveway", 21, 6.0, "front", None, "gat-hrl"),
    ("fiveway", 21, 6.0, "front", 240.0, "gat-hrl"),
    ("roundabout", 22, 6.0, "surround", None, "gat-hrl"),
    ("fiveway", 21, 6.0, "front", None, "gat-hrl-mapless")])
def test_gat_hrl_graph_reproduces_the_in_process_episode(tmp_path, scenario, seed, time_limit, sensor, fov_deg,
                                                        policy):
    over = tmp_path / "over.yaml"
    over.write_text(f"sim_bridge_node:\n  ros__parameters:\n    time_limit_s: {time_limit}\n")
    cmd = [sys.executable, "-m", "stgat_hrl_ros.ros.launcher", "--scenario", scenario, "--policy", policy,
           "--episodes", "1", "--seed-start", str(seed), "--json", str(tmp_path / "g.json"), "--sensor", sensor,
           "--params-file", str(over), "--no-camera", "--log-dir", str(tmp_path / "logs")]
    if fov_deg is not None:
        cmd += ["--fov-deg", str(fov_deg)]
    p = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        out, _ = p.communicate(timeout=240)
    finally:
        stop_process(p)
    logs = {f.name: f.read_text()[-2000:] for f in (tmp_path / "logs").glob("*.log")}
    assert p.returncode == 0, (out[-3000:], logs)
    rec = json.loads((tmp_path / "g.json").read_text())
    ref = _in_process(scenario, seed, time_limit, sensor, fov_deg, policy=policy)
    from stgat_hrl_ros.evaluation.runner import driver_files

    _check_graph_record(rec, seed, fov_deg, ref, policy, weights=driver_files(policy, scenario, sensor))
    if fov_deg is not None:
        assert ref[0] != _in_process(scenario, seed, time_limit, sensor, policy=policy)[0], \
            "the wider camera changed nothing in this episode: the digest cannot show that the graph applied it"


def test_the_risk_constrained_response_runs_in_the_graph(tmp_path):
    """--risk-response on: risk_node runs core.anomaly's guard as the in-process stack does. With a
    threshold low enough to act in plain traffic (it does not at its calibrated default there), the
    commands differ from the stack without it, and the graph's equal the in-process ones."""
    import dataclasses

    from stgat_hrl_ros.core.anomaly import AnomalyGuard, AnomalyParams
    from stgat_hrl_ros.drivers.registry import make_driver
    from stgat_hrl_ros.sim import make_env

    scenario, seed, limit = "fiveway", 21, 8.0
    low = dataclasses.replace(AnomalyParams(), threshold=0.3)
    drv = make_driver("gat-hrl", scenario=scenario, risk_response=True)
    drv.risk.guard = AnomalyGuard(low)
    ref = command_digest(make_env(scenario, time_limit_s=limit), drv, seed)
    plain = command_digest(make_env(scenario, time_limit_s=limit), make_driver("gat-hrl", scenario=scenario), seed)
    assert ref[0] != plain[0], "the guard did not act in this episode: the digest cannot show the graph ran it"
    rec = _one_graph_episode(tmp_path, scenario, seed, limit, ["--risk-response", "on"],
                             f"risk_node:\n  ros__parameters:\n    anomaly:\n      threshold: {low.threshold}\n")
    assert rec["graph"]["command_sha256"][str(seed)] == ref[0]


def _one_graph_episode(tmp_path, scenario, seed, limit, flags, params=""):
    """The record of one gat-hrl episode through stgat-hrl-launch with `flags`, a time limit and
    extra parameter-file text; asserts the launcher exited 0."""
    over = tmp_path / "over.yaml"
    over.write_text(f"sim_bridge_node:\n  ros__parameters:\n    time_limit_s: {limit}\n" + params)
    cmd = [sys.executable, "-m", "stgat_hrl_ros.ros.launcher", "--scenario", scenario, "--policy", "gat-hrl",
           "--episodes", "1", "--seed-start", str(seed), "--json", str(tmp_path / "g.json"), *flags,
           "--params-file", str(over), "--no-camera", "--log-dir", str(tmp_path / "logs")]
    p = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        out, _ = p.communicate(timeout=240)
    finally:
        stop_process(p)
    assert p.returncode == 0, out[-3000:]
    return json.loads((tmp_path / "g.json").read_text())


def test_the_yield_gate_runs_in_the_graph(tmp_path):
    """--yield-gate on: risk_node runs the crossing check along the route (it subscribes to it
    then) and controller_node the gate, as the in-process stack does: in this episode the gate
    holds the ego before a yield zone (the commands differ from the stack without it), and the
    graph's commands equal the in-process ones."""
    from stgat_hrl_ros.drivers.registry import make_driver
    from stgat_hrl_ros.sim import make_env

    scenario, seed, limit = "fiveway", 22, 10.0
    drv = make_driver("gat-hrl", scenario=scenario, yield_gate=True)
    ref = command_digest(make_env(scenario, time_limit_s=limit), drv, seed)
    plain = command_digest(make_env(scenario, time_limit_s=limit),
                           make_driver("gat-hrl", scenario=scenario, yield_gate=False), seed)
    assert drv.controller.gate.holds > 0 and ref[0] != plain[0], \
        "the gate did not act in this episode: the digest cannot show the graph ran it"
    rec = _one_graph_episode(tmp_path, scenario, seed, limit, ["--yield-gate", "on"])
    assert rec["graph"]["command_sha256"][str(seed)] == ref[0]


def test_a_stalled_car_is_passed_in_the_graph_with_the_tracker_driving_the_pass(tmp_path):
    """--stress stalled=1.0 through the bridge, surround rig: planner_node holds behind the stalled
    car and passes it (its plans say "hold", then "pass" on /planning/trajectory/points) and
    controller_node bounds the first by the classical tracker and hands it the second, as the
    in-process stack does: both happen in this episode, and the graph's commands equal the
    in-process ones; the record names the stress as evaluate's does."""
    from stgat_hrl_ros.drivers.registry import make_driver
    from stgat_hrl_ros.sim import make_env

    scenario, seed, limit = "roundabout", 1, 6.0
    drv = make_driver("gat-hrl", scenario=scenario, sensor="surround")
    tracked = []
    step = drv.controller.step
    drv.controller.step = lambda *a, **k: (step(*a, **k), tracked.append(a[2].manoeuvre if drv.controller.tracking
                                                                      else None))[0]
    ref = command_digest(make_env(scenario, time_limit_s=limit, stress={"stalled": 1.0}), drv, seed)
    assert tracked.count("pass") >= 20, "the tracker did not drive a pass in this episode: the digest cannot show the graph did"
    assert tracked.count("hold") >= 5, "no hold before the pass in this episode: the digest cannot show the graph bounds it"
    rec = _one_graph_episode(tmp_path, scenario, seed, limit, ["--sensor", "surround", "--stress", "stalled=1.0"])
    assert rec["stress"] == {"stalled": 1.0} and rec["stalled_counts"]["placed"] == 1
    assert rec["graph"]["command_sha256"][str(seed)] == ref[0]


def _braking_controller(tmp_path, scenario):
    """The shipped WCSAC controller with its throttle/brake output pinned to full brake (its
    steering kept): a controller that keeps braking, as the learned one does when it brakes for a
    conflict its plan predicts. A file, so controller_node and the in-process stack load it alike."""
    from stgat_hrl_ros.core.weights import read_weights, save_policy
    from stgat_hrl_ros.drivers.learned import resolve_hrl

    src = resolve_hrl(scenario, "stgat").controller_weights
    wf = read_weights(src, "policy", check_manifest=False)          # any format the loader reads
    actor = {k: v.clone() for k, v in wf.state["actor"].items()}
    actor["head.weight"][1].zero_()      # mean of action 1 (throttle + / brake -): tanh(-20) = -1
    actor["head.bias"][1] = -20.0
    path = tmp_path / "braking_controller.pt"
    save_policy(path, actor, wf.config["obs_dim"], wf.config["act_dim"], wf.config["hidden"], wf.meta)
    return path


def test_gat_hrl_graph_reproduces_a_standoff_release(tmp_path):
    """The StallBreaker in controller_node: a standoff (the braking controller on a five-way route
    with the right of way everywhere, in traffic, surround sensor) that the in-process breaker
    releases is released identically by the graph (the same applied commands, creep included).
    The seed is the simulator's (its route), not one picked for what a learned episode did."""
    from stgat_hrl_ros.ros.launcher import run_graph
    from stgat_hrl_ros.ros.policy_params import policy_params
    from stgat_hrl_ros.sim import make_env

    scenario, sensor, time_limit = "fiveway", "surround", 9.0
    env = make_env(scenario, vehicles=0)
    seed = next(s for s in range(100000, 100200)
                if all(z.ego_has_priority for z in env.reset(seed=s)[1]["route"].conflict_zones))
    weights = _braking_controller(tmp_path, scenario)
    ref = _in_process(scenario, seed, time_limit, sensor, controller_weights=weights)
    assert ref[4] >= 1, "the breaker did not release the standoff in-process"
    wcsac = dict(policy_params("gat-hrl", scenario)["controller_node"]["wcsac"], weights=str(weights))
    assert wcsac["stall_s"] > 0 and wcsac["aeb_time"] > 0
    rec = run_graph(scenario, "gat-hrl", 1, seed, str(tmp_path / "g.json"), sensor=sensor, verbose=False,
                    log_dir=str(tmp_path / "logs"),
                    overrides={"sim_bridge_node": {"time_limit_s": time_limit}, "controller_node": {"wcsac": wcsac}})
    from stgat_hrl_ros.evaluation.runner import driver_files

    # the controller the override gave the node, not the policy's own: the record names what ran
    _check_graph_record(rec, seed, None, ref, weights=driver_files("gat-hrl", scenario, sensor,
                                                                  options={"controller_weights": str(weights)}))


@pytest.mark.parametrize("node,kind,param", [("planner_node", "sac", "sac.weights"),
                                             ("controller_node", "wcsac", "wcsac.weights")])
def test_learned_node_refuses_corrupt_weights_naming_the_parameter(tmp_path, node, kind, param):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a torch file")
    r = subprocess.run([sys.executable, "-m", f"stgat_hrl_ros.ros.nodes.{node}", "--ros-args", "-p", f"kind:={kind}",
                        "-p", f"{param}:={bad}"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stdout + r.stderr
    assert param in r.stderr and "not a loadable weights file" in r.stderr
