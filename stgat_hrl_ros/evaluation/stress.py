"""The stress suite: named, seeded, parameterised stresses (`stgat-hrl evaluate --stress NAME[=LEVEL]`),
the sweep of one stress over its levels (`stgat-hrl stress-sweep`) and the background-traffic
collision check under a stress (`stgat-hrl traffic --stress`).

Traffic stresses (sim/stress.py): violators, hard_brake, stalled, speeders. Sensing stresses
(core/perception/stress.py, on the detections every driver sees): noise, misses, latency,
occlusion. Level 0 of any stress is the unstressed episode exactly (own random streams), so the
level-0 point of a sweep is the plain evaluation.
"""
from __future__ import annotations

import sys
from typing import Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple

from ..config import BRIDGE_NODE, PERCEPTION_NODE
from ..core.perception.stress import SENSING_STRESSES, SensingStress
from ..sim.stress import STALL_RESULTS, TRAFFIC_STRESSES, check_traffic_levels

STRESSES = TRAFFIC_STRESSES + SENSING_STRESSES
# the level a bare `--stress NAME` means
DEFAULT_LEVELS = {"violators": 0.1, "hard_brake": 1.0, "stalled": 1.0, "speeders": 0.2,
                  "noise": 0.5, "misses": 0.1, "latency": 2, "occlusion": 1}
OUTCOME_RATES = ("success_rate", "collision_rate", "timeout_rate", "offroad_rate")
# the node of the graph that runs each kind of stress (its `stress` parameter): the bridge's
# simulator the traffic ones, perception_node's PerceptionStage the sensing ones
STRESS_NODES = {"traffic": (BRIDGE_NODE, TRAFFIC_STRESSES), "sensing": (PERCEPTION_NODE, SENSING_STRESSES)}


def check_stress(levels: Mapping[str, float]) -> Dict[str, float]:
    """{name: level} checked against each stress's range (ValueError); latency and occlusion as ints."""
    levels = dict(levels)
    unknown = sorted(set(levels) - set(STRESSES))
    if unknown:
        raise ValueError(f"unknown stress {', '.join(unknown)}; known: {', '.join(STRESSES)}")
    out = check_traffic_levels({k: v for k, v in levels.items() if k in TRAFFIC_STRESSES})
    SensingStress.from_levels(levels)              # raises on a bad sensing level
    for k in SENSING_STRESSES:
        if k in levels:
            out[k] = int(levels[k]) if k in ("latency", "occlusion") else float(levels[k])
    return {k: out[k] for k in STRESSES if k in out}


def stress_name(levels: Mapping[str, float]) -> str:
    """{name: level} as one label: "violators=0.1,noise=0.3", "none" for plain traffic."""
    return ",".join(f"{k}={v:g}" for k, v in levels.items()) or "none"


def parse_stress(items: Optional[Iterable[str]]) -> Dict[str, float]:
    """["violators=0.1", "occlusion", ...] -> {name: level}, checked; a bare NAME is DEFAULT_LEVELS[NAME]."""
    levels: Dict[str, float] = {}
    for item in items or ():
        name, sep, value = str(item).partition("=")
        name = name.strip()
        if name not in STRESSES:
            raise ValueError(f"unknown stress {name!r}; known: {', '.join(STRESSES)}")
        if name in levels:
            raise ValueError(f"stress {name} given twice")
        try:
            levels[name] = float(value) if sep else DEFAULT_LEVELS[name]
        except ValueError:
            raise ValueError(f"stress {item!r}: the level must be a number") from None
    return check_stress(levels)


def split_stress(levels: Optional[Mapping[str, float]]) -> Tuple[Dict[str, float], Optional[SensingStress]]:
    """The traffic part ({name: level} for sim.make_env) and the sensing part (for make_driver)."""
    levels = check_stress(levels or {})
    return ({k: v for k, v in levels.items() if k in TRAFFIC_STRESSES}, SensingStress.from_levels(levels))


def stress_record(levels: Mapping[str, float], details: Sequence[Dict]) -> Dict:
    """What a record says of its stresses (in-process and the graph's bridge alike): `stress`
    {name: level}, checked, and with `stalled` the stalled-car results counted (`stalled_counts`)."""
    out: Dict = {"stress": check_stress(levels)}
    if "stalled" in out["stress"]:
        out["stalled_counts"] = stall_counts(details)
    return out


