"""Model selection on validation seeds (the benchmark's protocol): every candidate weight set of a
policy is evaluated on the same validation episodes of both scenarios, its rates reported with
their standard errors, and one is selected by validation alone. Test seeds (config.TEST_SEED_START
and above) are refused here: they are evaluated once, on the selected candidate, with
`stgat-hrl evaluate`.

A candidate is `NAME=PLANNER.pt` or `NAME=PLANNER.pt,CONTROLLER.pt` (either may be empty to keep
the packaged file); selection: the highest mean strict success over the scenarios, then the
higher mean collision-free rate, then the lower mean t50.

With a confirmation stage (`confirm` > 0) the screen above ranks the candidates, the leading
`confirm` of them, and the packaged baseline whatever its rank, drive `confirm_episodes` more
validation seeds per scenario (the seeds after the screen's), and the selection is made among them
on all their validation episodes, screen and confirmation pooled: 100 episodes per scenario give a
mean success a standard error of 1.2-1.5 points, so the largest of many candidates within that of
each other overstates the winner, and the second stage measures the leaders again on seeds that
did not rank them. A confirmation refuses to pool episodes of different weight files (a candidate
that kept a packaged file which has changed since its screen): name the files.
"""
from __future__ import annotations

import math
import os
from typing import Dict, List, Optional, Sequence, Tuple

from ..config import SCENARIOS, TEST_SEED_START, VALIDATION_SEED_START
from ..core.types import OUTCOMES
from .records import collision_free_rate, success_time


def standard_error(p: float, n: int) -> float:
    """Binomial standard error of a rate p measured on n episodes."""
    return math.sqrt(max(p * (1.0 - p), 0.0) / n) if n > 0 else float("nan")


def parse_candidate(text: str) -> Tuple[str, Optional[str], Optional[str]]:
    """'NAME=PLANNER[,CONTROLLER]' -> (name, planner or None, controller or None); ValueError naming
    what is wrong."""
    name, sep, files = text.partition("=")
    if not sep or not name.strip():
        raise ValueError(f"candidate {text!r}: expected NAME=PLANNER.pt[,CONTROLLER.pt]")
    parts = [p.strip() for p in files.split(",")]
    if len(parts) > 2:
        raise ValueError(f"candidate {text!r}: at most a planner and a controller file")
    planner = parts[0] or None
    controller = (parts[1] or None) if len(parts) == 2 else None
    return name.strip(), planner, controller


def check_validation_seeds(seed_start: int, episodes: int) -> None:
    """Validation seeds only: [VALIDATION_SEED_START, TEST_SEED_START)."""
    if episodes <= 0:
        raise ValueError(f"episodes must be > 0, got {episodes}")
    if seed_start < VALIDATION_SEED_START or seed_start + episodes > TEST_SEED_START:
        raise ValueError(f"validation seeds are {VALIDATION_SEED_START}..{TEST_SEED_START - 1}; "
                         f"{seed_start}..{seed_start + episodes - 1} is outside (test seeds are evaluated once, "
                         "with stgat-hrl evaluate, after the selection)")


def row(name: str, records: Dict[str, Dict]) -> Dict:
    """One candidate's validation figures: per scenario and averaged over the scenarios."""
    out: Dict = {"candidate": name, "scenarios": {}}
    for scen, rec in records.items():
        n = int(rec["episodes"])
        s, cf = float(rec["success_rate"]), collision_free_rate(rec)
        out["scenarios"][scen] = {"episodes": n, "success": s, "success_se": standard_error(s, n),
                                  "collision_free": cf, "collision_free_se": standard_error(cf, n),
                                  "collision": float(rec["collision_rate"]), "timeout": float(rec["timeout_rate"]),
                                  "t50_s": success_time(rec, 50.0), "p95_s": success_time(rec, 95.0)}
    sc = list(out["scenarios"].values())
    k = len(sc)
    out["mean_success"] = sum(r["success"] for r in sc) / k
    # the mean of independent rates: SE = sqrt(sum SE_i^2) / k
    out["mean_success_se"] = math.sqrt(sum(r["success_se"] ** 2 for r in sc)) / k
    out["mean_collision_free"] = sum(r["collision_free"] for r in sc) / k
    t50 = [r["t50_s"] for r in sc if r["t50_s"] is not None]
    out["mean_t50_s"] = sum(t50) / len(t50) if len(t50) == k else None
    return out


