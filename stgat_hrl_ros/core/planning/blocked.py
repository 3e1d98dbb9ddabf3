"""Passing a blocked lane: a vehicle that stands in the route lane ahead for no visible reason (a
breakdown, not a queue or a wait at a yield line) is passed in a same-direction lane beside the
route's (Route.adjacent_lanes), when the part of that lane the ego can see is free.

The paper names the deadlock behind such a vehicle among its framework's limits; the learned
planner never met one in training (the stress suite's `stalled`, sim/stress.py). This layer sits
on top of either planner (rule or SAC) and only moves its lateral end point (and caps its speed)
while a pass lasts; everything else -- the risk check of the plan, the controller, the AEB --
works on the plan as always. It reads the map's adjacent lanes and conflict zones, so the mapless
policy does not get it. Whether the lane beside is free is judged from what the sensor sees: the
surround rig sees that lane behind the ego, the paper's front camera does not, and there the pass
relies on traffic from behind reacting to the ego moving over (docs/FINDINGS.md section 22 measures
both; drivers.registry turns it on by default with either rig).

Per planning step, from the perceived graph (what the ego's sensor sees, with track memory):
- blocker: a vehicle in the route lane (|d| < half a lane), 2-30 m ahead (centre to centre),
  slower than `stopped_mps` for at least `blocked_s`, with no vehicle within `queue_gap_m` ahead
  of it in the lane (it is not waiting behind a leader) and no conflict zone of the route from
  `zone_back_m` behind it to `zone_ahead_m` ahead of it (it is not waiting to merge or cross);
  while such a vehicle has stood for less than that, or the lane beside is not free, the speed
  is capped so that the ego stops `hold_gap_m` behind it (the room a pass needs: a car cannot
  move over 4 m in less; plans say "hold" while that cap binds, plan_manoeuvre);
- target lane: an adjacent lane covering the ego's position up to the blocker's plus the return
  distance; free when no perceived vehicle is in it from `free_behind_m` behind the ego to
  `free_ahead_m` past the blocker's front, and none behind closes in on the ego within `free_ttc_s`;
- the pass: lateral end point on the adjacent lane's centre, speed at most `pass_speed_mps` (and
  while not yet `over_m` from that lane's centre, at most the gap to the blocker's rear over the
  planner's `lateral_s`, so the move over ends before the ego gets there), until the ego's rear is
  `back_after_m` past the blocker's front; then the route lane again, still at most
  `pass_speed_mps` until the ego is back in it.
  A pass that has not yet started to move over (ego within 1 m of the route lane) is called off
  when the target lane stops being free.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Optional, Tuple

import numpy as np

from ..frenet import FrenetFrame
from ..perception.features import FEAT, Graph
from ..types import EGO_LENGTH_M, Route


@dataclass
class PassParams:
    stopped_mps: float = 0.5      # [m/s] a vehicle slower than this stands
    blocked_s: float = 1.5        # [s] standing this long (perceived) in the route lane ahead: a blocker
    hold_gap_m: float = 8.0       # [m] until then (or while the lane beside is not free) the ego keeps
    hold_decel_mps2: float = 2.0  #     this gap to its rear, slowing at most at this rate
    ahead_min_m: float = 2.0      # [m] its distance ahead along the route (centre to centre) ...
    ahead_max_m: float = 30.0     # [m] ... at least and at most
    queue_gap_m: float = 12.0     # [m] a vehicle this close ahead of it in the lane: a queue, not a blocker
    zone_back_m: float = 5.0      # [m] a conflict zone starting from this far behind it ...
    zone_ahead_m: float = 12.0    # [m] ... to this far ahead of it: it waits there, no blocker
    free_behind_m: float = 10.0   # [m] target lane free from this far behind the ego ...
    free_ahead_m: float = 12.0    # [m] ... to this far past the blocker's front
    free_ttc_s: float = 4.0       # [s] a vehicle behind in the target lane closing in sooner: not free
    pass_speed_mps: float = 4.0   # [m/s] speed cap while passing
    back_after_m: float = 2.0     # [m] the ego's rear this far past the blocker's front: back in lane
    lateral_s: float = 3.0        # [s] the planner's lateral move (its horizon)
    over_m: float = 1.5           # [m] this close to the adjacent lane's centre: moved over
    rear_margin_m: float = 2.0    # [m] kept to the blocker's rear while moving over
    crawl_mps: float = 1.0        # [m/s] the least speed cap while moving over


def plan_manoeuvre(passer: Optional["BlockedLanePass"]) -> str:
    """A planner's plan's manoeuvre (core.planning.trajectory.MANOEUVRES) with this pass layer (or
    none): "pass" from the move over until the ego is back in the route lane; "hold" while the
    layer's cap (stop `hold_gap_m` behind a vehicle that may block the lane) is below the
    planner's own speed; else "route"."""
    if passer is None:
        return "route"
    return "pass" if passer.passing is not None else "hold" if passer.holding else "route"


