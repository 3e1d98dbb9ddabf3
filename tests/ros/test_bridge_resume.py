"""evaluation.records.resumed_graph_run (sim_bridge_node's resume): what a fresh bridge takes over
from the record of the run it continues, and what it refuses (another run, a complete record, other conditions, no run clock)."""
import json

import pytest

from stgat_hrl_ros.evaluation.records import RESUMED_COUNTERS, resumed_graph_run

SAME = dict(scenario="fiveway", policy="classical", seed_start=100, episodes_planned=3)


def _checkpoint(tmp_path, **change):
    rec = {"scenario": "fiveway", "policy": "classical", "seed_start": 100, "episodes": 1, "incomplete": True,
           "episodes_planned": 3,
           "episodes_detail": [{"seed": 100, "outcome": "fault", "sim_time_s": 31.2, "steps": 312}],
           "graph": {"run_id": "r1", "run_clock_next_ns": 33_200_000_000, "sync_timeouts": 2, "late_commands": 5,
                     "rejected_commands": 1, "takeovers": 1, "takeover_frames": 300, "faults": 1,
                     "tick_overruns": 0, "command_sha256": {"100": ""}, "episodes": [{"seed": 100}]}}
    for k, v in change.items():
        (rec["graph"] if k in rec["graph"] else rec)[k] = v
    path = tmp_path / "rec.json"
    path.write_text(json.dumps(rec))
    return str(path), rec


def test_a_checkpoint_of_the_same_run_is_continued(tmp_path):
    path, rec = _checkpoint(tmp_path)
    details, digests, episodes, counters, next_ns = resumed_graph_run(path, "r1", **SAME)
    assert details == rec["episodes_detail"] and digests == {"100": ""} and episodes == [{"seed": 100}]
    assert next_ns == 33_200_000_000
    assert counters == {c: rec["graph"][k] for k, c in RESUMED_COUNTERS.items()}
    assert counters["rejected_total"] == 1 and counters["faults"] == 1


@pytest.mark.parametrize("run_id,change,message", [
    ("", {}, "needs the run's run_id"),
    ("r2", {}, "another run"),
    ("r1", {"incomplete": False}, "complete record"),
    ("r1", {"seed_start": 200}, "seed_start 200"),
    ("r1", {"episodes_planned": 4}, "episodes_planned 4"),
    ("r1", {"policy": "gat-hrl"}, "policy 'gat-hrl'"),
    ("r1", {"run_clock_next_ns": None}, "no run clock"),
])
def test_anything_else_is_refused_by_name(tmp_path, run_id, change, message):
    path, _ = _checkpoint(tmp_path, **change)
    with pytest.raises(ValueError, match=message):
        resumed_graph_run(path, run_id, **SAME)


def test_a_missing_or_broken_record_is_refused(tmp_path):
    with pytest.raises(ValueError, match="no record to resume"):
        resumed_graph_run(str(tmp_path / "none.json"), "r1", **SAME)
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(ValueError, match="no record to resume"):
        resumed_graph_run(str(tmp_path / "bad.json"), "r1", **SAME)
