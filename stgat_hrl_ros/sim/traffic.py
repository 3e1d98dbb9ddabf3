"""Background traffic: IDM on route rails with gap acceptance at conflict zones.

`TrafficVehicle` is an `IDMVehicle` subclass that carries the IDM parameters (set on the
subclass, never on `IDMVehicle`, so other highway-env envs in the process are unaffected) and
is what highway-env renders. The state of all traffic vehicles lives in flat numpy arrays on
`TrafficRoad` (a `Road` subclass) and is advanced vectorised, once per simulation frame:

1. leaders: vehicles ahead on a shared stretch of route (incl. just-merged / just-diverged),
   vehicles committed into a merge zone ahead, and the ego (geometric corridor check);
2. gap acceptance: before each merge / cross zone a vehicle without right of way stops at a
   virtual stop line unless every higher-priority participant (ego included) arrives later than
   it needs to clear the zone plus a time gap; everyone yields to a participant already
   committed into a zone (past its stop line or unable to stop before it);
3. IDM acceleration (min over leaders and stop lines), speed clamped >= 0, position advanced
   along the route rail (exact lane keeping, no closest-lane search);
4. despawn at route end, spawn at entries with a minimum gap to keep `vehicles` concurrent.
"""
from __future__ import annotations

import math
from typing import List, Optional

import numpy as np
from highway_env.road.road import Road
from highway_env.vehicle.behavior import IDMVehicle

from .network import ScenarioMap

STOP_MARGIN = 1.0     # [m] stop line before the zone start (front bumper)
B_COMMIT = 4.0        # [m/s^2] a vehicle that cannot stop before its stop line with this is committed
A_GO = 1.5            # [m/s^2] assumed acceleration when estimating arrival / clearing times
T_GAP_CROSS = 1.5     # [s] accepted time gap for crossing
T_GAP_MERGE = 1.2     # [s] accepted time gap for merging
LOOKAHEAD = 60.0      # [m] leader search / conflict horizon
PROJ_MARGIN = 12.0    # [m] shared stretches are extended by this for merge/diverge following
MERGE_LEAD = 4.0      # [m] a committed vehicle this far ahead (bumper gap) in a merge is followed, not waited for
SPAWN_GAP = 22.0      # [m] free distance needed at an entry to spawn
CRASH_CLEAR_S = 5.0   # [s] crashed traffic is removed after this time
EGO_REACTION_S = 0.8  # [s] perception-reaction time of traffic to the ego appearing in its way
                      #     (human drivers: 0.7-1.5 s); without it traffic reacted instantly and
                      #     with 9 m/s^2 to any ego cut-in, so an ego that never yields still
                      #     scored > 90 %: success rates would not measure junction behaviour.
BIG = 1e9


class TrafficVehicle(IDMVehicle):
    """IDM parameters of the background traffic (class attributes of this subclass only)."""

    ACC_MAX = 3.0              # [m/s^2]
    COMFORT_ACC_MAX = 2.0      # [m/s^2]  IDM a
    COMFORT_ACC_MIN = -3.0     # [m/s^2]  IDM -b
    DISTANCE_WANTED = 2.5      # [m] jam gap, bumper to bumper
    TIME_WANTED = 1.2          # [s]
    DELTA = 4.0
    MAX_DECEL = 6.5            # [m/s^2] hard braking of an attentive driver (tyre limit ~9)

    def __init__(self, road, position, heading, speed, vid: int, route_index: int, turn: int):
        super().__init__(None, position, heading, speed, enable_lane_change=False)
        self.road = road
        self.vid = vid
        self.route_index = route_index
        self.turn = turn

    def act(self, action=None):      # decisions are made vectorised by TrafficRoad.step
        pass

    def step(self, dt: float):       # dynamics are integrated vectorised by TrafficRoad.step
        pass


