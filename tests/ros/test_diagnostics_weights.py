"""The weights a learned stage node reports on /diagnostics (ros.diagnostics.report_weights) and
the bridge's reading of them into its record (reported_weights): the same `weights` as the
in-process record of the policy (evaluation.runner.driver_files), a rule-based stage reports none."""
from types import SimpleNamespace

import pytest

from stgat_hrl_ros.drivers.learned import resolve_hrl

pytestmark = pytest.mark.skipif(not resolve_hrl("fiveway", "stgat").planner_weights.is_file(),
                                reason="trained gat-hrl weights not present")


def _values(stage) -> dict:
    from stgat_hrl_ros.ros.diagnostics import report_weights

    diag = SimpleNamespace(values={})
    report_weights(diag, stage)
    return diag.values


@pytest.mark.parametrize("sensor", ["front", "surround"])
def test_reported_weights_are_the_in_process_records(sensor):
    from stgat_hrl_ros.drivers.registry import make_driver
    from stgat_hrl_ros.evaluation.runner import driver_files
    from stgat_hrl_ros.ros.diagnostics import reported_weights

    drv = make_driver("gat-hrl", scenario="fiveway", sensor=sensor)
    peers = {"prediction_node": _values(drv.prediction), "planner_node": _values(drv.planner),
             "controller_node": _values(drv.controller), "risk_node": {"frames": "3"}}
    got = reported_weights(peers)
    assert got == driver_files("gat-hrl", "fiveway", sensor)
    assert set(got) == {"stgat", "planner", "controller"}
    assert got["planner"]["path"].startswith("surround/") == (sensor == "surround")


def test_rule_based_stages_report_no_weights():
    from stgat_hrl_ros.drivers.registry import make_driver
    from stgat_hrl_ros.ros.diagnostics import reported_weights

    drv = make_driver("classical", scenario="fiveway")
    peers = {n: _values(s) for n, s in (("prediction_node", drv.prediction), ("planner_node", drv.planner),
                                        ("controller_node", drv.controller))}
    assert peers == {"prediction_node": {}, "planner_node": {}, "controller_node": {}}
    assert reported_weights(peers) == {}