class BlockedLanePass:
    """step(t, ego_s, ego_d, graph) -> (d_end override or None, speed cap or None), each applied
    by the planner when not None."""

    def __init__(self, params: PassParams = PassParams()):
        self.p = params
        self.route: Optional[Route] = None
        self.frame: Optional[FrenetFrame] = None
        self.standing_since: Dict[int, float] = {}
        self.passing: Optional[dict] = None      # {id, s_front, offset}
        self.passes = 0
        self.holding = False                     # the last adjust's cap kept the hold gap (plan_manoeuvre)

    def reset(self, route: Route, frame: Optional[FrenetFrame] = None) -> None:
        self.route, self.frame = route, frame or FrenetFrame(route.centerline)
        self.standing_since.clear()
        self.passing = None
        self.holding = False

    def _others(self, graph: Graph, s_ego: float):
        """(id, s, d, v along the route, length) of every vehicle perceived at the newest frame."""
        feats, mask = graph.feats[-1], graph.mask[-1]
        out = []
        for j in range(1, feats.shape[0]):            # row 0 is the ego
            if not mask[j]:
                continue
            x, y, vx, vy = (float(feats[j, FEAT[k]]) for k in ("x", "y", "vx", "vy"))
            s, d = self.frame.to_frenet(np.array([x, y]), s_hint=s_ego, window=(-40.0, 60.0))
            h = self.frame.heading_at(float(s))
            out.append((int(graph.ids[j]), float(s), float(d), vx * np.cos(h) + vy * np.sin(h),
                        float(graph.sizes[j, 0]) if graph.sizes is not None else EGO_LENGTH_M))
        return out

    def _lane_at(self, s0: float, s1: float) -> Optional[float]:
        for lane in self.route.adjacent_lanes:
            if lane.s_start <= s0 and s1 <= lane.s_end:
                return float(lane.offset)
        return None

    def _free(self, others, s_ego: float, s_front: float, offset: float) -> bool:
        """The lane at `offset` is free for a pass of a blocker whose front is at s_front (the same
        window to start a pass and to call it off, or a car at its edge starts and stops it)."""
        p, half = self.p, 0.5 * self.route.lane_width
        for _, s, d, v, _ in others:
            if abs(d - offset) >= half:
                continue
            if s_ego - p.free_behind_m <= s <= s_front + p.free_ahead_m:
                return False
            if s < s_ego - p.free_behind_m and v > 0.1 and (s_ego - s) / v < p.free_ttc_s:
                return False
        return True

    def step(self, t: float, s_ego: float, d_ego: float, graph: Optional[Graph]
             ) -> Tuple[Optional[float], Optional[float]]:
        if self.route is None or graph is None or not self.route.adjacent_lanes:
            return None, None
        p, half = self.p, 0.5 * self.route.lane_width
        others = self._others(graph, s_ego)
        seen = set()
        for vid, s, d, v, _ in others:       # standing timers of vehicles in the route lane
            if abs(d) < half and abs(v) < p.stopped_mps:
                self.standing_since.setdefault(vid, t)
                seen.add(vid)
        for vid in list(self.standing_since):
            if vid not in seen:
                del self.standing_since[vid]
        if self.passing is not None:
            ps = self.passing
            if ps["back"]:                           # returning: slow until in the route lane again
                if abs(d_ego) < 0.5:
                    self.passing = None
                    return None, None
                return 0.0, p.pass_speed_mps
            if s_ego - 0.5 * EGO_LENGTH_M > ps["s_front"] + p.back_after_m:
                ps["back"] = True                    # past it: back to the route lane
                return 0.0, p.pass_speed_mps
            if abs(d_ego) < 1.0 and not self._free(others, s_ego, ps["s_front"], ps["offset"]):
                self.passing = None                  # not yet moved over and the lane filled: wait
                return None, None
            return ps["offset"], self._out_speed(s_ego, d_ego, ps)
        blocker = self._blocker(others, s_ego)
        if blocker is None:
            return None, None
        vid, s_b, length = blocker
        s_front = s_b + 0.5 * length
        offset = self._lane_at(s_ego, s_front + p.back_after_m + EGO_LENGTH_M)
        if offset is None:
            return None, None
        # a standing vehicle ahead that may be a blocker: keep the room a pass needs behind it
        room = s_b - 0.5 * length - (s_ego + 0.5 * EGO_LENGTH_M) - p.hold_gap_m
        v_hold = float(np.sqrt(2.0 * p.hold_decel_mps2 * max(room, 0.0)))
        if t - self.standing_since[vid] < p.blocked_s - 1e-9 or not self._free(others, s_ego, s_front, offset):
            return None, v_hold
        self.passing = {"id": vid, "s_front": s_front, "s_rear": s_b - 0.5 * length, "offset": offset, "back": False}
        self.passes += 1
        return offset, self._out_speed(s_ego, d_ego, self.passing)

    def adjust(self, t: float, s_ego: float, d_ego: float, graph: Optional[Graph], d_end: float,
               v_target: float) -> Optional[Tuple[float, float]]:
        """A planner's (d_end, v_target) with this step's override and speed cap applied, or None
        when the pass changes neither (the planner's choice stands as it was)."""
        d_over, v_cap = self.step(t, s_ego, d_ego, graph)
        self.holding = d_over is None and v_cap is not None and v_cap < v_target
        if d_over is None and v_cap is None:
            return None
        return (d_end if d_over is None else d_over), (v_target if v_cap is None else min(v_target, v_cap))

    def _out_speed(self, s_ego: float, d_ego: float, ps: dict) -> float:
        """Speed cap while moving over: the plan's lateral move takes its horizon (`lateral_s`)
        whatever the speed, so the ego may cover only the gap to the blocker's rear in that time
        until it is most of the way over."""
        p = self.p
        if abs(d_ego - ps["offset"]) <= p.over_m:
            return p.pass_speed_mps
        gap = ps["s_rear"] - (s_ego + 0.5 * EGO_LENGTH_M) - p.rear_margin_m
        return float(np.clip(gap / p.lateral_s, p.crawl_mps, p.pass_speed_mps))

    def _blocker(self, others, s_ego: float) -> Optional[Tuple[int, float, float]]:
        """The nearest vehicle ahead in the route lane if it stands with no leader and no zone near
        it (how long it has stood is the caller's test)."""
        p, half = self.p, 0.5 * self.route.lane_width
        lane = sorted((s, vid, v, length) for vid, s, d, v, length in others if abs(d) < half)
        for k, (s, vid, v, length) in enumerate(lane):
            if not (p.ahead_min_m <= s - s_ego <= p.ahead_max_m):
                continue
            if vid not in self.standing_since:
                return None                  # the nearest one ahead decides: it moves
            if any(0.0 < s2 - s <= p.queue_gap_m for s2, *_ in lane[k + 1:]):
                return None                  # it waits behind a leader
            if any(z.s_start >= s - p.zone_back_m and z.s_start <= s + p.zone_ahead_m
                   or z.s_start <= s <= z.s_end for z in self.route.conflict_zones):
                return None                  # it waits at a zone
            return vid, s, length
        return None
