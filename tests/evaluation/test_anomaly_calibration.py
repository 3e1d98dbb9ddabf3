"""evaluation/anomaly_calibration.py: the watching guard leaves the episode as the plain stack drives
it, and its scores tell stressed traffic from plain traffic."""
import numpy as np
import pytest

from stgat_hrl_ros.core.anomaly import AnomalyParams
from stgat_hrl_ros.evaluation.anomaly_calibration import calibrate, episode_residuals, format_rows, summarise
from stgat_hrl_ros.evaluation.runner import EpisodeSpec, run_episode


def test_summary_counts_samples_above_the_threshold():
    eps = [{"outcome": "success", "samples": np.array([[0.1, 0.0], [4.0, 5.0]])},     # z 0.2, 4.0
           {"outcome": "collision", "samples": np.array([[0.5, 10.0]])}]              # z 0.33
    r = summarise(eps, AnomalyParams(sigma0_m=0.5, sigma_speed_s=0.1, threshold=3.0))
    assert r["samples"] == 3 and r["episodes_above_threshold"] == 1
    assert r["share_above_threshold"] == pytest.approx(1 / 3) and r["z_max"] == pytest.approx(4.0)
    assert r["outcomes"] == {"collision": 1, "success": 1}
    assert r["speed_bands"]["4-8"]["samples"] == 1 and r["speed_bands"]["0-1"]["samples"] == 1


@pytest.mark.slow       # seven gat-hrl episodes, two of them in spawned workers
def test_a_watching_guard_changes_nothing_and_hard_braking_scores_higher():
    spec = EpisodeSpec("fiveway", "gat-hrl", 1000, time_limit_s=12.0)
    watched = episode_residuals(spec)
    plain = run_episode(spec)
    assert (watched["outcome"], watched["sim_time_s"]) == (plain["outcome"], plain["sim_time_s"])
    assert len(watched["samples"]) > 100
    rec = calibrate("fiveway", 1, 1000, [None, {"hard_brake": 3.0}], progress=False)
    none, braking = rec["rows"]
    assert none["stress"] == {} and braking["stress"] == {"hard_brake": 3.0}
    assert braking["z_p99"] > none["z_p99"]
    assert "hard_brake=3" in format_rows(rec)
    two = calibrate("fiveway", 2, 1000, [None], progress=False, workers=2)      # spawned workers, one thread each
    one = calibrate("fiveway", 2, 1000, [None], progress=False)
    assert two["rows"] == one["rows"] and two["rows"][0]["episodes"] == 2
