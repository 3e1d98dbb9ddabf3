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


def command_digest(env, driver, seed: int):
    """Drive one seeded episode in-process: (sha256 of the applied float64 commands, outcome,
    sim time [s] rounded to 1 ms, steps) -- what the bridge records per seed."""
    import hashlib

    import numpy as np

    obs, info = env.reset(seed=seed)
    driver.reset(info["route"], seed)
    h, steps = hashlib.sha256(), 0
    while True:
        cmd = driver.act(obs)
        h.update(np.ascontiguousarray(cmd, dtype=np.float64).tobytes())
        obs, _, term, trunc, info = env.step(cmd)
        steps += 1
        if term or trunc:
            return h.hexdigest(), info["outcome"], round(float(info["sim_time_s"]), 3), steps
