"""The standard /tf and /tf_static (ros/codecs/frames.py, the bridge's `publish_tf`): the mode is
resolved with a clear error for a required but missing tf2_msgs; where tf2_msgs is installed (a ROS
installation) a running graph publishes TFMessages equal to its /sim/tf transforms, with tf2_ros's
QoS. Without tf2_msgs (a PyPI-only install) the live check is skipped and the refusal is tested."""
import subprocess

import pytest
from ros_helpers import node_cmd, spin_until

from stgat_hrl_ros.ros.codecs import frames

HAVE_TF2 = frames.tf_message_class() is not None


def test_modes_resolve_and_unknown_is_refused():
    assert frames.resolve_tf_mode("never") is None
    assert frames.resolve_tf_mode("auto") is frames.tf_message_class()
    with pytest.raises(ValueError, match="publish_tf must be one of auto, always, never"):
        frames.resolve_tf_mode("yes")


def test_tf_qos_is_tf2_ros_broadcasters():
    from rclpy.qos import DurabilityPolicy

    dyn, static = frames.tf_qos("/tf"), frames.tf_qos("/tf_static")
    assert dyn.depth == 100 and dyn.durability == DurabilityPolicy.VOLATILE
    assert static.depth == 1 and static.durability == DurabilityPolicy.TRANSIENT_LOCAL


@pytest.mark.skipif(HAVE_TF2, reason="tf2_msgs is installed here")
def test_required_tf_without_tf2_msgs_is_refused_naming_it():
    with pytest.raises(ValueError, match="tf2_msgs is not installed"):
        frames.resolve_tf_mode("always")


@pytest.mark.slow
@pytest.mark.skipif(HAVE_TF2, reason="tf2_msgs is installed here")
def test_bridge_with_required_tf_exits_2_naming_the_parameter():
    r = subprocess.run(node_cmd("sim_bridge_node", "-p", "publish_tf:=always", "-p", "episodes:=1"),
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "publish_tf" in r.stderr and "tf2_msgs" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.slow
@pytest.mark.skipif(not HAVE_TF2, reason="tf2_msgs not installed (no PyPI wheel; a ROS installation has it)")
def test_running_graph_publishes_tf_equal_to_sim_tf(tmp_path, rclpy_node):
    from ros_helpers import launch_lines
    from tf2_msgs.msg import TFMessage

    from stgat_hrl_ros.ros import codecs as codec
    from stgat_hrl_ros.ros.launcher import stop_process

    tf, tf_static, sim_tf, sim_static = [], [], {}, []
    rclpy_node.create_subscription(TFMessage, "/tf", tf.append, frames.tf_qos("/tf"))
    rclpy_node.create_subscription(TFMessage, "/tf_static", tf_static.append, frames.tf_qos("/tf_static"))
    s = codec.schema("/sim/tf")
    rclpy_node.create_subscription(s.msg_class(), s.topic, lambda m: sim_tf.__setitem__(
        (m.header.stamp.sec, m.header.stamp.nanosec), frames.decode_transform(m)), s.qos_profile())
    s2 = codec.schema("/sim/tf_static")
    rclpy_node.create_subscription(s2.msg_class(), s2.topic, sim_static.append, s2.qos_profile())
    p, lines = launch_lines(tmp_path, "sim_bridge_node:\n  ros__parameters:\n    time_limit_s: 6.0\n",
                            "--episodes", "1", "--seed-start", "11", "--mode", "real_time")
    try:
        assert spin_until(rclpy_node, lambda: len(tf) >= 20 and tf_static and sim_static, 180), "".join(lines)
        assert spin_until(rclpy_node, lambda: p.poll() is not None, 120), "".join(lines)
    finally:
        stop_process(p)
    st = tf_static[-1].transforms
    assert [(t.header.frame_id, t.child_frame_id) for t in st] == [("ego_vehicle", "sim_camera")]
    assert st[0].transform == sim_static[-1].transform
    matched = 0
    for m in tf:
        (t,) = m.transforms
        assert (t.header.frame_id, t.child_frame_id) == ("map", "ego_vehicle")
        ref = sim_tf.get((t.header.stamp.sec, t.header.stamp.nanosec))
        if ref is not None:
            assert (frames.decode_transform(t) == ref).all()
            matched += 1
    assert matched >= 20
