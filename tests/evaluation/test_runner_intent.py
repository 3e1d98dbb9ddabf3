"""`evaluate(intent=...)` / `stgat-hrl evaluate --intent`: the episodes' env gets the intent, and
the record names it when it is not the default ("signal")."""
import pytest

from stgat_hrl_ros.cli.main import build_parser
from stgat_hrl_ros.evaluation import runner


def test_intent_reaches_the_env_and_the_record(monkeypatch):
    import stgat_hrl_ros.sim as sim

    seen = []
    real = sim.make_env

    def spy(*a, **kw):
        seen.append(kw.get("intent"))
        return real(*a, **kw)

    monkeypatch.setattr(sim, "make_env", spy)
    rec = runner.evaluate("fiveway", "idm", 1, 100_000, progress=False, intent="oracle", time_limit_s=3.0)
    assert rec["intent"] == "oracle" and seen == ["oracle"]
    rec = runner.evaluate("fiveway", "idm", 1, 100_000, progress=False, time_limit_s=3.0)
    assert "intent" not in rec and seen[-1] == "signal"


def test_intent_is_checked_and_parsed():
    with pytest.raises(ValueError, match="intent"):
        runner.run_conditions("fiveway", intent="telepathy")
    assert runner.run_conditions("fiveway", intent="none")["intent"] == "none"
    assert "intent" not in runner.run_conditions("fiveway")
    args = build_parser().parse_args(["evaluate", "--scenario", "fiveway", "--policy", "idm", "--json", "x.json",
                                      "--intent", "oracle"])
    assert args.intent == "oracle"
    assert build_parser().parse_args(["evaluate", "--scenario", "fiveway", "--policy", "idm",
                                      "--json", "x.json"]).intent == "signal"
