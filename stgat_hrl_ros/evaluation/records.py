"""Evaluation records: rates per outcome, the paper's collision-free measure, tables, checked loading,
the committed records of results/ and the field-of-view plot."""
from __future__ import annotations

from typing import Dict, List, Optional, Sequence, Tuple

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
    return 1.0 - float(rec["collision_rate"]) - float(rec.get("fault_rate", 0.0))   # a fault is not collision-free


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


# what an evaluation records of the policy options it was given (drivers.registry.OPTION_POLICIES)
OPTION_FILES = ("planner_weights", "controller_weights", "stgat_weights", "flat_weights")
OPTION_VALUES = ("context", "risk_prediction", "risk_response", "aeb_hold")


def option_values(rec: Dict) -> Dict:
    """{option: value} of the OPTION_VALUES a record's evaluation was given (none: {}), and
    yield_gate "on" where the policy drove with the yield gate (recorded for every policy that has it)."""
    out = {k: rec[k] for k in OPTION_VALUES if rec.get(k) is not None}
    if rec.get("yield_gate"):
        out["yield_gate"] = "on"
    return out


def policy_variant(rec: Dict) -> tuple:
    """(other files given, ["context=mlp", ...]): how a record's policy differs from the packaged one."""
    return (any(rec.get(k) for k in OPTION_FILES),
            [f"{k}={v}" for k, v in option_values(rec).items()])


