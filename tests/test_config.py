"""stgat_hrl_ros/config.py: the facts defined once."""
from stgat_hrl_ros.config import PRIVATE_DOMAIN_IDS, private_domain_id


def test_private_domain_ids_stay_in_ros2s_safe_range_and_off_the_default():
    """docs.ros.org "About Domain ID": 0..101 is safe on Linux (higher ids put DDS's ports among
    the ephemeral ones); 0 is every unconfigured node's domain."""
    ids = {private_domain_id(n) for n in range(0, 5 * 4194304, 997)}
    assert min(ids) == 1 and max(ids) == PRIVATE_DOMAIN_IDS == 101
    assert ids == set(range(1, 102))
    # consecutive shards of a base id get distinct domains
    assert len({private_domain_id(200 + j) for j in range(6)}) == 6


def test_the_launcher_derives_its_domain_from_private_domain_id(monkeypatch):
    import os

    from stgat_hrl_ros.ros.launcher import graph_env

    monkeypatch.setattr(os, "getpid", lambda: 180)
    env = graph_env({"PATH": "/usr/bin"})
    assert env["ROS_DOMAIN_ID"] == str(private_domain_id(180)) == "80" and env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert graph_env({"ROS_DOMAIN_ID": "150"})["ROS_DOMAIN_ID"] == "150"     # the user's own is kept
