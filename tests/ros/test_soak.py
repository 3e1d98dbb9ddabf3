"""ros/soak.py: /proc readings, the launcher's pid lines (launcher.node_pids, which the benchmarks read), per-minute rows (a missing command is a
deadline miss), the summary's RSS growth; and a short real soak of the graph."""
import os

import pytest

from stgat_hrl_ros.ros import soak


def test_proc_readings_of_this_process_and_of_a_gone_one():
    assert soak.rss_mb(os.getpid()) > 10
    assert soak.cpu_s(os.getpid()) > 0
    assert soak.rss_mb(2 ** 22 + 12345) is None and soak.cpu_s(2 ** 22 + 12345) is None


def test_launcher_node_pids_follow_restarts():
    from stgat_hrl_ros.ros.launcher import node_pids

    lines = ["[stgat-hrl-launch] started perception_node (pid 10), sim_bridge_node (pid 11)\n",
             "[stgat-hrl-launch] perception_node died (exit -9); restart 1/3\n",
             "[stgat-hrl-launch] restarted perception_node (pid 12)\n"]
    assert node_pids(lines) == {"perception_node": 12, "sim_bridge_node": 11}


def test_minute_row_counts_late_and_missing_commands():
    row = soak._minute_row(3, [2.0, 5.0, 150.0, None, 80.0], 100.0, {"a": 1.0}, {}, 4)
    assert row["frames"] == 5 and row["missing_commands"] == 1
    assert row["deadline_misses"] == 2 and row["misses_over_100ms"] == 2
    assert row["latency_ms"]["max"] == 150.0 and row["bridge_late_commands"] == 4


def test_summary_growth_from_the_chosen_minute():
    rows = [soak._minute_row(m, [1.0], 100.0, {"n": 100.0 + m}, {}, 0) for m in range(8)]
    s = soak.summarise_soak(rows, growth_from=5)
    assert s["rss_growth_from_minute"] == 5
    assert s["rss_growth"]["n"]["growth_pct"] == pytest.approx((107 - 105) / 105 * 100, abs=0.01)
    assert s["misses_over_100ms"] == 0 and s["frames"] == 8


@pytest.mark.slow
def test_a_short_soak_of_the_real_time_graph(tmp_path):
    rec = soak.bench_soak("roundabout", "classical", minutes=0.6, sample_s=2.0, growth_from=0, log=lambda *_: None,
                          extra_args=["--no-camera"])
    assert rec["launcher_rc"] == 130            # stopped by SIGINT, its record written
    assert rec["summary"]["frames"] >= 200      # ~10 Hz of frames over the 0.6 min
    nodes = set(rec["samples"][-1]["rss_mb"])
    assert {"sim_bridge_node", "perception_node", "prediction_node", "risk_node", "planner_node",
            "controller_node"} <= nodes
    assert rec["per_minute"][0]["latency_ms"]["p50"] < 100.0
    soak.plot_soak(rec, str(tmp_path / "s.png"))
    assert (tmp_path / "s.png").stat().st_size > 10_000