def paired_difference(rec: Dict, a: str, b: str) -> Dict:
    """Candidate a's strict success minus b's over the same validation episodes (all scenarios),
    with the standard error of the paired differences: the candidates drive the same seeds, so most
    episodes end alike and the difference is far more certain than two independent rates' SEs say.
    a_only / b_only: episodes only a / only b succeeded in."""
    d = []
    for scen in rec["scenarios"]:
        ea = {e["seed"]: e["outcome"] == "success" for e in rec["records"][a][scen]["episodes_detail"]}
        eb = {e["seed"]: e["outcome"] == "success" for e in rec["records"][b][scen]["episodes_detail"]}
        if set(ea) != set(eb):
            raise ValueError(f"{a} and {b} were not validated on the same {scen} seeds")
        d += [int(ea[k]) - int(eb[k]) for k in sorted(ea)]
    n = len(d)
    mean = sum(d) / n
    var = sum((x - mean) ** 2 for x in d) / (n - 1) if n > 1 else float("nan")
    return {"a": a, "b": b, "episodes": n, "difference": mean, "se": math.sqrt(var / n),
            "a_only": sum(x > 0 for x in d), "b_only": sum(x < 0 for x in d)}


def sign_test_p(won: int, lost: int) -> float:
    """Two-sided exact sign test (McNemar's exact test) of paired episodes: the chance that a fair
    coin splits won + lost changed episodes at least as unevenly as won : lost. 1.0 when none changed."""
    n, k = won + lost, min(won, lost)
    if n == 0:
        return 1.0
    return min(1.0, 2.0 * sum(math.comb(n, i) for i in range(k + 1)) / 2.0 ** n)


def _rank_key(r: Dict):
    return (r["mean_success"], r["mean_collision_free"], -(r["mean_t50_s"] if r["mean_t50_s"] is not None
                                                           else float("inf")))


def select(rows: Sequence[Dict]) -> str:
    """The selected candidate's name (module docstring's order)."""
    return max(rows, key=_rank_key)["candidate"]


def ranked(rows: Sequence[Dict]) -> List[str]:
    """The candidates' names, best first (select's order)."""
    return [r["candidate"] for r in sorted(rows, key=_rank_key, reverse=True)]


def confirmed(rows: Sequence[Dict], confirm: int) -> List[str]:
    """The candidates a confirmation stage drives: the packaged baseline (the candidate that keeps
    every packaged file), first, whatever its rank, so that the leaders are measured against what
    ships on the same seeds, then the `confirm` leading candidates of the screen (ranked)."""
    base = next((r["candidate"] for r in rows if r["planner_weights"] is None and r["controller_weights"] is None),
                None)
    return ([base] if base else []) + [n for n in ranked(rows)[:confirm] if n != base]


def pooled(a: Dict, b: Dict) -> Dict:
    """Two evaluation records of one candidate and scenario on different seeds as one: their
    episodes together, the rates recomputed from the outcomes. Refused when the records drove
    different weight files (their `weights` sha256s)."""
    details = list(a["episodes_detail"]) + list(b["episodes_detail"])
    seeds = [d["seed"] for d in details]
    if len(set(seeds)) != len(seeds):
        raise ValueError("pooled records must not share seeds")
    wa, wb = ({k: f["sha256"] for k, f in (r.get("weights") or {}).items()} for r in (a, b))
    changed = [f"{k} {wa.get(k, '-')[:12]} -> {wb.get(k, '-')[:12]}"
               for k in sorted(set(wa) | set(wb)) if wa.get(k) != wb.get(k)]
    if changed:   # a candidate that keeps a packaged file drives what the package holds now
        raise ValueError(f"pooled records must be of the same weight files; {', '.join(changed)} "
                         "(sha256): name the screen's files in the candidate")
    n = len(details)
    out = {"episodes": n, "episodes_detail": details}
    out.update({f"{o}_rate": sum(d["outcome"] == o for d in details) / n for o in OUTCOMES})
    return out


def same_files(row: Dict, records: Dict[str, Dict], planner: Optional[str], controller: Optional[str]) -> bool:
    """Whether the named files are those a candidate's row and evaluation records drove, by sha256
    (the records' `weights`): a candidate screened with a packaged file can be named by a copy of
    that file. A part named as in the row matches; one left empty (the packaged file) matches
    only a part left empty."""
    from ..core.files import sha256_file

    for part, path in (("planner", planner), ("controller", controller)):
        if path == row[f"{part}_weights"]:
            continue
        if path is None:
            return False
        sha = sha256_file(path) if os.path.isfile(path) else None
        if sha is None or any((r.get("weights") or {}).get(part, {}).get("sha256") != sha for r in records.values()):
            return False
    return True


