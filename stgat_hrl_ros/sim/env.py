"""The scenario environment: a highway-env `AbstractEnv` subclass with the project's API.

    env = make_env("roundabout")             # or "fiveway"
    obs, info = env.reset(seed=7)            # Observation, info["route"] (core.types.Route)
    obs, reward, terminated, truncated, info = env.step(cmd)   # cmd (4,) CMD_FIELDS

Everything returned is in the REP-103 map frame (x east, y north, yaw CCW), float64:
the screen frame of highway-env (y down) is converted here, once.
"""
from __future__ import annotations

import math
from typing import Optional, Sequence, Tuple, Union

import gymnasium as gym
import numpy as np
from highway_env.envs.common.abstract import AbstractEnv

from ..config import SCENARIOS
from ..core.frenet import FrenetFrame
from ..core.types import EGO_FIELDS, OBJ_FIELDS, AdjacentLane, ConflictZone, Observation, Route
from .ego import EgoVehicle
from .network import RAIL_DS, ScenarioMap, get_map
from .signals import (
    DEFAULT_INTENT,
    INTENTS,
    NEVER_SIGNAL_SHARE,
    SIGNAL_DISTANCE_M,
    WRONG_SIGNAL_SHARE,
    SignalParams,
    TurnSignals,
    episode_key,
)
from .stress import check_traffic_levels, episode_entropy, make_traffic_stress
from .traffic import TrafficRoad

DEFAULT_VEHICLES = {"roundabout": 28, "fiveway": 28}        # concurrent background vehicles (dense enough that
# junction behaviour decides the outcome: at 16 an ego that never yields still scored ~97 %)
# [s] the benchmark's episode limit, the same in both scenarios: a limit no driver can meet (the
# major road's flow leaves some entries no gap for 45 s) measures the traffic, not the driver;
# t50 / p95 of the success times keep slowness visible
DEFAULT_TIME_LIMIT_S = {"roundabout": 120.0, "fiveway": 120.0}
EGO_START_BEFORE_JUNCTION = 50.0   # [m] ego starts this far before the end of its entry arm
EGO_END_AFTER_JUNCTION = 40.0      # [m] route ends this far along the exit arm
EGO_INITIAL_SPEED = 5.0            # [m/s]
OFFROAD_DISTANCE = 3.0             # [m] ego centre farther than this from every lane centre line
OBJECT_RANGE = 100.0               # [m] objects reported around the ego
SUCCESS_TOLERANCE = 1.0            # [m] route end reached within this


Vehicles = Union[int, Sequence[int], None]   # a count, a [lo, hi] range, None = DEFAULT_VEHICLES
VEHICLES_STREAM = 0xDE75            # entropy tag of the per-episode density draw (a range of vehicles)


def vehicles_range(vehicles) -> Optional[Tuple[int, int]]:
    """`vehicles` as a density range: (lo, hi) for a pair (each episode draws its count uniformly
    from lo..hi from its seed, never from the simulator's generator), None for one count or None."""
    if vehicles is None or isinstance(vehicles, (int, np.integer)):
        return None
    try:
        lo, hi = (int(v) for v in vehicles)
    except (TypeError, ValueError):
        raise ValueError(f"vehicles must be a count or a [lo, hi] range, got {vehicles!r}") from None
    if not 0 <= lo <= hi:
        raise ValueError(f"vehicles range must have 0 <= lo <= hi, got {vehicles!r}")
    return lo, hi


