"""Evaluation records: rates per outcome, the paper's collision-free measure, tables, checked loading."""
from __future__ import annotations

from typing import Dict, List, Optional, Tuple

import numpy as np

from ..core.types import OUTCOMES


def summarise(scenario: str, policy: str, seed_start: int, details: List[Dict], **extra) -> Dict:
    """The evaluation record: rates per outcome (they sum to 1) and the per-episode list."""
    n = len(details)
    if n == 0:
        raise ValueError("no episodes to summarise")
    unknown = {d["outcome"] for d in details} - set(OUTCOMES)
    if unknown:
        raise ValueError(f"episodes ended with unknown outcome(s) {sorted(unknown)}")
    rec = {"scenario": scenario, "policy": policy, "episodes": n, "seed_start": seed_start}
    for o in OUTCOMES:
        rec[f"{o}_rate"] = sum(d["outcome"] == o for d in details) / n
    rec["episodes_detail"] = sorted(details, key=lambda d: d["seed"])
    rec.update(extra)
    return rec


def collision_free_rate(rec: Dict) -> float:
    """The paper's success rate (sec. IV: "the ratio of collision-free episodes to the total number
    of episodes"): timeouts and off-road episodes count as successes there. Ours (success_rate) is
    stricter: the ego must also reach its exit within the time limit and stay on the road."""
    return 1.0 - float(rec["collision_rate"])


def success_time(rec: Dict, q: float = 50.0) -> Optional[float]:
    """[s] the q-th percentile of the successful episodes' sim times (None if none succeeded):
    t50 is what a success costs, p95 its slow tail."""
    t = sorted(d["sim_time_s"] for d in rec["episodes_detail"] if d["outcome"] == "success")
    return float(np.percentile(t, q)) if t else None


def _t50(rec: Dict) -> str:
    t = success_time(rec, 50.0)
    return "-" if t is None else f"{t:.1f} s"


def _p95(rec: Dict) -> str:
    t = success_time(rec, 95.0)
    return "-" if t is None else f"{t:.1f} s"


def format_table(records: List[Dict]) -> str:
    """Plain-text table of evaluation records (one row per record); a '*' after the policy: it
    drove other planner/controller files than the packaged ones; a number after the sensor: a front
    camera FOV [deg] given to the evaluation (none: 90); memory: track memory [s];
    limit: a time limit given to the evaluation ('-': the scenario's); `no-coll.` is
    collision_free_rate, the paper's definition of success; t50 / p95: median / 95th percentile
    of the successes' sim times."""
    head = (f"{'scenario':<11}{'policy':<15}{'sensor':<9}{'memory':>7}{'limit':>7}{'episodes':>9}"
            f"{'success':>9}{'collision':>10}{'timeout':>9}{'offroad':>9}{'no-coll.':>10}{'t50':>8}{'p95':>8}")
    rows = [head, "-" * len(head)]
    for r in records:
        mem = r.get("memory_s")
        limit = r.get("time_limit_s")
        pol = r["policy"] + ("*" if r.get("planner_weights") or r.get("controller_weights") else "")
        sensor = r.get("sensor", "front") + (f"{r['fov_deg']:g}" if r.get("fov_deg") is not None else "")
        rows.append(f"{r['scenario']:<11}{pol:<15}{sensor:<9}"
                    f"{'-' if mem is None else f'{mem:g} s':>7}{'-' if limit is None else f'{limit:g} s':>7}"
                    f"{r['episodes']:>9}"
                    f"{100 * r['success_rate']:>8.2f}%{100 * r['collision_rate']:>9.2f}%{100 * r['timeout_rate']:>8.2f}%"
                    f"{100 * r['offroad_rate']:>8.2f}%{100 * collision_free_rate(r):>9.2f}%{_t50(r):>8}{_p95(r):>8}")
    return "\n".join(rows)


