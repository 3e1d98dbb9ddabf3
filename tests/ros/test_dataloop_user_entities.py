"""ros/dataloop.py serves what a user adds to a stage node: a timer on the steady clock, a timer on
the node's sim-time clock (following /clock), subscriptions with and without MessageInfo, and a
destroyed timer stops. A real PerceptionNode subclass run by run_node on the default loop, in a child
process (its own rclpy.init), on this run's ROS_DOMAIN_ID."""
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow      # a real rclpy node in a child process

_SCRIPT = r"""
import sys, time, rclpy
from rclpy.clock import Clock, ClockType
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import String
from stgat_hrl_ros.ros import transport
from stgat_hrl_ros.ros.node import run_node
from stgat_hrl_ros.ros.nodes.perception_node import PerceptionNode

steady = Clock(clock_type=ClockType.STEADY_TIME)

class UserNode(PerceptionNode):
    def __init__(self):
        super().__init__()
        self.ticks, self.sim_ticks, self.got, self.got_info, self.dropped = [], [], [], [], []
        self.sim_ns = 0
        self.clock_pub = self.create_publisher(ClockMsg, "/clock", 10)
        self.pub = self.create_publisher(String, "user_topic", 10)
        self.create_timer(0.05, self.tick, clock=steady)
        self.create_timer(1.0, lambda: self.sim_ticks.append(self.get_clock().now().nanoseconds))
        self.create_subscription(String, "user_topic", lambda m: self.got.append(m.data), 10)
        self.create_subscription(String, "user_topic", lambda m, info: self.got_info.append(info), 10)
        self.gone = self.create_timer(0.05, lambda: self.dropped.append(1), clock=steady)
        self.t0 = time.monotonic()

    def tick(self):
        self.ticks.append(time.monotonic())
        self.sim_ns += 100_000_000                      # 0.1 s of sim time per 0.05 s of steady time
        m = ClockMsg()
        m.clock.sec, m.clock.nanosec = divmod(self.sim_ns, 1_000_000_000)
        self.clock_pub.publish(m)
        self.pub.publish(String(data=str(len(self.ticks))))
        if len(self.ticks) == 10:
            self.destroy_timer(self.gone)
            self.dropped_at_destroy = len(self.dropped)
        if time.monotonic() - self.t0 > 3.0:
            print("LOOP", transport.event_loop().kind)
            print("TICKS", len(self.ticks))
            print("SIM_TICKS", len(self.sim_ticks), self.sim_ns, [round(t / 1e9, 1) for t in self.sim_ticks][:3])
            print("GOT", len(self.got), "GOT_INFO", len(self.got_info),
                  type(self.got_info[0]).__name__ if self.got_info else None)
            print("DROPPED", self.dropped_at_destroy, len(self.dropped))
            sys.stdout.flush()
            rclpy.shutdown()

sys.exit(run_node(UserNode, ["--ros-args", "-p", "use_sim_time:=true"]))
"""


@pytest.fixture(scope="module")
def out():
    r = subprocess.run([sys.executable, "-c", _SCRIPT], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr[-3000:]
    return r.stdout


def _val(out, key):
    return out.split(key + " ")[1].split()[0]


def test_the_default_loop_runs_the_node(out):
    assert "LOOP dataloop" in out, out


def test_a_steady_user_timer_fires_at_its_period(out):
    # 0.05 s over ~3 s: 60 at most (a late wake skips, never bursts); well above half of that
    # unless the loop does not serve the timer at all
    assert 30 <= int(_val(out, "TICKS")) <= 62, out


def test_a_sim_time_user_timer_follows_clock(out):
    # /clock advances 0.1 s per steady tick: a 1 s sim-time timer fires once per whole second of it
    n, sim_ns = map(int, out.split("SIM_TICKS ")[1].split()[:2])
    assert sim_ns >= 3_000_000_000 and sim_ns // 1_000_000_000 - 1 <= n <= sim_ns // 1_000_000_000, out
    assert "[1.0, 2.0, 3.0]" in out, out


def test_user_subscriptions_receive_with_and_without_message_info(out):
    line = out.split("GOT ")[1].split("\n")[0].split()        # n GOT_INFO n type
    assert int(line[0]) >= 40 and int(line[2]) >= 40, out
    assert line[3] == "dict", out                              # rclpy's MessageInfo (a TypedDict)


def test_a_destroyed_timer_stops(out):
    at_destroy, total = map(int, out.split("DROPPED ")[1].split()[:2])
    assert at_destroy >= 5 and total == at_destroy, out
