"""Baseline ego drivers: `idm` (lane keeping + IDM car following) and `fsm-ttc` (the paper's
FSM-TTC baseline: cruise / follow / yield / stop / go, gated by time-to-collision and time gaps
at the route's conflict zones).

Both see the world only through the sensor rig (front camera by default) and act through the
same low-level command (steer, throttle, brake, turn signal) as the learned controller.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..core.control.tracker import SpeedController, SpeedParams, StanleyParams, make_command, stanley_steer
from ..core.frenet import FrenetFrame, RouteFollower
from ..core.perception.stage import detect_and_track
from ..core.perception.sensor import TRACK_MEMORY_S, SensorRig, TrackMemory
from ..core.perception.stress import Detector, SensingStress
from ..core.prediction.kinematic import ctrv_offset
from ..core.types import EGO, OBJ, Observation, Route


@dataclass
class IDMParams:
    """Intelligent Driver Model (Treiber 2000) for the ego's longitudinal control."""
    time_headway: float = 1.5     # [s] T
    min_gap: float = 3.0          # [m] s0
    accel: float = 2.0            # [m/s^2] a
    comfort_decel: float = 3.0    # [m/s^2] b
    delta: float = 4.0            # [-] acceleration exponent
    lat_accel_max: float = 2.5    # [m/s^2] curve speed limit v = sqrt(a_lat / kappa)
    lookahead: float = 60.0       # [m] leader search range along the route
    preview: float = 25.0         # [m] curvature preview for the curve speed limit


@dataclass
class FSMParams:
    """Gap acceptance at conflict zones (time-gap / TTC gating)."""
    horizon: float = 6.0          # [s] prediction horizon for conflict-zone occupancy
    gap_before: float = 1.5       # [s] required gap before another vehicle reaches the zone
    gap_after: float = 1.0        # [s] required gap after it has left
    zone_radius: float = 3.0      # [m] a vehicle within this distance of the zone occupies it
    stop_margin: float = 2.0      # [m] stop this far before the zone start
    approach: float = 45.0        # [m] start checking zones this far ahead
    go_accel: float = 1.5         # [m/s^2] assumed acceleration when estimating ego arrival
    clear_frames: int = 3         # frames the gap must stay open before GO from STOP
    ttc_brake: float = 1.6        # [s] emergency brake if a predicted box contact is sooner
    ttc_radius: float = 2.2       # [m] centre distance treated as contact in the TTC check


def ctrv_rollout(x, y, yaw, v, yaw_rate, horizon: float, dt: float) -> np.ndarray:
    """Closed-form constant turn-rate and velocity positions (N, K, 2) at t = dt..horizon."""
    t = np.arange(1, int(round(horizon / dt)) + 1) * dt
    x, y, yaw, v, w = (np.asarray(a, dtype=np.float64)[:, None] for a in (x, y, yaw, v, yaw_rate))
    dx, dy, _ = ctrv_offset(v, yaw, w, t, straight_eps=1e-3)
    return np.stack([x + dx, y + dy], axis=-1)


