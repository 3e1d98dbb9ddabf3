"""The bridge's command watchdog (the vehicle interface's minimal-risk manoeuvre) as plain logic,
with no ROS in it, so that it can be tested frame by frame. The design is described in
ros/nodes/sim_bridge_node.py's docstring and ros/README.md ("Watchdogs").
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from ..core.types import CMD, EGO, OBJ

STANDSTILL_MPS = 0.1    # [m/s] below this the MRM holds the full brake


@dataclass
class WatchdogParams:
    timeout_s: float = 0.2           # [s sim] newest valid command older than this: take-over
    resume_s: float = 0.3            # [s sim] valid commands in a row before control is handed back
    brake: float = 0.375             # comfortable MRM brake (x MAX_BRAKE 8 m/s^2 = 3 m/s^2)
    emergency_brake: float = 1.0     # emergency MRM brake (8 m/s^2)
    fast_speed_mps: float = 8.0      # [m/s] ego faster than this: emergency rate
    conflict_gap_m: float = 12.0     # [m] another vehicle this close (centre to centre): emergency rate
    enabled: bool = True             # False only for the mutation check of the tests


def mrm_command(ego: np.ndarray, objects: np.ndarray, p: WatchdogParams) -> Tuple[np.ndarray, bool]:
    """The MRM command for one frame and whether it is the emergency rate."""
    speed = float(ego[EGO["speed"]])
    emergency = speed > p.fast_speed_mps
    if not emergency and objects is not None and len(objects):
        d = np.hypot(objects[:, OBJ["x"]] - ego[EGO["x"]], objects[:, OBJ["y"]] - ego[EGO["y"]])
        emergency = bool(np.min(d) < p.conflict_gap_m)
    cmd = np.zeros(4)
    cmd[CMD["brake"]] = p.emergency_brake if emergency else (1.0 if speed < STANDSTILL_MPS else p.brake)
    return cmd, emergency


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
        self.state = ("OK", "commands fresh")
        self.last_takeover_t: Optional[float] = None

    def reset(self) -> None:
        """A new episode: the first frame waits for its command as usual."""
        self.active = False
        self.fresh_since = None
        self.state = ("OK", "commands fresh")

    def filter(self, t: float, dt: float, newest, ego: np.ndarray, objects: np.ndarray) -> np.ndarray:
        eps = 1e-6
        age = None if newest is None else t - newest[0]
        if age is not None and age < -eps:      # stamped after the frame: not a valid command
            newest, age = None, None
        fresh = age is not None and -eps <= age <= dt + eps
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
        return self._mrm(t, age, ego, objects)

    def _mrm(self, t, age, ego, objects) -> np.ndarray:
        cmd, emergency = mrm_command(ego, objects, self.p)
        self.takeover_frames += 1
        self.emergency_frames += int(emergency)
        why = "no valid command" if age is None else f"newest valid command {age:.2f} s old (sim)"
        self.state = ("ERROR", f"minimal-risk manoeuvre ({'emergency' if emergency else 'comfortable'} "
                               f"brake): {why}")
        return cmd
