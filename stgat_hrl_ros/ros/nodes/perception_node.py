"""perception_node: /sim/objects + /sim/ego/state -> /perception/graph (eq. 1, sensor-filtered, T_h history).

Subscribe -> decode -> core.perception.stage.PerceptionStage.step -> encode -> publish, once per
frame (lockstep on the header stamp). The stage is reset when the episode index changes.
stress: the sensing stresses (core.perception.stress: noise, misses, latency, occlusion), drawn per
episode from its seed as in-process; the node then also reads /sim/ego/route_info, which carries it.
"""
from __future__ import annotations

import sys

from ...config import PERCEPTION_NODE
from ...core.types import Observation
from ..codecs.perception import encode_graph
from ..codecs.records import as_cdr
from ..codecs.sim import decode_ego_state, decode_objects
from ..diagnostics import report_sensor
from ..framesync import FrameSync
from ..node import RoutedPipelineNode, run_node
from ..params import build_stage, declare


class PerceptionNode(RoutedPipelineNode):
    NODE_NAME = PERCEPTION_NODE

    def __init__(self):
        super().__init__(self.NODE_NAME)
        from ...core.perception.sensor import FRONT_FOV_DEG, SENSOR_KINDS, TRACK_MEMORY_S
        from ...core.perception.stage import PerceptionStage
        from ...core.types import T_H

        sensor = declare(self, "sensor", "front", "sensor rig: front camera wedge or surround", choices=SENSOR_KINDS)
        fov = declare(self, "fov_deg", FRONT_FOV_DEG, "[deg] horizontal field of view of the front camera", lo=1.0,
                      hi=360.0)
        rng = declare(self, "range_m", 50.0, "[m] detection range", lo=1.0, hi=1000.0)
        T_h = declare(self, "T_h", T_H, "[frames] graph history length", lo=1, hi=200)
        max_agents = declare(self, "max_agents", 64, "graph nodes incl. the ego", lo=1, hi=4096)
        memory_s = declare(self, "memory_s", TRACK_MEMORY_S,
                           "[s] keep a vehicle that left the view this long, coasted (0 = off)", lo=0.0, hi=60.0)
        stress = declare(self, "stress", "", "sensing stresses, 'NAME=LEVEL,...' (evaluation/stress.py: noise, "
                         "misses, latency, occlusion; '' = none), drawn from each episode's seed")
        from ...core.perception.stress import SensingStress
        from ...evaluation.stress import node_stress

        sensing = build_stage("stress", lambda: SensingStress.from_levels(node_stress(stress, "sensing")))
        self.stage = build_stage("sensor", lambda: PerceptionStage(sensor=sensor, T_h=T_h, fov_deg=fov,
                                                                         range_m=rng, max_agents=max_agents,
                                                                         memory_s=memory_s, sensing=sensing))
        report_sensor(self.diag, sensor, fov, memory_s, stress)       # the rig the bridge's record names
        self.episode = None
        self.seeded = sensing is not None       # the episode's seed (from its route) resets the stage
        self.pub = self.publisher("/perception/graph")
        self.sync = FrameSync(("ego", "objects"), self.on_frame, on_rewind=self._rewind, clock_ns=self.sim_clock_ns,
                              extra_ready=(lambda slot: self._route_for(slot["ego"]) is not None) if self.seeded
                              else None)
        if self.seeded:
            self.subscribe_routes()
        self.subscribe("/sim/ego/state", decode_ego_state,
                       lambda s, v: self.sync.put("ego", v.stamp_ns, v))
        self.subscribe("/sim/objects", decode_objects,
                       lambda s, v: self.sync.put("objects", s, v))

    def _rewind(self) -> None:
        self.episode = None  # the bridge restarted: reset the stage at the next frame

    def on_frame(self, stamp_ns: int, slot) -> None:
        ego = slot["ego"]
        if ego.episode != self.episode:
            self.stage.reset(self._route_for(ego).seed if self.seeded else None)
            self.episode = ego.episode
        obs = Observation(t=ego.t, ego=ego.ego, objects=slot["objects"], frame=ego.frame)
        graph = self.guarded(lambda: self.stage.step(obs))
        if graph is None:
            return
        self.pub.publish_value(stamp_ns, graph, as_cdr(encode_graph))
        self.diag.count("frames")


def main(args=None) -> int:
    return run_node(PerceptionNode, args)


if __name__ == "__main__":
    sys.exit(main())
