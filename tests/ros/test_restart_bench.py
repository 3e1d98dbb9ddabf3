"""`stgat-hrl bench restart`'s summary and table (ros/restart_bench.py); the bench itself starts
graphs and is run by hand (results/restart/)."""
import json
from pathlib import Path

from stgat_hrl_ros.ros.restart_bench import format_restart, summarise_restart


def _row(standby, node, back, working):
    return {"standby": standby, "node": node, "kill": 0, "back_s": back, "working_s": working}


def test_medians_per_configuration_and_the_ratio():
    rows = [_row(False, "planner_node", 3.0, 4.0), _row(False, "planner_node", 5.0, 6.0),
            _row(False, "planner_node", 1.0, 2.0), _row(True, "planner_node", 1.0, 2.0),
            _row(True, "planner_node", None, None), _row(True, "planner_node", 2.0, 3.0),
            _row(False, "risk_node", None, None)]
    s = summarise_restart(rows, ["planner_node", "risk_node"])
    assert s["planner_node"] == {"back_s_plain": 3.0, "working_s_plain": 4.0, "back_s_standby": 1.5,
                                 "working_s_standby": 2.5, "working_ratio": 0.625}
    assert s["risk_node"]["working_s_plain"] is None and s["risk_node"]["working_ratio"] is None
    table = format_restart({"summary": s})
    assert "planner_node" in table and "0.625" in table


def test_the_committed_record_is_consistent():
    path = Path(__file__).resolve().parents[2] / "results" / "restart" / "fiveway-gat-hrl.json"
    rec = json.loads(path.read_text())
    assert rec["benchmark"] == "restart" and rec["summary"] == summarise_restart(rec["rows"], list(rec["summary"]))
    assert {r["standby"] for r in rec["rows"]} == {False, True}
    assert all(r["from_standby"] == r["standby"] for r in rec["rows"])   # every standby kill was taken over by one
