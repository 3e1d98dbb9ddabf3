"""Evaluation record: rates sum to one, unknown outcomes refused, table formatting."""
import pytest

from stgat_hrl_ros.evaluation import format_table, summarise


def test_rates_sum_to_one_and_detail_sorted():
    det = [{"seed": 3, "outcome": "collision", "sim_time_s": 4.0},
           {"seed": 1, "outcome": "success", "sim_time_s": 20.0},
           {"seed": 2, "outcome": "success", "sim_time_s": 21.0},
           {"seed": 4, "outcome": "timeout", "sim_time_s": 60.0}]
    rec = summarise("fiveway", "idm", 1, det)
    assert rec["success_rate"] == 0.5 and rec["collision_rate"] == 0.25 and rec["timeout_rate"] == 0.25
    assert sum(rec[f"{o}_rate"] for o in ("success", "collision", "timeout", "offroad")) == pytest.approx(1.0)
    assert [d["seed"] for d in rec["episodes_detail"]] == [1, 2, 3, 4]
    assert "50.00%" in format_table([rec])


def test_unknown_outcome_refused():
    with pytest.raises(ValueError, match="unknown outcome"):
        summarise("fiveway", "idm", 0, [{"seed": 0, "outcome": "crashed", "sim_time_s": 1.0}])


def test_time_limit_is_applied_and_recorded():
    from stgat_hrl_ros.evaluation import evaluate

    rec = evaluate("fiveway", "idm", 1, 100047, progress=False, time_limit_s=3.0)
    d = rec["episodes_detail"][0]
    assert (d["outcome"], d["sim_time_s"], d["steps"]) == ("timeout", 3.0, 30)
    assert rec["time_limit_s"] == 3.0


def test_cli_refuses_a_non_positive_time_limit(tmp_path):
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "stgat_hrl_ros", "evaluate", "--scenario", "fiveway", "--policy", "idm",
                        "--episodes", "1", "--time-limit-s", "0", "--json", str(tmp_path / "x.json")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "--time-limit-s must be > 0 s" in r.stderr