def load_record(path) -> Dict:
    """An evaluation record written by `stgat-hrl evaluate` (or the bridge), checked: its rates
    must be those of its episodes_detail, so a table never shows numbers the episodes do not."""
    import json

    with open(path) as f:
        rec = json.load(f)
    missing = [k for k in ("scenario", "policy", "episodes", "episodes_detail") if k not in rec]
    if missing:
        raise ValueError(f"{path}: not an evaluation record (missing {', '.join(missing)})")
    again = summarise(rec["scenario"], rec["policy"], rec.get("seed_start", 0), rec["episodes_detail"])
    for o in OUTCOMES:
        if abs(again[f"{o}_rate"] - float(rec.get(f"{o}_rate", -1.0))) > 1e-9:
            raise ValueError(f"{path}: {o}_rate {rec.get(f'{o}_rate')} does not match its episodes_detail "
                             f"({again[f'{o}_rate']})")
    if again["episodes"] != rec["episodes"]:
        raise ValueError(f"{path}: episodes {rec['episodes']} but {again['episodes']} in episodes_detail")
    return rec


def is_evaluation_record(rec) -> bool:
    """An episode-outcome record of `stgat-hrl evaluate` / the bridge (not a benchmark or metric file)."""
    return isinstance(rec, dict) and all(k in rec for k in ("scenario", "policy", "episodes_detail", "success_rate"))


def format_markdown(named: List[Tuple[str, Dict]]) -> str:
    """docs/RESULTS.md: every evaluation record, a table per scenario, generated (never edited by
    hand) from the records' episodes. named: (file name, record) pairs."""
    out = ["# Results", "",
           "Generated from the committed records by `stgat-hrl table --markdown docs/RESULTS.md` (a test checks",
           "that this file is current). Rates are recomputed from each record's episodes. **success**: the route",
           "completed without collision or leaving the road within the limit; **collision-free**: the paper's",
           "measure (1 − collision rate); t50 / p95: median / 95th percentile of the successes' sim times.",
           "Test seeds start at 100000; `graph` = run through the ROS 2 node graph, else in-process. intent: what",
           "the other vehicles' turn field carried (`signal`: their indicators, the default; `oracle`: their true",
           "route turn), followed by any stress.", ""]
    cols = ("record", "policy", "sensor", "intent", "memory", "limit", "vehicles", "episodes", "seeds", "success",
            "collision", "timeout", "offroad", "collision-free", "t50", "p95", "run")
    for scen in sorted({r["scenario"] for _, r in named}, key=lambda x: (x != "roundabout", x)):
        rows = [(n, r) for n, r in named if r["scenario"] == scen]
        rows.sort(key=lambda nr: (nr[1]["policy"], nr[1].get("sensor", "front"), float(nr[1].get("fov_deg") or 0),
                                  float(nr[1].get("time_limit_s") or 0), nr[0]))
        out += [f"## {scen}", "", "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
        for name, r in rows:
            seeds = [d["seed"] for d in r["episodes_detail"]]
            sensor = r.get("sensor", "front") + (f" {r['fov_deg']:g}°" if r.get("fov_deg") is not None else "")
            pol = r["policy"] + (" (retrained files)" if r.get("planner_weights") or r.get("controller_weights") else "")
            mem, lim, veh = r.get("memory_s"), r.get("time_limit_s"), r.get("vehicles")
            intent = r.get("intent", "signal") + "".join(f", {k}={v:g}" for k, v in sorted((r.get("stress") or {}).items()))
            cells = (f"`{name}`", pol, sensor, intent, "-" if mem is None else f"{mem:g} s", "-" if lim is None else f"{lim:g} s",
                     "default" if veh is None else str(veh), str(r["episodes"]), f"{min(seeds)}–{max(seeds)}",
                     f"{100 * r['success_rate']:.2f} %", f"{100 * r['collision_rate']:.2f} %",
                     f"{100 * r['timeout_rate']:.2f} %", f"{100 * r['offroad_rate']:.2f} %",
                     f"{100 * collision_free_rate(r):.2f} %", _t50(r), _p95(r), "graph" if r.get("graph") else "in-process")
            out.append("| " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)