def node_stress(spec: str, kind: str) -> Dict[str, float]:
    """A node's `stress` parameter, "NAME=LEVEL,NAME=LEVEL" ('' = none), as {name: level}, checked:
    kind "traffic" (sim_bridge_node: its simulator runs them) or "sensing" (perception_node:
    PerceptionStage runs them); a stress of the other kind is refused naming the node it belongs to."""
    levels = parse_stress([x for x in str(spec).split(",") if x.strip()])
    mine = STRESS_NODES[kind][1]
    other = [k for k in levels if k not in mine]
    if other:
        owner = next(node for k, (node, _) in STRESS_NODES.items() if k != kind)
        raise ValueError(f"{', '.join(other)}: not a {kind} stress, {owner}'s `stress` runs it")
    return levels


def stress_by_node(levels: Mapping[str, float]) -> Dict[str, Dict[str, float]]:
    """{name: level}, checked, split between the nodes that run them (STRESS_NODES): {node: {name:
    level}}, a node with none left out."""
    levels = check_stress(levels)
    parts = {node: {k: v for k, v in levels.items() if k in names} for node, names in STRESS_NODES.values()}
    return {node: part for node, part in parts.items() if part}


def stress_param(levels: Mapping[str, float]) -> str:
    """{name: level} as a node's `stress` parameter (levels exact: repr)."""
    return ",".join(f"{k}={v!r}" for k, v in levels.items())


def stall_counts(details: Sequence[Dict]) -> Dict[str, int]:
    """Per-episode stalled-car results (episodes_detail[i]["stress"]["stalled"]) counted: placed and
    each of sim.stress.STALL_RESULTS."""
    res = [(d.get("stress") or {}).get("stalled") for d in details]
    out = {"placed": sum(r is not None for r in res)}
    out.update({k: sum(r == k for r in res) for k in STALL_RESULTS})
    return out


# ---------------------------------------------------------------------------------- sweep
RESPONSE_SUFFIX = "+response"      # a sweep series: a hierarchical policy with the risk-constrained response on


def sweep_series() -> Tuple[str, ...]:
    """The series a sweep can plot: every policy, and each hierarchical one with the response (core.anomaly)."""
    from ..config import HIERARCHICAL, POLICIES

    return tuple(POLICIES) + tuple(p + RESPONSE_SUFFIX for p in HIERARCHICAL)


def series_policy(series: str) -> Tuple[str, Dict]:
    """A sweep series -> (policy, its options): "gat-hrl+response" -> ("gat-hrl", {"risk_response": True})."""
    if series not in sweep_series():
        raise ValueError(f"unknown series {series!r}; known: {', '.join(sweep_series())}")
    if series.endswith(RESPONSE_SUFFIX):
        return series[:-len(RESPONSE_SUFFIX)], {"risk_response": True}
    return series, {}


def sweep(scenario: str, policies: Sequence[str], stress: str, levels: Sequence[float], episodes: int,
          seed_start: int, workers: int = 1, progress: bool = True, baseline: Optional[Dict] = None,
          resume: Optional[Dict] = None, on_record: Optional[Callable[[Dict], None]] = None,
          **evaluate_kw) -> Dict:
    """Every policy at every level of one stress (evaluation.runner.evaluate, the same seeds at every
    level): the stress-sweep record, a row of outcome rates per (policy, level) and the full
    evaluation records. policies: sweep series (sweep_series: a policy, or "<hierarchical policy>+response").
    baseline: another sweep record whose level-0 records (same scenario, episodes, seeds and evaluation
    conditions) are reused instead of running level 0 again (level 0 = no stress exactly).
    resume: an earlier record of this sweep (same scenario, stress, episodes, seeds and evaluation
    conditions, complete or not): its (series, level) records are kept and only the others run.
    A baseline's or resumed record is kept only if it was made with the policy and the option
    values (records.option_values) the series has now; one made otherwise (e.g. before a series'
    options changed) is run again, and said so on stderr.
    on_record: called with the record so far (``complete`` False) after each evaluation, e.g. to
    write it as a checkpoint."""
    from .runner import EvaluationInputError, evaluate

    try:        # what the sweep was given, checked before its first episode
        if stress not in STRESSES:
            raise ValueError(f"unknown stress {stress!r}; known: {', '.join(STRESSES)}")
        levels = [check_stress({stress: x})[stress] for x in levels]
        named = {policy: series_policy(policy) for policy in policies}   # (policy, options) of each series
        made_with = {policy: (name, recorded_options(name, options)) for policy, (name, options) in named.items()}
        conditions = {k: evaluate_kw[k] for k in sorted(evaluate_kw)}
        reuse = _level0_records(baseline, scenario, episodes, seed_start, conditions) if baseline else {}
        done = _resumable_records(resume, scenario, stress, episodes, seed_start, conditions) if resume else {}
    except ValueError as e:
        raise EvaluationInputError(str(e)) from e
    rec = {"kind": "stress-sweep", "scenario": scenario, "stress": stress, "levels": levels,
           "policies": list(policies), "episodes": episodes, "seed_start": seed_start, "conditions": conditions,
           "complete": False, "rows": [], "records": {}}
    for policy in policies:
        name, options = named[policy]
        for level in levels:
            key = f"{policy}@{level:g}"
            run = done.get(key)
            if run is not None and _made_with(run) != made_with[policy]:
                print(f"stress-sweep: {key}: the resumed record was made with {_describe(run)}, the series is "
                      f"{_describe_made(*made_with[policy])} now: run again", file=sys.stderr)
                run = None
            if run is None and level == 0 and policy in reuse:
                if _made_with(reuse[policy]) == made_with[policy]:
                    run = dict(reuse[policy], stress={stress: level}, level0_from=baseline["stress"])   # the same run
                else:
                    print(f"stress-sweep: {key}: the baseline's record was made with {_describe(reuse[policy])}, "
                          f"the series is {_describe_made(*made_with[policy])} now: run here", file=sys.stderr)
            fresh = run is None
            if fresh:
                run = evaluate(scenario, name, episodes, seed_start, workers=workers, progress=progress,
                               stress={stress: level}, **options, **evaluate_kw)
            rec["records"][key] = run
            rec["rows"].append(sweep_row(run, policy, level))
            if fresh and on_record is not None:
                on_record(rec)
    rec["complete"] = True
    return rec


