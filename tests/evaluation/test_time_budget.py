"""`stgat-hrl time-budget`: a record's successes replayed and their time split by the ego's speed."""
import pytest

from stgat_hrl_ros.evaluation.time_budget import episode_budget, summarise, time_budget


def _record(policy, details, limit=6.0):
    return {"scenario": "roundabout", "policy": policy, "time_limit_s": limit, "episodes_detail": details}


def test_a_replay_splits_the_episode_by_speed():
    row = episode_budget(_record("classical", []), 50000)
    assert row["outcome"] == "timeout" and row["sim_time_s"] == pytest.approx(6.0)
    assert 0.0 <= row["stopped_s"] + row["crawl_s"] <= row["sim_time_s"] + 0.1
    assert row["moving_speed"] is not None and row["moving_speed"] >= 3.0   # the ego starts at 5 m/s
    assert 0.0 <= row["braking_share"] <= 1.0 and row["aeb_share"] == 0.0    # classical has no shield
    assert row["plan_end_speed"] > 3.0                                       # the rule plans the route's speed


def test_a_driver_without_stages_has_no_plan_speed():
    row = episode_budget(_record("idm", []), 50000)
    assert row["plan_end_speed"] is None and row["moving_speed"] is not None


def test_only_the_records_successes_are_replayed():
    rec = _record("classical", [{"seed": 50001, "outcome": "collision"}, {"seed": 50000, "outcome": "success"},
                                {"seed": 50002, "outcome": "success"}])
    seen = []
    res = time_budget(rec, episodes=1, on_row=seen.append)
    assert [r["seed"] for r in res["rows"]] == [50000] == [r["seed"] for r in seen]


def test_the_summary_counts_only_what_succeeded_again():
    rows = [{"seed": 1, "outcome": "success", "sim_time_s": 20.0, "stopped_s": 1.0, "crawl_s": 2.0,
             "moving_speed": 7.0, "braking_share": 0.2, "aeb_share": 0.0, "plan_end_speed": 8.0},
            {"seed": 2, "outcome": "success", "sim_time_s": 30.0, "stopped_s": 3.0, "crawl_s": 4.0,
             "moving_speed": 6.0, "braking_share": 0.4, "aeb_share": 0.1, "plan_end_speed": None},
            {"seed": 3, "outcome": "collision", "sim_time_s": 5.0, "stopped_s": 0.0, "crawl_s": 0.0,
             "moving_speed": 1.0, "braking_share": 1.0, "aeb_share": 1.0, "plan_end_speed": 1.0}]
    m = summarise(rows)
    assert (m["replayed"], m["succeeded"]) == (3, 2)
    assert m["t50_s"] == 25.0 and m["stopped_s"] == 2.0 and m["moving_speed"] == 6.5
    assert m["plan_end_speed"] is None          # not every success has one
    assert summarise([])["t50_s"] is None
