"""executor "rclpy": the graph on rclpy's standard SingleThreadedExecutor (transport.ExecutorLoop)
instead of the custom DataLoop sends the same commands, in both layouts: separate node processes,
and the container with its local bus. The custom loop is written against rclpy's private API;
this is the working alternative if an rclpy release breaks it."""
import subprocess
import sys

import pytest
from ros_helpers import command_digest, launch_episode  # noqa: E402

pytestmark = pytest.mark.slow      # runs the node graph

SCENARIO, SEED, TIME_LIMIT = "fiveway", 11, 6.0


@pytest.fixture(scope="module")
def reference():
    from stgat_hrl_ros.drivers.classical import ClassicalStack
    from stgat_hrl_ros.sim import make_env

    return command_digest(make_env(SCENARIO, time_limit_s=TIME_LIMIT), ClassicalStack(scenario=SCENARIO), SEED)


@pytest.mark.parametrize("layout", ["processes", "container"])
def test_standard_executor_sends_the_same_commands(tmp_path, reference, layout):
    rec = launch_episode(tmp_path, SCENARIO, SEED, TIME_LIMIT, "--policy", "classical", "--executor", "rclpy",
                         *(["--container"] if layout == "container" else []))
    digest, outcome, sim_time, steps = reference
    d = rec["episodes_detail"][0]
    assert (d["outcome"], d["sim_time_s"], d["steps"]) == (outcome, sim_time, steps)
    assert rec["graph"]["command_sha256"][str(SEED)] == digest
    assert rec["graph"]["sync_timeouts"] == 0 and rec["graph"]["nodes"]["controller_node"]["stale_brakes"] == 0


_MIXED = """
import rclpy
from stgat_hrl_ros.ros.nodes.container import _factories
from stgat_hrl_ros.ros.params import ParameterError
from stgat_hrl_ros.ros import transport
rclpy.init(args=["x", "--ros-args", "-p", "perception_node:executor:=rclpy"])
first = _factories()["perception_node"]()
print("LOOP", type(transport.event_loop()).__name__)
try:
    _factories()["prediction_node"]()     # executor dataloop (the default) in the same process
except ParameterError as e:
    print("REFUSED", e.name)
"""


def test_nodes_of_one_process_must_share_the_executor():
    """One event loop per process: a node that asks for the other kind is refused by name."""
    r = subprocess.run([sys.executable, "-c", _MIXED], capture_output=True, text=True, timeout=120)
    assert "LOOP ExecutorLoop" in r.stdout and "REFUSED executor" in r.stdout, r.stdout + r.stderr[-2000:]
