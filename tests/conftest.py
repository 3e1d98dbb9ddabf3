"""Test-session environment, set at import time (before any rclpy import).

DDS must stay on this machine and each test run gets its own ROS domain, so parallel runs and
leftover processes never cross-talk (see docs / shared notes: the network rule).
"""
import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_STATIC_PEERS", None)
if "STGAT_HRL_TEST_DOMAIN_ID" in os.environ:  # a caller that wants a specific domain
    os.environ["ROS_DOMAIN_ID"] = os.environ["STGAT_HRL_TEST_DOMAIN_ID"]
else:
    os.environ["ROS_DOMAIN_ID"] = str(1 + os.getpid() % 200)
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
