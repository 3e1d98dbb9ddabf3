"""Safety shields behind the learned controller: the AEB override on the ego's current motion
and the StallBreaker that ends standoffs where traffic yields to the ego."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..frenet import RouteFollower
from ..risk import A_LAUNCH, crossing_time
from ..types import CMD, EGO, MAX_ACCEL, MAX_BRAKE
from .tracker import stop_short_accel


def aeb_override(cmd: np.ndarray, v: float, t_hit: float, aeb_time: float, margin: float) -> bool:
    """AEB shield for a learned driver (a safety layer, cf. Dalal et al. 2018 / shielding): when
    the ego's current motion meets a predicted box in t_hit < aeb_time [s], the command's steering
    is kept and its pedals become the stop-short brake (in place). Returns whether it acted."""
    if not (aeb_time > 0 and t_hit < aeb_time):
        return False
    a = stop_short_accel(v, t_hit, margin)
    cmd[CMD["throttle"]] = 0.0
    cmd[CMD["brake"]] = max(float(cmd[CMD["brake"]]), min(1.0, -a / MAX_BRAKE))
    return True


class _RouteShield:
    """What the StallBreaker and the YieldGate share: they follow the ego along its route (a
    core.frenet.RouteFollower, which one controller gives both) and read the route's yield zones
    (the map). `enabled` decides whether reset keeps the follower."""

    enabled = False

    def _reset_route(self, route: Optional[RouteFollower], yield_zones) -> None:
        self._route = route if self.enabled else None
        self._zones = sorted((float(s0), float(s1)) for s0, s1 in yield_zones)

    def _route_s(self, ego: np.ndarray) -> float:
        """[m] the ego's arc length along the route now."""
        return self._route.s(ego[[EGO["x"], EGO["y"]]])


