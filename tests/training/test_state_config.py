"""The training config's `state` names the learned stage's field set, refused when unknown."""
import pytest

from stgat_hrl_ros.core.control.wcsac_controller import (CONTROLLER_FIELDS, NO_DIST_CONTROLLER_FIELDS,
                                                          NO_RISK_CONTROLLER_FIELDS)
from stgat_hrl_ros.core.planning.sac_planner import MAPLESS_PLANNER_FIELDS, PLANNER_FIELDS
from stgat_hrl_ros.training.config import load_config
from stgat_hrl_ros.training.loop import state_fields


def test_state_names_the_field_set():
    assert load_config("default")["state"] == "map"
    assert state_fields("planner", {"state": "map"}) == PLANNER_FIELDS
    assert state_fields("planner", {"state": "mapless"}) == MAPLESS_PLANNER_FIELDS
    assert state_fields("controller", {}) == CONTROLLER_FIELDS
    assert state_fields("controller", {"state": "norisk"}) == NO_RISK_CONTROLLER_FIELDS
    assert state_fields("controller", load_config("controller_v2_bc0_nodist")) == NO_DIST_CONTROLLER_FIELDS


def test_a_state_the_stage_does_not_have_is_refused():
    with pytest.raises(ValueError, match="norisk"):
        state_fields("planner", {"state": "norisk"})
    with pytest.raises(ValueError, match="nodist"):
        state_fields("planner", {"state": "nodist"})
