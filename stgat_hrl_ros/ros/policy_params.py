"""The stage nodes' parameters that make the node graph run an in-process policy, read off the
driver the policy registry builds (drivers.registry.make_driver): the stage kinds, the planner's
period, the weight files (drivers.learned.resolve_hrl, through GatHrlStack.files), the AEB and
standoff times (registry.AEB_TIME_S / STALL_S, through the controller's parameters), the yield
gate (registry.YIELD_GATE_S) and the risk stage's motion and crossing checks. So the policies are
defined once, in drivers/, and the graph cannot run other stages or files than `stgat-hrl
evaluate` does. A driver the five stage nodes cannot host
(no Pipeline, a second predictor for the risk stage, a c_t the nodes do not carry, parameters
the nodes do not expose) is refused.
"""
from __future__ import annotations

import dataclasses
from typing import Dict

from ..config import CONTROLLER_NODE, GRAPH_POLICIES, PLANNER_NODE, PREDICTION_NODE, RISK_NODE

NodeParams = Dict[str, Dict[str, object]]
GRAPH_CONTEXTS = (None, "stgat", "none")   # c_t the nodes carry: /prediction/latent (or nothing)
# the policy options (drivers.registry.OPTION_POLICIES) the graph takes: their node parameters come from the driver
GRAPH_OPTIONS = ("risk_response", "aeb_hold", "yield_gate")


def stage_params(driver, scenario: str) -> NodeParams:
    """{node: {parameter: value}} of the five stage nodes for `driver` (a drivers/ Pipeline) in
    `scenario`; ValueError if the graph cannot host it."""
    from ..core.control.tracker import ControllerStage, SpeedParams, StanleyParams, TrackerParams
    from ..core.control.wcsac_controller import WCSACController, WCSACControllerParams
    from ..core.pipeline import Pipeline
    from ..core.planning.blocked import PassParams
    from ..core.planning.rule import PlannerStage, RulePlannerParams
    from ..core.planning.sac_planner import SACPlanner
    from ..core.risk import RiskParams

    name = getattr(driver, "name", type(driver).__name__)

    def refuse(why: str) -> ValueError:
        return ValueError(f"policy {name!r} has no node graph: {why}")

    if not isinstance(driver, Pipeline):
        raise refuse("it is not the five-stage pipeline")
    if driver.risk_prediction is not None:
        raise refuse("its risk stage reads a second predictor")
    if driver.planner_context not in GRAPH_CONTEXTS or driver.controller_context not in GRAPH_CONTEXTS:
        raise refuse(f"c_t {driver.planner_context!r} / {driver.controller_context!r} is not carried by the nodes")
    files = getattr(driver, "files", None)   # drivers.learned.HrlConfig of a learned stack
    pred, planner, risk, ctrl = driver.prediction, driver.planner, driver.risk, driver.controller
    out: NodeParams = {n: {} for n in (PREDICTION_NODE, PLANNER_NODE, RISK_NODE, CONTROLLER_NODE)}

    stgat = str(files.stgat_weights) if pred.kind == "stgat" and files is not None and files.stgat_weights else ""
    out[PREDICTION_NODE].update(kind=pred.kind, T_f=pred.T_f, weights=stgat)

    if isinstance(planner, SACPlanner) and files is not None and planner.context == driver.planner_context:
        out[PLANNER_NODE].update(kind="sac", sac={"weights": str(files.planner_weights), "context": planner.context})
    elif isinstance(planner, PlannerStage) and planner.p == RulePlannerParams():
        out[PLANNER_NODE].update(kind=planner.kind)
    else:
        raise refuse(f"planner {type(planner).__name__} is not one planner_node hosts")
    out[PLANNER_NODE].update(period=planner.period, scenario=scenario)
    passer = getattr(planner, "passer", None)        # core.planning.blocked.BlockedLanePass or None
    if passer is not None and passer.p != PassParams():
        raise refuse("its blocked-lane pass parameters differ from planner_node's")
    out[PLANNER_NODE]["pass_blocked"] = passer is not None

    if risk.params != RiskParams():
        raise refuse("its risk parameters differ from risk_node's")
    out[RISK_NODE].update(T_f=risk.T_f, motion_check=bool(risk.motion_check),
                          crossing_check=bool(risk.crossing_check))
    guard = getattr(risk, "guard", None)          # core.anomaly.AnomalyGuard: the risk-constrained response
    out[RISK_NODE]["anomaly"] = ({"enabled": True, **dataclasses.asdict(guard.p)} if guard is not None
                                   else {"enabled": False})

    if isinstance(ctrl, WCSACController) and files is not None and ctrl.context == driver.controller_context \
            and dataclasses.replace(ctrl.p, aeb_time=0.0, stall_s=0.0, aeb_hold_s=0.0, aeb_hold_queue=False,
                                    breaker_reads_map=True, yield_gate_s=0.0) == WCSACControllerParams():
        out[CONTROLLER_NODE].update(kind="wcsac", wcsac={"weights": str(files.controller_weights),
                                                           "context": ctrl.context, "aeb_time": ctrl.p.aeb_time,
                                                           "stall_s": ctrl.p.stall_s, "aeb_hold_s": ctrl.p.aeb_hold_s,
                                                           "aeb_hold_queue": ctrl.p.aeb_hold_queue,
                                                           "breaker_reads_map": ctrl.p.breaker_reads_map,
                                                           "yield_gate_s": ctrl.p.yield_gate_s})
    elif isinstance(ctrl, ControllerStage) and (ctrl.p, ctrl.stanley, ctrl.speed.p) == (
            TrackerParams(), StanleyParams(), SpeedParams()):
        out[CONTROLLER_NODE].update(kind=ctrl.kind)
    else:
        raise refuse(f"controller {type(ctrl).__name__} is not one controller_node hosts")
    out[CONTROLLER_NODE]["scenario"] = scenario
    return out


def policy_params(policy: str, scenario: str, sensor: str = "front", options=None) -> NodeParams:
    """The stage nodes' parameters that make the graph run the in-process policy `policy`
    (config.GRAPH_POLICIES) in `scenario` with `sensor` (whose own weights a learned policy runs):
    stage_params of the driver make_driver builds. options: make_driver's policy options (e.g.
    {"risk_response": True}); one the nodes cannot host is refused by stage_params."""
    if policy not in GRAPH_POLICIES:
        raise ValueError(f"policy {policy!r} has no node graph; available: {', '.join(GRAPH_POLICIES)}")
    from ..drivers.registry import make_driver

    return stage_params(make_driver(policy, scenario=scenario, sensor=sensor, **(options or {})), scenario)
