"""training/rollouts.py: rollout workers on Ray feed the learner with the local loop's
update-to-data ratio and seed schedule, checkpoint their positions and resume; no packet leaves
the machine."""
import csv
import json

import pytest

from stgat_hrl_ros.training.rollouts import _split


def test_split_frames_over_workers():
    assert _split(7, 3, 50) == [3, 2, 2]
    assert _split(500, 2, 50) == [50, 50]
    assert _split(0, 2, 50) == [0, 0]


@pytest.mark.slow
def test_ray_workers_train_resume_and_stay_on_the_machine(tmp_path, tx_packets):
    ray = pytest.importorskip("ray")
    from stgat_hrl_ros.training.loop import train

    before = tx_packets()
    out = tmp_path / "ctrl"
    over = {"round_steps": 20}
    try:
        man = train("controller", "both", 200, str(out), config="smoke", progress=False, workers=2, overrides=over)
        st = json.loads((out / "ckpt" / "state.json").read_text())
        assert man["complete"] and st["rl_steps"] == 200 and st["demo_steps"] == 150
        assert st["updates"] == 200 // 4                     # the local loop's update-to-data ratio
        t = man["rollouts"]
        assert t["workers"] == 2 and t["rl_frames"] == 200 and t["rl_updates"] == 50
        assert t["frames_per_s"] > 0 and 0.0 <= t["learner_idle_share"] <= 1.0
        # worker i runs episodes i, i + 2, ...: episode e on seed 1000 + e, scenario e mod 2
        rows = list(csv.DictReader(open(out / "train.csv")))
        assert rows and len({int(r["seed"]) for r in rows}) == len(rows)
        for r in rows:
            e = int(r["seed"]) - 1000
            assert r["scenario"] == ("roundabout", "fiveway")[e % 2]
        pos = st["worker_episodes"]
        assert len(pos) == 2 and sum(pos) == st["episodes"] == len(rows)
        # resumed and extended: counters carry on, the workers start at their next episodes
        man = train("controller", "both", 300, str(out), resume=True, config="smoke", progress=False, workers=2,
                    overrides=over)
        st2 = json.loads((out / "ckpt" / "state.json").read_text())
        assert man["complete"] and st2["rl_steps"] == 300 and st2["updates"] == 300 // 4
        assert all(b >= a for a, b in zip(pos, st2["worker_episodes"]))
        seeds = [int(r["seed"]) for r in csv.DictReader(open(out / "train.csv"))]
        assert len(seeds) == len(set(seeds))
        with pytest.raises(ValueError, match="--workers 2"):
            train("controller", "both", 400, str(out), resume=True, config="smoke", progress=False, workers=1,
                  overrides=over)
        # more workers than the running cluster has CPUs: refused, not left waiting for them
        with pytest.raises(ValueError, match="2 CPUs for 3 rollout workers"):
            train("controller", "both", 50, str(tmp_path / "c3"), config="smoke", progress=False, workers=3,
                  overrides=over)
    finally:
        ray.shutdown()
    after = tx_packets()
    assert {k: after.get(k, 0) - v for k, v in before.items()} == {k: 0 for k in before}