def _travel_time(dist: np.ndarray, v: np.ndarray, vmax: np.ndarray, a: float) -> np.ndarray:
    """Time to cover `dist` from speed v accelerating at a up to vmax (dist <= 0 -> 0)."""
    dist = np.maximum(dist, 0.0)
    vmax = np.maximum(vmax, v + 1e-3)
    d_acc = (vmax ** 2 - v ** 2) / (2 * a)
    t_acc = (-v + np.sqrt(v ** 2 + 2 * a * dist)) / a
    t_cruise = (vmax - v) / a + (dist - d_acc) / vmax
    return np.where(dist <= d_acc, t_acc, t_cruise)


class TrafficRoad(Road):
    """Road whose traffic is simulated by the vectorised model above."""

    def __init__(self, smap: ScenarioMap, np_random: np.random.Generator, vehicles_target: int,
                 record_history: bool = False, stress=None):
        super().__init__(network=smap.network, vehicles=[], np_random=np_random,
                         record_history=record_history)
        self.smap = smap
        self.target = int(vehicles_target)
        self.rng = np_random
        self.time = 0.0
        self.ego = None               # EgoVehicle or None
        self.ego_route: Optional[int] = None
        self.ego_s = 0.0
        self.ego_on_route = False
        self.ego_yielding = False
        self.next_id = 0
        self.stress = stress          # sim.stress.TrafficStress or None (the hooks below run only with one)
        self.stats = {"spawned": 0, "collisions": 0, "vehicles_in_collisions": 0}
        self._crashed_ids = set()
        self._crash_pairs = set()
        self._objs: List[TrafficVehicle] = []
        self._alloc(0)
        entries = sorted({(r.entry_arm, r.entry_lane) for r in smap.routes})
        self._routes_by_entry = {e: [r.index for r in smap.routes if (r.entry_arm, r.entry_lane) == e]
                                 for e in entries}
        # per route pair: start of the merge zone on the column route (for projection leaders)
        R = len(smap.routes)
        mb0 = np.where(smap.z_merge, smap.z_b0, np.inf)
        self._merge_b0 = np.min(mb0, axis=2) if smap.zK else np.full((R, R), np.inf)
        self._route_vcap = np.array([smap.speed_limit for _ in smap.routes])

    # ------------------------------------------------------------------ state arrays
    def _alloc(self, n: int) -> None:
        self.ids = np.zeros(n, np.int64)
        self.r = np.zeros(n, np.int64)
        self.s = np.zeros(n)
        self.v = np.zeros(n)
        self.a = np.zeros(n)
        self.vf = np.ones(n)          # desired-speed factor
        self.delta = np.full(n, TrafficVehicle.DELTA)
        self.L = np.full(n, TrafficVehicle.LENGTH)
        self.W = np.full(n, TrafficVehicle.WIDTH)
        self.xy = np.zeros((n, 2))
        self.h = np.zeros(n)
        self.k = np.zeros(n)
        self.crash_t = np.full(n, -1.0)
        self.wait = np.zeros(n)
        self.yielding = np.zeros(n, bool)
        self.prev_vel = np.zeros((n, 2))
        self.acc_xy = np.zeros((n, 2))
        self.vmax_here = np.zeros(n)
        self.ego_seen = np.zeros(n)   # [s] how long the ego has been continuously in this vehicle's way

    _ARRAYS = ("ids", "r", "s", "v", "a", "vf", "delta", "L", "W", "xy", "h", "k", "crash_t", "wait",
               "yielding", "prev_vel", "acc_xy", "vmax_here", "ego_seen")

    def _keep(self, mask: np.ndarray) -> None:
        for name in self._ARRAYS:
            setattr(self, name, getattr(self, name)[mask])
        self._objs = [o for o, m in zip(self._objs, mask) if m]

    def _append(self, route: int, s: float, v: float) -> None:
        smap = self.smap
        xy, h, k, vm = smap.rail_pose(np.array([route]), np.array([s]))
        vid = self.next_id
        self.next_id += 1
        vals = dict(ids=vid, r=route, s=s, v=v, a=0.0, vf=self.rng.uniform(0.85, 1.1),
                    delta=self.rng.uniform(*TrafficVehicle.DELTA_RANGE), L=TrafficVehicle.LENGTH,
                    W=TrafficVehicle.WIDTH, h=h[0], k=k[0], crash_t=-1.0, wait=0.0, yielding=False,
                    vmax_here=vm[0], ego_seen=0.0)
        for name in self._ARRAYS:
            arr = getattr(self, name)
            if name == "xy":
                new = xy
            elif name == "prev_vel":
                new = np.array([[v * math.cos(h[0]), v * math.sin(h[0])]])
            elif name == "acc_xy":
                new = np.zeros((1, 2))
            else:
                new = np.array([vals[name]], dtype=arr.dtype)
            setattr(self, name, np.concatenate([arr, new]))
        turn = smap.routes[route].turn
        self._objs.append(TrafficVehicle(self, xy[0].copy(), float(h[0]), v, vid, route, turn))
        self.stats["spawned"] += 1
        if self.stress is not None:
            self.stress.on_spawn(self)

    @property
    def count(self) -> int:
        return len(self.s)

    # ------------------------------------------------------------------ population
    def populate(self, avoid_xy: Optional[np.ndarray] = None, avoid_radius: float = 30.0) -> None:
        """Initial placement: random routes and positions, clear of zones, each other and the ego."""
        smap = self.smap
        tries = 0
        while self.count < self.target and tries < 40 * max(self.target, 1):
            tries += 1
            ri = int(self.rng.integers(len(smap.routes)))
            s = float(self.rng.uniform(0.0, smap.route_len[ri] - 10.0))
            if any(c0 - 15.0 < s < c1 + 8.0 for c0, c1 in smap.clusters[ri]):
                continue
            xy, h, k, vmax = smap.rail_pose(np.array([ri]), np.array([s]))
            if avoid_xy is not None and np.hypot(*(xy[0] - avoid_xy)) < avoid_radius:
                continue
            if self.count and np.min(np.hypot(*(self.xy - xy[0]).T)) < 14.0:
                continue
            self._append(ri, s, float(0.8 * vmax[0]))
        if self.stress is not None:
            self.stress.on_populate(self)

    def _spawn(self) -> None:
        smap = self.smap
        for _ in range(2):
            if self.count >= self.target:
                return
            entries = list(self._routes_by_entry.keys())
            e = entries[int(self.rng.integers(len(entries)))]
            ri = self._routes_by_entry[e][int(self.rng.integers(len(self._routes_by_entry[e])))]
            # nearest vehicle on any route from this entry lane (same first lane)
            same = np.array([smap.routes[x].lanes[0] == smap.routes[ri].lanes[0] for x in self.r], bool)
            s_min = np.min(self.s[same] - self.L[same] / 2) if same.any() else BIG
            if self.ego is not None and self.ego_route is not None and \
                    smap.routes[self.ego_route].lanes[0] == smap.routes[ri].lanes[0]:
                s_min = min(s_min, self.ego_s - self.ego.LENGTH / 2)
            if self.ego is not None:
                p0 = smap.route_points(ri)[0]
                if np.hypot(*(self.ego.position - p0)) < SPAWN_GAP:
                    continue
            if s_min < SPAWN_GAP:
                continue
            lead_v = self.v[same][np.argmin(self.s[same])] if same.any() else smap.speed_limit
            v0 = min(0.9 * smap.speed_limit, float(lead_v) + 2.0)
            self._append(ri, 0.0, v0)

    # ------------------------------------------------------------------ main update
    def act(self) -> None:
        pass

    def step(self, dt: float) -> None:
        """Advance traffic (and the ego) by dt; detect collisions; despawn / spawn."""
        self.time += dt
        if self.count:
            self._update_traffic(dt)
        if self.ego is not None:
            self.ego.step(dt)
        self._collisions()
        self._despawn()
        self._spawn()
        if self.stress is not None:
            self.stress.on_step(self, dt)

    def _participants(self):
        """Traffic + ego (if on its route) as arrays: route, s, v, L, is_ego, yielding."""
        n = self.count
        R, S, V, L, Y = self.r, self.s, self.v, self.L, self.yielding
        if self.ego is not None and self.ego_on_route:
            R = np.append(R, self.ego_route)
            S = np.append(S, self.ego_s)
            V = np.append(V, max(self.ego.speed, 0.0))
            L = np.append(L, self.ego.LENGTH)
            Y = np.append(Y, self.ego_yielding)
        return R, S, V, L, Y, n

    def _update_traffic(self, dt: float) -> None:
        smap = self.smap
        R, S, V, L, Y, n = self._participants()
        M = len(S)
        Rp = R[:n, None]
        Rq = R[None, :]
        Sp = S[:n, None]
        Sq = S[None, :]
        Lp = L[:n, None]
        Lq = L[None, :]
        not_self = np.ones((n, M), bool)
        not_self[np.arange(n), np.arange(n)] = False
        crashed_q = np.zeros(M, bool)
        crashed_q[:n] = self.crash_t >= 0

        # ---- 1. leaders on shared stretches (incl. just merged / just diverged)
        Sp3, Sq3, Lp3, Lq3 = Sp[:, :, None], Sq[:, :, None], Lp[:, :, None], Lq[:, :, None]
        sh = smap.sh_valid[Rp, Rq] & not_self[:, :, None]                     # (n, M, SH_MAX)
        sp = Sq3 - smap.sh_off[Rp, Rq]
        a0 = smap.sh_a0[Rp, Rq]
        lo = np.minimum(a0 - PROJ_MARGIN, smap.merge_lo[Rp, Rq])
        hi = smap.sh_a1[Rp, Rq] + PROJ_MARGIN
        on_shared = sp >= a0
        Vq = V[None, :, None]
        stop_q = Vq ** 2 / (2 * B_COMMIT)
        if M > n:
            stop_q = stop_q.copy()
            stop_q[:, n:, :] = 0.0        # the ego is not anticipated (see _gap_acceptance)
        committed_merge = (Sq3 + Lq3 / 2 + stop_q) > smap.merge_clb[Rp, Rq] - STOP_MARGIN
        lead = sh & (sp > Sp3) & (sp >= lo) & (sp <= hi) & (Sp3 >= lo) & (Sp3 <= hi) & (on_shared | committed_merge)
        gap = np.where(lead, sp - Sp3 - (Lp3 + Lq3) / 2, BIG).min(axis=2)
        j = np.argmin(gap, axis=1)
        g_lead = gap[np.arange(n), j]
        v_lead = np.where(g_lead < BIG, V[j], 0.0)
        ego_lead = (j >= n) & (g_lead < BIG / 2)

        # ---- 2. conflict zones: gap acceptance at cluster stop lines, occupied-zone safety stop
        vmax_p = smap.speed_limit * self.vf
        g_stop = np.full(n, BIG)
        yielding = np.zeros(n, bool)
        if smap.zK:
            zv = smap.z_valid[Rp, Rq] & not_self[:, :, None]          # (n, M, K)
            if zv.any():
                g_stop, yielding = self._gap_acceptance(zv, Rp, Rq, S, V, L, Y, n, M, vmax_p, crashed_q)
        self.yielding = yielding
        # ---- 3. ego as obstacle (corridor along each vehicle's rail)
        g_ego = np.full(n, BIG)
        v_ego = 0.0
        if self.ego is not None:
            g_ego, v_ego = self._ego_corridor(n)
            # react to the ego (as leader or in the corridor) only after the reaction time
            in_way = ego_lead | (g_ego < BIG / 2)
            self.ego_seen = np.where(in_way, self.ego_seen + dt, 0.0)
            late = self.ego_seen < EGO_REACTION_S - 1e-9
            g_ego = np.where(late, BIG, g_ego)
            if M > n:
                g_lead = np.where(ego_lead & late, BIG, g_lead)

        # ---- 4. IDM
        P = TrafficVehicle
        v = self.v
        v0 = np.maximum(np.minimum(self.vf * smap.speed_limit, self.vmax_here), 0.5)
        if self.stress is not None:
            v0 = self.stress.desired_speed(self, v0)
        free = 1.0 - np.power(np.maximum(v, 0.0) / v0, self.delta)
        ab = 2.0 * math.sqrt(P.COMFORT_ACC_MAX * -P.COMFORT_ACC_MIN)

        def inter(g, vl):
            g = np.maximum(g, 0.05)
            s_star = P.DISTANCE_WANTED + np.maximum(v * P.TIME_WANTED + v * (v - vl) / ab, 0.0)
            return np.where(g < BIG / 2, (s_star / g) ** 2, 0.0)

        term = np.maximum(np.maximum(inter(g_lead, v_lead), inter(g_stop, 0.0)), inter(g_ego, v_ego))
        acc = P.COMFORT_ACC_MAX * (free - term)
        acc = np.clip(acc, -P.MAX_DECEL, P.ACC_MAX)
        if self.stress is not None:
            acc = self.stress.on_accel(self, acc, dt)
        crashed = self.crash_t >= 0
        acc[crashed] = -P.MAX_DECEL
        v_new = np.maximum(v + acc * dt, 0.0)
        ds = np.where(v_new > 0, 0.5 * (v + v_new) * dt, np.where(acc < 0, v * v / (2 * -np.minimum(acc, -1e-6)), 0.0))
        ds = np.minimum(ds, 0.5 * (v + v_new) * dt + 1e-9)
        self.s = self.s + ds
        self.a = (v_new - v) / dt
        self.v = v_new
        self.wait = np.where(self.yielding & (v_new < 0.2), self.wait + dt, 0.0)
        xy, h, k, vmax = smap.rail_pose(self.r, np.minimum(self.s, smap.route_len[self.r]))
        self.xy, self.h, self.k, self.vmax_here = xy, h, k, vmax
        vel = np.stack([v_new * np.cos(h), v_new * np.sin(h)], axis=1)
        self.acc_xy = (vel - self.prev_vel) / dt
        self.prev_vel = vel

    def _gap_acceptance(self, zv, Rp, Rq, S, V, L, Y, n, M, vmax_p, crashed_q):
        """Stop-line gaps (n,) and yielding flags from the conflict-zone rules (see module doc)."""
        smap = self.smap
        a_p = smap.z_a0[Rp, Rq]
        b_p = smap.z_a1[Rp, Rq]
        a_q = smap.z_b0[Rp, Rq]
        b_q = smap.z_b1[Rp, Rq]
        cla = smap.z_cla[Rp, Rq]
        clb = smap.z_clb[Rp, Rq]
        prio = smap.z_prio[Rp, Rq]
        merge = smap.z_merge[Rp, Rq]
        Sp, Lp, Vp = S[:n, None, None], L[:n, None, None], V[:n, None, None]
        Sq, Lq, Vq = S[None, :, None], L[None, :, None], V[None, :, None]
        front_p, rear_p = Sp + Lp / 2, Sp - Lp / 2
        front_q, rear_q = Sq + Lq / 2, Sq - Lq / 2
        act = zv & (rear_p < b_p) & (front_p > cla - LOOKAHEAD) & (rear_q < b_q) & (front_q > clb - LOOKAHEAD)
        g_stop = np.full(n, BIG)
        yielding = np.zeros(n, bool)
        if not act.any():
            return g_stop, yielding
        cr = crashed_q[None, :, None]
        stop_d_p = Vp ** 2 / (2 * B_COMMIT)
        stop_d_q = Vq ** 2 / (2 * B_COMMIT)
        p_comm = front_p + stop_d_p > cla - STOP_MARGIN
        q_comm = (front_q + stop_d_q > clb - STOP_MARGIN) | (cr & (front_q > a_q - 2.0))
        if M > n:
            # Traffic does not anticipate the ego: it counts as committed only once its front is
            # past its stop line (a driver notices a violation when it happens). Anticipating it
            # from "cannot stop any more" made traffic yield to an ego that never yields, so a
            # driver without junction reasoning scored 100 % and success rates meant nothing.
            ego_q = np.zeros((1, M, 1), bool)
            ego_q[0, n:, 0] = True
            # ...and it is noticed one reaction time after crossing the line
            q_comm = np.where(ego_q, front_q - Vq * EGO_REACTION_S > clb - STOP_MARGIN, q_comm)
        vq_max = np.full((1, M, 1), smap.speed_limit)
        vp_max = vmax_p[:, None, None]
        p_in = _travel_time(a_p - front_p, Vp, vp_max, A_GO)
        p_out = _travel_time(b_p - rear_p, Vp, vp_max, A_GO)
        q_in = _travel_time(a_q - front_q, Vq, vq_max, A_GO)
        q_out = np.where(cr, BIG, _travel_time(b_q - rear_q, Vq, vq_max, A_GO))
        q_in = np.where((Y[None, :, None] | cr) & ~q_comm, BIG, q_in)     # q waits for someone else
        tg = np.where(merge, T_GAP_MERGE, T_GAP_CROSS)
        # a committed q that is ahead in a merge is followed (step 1), not waited for
        ahead_merge = merge & q_comm & ((b_p - Sp) - (b_q - Sq) > Lq + MERGE_LEAD)
        # (a) before the cluster stop line: the whole cluster must be free
        conflict_comm = q_comm & ~ahead_merge & ~((p_in > q_out + 0.5) | (p_out + tg < q_in))
        if M > n:
            # like CARLA's traffic manager, a vehicle with right of way does not give it up to an
            # ego that takes it: it only brakes once the ego is physically in its way (step 3)
            conflict_comm = conflict_comm & ~(ego_q & prio)
        conflict_prio = ~q_comm & ~prio & ~(q_in > p_out + tg)
        must = act & ~p_comm & (conflict_comm | conflict_prio)
        if self.stress is not None:
            must &= ~self.stress.ignores_priority(self)[:, None, None]
        stop_cluster = np.where(must, cla - STOP_MARGIN - front_p, BIG)
        # (b) committed: stop before a zone that is physically occupied, if still possible
        occupied = act & p_comm & (front_q > a_q) & (rear_q < b_q) & ~ahead_merge & \
            (front_p + stop_d_p < a_p - 0.5) & (front_p < a_p)
        stop_zone = np.where(occupied, a_p - 0.5 - front_p, BIG)
        g = np.minimum(np.min(stop_cluster, axis=(1, 2)), np.min(stop_zone, axis=(1, 2)))
        hit = g < BIG / 2
        g_stop = np.where(hit, np.maximum(g, 0.05), BIG)
        yielding = must.any(axis=(1, 2))
        return g_stop, yielding

    def _ego_corridor(self, n: int):
        """Gap [m] from each traffic vehicle to the ego along its own rail (BIG if not in the way)."""
        smap = self.smap
        ego = self.ego
        e = ego.position
        g = np.full(n, BIG)
        d = self.xy - e
        dist = np.hypot(d[:, 0], d[:, 1])
        cand = np.nonzero(dist < LOOKAHEAD)[0]
        for i in cand:
            ri = self.r[i]
            o, m = smap.rail_off[ri], smap.rail_n[ri]
            i0 = int(self.s[i] / 0.25)
            i1 = min(m, i0 + int(LOOKAHEAD / 0.25))
            pts = smap.rail_xy[o + i0:o + i1:4]
            if len(pts) == 0:
                continue
            dd = np.hypot(pts[:, 0] - e[0], pts[:, 1] - e[1])
            rel = ego.heading - self.h[i]
            thr = TrafficVehicle.WIDTH / 2 + 0.3 + ego.WIDTH / 2 * abs(math.cos(rel)) + \
                ego.LENGTH / 2 * abs(math.sin(rel))
            hit = np.nonzero(dd < thr)[0]
            if len(hit):
                g[i] = max(hit[0] * 1.0 - self.L[i] / 2 - 0.5, 0.05)
        vdir = np.array([math.cos(ego.heading), math.sin(ego.heading)]) * max(ego.speed, 0.0)
        vl = np.maximum(np.cos(self.h) * vdir[0] + np.sin(self.h) * vdir[1], 0.0)
        return g, vl

    # ------------------------------------------------------------------ collisions / lifecycle
    def _collisions(self) -> None:
        n = self.count
        xy = self.xy
        h = self.h
        L, W = self.L, self.W
        ego_crash = False
        if self.ego is not None:
            xy = np.vstack([xy, self.ego.position[None, :]]) if n else self.ego.position[None, :].copy()
            h = np.append(h, self.ego.heading)
            L = np.append(L, self.ego.LENGTH)
            W = np.append(W, self.ego.WIDTH)
        m = len(xy)
        if m < 2:
            return
        diag = np.hypot(L, W)
        d = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
        iu, ju = np.nonzero(np.triu(d < (diag[:, None] + diag[None, :]) / 2, 1))
        for a, b in zip(iu.tolist(), ju.tolist()):
            if not _obb_overlap(xy[a], h[a], L[a], W[a], xy[b], h[b], L[b], W[b]):
                continue
            for x in (a, b):
                if x < n:
                    if self.crash_t[x] < 0:
                        self.crash_t[x] = self.time
                        self._objs[x].crashed = True
                    if int(self.ids[x]) not in self._crashed_ids and (a < n and b < n):
                        self._crashed_ids.add(int(self.ids[x]))
                else:
                    ego_crash = True
            if a < n and b < n:
                pair = (min(int(self.ids[a]), int(self.ids[b])), max(int(self.ids[a]), int(self.ids[b])))
                if pair not in self._crash_pairs:
                    self._crash_pairs.add(pair)
                    self.stats["collisions"] += 1
        self.stats["vehicles_in_collisions"] = len(self._crashed_ids)
        if ego_crash:
            self.ego.crashed = True

    def _despawn(self) -> None:
        if not self.count:
            return
        keep = self.s < self.smap.route_len[self.r] - 0.5
        keep &= ~((self.crash_t >= 0) & (self.time - self.crash_t > CRASH_CLEAR_S))
        if not keep.all():
            self._keep(keep)

    # ------------------------------------------------------------------ rendering sync
    def sync_objects(self) -> None:
        """Copy array state into the TrafficVehicle objects (rendering, highway-env tools)."""
        for i, o in enumerate(self._objs):
            o.position = self.xy[i].copy()
            o.heading = float(self.h[i])
            o.speed = float(self.v[i])
        self.vehicles = ([self.ego] if self.ego is not None else []) + list(self._objs)


def _obb_overlap(p1, h1, l1, w1, p2, h2, l2, w2) -> bool:
    """Separating-axis test for two oriented rectangles."""
    c1, s1, c2, s2 = math.cos(h1), math.sin(h1), math.cos(h2), math.sin(h2)
    axes = ((c1, s1), (-s1, c1), (c2, s2), (-s2, c2))
    dx, dy = p2[0] - p1[0], p2[1] - p1[1]
    for ax, ay in axes:
        r1 = 0.5 * l1 * abs(c1 * ax + s1 * ay) + 0.5 * w1 * abs(-s1 * ax + c1 * ay)
        r2 = 0.5 * l2 * abs(c2 * ax + s2 * ay) + 0.5 * w2 * abs(-s2 * ax + c2 * ay)
        if abs(dx * ax + dy * ay) > r1 + r2:
            return False
    return True

