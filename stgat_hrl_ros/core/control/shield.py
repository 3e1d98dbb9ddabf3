"""Safety shields behind the learned controller: the AEB override on the ego's current motion
and the StallBreaker that ends standoffs where traffic yields to the ego."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..frenet import FrenetFrame
from ..risk import A_LAUNCH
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


class StallBreaker:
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

    def reset(self, centerline: Optional[np.ndarray], yield_zones) -> None:
        """centerline: (M, 2) [m] of the route; yield_zones: [(s_start, s_end)] [m] along it."""
        self._frame = FrenetFrame(centerline) if centerline is not None and self.enabled else None
        self._zones = list(yield_zones)
        self._stall, self._until, self._s = 0.0, -np.inf, None
        self.releases = 0

    def apply(self, cmd: np.ndarray, t: float, ego: np.ndarray, plan_v_max: float,
              motion_conflict_time: float, aeb_active: bool) -> bool:
        """Update the stall clock and, in a standoff, replace cmd's pedals by the creep (in place).
        t [s], plan_v_max [m/s], motion_conflict_time [s] (RiskAssessment's). Returns whether it acted."""
        if self._frame is None:
            return False
        v = float(ego[EGO["speed"]])
        self._stall = self._stall + self.dt if v < self.STALL_V else 0.0
        s, _ = self._frame.to_frenet(ego[[EGO["x"], EGO["y"]]], s_hint=self._s)
        self._s = s = float(s)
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
