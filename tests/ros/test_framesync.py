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


def test_stamps_from_the_future_or_the_past_are_refused_against_the_sim_clock():
    import pytest

    from stgat_hrl_ros.ros.codecs.schema import CodecError

    clock = {"ns": 10_000 * MS}
    fired, rewinds = [], []
    sync = FrameSync(("ego", "plan"), lambda s, slot: fired.append(s), on_rewind=lambda: rewinds.append(1),
                     clock_ns=lambda: clock["ns"])
    with pytest.raises(CodecError, match="future"):
        sync.put("ego", 10_000 * MS + 2_001 * MS, "e")           # beyond the clock + 2 s
    assert not sync.pending                                       # nothing held for it
    sync.put("ego", 10_100 * MS, "e")
    sync.put("plan", 10_100 * MS, "p")
    assert fired == [10_100 * MS]
    sync.put("ego", 10_050 * MS, "late")                          # a late duplicate: ignored, no error
    with pytest.raises(CodecError, match="past"):
        sync.put("ego", 1_000 * MS, "e")                          # far back while the clock is not
    assert not rewinds and sync.last_fired == 10_100 * MS
    for k in range(100):                                          # 100 stale-but-plausible stamps
        try:
            sync.put("ego", 11_000 * MS + k * 1_000 * MS, "x")
        except CodecError:
            pass
    assert len(sync.pending) <= 10                                # only those within 2 s of the clock
    clock["ns"] = 1_000 * MS                                      # a restarted bridge: /clock went back
    sync.put("ego", 1_100 * MS, "e")
    assert rewinds == [1] and sync.last_fired is None


def test_without_a_sim_clock_stamps_are_not_checked():
    fired = []
    sync = FrameSync(("ego",), lambda s, slot: fired.append(s), clock_ns=lambda: None)
    sync.put("ego", 10 ** 15, "e")
    assert fired == [10 ** 15]


def test_late_frames_the_controller_answers_with_a_safe_stop():
    """framesync.late_frames (controller_node's watchdog): frames with an ego state and a missing
    input, late by sim time against the newest ego state or by wall time; frames without their
    ego state are not the controller's to answer (nothing to stop yet)."""
    from stgat_hrl_ros.ros.framesync import late_frames

    sync = FrameSync(("ego", "plan", "latent", "risk"), lambda s, slot: None)
    sync.put("ego", 1000 * MS, "e")
    sync.put("plan", 1100 * MS, "p")                    # no ego for this one
    sync.put("ego", 1200 * MS, "e")
    now = sync.arrived_wall[1200 * MS]
    assert late_frames(sync, 1200 * MS, 0.3, 1.0, now=now) == []
    assert late_frames(sync, 1350 * MS, 0.3, 1.0, now=now) == [1000 * MS]            # 0.35 s behind
    assert late_frames(sync, 1600 * MS, 0.3, 1.0, now=now) == [1000 * MS, 1200 * MS]
    assert late_frames(sync, 1200 * MS, 0.3, 1.0, now=now + 1.5) == [1000 * MS, 1200 * MS]   # waited
    assert late_frames(sync, None, 0.3, 1.0, now=now) == []                          # no ego yet
