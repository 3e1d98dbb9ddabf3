"""Helpers shared by the ROS tests (a uniquely named module: `conftest` names clash across dirs)."""
import sys
import time


def node_cmd(module: str, *ros_args: str):
    """argv that runs one node module with ROS arguments."""
    return [sys.executable, "-m", f"stgat_hrl_ros.ros.{module}", "--ros-args", *ros_args]


def spin_until(node, pred, timeout: float, step: float = 0.02) -> bool:
    """Spin `node` until pred() is true or `timeout` [s] passed; returns pred()."""
    import rclpy

    end = time.monotonic() + timeout
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=step)
        if pred():
            return True
    return pred()
