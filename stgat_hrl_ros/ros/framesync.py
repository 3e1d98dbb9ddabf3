"""Frame assembly in the stage nodes: the inputs of one frame collected by header stamp
(FrameSync, lockstep with the bridge) and the episode's latched route (RouteBook)."""
from __future__ import annotations

import time
from typing import Any, Callable, Dict, Optional, Sequence

from .codecs.primitives import NS_PER_S, header_ns
from .codecs.sim import RouteMsg, decode_route


class FrameSync:
    """Collects the inputs of one frame (keyed by header stamp, integer ns) and fires `on_frame`
    once, when all `names` for that stamp have arrived and `extra_ready(slot)` agrees.
    Older incomplete frames are dropped (counted) when a newer one fires."""

    REWIND_NS = NS_PER_S  # a stamp this far before the last frame = the clock restarted

    def __init__(self, names: Sequence[str], on_frame: Callable[[int, Dict[str, Any]], None],
                 extra_ready: Optional[Callable[[Dict[str, Any]], bool]] = None, max_pending: int = 64,
                 on_rewind: Optional[Callable[[], None]] = None):
        self.names = tuple(names)
        self.on_rewind = on_rewind
        self.rewinds = 0
        self.on_frame = on_frame
        self.extra_ready = extra_ready
        self.max_pending = max_pending
        self.pending: Dict[int, Dict[str, Any]] = {}
        self.arrived_wall: Dict[int, float] = {}
        self.last_fired: Optional[int] = None
        self.dropped = 0
        self.fired = 0
        self.busy_s = 0.0   # wall time spent in on_frame (decode of the last input not included)

    def put(self, name: str, stamp_ns: int, value: Any) -> None:
        if self.last_fired is not None and stamp_ns <= self.last_fired:
            if stamp_ns >= self.last_fired - self.REWIND_NS:
                return  # late duplicate of a frame already processed
            # the bridge was restarted (its run clock starts again at 1 s): start over
            self.pending.clear()
            self.arrived_wall.clear()
            self.last_fired = None
            self.rewinds += 1
            if self.on_rewind is not None:
                self.on_rewind()
        slot = self.pending.get(stamp_ns)
        if slot is None:
            slot = self.pending[stamp_ns] = {}
            self.arrived_wall[stamp_ns] = time.monotonic()
            if len(self.pending) > self.max_pending:
                oldest = min(self.pending)
                self._drop(oldest)
        slot[name] = value
        self._try(stamp_ns)

    def retry(self) -> None:
        for s in sorted(self.pending):
            self._try(s)

    def _try(self, stamp_ns: int) -> None:
        slot = self.pending.get(stamp_ns)
        if slot is None or len(slot) < len(self.names):
            return
        if self.extra_ready is not None and not self.extra_ready(slot):
            return
        for old in [s for s in self.pending if s < stamp_ns]:
            self._drop(old)
        del self.pending[stamp_ns]
        self.arrived_wall.pop(stamp_ns, None)
        self.last_fired = stamp_ns
        t0 = time.perf_counter()
        self.on_frame(stamp_ns, slot)
        self.busy_s += time.perf_counter() - t0
        self.fired += 1

    def _drop(self, stamp_ns: int) -> None:
        self.pending.pop(stamp_ns, None)
        self.arrived_wall.pop(stamp_ns, None)
        self.dropped += 1

    def take(self, stamp_ns: int) -> Optional[Dict[str, Any]]:
        """Remove a pending frame (e.g. answered by a watchdog) and mark it processed."""
        slot = self.pending.pop(stamp_ns, None)
        self.arrived_wall.pop(stamp_ns, None)
        if slot is not None:
            self.last_fired = max(stamp_ns, self.last_fired or stamp_ns)
        return slot


class RouteBook:
    """The latched route of the current episode (both halves of it: /sim/ego/route + route_info)."""

    def __init__(self):
        self.path = None
        self.info = None
        self.current: Optional[RouteMsg] = None

    def put_path(self, msg) -> Optional[RouteMsg]:
        self.path = msg
        return self._combine()

    def put_info(self, msg) -> Optional[RouteMsg]:
        self.info = msg
        return self._combine()

    def _combine(self) -> Optional[RouteMsg]:
        if self.path is None or self.info is None:
            return None
        if header_ns(self.path) != header_ns(self.info):
            return None  # the other half of this episode's route is on its way
        rm = decode_route(self.path, self.info)  # may raise CodecError
        self.current = rm
        return rm

    def for_episode(self, episode: int, stamp_ns: Optional[int] = None) -> Optional[RouteMsg]:
        """The route of `episode`, published at or before the frame stamp (not a previous run's)."""
        c = self.current
        if c is None or c.episode != episode or (stamp_ns is not None and c.stamp_ns > stamp_ns):
            return None
        return c


def stale_frame(sync: FrameSync, sim_s: float, wall_s: float, now: Optional[float] = None):
    """A stage node's input watchdog: the oldest pending frame that still misses inputs while newer
    inputs run `sim_s` of sim time ahead of it (real-time mode) or that has waited `wall_s` of wall
    time (synchronous mode). Returns (stamp_ns, missing input names, reason) or None."""
    if not sync.pending:
        return None
    now = time.monotonic() if now is None else now
    head = max(sync.pending)
    for s in sorted(sync.pending):
        missing = [n for n in sync.names if n not in sync.pending[s]] or ["route"]
        if head - s > sim_s * NS_PER_S:
            return s, missing, f"{(head - s) / NS_PER_S:.2f} s (sim) behind the newest input"
        waited = now - sync.arrived_wall.get(s, now)
        if waited > wall_s:
            return s, missing, f"waiting {waited:.1f} s (wall)"
    return None
