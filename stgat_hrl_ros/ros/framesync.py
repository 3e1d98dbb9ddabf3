"""Frame assembly in the stage nodes: the inputs of one frame collected by header stamp
(FrameSync, lockstep with the bridge) and the episode's latched route (RouteBook)."""
from __future__ import annotations

import time
from typing import Any, Callable, Dict, Optional, Sequence

from .codecs.primitives import NS_PER_S, header_ns
from .codecs.schema import CodecError
from .codecs.sim import RouteMsg, decode_route


def check_not_future(name: str, stamp_ns: int, clock_ns: Optional[Callable[[], Optional[int]]]) -> Optional[int]:
    """The node's sim clock now [ns] (None off /clock); CodecError if `stamp_ns` is more than
    FrameSync.FUTURE_NS ahead of it."""
    now = clock_ns() if clock_ns is not None else None
    if now is not None and stamp_ns > now + FrameSync.FUTURE_NS:
        raise CodecError(name, "stamp", f"stamp {stamp_ns / NS_PER_S:.3f} s is from the future: the clock is "
                                        f"at {now / NS_PER_S:.3f} s")
    return now


class FrameSync:
    """Collects the inputs of one frame (keyed by header stamp, integer ns) and fires `on_frame`
    once, when all `names` for that stamp have arrived and `extra_ready(slot)` agrees.
    Older incomplete frames are dropped (counted) when a newer one fires.

    Stamps are checked against the node's sim clock (`clock_ns`, None where the node does not run on
    /clock): an input stamped more than FUTURE_NS ahead of the clock, or more than REWIND_NS behind
    the last frame while the clock has not gone back with it, raises CodecError ("stamp"; the
    subscription counts it as a reject). Such a stamp would otherwise hold a pending slot that never
    completes (and, 64 of them, push every real frame out) or reset the stage mid-episode. A
    restarted bridge moves /clock back too (it publishes the run clock's start before its first
    frame), so its frames do rewind the stage."""

    REWIND_NS = NS_PER_S  # a stamp this far before the last frame = the clock restarted
    # a stamp this far ahead of the node's sim clock is refused: an episode's first frame is 1 s
    # after the last one's /clock (the bridge's base_ns), and a frame's data precedes its /clock
    FUTURE_NS = 2 * NS_PER_S

    def __init__(self, names: Sequence[str], on_frame: Callable[[int, Dict[str, Any]], None],
                 extra_ready: Optional[Callable[[Dict[str, Any]], bool]] = None, max_pending: int = 64,
                 on_rewind: Optional[Callable[[], None]] = None,
                 clock_ns: Optional[Callable[[], Optional[int]]] = None):
        self.names = tuple(names)
        self.clock_ns = clock_ns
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
        now = check_not_future(name, stamp_ns, self.clock_ns)
        if self.last_fired is not None and stamp_ns <= self.last_fired:
            if stamp_ns >= self.last_fired - self.REWIND_NS:
                return  # late duplicate of a frame already processed
            if now is not None and now > self.last_fired - self.REWIND_NS:
                raise CodecError(name, "stamp", f"stamp {stamp_ns / NS_PER_S:.3f} s is from the past: frame "
                                                f"{self.last_fired / NS_PER_S:.3f} s was processed and the clock "
                                                f"({now / NS_PER_S:.3f} s) did not go back")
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
    """The latched routes of the episodes (both halves of each: /sim/ego/route + route_info, paired
    by header stamp). Halves and complete routes are kept by stamp, the latest `keep` arrivals of each, and a
    frame gets the route of its own episode published at or before it -- so a stray half (an old
    episode's, a replay, a malformed one with a stale stamp) never displaces the current episode's
    route, and a restarted bridge's routes (stamps from 1 s again) are found for its frames.
    `clock_ns` (the node's sim clock, None off /clock): a half stamped more than
    FrameSync.FUTURE_NS ahead of it is refused (CodecError)."""

    def __init__(self, keep: int = 8, clock_ns: Optional[Callable[[], Optional[int]]] = None):
        self.keep = int(keep)
        self.clock_ns = clock_ns
        self.paths: Dict[int, Any] = {}
        self.infos: Dict[int, Any] = {}
        self.routes: Dict[int, RouteMsg] = {}

    def put_path(self, msg) -> Optional[RouteMsg]:
        return self._put(self.paths, msg, "route")

    def put_info(self, msg) -> Optional[RouteMsg]:
        return self._put(self.infos, msg, "route_info")

    def _put(self, halves: Dict[int, Any], msg, name: str) -> Optional[RouteMsg]:
        s = header_ns(msg)
        check_not_future(name, s, self.clock_ns)
        halves.pop(s, None)
        halves[s] = msg               # (re)inserted last: the latest arrival
        _trim(halves, self.keep)
        if s not in self.paths or s not in self.infos:
            return None  # the other half of this episode's route is on its way
        rm = decode_route(self.paths.pop(s), self.infos.pop(s))  # may raise CodecError
        self.routes.pop(s, None)
        self.routes[s] = rm
        _trim(self.routes, self.keep)
        return rm

    def for_episode(self, episode: int, stamp_ns: Optional[int] = None) -> Optional[RouteMsg]:
        """The route of `episode` published at or before the frame stamp (the newest such)."""
        mine = [s for s, rm in self.routes.items() if rm.episode == episode and (stamp_ns is None or s <= stamp_ns)]
        return self.routes[max(mine)] if mine else None


def _trim(d: Dict[int, Any], keep: int) -> None:
    """Keep the `keep` latest arrivals (first in, first out: what just arrived is never the one
    dropped, whatever its stamp -- a restarted bridge's routes have the smallest stamps)."""
    while len(d) > keep:
        del d[next(iter(d))]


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


def late_frames(sync: FrameSync, head_ns: Optional[int], sim_s: float, wall_s: float,
                now: Optional[float] = None) -> list:
    """The controller's input watchdog: every pending frame that has its ego state but still misses
    another input, once the newest ego state (`head_ns`) is `sim_s` of sim time ahead of it
    (real-time mode) or it has waited `wall_s` of wall time (synchronous mode); oldest first. The
    controller answers the newest of them with a safe stop and drops them all."""
    now = time.monotonic() if now is None else now
    return sorted(s for s, slot in sync.pending.items()
                  if "ego" in slot and (now - sync.arrived_wall.get(s, now) > wall_s
                                        or (head_ns is not None and head_ns - s > sim_s * NS_PER_S)))