@dataclass
class StallBreakerParams:
    stall_s: float = 0.0       # [s] at rest (< STALL_V) this long before a release; 0 = off
    hold_s: float = 3.0        # [s] longest creep per release
    v_creep: float = 3.0       # [m/s] the creep ends at this speed (the driver has the car again)
    approach_m: float = 30.0   # [m] never released this close before a yield zone: waiting there is the rule
    a_creep: float = A_LAUNCH  # [m/s^2] creep acceleration = the launch the AEB's motion check assumes

    def __post_init__(self):
        for name in ("stall_s", "hold_s", "v_creep", "approach_m", "a_creep"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be a finite value >= 0, got {v!r}")
        if self.a_creep > MAX_ACCEL:
            raise ValueError(f"a_creep must be <= MAX_ACCEL ({MAX_ACCEL} m/s^2), got {self.a_creep!r}")


class StallBreaker(_RouteShield):
    """Standoff release for a learned driver behind the AEB shield (section "Deadlocks" of the
    README). A standoff: the ego stands (< STALL_V) for `stall_s` although its plan asks to move
    (max plan speed >= PLAN_GO_V), the AEB is quiet and the ego's launch motion (motion_poses: the
    AEB's view) meets no predicted or constant-velocity box in the whole horizon, and it is not in
    the last `approach_m` before a zone where it must yield (a wait at a stop line is no standoff,
    however long). This happens where traffic yields to the ego (the ego has the right of way, or
    already stands inside a junction) and the learned controller keeps braking for a conflict its
    plan predicts: both wait for each other for ever. The breaker then overrides the pedals with
    a creep at `a_creep` (steering stays the driver's) for up to `hold_s` or until `v_creep`; any
    objection (AEB, a box on the launch motion, a yield approach, the plan stopping) ends it.
    Deterministic: state is the stall clock and the release deadline, both reset per episode."""

    STALL_V = 0.3     # [m/s] "standing"
    PLAN_GO_V = 2.0   # [m/s] the plan asks to move

    def __init__(self, params: StallBreakerParams = StallBreakerParams(), dt: float = 0.1):
        self.p, self.dt = params, dt
        self.reset(None, [])

    @property
    def enabled(self) -> bool:
        return self.p.stall_s > 0.0

    def reset(self, route: Optional[RouteFollower], yield_zones) -> None:
        """route: the episode's route to follow (None: no route, the shield is idle); yield_zones:
        [(s_start, s_end)] [m] along it."""
        self._reset_route(route, yield_zones)
        self._stall, self._until = 0.0, -np.inf
        self.releases = 0

    def apply(self, cmd: np.ndarray, t: float, ego: np.ndarray, plan_v_max: float,
              motion_conflict_time: float, aeb_active: bool) -> bool:
        """Update the stall clock and, in a standoff, replace cmd's pedals by the creep (in place).
        t [s], plan_v_max [m/s], motion_conflict_time [s] (RiskAssessment's). Returns whether it acted."""
        if self._route is None:
            return False
        v = float(ego[EGO["speed"]])
        self._stall = self._stall + self.dt if v < self.STALL_V else 0.0
        s = self._route_s(ego)
        approaching = any(s0 - self.p.approach_m <= s < s0 for s0, _ in self._zones)
        free = not aeb_active and not np.isfinite(motion_conflict_time)
        if not (free and plan_v_max >= self.PLAN_GO_V and not approaching and v < self.p.v_creep):
            self._until = min(self._until, t)       # any objection ends a creep
            return False
        if self._stall >= self.p.stall_s and t >= self._until:
            self._until = t + self.p.hold_s
            self.releases += 1
        if t >= self._until:
            return False
        cmd[CMD["throttle"]] = max(float(cmd[CMD["throttle"]]), self.p.a_creep / MAX_ACCEL)
        cmd[CMD["brake"]] = 0.0
        return True


@dataclass
class YieldGateParams:
    gap_s: float = 0.0         # [s] a crossing conflict sooner than this after the ego would have
                               #     cleared the junction holds it before the zone; 0 = off
    margin_m: float = 1.0      # [m] the ego's front stops this far before the zone's start
    approach_m: float = 30.0   # [m] the gate looks at a zone from this far before its start
    a_max: float = 5.0         # [m/s^2] a stop before the zone needs more than this: committed, the AEB's case
    a_comf: float = 2.0        # [m/s^2] the approach speed under a held gate: sqrt(2 a_comf distance)

    def __post_init__(self):
        for name in ("gap_s", "margin_m", "approach_m", "a_max", "a_comf"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be a finite value >= 0, got {v!r}")
        if self.gap_s > 0.0 and not (self.a_max > 0.0 and self.a_comf > 0.0):
            raise ValueError("a yield gate needs a_max > 0 and a_comf > 0")


class YieldGate(_RouteShield):
    """Gap acceptance at a yield line for a learned driver (Autoware's intersection module does the
    same: stop at the line while a collision is predicted on the ego's path through the junction).
    An AEB stops the car short of the conflict point, which at a junction lies inside the priority
    lane; this gate stops it at the line. Before the ego's front reaches a zone where it must yield
    (the route's map, as the StallBreaker reads it), the ego is held short of the zone while the risk
    stage's crossing check (RiskAssessment.crossing_conflict_time: the ego going on along its route
    now, core.risk.route_poses) meets a predicted or constant-velocity box sooner than `gap_s` after
    the ego, going on so, would have its rear out of the junction (the run of yield zones that starts
    there; core.risk.crossing_time). A car standing on the way through
    (RiskAssessment.crossing_conflict_standing) holds the ego whenever the check meets it: entering
    then means stopping inside the zone, behind it. A hold, once begun, lasts until the check is
    clear or the ego stands at the line with no conflict within that limit and none with a standing
    car (yield means stop, then look again). Under a held gate the pedals become a stop-short brake
    when the ego is faster than sqrt(2 a_comf distance), and the throttle is cut to the creep
    (A_LAUNCH) otherwise, so the ego still rolls up to the line. Once the front is in a zone, or a
    first stop before it would need more than `a_max` (a hold under way: more than MAX_BRAKE to stop
    before the zone itself), the gate lets go (the AEB stays). Deterministic; its state is the route
    position and the zone it holds for."""

    def __init__(self, params: YieldGateParams = YieldGateParams()):
        self.p = params
        self.reset(None, [])

    @property
    def enabled(self) -> bool:
        return self.p.gap_s > 0.0

    def reset(self, route: Optional[RouteFollower], yield_zones) -> None:
        """route: the episode's route to follow (None: no route, the shield is idle); yield_zones:
        [(s_start, s_end)] [m] along it."""
        self._reset_route(route, yield_zones)
        self._held = None
        self.holds = 0          # frames held this episode
        self.active = False

    def _junction_end(self, s0: float) -> float:
        """[m] where the run of yield zones that starts with the one at s0 ends: zones that overlap
        or follow within GATE_CHAIN_M are one junction to cross."""
        end = s0
        for a, b in self._zones:
            if a >= s0 and a <= end + GATE_CHAIN_M:
                end = max(end, b)
        return end

    def apply(self, cmd: np.ndarray, ego: np.ndarray, crossing_conflict_time: float,
              crossing_conflict_standing: bool = False) -> bool:
        """Hold the ego short of the next yield zone while its crossing conflicts (cmd in place).
        crossing_conflict_standing: that conflict's vehicle stands (RiskAssessment's): the way
        through is blocked, whenever the ego would meet it. Returns whether it acted."""
        self.active = False
        if self._route is None:
            return False
        front = self._route_s(ego) + 0.5 * float(ego[EGO["length"]])
        if any(s0 <= front <= s1 for s0, s1 in self._zones):
            return False            # inside a zone already: a stop here would stand in its lanes
        ahead = [s0 for s0, _ in self._zones if front < s0 <= front + self.p.approach_m]
        if not ahead:
            return False
        v = max(float(ego[EGO["speed"]]), 0.0)
        blocked = bool(crossing_conflict_standing) and np.isfinite(crossing_conflict_time)
        # the gap: no conflict until gap_s after the ego, going on as the crossing check assumes,
        # has its rear out of the junction (the zones that follow one another from this one)
        limit = crossing_time(self._junction_end(ahead[0]) - front + float(ego[EGO["length"]]), v) + self.p.gap_s
        if self._held == ahead[0]:
            # a hold under way ends when the check is clear, or, once the ego stands at the line, when
            # its conflict is no sooner than the limit and not a standing car: slowing down makes the
            # crossing model arrive later, so a moving ego's conflict slips past the limit without
            # any gap opening
            release = not np.isfinite(crossing_conflict_time) or (
                v < GATE_STAND_V and crossing_conflict_time >= limit and not blocked)
        else:
            release = not (crossing_conflict_time < limit or blocked)
        if release:
            self._held = None
            return False
        room = ahead[0] - front - v * GATE_LAG_S              # [m] to the zone once the brake acts
        dist = max(room - self.p.margin_m, 0.0)               # to where the front should stop
        a_stop = v * v / (2.0 * max(dist, 0.05))
        # a first hold must be a stop short of the margin within a_max; a hold under way brakes up to
        # the limit, into the margin if need be, and lets go only when even that cannot stop the ego
        # before the zone
        if self._held == ahead[0]:
            if v * v > 2.0 * MAX_BRAKE * max(room, 0.0):
                self._held = None
                return False
        elif a_stop > self.p.a_max:
            return False
        self._held = ahead[0]
        if v * v > 2.0 * self.p.a_comf * dist:
            cmd[CMD["throttle"]] = 0.0
            cmd[CMD["brake"]] = max(float(cmd[CMD["brake"]]), min(1.0, a_stop / MAX_BRAKE))
        else:
            cmd[CMD["throttle"]] = min(float(cmd[CMD["throttle"]]), A_LAUNCH / MAX_ACCEL)
            if dist <= 0.0:
                cmd[CMD["throttle"]] = 0.0
                cmd[CMD["brake"]] = max(float(cmd[CMD["brake"]]), GATE_HOLD_BRAKE)
        self.holds += 1
        self.active = True
        return True


GATE_CHAIN_M = 3.0       # [m] yield zones this close one after another are crossed as one junction
GATE_STAND_V = 0.5       # [m/s] "standing at the line": a held gate decides again on the gap from here
GATE_LAG_S = 0.2         # [s] the brake's response time: the stop distance is counted from where the car is then
GATE_HOLD_BRAKE = 0.25   # [x 8 m/s^2] the brake that keeps the ego standing at the line (as the AEB hold's)
