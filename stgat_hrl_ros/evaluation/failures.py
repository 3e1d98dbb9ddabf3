"""Why did the collisions of an evaluation record happen (behind `stgat-hrl collisions` and
`stgat-hrl outcomes-by-entry`)?

Replays every collision episode of the record (same policy and its options, scenario, sensor, stresses and
are deterministic) and classifies the crash from the last frame before it:

    blind_spot   the partner (nearest vehicle) was in the front camera's view for at most half of
                 the last second, or for less than 1 s in all (it appeared too late to react to)
    creep        the ego moved at < 1 m/s into a partner standing still (< 0.2 m/s)
    visible      anything else (the partner was seen and moving)

with the partner's bearing in the ego frame [deg], both speeds [m/s] and the frames it was seen,
and where it came from: both routes (entry -> exit arm), the partner's entry arm counted from the
ego's in the map's arm order (`arm_offset`; five-way: +1/+2 lie to the right, +3/+4 to the
left; +1 and +4 are the adjacent arms, about 108 deg off the ego's heading at its stop line)
and whether the partner had right of way over the ego where their routes meet.
The camera used for "in view" is the paper's front rig (90 deg, 50 m) whatever sensor the policy
drove with, so the same question is asked of every record.
"""
from __future__ import annotations

from collections import Counter
from typing import Dict, List, Sequence


def classify(ego_speed: float, other_speed: float, seen_last_s: int, seen_frames: int) -> str:
    """Crash class from the frame before the crash (seen_last_s: frames of the last 10 in view,
    seen_frames: frames in view in the whole episode; 10 frames = 1 s)."""
    if seen_last_s <= 5 or seen_frames < 10:
        return "blind_spot"
    if ego_speed < 1.0 and other_speed < 0.2:
        return "creep"
    return "visible"


def partner_origin(smap, ego_route: int, partner_route: int) -> Dict:
    """Routes, arm offset and right of way of a crash partner (sim.network.ScenarioMap tables)."""
    er, pr = smap.routes[ego_route], smap.routes[partner_route]
    zones = smap.z_valid[partner_route, ego_route]
    return {"ego_route": f"{er.entry}->{er.exit}", "partner_route": f"{pr.entry}->{pr.exit}",
            "arm_offset": int((pr.entry_arm - er.entry_arm) % len(smap.arms)),
            "partner_right_of_way": bool((zones & smap.z_prio[partner_route, ego_route]).any())}


def replay(rec: Dict, seed: int) -> Dict:
    """Episode `seed` of evaluation record `rec`, driven again as evaluate drove it
    (runner.spec_from_record: its policy options, weights and stresses), and its crash classified."""
    import numpy as np

    from ..core.perception.sensor import SensorRig
    from ..core.types import EGO, OBJ
    from .runner import build_driver, build_env, spec_from_record

    spec = spec_from_record(rec, seed)
    env = build_env(spec)
    rig = SensorRig("front")
    drv = build_driver(spec)
    guard = getattr(getattr(drv, "risk", None), "guard", None)     # core.anomaly: the risk-constrained response
    flagged: Dict[int, float] = {}
    obs, info = env.reset(seed=seed)
    drv.reset(info["route"], seed)
    seen: Dict[int, List[bool]] = {}
    while True:
        vis = rig.visible(obs.ego, obs.objects) if len(obs.objects) else np.zeros(0, bool)
        for i, o in enumerate(obs.objects):
            seen.setdefault(int(o[OBJ["id"]]), []).append(bool(vis[i]))
        prev = obs
        road = env.road
        routes = dict(zip(road.ids.tolist(), road.r.tolist()))   # traffic id -> route, this frame
        obs, _, term, trunc, info = env.step(drv.act(obs))
        if guard is not None:
            for vid in guard.active(prev.t):
                flagged.setdefault(vid, float(prev.t))
        if term or trunc:
            break
    env.close()
    out = {"seed": seed, "outcome": info["outcome"]}
    if info["outcome"] != "collision" or not len(prev.objects):
        return out
    e, o = prev.ego, prev.objects
    d = np.hypot(o[:, OBJ["x"]] - e[EGO["x"]], o[:, OBJ["y"]] - e[EGO["y"]])
    i = int(np.argmin(d))
    bearing = np.arctan2(o[i, OBJ["y"]] - e[EGO["y"]], o[i, OBJ["x"]] - e[EGO["x"]]) - e[EGO["yaw"]]
    s = seen.get(int(o[i, OBJ["id"]]), [])
    v_other = float(np.hypot(o[i, OBJ["vx"]], o[i, OBJ["vy"]]))
    out.update(t=round(float(prev.t), 2), ego_speed=round(float(e[EGO["speed"]]), 2), other_speed=round(v_other, 2),
               bearing_deg=round(float(np.degrees((bearing + np.pi) % (2 * np.pi) - np.pi)), 1),
               seen_last_s=int(sum(s[-10:])), seen_frames=int(sum(s)), tracked_frames=len(s))
    out["kind"] = classify(out["ego_speed"], v_other, out["seen_last_s"], out["seen_frames"])
    pid = int(o[i, OBJ["id"]])
    if guard is not None:      # how long before the crash the response flagged the partner (None: never)
        out["partner_flagged_s"] = round(out["t"] - flagged[pid], 2) if pid in flagged else None
    if pid in routes:
        out.update(partner_origin(env.smap, env._ego_route_idx, routes[pid]))
    return out


