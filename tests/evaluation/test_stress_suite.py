"""The stress suite's parsing, records, sweep and CLI (evaluation/stress.py, cli/stress_tools.py)."""
import json

import pytest

from stgat_hrl_ros.cli.main import main
from stgat_hrl_ros.core.perception.stress import SensingStress
from stgat_hrl_ros.evaluation.records import load_record
from stgat_hrl_ros.evaluation.runner import evaluate
from stgat_hrl_ros.evaluation.stress import (DEFAULT_LEVELS, STRESSES, parse_stress, split_stress, stall_counts,
                                             sweep)


def test_parse_stress():
    assert parse_stress(["violators=0.05", "occlusion", "latency=3"]) == \
        {"violators": 0.05, "latency": 3, "occlusion": 1}
    assert parse_stress(None) == {}
    assert set(DEFAULT_LEVELS) == set(STRESSES)
    assert parse_stress(list(STRESSES)) == {k: DEFAULT_LEVELS[k] for k in STRESSES}
    for bad in (["bogus=1"], ["violators=2"], ["violators=x"], ["latency=0.5"], ["occlusion=0.3"],
                ["noise=-1"], ["misses=0.1", "misses=0.2"], ["hard_brake=-1"]):
        with pytest.raises(ValueError):
            parse_stress(bad)
    traffic, sensing = split_stress({"stalled": 0.5, "noise": 0.3, "latency": 2})
    assert traffic == {"stalled": 0.5} and sensing == SensingStress(noise=0.3, latency=2)
    assert split_stress(None) == ({}, None)


def test_the_graph_runs_each_stress_in_the_node_that_owns_it():
    """evaluation.stress.node_stress (the bridge's and perception_node's `stress` parameters) and
    the launcher's split of --stress: traffic stresses to the bridge, sensing ones to
    perception_node, levels exact; a stress given to the other node is refused naming the owner."""
    from stgat_hrl_ros.config import BRIDGE_NODE, PERCEPTION_NODE
    from stgat_hrl_ros.evaluation.stress import node_stress
    from stgat_hrl_ros.ros.launcher import stress_overrides

    assert node_stress("", "traffic") == {} and node_stress("stalled=1.0, violators", "traffic") == \
        {"violators": 0.1, "stalled": 1.0}
    assert node_stress("noise=0.3,occlusion", "sensing") == {"noise": 0.3, "occlusion": 1}
    levels = parse_stress(["speeders=0.123456789", "stalled", "misses=0.1", "latency=2"])
    ov = stress_overrides(levels)
    assert set(ov) == {BRIDGE_NODE, PERCEPTION_NODE}
    assert node_stress(ov[BRIDGE_NODE]["stress"], "traffic") == {"stalled": 1.0, "speeders": 0.123456789}
    assert node_stress(ov[PERCEPTION_NODE]["stress"], "sensing") == {"misses": 0.1, "latency": 2}
    assert stress_overrides({}) == {} and set(stress_overrides({"noise": 0.3})) == {PERCEPTION_NODE}
    with pytest.raises(ValueError, match="noise: not a traffic stress, perception_node"):
        node_stress("noise=0.3", "traffic")
    with pytest.raises(ValueError, match="stalled: not a sensing stress, sim_bridge_node"):
        node_stress("stalled=0.5,misses=0.1", "sensing")
    for bad in ("bogus=1", "stalled=2"):
        with pytest.raises(ValueError):
            node_stress(bad, "traffic")


def test_evaluate_records_the_stress_and_level_zero_is_the_plain_run():
    kw = dict(progress=False, time_limit_s=8.0)
    plain = evaluate("fiveway", "idm", 2, 100000, **kw)
    assert "stress" not in plain
    for levels in ({"violators": 0.0}, {"noise": 0.0, "latency": 0}):
        rec = evaluate("fiveway", "idm", 2, 100000, stress=levels, **kw)
        assert rec["stress"] == levels
        assert [(d["outcome"], d["steps"]) for d in rec["episodes_detail"]] == \
            [(d["outcome"], d["steps"]) for d in plain["episodes_detail"]]
    rec = evaluate("fiveway", "idm", 3, 100000, stress={"stalled": 1.0, "misses": 0.2}, **kw)
    assert rec["stress"] == {"stalled": 1.0, "misses": 0.2}
    assert all(d["stress"]["stalled"] in ("passed", "waited", "deadlock", "collision", "other")
               for d in rec["episodes_detail"])
    assert rec["stalled_counts"] == stall_counts(rec["episodes_detail"]) and rec["stalled_counts"]["placed"] == 3


