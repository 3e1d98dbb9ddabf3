"""The bridge's command watchdog frame by frame (ros/watchdog.py; no ROS): fresh commands pass,
a stale one loses its throttle, after command_timeout_s the minimal-risk manoeuvre takes over
(comfortable or emergency brake, standstill hold) and control is handed back only after
command_resume_s of fresh commands."""
import numpy as np

from stgat_hrl_ros.core.types import CMD, EGO, EGO_FIELDS, OBJ, OBJ_FIELDS
from stgat_hrl_ros.ros.watchdog import CommandWatchdog, WatchdogParams

DT = 0.1
GO = np.array([0.2, 1.0, 0.0, 1.0])


def _ego(speed=5.0):
    e = np.zeros(len(EGO_FIELDS))
    e[EGO["speed"]] = speed
    return e


def _objs(*xy):
    o = np.zeros((len(xy), len(OBJ_FIELDS)))
    for i, (x, y) in enumerate(xy):
        o[i, OBJ["x"]], o[i, OBJ["y"]] = x, y
    return o


def test_fresh_stale_takeover_and_hand_back():
    wd = CommandWatchdog(WatchdogParams(timeout_s=0.2, resume_s=0.3))
    far = _objs((100.0, 0.0))
    assert np.array_equal(wd.filter(1.0, DT, (1.0, GO), _ego(), far), GO)        # answers this frame
    assert np.array_equal(wd.filter(1.1, DT, (1.0, GO), _ego(), far), GO)        # one frame old: still fresh
    wd.p.timeout_s = 0.25                                                        # (a timeout between frames)
    c = wd.filter(1.2, DT, (1.0, GO), _ego(), far)                               # 0.2 s: throttle cut
    assert c[CMD["throttle"]] == 0.0 and c[CMD["steer"]] == GO[CMD["steer"]] and not wd.active
    assert wd.state[0] == "WARN"
    wd.p.timeout_s = 0.2
    c = wd.filter(1.3, DT, (1.0, GO), _ego(), far)                               # 0.3 s > 0.2 s: take-over
    assert wd.active and wd.takeovers == 1 and wd.state[0] == "ERROR"
    assert c[CMD["throttle"]] == 0.0 and c[CMD["brake"]] == 0.375 and c[CMD["steer"]] == 0.0
    # fresh commands again: the MRM stays until 0.3 s of them in a row
    for t in (1.4, 1.5, 1.6):
        c = wd.filter(t, DT, (t, GO), _ego(), far)
        assert wd.active and c[CMD["brake"]] > 0 and c[CMD["throttle"]] == 0.0
    c = wd.filter(1.7, DT, (1.7, GO), _ego(), far)
    assert not wd.active and np.array_equal(c, GO) and wd.takeovers == 1 and wd.takeover_frames == 4


def test_no_command_newer_than_the_timeout_takes_over():
    wd = CommandWatchdog(WatchdogParams(timeout_s=0.2))
    wd.filter(1.1, DT, (1.0, GO), _ego(), None)
    assert wd.state[0] == "OK"
    wd.filter(1.2, DT, (1.0, GO), _ego(), None)                                  # 0.2 s old: none newer
    assert wd.active and wd.takeovers == 1


def test_a_gap_in_the_fresh_run_restarts_the_hand_back_clock():
    wd = CommandWatchdog(WatchdogParams(timeout_s=0.2, resume_s=0.3))
    wd.filter(0.0, DT, None, _ego(), None)
    assert wd.active
    wd.filter(0.1, DT, (0.1, GO), _ego(), None)
    wd.filter(0.2, DT, (0.2, GO), _ego(), None)
    wd.filter(0.4, DT, (0.2, GO), _ego(), None)                                  # a frame without
    for t in (0.5, 0.6, 0.7):
        wd.filter(t, DT, (t, GO), _ego(), None)
        assert wd.active
    wd.filter(0.8, DT, (0.8, GO), _ego(), None)
    assert not wd.active


def test_emergency_rate_when_fast_or_close_and_standstill_hold():
    p = WatchdogParams()
    wd = CommandWatchdog(p)
    assert wd.filter(0.0, DT, None, _ego(12.0), None)[CMD["brake"]] == 1.0        # fast
    wd = CommandWatchdog(p)
    assert wd.filter(0.0, DT, None, _ego(4.0), _objs((8.0, 3.0)))[CMD["brake"]] == 1.0   # a vehicle 8.5 m away
    assert wd.emergency_frames == 1
    wd = CommandWatchdog(p)
    assert wd.filter(0.0, DT, None, _ego(0.05), _objs((50.0, 0.0)))[CMD["brake"]] == 1.0  # standstill hold


def test_commands_of_the_future_or_disabled_watchdog():
    wd = CommandWatchdog(WatchdogParams(enabled=False))
    assert np.array_equal(wd.filter(5.0, DT, (1.0, GO), _ego(), None), GO)        # the mutation: stale applied
    wd = CommandWatchdog(WatchdogParams())
    wd.filter(1.0, DT, (1.5, GO), _ego(), None)                                  # stamped after the frame
    assert wd.active


