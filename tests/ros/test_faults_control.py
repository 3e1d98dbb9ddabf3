"""The fault bench's control run in real processes: a launcher in real-time mode drives the seeds
without faults and its record's outcomes come back (ros/faults.py run_control)."""
import pytest

from stgat_hrl_ros.ros.faults import run_control

pytestmark = pytest.mark.slow      # starts the node graph


def test_control_run_drives_the_seeds_through_the_real_time_graph():
    out = run_control("roundabout", "classical", 100000, 2, time_limit_s=6.0, rtf=3.0)
    assert out["launcher_rc"] == 0 and not out["timed_out"]
    assert [e["seed"] for e in out["episodes"]] == [100000, 100001]
    for e in out["episodes"]:          # 6 s is too short for the route: a timeout unless it crashed
        assert e["outcome"] in ("timeout", "collision") and 0 < e["sim_time_s"] <= 6.0 + 1e-6
