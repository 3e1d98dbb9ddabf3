"""evaluation.records: rates sum to one, unknown outcomes refused, tables, checked loading, the
committed records and the field-of-view plot."""
import pytest

from stgat_hrl_ros.evaluation.records import format_table, summarise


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


def _record(outcomes):
    det = [{"seed": i, "outcome": o, "sim_time_s": 10.0, "steps": 100} for i, o in enumerate(outcomes)]
    return summarise("fiveway", "idm", 0, det, sensor="front", memory_s=2.0)


def test_table_shows_the_papers_collision_free_rate():
    from stgat_hrl_ros.evaluation.records import collision_free_rate

    rec = _record(["success", "collision", "timeout", "offroad"])
    assert collision_free_rate(rec) == 0.75        # the paper counts timeouts / off-road as success
    row = format_table([rec]).splitlines()[2]
    assert row.split()[-9:] == ["25.00%", "25.00%", "25.00%", "25.00%", "75.00%", "10.0", "s", "10.0", "s"]


def test_load_record_refuses_rates_that_do_not_match_the_episodes(tmp_path):
    import json

    from stgat_hrl_ros.evaluation.records import load_record

    rec = _record(["success", "collision"])
    good = tmp_path / "good.json"
    good.write_text(json.dumps(rec))
    assert load_record(good)["success_rate"] == 0.5
    rec["success_rate"] = 0.9
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(rec))
    with pytest.raises(ValueError, match="success_rate 0.9 does not match"):
        load_record(bad)
    (tmp_path / "other.json").write_text(json.dumps({"scenario": "fiveway"}))
    with pytest.raises(ValueError, match="not an evaluation record"):
        load_record(tmp_path / "other.json")
    (tmp_path / "null.json").write_text("null")
    with pytest.raises(ValueError, match="null.json: not an evaluation record .a JSON NoneType"):
        load_record(tmp_path / "null.json")
    rec = _record(["success", "collision"])
    del rec["episodes_detail"][1]["outcome"]
    (tmp_path / "no-outcome.json").write_text(json.dumps(rec))
    with pytest.raises(ValueError, match="no-outcome.json: episodes_detail is not a list of episodes"):
        load_record(tmp_path / "no-outcome.json")


def test_committed_records_are_consistent():
    """Every committed evaluation record's rates are those of its own episodes (the README's
    tables are printed from them by `stgat-hrl table`)."""
    from pathlib import Path

    from stgat_hrl_ros.evaluation.records import load_record

    paths = sorted((Path(__file__).resolve().parents[2] / "results").glob("eval-*.json"))
    assert len(paths) >= 26
    for p in paths:
        rec = load_record(p)
        assert rec["episodes"] == (300 if rec.get("vehicles") is None else 150), p   # the protocol's sizes


