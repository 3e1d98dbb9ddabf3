"""evaluation/validation.py: the selection protocol (validation seeds only, rates with standard
errors, a deterministic choice) and `stgat-hrl validate`."""
import math

import pytest

from stgat_hrl_ros.evaluation.validation import (
    check_validation_seeds,
    confirmed,
    format_rows,
    paired_difference,
    parse_candidate,
    plot_rows,
    pooled,
    row,
    select,
    standard_error,
    validate,
)


def test_parse_candidate():
    assert parse_candidate("s0=a.pt") == ("s0", "a.pt", None)
    assert parse_candidate("s1=a.pt,b.pt") == ("s1", "a.pt", "b.pt")
    assert parse_candidate("ctrl=,b.pt") == ("ctrl", None, "b.pt")
    for bad in ("a.pt", "=a.pt", "x=a,b,c"):
        with pytest.raises(ValueError, match="candidate"):
            parse_candidate(bad)


def test_only_validation_seeds():
    check_validation_seeds(50000, 100)
    check_validation_seeds(99900, 100)
    for start, n in ((49999, 10), (99950, 51), (100000, 10), (60000, 0)):
        with pytest.raises(ValueError):
            check_validation_seeds(start, n)


def _rec(succ, coll, n=100, t=20.0):
    det = ([{"outcome": "success", "sim_time_s": t, "seed": i} for i in range(succ)] +
           [{"outcome": "collision", "sim_time_s": 5.0, "seed": 1000 + i} for i in range(coll)] +
           [{"outcome": "timeout", "sim_time_s": 120.0, "seed": 2000 + i} for i in range(n - succ - coll)])
    return {"episodes": n, "success_rate": succ / n, "collision_rate": coll / n, "timeout_rate": (n - succ - coll) / n,
            "episodes_detail": det}


def test_rows_standard_errors_and_selection():
    assert standard_error(0.9, 100) == pytest.approx(0.03)
    a = row("a", {"roundabout": _rec(96, 2), "fiveway": _rec(90, 4)})
    assert a["mean_success"] == pytest.approx(0.93)
    assert a["scenarios"]["fiveway"]["collision_free"] == pytest.approx(0.96)
    assert a["mean_success_se"] == pytest.approx(math.sqrt(0.96 * 0.04 / 100 + 0.09 / 100) / 2)
    b = row("b", {"roundabout": _rec(95, 1), "fiveway": _rec(91, 1)})      # same mean success, fewer collisions
    c = row("c", {"roundabout": _rec(95, 1, t=30.0), "fiveway": _rec(91, 1, t=30.0)})   # ... but slower
    assert select([a, b, c]) == "b" and select([c, a]) == "c"
    table = format_rows({"scenarios": ["roundabout", "fiveway"], "rows": [b], "selected": "b"})
    assert "b (selected)" in table and "95.0 ± 2.2 %" in table


def _seeded(outcomes):
    n = len(outcomes)
    det = [{"seed": 50000 + i, "outcome": o, "sim_time_s": 20.0} for i, o in enumerate(outcomes)]
    return {"episodes": n, "success_rate": outcomes.count("success") / n,
            "collision_rate": outcomes.count("collision") / n, "timeout_rate": outcomes.count("timeout") / n,
            "episodes_detail": det}


def _at_rate(pct, episodes, seed_start):
    """An evaluation record of `episodes` seeds from seed_start: the first pct % successes, the rest collisions."""
    k = round(pct * episodes / 100)
    det = [{"outcome": "success" if i < k else "collision", "sim_time_s": 20.0, "seed": seed_start + i}
           for i in range(episodes)]
    return {"episodes": episodes, "success_rate": k / episodes, "collision_rate": 1 - k / episodes,
            "timeout_rate": 0.0, "episodes_detail": det}


def test_paired_difference_over_the_same_seeds(tmp_path):
    """Two candidates that differ in 3 of 200 episodes: the paired SE is far below the rates' own."""
    base = ["success"] * 95 + ["collision"] * 5
    better = ["success"] * 97 + ["collision"] * 3          # two of base's collisions become successes
    worse = ["collision"] + ["success"] * 94 + ["collision"] * 5
    rec = {"scenarios": ["roundabout", "fiveway"],
           "records": {"a": {"roundabout": _seeded(better), "fiveway": _seeded(base)},
                       "b": {"roundabout": _seeded(base), "fiveway": _seeded(worse)}}}
    d = paired_difference(rec, "a", "b")
    assert (d["episodes"], d["a_only"], d["b_only"]) == (200, 3, 0)
    assert d["difference"] == pytest.approx(0.015)
    assert d["se"] == pytest.approx(math.sqrt((3 * (1 - 0.015) ** 2 + 197 * 0.015 ** 2) / 199 / 200))
    assert d["se"] < 0.5 * math.sqrt(2) * standard_error(0.96, 200)     # half the SE of two independent rates
    rows = [row("b", rec["records"]["b"]), row("a", rec["records"]["a"])]
    table = format_rows({**rec, "rows": rows, "selected": "a"})
    assert "paired difference to b" in table and "+1.5 ± 0.9 pts (3 / 0)" in table
    png = tmp_path / "v.png"
    plot_rows({**rec, "rows": rows, "selected": "a", "policy": "gat-hrl", "episodes_per_scenario": 100,
               "seed_start": 50000}, str(png))
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rec["records"]["b"]["fiveway"]["episodes_detail"][0]["seed"] = 1
    with pytest.raises(ValueError, match="same fiveway seeds"):
        paired_difference(rec, "a", "b")


