"""PerceptionStage: Observation -> Graph (the sensor rig, track memory and eq. 1 history)."""
from __future__ import annotations

from typing import Optional

import numpy as np

from ..types import T_H, Observation
from .features import Graph, GraphHistory
from .sensor import FRONT_FOV_DEG, TRACK_MEMORY_S, SensorRig, TrackMemory
from .stress import Detector, SensingStress


# ---------------------------------------------------------------------------------- perception
def detect_and_track(detector: Detector, memory: TrackMemory, obs: Observation) -> np.ndarray:
    """The frame's objects as every driver perceives them: the rig's detections under the sensing
    stresses, advanced from their capture time to the frame's (latency compensation), with the
    lost tracks coasted (OBJ_FIELDS rows)."""
    det = detector.detect(obs.ego, obs.objects, obs.t)
    return memory.update(obs.t, det, detector.stamp)


class PerceptionStage:
    """Objects + ego odometry -> the spatial-temporal graph G_{t-T_h:t} (eq. 1), sensor-filtered.

    memory_s [s]: track coasting (sensor.TrackMemory), past the paper: a vehicle that left the
    camera's view stays in the graph this long, extrapolated from where it was last seen.
    sensing: stresses on the rig's detections (core.perception.stress: noise, misses, latency,
    occlusion; None = none), seeded by reset(seed).
    """

    def __init__(self, sensor: str = "front", T_h: int = T_H, fov_deg: float = FRONT_FOV_DEG,
                 range_m: float = 50.0, max_agents: int = 64, memory_s: float = TRACK_MEMORY_S,
                 sensing: Optional[SensingStress] = None):
        self.rig = SensorRig(sensor, fov_deg=fov_deg, range_m=range_m)
        self.detector = Detector(self.rig, sensing)
        self.memory = TrackMemory(memory_s)
        self.history = GraphHistory(T_h=T_h, max_agents=max_agents, dtype=np.float64)

    def reset(self, seed: Optional[int] = None) -> None:
        """seed: the episode's (the sensing stresses' draws)."""
        self.history.reset()
        self.memory.reset()
        self.detector.reset(seed)

    def step(self, obs: Observation) -> Graph:
        self.history.push(obs.t, obs.ego, detect_and_track(self.detector, self.memory, obs))
        return self.history.graph()
