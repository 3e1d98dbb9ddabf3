"""The speed a lane lets the ego drive, from what perception sees: the input of r_lane2 (eq. 11).

The paper's r_lane2 "rewards necessary lane changes, determined by the variation in vehicle
speed", with a threshold that keeps the ego in its lane while traffic flows smoothly. The speed
change the ego itself achieves over one 0.5 s decision cannot carry that (a 2 m/s gain in 0.5 s
needs 4 m/s^2 while plans are capped at 2.5 m/s^2, so every change would be penalised); what a
lane change gains is the speed the *target lane* allows against the speed the *current lane*
allows. A lane allows the speed limit, or less behind a leader: the leader's speed along the
route plus what closing the gap to a standstill distance over `headway_s` adds.
"""
from __future__ import annotations

import numpy as np

from ..frenet import FrenetFrame
from ..perception.features import FEAT, Graph


def achievable_speed(frame: FrenetFrame, graph: Graph, s_ego: float, d_lane: float, lane_width: float,
                     v_max: float, lookahead_m: float = 50.0, headway_s: float = 4.0, standstill_m: float = 5.0,
                     max_heading_diff: float = np.pi / 4) -> float:
    """[m/s] speed the lane centred at lateral offset d_lane [m] (Frenet, left +) allows the ego at
    route position s_ego [m], given the perceived vehicles of the current frame of `graph`.

    Leaders: vehicles within half a lane of d_lane, 0 < s - s_ego <= lookahead_m [m] ahead along
    the route, driving the route's way (heading within max_heading_diff of the route's) — crossing
    traffic is the risk module's business, not a lane's speed."""
    feats, mask = graph.feats[-1], graph.mask[-1]
    best = float(v_max)
    for j in range(1, feats.shape[0]):          # row 0 is the ego
        if not mask[j]:
            continue
        x, y, yaw, vx, vy = (float(feats[j, FEAT[k]]) for k in ("x", "y", "yaw", "vx", "vy"))
        s, d = frame.to_frenet(np.array([x, y]), s_hint=s_ego, window=(-5.0, lookahead_m + 10.0))
        s, d = float(s), float(d)
        gap = s - s_ego
        if not (0.0 < gap <= lookahead_m) or abs(d - d_lane) >= 0.5 * lane_width:
            continue
        h = frame.heading_at(s)
        if abs((yaw - h + np.pi) % (2 * np.pi) - np.pi) > max_heading_diff:
            continue
        v_along = max(vx * np.cos(h) + vy * np.sin(h), 0.0)
        best = min(best, v_along + max(gap - standstill_m, 0.0) / headway_s)
    return best


def lane_speed_gain(frame: FrenetFrame, graph: Graph, s_ego: float, d_from: float, d_to: float, lane_width: float,
                    v_max: float) -> float:
    """[m/s] achievable_speed of the lane at d_to minus that of the lane at d_from (r_lane2's speed gain)."""
    return (achievable_speed(frame, graph, s_ego, d_to, lane_width, v_max)
            - achievable_speed(frame, graph, s_ego, d_from, lane_width, v_max))
