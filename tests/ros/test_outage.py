"""The in-process outage bench (ros/outage.py): its moments, the driver behind the watchdog (lost
commands: the MRM; the full-brake variant: the controller's stale answer, sent as valid) and the
summary's attribution of collisions to the outage."""
from types import SimpleNamespace

import numpy as np

from stgat_hrl_ros.core.types import CMD, EGO, EGO_FIELDS, OBJ_FIELDS, safe_command
from stgat_hrl_ros.ros.outage import OutageDriver, outage_times, summarise
from stgat_hrl_ros.ros.watchdog import WatchdogParams

GO = np.array([0.0, 0.6, 0.0, 0.0])


class Go:
    def reset(self, route, seed):
        pass

    def act(self, obs):
        return GO


def _obs(t, speed=5.0):
    ego = np.zeros(len(EGO_FIELDS))
    ego[EGO["speed"]] = speed
    return SimpleNamespace(t=t, ego=ego, objects=np.zeros((0, len(OBJ_FIELDS))))


def test_outage_moments_end_half_a_second_before_the_plain_episode():
    assert outage_times(20.0, 2.0, 4.0, 3.0) == [2.0, 6.0, 10.0, 14.0]
    assert outage_times(4.0, 2.0, 4.0, 3.0) == []


def test_lost_commands_bring_the_mrm_and_a_substitute_is_applied_as_sent():
    d = OutageDriver(Go(), WatchdogParams(), t_from=1.0, t_to=2.0)
    d.reset(None, 0)
    out = [d.act(_obs(round(0.1 * k, 1))) for k in range(30)]
    assert np.array_equal(out[9], GO)                                          # before the outage
    assert out[12][CMD["throttle"]] == 0.0 and out[12][CMD["brake"]] > 0       # 0.3 s in: taken over
    assert d.wd.takeovers == 1 and d.takeover_speed == 5.0
    assert np.array_equal(out[29], GO)                                         # handed back after it
    d = OutageDriver(Go(), WatchdogParams(), t_from=1.0, t_to=2.0, substitute=safe_command())
    d.reset(None, 0)
    out = [d.act(_obs(round(0.1 * k, 1))) for k in range(30)]
    assert all(np.array_equal(out[k], safe_command()) for k in range(10, 20)) and d.wd.takeovers == 0


def test_the_summary_counts_only_plain_successes_and_tells_near_from_late_collisions():
    seeds = [{"seed": 1, "outcome": "success", "outages": [
                 {"t": 2.0, "variant": "a", "outcome": "collision", "ended_near_outage": True, "cleared_zone": False},
                 {"t": 6.0, "variant": "a", "outcome": "collision", "ended_near_outage": False, "cleared_zone": True},
                 {"t": 2.0, "variant": "b", "outcome": "success", "ended_near_outage": False, "cleared_zone": False}]},
             {"seed": 2, "outcome": "collision", "outages": [
                 {"t": 2.0, "variant": "a", "outcome": "collision", "ended_near_outage": True, "cleared_zone": False}]}]
    s = summarise(seeds, ["a", "b"])
    assert s["a"]["outages"] == 3 and s["a"]["plain_success"] == 2
    assert s["a"]["success_to_collision"] == [[1, 2.0], [1, 6.0]] and s["a"]["success_to_collision_near"] == [[1, 2.0]]
    assert s["a"]["cleared_zone"] == 1 and s["b"]["success_to_collision"] == []