def validate(policy: str, candidates: Sequence[str], episodes: int = 100, seed_start: int = VALIDATION_SEED_START,
             scenarios: Sequence[str] = SCENARIOS, workers: int = 1, progress: bool = True,
             previous: Optional[Dict] = None, on_candidate=None, confirm: int = 0, confirm_episodes: int = 0,
             **evaluate_kw) -> Dict:
    """Evaluate each candidate (parse_candidate) of `policy` on `episodes` validation seeds per
    scenario; the record: the candidates' rows, the selected one and the evaluation records.
    previous: an earlier record of the same protocol (policy, episodes, seeds, scenarios, options):
    its candidates are kept without re-running them (a candidate of the same name must name the
    same files), the new ones added, the selection made over all. on_candidate(record): called after
    each candidate, e.g. to write the record so far.
    confirm, confirm_episodes: the confirmation stage (module docstring): the `confirm` leading
    candidates of the screen and the packaged baseline (`confirmed`) also drive `confirm_episodes`
    seeds per scenario from seed_start + episodes; the record's `confirmation` holds those records and the pooled rows, `selected` the
    choice among them. A confirmation in `previous` is kept for the candidates it has (same
    confirm_episodes) and run for the new leaders."""
    from .runner import evaluate

    check_validation_seeds(seed_start, episodes)
    if confirm < 0 or (confirm > 0) != (confirm_episodes > 0):
        raise ValueError(f"a confirmation stage needs confirm >= 1 and confirm_episodes >= 1 together, got "
                         f"confirm={confirm}, confirm_episodes={confirm_episodes}")
    confirm_start = seed_start + episodes
    if confirm:
        check_validation_seeds(confirm_start, confirm_episodes)
    parsed = [parse_candidate(c) for c in candidates]
    names = [p[0] for p in parsed]
    if len(set(names)) != len(names):
        raise ValueError(f"candidate names must differ: {names}")
    unknown = set(scenarios) - set(SCENARIOS)
    if unknown:
        raise ValueError(f"unknown scenario(s) {sorted(unknown)}; known: {', '.join(SCENARIOS)}")
    head = {"protocol": "validation", "policy": policy, "episodes_per_scenario": episodes, "seed_start": seed_start,
            "scenarios": list(scenarios), "options": {k: v for k, v in sorted(evaluate_kw.items())}}
    rows: List[Dict] = []
    records: Dict[str, Dict[str, Dict]] = {}
    if previous is not None:
        differ = [k for k in head if previous.get(k) != head[k]]
        if differ:
            raise ValueError(f"the earlier validation record differs in {', '.join(differ)}: start a new one")
        rows, records = list(previous["rows"]), dict(previous["records"])
    done = {r["candidate"]: r for r in rows}
    conf = {"episodes_per_scenario": confirm_episodes, "seed_start": confirm_start, "leaders": confirm,
            "rows": [], "records": {}}
    if previous is not None and previous.get("confirmation"):
        old = previous["confirmation"]
        if not confirm:
            raise ValueError(f"the earlier record has a confirmation stage ({old['episodes_per_scenario']} episodes "
                             "per scenario): resume it with --confirm K --confirm-episodes "
                             f"{old['episodes_per_scenario']}")
        if (old["episodes_per_scenario"], old["seed_start"]) != (confirm_episodes, confirm_start):
            raise ValueError(f"the earlier record's confirmation drove {old['episodes_per_scenario']} episodes "
                             f"from seed {old['seed_start']}: start a new record for another")
        conf["records"] = dict(old["records"])

    def drive(planner: Optional[str], controller: Optional[str], n: int, start: int) -> Dict[str, Dict]:
        """A candidate's evaluation records on n seeds per scenario from start."""
        return {scen: evaluate(scen, policy, n, start, workers=workers, progress=progress, planner_weights=planner,
                               controller_weights=controller, **evaluate_kw) for scen in scenarios}

    def record() -> Dict:
        out = {**head, "rows": rows, "selected": select(rows), "records": records}
        if conf["rows"]:
            out["confirmation"] = conf
            out["selected"] = select(conf["rows"])
        return out

    for name, planner, controller in parsed:
        if name in done:
            if (done[name]["planner_weights"], done[name]["controller_weights"]) != (planner, controller):
                if not same_files(done[name], records[name], planner, controller):
                    raise ValueError(f"candidate {name!r} is in the earlier record with other files")
                i = rows.index(done[name])       # the same files by content, named now: a confirmation drives these
                rows[i] = done[name] = {**done[name], "planner_weights": planner, "controller_weights": controller}
            continue
        records[name] = drive(planner, controller, episodes, seed_start)
        r = row(name, records[name])
        r.update(planner_weights=planner, controller_weights=controller)
        rows.append(r)
        if on_candidate is not None:
            on_candidate(record())
    if confirm:
        chosen = confirmed(rows, confirm)
        for name in chosen:
            if name not in conf["records"]:
                r = next(x for x in rows if x["candidate"] == name)
                conf["records"][name] = drive(r["planner_weights"], r["controller_weights"], confirm_episodes,
                                              confirm_start)
            conf["rows"] = [dict(row(n, {s: pooled(records[n][s], conf["records"][n][s]) for s in scenarios}),
                                 confirmed=True) for n in chosen if n in conf["records"]]
            if on_candidate is not None:
                on_candidate(record())
    return record()


