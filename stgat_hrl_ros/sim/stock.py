"""The same maps and vehicle counts built from stock highway-env classes only (speed baseline).

Stock `RegulatedRoad` (priority regulation), stock `IDMVehicle` (MOBIL lane changes, routes with
explicit lane ids), stock continuous-action ego `Vehicle`, stock `Kinematics` observation,
stock `AbstractEnv._simulate`. Only the episode bookkeeping (spawning at entries / despawning
at route ends to hold the vehicle count) is added so both envs carry the same load.
"""
from __future__ import annotations

import numpy as np
from highway_env.envs.common.abstract import AbstractEnv
from highway_env.road.regulation import RegulatedRoad
from highway_env.road.road import Road
from highway_env.vehicle.behavior import IDMVehicle

from .env import DEFAULT_TIME_LIMIT_S, DEFAULT_VEHICLES, EGO_START_BEFORE_JUNCTION
from .network import get_map


class StockScenarioEnv(AbstractEnv):
    def __init__(self, scenario: str, vehicles: int | None = None, regulated: bool = True):
        self.scenario = scenario
        self.road_cls = RegulatedRoad if regulated else Road
        self.smap = get_map(scenario)
        self.vehicles_target = DEFAULT_VEHICLES[scenario] if vehicles is None else int(vehicles)
        self.time_limit_s = DEFAULT_TIME_LIMIT_S[scenario]
        super().__init__(config={
            "observation": {"type": "Kinematics", "vehicles_count": 15, "absolute": True,
                            "normalize": False},
            "action": {"type": "ContinuousAction"},
            "simulation_frequency": 10, "policy_frequency": 10,
        })

    def _reward(self, action) -> float:
        return 0.0

    def _rewards(self, action) -> dict:
        return {}

    def _is_terminated(self) -> bool:
        return False

    def _is_truncated(self) -> bool:
        return self.time >= self.time_limit_s

    def _reset(self) -> None:
        smap = self.smap
        rng = self.np_random
        self.road = self.road_cls(network=smap.network, np_random=rng)
        ri = int(rng.integers(len(smap.routes)))
        spec = smap.routes[ri]
        s0 = spec.junction_s[0] - EGO_START_BEFORE_JUNCTION
        lane = smap.lanes[spec.lanes[0]]
        ego = self.action_type.vehicle_class(self.road, lane.position(s0, 0), lane.heading_at(s0), 0.0)
        self.road.vehicles.append(ego)
        self.vehicle = ego
        tries = 0
        while len(self.road.vehicles) - 1 < self.vehicles_target and tries < 400:
            tries += 1
            r = smap.routes[int(rng.integers(len(smap.routes)))]
            first = smap.lanes[r.lanes[0]]
            s = float(rng.uniform(0, first.length - 5))
            p = first.position(s, 0)
            if min(np.linalg.norm(v.position - p) for v in self.road.vehicles) < 14.0:
                continue
            self._add(r, s, 8.0)

    def _add(self, r, s: float, speed: float) -> None:
        v = IDMVehicle.make_on_lane(self.road, r.lanes[0], longitudinal=s, speed=speed)
        v.route = list(r.lanes[1:])
        v.final_lane = r.lanes[-1]
        v.randomize_behavior()
        self.road.vehicles.append(v)

    def step(self, action):
        out = super().step(action)
        # despawn at the end of the route, spawn at entries to hold the count
        keep = []
        for v in self.road.vehicles:
            if v is self.vehicle:
                keep.append(v)
                continue
            lane = self.smap.lanes.get(v.lane_index)
            done = v.lane_index == getattr(v, "final_lane", None) and \
                lane.local_coordinates(v.position)[0] > lane.length - 3.0
            if not done:
                keep.append(v)
        self.road.vehicles = keep
        rng = self.np_random
        if len(self.road.vehicles) - 1 < self.vehicles_target:
            r = self.smap.routes[int(rng.integers(len(self.smap.routes)))]
            p = self.smap.lanes[r.lanes[0]].position(0.0, 0)
            if min(np.linalg.norm(v.position - p) for v in self.road.vehicles) > 22.0:
                self._add(r, 0.0, 8.0)
        return out
