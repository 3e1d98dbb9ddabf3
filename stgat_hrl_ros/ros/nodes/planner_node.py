"""planner_node: /sim/ego/state + /sim/ego/route(+_info) + /prediction/latent (+ /perception/graph with
pass_blocked) -> /planning/trajectory/points
(exact record, consumed by risk + controller) and /planning/trajectory (nav_msgs/Path, time-stamped poses).

kind: rule (rule-based Frenet planner) | sac (the trained SAC planner, core.planning.sac_planner:
`sac.weights`, '' = the packaged weights for `scenario` and `sac.context`; c_t is /prediction/latent). Replans every
`period` frames; the held plan is re-published each frame with that frame's stamp.
pass_blocked: the planner passes a vehicle that blocks the route lane in the lane beside it
(core.planning.blocked, parameters `pass.*`); it then also waits for each frame's /perception/graph.
"""
from __future__ import annotations

import sys

from ...config import PLANNER_NODE
from ..codecs.perception import decode_graph
from ..codecs.planning import encode_plan, encode_plan_path
from ..codecs.prediction import decode_latent
from ..codecs.records import as_cdr
from ..codecs.sim import decode_ego_state
from ..diagnostics import report_weights
from ..framesync import FrameSync
from ..node import RoutedPipelineNode, run_node
from ..params import build_stage, declare, declare_dataclass, declare_learned


class PlannerNode(RoutedPipelineNode):
    NODE_NAME = PLANNER_NODE

    def __init__(self):
        super().__init__(self.NODE_NAME)
        from ...core.planning.rule import PlannerStage, RulePlannerParams

        kind = declare(self, "kind", "rule", "planner", choices=("rule", "sac"))
        period = declare(self, "period", 5, "[frames] replanning period", lo=1, hi=1000)
        params = declare_dataclass(self, "rule", RulePlannerParams, "rule-based planner",
                                   positive=("horizon", "lat_accel_max", "preview"))
        pass_blocked = declare(self, "pass_blocked", False, "pass a vehicle that blocks the route lane in the lane "
                               "beside it (core.planning.blocked; needs a sensor that sees that lane behind)")
        from ...core.planning.blocked import BlockedLanePass, PassParams

        pass_params = declare_dataclass(self, "pass", PassParams, "blocked-lane pass")
        learned = declare_learned(self, "sac", "stgat")
        if kind == "sac":
            from ...drivers.learned import load_sac_planner

            self.stage = build_stage("sac.weights", lambda: load_sac_planner(
                learned["scenario"], learned["context"], learned["weights"] or None, period=period))
        else:
            self.stage = build_stage("kind", lambda: PlannerStage(kind, period=period, params=params))
        self.stage.passer = BlockedLanePass(pass_params) if pass_blocked else None
        report_weights(self.diag, self.stage)
        self.episode = None
        self.path_cache: dict = {}
        self.pub_points = self.publisher("/planning/trajectory/points")
        self.pub_path = self.publisher("/planning/trajectory", data=False)
        inputs = ("ego", "latent", "graph") if pass_blocked else ("ego", "latent")
        self.sync = FrameSync(inputs, self.on_frame,
                              extra_ready=lambda slot: self._route_for(slot["ego"]) is not None,
                              on_rewind=self._rewind, clock_ns=self.sim_clock_ns)
        self.subscribe_routes()
        self.subscribe("/sim/ego/state", decode_ego_state, lambda s, v: self.sync.put("ego", v.stamp_ns, v))
        self.subscribe("/prediction/latent", decode_latent,
                       lambda s, v: self.sync.put("latent", s, v))
        if pass_blocked:
            self.subscribe("/perception/graph", decode_graph, lambda s, g: self.sync.put("graph", s, g))

    def on_frame(self, stamp_ns: int, slot) -> None:
        ego = slot["ego"]
        if ego.episode != self.episode:
            self.stage.reset(self._route_for(ego).route)
            self.episode = ego.episode
            self.path_cache.clear()
        plan = self.guarded(lambda: self.stage.step(ego.t, ego.ego, slot["latent"], graph=slot.get("graph")))
        if plan is None:
            return
        self.pub_points.publish_value(stamp_ns, plan, as_cdr(encode_plan))
        self.diag.count("frames")
        if self.pub_path.get_subscription_count() > 0:  # RViz's Path: built only for a listener (~0.5 ms)
            self.pub_path.publish(encode_plan_path(stamp_ns, ego.t, plan, cache=self.path_cache))


def main(args=None) -> int:
    return run_node(PlannerNode, args)


if __name__ == "__main__":
    sys.exit(main())
