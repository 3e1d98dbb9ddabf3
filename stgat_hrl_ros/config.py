"""The facts several layers need, each defined once: node names, policy names, scenarios, and
where the package's data lives (weights/, params/, msg_schemas/).

Standard library only, so that setup.py can read it without installing anything
(`runpy.run_path("stgat_hrl_ros/config.py")`) and every layer, core/ included, may import it.
"""
from __future__ import annotations

import os
from pathlib import Path

PACKAGE = "stgat_hrl_ros"

# ---------------------------------------------------------------------------------- node graph
BRIDGE_NODE = "sim_bridge_node"
PERCEPTION_NODE, PREDICTION_NODE, PLANNER_NODE = "perception_node", "prediction_node", "planner_node"
RISK_NODE, CONTROLLER_NODE = "risk_node", "controller_node"
# the five stage nodes, in pipeline order (perception -> prediction -> planner -> risk -> controller)
STAGE_NODES = (PERCEPTION_NODE, PREDICTION_NODE, PLANNER_NODE, RISK_NODE, CONTROLLER_NODE)
NODES = STAGE_NODES + (BRIDGE_NODE,)
CONTAINER_NODE = "stage_container"   # the five stage nodes in one process (stgat-hrl-launch --container)

# the ROS_DOMAIN_IDs the project picks for itself (the launcher's pid-derived one, the fault
# bench's shards, the tests', CI's): 1..101. ROS 2's safe range on Linux is 0..101 (docs.ros.org,
# "About Domain ID"): above it DDS's ports reach into the kernel's ephemeral ports; 0 is everyone's
# default, so a private one never uses it
PRIVATE_DOMAIN_IDS = 101


def private_domain_id(n: int) -> int:
    """A domain id in 1..PRIVATE_DOMAIN_IDS from any integer (a pid, a base id plus a shard index)."""
    return 1 + int(n) % PRIVATE_DOMAIN_IDS


# ---------------------------------------------------------------------------------- policies
POLICIES = ("idm", "fsm-ttc", "classical", "gat-hrl", "flat-sac", "hrl-mlp", "gat-hrl-noaeb", "gat-hrl-mapless")
DEFAULT_POLICY = "gat-hrl"           # the paper's system; `classical` is the rule-based stack
# the policies whose SAC planner / WCSAC controller weight files can be given
HIERARCHICAL = ("gat-hrl", "gat-hrl-noaeb", "hrl-mlp", "gat-hrl-mapless")
# the policies the node graph runs (the others are in-process drivers without stage nodes)
GRAPH_POLICIES = ("classical", "gat-hrl", "gat-hrl-noaeb", "gat-hrl-mapless")

# ---------------------------------------------------------------------------------- scenarios
SCENARIOS = ("roundabout", "fiveway")
SENSORS = ("front", "surround")

# ---------------------------------------------------------------------------------- seeds
# training < VALIDATION_SEED_START <= validation < TEST_SEED_START <= test
VALIDATION_SEED_START = 50_000
TEST_SEED_START = 100_000

# ---------------------------------------------------------------------------------- data files
PACKAGE_DIR = Path(__file__).resolve().parent
WEIGHTS_DIR = PACKAGE_DIR / "weights"
# the ST-GAT the learned stacks' planners were trained on (c_t and the risk module's predictions)
STGAT_CONTEXT_WEIGHTS = WEIGHTS_DIR / "hrl_stgat_context.pt"
# gat-hrl-mapless's planner (the paper's eq. 5 state, no map): weights/mapless/hrl_planner_stgat_both.pt
MAPLESS_WEIGHTS_DIR = WEIGHTS_DIR / "mapless"
# each sensor rig's own trained weights (a file missing there: the front camera's, run on that rig)
SENSOR_WEIGHTS_DIRS = {"front": WEIGHTS_DIR, "surround": WEIGHTS_DIR / "surround"}
DATA_DIRS = ("params", "msg_schemas", "launch")


def share_dir(kind: str) -> Path:
    """params/, msg_schemas/ or launch/: the source checkout's when this module runs from one, else
    the installed package's share/ directory (colcon / pip data_files, found through the ament
    index). STGAT_HRL_<KIND>_DIR (e.g. STGAT_HRL_MSG_SCHEMAS_DIR) overrides both."""
    if kind not in DATA_DIRS:
        raise ValueError(f"unknown data directory {kind!r}; known: {', '.join(DATA_DIRS)}")
    env = os.environ.get(f"STGAT_HRL_{kind.upper()}_DIR")
    if env:
        return Path(env)
    here = PACKAGE_DIR.parent / kind
    if here.is_dir():
        return here
    try:
        from ament_index_python.packages import get_package_share_directory

        p = Path(get_package_share_directory(PACKAGE)) / kind
        if p.is_dir():
            return p
    except Exception:  # noqa: BLE001 - no ament index (pip install without colcon): nothing else to try
        pass
    raise FileNotFoundError(f"{kind}/ of {PACKAGE} not found next to {PACKAGE_DIR} nor in an ament share/ directory")


def params_file(name: str) -> Path:
    """A file in params/ (e.g. "rewards.yaml"), checked to exist."""
    p = share_dir("params") / name
    if not p.is_file():
        raise FileNotFoundError(f"params/{name} not found in {p.parent}")
    return p
