"""controller_node: /planning/trajectory/points + /prediction/latent + /risk/assessment + /sim/ego/state
-> /control/command (steer, throttle, brake, turn_signal), stamped with the frame it answers.

kind: stanley (Stanley lateral + PI speed, brakes for predicted conflicts) | wcsac (the trained WCSAC
controller, core.control.wcsac_controller: `wcsac.weights`, '' = the packaged weights for
`wcsac.context`).
Stale inputs (the controller's input watchdog): frame k is stale when its ego state arrived but
the plan / risk / latent of frame k have not, and either a newer ego state is more than
`stale_timeout_s` (default 0.3 s of sim time: real-time mode, where time runs on without the
inputs) ahead of it or it has waited `stale_wall_timeout_s` of wall time (synchronous mode, where
sim time stops). The node answers the newest stale frame with core.types.safe_command() (full
brake), counts it (`stale_brakes`) and reports watchdog/inputs ERROR with the missing inputs on
/diagnostics until a frame completes again (OK).
"""
from __future__ import annotations

import sys

from ...config import CONTROLLER_NODE
from ...core.types import safe_command
from ..codecs.control import encode_command
from ..codecs.planning import PlanCache
from ..codecs.prediction import decode_latent
from ..codecs.records import as_cdr
from ..codecs.risk import decode_risk
from ..codecs.sim import decode_ego_state
from ..diagnostics import report_weights
from ..framesync import FrameSync, late_frames
from ..node import RoutedPipelineNode, run_node
from ..params import build_stage, declare, declare_dataclass, declare_learned
from ..transport import event_loop


