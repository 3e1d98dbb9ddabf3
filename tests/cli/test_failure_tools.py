"""Collision classes of `stgat-hrl collisions` (thresholds documented in the module)."""
import pytest

from stgat_hrl_ros.cli.failure_tools import classify


@pytest.mark.parametrize("ego,other,seen,ever,kind", [
    (6.0, 9.0, 0, 0, "blind_spot"),      # never in view
    (0.3, 0.0, 5, 80, "blind_spot"),     # half of the last second is not enough
    (0.6, 7.1, 8, 8, "blind_spot"),      # in view for the last 0.8 s only: too late to react
    (0.3, 0.0, 10, 300, "creep"),        # seen, standing, ego rolling into it
    (0.99, 0.19, 6, 40, "creep"),
    (1.0, 0.0, 10, 40, "visible"),       # ego at 1 m/s is driving, not creeping
    (0.0, 4.8, 10, 35, "visible"),       # a seen, moving vehicle hit a stopped ego
])
def test_classify(ego, other, seen, ever, kind):
    assert classify(ego, other, seen, ever) == kind
