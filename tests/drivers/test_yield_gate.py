"""The yield gate in the drivers (core.control.shield.YieldGate behind drivers.registry's
yield_gate option): only the map-aware learned stacks with the AEB have it, its risk stage runs
the crossing check exactly when its controller gates, and records say whether a run had it."""
import pytest

from stgat_hrl_ros.drivers.registry import YIELD_GATE_DEFAULT, YIELD_GATE_S, make_driver, switch_on


@pytest.mark.parametrize("policy", ["gat-hrl", "hrl-mlp"])
def test_the_gate_follows_the_option_and_the_risk_stage_checks_crossings_for_it(policy):
    for given, on in ((None, YIELD_GATE_DEFAULT), (True, True), (False, False)):
        drv = make_driver(policy, scenario="fiveway", yield_gate=given)
        assert drv.controller.gate.enabled is on and drv.risk.crossing_check is on
        assert drv.controller.p.yield_gate_s == (YIELD_GATE_S if on else 0.0)


def test_the_stacks_that_read_no_map_or_have_no_aeb_refuse_the_gate():
    for policy in ("gat-hrl-noaeb", "gat-hrl-mapless", "classical", "flat-sac", "idm"):
        assert switch_on("yield_gate", policy) is None and switch_on("yield_gate", policy, True) is None
        with pytest.raises(ValueError, match="yield_gate"):
            make_driver(policy, yield_gate=True)
        drv = make_driver(policy, scenario="fiveway")
        assert not getattr(getattr(drv, "risk", None), "crossing_check", False)


def test_a_record_without_the_gate_key_replays_without_the_gate():
    """Records written before the gate existed drove without it: spec_from_record says so, whatever
    the default; a record that has the key keeps its value."""
    from stgat_hrl_ros.evaluation.runner import spec_from_record

    old = {"scenario": "fiveway", "policy": "gat-hrl", "sensor": "front"}
    assert dict(spec_from_record(old, 100000).options)["yield_gate"] is False
    assert dict(spec_from_record({**old, "yield_gate": True}, 100000).options)["yield_gate"] is True
    assert "yield_gate" not in dict(spec_from_record({**old, "policy": "classical"}, 100000).options)