class ControllerNode(RoutedPipelineNode):
    NODE_NAME = CONTROLLER_NODE
    INPUT_WATCHDOG = False      # its own watchdog brakes (_watchdog)

    def warn_keys(self):
        return ("stale_brakes",)

    def __init__(self):
        super().__init__(self.NODE_NAME)
        from ...core.control.tracker import ControllerStage, SpeedParams, StanleyParams, TrackerParams

        kind = declare(self, "kind", "stanley", "tracking controller", choices=("stanley", "wcsac"))
        self.stale_timeout = declare(self, "stale_timeout_s", 0.3,
                                     "[s] sim time a frame may wait for its inputs (newer ego states keep "
                                     "arriving: real-time mode) before the node brakes", lo=0.01, hi=60.0)
        self.stale_wall_timeout = declare(self, "stale_wall_timeout_s", 1.0,
                                          "[s] wall time a frame may wait for its inputs before the node brakes "
                                          "(synchronous mode: sim time waits)", lo=0.01, hi=60.0)
        self.newest_ego_ns = None
        tracker = declare_dataclass(self, "tracker", TrackerParams, "tracker")
        stanley = declare_dataclass(self, "stanley", StanleyParams, "Stanley lateral law")
        speed = declare_dataclass(self, "speed", SpeedParams, "PI speed controller")
        learned = declare_learned(self, "wcsac", "none")
        aeb = declare(self, "wcsac.aeb_time", 0.0, "[s] AEB shield of the WCSAC controller (0 = off)", lo=0.0, hi=10.0)
        stall = declare(self, "wcsac.stall_s", 0.0, "[s] standoff release after this long at rest "
                        "(core.control.shield.StallBreaker; 0 = off; needs wcsac.aeb_time > 0)", lo=0.0, hi=60.0)
        hold = declare(self, "wcsac.aeb_hold_s", 0.0, "[s] AEB hold: throttle cut "
                       "until the AEB has been quiet this long (0 = off; needs wcsac.aeb_time > 0)", lo=0.0, hi=10.0)
        hold_queue = declare(self, "wcsac.aeb_hold_queue", False, "the AEB hold only after stops behind a "
                             "vehicle standing in the ego's lane ahead (needs wcsac.aeb_hold_s > 0)")
        reads_map = declare(self, "wcsac.breaker_reads_map", True,
                            "the StallBreaker keeps still before a zone where the ego must yield (reads the "
                            "route's map); false: the mapless stack (gat-hrl-mapless)")
        gate = declare(self, "wcsac.yield_gate_s", 0.0, "[s] yield gate: hold the ego before a zone where it must "
                       "yield while its crossing check meets a car sooner than this after it would have cleared "
                       "the junction (core.control.shield.YieldGate; 0 = off; needs risk_node's crossing_check)",
                       lo=0.0, hi=10.0)
        if kind == "wcsac":
            from ...core.control.wcsac_controller import WCSACControllerParams
            from ...drivers.learned import load_wcsac_controller

            params = build_stage("wcsac.stall_s", lambda: WCSACControllerParams(
                aeb_time=aeb, stall_s=stall, aeb_hold_s=hold, aeb_hold_queue=bool(hold_queue),
                breaker_reads_map=bool(reads_map), yield_gate_s=gate))
            self.stage = build_stage("wcsac.weights", lambda: load_wcsac_controller(
                learned["context"], learned["weights"] or None, learned["scenario"], params))
        else:
            self.stage = build_stage("kind", lambda: ControllerStage(kind, params=tracker, stanley=stanley,
                                                                           speed=speed))
        self.diag.counters["stale_brakes"] = 0
        report_weights(self.diag, self.stage)
        self.episode = None
        self.pub = self.publisher("/control/command")
        self.sync = FrameSync(("ego", "plan", "latent", "risk"), self.on_frame,
                              extra_ready=lambda slot: self._route_for(slot["ego"]) is not None,
                              on_rewind=self._rewind, clock_ns=self.sim_clock_ns)
        self.subscribe_routes()
        self.subscribe("/sim/ego/state", decode_ego_state, self._on_ego)
        self.subscribe("/planning/trajectory/points", PlanCache().decode,
                       lambda s, v: self.sync.put("plan", s, v))
        self.subscribe("/prediction/latent", decode_latent,
                       lambda s, v: self.sync.put("latent", s, v))
        # RiskAssessment.t is set to the frame's exact time when the frame fires
        self.subscribe("/risk/assessment", lambda m: decode_risk(m, t=0.0),
                       lambda s, v: self.sync.put("risk", s, v))
        # an event-loop hook: it runs between frames in the thread that assembles them
        self.watchdog = event_loop().every(min(0.05, self.stale_wall_timeout / 4), self._watchdog, owner=self)
        self.diag.set_watchdog("inputs", "OK", "waiting for the first frame")

    def _on_ego(self, s, v) -> None:
        if self.newest_ego_ns is None or v.stamp_ns > self.newest_ego_ns or \
                v.stamp_ns < self.newest_ego_ns - self.sync.REWIND_NS:
            self.newest_ego_ns = v.stamp_ns
        self.sync.put("ego", v.stamp_ns, v)
        if self.newest_ego_ns == v.stamp_ns:
            self._watchdog()     # sim time moved on: a frame may have gone stale

    def on_frame(self, stamp_ns: int, slot) -> None:
        ego = slot["ego"]
        if ego.episode != self.episode:
            self.stage.reset(self._route_for(ego).route)
            self.episode = ego.episode
        risk = slot["risk"]
        risk.t = ego.t
        cmd = self.guarded(lambda: self.stage.step(ego.t, ego.ego, slot["plan"], slot["latent"], risk))
        if cmd is None:
            cmd = safe_command()
        self.pub.publish_value(stamp_ns, cmd, as_cdr(encode_command))
        self.diag.count("frames")
        if self.diag.watchdog.get("inputs", ("OK",))[0] != "OK":
            self.diag.set_watchdog("inputs", "OK", "inputs complete")

    def _watchdog(self) -> None:
        late = late_frames(self.sync, self.newest_ego_ns, self.stale_timeout, self.stale_wall_timeout)
        if not late:
            return
        newest = max(late)
        missing = sorted(set(self.sync.names) - set(self.sync.pending[newest]))
        for s in late:
            self.sync.take(s)
        self.pub.publish(encode_command(newest, safe_command(), cdr=True))
        self.diag.count("stale_brakes")
        self.diag.set_watchdog("inputs", "ERROR", f"no {', '.join(missing) or 'route'} for the frame at stamp "
                               f"{newest}: safe stop (full brake)")
        self.get_logger().warning(f"inputs stale for {len(late)} frame(s): safe command (full brake)",
                                  throttle_duration_sec=1.0)


def main(args=None) -> int:
    return run_node(ControllerNode, args)


if __name__ == "__main__":
    sys.exit(main())
