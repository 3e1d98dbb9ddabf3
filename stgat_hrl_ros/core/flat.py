"""The `flat-sac` ablation's state: ego on the route + nearest neighbours, no hierarchy."""
from __future__ import annotations

from typing import Optional, Tuple

import numpy as np

from .control.tracker import tracking_errors
from .frenet import FrenetFrame, RouteFollower
from .perception.features import Graph
from .planning.rule import PlannerStage
from .planning.sac_planner import yield_features, yield_zones
from .prediction.context import MLP_K, MLP_OBJ_FEATS, neighbour_features
from .types import EGO, MAX_STEER, SCENARIO_INDEX, V_SCALE, Route

# ------------------------------------------------------------------------------------ flat policy
FLAT_FIELDS = ("v", "d", "phi", "d_pre", "phi_pre", "kappa", "kappa_pre", "steer", "progress",
               "remaining", "v_curve", "yield_dist", "in_yield_zone", "signal_left", "signal_right",
               "scenario_roundabout", "scenario_fiveway")


def flat_state(frame: FrenetFrame, route: Route, scenario: str, ego: np.ndarray, graph: Graph,
               v_curve: float, s_hint: Optional[float]) -> np.ndarray:
    """Observation of the `flat-sac` ablation: ego state on its route (like s^p and s^c, but w.r.t.
    the route centre line) + nearest-neighbour features (the `mlp` context)."""
    x, y, yaw, v = (float(ego[EGO[k]]) for k in ("x", "y", "yaw", "speed"))
    s, d, phi, d_pre, phi_pre = tracking_errors(frame, x, y, yaw, v, preview_s=1.0, s_hint=s_hint)
    L = frame.length
    yd, inside = yield_features(yield_zones(route), s, 50.0)
    sc = np.zeros(2)
    sc[SCENARIO_INDEX[scenario]] = 1.0
    base = np.array([
        v / V_SCALE, np.clip(d / 2.0, -5, 5), phi, np.clip(d_pre / 2.0, -5, 5), phi_pre,
        np.clip(float(frame.curvature_at(s)) * 5.0, -2, 2),
        np.clip(float(frame.curvature_at(s + max(v, 3.0))) * 5.0, -2, 2), ego[EGO["steer"]] / MAX_STEER,
        s / max(L, 1.0), (L - s) / 100.0, v_curve / V_SCALE, yd, inside, float(route.turn > 0),
        float(route.turn < 0), *sc,
    ])
    return np.concatenate([base, neighbour_features(graph)]).astype(np.float32)


class FlatObserver:
    """flat_state frame after frame: the ego followed along its route, and the rule planner's
    curve-limited speed as v_curve. The one definition of what the flat policy sees, for the
    training env (training.envs.FlatEnv) and the driver (drivers.learned.FlatSacDriver)."""

    def __init__(self, scenario: str):
        self.scenario = scenario
        self._rule = PlannerStage("rule", period=1)
        self.route: Optional[Route] = None
        self.follow: Optional[RouteFollower] = None

    def reset(self, route: Route, scenario: Optional[str] = None) -> None:
        self.route, self.follow = route, RouteFollower(route.centerline)
        self.scenario = scenario or self.scenario
        self._rule.reset(route)

    def __call__(self, ego: np.ndarray, graph: Graph) -> Tuple[np.ndarray, float]:
        """(observation, v_curve [m/s]) for the ego now."""
        s = self.follow.s(ego[[EGO["x"], EGO["y"]]])
        v_curve = self._rule.target_speed(s)
        return flat_state(self.follow.frame, self.route, self.scenario, ego, graph, v_curve, s), v_curve


FLAT_OBS_DIM = len(FLAT_FIELDS) + MLP_K * MLP_OBJ_FEATS
