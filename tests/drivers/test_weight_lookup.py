"""drivers/learned.py's weight lookup: each sensor rig runs its own trained files (weights/ for the
front camera, weights/surround/ for the 360 deg rig), the controller is the one its planner was
trained against, and the node graph gets the same files (ros/policy_params.py)."""
import json

import pytest

from stgat_hrl_ros.config import SENSOR_WEIGHTS_DIRS, WEIGHTS_DIR
from stgat_hrl_ros.drivers.learned import default_weights, trained_against
from stgat_hrl_ros.drivers.registry import make_driver
from stgat_hrl_ros.ros.policy_params import policy_params

SURROUND = SENSOR_WEIGHTS_DIRS["surround"]
pytestmark = pytest.mark.skipif(not (SURROUND / "hrl_planner_stgat_both.pt").is_file(),
                                reason="surround weights not present")


def test_each_rig_runs_its_own_weights():
    front = make_driver("gat-hrl", scenario="fiveway", sensor="front").files
    sur = make_driver("gat-hrl", scenario="fiveway", sensor="surround").files
    assert front.planner_weights.parent == WEIGHTS_DIR and front.controller_weights.parent == WEIGHTS_DIR
    assert sur.planner_weights.parent == SURROUND and sur.controller_weights.parent == SURROUND
    # the surround planner records the controller it was trained against: the one beside it
    from stgat_hrl_ros.core.files import sha256_file

    man = json.loads(sur.planner_weights.with_suffix(".json").read_text())
    assert man["controller_weights_sha256"] == sha256_file(sur.controller_weights)
    # no surround file of the ablations: the front camera's, run on the 360 deg rig
    assert default_weights("flat", "mlp", "fiveway", "surround") == default_weights("flat", "mlp", "fiveway")
    with pytest.raises(ValueError, match="sensor"):
        default_weights("planner", "stgat", "fiveway", "lidar")


def test_graph_gets_the_rigs_files():
    p = policy_params("gat-hrl", "roundabout", "surround")
    assert p["planner_node"]["sac"]["weights"] == str(SURROUND / "hrl_planner_stgat_both.pt")
    assert p["controller_node"]["wcsac"]["weights"] == str(SURROUND / "hrl_controller_stgat_both.pt")
    assert policy_params("gat-hrl", "roundabout")["planner_node"]["sac"]["weights"] == \
        str(WEIGHTS_DIR / "hrl_planner_stgat_both.pt")


def test_trained_against_prefers_the_file_beside_the_planner(tmp_path):
    planner = tmp_path / "hrl_planner_stgat_both.pt"
    assert trained_against(planner, "stgat", "fiveway") == WEIGHTS_DIR / "hrl_controller_stgat_both.pt"
    (tmp_path / "hrl_controller_stgat_both.pt").write_bytes(b"")
    assert trained_against(planner, "stgat", "fiveway") == tmp_path / "hrl_controller_stgat_both.pt"
