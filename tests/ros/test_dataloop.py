"""ros/dataloop.py: the data path's subscriptions are taken by the DataLoop and never by an
executor; hooks run on time; a destroyed node leaves nothing behind. Real rclpy, in a child
process (its own rclpy.init), on this run's ROS_DOMAIN_ID."""
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow      # real rclpy nodes in child processes

_SCRIPT = r"""
import time, rclpy
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import Header
from stgat_hrl_ros.ros.dataloop import LoopNode, data_loop, spin_node
rclpy.init()
loop = data_loop()
node = LoopNode("dataloop_probe")
got, ticks = [], []
sub = loop.subscribe(node, Header, "/dataloop_probe", got.append, 10)
loop.every(0.05, lambda: ticks.append(time.monotonic()), owner=node)
src = rclpy.create_node("dataloop_src")
pub = src.create_publisher(Header, "/dataloop_probe", 10)
end = time.monotonic() + 20
while pub.get_subscription_count() == 0 and time.monotonic() < end:
    time.sleep(0.02)
print("HIDDEN", sub not in list(node.subscriptions), "LOOP_HAS", sub in loop.subscriptions)
# an executor spinning the node must not take the loop's subscription
ex = SingleThreadedExecutor()
ex.add_node(node)
pub.publish(Header(frame_id="a"))
t_end = time.monotonic() + 0.5
while time.monotonic() < t_end:
    ex.spin_once(timeout_sec=0.05)
ex.remove_node(node)
print("EXECUTOR_TOOK", len(got))
ticks.clear()
t0 = time.monotonic()
while time.monotonic() - t0 < 0.5 and not got:
    loop.spin_once(0.05)
print("LOOP_TOOK", len(got), got[0].frame_id if got else None)
while time.monotonic() - t0 < 1.0:
    loop.spin_once(0.05)
print("TICKS", len(ticks))
# a late subscription's callback runs after the others when both are ready in one wait
order = []
late_sub = node.create_subscription(Header, "/dataloop_late", lambda m: order.append("late"), 10)
loop.adopt(node, late_sub, late=True)
loop.subscribe(node, Header, "/dataloop_early", lambda m: order.append("early"), 10)
pub_late = src.create_publisher(Header, "/dataloop_late", 10)
pub_early = src.create_publisher(Header, "/dataloop_early", 10)
end = time.monotonic() + 20
while (pub_late.get_subscription_count() == 0 or pub_early.get_subscription_count() == 0) and time.monotonic() < end:
    time.sleep(0.02)
time.sleep(0.3)
pub_late.publish(Header())
pub_early.publish(Header())
time.sleep(0.3)                  # both arrive before the loop waits
loop.spin_once(0.5)
print("ORDER", ",".join(order))
# busy poll: the loop burns CPU for the poll time, then blocks for the rest of the wait
for h in loop._hooks:
    h.cancel()                    # no hook due: spin_once waits its whole timeout
def timed_spin(timeout):
    c0, w0 = time.process_time(), time.monotonic()
    n = loop.spin_once(timeout)
    return n, time.process_time() - c0, time.monotonic() - w0
_, cpu_block, wall_block = timed_spin(0.3)
loop.busy_poll(0.2)
loop.busy_poll(0.001)             # the largest request counts
_, cpu_poll, wall_poll = timed_spin(0.3)
pub.publish(Header(frame_id="b"))
n_poll, _, wall_msg = timed_spin(2.0)
print("POLL", loop.busy_poll_s, round(cpu_block, 3), round(wall_block, 3), round(cpu_poll, 3), round(wall_poll, 3),
      n_poll, got[-1].frame_id, round(wall_msg, 3))
try:
    loop.busy_poll(-1.0)
except ValueError as e:
    print("POLL_REFUSED", ">= 0" in str(e))
loop.busy_poll_s = 0.0
try:
    loop.every(0.0, lambda: None)
except ValueError as e:
    print("REFUSED", "positive" in str(e))
node.destroy_node()
print("AFTER_DESTROY", len(loop.subscriptions), sum(h.owner is node for h in loop._hooks))
# spin_node: the body runs here while an executor thread serves the node; a shutdown stops both
n2 = LoopNode("dataloop_probe2")
print("BODY_RC", spin_node([n2], body=lambda: 7))
rclpy.shutdown()
print("STALE", loop.stale(), data_loop() is not loop)
"""


@pytest.fixture(scope="module")
def out():
    r = subprocess.run([sys.executable, "-c", _SCRIPT], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr[-3000:]
    return r.stdout


def test_loop_subscription_is_hidden_from_executors(out):
    assert "HIDDEN True LOOP_HAS True" in out
    assert "EXECUTOR_TOOK 0" in out, out


def test_loop_takes_the_message(out):
    assert "LOOP_TOOK 1 a" in out, out


def test_hooks_run_at_their_period(out):
    ticks = int(out.split("TICKS ")[1].split()[0])
    assert 15 <= ticks <= 23, out     # a 0.05 s hook over 1.0 s of spinning; a catch-up burst for the
                                      # 0.5 s it was not spun would add ~10


def test_busy_poll_spends_cpu_then_blocks_and_still_delivers(out):
    vals = out.split("POLL ")[1].split()
    poll_s, cpu_block, wall_block, cpu_poll, wall_poll = map(float, vals[:5])
    assert poll_s == 0.2, out
    assert 0.25 <= wall_block <= 0.8 and cpu_block < 0.01, out     # a plain wait sleeps
    # 0.2 s of zero-timeout polls (~25 % on-CPU here: rmw parks each in the timer slack), then blocked
    assert 0.25 <= wall_poll <= 0.8 and cpu_poll >= 0.02, out
    assert vals[5] == "1" and vals[6] == "b" and float(vals[7]) < 1.0, out
    assert "POLL_REFUSED True" in out, out


def test_late_subscription_runs_after_the_frame_data(out):
    assert "ORDER early,late" in out, out


def test_bad_hook_period_refused_and_destroy_cleans_up(out):
    assert "REFUSED True" in out
    assert "AFTER_DESTROY 0 0" in out
    assert "BODY_RC 7" in out
    assert "STALE True True" in out


def test_running_node_answers_parameter_services(procs, rclpy_node):
    """No executor in a node process: its parameter services (ros2 param get) are answered by the
    data loop's service poll."""
    from rcl_interfaces.srv import GetParameters
    from ros_helpers import node_cmd, spin_until

    procs(node_cmd("perception_node", "-p", "memory_s:=1.5"))
    cli = rclpy_node.create_client(GetParameters, "/perception_node/get_parameters")
    assert cli.wait_for_service(timeout_sec=30.0)
    fut = cli.call_async(GetParameters.Request(names=["memory_s", "sensor"]))
    assert spin_until(rclpy_node, fut.done, timeout=10.0)
    vals = fut.result().values
    assert vals[0].double_value == 1.5 and vals[1].string_value == "front"
    rclpy_node.destroy_client(cli)