def test_sweep_reuses_level_zero_from_a_baseline(tmp_path):
    kw = dict(progress=False, time_limit_s=6.0)
    a = sweep("roundabout", ["idm"], "speeders", [0, 0.5], 2, 100000, **kw)
    assert [r["level"] for r in a["rows"]] == [0, 0.5] and a["records"]["idm@0"]["stress"] == {"speeders": 0}
    b = sweep("roundabout", ["idm"], "hard_brake", [0, 2], 2, 100000, baseline=a, **kw)
    assert b["records"]["idm@0"]["episodes_detail"] == a["records"]["idm@0"]["episodes_detail"]
    assert b["records"]["idm@0"]["stress"] == {"hard_brake": 0}
    with pytest.raises(ValueError, match="episodes 2 .now 3"):
        sweep("roundabout", ["idm"], "hard_brake", [0], 3, 100000, baseline=a, **kw)
    with pytest.raises(ValueError, match="baseline sweep is of another sweep: conditions"):   # another time limit
        sweep("roundabout", ["idm"], "hard_brake", [0], 2, 100000, baseline=a, progress=False, time_limit_s=7.0)


def test_a_sweep_resumes_from_its_checkpoint_and_runs_only_what_is_missing(monkeypatch):
    from stgat_hrl_ros.evaluation import runner

    kw = dict(progress=False, time_limit_s=6.0)
    calls, real = [], runner.evaluate
    monkeypatch.setattr(runner, "evaluate", lambda *a, **k: calls.append(k["stress"]) or real(*a, **k))
    partials = []
    full = sweep("roundabout", ["idm"], "speeders", [0, 0.5], 2, 100000, on_record=lambda r: partials.append(
        json.loads(json.dumps(r))), **kw)
    assert full["complete"] is True and len(calls) == 2
    assert [p["complete"] for p in partials] == [False, False] and list(partials[0]["records"]) == ["idm@0"]
    calls.clear()
    resumed = sweep("roundabout", ["idm"], "speeders", [0, 0.5, 1.0], 2, 100000, resume=partials[0], **kw)
    assert calls == [{"speeders": 0.5}, {"speeders": 1.0}]                 # level 0 kept from the checkpoint
    assert resumed["records"]["idm@0.5"]["episodes_detail"] == full["records"]["idm@0.5"]["episodes_detail"]
    assert [r["level"] for r in resumed["rows"]] == [0, 0.5, 1.0] and resumed["complete"] is True
    for other in (dict(kw, time_limit_s=7.0), kw):
        with pytest.raises(ValueError, match="another sweep"):
            sweep("roundabout", ["idm"], "speeders" if other is not kw else "hard_brake", [0], 2, 100000,
                  resume=full, **other)


def test_a_record_made_with_other_options_is_not_kept(monkeypatch, capsys):
    """A resumed or baseline record of a series is kept only if it was made with the series' policy
    options as they are now (a series whose options changed is run again, not mixed with old runs)."""
    from stgat_hrl_ros.evaluation import runner, stress

    kw = dict(progress=False, time_limit_s=3.0)
    first = sweep("fiveway", ["gat-hrl+response"], "misses", [0, 0.3], 1, 50000, **kw)
    calls, real = [], runner.evaluate
    monkeypatch.setattr(runner, "evaluate", lambda *a, **k: calls.append((k["stress"], k.get("aeb_hold"))) or
                        real(*a, **k))
    assert sweep("fiveway", ["gat-hrl+response"], "misses", [0, 0.3], 1, 50000, resume=first, **kw) and calls == []
    real_series = stress.series_policy
    monkeypatch.setattr(stress, "series_policy", lambda s: (real_series(s)[0], dict(real_series(s)[1],
                                                                                    aeb_hold="always")))
    again = sweep("fiveway", ["gat-hrl+response"], "misses", [0, 0.3], 1, 50000, resume=first, **kw)
    assert calls == [({"misses": 0.0}, "always"), ({"misses": 0.3}, "always")]
    assert all(r["aeb_hold"] == "always" for r in again["records"].values())
    assert ("gat-hrl+response@0.3: the resumed record was made with gat-hrl risk_response=True aeb_hold=queue, "
            "the series is gat-hrl risk_response=True aeb_hold=always now") in capsys.readouterr().err
    calls.clear()
    sweep("fiveway", ["gat-hrl+response"], "noise", [0], 1, 50000, baseline=first, **kw)   # baseline: the same
    assert calls == [({"noise": 0.0}, "always")]
    assert "the baseline's record was made with" in capsys.readouterr().err


def test_cli_stress_sweep_resumes(tmp_path):
    out = tmp_path / "s.json"
    args = ["stress-sweep", "--scenario", "fiveway", "--policy", "idm", "--stress", "misses", "--episodes", "1",
            "--time-limit-s", "5", "--json", str(out)]
    assert main(args + ["--levels", "0"]) == 0
    first = json.loads(out.read_text())
    assert main(args + ["--levels", "0,0.3", "--resume"]) == 0
    rec = json.loads(out.read_text())
    assert rec["complete"] and rec["records"]["idm@0"] == first["records"]["idm@0"] and len(rec["rows"]) == 2
    out.write_text("{not json")
    with pytest.raises(SystemExit, match="not a JSON record"):
        main(args + ["--levels", "0", "--resume"])