class ScenarioEnv(AbstractEnv):
    """Roundabout / five-way junction with gap-accepting traffic and a low-level-command ego."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, scenario: str, vehicles: Vehicles = None, time_limit_s: Optional[float] = None,
                 render_mode: Optional[str] = None, config: Optional[dict] = None, intent: str = DEFAULT_INTENT,
                 signal_distance_m: float = SIGNAL_DISTANCE_M, never_signal_share: float = NEVER_SIGNAL_SHARE,
                 wrong_signal_share: float = WRONG_SIGNAL_SHARE, stress: Optional[dict] = None) -> None:
        if scenario not in SCENARIOS:
            raise ValueError(f"scenario must be one of {SCENARIOS}, got {scenario!r}")
        if intent not in INTENTS:
            raise ValueError(f"intent must be one of {INTENTS}, got {intent!r}")
        self.intent = intent
        self.scenario = scenario
        self.smap: ScenarioMap = get_map(scenario)
        self.signals = TurnSignals(self.smap, SignalParams.from_kwargs(signal_distance_m, never_signal_share,
                                                                       wrong_signal_share))
        self.stress = check_traffic_levels(stress or {})   # sim/stress.py: {name: level}, {} = none
        self.vehicles_range = vehicles_range(vehicles)     # (lo, hi): drawn per episode; None: fixed
        self.vehicles_target = (DEFAULT_VEHICLES[scenario] if vehicles is None else
                                self.vehicles_range[0] if self.vehicles_range else int(vehicles))
        if self.vehicles_target < 0:
            raise ValueError("vehicles must be >= 0")
        self.time_limit_s = DEFAULT_TIME_LIMIT_S[scenario] if time_limit_s is None else float(time_limit_s)
        self.route: Optional[Route] = None
        self._ego_route_idx = 0
        self._s0 = 0.0
        self._s_end = 0.0
        self._rail_i = 0
        self.outcome: Optional[str] = None
        self.frame = 0
        super().__init__(config=config, render_mode=render_mode)

    @classmethod
    def default_config(cls) -> dict:
        cfg = super().default_config()
        cfg.update({
            "simulation_frequency": 10,   # [Hz]
            "policy_frequency": 10,       # [Hz]
            "screen_width": 640,          # [px]
            "screen_height": 480,         # [px]
            "scaling": 5.0,               # [px/m]
            "centering_position": [0.5, 0.5],
            "render_center": "ego",       # "ego" | "map"
            "offscreen_rendering": True,
        })
        return cfg

    @property
    def dt(self) -> float:
        return 1.0 / self.config["policy_frequency"]

    def define_spaces(self) -> None:
        self.action_space = gym.spaces.Box(np.array([-1.0, 0.0, 0.0, -1.0]), np.array([1.0, 1.0, 1.0, 1.0]),
                                           dtype=np.float64)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(len(EGO_FIELDS),), dtype=np.float64)
        self.observation_type = None
        self.action_type = None

    # ------------------------------------------------------------------ reset
    def reset(self, seed: Optional[int] = None, *, options: Optional[dict] = None):
        gym.Env.reset(self, seed=seed)
        self.time = 0.0
        self.steps = 0
        self.frame = 0
        self.done = False
        self.outcome = None
        rng = self.np_random
        self.signals.reset(episode_key(rng))   # reads the generator's state, draws nothing
        smap = self.smap
        ri = int(rng.integers(len(smap.routes)))
        spec = smap.routes[ri]
        self._ego_route_idx = ri
        self._s0 = spec.junction_s[0] - EGO_START_BEFORE_JUNCTION
        self._s_end = spec.junction_s[1] + EGO_END_AFTER_JUNCTION
        if self.vehicles_range is not None:
            lo, hi = self.vehicles_range
            self.vehicles_target = int(np.random.default_rng([VEHICLES_STREAM, episode_entropy(seed, rng)])
                                       .integers(lo, hi + 1))
        road = TrafficRoad(smap, rng, self.vehicles_target, record_history=False,
                           stress=make_traffic_stress(self.stress, episode_entropy(seed, rng)) if self.stress else None)
        xy, h, _, _ = smap.rail_pose(np.array([ri]), np.array([self._s0]))
        ego = EgoVehicle(road, xy[0].copy(), float(h[0]), EGO_INITIAL_SPEED)
        road.ego = ego
        road.ego_route = ri
        road.ego_s = self._s0
        road.ego_on_route = True
        self._rail_i = int(self._s0 / RAIL_DS)
        road.populate(avoid_xy=ego.position, avoid_radius=30.0)
        road.sync_objects()
        self.road = road
        self.controlled_vehicles = [ego]
        self.route = self._make_route(ri)
        self._prev_ego_vel = ego.velocity_map()
        self._ego_acc = np.zeros(2)
        obs = self._observe()
        return obs, {"route": self.route, "outcome": None, "sim_time_s": 0.0, "route_s": 0.0}

    def _reset(self) -> None:   # AbstractEnv hook, unused (reset is overridden)
        pass

    def _make_route(self, ri: int) -> Route:
        smap = self.smap
        spec = smap.routes[ri]
        n = int(math.ceil((self._s_end - self._s0) / 0.5)) + 1
        s = np.linspace(self._s0, self._s_end, n)
        xy, _, _, _ = smap.rail_pose(np.full(n, ri), s)
        centerline = np.stack([xy[:, 0], -xy[:, 1]], axis=1)
        zones = []
        for a0, a1, prio, kind in smap.route_conflicts(ri):
            z0, z1 = a0 - self._s0, a1 - self._s0
            if z1 < 0 or z0 > self._s_end - self._s0:
                continue
            zones.append(ConflictZone(max(z0, 0.0), min(z1, self._s_end - self._s0), bool(prio), kind))
        n_arms = len(smap.arms)
        return Route(centerline=centerline, lane_width=4.0, speed_limit=float(smap.speed_limit),
                     route_id=int(spec.entry_arm * n_arms + spec.exit_arm), turn=int(spec.turn),
                     entry=spec.entry, exit=spec.exit, conflict_zones=zones,
                     adjacent_lanes=self._adjacent_lanes(spec, centerline))

    def _adjacent_lanes(self, spec, centerline: np.ndarray):
        """The entry arm's other lane (same nodes, the other lane index) beside the route's first
        lane, from the route start to the arm's end; its offset measured on the route's frame."""
        key = spec.lanes[0]
        other = (key[0], key[1], 1 - key[2])
        if other not in self.smap.lanes:
            return []
        lane, beside = self.smap.lanes[key], self.smap.lanes[other]
        s_arm_end = float(spec.lane_s0[1]) if len(spec.lanes) > 1 else float(lane.length)
        s1 = s_arm_end - self._s0
        if s1 <= 0.0:
            return []
        long, _ = beside.local_coordinates(lane.position(s_arm_end - 0.5 * s1, 0.0))
        p = beside.position(long, 0.0)
        _, d = FrenetFrame(centerline).to_frenet(np.array([p[0], -p[1]]))
        return [AdjacentLane(0.0, float(s1), float(np.round(float(d), 2)))]

    # ------------------------------------------------------------------ step
    def step(self, cmd):
        if self.outcome is not None:
            raise RuntimeError("episode is over: call reset()")
        ego: EgoVehicle = self.vehicle
        ego.apply_command(cmd)
        road: TrafficRoad = self.road
        frames = int(self.config["simulation_frequency"] // self.config["policy_frequency"])
        sim_dt = 1.0 / self.config["simulation_frequency"]
        for _ in range(frames):
            self._update_ego_progress()
            road.ego_yielding = ego.speed < 0.5
            road.step(sim_dt)
            self.steps += 1
        self.time = round(self.time + self.dt, 9)
        self.frame += 1
        self._update_ego_progress()
        vel = ego.velocity_map()
        self._ego_acc = (vel - self._prev_ego_vel) / self.dt
        self._prev_ego_vel = vel
        self.outcome = self._classify()
        terminated = self.outcome in ("success", "collision", "offroad")
        truncated = self.outcome == "timeout"
        obs = self._observe()
        info = {"outcome": self.outcome, "sim_time_s": float(self.time),
                "route_s": float(road.ego_s - self._s0), "crashed": bool(ego.crashed)}
        if road.stress is not None and self.outcome is not None:
            info["stress"] = road.stress.report(self.outcome)   # what the stresses did (sim/stress.py)
        return obs, 0.0, terminated, truncated, info

    def _update_ego_progress(self) -> None:
        """Project the ego onto its route rail (windowed search, global fallback)."""
        smap, road, ego = self.smap, self.road, self.vehicle
        ri = self._ego_route_idx
        o, m = int(smap.rail_off[ri]), int(smap.rail_n[ri])
        i0 = max(0, self._rail_i - 40)
        i1 = min(m, self._rail_i + 80)
        pts = smap.rail_xy[o + i0:o + i1]
        d = (pts[:, 0] - ego.position[0]) ** 2 + (pts[:, 1] - ego.position[1]) ** 2
        j = int(np.argmin(d))
        if d[j] > 25.0:
            pts = smap.rail_xy[o:o + m]
            d = (pts[:, 0] - ego.position[0]) ** 2 + (pts[:, 1] - ego.position[1]) ** 2
            j = int(np.argmin(d))
            i0 = 0
        self._rail_i = i0 + j
        road.ego_s = min(self._rail_i * RAIL_DS, smap.route_len[ri])
        road.ego_on_route = bool(d[j] < 9.0)

    def _classify(self) -> Optional[str]:
        ego = self.vehicle
        if ego.crashed:
            return "collision"
        if self.smap.distance_to_lanes(ego.position) > OFFROAD_DISTANCE:
            return "offroad"
        if self.road.ego_on_route and self.road.ego_s >= self._s_end - SUCCESS_TOLERANCE:
            return "success"
        if self.time >= self.time_limit_s - 1e-9:
            return "timeout"
        return None

    # ------------------------------------------------------------------ observation (map frame)
    def _observe(self) -> Observation:
        ego: EgoVehicle = self.vehicle
        road: TrafficRoad = self.road
        vel = ego.velocity_map()
        yaw = -ego.heading
        yaw = (yaw + math.pi) % (2 * math.pi) - math.pi
        e = np.array([ego.position[0], -ego.position[1], yaw, vel[0], vel[1], self._ego_acc[0], self._ego_acc[1],
                      ego.yaw_rate_map, ego.speed, ego.steer_map, ego.LENGTH, ego.WIDTH,
                      float(ego.turn_signal)], dtype=np.float64)
        n = road.count
        if n:
            d = np.hypot(road.xy[:, 0] - ego.position[0], road.xy[:, 1] - ego.position[1])
            sel = np.nonzero(d <= OBJECT_RANGE)[0]
        else:
            sel = np.zeros(0, np.int64)
        objs = np.zeros((len(sel), len(OBJ_FIELDS)), dtype=np.float64)
        if len(sel):
            h = road.h[sel]
            v = road.v[sel]
            objs[:, 0] = road.ids[sel]
            objs[:, 1] = road.xy[sel, 0]
            objs[:, 2] = -road.xy[sel, 1]
            objs[:, 3] = (-h + math.pi) % (2 * math.pi) - math.pi
            objs[:, 4] = v * np.cos(h)
            objs[:, 5] = -v * np.sin(h)
            objs[:, 6] = road.acc_xy[sel, 0]
            objs[:, 7] = -road.acc_xy[sel, 1]
            objs[:, 8] = -v * road.k[sel]
            objs[:, 9] = road.L[sel]
            objs[:, 10] = road.W[sel]
            objs[:, 11] = self._intent(road, sel)
        return Observation(t=float(self.time), ego=e, objects=objs, frame=self.frame, outcome=self.outcome)

    def _intent(self, road: TrafficRoad, sel: np.ndarray) -> np.ndarray:
        """The objects' turn_signal field: the indicator they show (intent="signal",
        sim/signals.py), their route's turn ("oracle") or 0 ("none")."""
        if self.intent == "oracle":
            return self.smap.route_turn[road.r[sel]]
        if self.intent == "none":
            return np.zeros(len(sel))
        return self.signals.observe(road.r[sel], road.s[sel], road.ids[sel])

    # ------------------------------------------------------------------ rendering
    def render(self):
        """(H, W, 3) uint8 top-down frame; centred on the ego, or on the map (render_center="map")."""
        if self.render_mode is None:
            return None
        self.road.sync_objects()
        if self.viewer is None:
            from .render import CachedViewer
            self.viewer = CachedViewer(self)
        self.viewer.env = self
        center = self.viewer.map_center if self.config["render_center"] == "map" else self.vehicle.position
        return self.viewer.render(np.asarray(center, float))

    def close(self) -> None:
        self.viewer = None

    def _reward(self, action) -> float:
        return 0.0

    def _is_terminated(self) -> bool:
        return self.outcome in ("success", "collision", "offroad")

    def _is_truncated(self) -> bool:
        return self.outcome == "timeout"