def sweep_row(rec: Dict, policy: str, level: float) -> Dict:
    row = {"policy": policy, "level": level, "episodes": rec["episodes"]}
    row.update({k: rec[k] for k in OUTCOME_RATES})
    if "stalled_counts" in rec:
        row["stalled_counts"] = rec["stalled_counts"]
    return row


def recorded_options(policy: str, options: Mapping) -> Dict:
    """The option values (records.OPTION_VALUES) an evaluation of `policy` with `options` records:
    the options as drivers.registry.check_options resolves them (ValueError if they do not apply)."""
    from ..drivers.registry import check_options
    from .records import OPTION_VALUES

    given = check_options(policy, **options)
    return {k: given[k] for k in OPTION_VALUES if k in given}


def _made_with(rec: Dict) -> Tuple[str, Dict]:
    from .records import option_values

    return rec.get("policy"), option_values(rec)


def _describe_made(policy: str, values: Mapping) -> str:
    return " ".join([str(policy)] + [f"{k}={v}" for k, v in values.items()])


def _describe(rec: Dict) -> str:
    return _describe_made(*_made_with(rec))


def _level0_records(baseline: Dict, scenario: str, episodes: int, seed_start: int,
                    conditions: Dict) -> Dict[str, Dict]:
    _check_same_sweep(baseline, "the baseline sweep", scenario=scenario, episodes=episodes, seed_start=seed_start,
                      conditions=conditions)
    out = {}
    for key, rec in baseline["records"].items():
        policy, _, level = key.rpartition("@")
        if float(level) == 0.0:
            out[policy] = rec
    return out


def _resumable_records(resume: Dict, scenario: str, stress: str, episodes: int, seed_start: int,
                       conditions: Dict) -> Dict[str, Dict]:
    _check_same_sweep(resume, "the record to resume", scenario=scenario, stress=stress, episodes=episodes,
                      seed_start=seed_start, conditions=conditions)
    return dict(resume["records"])


def _check_same_sweep(record: Dict, role: str, **expected) -> None:
    """A sweep record whose evaluations are kept must be of the same kind, scenario, episodes, seeds and
    evaluation conditions (and stress, where given) as the sweep that keeps them."""
    expected = dict(kind="stress-sweep", **expected)
    other = {k: (record.get(k), v) for k, v in expected.items() if record.get(k) != v}
    if other:
        raise ValueError(f"{role} is of another sweep: " +
                         ", ".join(f"{k} {was!r} (now {now!r})" for k, (was, now) in other.items()))


