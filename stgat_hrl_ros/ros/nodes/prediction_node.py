"""prediction_node: /perception/graph -> /prediction/trajectories, /prediction/latent, /prediction/markers.

kind: cv | ctrv (kinematic baselines, latent c_t empty: D = 0) | stgat (eqs. 2-4, latent c_t).
Markers (RViz / Foxglove) every `marker_period` frames, after the data outputs.
"""
from __future__ import annotations

import sys

from ...config import PREDICTION_NODE
from ..codecs.perception import decode_graph
from ..codecs.prediction import encode_markers, encode_prediction
from ..diagnostics import report_weights
from ..framesync import FrameSync
from ..node import PipelineNode, run_node
from ..params import build_stage, declare, weights_file


class PredictionNode(PipelineNode):
    NODE_NAME = PREDICTION_NODE

    def __init__(self):
        super().__init__(self.NODE_NAME)
        from ...core.prediction.stage import PredictionStage
        from ...core.types import T_F

        kind = declare(self, "kind", "cv", "predictor", choices=PredictionStage.KINDS)
        T_f = declare(self, "T_f", T_F, "[frames] prediction horizon", lo=1, hi=500)
        weights = weights_file(declare(self, "weights", "", "ST-GAT weights file ('' = packaged default; a bare "
                                       "name = that file of the package's weights/)"))
        self.marker_period = declare(self, "marker_period", 5, "[frames] markers every N frames (0 = off)",
                                     lo=0, hi=100000)
        self.stage = build_stage("kind", lambda: PredictionStage(kind, T_f=T_f, weights=weights))
        report_weights(self.diag, self.stage)
        self.last_t = None
        self.k = 0
        self.pub_traj = self.publisher("/prediction/trajectories")
        self.pub_latent = self.publisher("/prediction/latent")
        self.pub_markers = self.publisher("/prediction/markers", data=False)
        # one input, so a frame fires as it arrives; the FrameSync is there for its stamp checks (a
        # graph from the future or the past would reset the stage or publish for a frame that never
        # comes) and its late-duplicate rule
        self.sync = FrameSync(("graph",), lambda s, slot: self.on_graph(s, slot["graph"]),
                              on_rewind=self._rewind, clock_ns=self.sim_clock_ns)
        self.subscribe("/perception/graph", decode_graph, lambda s, g: self.sync.put("graph", s, g))

    def _rewind(self) -> None:
        self.last_t = None
        self.stage.reset()
        self.get_logger().warning("frame stamps went back (the bridge restarted): stage reset at the next frame")

    def on_graph(self, stamp_ns: int, graph) -> None:
        if self.last_t is not None and graph.t <= self.last_t:  # episode-local time restarted: new episode
            self.stage.reset()
        self.last_t = graph.t
        pred = self.guarded(lambda: self.stage.step(graph))
        if pred is None:
            return
        # both messages come from one encode_prediction call, made only if one of them goes to
        # DDS; the latent's subscribers get pred.latent (as in-process)
        msgs: list = []

        def encoded(i: int):
            if not msgs:
                msgs.extend(encode_prediction(stamp_ns, pred, cdr=True))
            return msgs[i]

        self.pub_traj.publish_value(stamp_ns, pred, lambda s, _p: encoded(0))
        self.pub_latent.publish_value(stamp_ns, pred.latent, lambda s, _lat: encoded(1))
        self.diag.count("frames")
        if self.marker_period and self.k % self.marker_period == 0 and self.pub_markers.get_subscription_count() > 0:
            self.pub_markers.publish(encode_markers(stamp_ns, pred))
        self.k += 1


def main(args=None) -> int:
    return run_node(PredictionNode, args)


if __name__ == "__main__":
    sys.exit(main())
