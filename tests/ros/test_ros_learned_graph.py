"""The learned stack (`gat-hrl`: ST-GAT prediction + SAC planner + WCSAC controller) hosted by the
graph's nodes reproduces the in-process GatHrlStack bit for bit, and a bad weights parameter is
refused at start naming it."""
import json
import subprocess
import sys

import pytest
from ros_helpers import command_digest  # noqa: E402

from stgat_hrl_ros.drivers.learned import WEIGHTS_DIR
from stgat_hrl_ros.ros.launcher import stop_process

pytestmark = pytest.mark.skipif(not (WEIGHTS_DIR / "hrl_planner_stgat_both.pt").is_file(),
                                reason="trained gat-hrl weights not present")


def _in_process_digest(scenario, seed, time_limit, sensor, fov_deg=None):
    from stgat_hrl_ros.drivers.registry import make_driver
    from stgat_hrl_ros.sim import make_env

    env = make_env(scenario, time_limit_s=time_limit)
    drv = make_driver("gat-hrl", scenario=scenario, sensor=sensor, **({} if fov_deg is None else {"fov_deg": fov_deg}))
    return command_digest(env, drv, seed) + (drv.controller.breaker.releases,)


# (scenario, seed, time limit [s], sensor, front camera FOV [deg], standoff releases in-process): a
# plain episode; the same with a 240 deg camera (its commands differ from the 90 deg run's within
# these 6 s, so the digest shows the graph applied the FOV); one where the StallBreaker ends a
# standoff (surround seed 100280 releases at ~17 s)
@pytest.mark.parametrize("scenario,seed,time_limit,sensor,fov_deg,releases", [
    ("fiveway", 21, 6.0, "front", None, 0),
    ("fiveway", 21, 6.0, "front", 240.0, 0),
    ("fiveway", 100280, 19.0, "surround", None, 1)])
def test_gat_hrl_graph_reproduces_the_in_process_episode(tmp_path, scenario, seed, time_limit, sensor, fov_deg,
                                                         releases):
    over = tmp_path / "over.yaml"
    over.write_text(f"sim_bridge_node:\n  ros__parameters:\n    time_limit_s: {time_limit}\n")
    cmd = [sys.executable, "-m", "stgat_hrl_ros.ros.launcher", "--scenario", scenario, "--policy", "gat-hrl",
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
    assert rec["policy"] == "gat-hrl" and rec.get("fov_deg") == fov_deg
    assert rec["graph"]["sync_timeouts"] == 0 and rec["graph"]["nodes"]["controller_node"]["stale_brakes"] == 0
    digest, outcome, _, steps, n_rel = _in_process_digest(scenario, seed, time_limit, sensor, fov_deg)
    assert n_rel == releases
    d = rec["episodes_detail"][0]
    assert (d["outcome"], d["steps"]) == (outcome, steps)
    assert rec["graph"]["command_sha256"][str(seed)] == digest


@pytest.mark.parametrize("node,kind,param", [("planner_node", "sac", "sac.weights"),
                                             ("controller_node", "wcsac", "wcsac.weights")])
def test_learned_node_refuses_corrupt_weights_naming_the_parameter(tmp_path, node, kind, param):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a torch file")
    r = subprocess.run([sys.executable, "-m", f"stgat_hrl_ros.ros.nodes.{node}", "--ros-args", "-p", f"kind:={kind}",
                        "-p", f"{param}:={bad}"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stdout + r.stderr
    assert param in r.stderr and "not a loadable weights file" in r.stderr
