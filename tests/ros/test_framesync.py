"""The stage nodes' input watchdog (framesync.stale_frame) without ROS: an incomplete frame is
stale once newer inputs run 0.3 s of sim time ahead of it, or after 1 s of wall time."""
from stgat_hrl_ros.ros.framesync import FrameSync, stale_frame

MS = 1_000_000


def test_stale_frame_by_sim_time_and_by_wall_time():
    fired = []
    sync = FrameSync(("ego", "plan"), lambda s, slot: fired.append(s))
    sync.put("ego", 1000 * MS, "e")
    now = sync.arrived_wall[1000 * MS]
    assert stale_frame(sync, 0.3, 1.0, now=now + 0.5) is None
    s, missing, why = stale_frame(sync, 0.3, 1.0, now=now + 1.5)
    assert s == 1000 * MS and missing == ["plan"] and "wall" in why
    sync.put("ego", 1400 * MS, "e")          # real time runs on without the plan
    s, missing, why = stale_frame(sync, 0.3, 1.0, now=now)
    assert s == 1000 * MS and "sim" in why
    sync.put("plan", 1400 * MS, "p")        # the newest frame completes: the older one is dropped
    assert fired == [1400 * MS] and stale_frame(sync, 0.3, 1.0, now=now) is None
