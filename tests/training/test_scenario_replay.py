"""training/scenario_replay.py: failed training episodes are driven again, on a schedule that is a
function of the run's seed and its outcomes; fresh episodes keep the plain seed schedule."""
import csv
import json

import pytest

from stgat_hrl_ros.training.scenario_replay import ScenarioReplay, choose, record, replay_config

SC = ("roundabout", "fiveway")


def _rc(**kw):
    return replay_config({"seed": 3, "seed_base": 1000, **kw})


def test_fresh_episodes_follow_the_plain_schedule():
    for rc in (_rc(), _rc(replay_share=0.5)):
        for e in range(20):       # an empty pool never replays
            assert choose(rc, e, [], SC) == (1000 + e, SC[e % 2], False)
    pool = [[1007, "fiveway", 0]]
    assert all(not choose(_rc(), e, pool, SC)[2] for e in range(200))      # share 0: off


def test_replays_come_from_the_pool_at_the_share_asked_and_deterministically():
    rc = _rc(replay_share=0.4)
    pool = [[1007, "fiveway", 0], [1012, "roundabout", 1]]
    picks = [choose(rc, e, pool, SC) for e in range(3000)]
    replayed = [p for p in picks if p[2]]
    assert 0.36 < len(replayed) / len(picks) < 0.44
    assert {p[:2] for p in replayed} == {(1007, "fiveway"), (1012, "roundabout")}
    assert all(p == (1000 + e, SC[e % 2], False) for e, p in enumerate(picks) if not p[2])
    assert picks == [choose(rc, e, pool, SC) for e in range(3000)]
    other = [choose(_rc(replay_share=0.4, seed=4), e, pool, SC) for e in range(3000)]
    assert other != picks           # the run's seed draws its own schedule


def test_the_pool_takes_failures_and_lets_go_of_solved_levels():
    rc = _rc(replay_share=0.5, replay_pool=3, replay_solved=2)
    pool = []
    record(rc, pool, 1001, "fiveway", "collision", False)
    record(rc, pool, 1002, "roundabout", "success", False)
    record(rc, pool, 1003, "roundabout", "timeout", False)
    assert pool == [[1001, "fiveway", 0], [1003, "roundabout", 0]]
    record(rc, pool, 1001, "fiveway", "success", True)
    assert pool[0] == [1001, "fiveway", 1]
    record(rc, pool, 1001, "fiveway", "offroad", True)        # a failure resets the streak
    assert pool[0] == [1001, "fiveway", 0]
    record(rc, pool, 1001, "fiveway", "success", True)
    record(rc, pool, 1001, "fiveway", "success", True)        # solved twice in a row: it leaves
    assert pool == [[1003, "roundabout", 0]]
    for s in (1004, 1005, 1006):
        record(rc, pool, s, "fiveway", "collision", False)
    assert [p[0] for p in pool] == [1004, 1005, 1006]          # the oldest leaves beyond the pool's size


def test_settings_are_checked():
    with pytest.raises(ValueError, match="replay_share"):
        _rc(replay_share=1.0)
    with pytest.raises(ValueError, match="replay_pool"):
        _rc(replay_pool=0)
    st = {}
    r = ScenarioReplay({"seed": 0, "seed_base": 1000}, st, SC)
    assert r.snapshot() is None and st["replay_pool"] == []


@pytest.mark.slow
def test_a_training_run_replays_its_failures_and_resumes_its_pool(tmp_path):
    from stgat_hrl_ros.training.loop import train

    out = tmp_path / "ctrl"
    over = {"replay_share": 0.5, "time_limit_s": 4.0}      # short episodes: many time out
    train("controller", "both", 150, str(out), config="smoke", progress=False, overrides=over, max_wall_s=20.0)
    st = json.loads((out / "ckpt" / "state.json").read_text())
    train("controller", "both", 400, str(out), resume=True, config="smoke", progress=False, overrides=over)
    st2 = json.loads((out / "ckpt" / "state.json").read_text())
    rows = list(csv.DictReader(open(out / "train.csv")))
    replayed = [r for r in rows if r["replayed"] == "1"]
    assert replayed and st2["replayed_episodes"] == len(replayed) >= st.get("replayed_episodes", 0)
    failed_before = set()
    for r in rows:     # a replay repeats a training episode that had failed before it
        key = (r["seed"], r["scenario"])
        if r["replayed"] == "1":
            assert key in failed_before
        if r["outcome"] != "success":
            failed_before.add(key)
    fresh = [int(r["seed"]) for r in rows if r["replayed"] == "0"]
    assert len(fresh) == len(set(fresh)) and all(1000 <= s < 50000 for s in fresh)
    assert all(0 <= p[2] for p in st2["replay_pool"])
    # every evaluated actor is kept beside the best and the last
    steps = sorted(p.name for p in (out / "weights" / "steps").glob("*.pt"))
    assert steps and steps[0].startswith("hrl_controller_none_both.bc.")
    assert len(steps) == len(list(csv.DictReader(open(out / "eval.csv"))))
