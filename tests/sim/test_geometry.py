"""Scenario geometry: lanes along every route join without gaps or kinks; map-frame conversion."""
import math

import numpy as np
import pytest

from stgat_hrl_ros.sim import SCENARIOS, make_env
from stgat_hrl_ros.sim.network import get_map


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_consecutive_lanes_join_without_gaps(scenario):
    smap = get_map(scenario)
    worst_gap, worst_kink = 0.0, 0.0
    for r in smap.routes:
        for k0, k1 in zip(r.lanes[:-1], r.lanes[1:]):
            a, b = smap.lanes[k0], smap.lanes[k1]
            gap = float(np.linalg.norm(a.position(a.length, 0.0) - b.position(0.0, 0.0)))
            kink = abs((a.heading_at(a.length) - b.heading_at(0.0) + math.pi) % (2 * math.pi) - math.pi)
            worst_gap, worst_kink = max(worst_gap, gap), max(worst_kink, kink)
    assert worst_gap < 0.01          # < 1 cm
    assert worst_kink < 1e-3         # tangent joins (fillets)


def test_scenario_layouts():
    rb, fw = get_map("roundabout"), get_map("fiveway")
    assert len(rb.arms) == 4 and len(fw.arms) == 5
    # five-way: four movements per arm, turn angles +-36 / +-108 deg
    angles = sorted({round(math.degrees(r.turn_angle)) for r in fw.routes})
    assert angles == [-108, -36, 36, 108]
    assert len(fw.routes) == 20
    # every five-way connector is a tangent fillet: arcs (+ straights) only, two lanes each way
    for k in range(5):
        assert len(fw.network.graph[f"in{k}s"][f"in{k}e"]) == 2
        assert len(fw.network.graph[f"out{k}s"][f"out{k}e"]) == 2
    # roundabout: two ring lanes (radii 18 / 22 m), 2-lane arms
    radii = sorted({round(l.radius) for l in rb.lanes.values() if hasattr(l, "radius") and
                    np.allclose(l.center, 0.0)})
    assert radii == [18, 22]


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_route_centerline_is_dense_and_in_map_frame(scenario):
    env = make_env(scenario, vehicles=0)
    _, info = env.reset(seed=3)
    route = info["route"]
    seg = np.hypot(*np.diff(route.centerline, axis=0).T)
    assert seg.max() <= 1.0 + 1e-9
    # REP-103: map y = -screen y
    ego = env.vehicle
    assert np.allclose(route.centerline[0], [ego.position[0], -ego.position[1]], atol=1e-6)
    assert route.length > 100.0
