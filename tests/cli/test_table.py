"""`stgat-hrl table`: docs/RESULTS.md is the records' markdown, regenerated, never hand-edited."""
import json
import os
import subprocess
import sys
from pathlib import Path

from stgat_hrl_ros.evaluation.records import (
    committed_faults,
    committed_records,
    committed_spread,
    committed_stalled,
    committed_sweeps,
    committed_validations,
    format_markdown,
    load_record,
    record_weights,
)

ROOT = Path(__file__).resolve().parents[2]


def test_results_md_is_generated_from_the_committed_records():
    paths = committed_records(str(ROOT / "results"))
    want = format_markdown([(Path(p).name, load_record(p)) for p in paths], committed_validations(str(ROOT / "results")),
                           committed_faults(str(ROOT / "results")), committed_stalled(str(ROOT / "results")),
                           committed_sweeps(str(ROOT / "results")), committed_spread(str(ROOT / "results")))
    have = (ROOT / "docs" / "RESULTS.md").read_text()
    assert have == want, "docs/RESULTS.md is stale: run `stgat-hrl table --markdown docs/RESULTS.md`"
    for p in paths:   # every evaluation record has its row
        assert f"`{Path(p).name}`" in have
    for name, _ in committed_stalled(str(ROOT / "results")):
        assert f"`{name}`" in have


def test_markdown_rows_carry_the_recomputed_rates(tmp_path):
    rec = {"scenario": "fiveway", "policy": "classical", "episodes": 4, "seed_start": 100000, "time_limit_s": 120.0,
           "success_rate": 0.5, "collision_rate": 0.25, "timeout_rate": 0.25, "offroad_rate": 0.0,
           "episodes_detail": [{"seed": 100000 + i, "outcome": o, "sim_time_s": t, "steps": int(t * 10)}
                               for i, (o, t) in enumerate([("success", 10.0), ("success", 20.0),
                                                           ("collision", 5.0), ("timeout", 120.0)])]}
    p = tmp_path / "eval-x.json"
    p.write_text(json.dumps(rec))
    md = tmp_path / "R.md"
    env = dict(os.environ, MPLBACKEND="Agg")
    r = subprocess.run([sys.executable, "-m", "stgat_hrl_ros", "table", "--record", str(p), "--markdown", str(md)],
                       capture_output=True, text=True, env=env, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    row = [ln for ln in md.read_text().splitlines() if ln.startswith("| `eval-x.json`")]
    assert len(row) == 1
    cells = [c.strip() for c in row[0].strip("|").split("|")]
    # weights (a rule-based policy: none), success, collision, timeout, offroad, collision-free, t50, p95
    assert cells[3] == "-"
    assert cells[10:17] == ["50.00 %", "25.00 %", "25.00 %", "0.00 %", "75.00 %", "15.0 s", "19.5 s"]
    # a record whose rates disagree with its episodes is refused, nothing written
    rec["success_rate"] = 0.75
    p.write_text(json.dumps(rec))
    md.unlink()
    r = subprocess.run([sys.executable, "-m", "stgat_hrl_ros", "table", "--record", str(p), "--markdown", str(md)],
                       capture_output=True, text=True, env=env, cwd=tmp_path)
    assert r.returncode != 0 and "success_rate" in r.stderr and not md.exists()


def test_record_weights_names_the_files_a_learned_policy_drove():
    rec = {"policy": "gat-hrl"}
    assert record_weights(rec) == "weights/"                                  # before the per-rig lookup
    rec["weights"] = {"planner": {"path": "surround/hrl_planner_stgat_both.pt", "sha256": "x"}}
    assert record_weights(rec) == "weights/surround/"
    rec["weights"] = {"planner": {"path": "hrl_planner_stgat_both.pt", "sha256": "x"}}
    assert record_weights(rec) == "weights/"
    assert record_weights({"policy": "gat-hrl", "planner_weights": {"path": "runs/x.pt"}}) == "retrained"
    assert record_weights({"policy": "classical"}) == "-"
