"""The bridge's command watchdog (the vehicle interface's minimal-risk manoeuvre) as plain logic,
with no ROS in it, so that it can be tested frame by frame. The design is described in
ros/nodes/sim_bridge_node.py's docstring and ros/README.md ("Watchdogs").
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

import numpy as np

from ..core.control.tracker import StanleyParams, stanley_steer
from ..core.frenet import RouteFollower
from ..core.types import CMD, EGO, EGO_LENGTH_M, MAX_BRAKE, MAX_STEER, OBJ, ConflictZone, Route

STANDSTILL_MPS = 0.1    # [m/s] below this the MRM holds the full brake


@dataclass
class WatchdogParams:
    timeout_s: float = 0.2           # [s sim] newest valid command older than this: take-over
    resume_s: float = 0.3            # [s sim] valid commands in a row before control is handed back
    brake: float = 0.375             # comfortable MRM brake (x MAX_BRAKE 8 m/s^2 = 3 m/s^2)
    emergency_brake: float = 1.0     # emergency MRM brake (8 m/s^2)
    fast_speed_mps: float = 8.0      # [m/s] ego faster than this: emergency rate
    conflict_gap_m: float = 12.0     # [m] another vehicle this close (centre to centre): emergency rate
    follow_lane: bool = True         # with the route: steer along its lane (Stanley), not straight on
    clear_zones: bool = False        # with the route: a take-over inside a conflict zone rolls clear of it
                                     #     first (off by default: it delays braking by seconds, and in the
                                     #     outage bench it avoided no collision, docs/FINDINGS.md §21)
    clear_speed_mps: float = 2.0     # [m/s] the speed held while rolling clear
    clear_margin_m: float = 1.0      # [m] the ego's tail this far past the zone's end: clear
    enabled: bool = True             # False only for the mutation check of the tests


class RouteFallback:
    """What the MRM knows of the route: its lane (to steer along) and its conflict zones (not to
    stop in). A vehicle interface keeps this from the route it was given; no planner needed."""

    def __init__(self, route: Route):
        self.follow = RouteFollower(route.centerline)
        self.frame = self.follow.frame
        self.zones: Sequence[ConflictZone] = tuple(route.conflict_zones)
        self.s: Optional[float] = None

    def locate(self, ego: np.ndarray) -> float:
        self.s = self.follow.s(ego[[EGO["x"], EGO["y"]]])
        return self.s

    def zone_to_clear(self, s: float, speed: float, brake_mps2: float, margin: float) -> Optional[ConflictZone]:
        """The conflict zone the ego would stop in: its body overlaps the zone now, or it cannot
        stop before the zone's start at `brake_mps2`."""
        half = 0.5 * EGO_LENGTH_M
        stop = speed * speed / (2.0 * brake_mps2)
        for z in self.zones:
            if s - half < z.s_end + margin and s + half + stop > z.s_start:
                return z
        return None


def _ahead(ego: np.ndarray, objects: np.ndarray) -> np.ndarray:
    """(N,) bool: the objects in front of the ego's rear axle line (dot with its heading > 0)."""
    yaw = ego[EGO["yaw"]]
    return (objects[:, OBJ["x"]] - ego[EGO["x"]]) * np.cos(yaw) + (objects[:, OBJ["y"]] - ego[EGO["y"]]) * np.sin(yaw) > 0


def mrm_command(ego: np.ndarray, objects: np.ndarray, p: WatchdogParams, route: Optional[RouteFallback] = None,
                clearing: bool = False) -> Tuple[np.ndarray, bool, bool]:
    """The MRM command for one frame: (command, emergency rate?, rolling clear of a zone?).

    Without a route: straight on, braking (comfortable, or the emergency rate above fast_speed_mps
    or with a vehicle within conflict_gap_m). With one: steered along the route's lane, and while
    `clearing` (a take-over that began where the ego would stop inside a conflict zone) the ego
    rolls on at clear_speed_mps until its tail is clear of that zone, unless a vehicle within
    conflict_gap_m is ahead of it: then it brakes at the emergency rate, and once it stops it stays."""
    speed = float(ego[EGO["speed"]])
    near = np.zeros(0, dtype=bool)
    if objects is not None and len(objects):
        near = np.hypot(objects[:, OBJ["x"]] - ego[EGO["x"]], objects[:, OBJ["y"]] - ego[EGO["y"]]) < p.conflict_gap_m
    cmd = np.zeros(4)
    if route is not None and p.follow_lane:
        steer, _ = stanley_steer(route.frame, ego, StanleyParams(), s_hint=route.s)
        cmd[CMD["steer"]] = float(np.clip(steer / MAX_STEER, -1.0, 1.0))
    if clearing and route is not None:
        blocked = bool(near.any() and _ahead(ego, objects[near]).any())
        if not blocked:
            # hold clear_speed: throttle 0; brake down to it at the comfortable rate, coast below it
            cmd[CMD["brake"]] = p.brake if speed > p.clear_speed_mps + 0.5 else 0.0
            if speed < p.clear_speed_mps - 0.5:
                cmd[CMD["throttle"]] = 0.1
            return cmd, False, True
        cmd[CMD["brake"]] = p.emergency_brake
        return cmd, True, False
    emergency = speed > p.fast_speed_mps or bool(near.any())
    cmd[CMD["brake"]] = p.emergency_brake if emergency else (1.0 if speed < STANDSTILL_MPS else p.brake)
    return cmd, emergency, False