@pytest.mark.slow
def test_validate_runs_candidates_on_the_same_validation_seeds(tmp_path):
    rec = validate("gat-hrl", ["packaged="], episodes=2, scenarios=["roundabout"], progress=False, time_limit_s=4.0)
    assert rec["selected"] == "packaged" and rec["seed_start"] == 50000
    r = rec["records"]["packaged"]["roundabout"]
    assert [d["seed"] for d in r["episodes_detail"]] == [50000, 50001]
    assert rec["rows"][0]["scenarios"]["roundabout"]["episodes"] == 2


def test_validate_resumes_an_earlier_record(monkeypatch):
    """--resume: the candidates of an earlier record of the same protocol are kept, not re-run."""
    import stgat_hrl_ros.evaluation.runner as runner

    calls = []

    def fake_evaluate(scen, policy, episodes, seed_start, planner_weights=None, **kw):
        calls.append((scen, planner_weights))
        return {**_rec(90 if planner_weights == "a.pt" else 95, 2), "episodes": 100}

    monkeypatch.setattr(runner, "evaluate", fake_evaluate)
    written = []
    first = validate("gat-hrl", ["a=a.pt"], progress=False, on_candidate=written.append)
    assert len(calls) == 2 and written[-1]["rows"] == first["rows"]
    both = validate("gat-hrl", ["a=a.pt", "b=b.pt"], progress=False, previous=first)
    assert calls[2:] == [("roundabout", "b.pt"), ("fiveway", "b.pt")] and both["selected"] == "b"
    with pytest.raises(ValueError, match="other files"):
        validate("gat-hrl", ["a=c.pt"], progress=False, previous=first)
    with pytest.raises(ValueError, match="episodes_per_scenario"):
        validate("gat-hrl", ["b=b.pt"], episodes=50, progress=False, previous=first)


def test_the_cli_passes_a_density_to_every_evaluation_and_records_it(monkeypatch, tmp_path):
    """`stgat-hrl validate --vehicles 16`: each candidate's episodes run at that density, and a
    record made at another density is not resumed."""
    import json

    import stgat_hrl_ros.evaluation.runner as runner
    from stgat_hrl_ros.cli.main import main

    seen = []

    def fake_evaluate(scen, policy, episodes, seed_start, **kw):
        seen.append(kw.get("vehicles"))
        return {**_rec(95, 2), "episodes": 100}

    monkeypatch.setattr(runner, "evaluate", fake_evaluate)
    out = tmp_path / "v.json"
    assert main(["validate", "--policy", "gat-hrl", "--candidate", "a=a.pt", "--vehicles", "16", "--no-progress",
                 "--json", str(out)]) == 0
    rec = json.loads(out.read_text())
    assert seen == [16, 16] and rec["options"]["vehicles"] == 16
    with pytest.raises(SystemExit, match="options"):
        main(["validate", "--policy", "gat-hrl", "--candidate", "b=b.pt", "--vehicles", "40", "--resume",
              "--no-progress", "--json", str(out)])
    with pytest.raises(SystemExit, match="confirm_episodes >= 1"):
        main(["validate", "--policy", "gat-hrl", "--candidate", "a=a.pt", "--confirm", "1", "--no-progress",
              "--json", str(out)])


def test_the_cli_runs_the_confirmation_stage(monkeypatch, tmp_path, capsys):
    import json

    import stgat_hrl_ros.evaluation.runner as runner
    from stgat_hrl_ros.cli.main import main

    def fake_evaluate(scen, policy, episodes, seed_start, **kw):
        det = [{"outcome": "success", "sim_time_s": 20.0, "seed": seed_start + i} for i in range(episodes)]
        return {"episodes": episodes, "success_rate": 1.0, "collision_rate": 0.0, "timeout_rate": 0.0,
                "episodes_detail": det}

    monkeypatch.setattr(runner, "evaluate", fake_evaluate)
    out = tmp_path / "v.json"
    assert main(["validate", "--policy", "gat-hrl", "--candidate", "a=a.pt", "--candidate", "b=b.pt",
                 "--episodes", "10", "--confirm", "1", "--confirm-episodes", "20", "--no-progress",
                 "--json", str(out)]) == 0
    conf = json.loads(out.read_text())["confirmation"]
    assert (conf["seed_start"], conf["episodes_per_scenario"], len(conf["rows"])) == (50010, 20, 1)
    assert "Confirmation: the leading candidate also on 20 episodes" in capsys.readouterr().out


