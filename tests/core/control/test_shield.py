"""The yield gate (core.control.shield.YieldGate): gap acceptance at a yield line, on a straight
route along +x with one zone where the ego must yield at 100-120 m (the StallBreaker's tests are
in test_tracker.py beside the AEB's)."""
import numpy as np
import pytest

from stgat_hrl_ros.core.control.shield import GATE_HOLD_BRAKE, YieldGate, YieldGateParams
from stgat_hrl_ros.core.control.tracker import make_command
from stgat_hrl_ros.core.frenet import RouteFollower
from stgat_hrl_ros.core.risk import A_LAUNCH
from stgat_hrl_ros.core.types import CMD, EGO, EGO_FIELDS, MAX_ACCEL, MAX_BRAKE

ZONE = (100.0, 120.0)


def _ego(x, v):
    e = np.zeros(len(EGO_FIELDS))
    e[EGO["x"]], e[EGO["speed"]] = x, v
    e[EGO["length"]], e[EGO["width"]] = 5.0, 2.0
    return e


def _gate(zones=(ZONE,), **kw):
    g = YieldGate(YieldGateParams(**{"gap_s": 1.0, **kw}))
    g.reset(RouteFollower(np.stack([np.arange(0.0, 200.0), np.zeros(200)], axis=1)), list(zones))
    return g


def _cmd(throttle=0.6, brake=0.0):
    return make_command(0.05, throttle, brake, 0)


def test_a_conflict_ahead_of_the_line_brakes_the_ego_to_a_stop_before_the_zone():
    """At 8 m/s with the front 17.5 m before the zone (x = 80) and a crossing conflict in 2 s:
    throttle cut, a brake that stops the front before the zone's start (margin and lag counted),
    steering kept."""
    g = _gate()
    c = _cmd()
    assert g.apply(c, _ego(80.0, 8.0), 2.0) and g.active
    dist = ZONE[0] - (80.0 + 2.5) - g.p.margin_m - 8.0 * 0.2
    assert c[CMD["throttle"]] == 0.0
    assert c[CMD["brake"]] == pytest.approx(8.0 ** 2 / (2 * dist) / MAX_BRAKE)
    assert c[CMD["steer"]] == pytest.approx(_cmd()[CMD["steer"]])


def test_a_slow_ego_under_a_held_gate_rolls_up_to_the_line_and_stands_there():
    g = _gate()
    far = _cmd(throttle=0.9)
    assert g.apply(far, _ego(80.0, 1.0), 1.0)
    assert far[CMD["throttle"]] == pytest.approx(A_LAUNCH / MAX_ACCEL) and far[CMD["brake"]] == 0.0
    at_line = _cmd(throttle=0.9)
    assert g.apply(at_line, _ego(AT_LINE, 0.0), 1.0)
    assert at_line[CMD["throttle"]] == 0.0 and at_line[CMD["brake"]] == GATE_HOLD_BRAKE


@pytest.mark.parametrize("what", ["clear", "late_conflict", "zone_far", "inside_zone", "past_zone", "off"])
def test_the_gate_leaves_the_command_alone(what):
    x, v, cct = {"clear": (80.0, 5.0, float("inf")), "late_conflict": (80.0, 5.0, 8.5),
                 "zone_far": (60.0, 5.0, 1.0), "inside_zone": (105.0, 2.0, 0.5),
                 "past_zone": (130.0, 5.0, 0.5), "off": (80.0, 5.0, 1.0)}[what]
    g = _gate(gap_s=0.0) if what == "off" else _gate()
    c = _cmd()
    assert not g.apply(c, _ego(x, v), cct) and not g.active
    assert np.array_equal(c, _cmd())


def test_a_zone_right_behind_another_does_not_stop_the_ego_inside_the_first():
    """Two yield zones in a row (100-120, 118-140): with its front in the first, the ego is not
    held before the second (it would stand in the first zone's lanes)."""
    g = _gate(zones=(ZONE, (118.0, 140.0)))
    c = _cmd()
    assert not g.apply(c, _ego(112.0, 3.0), 0.5)
    assert np.array_equal(c, _cmd())


def test_a_committed_ego_is_let_go_and_a_hold_under_way_brakes_up_to_the_limit():
    """A first hold needs a stop short of the margin within a_max; once the gate holds for a zone
    it keeps braking (into the margin, at full brake if need be: the car lags the brake) and lets
    go only when even MAX_BRAKE cannot stop the front before the zone: the AEB's case."""
    def at(room):      # the ego at 8 m/s with `room` m between its front and the zone once the brake acts
        return _ego(ZONE[0] - 2.5 - 8.0 * 0.2 - room, 8.0)

    g = _gate(a_max=5.0)
    assert not g.apply(_cmd(), at(6.0), 1.0)               # 5 m to the margin: 6.4 m/s^2, committed
    g = _gate(a_max=5.0)
    assert g.apply(_cmd(), _ego(70.0, 8.0), 1.0)            # held from afar
    c = _cmd()
    assert g.apply(c, at(6.0), 1.0)                         # the same spot, now braking harder
    assert c[CMD["brake"]] == pytest.approx(64.0 / 10.0 / MAX_BRAKE)
    c = _cmd()
    assert g.apply(c, at(4.5), 1.0) and c[CMD["brake"]] == 1.0     # into the margin: 7.1 m/s^2 to the zone
    assert not g.apply(_cmd(), at(3.5), 1.0)                # 9.1 m/s^2: beyond the brakes, let go


