"""risk_node: /planning/trajectory/points + /prediction/trajectories + /sim/ego/state + /perception/graph
(+ /sim/ego/route, /sim/ego/route_info with crossing_check) -> /risk/assessment.

Ego plan vs predicted neighbour boxes over the horizon (paper III-B, core.risk.RiskStage); with
motion_check the graph gives the constant-velocity boxes of the AEB check
(RiskAssessment.motion_conflict_time). anomaly.enabled: the risk-constrained response
(core.anomaly): vehicles that do not move as predicted are checked at constant velocity too; the
guard's state is on /diagnostics (watchdog/anomaly WARN naming the vehicles, anomaly/score).
crossing_check: the yield gate's gap test (RiskAssessment.crossing_conflict_time, the ego going on
along its route), for controller_node's wcsac.yield_gate_s; only with it is the route subscribed.
Only with one of the three is /perception/graph subscribed.
"""
from __future__ import annotations

import sys

from ...config import RISK_NODE
from ..codecs.perception import decode_graph
from ..codecs.planning import PlanCache
from ..codecs.prediction import decode_prediction
from ..codecs.records import as_cdr
from ..codecs.risk import encode_risk
from ..codecs.sim import decode_ego_state
from ..framesync import FrameSync
from ..node import RoutedPipelineNode, run_node
from ..params import build_stage, declare, declare_dataclass


class RiskNode(RoutedPipelineNode):
    NODE_NAME = RISK_NODE

    def __init__(self):
        super().__init__(self.NODE_NAME)
        from ...core.anomaly import AnomalyParams
        from ...core.risk import RiskParams, RiskStage
        from ...core.types import T_F

        T_f = declare(self, "T_f", T_F, "[frames] horizon checked (= the predictor's T_f)", lo=1, hi=500)
        params = declare_dataclass(self, "risk", RiskParams, "risk penalty", positive=("d_floor_m", "dt"))
        motion = declare(self, "motion_check", False, "compute motion_conflict_time (the AEB of controller_node's "
                         "wcsac.aeb_time needs it)")
        crossing = declare(self, "crossing_check", False, "compute crossing_conflict_time along the route (the "
                           "yield gate of controller_node's wcsac.yield_gate_s needs it)")
        anomaly_on = declare(self, "anomaly.enabled", False, "the risk-constrained response: check the constant-velocity "
                             "boxes of vehicles that do not move as predicted (core.anomaly)")
        anomaly = declare_dataclass(self, "anomaly", AnomalyParams, "anomaly guard",
                                    positive=("sigma0_m", "threshold", "sigma_speed_s", "hold_s", "inflate_m"))
        self.stage = build_stage("risk.dt", lambda: RiskStage(params=params, T_f=T_f, motion_check=motion,
                                                              anomaly=anomaly if anomaly_on else None,
                                                              crossing_check=crossing))
        self.episode = None
        self.pub = self.publisher("/risk/assessment")
        # the graph (its constant-velocity boxes) is only the AEB's: without it, not waited for
        needs_graph = self.stage.needs_graph
        routed = self.stage.crossing_check
        self.sync = FrameSync(("ego", "plan", "pred") + (("graph",) if needs_graph else ()), self.on_frame,
                              extra_ready=(lambda slot: self._route_for(slot["ego"]) is not None) if routed else None,
                              on_rewind=self._rewind, clock_ns=self.sim_clock_ns)
        if routed:
            self.subscribe_routes()
        self.subscribe("/sim/ego/state", decode_ego_state, lambda s, v: self.sync.put("ego", v.stamp_ns, v))
        self.subscribe("/planning/trajectory/points", PlanCache().decode,
                       lambda s, v: self.sync.put("plan", s, v))
        # validated on arrival; Prediction.t is set to the frame's exact time when the frame fires
        self.subscribe("/prediction/trajectories", lambda m: decode_prediction(m, t=0.0),
                       lambda s, v: self.sync.put("pred", s, v))
        if needs_graph:
            self.subscribe("/perception/graph", decode_graph,
                           lambda s, v: self.sync.put("graph", s, v))

    def on_frame(self, stamp_ns: int, slot) -> None:
        ego = slot["ego"]
        pred = slot["pred"]
        pred.t = ego.t
        if ego.episode != self.episode:
            self.stage.reset(self._route_for(ego).route if self.stage.crossing_check else None)
            self.episode = ego.episode
        risk = self.guarded(lambda: self.stage.step(slot["plan"], pred, ego.ego, slot.get("graph")))
        if risk is None:
            return
        self.pub.publish_value(stamp_ns, risk, as_cdr(encode_risk))
        self.diag.count("frames")
        guard = self.stage.guard
        if guard is not None:
            active = guard.active(ego.t)
            self.diag.values["anomaly/score"] = f"{guard.score:.2f}"
            self.diag.values["anomaly/vehicles"] = " ".join(map(str, active))
            self.diag.set_watchdog("anomaly", "WARN" if active else "OK",
                                   f"not moving as predicted: vehicle {', '.join(map(str, active))}" if active
                                   else "traffic moves as predicted")


def main(args=None) -> int:
    return run_node(RiskNode, args)


if __name__ == "__main__":
    sys.exit(main())