def entry_arms(scenario: str, seeds) -> Dict[int, str]:
    """The ego's entry arm per seed (the route is fixed by the reset, no driving needed)."""
    from ..sim import make_env

    env = make_env(scenario)
    out = {int(s): env.reset(seed=int(s))[1]["route"].entry for s in seeds}
    env.close()
    return out


def outcomes_by_entry(records: List[Dict], entries: Dict[int, str], major: Sequence[str] = ()) -> List[Dict]:
    """Per record and entry group (the arm, or 'major road' / 'minor arms' when `major` names the
    major road's arms): successes / episodes."""
    rows = []
    for rec in records:
        groups: Dict[str, List[int]] = {}
        for d in rec["episodes_detail"]:
            arm = entries[d["seed"]]
            g = ("major road" if arm in major else "minor arms") if major else arm
            groups.setdefault(g, [0, 0])
            groups[g][0] += d["outcome"] == "success"
            groups[g][1] += 1
        rows.append({"policy": rec["policy"], "sensor": rec.get("sensor", "front"), "memory_s": rec.get("memory_s"),
                     "groups": {g: {"success": v[0], "episodes": v[1], "rate": v[0] / v[1]}
                                for g, v in sorted(groups.items())}})
    return rows


def classify_collisions(rec: Dict, on_row=None) -> Dict:
    """Replay every collision episode of an evaluation record and classify it (see the module
    docstring). Returns {"counts": {kind: n}, "origins": {arm_offset: {..}, partner_right_of_way: n},
    "collisions": [replay rows]}; on_row(row) after each replay. RuntimeError when a seed does not replay as a collision (the
    policy, weights or simulator changed since the record was written)."""
    from ..scaleout import one_thread

    one_thread()      # as the evaluation computed its episodes: another thread count rounds otherwise
    seeds = [d["seed"] for d in rec["episodes_detail"] if d["outcome"] == "collision"]
    rows = []
    for seed in seeds:
        r = replay(rec, seed)
        if r["outcome"] != "collision":
            raise RuntimeError(f"seed {seed} replayed as {r['outcome']}, the record says collision: the policy, "
                               f"weights or simulator changed since the record was written")
        rows.append(r)
        if on_row is not None:
            on_row(r)
    counts = dict(Counter(r["kind"] for r in rows))
    origins = {"arm_offset": dict(sorted(Counter(r.get("arm_offset") for r in rows).items(), key=str)),
               "partner_right_of_way": sum(bool(r.get("partner_right_of_way")) for r in rows)}
    return {"counts": counts, "origins": origins, "collisions": rows}
