"""Scenario road networks built from highway-env lanes, plus the precomputed route tables.

Geometry is designed in the REP-103 map frame (x east, y north, counter-clockwise angles) and
converted exactly once into highway-env's screen frame (y down) when a lane is created:
``screen = (x, -y)``, ``phase_screen = -phase_map``.

A `ScenarioMap` holds
- the highway-env `RoadNetwork` (StraightLane / CircularLane only: PolyLane is slow),
- every traffic movement as a `RouteSpec` (explicit lane ids, no `None`),
- dense rails (0.25 m) per route in screen coordinates, used by the traffic model,
- the pairwise tables the traffic model needs: shared stretches (who follows whom) and conflict
  zones (merge / cross / diverge) with a right-of-way decision per zone.
Maps are built once per process and cached (they are immutable).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Dict, List, Tuple

import numpy as np
from highway_env.road.lane import AbstractLane, CircularLane, LineType, StraightLane
from highway_env.road.road import RoadNetwork

LaneKey = Tuple[str, str, int]

LANE_WIDTH = 4.0          # [m]
RAIL_DS = 0.25            # [m] rail sampling step
CONFLICT_DIST = 3.0       # [m] centre-line distance below which two paths conflict
SH_MAX = 2               # max separate shared stretches per route pair
CLUSTER_GAP = 6.0         # [m] conflict zones closer than this along a route are decided together
N, S, C = LineType.NONE, LineType.STRIPED, LineType.CONTINUOUS


def _scr(p) -> np.ndarray:
    """map -> screen (flip y)."""
    return np.array([float(p[0]), -float(p[1])])


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class MapBuilder:
    """Adds highway-env lanes to a RoadNetwork from map-frame geometry."""

    def __init__(self) -> None:
        self.net = RoadNetwork()
        self.priority: Dict[LaneKey, int] = {}

    def _add(self, a: str, b: str, lane: AbstractLane) -> LaneKey:
        self.net.add_lane(a, b, lane)
        key = (a, b, len(self.net.graph[a][b]) - 1)
        return key

    def straight(self, a, b, p0, p1, lines=(N, N), speed=10.0, priority=0) -> LaneKey:
        lane = StraightLane(_scr(p0), _scr(p1), width=LANE_WIDTH, line_types=list(lines),
                            speed_limit=speed, priority=priority)
        return self._add(a, b, lane)

    def arc(self, a, b, center, radius, phi0, phi1, lines=(N, N), speed=10.0, priority=0) -> LaneKey:
        """Map-frame arc from phase phi0 to phi1 (phi1 > phi0: counter-clockwise)."""
        ccw = phi1 > phi0
        lane = CircularLane(_scr(center), radius, -phi0, -phi1, clockwise=not ccw, width=LANE_WIDTH,
                            line_types=list(lines), speed_limit=speed, priority=priority)
        return self._add(a, b, lane)

    def fillet(self, name: str, a: str, b: str, p1, h1: float, p2, h2: float,
               lines=(N, N), speed=10.0, priority=0) -> List[LaneKey]:
        """Connect ray (p1, h1) to ray (p2, h2) with straight + tangent arc + straight.

        The arc radius is the largest that fits (tangent length = the shorter leg), the longer
        leg gets a StraightLane, so consecutive pieces join exactly (C1 continuity).
        """
        p1 = np.asarray(p1, float)
        p2 = np.asarray(p2, float)
        d1 = np.array([math.cos(h1), math.sin(h1)])
        d2 = np.array([math.cos(h2), math.sin(h2)])
        delta = _wrap(h2 - h1)
        # p1 + t1 d1 = p2 - t2 d2
        m = np.array([[d1[0], d2[0]], [d1[1], d2[1]]])
        t1, t2 = np.linalg.solve(m, p2 - p1)
        assert t1 > 0 and t2 > 0, (name, t1, t2)
        x = p1 + t1 * d1
        tan_half = math.tan(abs(delta) / 2)
        tlen = min(t1, t2)
        r = tlen / tan_half
        a_pt = x - tlen * d1
        b_pt = x + tlen * d2
        left = np.array([-d1[1], d1[0]])
        center = a_pt + (r if delta > 0 else -r) * left
        phi0 = math.atan2(a_pt[1] - center[1], a_pt[0] - center[0])
        phi1 = phi0 + delta
        keys: List[LaneKey] = []
        node = a
        if t1 - tlen > 0.05:
            keys.append(self.straight(node, f"{name}:a", p1, a_pt, lines, speed, priority))
            node = f"{name}:a"
        last = b if t2 - tlen <= 0.05 else f"{name}:b"
        keys.append(self.arc(node, last, center, r, phi0, phi1, lines, speed, priority))
        if t2 - tlen > 0.05:
            keys.append(self.straight(last, b, b_pt, p2, lines, speed, priority))
        return keys


@dataclass
class RouteSpec:
    """One traffic movement from an entry lane to an exit lane (explicit lane ids)."""

    index: int
    lanes: List[LaneKey]
    entry: str            # arm name, e.g. "east"
    exit: str
    entry_arm: int
    exit_arm: int
    turn: int             # -1 right, 0 straight, +1 left
    turn_angle: float     # [rad] signed heading change (map frame, + = left)
    entry_lane: int       # lane id on the entry arm (0 = left / inner, 1 = right / outer)
    # rails (screen frame), filled by ScenarioMap
    lane_s0: np.ndarray = field(default=None, repr=False)   # start s of each lane along the route
    length: float = 0.0
    junction_s: Tuple[float, float] = (0.0, 0.0)             # [s] where the entry arm ends / exit arm starts


@dataclass
class Zone:
    """Conflict between route A (row) and route B (column): s-intervals on both."""

    a0: float
    a1: float
    b0: float
    b1: float
    kind: str             # merge | cross | diverge
    a_has_priority: bool


class ScenarioMap:
    """Road network + route tables of one scenario (immutable, cached per process)."""

    def __init__(self, name: str, builder: MapBuilder, routes: List[RouteSpec], arms: List[str],
                 speed_limit: float, center=(0.0, 0.0), extent: float = 150.0,
                 lane_priority_fn=None, tie_fn=None) -> None:
        self.name = name
        self.network = builder.net
        self.routes = routes
        self.arms = arms
        self.speed_limit = speed_limit
        self.center = np.asarray(center, float)
        self.extent = extent
        self.lanes: Dict[LaneKey, AbstractLane] = self.network.lanes_dict()
        self.lane_keys: List[LaneKey] = sorted(self.lanes.keys())
        self.route_turn = np.array([r.turn for r in routes], dtype=np.float64)
        self._build_rails()
        self._build_lane_cloud()
        self._build_pair_tables(tie_fn)

    # ---------------------------------------------------------------- rails
    def _build_rails(self) -> None:
        pts, hds, vlim, offs = [], [], [], []
        off = 0
        for r in self.routes:
            lane_s0 = []
            s_tot = 0.0
            for k in r.lanes:
                lane_s0.append(s_tot)
                s_tot += self.lanes[k].length
            r.lane_s0 = np.array(lane_s0)
            r.length = s_tot
            n = int(math.floor(s_tot / RAIL_DS)) + 2
            s = np.minimum(np.arange(n) * RAIL_DS, s_tot)
            lane_idx = np.clip(np.searchsorted(r.lane_s0, s, side="right") - 1, 0, len(r.lanes) - 1)
            p = np.empty((n, 2))
            h = np.empty(n)
            lim = np.empty(n)
            for j in range(n):
                lane = self.lanes[r.lanes[lane_idx[j]]]
                ls = s[j] - r.lane_s0[lane_idx[j]]
                p[j] = lane.position(ls, 0.0)
                h[j] = lane.heading_at(ls)
                lim[j] = lane.speed_limit
            h = np.unwrap(h)
            offs.append(off)
            off += n
            pts.append(p)
            hds.append(h)
            vlim.append(lim)
        self.rail_off = np.array(offs, dtype=np.int64)
        self.rail_n = np.array([len(p) for p in pts], dtype=np.int64)
        self.rail_xy = np.concatenate(pts)
        self.rail_h = np.concatenate(hds)
        self.route_len = np.array([r.length for r in self.routes])
        # curvature [1/m] and a comfortable speed envelope (curvature + lane limits, braking ahead)
        curv = []
        env = []
        for i, r in enumerate(self.routes):
            h = hds[i]
            k = np.gradient(h, RAIL_DS)
            # smooth over +-1 m so that piecewise-constant curvature changes stay readable
            ker = np.ones(9) / 9.0
            ks = np.convolve(np.abs(k), ker, mode="same")
            curv.append(k)
            v_curve = np.sqrt(2.2 / np.maximum(ks, 1e-4))
            v = np.minimum(vlim[i], v_curve)
            # backward pass: v(s) <= sqrt(v(s')^2 + 2 b (s' - s)), b = 1.5 m/s^2
            b = 1.5
            out = v.copy()
            for j in range(len(out) - 2, -1, -1):
                out[j] = min(out[j], math.sqrt(out[j + 1] ** 2 + 2 * b * RAIL_DS))
            env.append(out)
        self.rail_k = np.concatenate(curv)
        self.rail_vmax = np.concatenate(env)

    def rail_pose(self, route_idx: np.ndarray, s: np.ndarray):
        """Vectorised rail lookup (screen frame): position (N,2), heading (N,), curvature, v_max."""
        f = s / RAIL_DS
        i = np.clip(f.astype(np.int64), 0, self.rail_n[route_idx] - 2)
        t = np.clip(f - i, 0.0, 1.0)
        g = self.rail_off[route_idx] + i
        xy = self.rail_xy[g] + (self.rail_xy[g + 1] - self.rail_xy[g]) * t[:, None]
        h = self.rail_h[g] + (self.rail_h[g + 1] - self.rail_h[g]) * t
        return xy, h, self.rail_k[g], self.rail_vmax[g]

    def route_points(self, r: int) -> np.ndarray:
        o, n = self.rail_off[r], self.rail_n[r]
        return self.rail_xy[o:o + n]

    # ---------------------------------------------------------------- drivable area
    def _build_lane_cloud(self) -> None:
        pts = []
        for key in self.lane_keys:
            lane = self.lanes[key]
            n = max(2, int(math.ceil(lane.length / 0.5)) + 1)
            for s in np.linspace(0, lane.length, n):
                pts.append(lane.position(s, 0.0))
        self.lane_cloud = np.array(pts)
        # coarse grid for fast nearest-centre-line queries
        self._grid = 10.0
        cells: Dict[Tuple[int, int], List[int]] = {}
        for i, p in enumerate(self.lane_cloud):
            c = (int(math.floor(p[0] / self._grid)), int(math.floor(p[1] / self._grid)))
            cells.setdefault(c, []).append(i)
        self._cells = {c: np.array(v) for c, v in cells.items()}

    def distance_to_lanes(self, xy_screen: np.ndarray) -> float:
        """Distance [m] from a point to the nearest lane centre line (any lane)."""
        cx, cy = int(math.floor(xy_screen[0] / self._grid)), int(math.floor(xy_screen[1] / self._grid))
        idx = [self._cells[c] for c in ((cx + i, cy + j) for i in (-1, 0, 1) for j in (-1, 0, 1))
               if c in self._cells]
        if not idx:
            return float("inf")
        p = self.lane_cloud[np.concatenate(idx)]
        d = p - xy_screen
        return float(np.sqrt(np.min(d[:, 0] ** 2 + d[:, 1] ** 2)))

    # ---------------------------------------------------------------- pair tables
    def _build_pair_tables(self, tie_fn) -> None:
        R = len(self.routes)
        BIG = 1e9
        # shared stretches: s-offset (s_B = s_A + off) and the stretch [sA0, sA1] on A
        # (a pair can share two stretches: in the roundabout each may enter the ring upstream of
        # the other's exit; axis 2 holds up to SH_MAX stretches)
        T = SH_MAX
        self.sh_valid = np.zeros((R, R, T), bool)
        self.sh_off = np.zeros((R, R, T))
        self.sh_a0 = np.full((R, R, T), BIG)
        self.sh_a1 = np.full((R, R, T), -BIG)
        for i, ra in enumerate(self.routes):
            for j, rb in enumerate(self.routes):
                runs: List[List[int]] = []            # runs of consecutive common lanes (indices in A)
                for ia, key in enumerate(ra.lanes):
                    if key not in rb.lanes:
                        continue
                    ib = rb.lanes.index(key)
                    if runs and runs[-1][-1] == ia - 1 and rb.lanes.index(ra.lanes[ia - 1]) == ib - 1:
                        runs[-1].append(ia)
                    else:
                        runs.append([ia])
                assert len(runs) <= T, (i, j, runs)
                for t_, run in enumerate(runs):
                    ia0, ia1 = run[0], run[-1]
                    ib0 = rb.lanes.index(ra.lanes[ia0])
                    self.sh_valid[i, j, t_] = True
                    self.sh_a0[i, j, t_] = ra.lane_s0[ia0]
                    self.sh_a1[i, j, t_] = ra.lane_s0[ia1] + self.lanes[ra.lanes[ia1]].length
                    self.sh_off[i, j, t_] = rb.lane_s0[ib0] - ra.lane_s0[ia0]
        # conflict zones from geometry
        self.zones: Dict[Tuple[int, int], List[Zone]] = {}
        pts = []
        for i, r in enumerate(self.routes):
            p = self.route_points(i)
            s = np.arange(len(p)) * RAIL_DS
            s[-1] = min(s[-1], r.length)
            lane_idx = np.clip(np.searchsorted(r.lane_s0, s, side="right") - 1, 0, len(r.lanes) - 1)
            # keep junction area only (arms are separated parallel lanes)
            near = np.hypot(p[:, 0] - self.center[0], p[:, 1] + self.center[1]) < self.junction_radius
            pts.append((p[near], s[near], lane_idx[near]))
        for i, ra in enumerate(self.routes):
            pa, sa, la = pts[i]
            for j, rb in enumerate(self.routes):
                if j == i:
                    continue
                pb, sb, lb = pts[j]
                if len(pa) == 0 or len(pb) == 0:
                    continue
                shared_a = np.array([ra.lanes[x] in rb.lanes for x in la])
                shared_b = np.array([rb.lanes[x] in ra.lanes for x in lb])
                qa, qsa = pa[~shared_a], sa[~shared_a]
                qb, qsb = pb[~shared_b], sb[~shared_b]
                if len(qa) == 0 or len(qb) == 0:
                    continue
                d = np.hypot(qa[:, None, 0] - qb[None, :, 0], qa[:, None, 1] - qb[None, :, 1])
                close = d < CONFLICT_DIST
                if not close.any():
                    continue
                ia = np.nonzero(close.any(axis=1))[0]
                runs = np.split(ia, np.nonzero(np.diff(qsa[ia]) > 1.0)[0] + 1)
                zl = []
                for run in runs:
                    a0, a1 = float(qsa[run[0]]), float(qsa[run[-1]])
                    jb = np.nonzero(close[run].any(axis=0))[0]
                    b0, b1 = float(qsb[jb.min()]), float(qsb[jb.max()])
                    kind = "cross"
                    for t_ in np.nonzero(self.sh_valid[i, j])[0]:
                        if abs(a1 - self.sh_a0[i, j, t_]) < 1.0:
                            kind = "merge"
                        elif abs(a0 - self.sh_a1[i, j, t_]) < 1.5:
                            kind = "diverge"
                    zl.append(Zone(a0, a1, b0, b1, kind, False))
                self.zones[(i, j)] = zl
        # right of way: lane priority at the zone, then the scenario's tie rule
        for (i, j), zl in self.zones.items():
            for z in zl:
                pa = self.lane_priority_at(i, 0.5 * (z.a0 + z.a1))
                pb = self.lane_priority_at(j, 0.5 * (z.b0 + z.b1))
                if pa != pb:
                    z.a_has_priority = pa > pb
                else:
                    z.a_has_priority = bool(tie_fn(self.routes[i], self.routes[j])) if tie_fn else i < j
        # check antisymmetry (one of each pair has priority) for merge/cross
        for (i, j), zl in self.zones.items():
            back = self.zones.get((j, i), [])
            for z in zl:
                for w in back:
                    if w.kind == z.kind and abs(w.a0 - z.b0) < 2.0:
                        assert w.a_has_priority != z.a_has_priority or z.kind == "diverge"
        self._build_zone_arrays()

    junction_radius = 60.0

    def lane_priority_at(self, r: int, s: float) -> int:
        route = self.routes[r]
        k = int(np.clip(np.searchsorted(route.lane_s0, s, side="right") - 1, 0, len(route.lanes) - 1))
        return int(self.lanes[route.lanes[k]].priority)

    def _build_zone_arrays(self) -> None:
        """Dense (R, R, K) arrays of merge/cross zones for the vectorised traffic model."""
        R = len(self.routes)
        K = max([len([z for z in zl if z.kind != "diverge"]) for zl in self.zones.values()] + [1])
        self.zK = K
        nan = np.nan
        self.z_a0 = np.full((R, R, K), nan)
        self.z_a1 = np.full((R, R, K), nan)
        self.z_b0 = np.full((R, R, K), nan)
        self.z_b1 = np.full((R, R, K), nan)
        self.z_prio = np.zeros((R, R, K), bool)     # A (row) has priority
        self.z_merge = np.zeros((R, R, K), bool)
        for (i, j), zl in self.zones.items():
            k = 0
            for z in zl:
                if z.kind == "diverge":
                    continue
                self.z_a0[i, j, k], self.z_a1[i, j, k] = z.a0, z.a1
                self.z_b0[i, j, k], self.z_b1[i, j, k] = z.b0, z.b1
                self.z_prio[i, j, k] = z.a_has_priority
                self.z_merge[i, j, k] = z.kind == "merge"
                k += 1
        self.z_valid = ~np.isnan(self.z_a0)
        self.route_has_zone = self.z_valid.any(axis=(1, 2))
        # clusters: zones closer than CLUSTER_GAP along a route form one junction passage; a vehicle
        # decides once, at the cluster's stop line, and is then committed to the whole cluster
        self.clusters: List[List[Tuple[float, float]]] = []
        for i in range(R):
            iv = sorted((z.a0, z.a1) for (a, _), zl in self.zones.items() if a == i for z in zl
                        if z.kind != "diverge")
            cl: List[List[float]] = []
            for a0, a1 in iv:
                if cl and a0 <= cl[-1][1] + CLUSTER_GAP:
                    cl[-1][1] = max(cl[-1][1], a1)
                else:
                    cl.append([a0, a1])
            self.clusters.append([tuple(c) for c in cl])

        def cluster_start(r: int, s: float) -> float:
            best = s
            for c0, c1 in self.clusters[r]:
                if c0 - 1.0 <= s <= c1 + 1.0:
                    return c0
            return best

        # merge following window per shared stretch: from well before the merge zone that ends at
        # the stretch start (row route) / that zone's cluster stop line on the column route
        self.merge_lo = np.full((R, R, SH_MAX), np.inf)
        self.merge_clb = np.full((R, R, SH_MAX), np.inf)
        self.z_cla = np.full((R, R, K), np.nan)
        self.z_clb = np.full((R, R, K), np.nan)
        for i in range(R):
            for j in range(R):
                for k in range(K):
                    if self.z_valid[i, j, k]:
                        self.z_cla[i, j, k] = cluster_start(i, self.z_a0[i, j, k])
                        self.z_clb[i, j, k] = cluster_start(j, self.z_b0[i, j, k])
                        if self.z_merge[i, j, k]:
                            for t_ in np.nonzero(self.sh_valid[i, j])[0]:
                                if abs(self.z_a1[i, j, k] - self.sh_a0[i, j, t_]) < 1.0:
                                    self.merge_lo[i, j, t_] = self.z_a0[i, j, k] - 20.0
                                    self.merge_clb[i, j, t_] = self.z_clb[i, j, k]

    def route_conflicts(self, r: int) -> List[Tuple[float, float, bool, str]]:
        """All zones on route r as merged (s0, s1, r_has_priority, kind) intervals."""
        items = []
        for (i, j), zl in sorted(self.zones.items()):
            if i != r:
                continue
            for z in zl:
                items.append((z.a0, z.a1, z.a_has_priority, z.kind))
        items.sort()
        merged: List[List] = []
        for a0, a1, pr, kind in items:
            if merged and a0 <= merged[-1][1] + 1.0 and merged[-1][3] == kind:
                m = merged[-1]
                m[1] = max(m[1], a1)
                m[2] = m[2] and pr
            else:
                merged.append([a0, a1, pr, kind])
        return [tuple(m) for m in merged]


# ==================================================================================== roundabout
ROUNDABOUT_ARMS = ("east", "north", "west", "south")


def build_roundabout() -> ScenarioMap:
    """Two-lane ring (lane centres R = 18 / 22 m), four 2-lane arms at 90 deg.

    Lane use (right-hand traffic, counter-clockwise circulation):
    right entry lane -> outer ring -> right turn or straight (outer exit lane);
    left entry lane -> inner ring -> straight or left turn (inner exit lane).
    Entry and exit fillets of both lanes are concentric, so the two lanes run 4 m apart
    and join their ring lanes tangentially. Priorities: circulating ring lanes (3) >
    exit connectors (2) > entry connectors (1): entering traffic yields to the ring, and a
    vehicle leaving the inner lane yields to outer-lane traffic continuing past its exit.
    """
    b = MapBuilder()
    R = {0: 18.0, 1: 22.0}            # lane 0 = inner ring, lane 1 = outer ring
    off = {0: 3.0, 1: 7.0}            # lateral offset of arm lanes from the arm axis [m]
    rf = {1: 15.0, 0: 19.0}           # concentric fillet radii
    arm_end, arm_start = 40.0, 140.0  # arm lanes span these radial distances [m]
    v_arm, v_ring = 10.0, 8.0
    cl = math.sqrt((R[1] + rf[1]) ** 2 - (off[1] + rf[1]) ** 2)   # fillet centre along arm axis
    alpha = math.atan2(off[1] + rf[1], cl)                        # half-angle of an arm mouth
    assert cl < arm_end
    thetas = [math.radians(90 * k) for k in range(4)]
    P_RING, P_EXIT, P_ENTRY = 3, 2, 1

    for k, th in enumerate(thetas):
        u = np.array([math.cos(th), math.sin(th)])
        n = np.array([-math.sin(th), math.cos(th)])
        # inbound arm (heading -u), lanes on +n side; outbound (heading +u) on -n side
        for lane in (0, 1):
            lines_in = (C, S) if lane == 0 else (N, C)
            b.straight(f"in{k}s", f"in{k}e", arm_start * u + off[lane] * n, arm_end * u + off[lane] * n,
                       lines_in, v_arm, 0)
        for lane in (0, 1):
            lines_out = (C, S) if lane == 0 else (N, C)
            b.straight(f"out{k}s", f"out{k}e", arm_end * u - off[lane] * n, arm_start * u - off[lane] * n,
                       lines_out, v_arm, 0)
        for lane in (0, 1):
            # entry: straight from arm end to fillet start, right-turn arc to the ring tangent point
            c = cl * u + (off[lane] + rf[lane]) * n
            p_line = cl * u + off[lane] * n
            b.straight(f"in{k}e", f"en{k}{lane}", arm_end * u + off[lane] * n, p_line,
                       (C, N) if lane == 0 else (N, C), v_arm, P_ENTRY)
            phi0 = math.atan2(*(-n)[::-1])
            phi1 = math.atan2(-c[1], -c[0])
            if phi1 > phi0:
                phi1 -= 2 * math.pi
            b.arc(f"en{k}{lane}", f"R{lane}e{k}", c, rf[lane], phi0, phi1,
                  (N, C) if lane == 1 else (N, N), v_ring, P_ENTRY)
            # exit: mirror image about the arm axis
            c2 = cl * u - (off[lane] + rf[lane]) * n
            q_line = cl * u - off[lane] * n
            phi0 = math.atan2(-c2[1], -c2[0])
            phi1 = math.atan2(*(n)[::-1])
            if phi1 > phi0:
                phi1 -= 2 * math.pi
            b.arc(f"R{lane}x{k}", f"ex{k}{lane}", c2, rf[lane], phi0, phi1,
                  (N, C) if lane == 1 else (N, N), v_ring, P_EXIT)
            b.straight(f"ex{k}{lane}", f"out{k}s", q_line, arm_end * u - off[lane] * n,
                       (C, N) if lane == 0 else (N, C), v_arm, P_EXIT)
    # ring segments: exit(k) -> entry(k) (arm mouth), entry(k) -> exit(k+1)
    for lane in (0, 1):
        for k, th in enumerate(thetas):
            mouth_lines = (C, S) if lane == 0 else (N, N)
            between_lines = (C, S) if lane == 0 else (N, C)
            b.arc(f"R{lane}x{k}", f"R{lane}e{k}", (0, 0), R[lane], th - alpha, th + alpha,
                  mouth_lines, v_ring, P_RING)
            b.arc(f"R{lane}e{k}", f"R{lane}x{(k + 1) % 4}", (0, 0), R[lane], th + alpha,
                  th + math.radians(90) - alpha, between_lines, v_ring, P_RING)

    routes: List[RouteSpec] = []
    net = b.net
    for k in range(4):
        for lane, exits in ((1, (1, 2)), (0, (2, 3))):
            for d in exits:           # d = number of quarter turns: 1 right, 2 straight, 3 left
                j = (k + d) % 4
                lanes: List[LaneKey] = [(f"in{k}s", f"in{k}e", lane), (f"in{k}e", f"en{k}{lane}", 0),
                                        (f"en{k}{lane}", f"R{lane}e{k}", 0)]
                m = k
                while True:
                    nxt = (m + 1) % 4
                    lanes.append((f"R{lane}e{m}", f"R{lane}x{nxt}", 0))
                    if nxt == j:
                        break
                    lanes.append((f"R{lane}x{nxt}", f"R{lane}e{nxt}", 0))
                    m = nxt
                lanes += [(f"R{lane}x{j}", f"ex{j}{lane}", 0), (f"ex{j}{lane}", f"out{j}s", 0),
                          (f"out{j}s", f"out{j}e", lane)]
                for key in lanes:
                    assert key[2] < len(net.graph[key[0]][key[1]]), key
                turn = {1: -1, 2: 0, 3: 1}[d]
                routes.append(RouteSpec(len(routes), lanes, ROUNDABOUT_ARMS[k], ROUNDABOUT_ARMS[j], k, j,
                                        turn, math.radians(90 * (d - 2)), lane))

    def tie(ra: RouteSpec, rb: RouteSpec) -> bool:
        return ra.index < rb.index

    sm = ScenarioMap.__new__(ScenarioMap)
    sm.junction_radius = 45.0
    ScenarioMap.__init__(sm, "roundabout", b, routes, list(ROUNDABOUT_ARMS), v_arm, tie_fn=tie)
    for r in routes:
        r.junction_s = (r.lane_s0[1], r.lane_s0[-1])
    sm.arm_end = arm_end
    return sm


# ==================================================================================== five-way
FIVEWAY_ARMS = ("south", "east", "northeast", "northwest", "west")
FIVEWAY_MAJOR = (1, 4)   # the major road runs east <-> west (a 36 deg bend through the junction)


def build_fiveway() -> ScenarioMap:
    """Five arms at 72 deg (arm k points at -90 + 72 k deg), two lanes each way.

    Movements from arm k: sharp right (-108 deg) to k+1, slight right (-36) to k+2, slight
    left (+36) to k+3, sharp left (+108) to k+4; right turns use the right lanes, left turns
    the left lanes; every connector is a tangent fillet (straight + CircularLane + straight).
    Right of way (lane priority): the major road east(1) <-> west(4) through movements (4) >
    right turns off the major road (3) > left turns off the major road (2) > minor-road right
    turns (1) > minor-road left turns (0); equal ranks: the vehicle coming from the right has
    priority (then the slighter turn).
    """
    b = MapBuilder()
    off = {0: 3.0, 1: 7.0}
    arm_end, arm_start = 22.0, 122.0
    v_arm = 10.0
    thetas = [math.radians(-90 + 72 * k) for k in range(5)]
    U = [np.array([math.cos(t), math.sin(t)]) for t in thetas]
    Nn = [np.array([-math.sin(t), math.cos(t)]) for t in thetas]
    for k in range(5):
        u, n = U[k], Nn[k]
        for lane in (0, 1):
            b.straight(f"in{k}s", f"in{k}e", arm_start * u + off[lane] * n, arm_end * u + off[lane] * n,
                       (C, S) if lane == 0 else (N, C), v_arm, 0)
        for lane in (0, 1):
            b.straight(f"out{k}s", f"out{k}e", arm_end * u - off[lane] * n, arm_start * u - off[lane] * n,
                       (C, S) if lane == 0 else (N, C), v_arm, 0)

    def rank(k: int, d: int) -> int:
        major = k in FIVEWAY_MAJOR
        if major and (k + d) % 5 in FIVEWAY_MAJOR:
            return 4
        right = d in (1, 2)
        if major:
            return 3 if right else 2
        return 1 if right else 0

    routes: List[RouteSpec] = []
    for k in range(5):
        for d, lane, turn, ang in ((1, 1, -1, -108), (2, 1, -1, -36), (3, 0, 1, 36), (4, 0, 1, 108)):
            j = (k + d) % 5
            p1 = arm_end * U[k] + off[lane] * Nn[k]
            h1 = thetas[k] + math.pi
            p2 = arm_end * U[j] - off[lane] * Nn[j]
            h2 = thetas[j]
            pr = rank(k, d)
            lines = (N, C) if d == 1 else (N, N)      # the sharp right turns draw the kerb
            keys = b.fillet(f"c{k}{j}", f"in{k}e", f"out{j}s", p1, h1, p2, h2, lines, v_arm, pr)
            # the fillet keys share node names with other connectors only at their ends
            lanes = [(f"in{k}s", f"in{k}e", lane)] + keys + [(f"out{j}s", f"out{j}e", lane)]
            routes.append(RouteSpec(len(routes), lanes, FIVEWAY_ARMS[k], FIVEWAY_ARMS[j], k, j, turn,
                                    math.radians(ang), lane))
    def tie(ra: RouteSpec, rb: RouteSpec) -> bool:
        """Equal rank: the vehicle from the right has priority, then the slighter turn."""
        rel = (rb.entry_arm - ra.entry_arm) % 5      # arm k+1 / k+2 lie to the right of arm k
        if rel in (1, 2):
            return False
        if rel in (3, 4):
            return True
        if abs(ra.turn_angle) != abs(rb.turn_angle):
            return abs(ra.turn_angle) < abs(rb.turn_angle)
        return ra.index < rb.index

    sm = ScenarioMap.__new__(ScenarioMap)
    sm.junction_radius = 30.0
    ScenarioMap.__init__(sm, "fiveway", b, routes, list(FIVEWAY_ARMS), v_arm, tie_fn=tie)
    for r in routes:
        r.junction_s = (r.lane_s0[1], r.lane_s0[-1])
    sm.arm_end = arm_end
    return sm


@lru_cache(maxsize=None)
def get_map(name: str) -> ScenarioMap:
    if name == "roundabout":
        return build_roundabout()
    if name == "fiveway":
        return build_fiveway()
    raise ValueError(f"unknown scenario {name!r}")