def test_table_cli(tmp_path):
    import json
    import subprocess
    import sys

    path = tmp_path / "rec.json"
    path.write_text(json.dumps(_record(["success", "success", "collision", "success"])))
    r = subprocess.run([sys.executable, "-m", "stgat_hrl_ros", "table", "--record", str(path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "75.00%" in r.stdout and "no-coll." in r.stdout
    r = subprocess.run([sys.executable, "-m", "stgat_hrl_ros", "table", "--record", str(tmp_path / "missing.json")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "missing.json" in r.stderr


def test_table_plots_rates_against_the_field_of_view(tmp_path):
    from stgat_hrl_ros.evaluation.records import plot_fov, record_fov_deg

    front = _record(["success", "collision"])
    wide = dict(_record(["success", "success"]), fov_deg=180.0)
    sur = dict(_record(["success", "success"]), sensor="surround")
    assert [record_fov_deg(r) for r in (front, wide, sur)] == [90.0, 180.0, 360.0]
    png = tmp_path / "fov.png"
    plot_fov([front, wide, sur], str(png))
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000


def test_fault_table_reads_the_campaign_summary_and_refuses_another_record():
    from stgat_hrl_ros.evaluation.records import format_faults
    from stgat_hrl_ros.ros.faults import summarise_faults

    rows = [{"node": "controller_node", "kind": "kill", "brake_sim_s": 0.2, "brake_wall_s": 0.3, "speed_at_fault": 5.0,
             "peak_speed_after": 5.4, "takeover_gap_sim_s": 0.2},
            {"node": "planner_node", "kind": "freeze", "brake_sim_s": 0.1, "brake_wall_s": 0.2, "speed_at_fault": 3.0,
             "peak_speed_after": 3.0, "takeover_gap_sim_s": 0.1}]
    episodes = [{"seed": 1, "faults": 1, "outcome": "collision", "sim_time_s": 9.0},
                {"seed": 2, "faults": 1, "outcome": "success", "sim_time_s": 20.0}]
    base = {1: {"outcome": "success"}, 2: {"outcome": "collision"}}
    rec = {"benchmark": "faults", "scenario": "fiveway", "policy": "classical", "summary": summarise_faults(rows, episodes, base),
           "shards": [{"record_has_every_ended_episode": True}],
           "bridge_kills": [{"launcher_rc": 247, "launcher_ended_after_s": 1.5, "nodes_left_running": []}]}
    head, rule, row = format_faults([("f.json", rec)])
    cells = dict(zip([c.strip() for c in head.strip("|").split("|")], [c.strip() for c in row.strip("|").split("|")]))
    assert cells["faults (per node)"] == "2 (1)"
    assert cells["braking at the vehicle, stage faults (sim, max)"] == "0.2 s"
    assert cells["speed rise (max)"] == "0.4 m/s"
    assert cells["success → collision"] == "1 of 1" and cells["collision → success"] == "1"
    assert cells["records complete"] == "yes"
    assert cells["bridge killed: launcher exit, nodes left"] == "247 after 1.5 s, 0"
    assert cells["against the fault-free graph: success → collision, collision → success"] == "-"
    rec["control"] = {"summary": {"graph_without_to_with": {"collision -> collision": 1, "collision -> success": 1},
                                  "inprocess_to_graph_without": {"success -> collision": 1, "collision -> collision": 1}}}
    cells = dict(zip(cells, [c.strip() for c in format_faults([("f.json", rec)])[2].strip("|").split("|")]))
    assert cells["against the fault-free graph: success → collision, collision → success"] == "0 of 0, 1"
    assert cells["fault-free graph against in-process: success → collision, collision → success"] == "1 of 1, 0"
    rec["shards"][0]["record_has_every_ended_episode"] = False
    assert "| no |" in format_faults([("f.json", rec)])[2]
    del rec["summary"]["stage_faults_brake_sim_s_max"]
    with pytest.raises(ValueError, match="f.json.*stage_faults_brake_sim_s_max"):
        format_faults([("f.json", rec)])


def test_stalled_table_counts_the_stalled_car_results_and_says_whether_the_pass_was_on():
    from stgat_hrl_ros.evaluation.records import format_stalled

    rec = {"scenario": "fiveway", "policy": "classical", "sensor": "surround", "pass_blocked": True, "episodes": 2,
           "episodes_detail": [{"seed": 100000}, {"seed": 100001}], "success_rate": 0.5, "collision_rate": 0.0,
           "timeout_rate": 0.5, "stalled_counts": {"placed": 2, "passed": 1, "waited": 0, "deadlock": 1,
                                                   "collision": 0, "other": 0}}
    head, _, row = format_stalled([("s.json", rec)])
    cells = dict(zip([c.strip() for c in head.strip("|").split("|")], [c.strip() for c in row.strip("|").split("|")]))
    assert (cells["pass"], cells["with a stalled car"], cells["passed"], cells["deadlock"]) == ("on", "2", "1", "1")
    assert cells["success"] == "50.00 %" and cells["seeds"] == "100000–100001"
    rec["pass_blocked"] = False
    assert "| off |" in format_stalled([("s.json", rec)])[2]


def _run(outcomes, **extra):
    return dict({"episodes_detail": [{"seed": 100000 + i, "outcome": o, "sim_time_s": 10.0 + i}
                                     for i, o in enumerate(outcomes)]}, **extra)


def test_sweep_table_gives_the_points_lost_and_judges_the_goal():
    from stgat_hrl_ros.evaluation.records import format_sweeps

    ok, bad = ["success"] * 20, ["collision"]
    base = {"classical@0": _run(ok), "gat-hrl+response@0": _run(ok)}
    noise = {"kind": "stress-sweep", "scenario": "fiveway", "stress": "noise", "levels": [0, 0.3, 1.0],
             "policies": ["classical", "gat-hrl+response"], "episodes": 20, "seed_start": 100000, "complete": False,
             "records": dict(base, **{"classical@0.3": _run(ok[:-4] + bad * 4),           # classical -20 points
                                      "gat-hrl+response@0.3": _run(ok[:-1] + bad),        # response -5: 95 % kept
                                      "classical@1": _run(ok[:-2] + ["timeout"] * 2)})}
    stall = {"kind": "stress-sweep", "scenario": "fiveway", "stress": "stalled", "levels": [0, 0.5],
             "policies": ["classical", "gat-hrl+response"], "episodes": 20, "seed_start": 100000,
             "records": dict(base, **{"classical@0.5": _run(ok), "gat-hrl+response@0.5": _run(
                 ok[:-1] + bad, stalled_counts={"placed": 9, "passed": 0, "waited": 0, "deadlock": 8,
                                                "collision": 1, "other": 0})})}
    lines = format_sweeps([("sweep-fiveway-noise.json", noise), ("sweep-fiveway-stalled.json", stall)])
    rows = {tuple(c.strip() for c in ln.strip("|").split("|")[:2]): [c.strip() for c in ln.strip("|").split("|")]
            for ln in lines if ln.startswith("| ") and not ln.startswith("| stress")}
    assert rows[("none", "0")][2:4] == ["100.0 / 0.0 / 0.0"] * 2
    # the points lost, with the paired episodes (won / lost on the same seeds) and the sign test's p
    assert rows[("noise", "0.3")][2:] == ["80.0 / 20.0 / 0.0", "95.0 / 5.0 / 0.0", "+20.0 (0/4, p 0.12)",
                                          "+5.0 (0/1, p 1.00)", "met"]
    assert rows[("noise", "1")][2:] == ["90.0 / 0.0 / 10.0", "…", "+10.0 (0/2, p 0.50)", "…", "…"]   # not run yet
    # classical loses nothing: any point the response loses misses the goal; the stall results are shown
    assert rows[("stalled", "0.5")][3] == "95.0 / 5.0 / 0.0 [0p 0w 8d 1c 0o /9]"
    assert rows[("stalled", "0.5")][4:] == ["+0.0 (0/0, p 1.00)", "+5.0 (0/1, p 1.00)", "not met"]
    assert any("Not complete yet" in ln and "sweep-fiveway-noise.json" in ln for ln in lines)
    # a reshuffle: the same rate, other episodes failing -- nothing lost, two won and two lost
    noise["records"]["classical@0"] = _run(bad * 2 + ok[2:])
    noise["records"]["classical@1"] = _run(ok[:2] + bad * 2 + ok[4:])
    row = [ln for ln in format_sweeps([("n", noise)]) if ln.startswith("| noise | 1")][0]
    assert "| +0.0 (2/2, p 1.00) |" in row
    noise["records"]["classical@0"] = _run(ok)
    # the lower level also needs 95 %: a response at 90 % there misses it even when it loses less
    noise["records"]["gat-hrl+response@0.3"] = _run(ok[:-2] + bad * 2)
    row = [ln for ln in format_sweeps([("n", noise)]) if ln.startswith("| noise | 0.3")][0]
    assert row.rstrip(" |").endswith("not met")
    # a level driven by other weights than the rest (a sweep resumed after the shipped files changed)
    noise["records"]["gat-hrl+response@0.3"]["weights"] = {"planner": {"path": "p.pt", "sha256": "new"}}
    with pytest.raises(ValueError, match="different weights"):
        format_sweeps([("n", noise)])
    # a level run with other options than the series' other levels (its options changed, rerun in part)
    del noise["records"]["gat-hrl+response@0.3"]["weights"]
    for key, run in noise["records"].items():
        if key.startswith("gat-hrl+response@"):
            run["risk_response"] = True
    assert any(ln.startswith("Series options: `gat-hrl+response` risk_response=True")
               for ln in format_sweeps([("n", noise)]))
    noise["records"]["gat-hrl+response@0.3"]["aeb_hold"] = "queue"
    with pytest.raises(ValueError, match="different options in different records"):
        format_sweeps([("n", noise)])


def test_spread_table_groups_the_training_seeds_of_a_recipe():
    from stgat_hrl_ros.evaluation.records import format_spread, training_run

    def rec(scen, run, outcomes):
        return dict(_run(outcomes), scenario=scen, policy="gat-hrl",
                    planner_weights={"path": f"results/training/c/{run}/hrl_planner_stgat_both.pt", "sha256": "x"},
                    weights={"controller": {"path": "hrl_controller_stgat_both.pt"}})

    assert training_run(rec("fiveway", "planner_v3_s2", ["success"])) == ("planner_v3", 2)
    assert training_run(rec("fiveway", "mine", ["success"])) == ("mine", None)
    with pytest.raises(ValueError, match="no retrained weights"):
        training_run({"policy": "gat-hrl", "scenario": "fiveway", "weights": {"planner": {"path": "a/b_s1/p.pt"}}})
    ok = ["success"] * 10
    named = [(f"{s}-{r}", rec(s, r, ok[:-k] + ["collision"] * k if k else ok))
             for s, r, k in (("roundabout", "v3_s0", 0), ("roundabout", "v3_s1", 2), ("fiveway", "v3_s0", 1),
                             ("fiveway", "v3_s1", 3), ("roundabout", "v3_s2", 1))]
    lines = format_spread(named)
    rows = [[c.strip() for c in ln.strip("|").split("|")] for ln in lines[2:]]
    assert [r[:2] for r in rows] == [["v3", "0"], ["v3", "1"], ["v3", "2"], ["**v3**", "mean ± sd of 3"]]
    assert rows[1][2:8] == ["80.00 %", "80.00 %", "13.5 s", "70.00 %", "70.00 %", "13.0 s"]
    assert rows[2][5:] == ["…", "…", "…"]                                    # seed 2 not run five-way yet
    assert rows[3][2] == "90.00 ± 10.00 %" and rows[3][5] == "80.00 ± 14.14 %"   # sd over the seeds run