class IDMDriver:
    """Route following: Stanley lane keeping on the route centreline + IDM speed control.

    No junction reasoning: it only reacts to a leader inside its own corridor.
    """

    name = "idm"

    def __init__(self, sensor: Optional[SensorRig] = None, idm: IDMParams = IDMParams(),
                 stanley: StanleyParams = StanleyParams(), speed: SpeedParams = SpeedParams(),
                 dt: float = 0.1, memory_s: float = TRACK_MEMORY_S, sensing: Optional[SensingStress] = None):
        self.sensor = sensor or SensorRig("front")
        self.detector = Detector(self.sensor, sensing)   # the rig's detections, under the sensing stresses
        self.memory = TrackMemory(memory_s)
        self.idm = idm
        self.stanley = stanley
        self.speed_ctrl = SpeedController(speed, dt)
        self.dt = dt
        self.route: Optional[Route] = None
        self.frame: Optional[FrenetFrame] = None
        self.s = 0.0

    def reset(self, route: Route, seed: int = 0) -> None:
        self.route = route
        self.follow = RouteFollower(route.centerline)
        self.frame = self.follow.frame
        self.s = None
        self.speed_ctrl.reset()
        self.memory.reset()
        self.detector.reset(seed)

    # -- helpers --------------------------------------------------------------------------
    def _curve_speed(self, s: float) -> float:
        ss = np.linspace(s, s + self.idm.preview, 12)
        kappa = np.max(np.abs(self.frame.curvature_at(ss)))
        return float(np.sqrt(self.idm.lat_accel_max / max(kappa, 1e-4)))

    def _project(self, objects: np.ndarray, s_ego: float):
        """Frenet (s, d) of objects and their speed along the route [m, m, m/s]."""
        xy = objects[:, [OBJ["x"], OBJ["y"]]]
        s, d = self.frame.to_frenet(xy, s_hint=s_ego, window=(-40.0, self.idm.lookahead + 10.0))
        h = self.frame.heading_at(s)
        v_along = objects[:, OBJ["vx"]] * np.cos(h) + objects[:, OBJ["vy"]] * np.sin(h)
        return s, d, v_along

    def _idm_accel(self, v: float, v0: float, gap: float, dv: float) -> float:
        p = self.idm
        free = 1.0 - (v / max(v0, 0.1)) ** p.delta
        if not np.isfinite(gap):
            return p.accel * free
        s_star = p.min_gap + max(0.0, v * p.time_headway + v * dv / (2.0 * np.sqrt(p.accel * p.comfort_decel)))
        return p.accel * (free - (s_star / max(gap, 0.1)) ** 2)

    def _leader_gap(self, ego, objs, s_obj, d_obj, v_obj, s_ego):
        """Bumper gap [m] and speed [m/s] of the nearest object ahead inside the ego corridor."""
        half = 0.5 * self.route.lane_width + 0.3
        ahead = (s_obj > s_ego) & (s_obj < s_ego + self.idm.lookahead) & \
                (np.abs(d_obj) < half + 0.5 * objs[:, OBJ["width"]] * 0.5)
        if not np.any(ahead):
            return np.inf, 0.0
        i = np.argmin(np.where(ahead, s_obj, np.inf))
        gap = s_obj[i] - s_ego - 0.5 * (ego[EGO["length"]] + objs[i, OBJ["length"]])
        return float(gap), float(max(v_obj[i], 0.0))

    def _perceive(self, obs: Observation):
        ego = obs.ego
        objs = detect_and_track(self.detector, self.memory, obs)
        self.s = self.follow.s(ego[[EGO["x"], EGO["y"]]])
        if len(objs):
            s_obj, d_obj, v_obj = self._project(objs, self.s)
        else:
            s_obj = d_obj = v_obj = np.zeros(0)
        return ego, objs, s_obj, d_obj, v_obj

    def _command(self, ego, a_des: float, v_ref: float) -> np.ndarray:
        steer, _ = stanley_steer(self.frame, ego, self.stanley, s_hint=self.s)
        throttle, brake = self.speed_ctrl.pedals(a_des, ego[EGO["speed"]], v_ref)
        return make_command(steer, throttle, brake, self.route.turn)

    def _follow(self, obs: Observation):
        """Perceive, then IDM car following. Returns (ego, objs, s_obj, d_obj, v, v0, gap, a)."""
        ego, objs, s_obj, d_obj, v_obj = self._perceive(obs)
        v = float(ego[EGO["speed"]])
        v0 = min(self.route.speed_limit, self._curve_speed(self.s))
        gap, v_lead = self._leader_gap(ego, objs, s_obj, d_obj, v_obj, self.s)
        return ego, objs, s_obj, d_obj, v, v0, gap, self._idm_accel(v, v0, gap, v - v_lead)

    def act(self, obs: Observation) -> np.ndarray:
        ego, _, _, _, _, v0, _, a = self._follow(obs)
        return self._command(ego, a, v0)