def make_env(scenario: str, vehicles: Vehicles = None, time_limit_s: Optional[float] = None,
             render_mode: Optional[str] = None, intent: str = DEFAULT_INTENT,
             signal_distance_m: float = SIGNAL_DISTANCE_M, never_signal_share: float = NEVER_SIGNAL_SHARE,
             wrong_signal_share: float = WRONG_SIGNAL_SHARE, stress: Optional[dict] = None,
             **config) -> ScenarioEnv:
    """Build a scenario env. `vehicles`: concurrent background vehicles (DEFAULT_VEHICLES), or a
    [lo, hi] range drawn per episode from its seed (training over densities).
    `stress`: traffic stresses {name: level} (sim/stress.py; None = none, the default traffic).

    What the objects' turn_signal field carries (sim/signals.py): intent="signal" (default) the
    indicator each vehicle shows, on from `signal_distance_m` [m] (default 30) of arc length
    before its junction entry until it is on its exit arm; a share `never_signal_share` of the
    vehicles (default 0.0) never signals and a share `wrong_signal_share` (default 0.0) shows a
    wrong direction, each vehicle's class fixed per episode seed. intent="oracle": the route's
    turn at every frame (the true intent, which no sensor sees); intent="none": 0 for everyone.
    The traffic drives the same in all three: only the observation differs."""
    return ScenarioEnv(scenario, vehicles=vehicles, time_limit_s=time_limit_s, render_mode=render_mode,
                       config=config or None, intent=intent, signal_distance_m=signal_distance_m,
                       never_signal_share=never_signal_share, wrong_signal_share=wrong_signal_share,
                       stress=stress)
