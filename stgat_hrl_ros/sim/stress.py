"""Traffic stresses: seeded, parameterised departures from the well-behaved background traffic.

    stress = make_traffic_stress({"violators": 0.1, "stalled": 0.5}, seed=100003)
    env = make_env("roundabout", stress={"violators": 0.1})          # the env builds it per episode

- `violators=p` (share in [0, 1]): each vehicle is, with p at spawn, a violator: it ignores
  priority and gap acceptance at conflict zones (it never stops at a stop line for a conflict);
  it still follows its leader, brakes for the ego in its path and, once committed, stops before
  a zone that is physically occupied in front of it.
- `hard_brake=p` (rate >= 0 per vehicle and minute): a moving vehicle (> 2 m/s) starts an event
  with p dt / 60 per frame (Poisson, p per minute on average): it brakes at 6-8 m/s^2 (uniform per
  event) for 1-2 s (uniform) without cause (never less than its IDM asks for), stays stopped if
  it reaches 0, then resumes.
- `stalled=p` (probability in [0, 1] per episode): a broken-down vehicle (speed 0 for the whole
  episode) stands on the ego's entry lane 25-35 m ahead of the ego's start (15-25 m before the
  junction), so the lane is blocked: getting past needs a lane change / waiting for a gap in the
  other lane. Traffic alone (no ego): on a random route's entry lane. It takes no moving
  vehicle's place (the concurrency target grows by one). Per episode (`report`): `passed` (got
  by without standing behind it), `waited` (stood >= 1 s within 25 m behind it, then got by),
  `deadlock` (timeout behind it), `collision` / `other` (the episode ended otherwise first).
- `speeders=p` (share in [0, 1]): each vehicle is, with p at spawn, a speeder: desired speed
  1.3 x the speed limit and 1.3 x the curve-speed envelope, where the others drive 0.85-1.1 x
  the limit within the envelope.

Determinism: every stress draws from its own generator, seeded from (TRAFFIC_STREAM, the episode
seed, the stress's index), never from the simulator's generator; so the traffic of a stressed
episode is the unstressed one until the stress acts, level 0 is the unstressed episode exactly,
and one stress's level does not change another's draws. TrafficRoad calls the hooks below only
when it has a stress (`TrafficRoad(..., stress=None)` is the default path).
"""
from __future__ import annotations

from typing import Dict, Mapping, Optional

import numpy as np

TRAFFIC_STRESSES = ("violators", "hard_brake", "stalled", "speeders")
TRAFFIC_STREAM = 0x57E55            # entropy tag of the traffic stresses' generators

SPEEDER_FACTOR = 1.3                # desired speed / speed limit of a speeder
HARD_BRAKE_DECEL = (6.0, 8.0)       # [m/s^2] deceleration of a hard-braking event (uniform)
HARD_BRAKE_S = (1.0, 2.0)           # [s] its duration (uniform)
HARD_BRAKE_MIN_SPEED = 2.0          # [m/s] only a moving vehicle starts one
STALL_AHEAD_M = (25.0, 35.0)        # [m] stalled car ahead of the ego's start along its route
STALL_BEFORE_JUNCTION_M = (15.0, 25.0)   # [m] traffic alone: before the end of the entry arm
STALL_CLEAR_M = 15.0                # [m] populated vehicles this close to it are removed
STALL_BEHIND_M = 25.0               # [m] the ego stands "behind it" within this gap
STALL_WAIT_S = 1.0                  # [s] standing behind it this long = waited
STOPPED_SPEED = 0.5                 # [m/s]
STALL_RESULTS = ("passed", "waited", "deadlock", "collision", "other")


def check_traffic_levels(levels: Mapping[str, float]) -> Dict[str, float]:
    """{name: level} checked (known names, levels in range); ValueError otherwise."""
    out = {}
    for name, level in dict(levels).items():
        if name not in TRAFFIC_STRESSES:
            raise ValueError(f"unknown traffic stress {name!r}; known: {', '.join(TRAFFIC_STRESSES)}")
        x = float(level)
        if not np.isfinite(x) or x < 0.0 or (name != "hard_brake" and x > 1.0):
            rng = "a rate >= 0 per vehicle and minute" if name == "hard_brake" else "in [0, 1]"
            raise ValueError(f"stress {name}={level}: the level must be {rng}")
        out[name] = x
    return out