class FSMTTCDriver(IDMDriver):
    """Finite-state machine gated by time-to-collision at conflict zones (the FSM-TTC baseline).

    States: CRUISE (free road), FOLLOW (IDM leader), YIELD (braking to the stop line because the
    predicted occupancy of the next conflict zone leaves no acceptable gap), STOP (waiting at the
    line), GO (committed through the zone: only the emergency TTC brake can stop it).
    """

    name = "fsm-ttc"

    def __init__(self, sensor: Optional[SensorRig] = None, fsm: FSMParams = FSMParams(), **kw):
        super().__init__(sensor=sensor, **kw)
        self.fsm = fsm
        self.state = "CRUISE"
        self._clear = 0
        self._committed: set = set()

    def reset(self, route: Route, seed: int = 0) -> None:
        super().reset(route, seed)
        self.state = "CRUISE"
        self._clear = 0
        self._committed = set()
        self._zone_pts = [self.frame.point_at(np.linspace(z.s_start, z.s_end, max(2, int(z.s_end - z.s_start) + 2)))
                          for z in route.conflict_zones]

    def _arrival(self, v: float, dist: float) -> float:
        """Time [s] for the ego to cover dist [m] from speed v accelerating at go_accel to the limit."""
        if dist <= 0:
            return 0.0
        a, vmax = self.fsm.go_accel, max(self.route.speed_limit, 0.5)
        t_acc = max(vmax - v, 0.0) / a
        d_acc = v * t_acc + 0.5 * a * t_acc ** 2
        if dist <= d_acc:
            return float((-v + np.sqrt(v * v + 2 * a * dist)) / a)
        return float(t_acc + (dist - d_acc) / vmax)

    def _zone_blocked(self, zi: int, ego, objs, s_obj, d_obj, preds) -> bool:
        z = self.route.conflict_zones[zi]
        v = float(ego[EGO["speed"]])
        t_in = self._arrival(v, z.s_start - self.s - 0.5 * ego[EGO["length"]])
        t_out = self._arrival(v, z.s_end - self.s + 0.5 * ego[EGO["length"]])
        if len(objs) == 0:
            return False
        # vehicles in our own corridor (leader / follower) are handled by IDM, not by the zone
        own = np.abs(d_obj) < 0.5 * self.route.lane_width + 0.5
        pts = self._zone_pts[zi]
        now = np.stack([objs[:, OBJ["x"]], objs[:, OBJ["y"]]], -1)[:, None, :]
        traj = np.concatenate([now, preds], axis=1)                                # (N, K+1, 2)
        dist = np.min(np.linalg.norm(traj[:, :, None, :] - pts[None, None], axis=-1), axis=2)
        inside = dist < self.fsm.zone_radius                                        # (N, K+1)
        t = np.arange(traj.shape[1]) * self.dt
        for i in np.flatnonzero(inside.any(axis=1) & ~own):
            ts = t[inside[i]]
            if ts[0] - self.fsm.gap_before < t_out and ts[-1] + self.fsm.gap_after > t_in:
                return True
        return False

    def _ttc_emergency(self, ego, objs, s_obj, d_obj, preds) -> bool:
        """True if a CTRV-predicted object comes within ttc_radius of the ego's path sooner than
        ttc_brake. Followers in our own corridor are ignored: braking for them makes it worse."""
        follower = (np.abs(d_obj) < 0.5 * self.route.lane_width + 0.5) & (s_obj < self.s)
        preds = preds[~follower]
        if len(preds) == 0:
            return False
        k = int(round(self.fsm.ttc_brake / self.dt))
        v = float(ego[EGO["speed"]])
        s_future = self.s + v * np.arange(1, k + 1) * self.dt
        ego_path = self.frame.point_at(s_future)                                    # (k, 2)
        gap = np.linalg.norm(preds[:, :k] - ego_path[None], axis=-1)
        return bool(np.any(gap < self.fsm.ttc_radius))

    def act(self, obs: Observation) -> np.ndarray:
        ego, objs, s_obj, d_obj, v, v0, gap, a = self._follow(obs)
        state = "FOLLOW" if np.isfinite(gap) and gap < 40.0 else "CRUISE"
        preds = ctrv_rollout(objs[:, OBJ["x"]], objs[:, OBJ["y"]], objs[:, OBJ["yaw"]],
                             np.hypot(objs[:, OBJ["vx"]], objs[:, OBJ["vy"]]), objs[:, OBJ["yaw_rate"]],
                             self.fsm.horizon, self.dt) if len(objs) else np.zeros((0, 1, 2))
        for zi, z in enumerate(self.route.conflict_zones):
            if z.s_end < self.s - 0.5 * ego[EGO["length"]] or zi in self._committed:
                continue
            dist_line = z.s_start - self.fsm.stop_margin - self.s - 0.5 * ego[EGO["length"]]
            if dist_line > self.fsm.approach:
                break
            if dist_line < -self.fsm.stop_margin:       # front already in the zone: committed
                self._committed.add(zi)
                continue
            if self._zone_blocked(zi, ego, objs, s_obj, d_obj, preds):
                self._clear = 0
                if v * v / (2.0 * 6.0) < dist_line + 1.0:   # can still stop before the line
                    a = min(a, self._idm_accel(v, v0, max(dist_line, 0.0), v))
                    state = "STOP" if v < 0.5 else "YIELD"
                else:
                    self._committed.add(zi)
                    state = "GO"
            elif self.state in ("STOP", "YIELD") and self._clear < self.fsm.clear_frames:
                self._clear += 1
                a = min(a, self._idm_accel(v, v0, max(dist_line, 0.0), v))
                state = self.state
            else:
                state = "GO" if self.state in ("STOP", "YIELD", "GO") else state
            break   # only the next zone matters
        if self._ttc_emergency(ego, objs, s_obj, d_obj, preds):
            a = -8.0
        self.state = state
        return self._command(ego, a, v0 if a > -8.0 else 0.0)