def format_rows(rec: Dict) -> str:
    """A markdown table of a validation record: success and collision-free with standard errors."""
    scen = rec["scenarios"]
    head = "| candidate | " + " | ".join(f"{s} success | {s} collision-free | {s} t50" for s in scen) + \
           " | mean success |"
    ref = rec["rows"][0]["candidate"] if rec["rows"] else None
    head += f" paired difference to {ref} |"
    lines = [head, "|" + "---|" * (3 + 3 * len(scen))]
    for r in rec["rows"]:
        cells = []
        for s in scen:
            x = r["scenarios"][s]
            t50 = "-" if x["t50_s"] is None else f"{x['t50_s']:.1f} s"
            cells += [f"{100 * x['success']:.1f} ± {100 * x['success_se']:.1f} %",
                      f"{100 * x['collision_free']:.1f} ± {100 * x['collision_free_se']:.1f} %", t50]
        mark = " (selected)" if r["candidate"] == rec["selected"] else ""
        if r["candidate"] == ref:
            pd = "-"
        else:
            x = paired_difference(rec, r["candidate"], ref)
            pd = f"{100 * x['difference']:+.1f} ± {100 * x['se']:.1f} pts ({x['a_only']} / {x['b_only']})"
        lines.append(f"| {r['candidate']}{mark} | " + " | ".join(cells) +
                     f" | {100 * r['mean_success']:.1f} ± {100 * r['mean_success_se']:.1f} % | {pd} |")
    conf = rec.get("confirmation")
    if conf and conf["rows"]:
        n = rec["episodes_per_scenario"] + conf["episodes_per_scenario"]
        k = len(conf["rows"])
        lead = f"the {k} leading candidates" if k > 1 else "the leading candidate"
        lines += ["", f"Confirmation: {lead} also on "
                      f"{conf['episodes_per_scenario']} episodes per scenario from seed {conf['seed_start']}; "
                      f"figures over all {n} validation episodes per scenario, the selection made on them:", ""]
        pool = {"scenarios": scen, "records": {r["candidate"]: {s: pooled(rec["records"][r["candidate"]][s],
                                                                          conf["records"][r["candidate"]][s])
                                                                 for s in scen} for r in conf["rows"]},
                "rows": conf["rows"], "selected": rec["selected"], "episodes_per_scenario": n}
        lines += format_rows(pool).split("\n")
    return "\n".join(lines)


def plot_rows(rec: Dict, path: str) -> None:
    """Each candidate's strict success per scenario with ± 1 SE bars (a group of bars per
    candidate, the selected one marked); written atomically as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..core.files import atomic_write_png

    rows, scen = rec["rows"], rec["scenarios"]
    fig, ax = plt.subplots(figsize=(max(6.0, 0.7 * len(rows) + 2), 4))
    w = 0.8 / len(scen)
    for j, sc in enumerate(scen):
        x = [i + (j - (len(scen) - 1) / 2) * w for i in range(len(rows))]
        y = [100 * r["scenarios"][sc]["success"] for r in rows]
        e = [100 * r["scenarios"][sc]["success_se"] for r in rows]
        ax.bar(x, y, w, yerr=e, capsize=3, label=sc, color=f"C{j}")
    ax.set_xticks(range(len(rows)))
    ax.set_xticklabels([r["candidate"] + (" *" if r["candidate"] == rec["selected"] else "") for r in rows],
                       rotation=35, ha="right", fontsize=8)
    lo = min(100 * r["scenarios"][sc]["success"] for r in rows for sc in scen)
    ax.set_ylim(max(0.0, lo - 10), 100.5)
    ax.set_ylabel("success [%] (± 1 SE)")
    ax.set_title(f"{rec['policy']}: validation, {rec['episodes_per_scenario']} episodes per scenario from seed "
                 f"{rec['seed_start']} (* selected)", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    atomic_write_png(path, fig)
    plt.close(fig)