class CommandWatchdog:
    """Per frame: filter(t, dt, newest) -> the command to apply. `newest` is (t_cmd, cmd) of the
    newest valid command (t_cmd: the sim time of the frame it answers) or None."""

    def __init__(self, params: WatchdogParams):
        self.p = params
        self.active = False              # the MRM is in force
        self.fresh_since: Optional[float] = None
        self.takeovers = 0
        self.takeover_frames = 0
        self.emergency_frames = 0
        self.clear_frames = 0
        self.state = ("OK", "commands fresh")
        self.last_takeover_t: Optional[float] = None
        self.route: Optional[RouteFallback] = None
        self.clearing = False            # this take-over rolls clear of a conflict zone ...
        self.clear_until = 0.0           # ... whose end is here [m along the route]
        self.stop_short = False          # this take-over stops short of a zone at the emergency rate

    def reset(self, route: Optional[Route] = None) -> None:
        """A new episode (its route, if the MRM may steer along it and clear its zones)."""
        self.active = False
        self.fresh_since = None
        self.clearing = self.stop_short = False
        self.route = RouteFallback(route) if route is not None else None
        self.state = ("OK", "commands fresh")

    def filter(self, t: float, dt: float, newest, ego: np.ndarray, objects: np.ndarray) -> np.ndarray:
        eps = 1e-6
        age = None if newest is None else t - newest[0]
        if age is not None and age < -eps:      # stamped after the frame: not a valid command
            newest, age = None, None
        fresh = age is not None and -eps <= age <= dt + eps
        if self.route is not None:
            s_ego = self.route.locate(ego)
        if not self.p.enabled:
            return newest[1] if newest is not None else mrm_command(ego, objects, self.p)[0]
        if self.active:
            if fresh:
                if self.fresh_since is None:
                    self.fresh_since = newest[0]
                if t - self.fresh_since >= self.p.resume_s - eps:
                    self.active = False
                    self.fresh_since = None
                    self.state = ("OK", "commands fresh again: control handed back")
                    return newest[1]
            else:
                self.fresh_since = None
            return self._mrm(t, age, ego, objects)
        if fresh:
            self.state = ("OK", "commands fresh")
            return newest[1]
        if age is not None and age < self.p.timeout_s - eps:    # none newer than timeout_s: take over
            cmd = np.array(newest[1], dtype=np.float64)
            cmd[CMD["throttle"]] = 0.0
            self.state = ("WARN", f"command stale ({age:.2f} s sim): throttle cut")
            return cmd
        self.active = True
        self.takeovers += 1
        self.last_takeover_t = t
        self.fresh_since = None
        self.clearing = self.stop_short = False
        v = float(ego[EGO["speed"]])
        if self.route is not None and self.p.clear_zones and v > 0.5:
            m = self.p.clear_margin_m
            if self.route.zone_to_clear(s_ego, v, self.p.brake * MAX_BRAKE, m) is not None:
                z = self.route.zone_to_clear(s_ego, v, self.p.emergency_brake * MAX_BRAKE, m)
                if z is None:            # stops short of it at the emergency rate only: that rate
                    self.stop_short = True
                else:                    # in it, or cannot stop before it: roll clear
                    self.clearing, self.clear_until = True, z.s_end
        return self._mrm(t, age, ego, objects)

    def _mrm(self, t, age, ego, objects) -> np.ndarray:
        if self.clearing:
            # clear once the ego's tail is past that zone and overlaps no other (zones can chain)
            r, half = self.route, 0.5 * EGO_LENGTH_M
            if r.s - half >= self.clear_until + self.p.clear_margin_m:
                z = r.zone_to_clear(r.s, 0.0, 1.0, self.p.clear_margin_m)
                if z is None:
                    self.clearing = False
                else:
                    self.clear_until = z.s_end
        cmd, emergency, clearing = mrm_command(ego, objects, self.p, self.route, self.clearing)
        if self.stop_short and not clearing and float(ego[EGO["speed"]]) >= STANDSTILL_MPS:
            cmd[CMD["brake"]], emergency = max(cmd[CMD["brake"]], self.p.emergency_brake), True
        self.clearing = clearing
        self.takeover_frames += 1
        self.emergency_frames += int(emergency)
        self.clear_frames += int(clearing)
        why = "no valid command" if age is None else f"newest valid command {age:.2f} s old (sim)"
        how = ("rolling clear of a conflict zone" if clearing
               else f"{'emergency' if emergency else 'comfortable'} brake")
        self.state = ("ERROR", f"minimal-risk manoeuvre ({how}): {why}")
        return cmd