def test_gate_parameters_are_checked_and_the_mapless_stack_has_no_gate():
    from stgat_hrl_ros.core.control.wcsac_controller import WCSACControllerParams

    with pytest.raises(ValueError, match="margin_m"):
        YieldGateParams(margin_m=-1.0)
    with pytest.raises(ValueError, match="a_comf"):
        YieldGateParams(gap_s=1.0, a_comf=0.0)
    with pytest.raises(ValueError, match="mapless"):
        WCSACControllerParams(yield_gate_s=1.0, breaker_reads_map=False)


AT_LINE = ZONE[0] - 2.5 - 1.0      # [m] the ego's x when its front stands at the margin before the zone


def test_the_gap_is_counted_from_when_the_ego_would_have_cleared_the_junction():
    """The limit is crossing_time (the crossing check's own motion) to get the ego's rear past the
    junction, plus gap_s: from a stop at the line 26 m (the 20 m zone, the margin and the car's
    5 m) take 6.33 s, so 7.33 s; zones that follow within GATE_CHAIN_M are one junction to cross."""
    from stgat_hrl_ros.core.control.shield import GATE_CHAIN_M
    from stgat_hrl_ros.core.risk import crossing_time

    limit = crossing_time(ZONE[1] - (AT_LINE + 2.5) + 5.0, 0.0) + 1.0
    assert limit == pytest.approx(4.0 + 14.0 / 6.0 + 1.0)
    for cct, held in ((limit - 0.05, True), (limit + 0.05, False)):
        assert _gate().apply(_cmd(), _ego(AT_LINE, 0.0), cct) is held
    chained = _gate(zones=(ZONE, (ZONE[1] + GATE_CHAIN_M - 0.5, 140.0)))
    assert chained.apply(_cmd(), _ego(AT_LINE, 0.0), limit + 0.05)            # the junction goes on to 140 m
    apart = _gate(zones=(ZONE, (ZONE[1] + GATE_CHAIN_M + 5.0, 140.0)))
    assert not apart.apply(_cmd(), _ego(AT_LINE, 0.0), limit + 0.05)          # a junction of its own


def test_a_hold_lasts_until_the_check_is_clear_or_the_ego_stands_with_a_late_enough_conflict():
    """Slowing down makes the crossing model arrive later: a moving ego's conflict drifting past
    the limit does not end a hold; a clear check does, and so does a standing ego whose conflict
    is no sooner than the limit (7.33 s at the line). Unheld, a conflict beyond the limit starts
    nothing."""
    g = _gate()
    assert g.apply(_cmd(), _ego(80.0, 6.0), 2.5)                 # held
    assert g.apply(_cmd(), _ego(82.0, 4.0), 9.0)                 # moving, conflict later: still held
    assert not g.apply(_cmd(), _ego(84.0, 3.0), float("inf"))    # clear: let go
    assert not g.apply(_cmd(), _ego(84.0, 3.0), 9.0)             # unheld: beyond the limit (7.9 s here)
    assert g.apply(_cmd(), _ego(85.0, 2.0), 2.0)                 # held again
    assert g.apply(_cmd(), _ego(AT_LINE, 0.0), 7.2)              # standing, conflict too soon: held
    assert not g.apply(_cmd(), _ego(AT_LINE, 0.0), 7.4)          # standing, conflict late enough: go


def test_a_car_standing_on_the_way_through_holds_the_ego_whenever_the_check_meets_it():
    """crossing_conflict_standing: a conflict beyond the limit with a standing car still holds
    (entering would stop the ego inside the zone, behind it), and a standing ego is not let go
    while it stands there; a clear check lets go."""
    g = _gate()
    assert not g.apply(_cmd(), _ego(80.0, 3.0), 9.5)                 # moving traffic, late: no hold
    assert g.apply(_cmd(), _ego(80.0, 3.0), 9.5, True)               # a standing car, as late: held
    assert g.apply(_cmd(), _ego(AT_LINE, 0.0), 9.5, True)            # standing at the line: still held
    assert not g.apply(_cmd(), _ego(AT_LINE, 0.0), 9.5, False)       # it moved on: go
    assert not g.apply(_cmd(), _ego(AT_LINE, 0.0), float("inf"), True)   # nothing met: no hold