# ------------------------------------------------------------------ the MRM with the route
def _route(zones=((20.0, 30.0),), curve_radius=None):
    from stgat_hrl_ros.core.types import ConflictZone, Route

    if curve_radius is None:
        xy = np.stack([np.arange(0.0, 100.0, 0.5), np.zeros(200)], axis=1)
    else:                                                       # a left turn on a circle about (0, R)
        a = np.arange(0.0, 100.0, 0.5) / curve_radius
        xy = np.stack([curve_radius * np.sin(a), curve_radius * (1 - np.cos(a))], axis=1)
    return Route(centerline=xy, lane_width=4.0, speed_limit=10.0, route_id=0, turn=0, entry="a", exit="b",
                 conflict_zones=[ConflictZone(a, b, False, "cross") for a, b in zones])


def _at(x, speed, y=0.0, yaw=0.0):
    e = _ego(speed)
    e[EGO["x"]], e[EGO["y"]], e[EGO["yaw"]] = x, y, yaw
    return e


def _take_over(wd, ego, objs=None):
    wd.filter(0.0, DT, (0.0, GO), ego, objs)
    return wd.filter(0.3, DT, (0.0, GO), ego, objs)              # 0.3 s without a command: take-over


def test_a_take_over_inside_a_conflict_zone_rolls_clear_before_it_stops():
    wd = CommandWatchdog(WatchdogParams(clear_zones=True))
    wd.reset(_route())
    c = _take_over(wd, _at(24.0, 5.0))                            # in the zone at 5 m/s
    assert wd.active and wd.clearing and c[CMD["brake"]] == 0.375 and c[CMD["throttle"]] == 0.0
    c = wd.filter(0.4, DT, None, _at(26.0, 2.0), None)           # at the clearing speed: rolls on
    assert wd.clearing and c[CMD["brake"]] == 0.0
    c = wd.filter(0.5, DT, None, _at(30.0, 2.0), None)           # tail (27.5 m) still in the zone
    assert wd.clearing and c[CMD["brake"]] == 0.0
    c = wd.filter(0.6, DT, None, _at(33.6, 2.0), None)           # tail 31.1 m: past the end + 1 m
    assert not wd.clearing and c[CMD["brake"]] == 0.375
    assert wd.state[0] == "ERROR" and wd.clear_frames == 3


def test_a_take_over_that_can_stop_before_the_zone_stops_there():
    wd = CommandWatchdog(WatchdogParams(clear_zones=True))
    wd.reset(_route())
    _take_over(wd, _at(5.0, 4.0))                                 # 12.5 m to the zone, stops in 2.7 m
    assert wd.active and not wd.clearing
    wd = CommandWatchdog(WatchdogParams(clear_zones=True))
    wd.reset(_route())
    c = _take_over(wd, _at(12.0, 7.5))              # nose 5.5 m from it: 9.4 m to stop at 3 m/s^2, 3.5 m at 8
    assert not wd.clearing and wd.stop_short and c[CMD["brake"]] == 1.0          # stops short, hard
    wd = CommandWatchdog(WatchdogParams(clear_zones=True))
    wd.reset(_route())
    _take_over(wd, _at(15.0, 7.5))                                # nose 2.5 m from it: cannot stop before
    assert wd.clearing
    wd = CommandWatchdog(WatchdogParams())          # the default: it brakes at once, inside the zone too
    wd.reset(_route())
    c = _take_over(wd, _at(24.0, 5.0))
    assert not wd.clearing and not wd.stop_short and c[CMD["brake"]] > 0.0


def test_rolling_clear_stops_for_a_vehicle_ahead_not_for_one_behind():
    wd = CommandWatchdog(WatchdogParams(clear_zones=True))
    wd.reset(_route())
    c = _take_over(wd, _at(24.0, 2.0), _objs((16.0, 0.0)))        # 8 m behind: keeps rolling
    assert wd.clearing and c[CMD["brake"]] == 0.0
    c = wd.filter(0.4, DT, None, _at(24.2, 2.0), _objs((30.0, 2.0)))   # 6 m ahead: emergency brake
    assert not wd.clearing and c[CMD["brake"]] == 1.0
    c = wd.filter(0.5, DT, None, _at(24.3, 1.0), _objs((60.0, 0.0)))   # gone: it stays stopping
    assert not wd.clearing and c[CMD["brake"]] > 0.0


def test_the_mrm_steers_along_the_route_lane():
    route = _route(zones=(), curve_radius=30.0)
    wd = CommandWatchdog(WatchdogParams())
    wd.reset(route)
    c = _take_over(wd, _at(0.0, 5.0))                             # on a left-hand curve, heading straight
    assert c[CMD["steer"]] > 0.05                                 # steers left, into the curve
    wd = CommandWatchdog(WatchdogParams())
    wd.reset(_route(zones=()))
    c = _take_over(wd, _at(10.0, 5.0, y=1.0))                     # 1 m left of a straight lane
    assert c[CMD["steer"]] < 0.0
    wd = CommandWatchdog(WatchdogParams(follow_lane=False))       # straight on
    wd.reset(route)
    assert _take_over(wd, _at(0.0, 5.0))[CMD["steer"]] == 0.0