def test_sign_test_of_paired_episodes():
    from stgat_hrl_ros.evaluation.validation import sign_test_p

    assert sign_test_p(0, 0) == 1.0 and sign_test_p(3, 3) == 1.0
    assert sign_test_p(0, 5) == pytest.approx(2 / 32)                    # 5 of 5 the same way
    assert sign_test_p(8, 14) == sign_test_p(14, 8) == pytest.approx(0.2863, abs=1e-4)
    assert sign_test_p(7, 20) == pytest.approx(0.0192, abs=1e-4)
    assert sign_test_p(0, 10) < 0.01 < sign_test_p(2, 10) < 0.05


def test_a_confirmation_stage_selects_among_the_leaders_on_all_their_episodes(monkeypatch):
    """--confirm K --confirm-episodes N: the screen ranks, its K leaders drive N more validation seeds
    (after the screen's), and the choice is made on screen and confirmation pooled; resumable."""
    import stgat_hrl_ros.evaluation.runner as runner

    rates = {("a.pt", 50000): 90, ("b.pt", 50000): 96, ("c.pt", 50000): 95, ("d.pt", 50000): 97,
             ("a.pt", 50100): 90, ("b.pt", 50100): 88, ("c.pt", 50100): 97, ("d.pt", 50100): 80}
    calls = []

    def fake_evaluate(scen, policy, episodes, seed_start, planner_weights=None, **kw):
        calls.append((scen, planner_weights, seed_start, episodes))
        return _at_rate(rates[planner_weights, seed_start], episodes, seed_start)

    monkeypatch.setattr(runner, "evaluate", fake_evaluate)
    cands = ["a=a.pt", "b=b.pt", "c=c.pt"]
    screen = validate("gat-hrl", cands, progress=False)
    assert screen["selected"] == "b" and "confirmation" not in screen
    calls.clear()
    rec = validate("gat-hrl", cands, progress=False, previous=screen, confirm=2, confirm_episodes=50)
    assert sorted(calls) == sorted((s, f, 50100, 50) for s in ("roundabout", "fiveway") for f in ("b.pt", "c.pt"))
    conf = rec["confirmation"]
    assert [r["candidate"] for r in conf["rows"]] == ["b", "c"] and conf["seed_start"] == 50100
    assert conf["rows"][1]["scenarios"]["fiveway"]["episodes"] == 150
    assert conf["rows"][1]["mean_success"] == pytest.approx((95 + 48) / 150)
    assert rec["selected"] == "c"                       # 143 / 150 against b's 140 / 150
    table = format_rows(rec)
    assert "Confirmation: the 2 leading candidates also on 50 episodes per scenario from seed 50100" in table
    assert "| c (selected) |" in table.split("Confirmation")[1]
    calls.clear()                                       # resumed with a new leader: only it is confirmed
    more = validate("gat-hrl", cands + ["d=d.pt"], progress=False, previous=rec, confirm=2, confirm_episodes=50)
    assert sorted(calls) == sorted([(s, "d.pt", 50000, 100) for s in ("roundabout", "fiveway")] +
                                   [(s, "d.pt", 50100, 50) for s in ("roundabout", "fiveway")])
    assert [r["candidate"] for r in more["confirmation"]["rows"]] == ["d", "b"]
    assert more["selected"] == "b"                      # the screen's leader d: 137 / 150
    with pytest.raises(ValueError, match="has a confirmation stage .50 episodes per scenario.: resume it with"):
        validate("gat-hrl", cands, progress=False, previous=rec)          # not dropped by a resume without it
    with pytest.raises(ValueError, match="confirmation drove 50 episodes"):
        validate("gat-hrl", cands, progress=False, previous=rec, confirm=2, confirm_episodes=60)
    with pytest.raises(ValueError, match="confirm >= 1 and confirm_episodes >= 1 together"):
        validate("gat-hrl", cands, progress=False, confirm=2)
    with pytest.raises(ValueError, match="validation seeds are"):          # the confirmation's seeds too
        validate("gat-hrl", cands, progress=False, confirm=1, confirm_episodes=49_901)