def format_table(records: List[Dict]) -> str:
    """Plain-text table of evaluation records (one row per record); a '*' after the policy: it
    drove other weight files or policy options than the packaged ones (policy_variant); a number
    after the sensor: a front camera FOV [deg] given to the evaluation (none: 90); memory: track memory [s];
    limit: a time limit given to the evaluation ('-': the scenario's); `no-coll.` is
    collision_free_rate, the paper's definition of success; t50 / p95: median / 95th percentile
    of the successes' sim times."""
    head = (f"{'scenario':<11}{'policy':<18}{'sensor':<9}{'memory':>7}{'limit':>7}{'episodes':>9}"
            f"{'success':>9}{'collision':>10}{'timeout':>9}{'offroad':>9}{'no-coll.':>10}{'t50':>8}{'p95':>8}")
    rows = [head, "-" * len(head)]
    for r in records:
        mem = r.get("memory_s")
        limit = r.get("time_limit_s")
        pol = r["policy"] + ("*" if any(policy_variant(r)) else "")
        sensor = r.get("sensor", "front") + (f"{r['fov_deg']:g}" if r.get("fov_deg") is not None else "")
        rows.append(f"{r['scenario']:<11}{pol:<18}{sensor:<9}"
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
    return check_record(rec, path)


def check_record(rec, path) -> Dict:
    """`rec` if it is an evaluation record whose rates are those of its episodes_detail, else
    ValueError naming `path` (where it came from) and what is wrong."""
    if not isinstance(rec, dict):
        raise ValueError(f"{path}: not an evaluation record (a JSON {type(rec).__name__}, not an object)")
    missing = [k for k in ("scenario", "policy", "episodes", "episodes_detail") if k not in rec]
    if missing:
        raise ValueError(f"{path}: not an evaluation record (missing {', '.join(missing)})")
    try:
        again = summarise(rec["scenario"], rec["policy"], rec.get("seed_start", 0), rec["episodes_detail"])
    except (KeyError, TypeError, AttributeError) as e:
        raise ValueError(f"{path}: episodes_detail is not a list of episodes with an outcome ({e!r})") from None
    for o in OUTCOMES:
        # records from before the `fault` outcome carry no fault_rate (0 then)
        if abs(again[f"{o}_rate"] - float(rec.get(f"{o}_rate", 0.0 if o == "fault" else -1.0))) > 1e-9:
            raise ValueError(f"{path}: {o}_rate {rec.get(f'{o}_rate')} does not match its episodes_detail "
                             f"({again[f'{o}_rate']})")
    if again["episodes"] != rec["episodes"]:
        raise ValueError(f"{path}: episodes {rec['episodes']} but {again['episodes']} in episodes_detail")
    return rec


def is_evaluation_record(rec) -> bool:
    """An episode-outcome record of `stgat-hrl evaluate` / the bridge (not a benchmark or metric file)."""
    return isinstance(rec, dict) and all(k in rec for k in ("scenario", "policy", "episodes_detail", "success_rate"))


def record_weights(rec: Dict) -> str:
    """Which weight files a record's learned policy drove: the folder of weights/ its planner (or
    flat policy) came from (`weights/`, `weights/surround/`, `weights/mapless/`), `retrained` for
    files given on the command line, `-` for a rule-based policy. Records without a `weights` field
    predate the per-rig lookup: every learned policy then drove the front camera's files."""
    from pathlib import PurePosixPath

    from ..config import HIERARCHICAL

    if any(rec.get(k) for k in ("planner_weights", "flat_weights")):
        return "retrained"
    if rec["policy"] not in HIERARCHICAL + ("flat-sac",):
        return "-"
    w = rec.get("weights") or {}
    part = w.get("planner") or w.get("flat")
    if not part:
        return "weights/"
    parent = str(PurePosixPath(part["path"]).parent)
    return "weights/" if parent == "." else ("weights/" + parent + "/" if not parent.startswith("/") else "retrained")


def _control_cells(control) -> Tuple[str, str]:
    """The two control cells of a fault campaign's row (`stgat-hrl bench faults-control`), "-" without."""
    if not control:
        return "-", "-"
    c = control["summary"]

    def flips(pairs: Dict[str, int]) -> str:
        ok = sum(n for k, n in pairs.items() if k.startswith("success ->"))
        return f"{pairs.get('success -> collision', 0)} of {ok}, {pairs.get('collision -> success', 0)}"

    return flips(c["graph_without_to_with"]), flips(c["inprocess_to_graph_without"])


def format_faults(named: Sequence[Tuple[str, Dict]]) -> List[str]:
    """The fault-injection table (`stgat-hrl bench faults` records, ros/faults.py): one row per record,
    read from its summary and per-fault rows. named: (file name, record) pairs."""
    cols = ("record", "scenario", "policy", "faults (per node)", "episodes", "braking at the vehicle, stage faults "
            "(sim, max)", "take-over gap (sim, max)", "speed rise (max)", "no braking seen", "success → collision",
            "collision → success", "against the fault-free graph: success → collision, collision → success",
            "fault-free graph against in-process: success → collision, collision → success", "records complete",
            "bridge killed: launcher exit, nodes left")
    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for name, r in named:
        s = r.get("summary") or {}
        need = ("faults_per_node", "stage_faults_brake_sim_s_max", "outcome_without_to_with", "takeover_gap_sim_s_max")
        missing = [k for k in need if k not in s]
        if missing:
            raise ValueError(f"{name}: not a fault-campaign record of this bench (summary lacks {', '.join(missing)})")
        per_node = sorted(set(s["faults_per_node"].values()))
        pairs = s["outcome_without_to_with"]
        ok_without = sum(n for k, n in pairs.items() if k.startswith("success ->"))
        complete = all(sh.get("record_has_every_ended_episode") for sh in r.get("shards", []))
        kills = r.get("bridge_kills") or []
        kill = ", ".join(f"{k['launcher_rc']} after {k['launcher_ended_after_s']:g} s, {len(k['nodes_left_running'])}"
                         for k in kills) or "-"
        cells = (f"`{name}`", r["scenario"], r["policy"], f"{s['faults']} ({'/'.join(map(str, per_node))})",
                 str(s["episodes_with_faults"]), f"{s['stage_faults_brake_sim_s_max']:g} s",
                 f"{s['takeover_gap_sim_s_max']:g} s", f"{s['speed_rise_max']:g} m/s",
                 f"{s['stage_faults_no_brake_seen']} ({s['stage_faults_ended_before_braking_due']} ended first)",
                 f"{pairs.get('success -> collision', 0)} of {ok_without}", str(pairs.get("collision -> success", 0)),
                 *_control_cells(r.get("control")), "yes" if complete else "no", kill)
        out.append("| " + " | ".join(cells) + " |")
    return out


def format_markdown(named: List[Tuple[str, Dict]], validations: Sequence[Tuple[str, Dict]] = (),
                    faults: Sequence[Tuple[str, Dict]] = (), stalled: Sequence[Tuple[str, Dict]] = (),
                    sweeps: Sequence[Tuple[str, Dict]] = (), spread: Sequence[Tuple[str, Dict]] = ()) -> str:
    """docs/RESULTS.md: every evaluation record, a table per scenario, generated (never edited by
    hand) from the records' episodes, then the validation records (model selection), the fault
    campaigns, the stalled-car records, the stress-sweep records and the training seeds' spread if
    given. named / validations / faults / stalled / sweeps / spread: (file name, record) pairs."""
    out = ["# Results", "",
           "Generated from the committed records by `stgat-hrl table --markdown docs/RESULTS.md` (a test checks",
           "that this file is current). Rates are recomputed from each record's episodes. **success**: the route",
           "completed without collision or leaving the road within the limit; **collision-free**: the paper's",
           "measure (1 − collision rate); t50 / p95: median / 95th percentile of the successes' sim times.",
           "Test seeds start at 100000; `graph` = run through the ROS 2 node graph, else in-process. intent: what",
           "the other vehicles' turn field carried (`signal`: their indicators, the default; `oracle`: their true",
           "route turn), followed by any stress.", ""]
    cols = ("record", "policy", "sensor", "weights", "intent", "memory", "limit", "vehicles", "episodes", "seeds", "success",
            "collision", "timeout", "offroad", "collision-free", "t50", "p95", "run")
    for scen in sorted({r["scenario"] for _, r in named}, key=lambda x: (x != "roundabout", x)):
        rows = [(n, r) for n, r in named if r["scenario"] == scen]
        rows.sort(key=lambda nr: (nr[1]["policy"], nr[1].get("sensor", "front"), float(nr[1].get("fov_deg") or 0),
                                  float(nr[1].get("time_limit_s") or 0), nr[0]))
        out += [f"## {scen}", "", "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
        for name, r in rows:
            seeds = [d["seed"] for d in r["episodes_detail"]]
            sensor = r.get("sensor", "front") + (f" {r['fov_deg']:g}°" if r.get("fov_deg") is not None else "")
            files, opts = policy_variant(r)
            pol = r["policy"] + (" (retrained files)" if files else "") + (f" ({', '.join(opts)})" if opts else "")
            mem, lim, veh = r.get("memory_s"), r.get("time_limit_s"), r.get("vehicles")
            intent = r.get("intent", "signal") + "".join(f", {k}={v:g}" for k, v in sorted((r.get("stress") or {}).items()))
            cells = (f"`{name}`", pol, sensor, record_weights(r), intent, "-" if mem is None else f"{mem:g} s", "-" if lim is None else f"{lim:g} s",
                     "default" if veh is None else str(veh), str(r["episodes"]), f"{min(seeds)}–{max(seeds)}",
                     f"{100 * r['success_rate']:.2f} %", f"{100 * r['collision_rate']:.2f} %",
                     f"{100 * r['timeout_rate']:.2f} %", f"{100 * r['offroad_rate']:.2f} %",
                     f"{100 * collision_free_rate(r):.2f} %", _t50(r), _p95(r), "graph" if r.get("graph") else "in-process")
            out.append("| " + " | ".join(cells) + " |")
        out.append("")
    if validations:
        from .validation import format_rows

        out += ["## Validation (model selection)", "",
                "Candidates of one policy on the same validation seeds (50000 and up, never test seeds), rates",
                "with binomial standard errors; the selected one is the shipped one (`stgat-hrl validate`).", ""]
        for name, v in validations:
            opts = {k: x for k, x in (v.get("options") or {}).items() if k != "sensor" or x != "front"}
            cond = "".join(f", {k} {x}" for k, x in sorted(opts.items()))
            out += [f"### `{name}`: {v['policy']}, {v['episodes_per_scenario']} episodes per scenario from seed "
                    f"{v['seed_start']}{cond}", "", format_rows(v), ""]
    if faults:
        out += ["## Fault injection (`stgat-hrl bench faults`, results/faults/)", "",
                "Nodes killed or frozen one at a time in real-time graphs (ros/README.md, Fault injection). Braking:",
                "sim time from the fault to the first braking frame at the vehicle, stage nodes' faults (a frozen bridge",
                "stops time itself); speed rise: peak ego speed while the fault lasts minus the speed at the fault; the",
                "outcome pairs compare each seed's episode with faults against the same seed in-process without, episodes",
                "started while the graph was still recovering left out; the real-time graph is not deterministic, so",
                "where a control was run (`stgat-hrl bench faults-control`) the same seeds driven again through it without",
                "faults give the pairs the faults account for, beside the fault-free graph's own against in-process.", ""]
        out += format_faults(faults) + [""]
    if stalled:
        out += ["## A stalled car on the entry arm (`--stress stalled`, results/stress/pass/)", "",
                "A broken-down car in the ego's entry lane in a share of the episodes (sim/stress.py), the blocked-lane",
                "pass (core/planning/blocked.py) on and off on the same seeds. Per episode with a stalled car: passed",
                "(got by without standing behind it), waited (stood behind it, then got by), deadlock (timeout behind",
                "it), collision (with the episode's end before getting by), other.", ""]
        out += format_stalled(stalled) + [""]
    if sweeps:
        out += [f"## Stress suite on the test seeds (`stgat-hrl stress-sweep`, results/{SWEEP_FOLDER}/)", "",
                "Each stress at its levels, every policy on the same seeds (results/stress/README.md has the levels'",
                "meaning and the commands). Cells: success / collision / timeout [%]; for `stalled`, the episodes with",
                "a stalled car by result ([passed, waited, deadlock, collision, other / placed]). lost: points of",
                "success the level costs against no stress (negative: a gain), with the episodes behind it on the",
                "same seeds (won / lost: successes only with / only without the stress) and the exact sign test's p",
                "(a loss with a large p is a reshuffle of which episodes fail, not evidence of one). goal: the risk-constrained series",
                "loses at most half of `classical`'s points (nothing where classical loses nothing) and, at the",
                "lower level of each stress, keeps at least 95 % success.", ""]
        out += format_sweeps(sweeps)
    if spread:
        out += [f"## Spread over training seeds (results/{SPREAD_FOLDER}/)", "",
                "The final weights of every training seed of a recipe (results/training/), each evaluated once on",
                "the same test seeds; the shipped files were chosen on validation seeds before (validation tables",
                "above), never on these.", ""]
        out += format_spread(spread) + [""]
    return "\n".join(out)


def _committed(results_dir: str, folder: str, keep) -> List[Tuple[str, Dict]]:
    """(file name, record) of every JSON record under results_dir/folder that keep(record) accepts, sorted."""
    import json
    from pathlib import Path

    recs = [(p.name, json.loads(p.read_text())) for p in sorted(Path(results_dir, folder).glob("*.json"))]
    return [(n, r) for n, r in recs if keep(r)]


def committed_validations(results_dir: str = "results") -> List[Tuple[str, Dict]]:
    """(file name, record) of every validation record under results_dir/validation, sorted."""
    return _committed(results_dir, "validation", lambda r: r.get("protocol") == "validation")


def committed_stalled(results_dir: str = "results") -> List[Tuple[str, Dict]]:
    """(file name, record) of every evaluation record under results_dir/stress/pass (a stalled car,
    the blocked-lane pass on and off), sorted."""
    return _committed(results_dir, "stress/pass", lambda r: "stalled_counts" in r)


def format_stalled(named: Sequence[Tuple[str, Dict]]) -> List[str]:
    """Markdown rows of stalled-car records: outcomes overall and per stalled-car result."""
    from ..sim.stress import STALL_RESULTS

    cols = ("record", "scenario", "policy", "sensor", "pass", "episodes", "seeds", "success", "collision", "timeout",
            "with a stalled car") + STALL_RESULTS
    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for name, r in named:
        seeds = [d["seed"] for d in r["episodes_detail"]]
        c = r["stalled_counts"]
        cells = (f"`{name}`", r["scenario"], r["policy"], r.get("sensor", "front"),
                 {True: "on", False: "off"}.get(r.get("pass_blocked"), "-"), str(r["episodes"]),
                 f"{min(seeds)}–{max(seeds)}", f"{100 * r['success_rate']:.2f} %", f"{100 * r['collision_rate']:.2f} %",
                 f"{100 * r['timeout_rate']:.2f} %", str(c["placed"])) + tuple(str(c[k]) for k in STALL_RESULTS)
        out.append("| " + " | ".join(cells) + " |")
    return out


SPREAD_FOLDER = "spread"      # each training seed's final weights of a recipe, on the test seeds


def committed_spread(results_dir: str = "results") -> List[Tuple[str, Dict]]:
    """(file name, record) of every evaluation record under results_dir/SPREAD_FOLDER, sorted."""
    return _committed(results_dir, SPREAD_FOLDER, is_evaluation_record)


def training_run(rec: Dict) -> Tuple[str, Optional[int]]:
    """(recipe, training seed) of the retrained weights a record drove (evaluate --planner-weights,
    else --controller-weights, --flat-weights): the folder holding the file, named <recipe>_s<seed>;
    seed None when the name has none."""
    import re
    from pathlib import PurePath

    for stage in ("planner", "controller", "flat"):
        path = (rec.get(f"{stage}_weights") or {}).get("path")
        if path:
            run = PurePath(path).parent.name
            m = re.fullmatch(r"(.+)_s(\d+)", run)
            return (m.group(1), int(m.group(2))) if m else (run, None)
    raise ValueError(f"a {rec.get('policy')} record of {rec.get('scenario')} drove no retrained weights")


def _collision_free_share(rec: Dict) -> float:
    """[%] the paper's measure (collision_free_rate), recomputed from the record's episodes."""
    return 100.0 * collision_free_rate(summarise("", "", 0, rec["episodes_detail"]))


def format_spread(named: Sequence[Tuple[str, Dict]]) -> List[str]:
    """Markdown table of the training seeds of each recipe on the same test seeds: success and
    collision-free [%] per scenario and seed, then each recipe's mean and sample standard deviation
    over its seeds (the spread between runs of one recipe)."""
    runs: Dict[Tuple[str, int], Dict[str, Dict]] = {}
    for name, r in named:
        runs.setdefault(training_run(r), {})[r["scenario"]] = r
    scens = sorted({r["scenario"] for _, r in named}, key=lambda x: (x != "roundabout", x))
    cols = ("recipe", "training seed") + tuple(f"{s} {m}" for s in scens for m in ("success", "collision-free", "t50"))
    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for recipe in sorted({k[0] for k in runs}):
        keys = sorted((k for k in runs if k[0] == recipe), key=lambda k: (k[1] is None, k[1]))
        for k in keys:
            cells = [recipe, "-" if k[1] is None else str(k[1])]
            for s in scens:
                r = runs[k].get(s)
                cells += ["…"] * 3 if r is None else [f"{_outcome_shares(r)['success']:.2f} %",
                                                      f"{_collision_free_share(r):.2f} %", _t50(r)]
            out.append("| " + " | ".join(cells) + " |")
        cells = [f"**{recipe}**", f"mean ± sd of {len(keys)}"]
        for s in scens:
            got = [runs[k][s] for k in keys if s in runs[k]]
            for f in (lambda r: _outcome_shares(r)["success"], _collision_free_share):
                v = np.array([f(r) for r in got])
                cells.append("…" if len(v) < 2 else f"{v.mean():.2f} ± {v.std(ddof=1):.2f} %")
            cells.append("")
        out.append("| " + " | ".join(cells) + " |")
    return out


SWEEP_FOLDER = "stress/test300"        # the stress suite on the test seeds (stgat-hrl stress-sweep records)


def committed_sweeps(results_dir: str = "results") -> List[Tuple[str, Dict]]:
    """(file name, record) of every stress-sweep record under results_dir/SWEEP_FOLDER, sorted."""
    return _committed(results_dir, SWEEP_FOLDER, lambda r: r.get("kind") == "stress-sweep")


def _outcome_shares(rec: Dict) -> Dict[str, float]:
    """[%] per outcome, recomputed from the record's episodes."""
    again = summarise("", "", 0, rec["episodes_detail"])
    return {o: 100.0 * again[f"{o}_rate"] for o in OUTCOMES}


def _weights_key(rec: Dict) -> str:
    import json

    w = rec.get("weights") or {}
    return json.dumps({k: (v or {}).get("sha256") for k, v in sorted(w.items())})


def _options_key(rec: Dict) -> str:
    import json

    return json.dumps(option_values(rec), sort_keys=True)


def format_sweeps(named: Sequence[Tuple[str, Dict]]) -> List[str]:
    """Markdown tables of stress-sweep records, a table per scenario: success / collision / timeout [%]
    per series at every level (level 0 once, as "none"), the points of success each level costs
    `classical` and the risk-constrained series, and the suite's goal (that series loses at most half
    of classical's points, and keeps >= 95 % success at the lower level of each stress)."""
    import json

    from ..sim.stress import STALL_RESULTS
    from .validation import sign_test_p

    out = []
    for scen in sorted({r["scenario"] for _, r in named}, key=lambda x: (x != "roundabout", x)):
        recs = [(n, r) for n, r in named if r["scenario"] == scen]
        series = list(dict.fromkeys(p for _, r in recs for p in r["policies"]))
        resp = next((p for p in series if p.endswith("+response")), None)
        goal = resp is not None and "classical" in series
        base, files, made = {}, {}, {}
        for n, r in recs:
            for key, run in r["records"].items():
                pol, _, lv = key.rpartition("@")
                if float(lv) == 0.0:
                    base.setdefault(pol, run)
                files.setdefault(pol, {}).setdefault(_weights_key(run), n)
                made.setdefault(pol, {}).setdefault(_options_key(run), n)
        # a sweep resumed after the shipped files changed, or a series whose options changed and was
        # rerun in some cells only: its levels would not compare
        for what, keyed in (("drove different weights", files), ("ran with different options", made)):
            mixed = {p: sorted(f.values()) for p, f in keyed.items() if len(f) > 1}
            if mixed:
                raise ValueError(f"{scen}: a series {what} in different records: {mixed}")
        cols = ("stress", "level") + tuple(series) + (("classical lost", f"{resp} lost", "goal") if goal else ())
        incomplete = [n for n, r in recs if not r.get("complete", True)]
        episodes = sorted({r["episodes"] for _, r in recs})
        seeds = sorted({r["seed_start"] for _, r in recs})
        out += [f"### {scen}: {'/'.join(map(str, episodes))} episodes per cell from seed "
                f"{'/'.join(map(str, seeds))}", ""]
        options = {p: next(iter(made[p])) for p in series if p in made and next(iter(made[p])) != "{}"}
        if options:
            out += ["Series options: " + "; ".join(f"`{p}` " + ", ".join(f"{k}={v}" for k, v in
                                                                         json.loads(o).items())
                                                   for p, o in options.items()) + ".", ""]
        if incomplete:
            out += ["Not complete yet (cells left `…`; `stress-sweep --resume` runs what is missing): " +
                    ", ".join(f"`{n}`" for n in incomplete) + ".", ""]
        out += ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]

        def cell(run):
            if run is None:
                return "…"
            sh = _outcome_shares(run)
            txt = f"{sh['success']:.1f} / {sh['collision']:.1f} / {sh['timeout']:.1f}"
            st = run.get("stalled_counts")
            return txt + (" [" + " ".join(f"{st[k]}{k[0]}" for k in STALL_RESULTS) + f" /{st['placed']}]" if st else "")

        def lost(pol, run):
            if run is None or pol not in base:
                return None
            return _outcome_shares(base[pol])["success"] - _outcome_shares(run)["success"]

        def lost_cell(pol, run, points):
            """The points lost, and the paired episodes behind them: successes gained and lost against
            no stress on the same seeds, with the sign test's p (a small p: not a reshuffle)."""
            if points is None:
                return "…"
            ok0 = {e["seed"]: e["outcome"] == "success" for e in base[pol]["episodes_detail"]}
            ok1 = {e["seed"]: e["outcome"] == "success" for e in run["episodes_detail"]}
            won = sum(ok1[k] and not ok0[k] for k in ok1 if k in ok0)
            gone = sum(ok0[k] and not ok1[k] for k in ok1 if k in ok0)
            return f"{points:+.1f} ({won}/{gone}, p {sign_test_p(won, gone):.2f})"

        out.append("| " + " | ".join(("none", "0") + tuple(cell(base.get(p)) for p in series)
                                     + (("", "", "") if goal else ())) + " |")
        for name, r in sorted(recs, key=lambda nr: nr[1]["stress"]):
            levels = [lv for lv in r["levels"] if lv != 0]
            for i, lv in enumerate(levels):
                runs = {p: r["records"].get(f"{p}@{lv:g}") for p in series}
                cells = (r["stress"], f"{lv:g}") + tuple(cell(runs[p]) for p in series)
                if goal:
                    c, g = lost("classical", runs["classical"]), lost(resp, runs[resp])
                    if c is None or g is None:
                        verdict = "…"
                    else:
                        ok = g <= max(0.0, 0.5 * c) + 1e-9
                        if i == 0:      # the lower level: also >= 95 % success
                            ok = ok and _outcome_shares(runs[resp])["success"] >= 95.0 - 1e-9
                        verdict = "met" if ok else "not met"
                    cells += (lost_cell("classical", runs["classical"], c), lost_cell(resp, runs[resp], g), verdict)
                out.append("| " + " | ".join(cells) + " |")
        out.append("")
    return out


def committed_faults(results_dir: str = "results") -> List[Tuple[str, Dict]]:
    """(file name, record) of every fault-campaign record under results_dir/faults, sorted."""
    return _committed(results_dir, "faults", lambda r: r.get("benchmark") == "faults")


def committed_records(results_dir: str = "results") -> list:
    """Every evaluation record (evaluation.records.is_evaluation_record) under results_dir, sorted."""
    import json
    from pathlib import Path

    from ..evaluation.records import is_evaluation_record

    paths = sorted(Path(results_dir).glob("*.json"))
    out = [str(p) for p in paths if is_evaluation_record(json.loads(p.read_text()))]
    if not out:
        raise OSError(f"no evaluation records in {results_dir}/")
    return out


def record_fov_deg(rec) -> float:
    """[deg] horizontal field of view a record's driver saw through: 360 for surround, the given
    front-camera FOV, else the default front camera's."""
    from ..core.perception.sensor import FRONT_FOV_DEG

    if rec.get("sensor", "front") == "surround":
        return 360.0
    return float(rec.get("fov_deg") or FRONT_FOV_DEG)


def plot_fov(recs, path: str) -> None:
    """Success (solid) and collision-free (dashed) rate [%] against the field of view [deg], one
    colour per (scenario, policy, time limit); written atomically as PNG."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..core.files import atomic_write_bytes

    groups = {}
    for r in recs:
        limit = r.get("time_limit_s")
        key = f"{r['policy']} {r['scenario']}, " + (f"{limit:g} s limit" if limit else "scenario's limit")
        groups.setdefault(key, []).append((record_fov_deg(r), 100 * r["success_rate"], 100 * collision_free_rate(r)))
    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    for i, (key, pts) in enumerate(sorted(groups.items())):
        fov, succ, ncoll = zip(*sorted(pts))
        c = f"C{i}"
        ax.plot(fov, succ, "o-", color=c, label=f"{key}: success")
        ax.plot(fov, ncoll, "x--", color=c, alpha=0.6, label=f"{key}: collision-free")
    ax.set_xlabel("horizontal field of view [deg] (360 = surround)")
    ax.set_ylabel("rate over the episodes [%]")
    ax.set_xticks(sorted({p[0] for pts in groups.values() for p in pts}))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


# the record's graph counters a resumed bridge continues from, by the Diagnostics counter they come from
RESUMED_COUNTERS = {"sync_timeouts": "sync_timeouts", "late_commands": "late_commands",
                    "rejected_commands": "rejected_total", "takeovers": "takeovers",
                    "takeover_frames": "takeover_frames", "faults": "faults", "tick_overruns": "tick_overruns"}


def resumed_graph_run(path: str, run_id: str, **same) -> tuple:
    """The finished part of an incomplete graph record (sim_bridge_node's) to continue: (episode details, command
    digests per seed, graph.episodes, {Diagnostics counter: value}, the run-clock stamp [ns] of the
    next episode's t = 0). ValueError naming what is wrong unless `path` is an incomplete record of
    run `run_id` with the values `same` gives (scenario, policy, seed_start, episodes_planned)."""
    import json

    if not run_id:
        raise ValueError("resume needs the run's run_id")
    try:
        with open(path) as fh:
            rec = json.load(fh)
    except (OSError, ValueError) as e:
        raise ValueError(f"no record to resume at {path!r} ({e})") from None
    g = rec.get("graph", {}) if isinstance(rec, dict) else {}
    if g.get("run_id") != run_id:
        raise ValueError(f"{path} is the record of another run ({g.get('run_id')!r}, not {run_id!r})")
    if not rec.get("incomplete"):
        raise ValueError(f"{path} is a complete record: nothing to resume")
    other = {k: (rec.get(k), v) for k, v in same.items() if rec.get(k) != v}
    if other:
        raise ValueError(f"{path} is of another run: " +
                         ", ".join(f"{k} {was!r} (now {now!r})" for k, (was, now) in other.items()))
    if not isinstance(g.get("run_clock_next_ns"), int):
        raise ValueError(f"{path} has no run clock to go on from (graph.run_clock_next_ns)")
    counters = {c: int(g.get(k, 0)) for k, c in RESUMED_COUNTERS.items()}
    return (list(rec["episodes_detail"]), dict(g.get("command_sha256", {})), list(g.get("episodes", [])), counters,
            int(g["run_clock_next_ns"]))
