"""Test-session environment, set at import time (before any rclpy import).

DDS must stay on this machine and each test run gets its own ROS domain, so parallel runs and
leftover processes never cross-talk (see docs / shared notes: the network rule).
"""
import os

from stgat_hrl_ros.config import private_domain_id  # standard library only: no rclpy yet

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_STATIC_PEERS", None)
if "STGAT_HRL_TEST_DOMAIN_ID" in os.environ:  # a caller that wants a specific domain
    os.environ["ROS_DOMAIN_ID"] = os.environ["STGAT_HRL_TEST_DOMAIN_ID"]
else:
    os.environ["ROS_DOMAIN_ID"] = str(private_domain_id(os.getpid()))
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")


def _tx_packets() -> dict:
    """Packets sent so far on every network interface but loopback (/proc/net/dev)."""
    out = {}
    with open("/proc/net/dev") as f:
        for line in f.readlines()[2:]:
            name, data = line.split(":", 1)
            if name.strip() != "lo":
                out[name.strip()] = int(data.split()[9])
    return out


import pytest  # noqa: E402


@pytest.fixture(scope="session")
def tx_packets():
    """The interface counters' reader: a test reads it before and after to show that nothing left
    the machine (Ray's local settings, DDS on LOCALHOST)."""
    return _tx_packets