def test_a_confirmation_measures_the_packaged_baseline_whatever_its_rank(monkeypatch):
    """The candidate that keeps every packaged file is confirmed beside the leaders even when the
    screen ranks it below them (a tie broken against it), first in the confirmation's rows, so the
    leaders are compared with what ships on the same seeds."""
    import stgat_hrl_ros.evaluation.runner as runner

    rates = {None: 90, "b.pt": 96, "c.pt": 95}
    calls = []

    def fake_evaluate(scen, policy, episodes, seed_start, planner_weights=None, **kw):
        calls.append((planner_weights, seed_start))
        return _at_rate(rates[planner_weights], episodes, seed_start)

    monkeypatch.setattr(runner, "evaluate", fake_evaluate)
    rec = validate("gat-hrl", ["packaged=", "b=b.pt", "c=c.pt"], progress=False, confirm=1, confirm_episodes=50)
    assert [r["candidate"] for r in rec["confirmation"]["rows"]] == ["packaged", "b"]
    assert sorted((str(f) for f, start in calls if start == 50100)) == ["None", "None", "b.pt", "b.pt"]
    assert rec["selected"] == "b"
    assert "paired difference to packaged" in format_rows(rec).split("Confirmation")[1]
    assert confirmed(rec["rows"], 2) == ["packaged", "b", "c"]
    assert confirmed([r for r in rec["rows"] if r["candidate"] != "packaged"], 1) == ["b"]    # no baseline: leaders only


def test_pooled_records_must_be_of_the_same_weight_files():
    """A candidate that keeps a packaged file drives what the package holds now: a confirmation after
    that file changed is refused, not pooled with the screen's episodes (mutation: without the check
    the two controllers' episodes are counted as one candidate's)."""
    def rec(seed, controller_sha, path="hrl_controller_stgat_both.pt"):
        return {"episodes_detail": [{"seed": seed, "outcome": "success", "sim_time_s": 20.0}],
                "weights": {"controller": {"path": path, "sha256": controller_sha},
                            "planner": {"path": "p.pt", "sha256": "b" * 64}}}

    assert pooled(rec(1, "a" * 64), rec(2, "a" * 64, path="/elsewhere/c.pt"))["episodes"] == 2   # same files
    with pytest.raises(ValueError, match="same weight files; controller aaaaaaaaaaaa -> cccccccccccc"):
        pooled(rec(1, "a" * 64), rec(2, "c" * 64))


def test_a_candidate_screened_with_a_packaged_file_is_confirmed_with_a_copy_of_it(monkeypatch, tmp_path):
    """A resumed candidate may name its files differently if their contents (sha256) are what its
    screen drove: a screen that kept the packaged controller is confirmed with a copy of that
    controller after the package changed; a different file is refused (mutation: without the
    content check the copy is refused; with the paths alone trusted, the other file is accepted)."""
    import hashlib

    import stgat_hrl_ros.evaluation.runner as runner

    ctrl, other = tmp_path / "ctrl.pt", tmp_path / "other.pt"
    ctrl.write_bytes(b"controller screened")
    other.write_bytes(b"another controller")
    packaged = {"sha": hashlib.sha256(ctrl.read_bytes()).hexdigest()}
    calls = []

    def fake_evaluate(scen, policy, episodes, seed_start, planner_weights=None, controller_weights=None, **kw):
        calls.append((scen, controller_weights, seed_start))
        sha = hashlib.sha256(open(controller_weights, "rb").read()).hexdigest() if controller_weights \
            else packaged["sha"]
        det = [{"outcome": "success", "sim_time_s": 20.0, "seed": seed_start + i} for i in range(episodes)]
        return {"episodes": episodes, "success_rate": 1.0, "collision_rate": 0.0, "timeout_rate": 0.0,
                "episodes_detail": det, "weights": {"controller": {"path": "c", "sha256": sha}}}

    monkeypatch.setattr(runner, "evaluate", fake_evaluate)
    screen = validate("gat-hrl", ["a=p.pt"], episodes=10, progress=False)
    packaged["sha"] = "0" * 64                                   # the package's controller changed since
    with pytest.raises(ValueError, match="same weight files"):
        validate("gat-hrl", ["a=p.pt"], episodes=10, progress=False, previous=screen, confirm=1, confirm_episodes=5)
    with pytest.raises(ValueError, match="other files"):
        validate("gat-hrl", [f"a=p.pt,{other}"], episodes=10, progress=False, previous=screen)
    with pytest.raises(ValueError, match="other files"):              # a named part does not match an empty one
        validate("gat-hrl", ["a=,"], episodes=10, progress=False, previous=screen)
    calls.clear()
    rec = validate("gat-hrl", [f"a=p.pt,{ctrl}"], episodes=10, progress=False, previous=screen,
                   confirm=1, confirm_episodes=5)
    assert sorted(calls) == [("fiveway", str(ctrl), 50010), ("roundabout", str(ctrl), 50010)]
    assert rec["rows"][0]["controller_weights"] == str(ctrl)
    assert rec["confirmation"]["rows"][0]["scenarios"]["fiveway"]["episodes"] == 15