def format_sweep(recs: Sequence[Dict]) -> str:
    """Plain-text table of sweep records: a row per (scenario, stress, level, policy)."""
    head = f"{'scenario':<11}{'stress':<11}{'level':>7}  {'policy':<11}{'eps':>5}{'success':>9}{'collision':>10}" \
           f"{'timeout':>9}{'offroad':>9}  stalled (passed/waited/deadlock/collision/other of placed)"
    lines = [head, "-" * len(head)]
    for s in recs:
        for r in sorted(s["rows"], key=lambda r: (r["level"], r["policy"])):
            st = r.get("stalled_counts")
            stall = "" if not st else "/".join(str(st[k]) for k in STALL_RESULTS) + f" of {st['placed']}"
            lines.append(f"{s['scenario']:<11}{s['stress']:<11}{r['level']:>7g}  {r['policy']:<11}{r['episodes']:>5}"
                         + "".join(f"{100 * r[k]:>8.1f}%" if k != "collision_rate" else f"{100 * r[k]:>9.1f}%"
                                   for k in OUTCOME_RATES) + f"  {stall}")
    return "\n".join(lines)


def plot_sweep(rec: Dict, path: str) -> None:
    """Success (solid), collision (dashed) and timeout (dotted) rate [%] against the level, a
    colour per policy, every policy on one plot; written atomically as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..core.files import atomic_write_png

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for i, policy in enumerate(rec["policies"]):
        rows = sorted((r for r in rec["rows"] if r["policy"] == policy), key=lambda r: r["level"])
        x = [r["level"] for r in rows]
        for key, style, label in (("success_rate", "o-", "success"), ("collision_rate", "x--", "collision"),
                                  ("timeout_rate", "s:", "timeout")):
            ax.plot(x, [100 * r[key] for r in rows], style, color=f"C{i}", label=f"{policy}: {label}")
    ax.set_xlabel(f"{rec['stress']} level")
    ax.set_ylabel(f"rate over {rec['episodes']} episodes [%]")
    ax.set_title(f"{rec['scenario']}: {rec['stress']}")
    ax.set_xticks(sorted({r["level"] for r in rec["rows"]}))
    ax.set_ylim(-3, 103)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    atomic_write_png(path, fig)
    plt.close(fig)


# ---------------------------------------------------------------------------------- traffic alone
def traffic_check(scenario: str, levels_by_row: Sequence[Dict[str, float]], seeds: Sequence[int],
                  sim_seconds: float, vehicles: Optional[int] = None, progress=None) -> Dict:
    """Background traffic alone (sim.traffic_check.run_traffic) under each stress combination of
    levels_by_row, over the same seeds: collisions among traffic vehicles per 1,000 vehicles
    spawned (a rate that means what it says: pairs that touched / vehicles that drove)."""
    from ..sim.traffic_check import run_traffic

    rows: List[Dict] = []
    for levels in levels_by_row:
        levels = check_stress(levels)
        if set(levels) - set(TRAFFIC_STRESSES):
            raise ValueError("traffic alone has no sensor: only the traffic stresses "
                             f"({', '.join(TRAFFIC_STRESSES)}) apply")
        runs = [run_traffic(scenario, sim_seconds, seed, vehicles, stress=levels, progress=progress) for seed in seeds]
        spawned = sum(r["vehicles_spawned"] for r in runs)
        coll = sum(r["collisions"] for r in runs)
        inv = sum(r["vehicles_in_collisions"] for r in runs)
        rows.append({"stress": levels, "seeds": list(seeds), "sim_seconds": sum(r["sim_seconds"] for r in runs),
                     "vehicles_spawned": spawned, "collisions": coll, "vehicles_in_collisions": inv,
                     "collisions_per_1000_vehicles": 1000.0 * coll / spawned if spawned else 0.0,
                     "vehicles_in_collisions_per_1000": 1000.0 * inv / spawned if spawned else 0.0,
                     "max_wait_s": max(r["max_wait_s"] for r in runs), "runs": runs})
    return {"kind": "traffic-stress", "scenario": scenario, "sim_seconds_per_seed": float(sim_seconds),
            "vehicles": vehicles, "rows": rows}


def format_traffic_check(rec: Dict) -> str:
    head = f"{'scenario':<11}{'stress':<28}{'sim-s':>8}{'vehicles':>9}{'collisions':>11}{'per 1000':>9}" \
           f"{'veh. in coll./1000':>20}"
    lines = [head, "-" * len(head)]
    for r in rec["rows"]:
        st = stress_name(r["stress"])
        lines.append(f"{rec['scenario']:<11}{st:<28}{r['sim_seconds']:>8.0f}{r['vehicles_spawned']:>9}"
                     f"{r['collisions']:>11}{r['collisions_per_1000_vehicles']:>9.2f}"
                     f"{r['vehicles_in_collisions_per_1000']:>20.2f}")
    return "\n".join(lines)