def episode_entropy(seed: Optional[int], rng: np.random.Generator) -> int:
    """The stresses' seed for an episode: the reset's seed, or (an unseeded reset) a hash of the
    simulator generator's state, read without drawing from it."""
    if seed is not None:
        return int(seed)
    import hashlib

    return int.from_bytes(hashlib.sha256(repr(rng.bit_generator.state).encode()).digest()[:8], "little")


def make_traffic_stress(levels: Optional[Mapping[str, float]], seed) -> Optional["TrafficStress"]:
    """The episode's TrafficStress, or None when no traffic stress is given (the default path)."""
    levels = check_traffic_levels(levels or {})
    return TrafficStress(levels, seed) if levels else None


class TrafficStress:
    """One episode's traffic stresses: the per-vehicle flags and events, and the hooks TrafficRoad
    calls (on_spawn, on_populate, desired_speed, ignores_priority, on_accel, on_step)."""

    def __init__(self, levels: Mapping[str, float], seed) -> None:
        self.levels = check_traffic_levels(levels)
        entropy = [int(x) for x in np.atleast_1d(seed)]
        self.rng = {name: np.random.default_rng(np.random.SeedSequence([TRAFFIC_STREAM, *entropy, k]))
                    for k, name in enumerate(TRAFFIC_STRESSES)}
        self.violators: set = set()        # vehicle ids
        self.speeders: set = set()
        self.braking: Dict[int, tuple] = {}   # id -> (t_end [s], deceleration [m/s^2])
        self.stalled_id: Optional[int] = None
        self.stall_s = 0.0                 # [m] along its route
        self.stall_route: Optional[int] = None
        self.stall_len = 0.0               # [m]
        self.counts = {"violators": 0, "speeders": 0, "hard_brakes": 0}
        self._passed = False
        self._stood_behind_s = 0.0
        self._placing = False

    def level(self, name: str) -> float:
        return self.levels.get(name, 0.0)

    # ------------------------------------------------------------------ hooks
    def on_spawn(self, road) -> None:
        """A vehicle was appended (the last row): draw whether it violates / speeds."""
        if self._placing:
            return
        vid = int(road.ids[-1])
        if "violators" in self.levels and self.rng["violators"].random() < self.level("violators"):
            self.violators.add(vid)
            self.counts["violators"] += 1
        if "speeders" in self.levels and self.rng["speeders"].random() < self.level("speeders"):
            self.speeders.add(vid)
            self.counts["speeders"] += 1
            road.vf[-1] = SPEEDER_FACTOR

    def on_populate(self, road) -> None:
        """After the initial placement: with p, put the stalled car on the ego's route (or, with no
        ego, a random route's entry lane), clear of the populated vehicles."""
        if "stalled" not in self.levels:
            return
        rng = self.rng["stalled"]
        u, a, b = rng.random(), rng.random(), int(rng.integers(1 << 30))
        if u >= self.level("stalled"):
            return
        smap = road.smap
        if road.ego is not None and road.ego_route is not None:
            ri = int(road.ego_route)
            s = road.ego_s + STALL_AHEAD_M[0] + a * (STALL_AHEAD_M[1] - STALL_AHEAD_M[0])
        else:
            ri = b % len(smap.routes)
            lo, hi = STALL_BEFORE_JUNCTION_M
            s = smap.routes[ri].junction_s[0] - hi + a * (hi - lo)
        xy, _, _, _ = smap.rail_pose(np.array([ri]), np.array([s]))
        if road.count:
            road._keep(np.hypot(*(road.xy - xy[0]).T) >= STALL_CLEAR_M)
        self._placing = True
        try:
            road._append(ri, float(s), 0.0)
        finally:
            self._placing = False
        road.target += 1                    # it does not take a moving vehicle's place
        self.stalled_id = int(road.ids[-1])
        self.stall_s, self.stall_route, self.stall_len = float(s), ri, float(road.L[-1])

    def desired_speed(self, road, v0: np.ndarray) -> np.ndarray:
        """IDM desired speeds (n,): a speeder's is 1.3 x the limit and the curve envelope."""
        if not self.speeders:
            return v0
        sp = self._mask(road, self.speeders)
        if not sp.any():
            return v0
        lim = SPEEDER_FACTOR * np.minimum(road.smap.speed_limit, road.vmax_here)
        return np.where(sp, np.maximum(lim, 0.5), v0)

    def ignores_priority(self, road) -> np.ndarray:
        """(n,) bool: the vehicles that skip gap acceptance at conflict-zone stop lines."""
        return self._mask(road, self.violators)

    def on_accel(self, road, acc: np.ndarray, dt: float) -> np.ndarray:
        """Accelerations (n,) after IDM: hard-braking events start / act / end; the stalled car stands."""
        n = road.count
        acc = np.array(acc, dtype=float, copy=True)
        stalled = self._mask(road, () if self.stalled_id is None else (self.stalled_id,))
        if "hard_brake" in self.levels:
            rng = self.rng["hard_brake"]
            for vid in [i for i, (t_end, _) in self.braking.items() if road.time >= t_end - 1e-9]:
                del self.braking[vid]
            active = self._mask(road, self.braking)
            u = rng.random(n)
            start = ~active & ~stalled & (road.crash_t < 0) & (road.v > HARD_BRAKE_MIN_SPEED) & \
                (u < self.level("hard_brake") * dt / 60.0)
            for i in np.nonzero(start)[0]:
                d = rng.uniform(*HARD_BRAKE_DECEL)
                t = rng.uniform(*HARD_BRAKE_S)
                self.braking[int(road.ids[i])] = (road.time + t, d)
                self.counts["hard_brakes"] += 1
            if self.braking:
                dec = np.array([self.braking.get(int(i), (0.0, 0.0))[1] for i in road.ids])
                on = dec > 0
                acc = np.where(on, np.minimum(acc, -dec), acc)
        if stalled.any():
            acc[stalled] = -HARD_BRAKE_DECEL[1]   # it stands (speed 0 from its placement on)
            road.yielding[stalled] = True      # nobody expects it to arrive at a zone
        return acc

    def on_step(self, road, dt: float) -> None:
        """Per frame, after the traffic moved: has the ego got past the stalled car / stood behind it?"""
        if self.stalled_id is None or road.ego is None or self._passed:
            return
        ego = road.ego
        ahead = self.stall_s - road.ego_s
        if ahead < -(ego.LENGTH + self.stall_len) / 2:
            self._passed = True
        elif ahead < STALL_BEHIND_M and ego.speed < STOPPED_SPEED:
            self._stood_behind_s += dt

    # ------------------------------------------------------------------ per episode
    def report(self, outcome: Optional[str]) -> dict:
        """What the stresses did this episode (for the evaluation record's episode entry)."""
        rep = {key: self.counts[key] for name, key in (("violators", "violators"), ("speeders", "speeders"),
                                                      ("hard_brake", "hard_brakes")) if name in self.levels}
        if "stalled" in self.levels:
            rep["stalled"] = None if self.stalled_id is None else self.stall_result(outcome)
            if self.stalled_id is not None:
                rep["stalled_stood_s"] = round(self._stood_behind_s, 3)
        return rep

    def stall_result(self, outcome: Optional[str]) -> str:
        """passed | waited | deadlock | collision | other (see the module doc); "placed" for
        traffic alone (no ego, no outcome)."""
        if outcome is None and not self._passed:
            return "placed"
        if self._passed:
            return "waited" if self._stood_behind_s >= STALL_WAIT_S - 1e-9 else "passed"
        return {"timeout": "deadlock", "collision": "collision"}.get(outcome, "other")

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _mask(road, ids) -> np.ndarray:
        if not len(ids):
            return np.zeros(road.count, bool)
        return np.isin(road.ids, np.fromiter(ids, np.int64))
