"""Route.adjacent_lanes from the map: every route's entry arm has its other lane beside the route
lane, 4 m to one side, and the point at that offset lies on that lane."""
import numpy as np
import pytest

from stgat_hrl_ros.core.frenet import FrenetFrame
from stgat_hrl_ros.sim import make_env


@pytest.mark.parametrize("scenario", ["roundabout", "fiveway"])
def test_every_route_has_its_entry_arms_other_lane_beside_it(scenario):
    env = make_env(scenario)
    u = env.unwrapped
    seen = set()
    for seed in range(40):
        _, info = env.reset(seed=seed)
        r = info["route"]
        seen.add((r.entry, np.sign(r.adjacent_lanes[0].offset)))
        assert len(r.adjacent_lanes) == 1
        a = r.adjacent_lanes[0]
        assert a.s_start == 0.0 and a.s_end == pytest.approx(50.0, abs=0.5)      # the arm, to its end
        assert abs(abs(a.offset) - 4.0) < 0.05
        frame = FrenetFrame(r.centerline)
        for s in (5.0, 25.0, 45.0):                   # the offset point is on a lane of the map
            p = np.asarray(frame.to_cartesian(s, a.offset), dtype=float).reshape(-1)
            assert u.smap.distance_to_lanes(np.array([p[0], -p[1]])) < 0.3
    assert len(seen) > 3 and {k[1] for k in seen} == {-1.0, 1.0}     # lanes on both sides
    env.close()