def test_a_sweep_series_runs_a_policy_with_the_response():
    from stgat_hrl_ros.evaluation.stress import series_policy, sweep_series

    assert series_policy("gat-hrl+response") == ("gat-hrl", {"risk_response": True})
    assert series_policy("classical") == ("classical", {})
    assert "classical+response" not in sweep_series()          # a hierarchical policy's option only
    with pytest.raises(ValueError, match="unknown series"):
        series_policy("idm+response")
    rec = sweep("fiveway", ["gat-hrl", "gat-hrl+response"], "hard_brake", [3], 1, 50000, progress=False,
                time_limit_s=4.0)
    assert rec["records"]["gat-hrl+response@3"]["risk_response"] is True
    assert "risk_response" not in rec["records"]["gat-hrl@3"]
    assert [r["policy"] for r in rec["rows"]] == ["gat-hrl", "gat-hrl+response"]


def test_cli_stress_sweep_and_evaluate(tmp_path, capsys):
    out, png = tmp_path / "s.json", tmp_path / "s.png"
    assert main(["stress-sweep", "--scenario", "fiveway", "--policy", "idm", "--policy", "fsm-ttc", "--stress",
                 "stalled", "--levels", "0,1", "--episodes", "2", "--time-limit-s", "6", "--json", str(out),
                 "--png", str(png)]) == 0
    rec = json.loads(out.read_text())
    assert rec["kind"] == "stress-sweep" and len(rec["rows"]) == 4 and png.stat().st_size > 0
    assert rec["rows"][1]["stalled_counts"]["placed"] == 2
    ev = tmp_path / "e.json"
    assert main(["evaluate", "--scenario", "fiveway", "--policy", "idm", "--episodes", "1", "--time-limit-s", "5",
                 "--stress", "violators=0.1", "--stress", "occlusion", "--json", str(ev)]) == 0
    assert load_record(ev)["stress"] == {"violators": 0.1, "occlusion": 1}
    assert "idm@fiveway" in capsys.readouterr().err            # the progress bar, by default
    assert main(["evaluate", "--scenario", "fiveway", "--policy", "idm", "--episodes", "1", "--time-limit-s", "5",
                 "--no-progress", "--json", str(ev)]) == 0
    assert "idm@fiveway" not in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["evaluate", "--scenario", "fiveway", "--policy", "idm", "--stress", "bogus", "--json", str(ev)])


def test_traffic_check_counts_per_1000_vehicles(monkeypatch):
    from stgat_hrl_ros.evaluation import stress as es

    runs = iter([{"vehicles_spawned": 400, "collisions": 3, "vehicles_in_collisions": 5, "sim_seconds": 100.0,
                  "max_wait_s": 10.0}, {"vehicles_spawned": 600, "collisions": 1, "vehicles_in_collisions": 2,
                                        "sim_seconds": 100.0, "max_wait_s": 20.0}])
    monkeypatch.setattr("stgat_hrl_ros.sim.traffic_check.run_traffic", lambda *a, **k: next(runs))
    row = es.traffic_check("roundabout", [{"violators": 0.1}], [0, 1], 100.0)["rows"][0]
    assert row["vehicles_spawned"] == 1000 and row["collisions_per_1000_vehicles"] == 4.0
    assert row["vehicles_in_collisions_per_1000"] == 7.0 and row["max_wait_s"] == 20.0


def test_cli_traffic_under_a_stress(tmp_path):
    out = tmp_path / "t.json"
    assert main(["traffic", "--scenario", "roundabout", "--sim-seconds", "30", "--seed", "2", "--seeds", "2",
                 "--stress", "violators", "--levels", "0,0.5", "--json", str(out)]) == 0
    rec = json.loads(out.read_text())
    assert [r["stress"] for r in rec["rows"]] == [{"violators": 0.0}, {"violators": 0.5}]
    for r in rec["rows"]:
        assert r["sim_seconds"] == 60.0 and len(r["runs"]) == 2
        assert r["collisions_per_1000_vehicles"] == pytest.approx(1000.0 * r["collisions"] / r["vehicles_spawned"])
    with pytest.raises(SystemExit):      # no sensor in traffic alone
        main(["traffic", "--scenario", "roundabout", "--sim-seconds", "5", "--stress", "noise=0.3"])


def test_cli_stress_sweep_refuses_bad_input_but_keeps_an_episodes_traceback(tmp_path, monkeypatch):
    from stgat_hrl_ros.evaluation import runner

    out = tmp_path / "s.json"
    args = ["stress-sweep", "--scenario", "fiveway", "--policy", "idm", "--stress", "misses", "--episodes", "1",
            "--json", str(out)]
    calls = []

    def failing(*a, **kw):      # an episode that fails: a bug, whose traceback must reach the user
        calls.append(a)
        raise ValueError("inside an episode")

    monkeypatch.setattr(runner, "evaluate", failing)
    with pytest.raises(SystemExit, match="stress misses=2.0: the probability must be in"):
        main(args + ["--levels", "0,2"])   # a share of 2
    assert calls == []                     # refused before the first episode, the valid level included
    with pytest.raises(ValueError, match="inside an episode"):
        main(args + ["--levels", "0"])
    assert len(calls) == 1
