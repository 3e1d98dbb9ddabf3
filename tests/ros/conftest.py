"""Fixtures for tests that start real nodes in real processes.

tests/conftest.py has already set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a per-run
ROS_DOMAIN_ID. Processes are started in their own session and stopped by process group
(SIGINT, then SIGKILL), never by name.
"""
import os
import subprocess

import pytest

from stgat_hrl_ros.ros.launcher import stop_process


@pytest.fixture
def procs():
    """Start processes (own session); all are stopped at teardown."""
    started = []

    def start(cmd, **kw):
        kw.setdefault("stdout", subprocess.PIPE)
        kw.setdefault("stderr", subprocess.STDOUT)
        p = subprocess.Popen(cmd, start_new_session=True, env=dict(os.environ), **kw)
        started.append(p)
        return p

    yield start
    for p in reversed(started):
        stop_process(p, timeout=5.0)
        if p.stdout:
            p.stdout.close()


@pytest.fixture(scope="module")
def rclpy_node():
    """A plain rclpy node in the test process: the outside observer (like `ros2 topic echo`)."""
    import rclpy

    rclpy.init()
    node = rclpy.create_node(f"test_probe_{os.getpid()}")
    yield node
    node.destroy_node()
    rclpy.try_shutdown()
