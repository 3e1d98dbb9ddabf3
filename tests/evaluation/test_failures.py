"""Collision classes of `stgat-hrl collisions` (thresholds documented in the module)."""
import re

import pytest

from stgat_hrl_ros.cli.main import main
from stgat_hrl_ros.evaluation.failures import classify


@pytest.mark.parametrize("ego,other,seen,ever,kind", [
    (6.0, 9.0, 0, 0, "blind_spot"),      # never in view
    (0.3, 0.0, 5, 80, "blind_spot"),     # half of the last second is not enough
    (0.6, 7.1, 8, 8, "blind_spot"),      # in view for the last 0.8 s only: too late to react
    (0.3, 0.0, 10, 300, "creep"),        # seen, standing, ego rolling into it
    (0.99, 0.19, 6, 40, "creep"),
    (1.0, 0.0, 10, 40, "visible"),       # ego at 1 m/s is driving, not creeping
    (0.0, 4.8, 10, 35, "visible"),       # a seen, moving vehicle hit a stopped ego
])
def test_classify(ego, other, seen, ever, kind):
    assert classify(ego, other, seen, ever) == kind


def test_partner_origin_on_the_fiveway_map():
    """The crash partner's arm, counted from the ego's, and its right of way (five-way: the major
    road east <-> west has priority over a minor-arm left turn; arm +4 is the adjacent left arm)."""
    from stgat_hrl_ros.evaluation.failures import partner_origin
    from stgat_hrl_ros.sim.network import get_map

    smap = get_map("fiveway")
    idx = {(r.entry, r.exit): r.index for r in smap.routes}
    minor_left, major_through = idx[("south", "west")], idx[("west", "east")]
    o = partner_origin(smap, minor_left, major_through)
    assert o == {"ego_route": "south->west", "partner_route": "west->east", "arm_offset": 4,
                 "partner_right_of_way": True}
    back = partner_origin(smap, major_through, minor_left)
    assert back["arm_offset"] == 1 and back["partner_right_of_way"] is False


def test_outcomes_by_entry_groups_major_and_minor_arms():
    from stgat_hrl_ros.evaluation.failures import outcomes_by_entry

    rec = {"policy": "p", "episodes_detail": [{"seed": 1, "outcome": "success"}, {"seed": 2, "outcome": "collision"},
                                              {"seed": 3, "outcome": "success"}, {"seed": 4, "outcome": "timeout"}]}
    entries = {1: "east", 2: "south", 3: "south", 4: "west"}
    g = outcomes_by_entry([rec], entries, major=("east", "west"))[0]["groups"]
    assert g["major road"] == {"success": 1, "episodes": 2, "rate": 0.5}
    assert g["minor arms"] == {"success": 1, "episodes": 2, "rate": 0.5}
    per_arm = outcomes_by_entry([rec], entries)[0]["groups"]
    assert per_arm["south"]["success"] == 1 and per_arm["west"]["rate"] == 0.0 and set(per_arm) == {"east", "south", "west"}


def test_entry_arms_are_fixed_by_the_reset():
    from stgat_hrl_ros.evaluation.failures import entry_arms

    a = entry_arms("fiveway", [100000, 100001, 100047])
    assert a == entry_arms("fiveway", [100047, 100001, 100000])
    assert set(a.values()) <= {"south", "east", "northeast", "northwest", "west"}


def test_the_replay_tools_refuse_a_bad_record_naming_it(tmp_path):
    """collisions / outcomes-by-entry / time-budget on a missing file, a file that is not JSON and a
    JSON that is not an evaluation record: an exit naming the file and the problem, no traceback."""
    import json
    import subprocess
    import sys

    (tmp_path / "bad.json").write_text("{not json")
    (tmp_path / "other.json").write_text(json.dumps({"benchmark": "soak"}))
    (tmp_path / "null.json").write_text("null")
    (tmp_path / "sweep.json").write_text(json.dumps({"kind": "stress-sweep", "records": {"idm@0.3": {}}}))
    cases = {str(tmp_path / "none.json"): "No such file", str(tmp_path / "bad.json"): "Expecting property name",
             str(tmp_path / "other.json"): "not an evaluation record", str(tmp_path / "null.json"): "not an evaluation",
             str(tmp_path / "sweep.json"): "--series names one of its evaluations (idm@0.3)"}
    for tool in ("collisions", "outcomes-by-entry", "time-budget"):
        for path, why in cases.items():
            r = subprocess.run([sys.executable, "-m", "stgat_hrl_ros", tool, "--record", path],
                               capture_output=True, text=True, timeout=120)
            assert r.returncode != 0 and f"--record {path}: " in r.stderr and why in r.stderr, (tool, r.stderr)
            assert "Traceback" not in r.stderr


def test_a_sweep_evaluation_is_picked_by_series(tmp_path):
    """collisions / time-budget --record SWEEP --series POLICY@LEVEL: the sweep's evaluation record
    of that series, checked like a record file; without --series, or with one the sweep does not
    hold, an exit that lists the series it holds."""
    import json

    from stgat_hrl_ros.cli.failure_tools import _record

    ep = {"seed": 100000, "outcome": "success", "sim_time_s": 10.0, "steps": 100}
    one = {"scenario": "fiveway", "policy": "classical", "episodes": 1, "episodes_detail": [ep],
           "success_rate": 1.0, "collision_rate": 0.0, "timeout_rate": 0.0, "offroad_rate": 0.0, "fault_rate": 0.0}
    other = dict(one, policy="idm", episodes_detail=[dict(ep, outcome="collision")], success_rate=0.0,
                 collision_rate=1.0)
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps({"kind": "stress-sweep", "records": {"classical@0.3": one, "idm@0.3": other}}))
    assert _record(str(path), "idm@0.3") == other
    for series, why in ((None, "--series names one of its evaluations (classical@0.3, idm@0.3)"),
                        ("gat-hrl@0.3", "no evaluation 'gat-hrl@0.3' in this sweep")):
        with pytest.raises(SystemExit, match=re.escape(why)):
            _record(str(path), series)
    (tmp_path / "one.json").write_text(json.dumps(one))
    with pytest.raises(SystemExit, match="--series applies to a stress-sweep record only"):
        _record(str(tmp_path / "one.json"), "idm@0.3")
    bad = dict(other, success_rate=1.0)                     # rates that are not its episodes'
    path.write_text(json.dumps({"kind": "stress-sweep", "records": {"idm@0.3": bad}}))
    with pytest.raises(SystemExit, match="sweep.json idm@0.3: success_rate"):
        _record(str(path), "idm@0.3")
    path.write_text(json.dumps({"kind": "stress-sweep", "records": {"idm@0.3": other}}))
    out = tmp_path / "by-entry.json"
    assert main(["outcomes-by-entry", "--record", str(path), "--series", "idm@0.3", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["rows"][0]["groups"]
