"""Bad parameter values are refused at start: non-zero exit, message naming the parameter."""
import subprocess
from pathlib import Path

import pytest
from ros_helpers import node_cmd  # noqa: E402

from stgat_hrl_ros.config import share_dir


def _run(module, *ros_args, timeout=60):
    r = subprocess.run(node_cmd(module, *ros_args), capture_output=True, text=True, timeout=timeout,
                       start_new_session=True)
    return r.returncode, r.stdout + r.stderr


@pytest.mark.slow
@pytest.mark.parametrize("module,arg,name", [
    ("planner_node", "period:=0", "period"),                   # below the integer range
    ("prediction_node", "kind:=lstm", "kind"),                 # not one of the choices
    ("controller_node", "stale_timeout_s:=-1.0", "stale_timeout_s"),
    ("perception_node", "fov_deg:=\"wide\"", "fov_deg"),       # wrong type
    ("perception_node", "memory_s:=-0.5", "memory_s"),         # a negative track memory
    ("sim_bridge_node", "scenario:=highway", "scenario"),
    ("sim_bridge_node", "sensor:=lidar", "sensor"),             # the recorded rig: one of config.SENSORS
    ("sim_bridge_node", "policy:=gat_hrl", "policy"),           # the recorded policy: one of config.POLICIES
    ("risk_node", "busy_poll_us:=-5", "busy_poll_us"),         # a negative poll time
])
def test_bad_parameter_exits_nonzero_naming_it(module, arg, name):
    rc, out = _run(module, "-p", arg)
    assert rc == 2, out
    assert f"invalid parameter '{name}'" in out, out


@pytest.mark.slow
def test_stall_breaker_without_the_aeb_is_refused():
    """The standoff release is tested on the AEB's motion check: without the AEB it is refused."""
    rc, out = _run("controller_node", "-p", "kind:=wcsac", "-p", "wcsac.stall_s:=4.0")
    assert rc == 2 and "invalid parameter 'wcsac.stall_s'" in out and "needs the AEB" in out, out


@pytest.mark.slow
def test_bad_value_in_params_file_is_refused(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("risk_node:\n  ros__parameters:\n    risk.d_floor_m: 0.0\n")
    rc, out = _run("risk_node", "--params-file", str(share_dir("params") / "roundabout.yaml"), "--params-file", str(bad))
    assert rc == 2 and "invalid parameter 'risk.d_floor_m'" in out, out


def test_parameter_descriptors_have_ranges_and_descriptions():
    import rclpy

    from stgat_hrl_ros.ros.nodes.planner_node import PlannerNode

    rclpy.init(args=["--ros-args", "--params-file", str(share_dir("params") / "fiveway.yaml")])
    try:
        node = PlannerNode()
        d = node.describe_parameters(["period", "kind", "rule.horizon"])
        assert d[0].integer_range[0].from_value == 1 and d[0].read_only
        assert "rule" in d[1].additional_constraints and d[1].description
        assert d[2].floating_point_range[0].from_value == 0.0
        assert node.get_parameter("use_sim_time").value is True  # from the params file
        node.destroy_node()
    finally:
        rclpy.try_shutdown()


def test_policy_params_give_the_graph_the_in_process_policy():
    """What the launcher sets per policy: the AEB's motion check only where the controller has an
    AEB (gat-hrl), the same weight files as GatHrlStack, the stage kinds -- for classical all of them
    explicitly, since the parameter files run gat-hrl."""
    from stgat_hrl_ros.drivers.learned import resolve_hrl
    from stgat_hrl_ros.drivers.registry import AEB_TIME_S, STALL_S, YIELD_GATE_S
    from stgat_hrl_ros.ros.launcher import policy_params

    g = policy_params("gat-hrl", "fiveway")
    assert g["risk_node"]["motion_check"] is True and g["controller_node"]["wcsac"]["aeb_time"] == AEB_TIME_S
    assert g["controller_node"]["wcsac"]["stall_s"] == STALL_S > 0
    assert g["planner_node"]["sac"]["weights"] == str(resolve_hrl("fiveway", "stgat").planner_weights)
    n = policy_params("gat-hrl-noaeb", "fiveway")
    assert n["risk_node"]["motion_check"] is False and n["controller_node"]["wcsac"]["aeb_time"] == 0.0
    assert n["controller_node"]["wcsac"]["stall_s"] == 0.0
    r = policy_params("gat-hrl", "fiveway", options={"risk_response": True})["risk_node"]["anomaly"]
    from stgat_hrl_ros.core.anomaly import AnomalyParams
    import dataclasses

    assert r == {"enabled": True, **dataclasses.asdict(AnomalyParams())}     # the response, with core's settings
    assert g["risk_node"]["anomaly"] == {"enabled": False}
    for on in (True, False):     # the yield gate: the risk stage's crossing check and the controller's gate
        y = policy_params("gat-hrl", "fiveway", options={"yield_gate": on})
        assert y["risk_node"]["crossing_check"] is on
        assert y["controller_node"]["wcsac"]["yield_gate_s"] == (YIELD_GATE_S if on else 0.0)
    assert n["risk_node"]["crossing_check"] is False and n["controller_node"]["wcsac"]["yield_gate_s"] == 0.0
    c = policy_params("classical", "roundabout")
    assert c["risk_node"]["motion_check"] is False and c["controller_node"]["kind"] == "stanley"
    assert c["risk_node"]["crossing_check"] is False
    assert (c["prediction_node"]["kind"], c["planner_node"]["kind"]) == ("cv", "rule")


def _flat(d, prefix=""):
    out = {}
    for k, v in d.items():
        out.update(_flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {f"{prefix}{k}": v})
    return out


def test_parameter_files_run_the_default_policy():
    """params/<scenario>.yaml hold the stage parameters of config.DEFAULT_POLICY (gat-hrl) exactly as
    ros/policy_params.py reads them off the in-process driver; the launcher defaults to it too."""
    import yaml

    from stgat_hrl_ros.config import DEFAULT_POLICY, SCENARIOS
    from stgat_hrl_ros.ros.launcher import build_parser
    from stgat_hrl_ros.ros.params import weights_file
    from stgat_hrl_ros.ros.policy_params import policy_params

    assert DEFAULT_POLICY == "gat-hrl"
    assert build_parser().parse_args(["--scenario", "fiveway"]).policy == DEFAULT_POLICY
    assert build_parser().parse_args(["--scenario", "fiveway", "--policy", "classical"]).policy == "classical"
    for scenario in SCENARIOS:
        doc = yaml.safe_load((share_dir("params") / f"{scenario}.yaml").read_text())
        assert all(k.startswith("/**/") for k in doc)            # any namespace (ros2 -r __ns:=/car1)
        doc = {k[len("/**/"):]: v for k, v in doc.items()}
        assert doc["sim_bridge_node"]["ros__parameters"]["policy"] == DEFAULT_POLICY
        for node, want in policy_params(DEFAULT_POLICY, scenario).items():
            have = _flat(doc[node]["ros__parameters"])
            for key, value in _flat(want).items():
                got = have[key]
                if key.endswith("weights") and value:
                    got, value = Path(weights_file(got)).resolve(), Path(value).resolve()
                assert got == value, (scenario, node, key, got, value)


def test_node_parameters_exist_exactly_for_the_graph_policies():
    """ros/policy_params.py reads every in-process policy of config.GRAPH_POLICIES off its driver,
    and refuses the others (no five-stage pipeline, or a c_t the nodes do not carry)."""
    import pytest

    from stgat_hrl_ros.config import GRAPH_POLICIES, POLICIES
    from stgat_hrl_ros.drivers.registry import make_driver
    from stgat_hrl_ros.ros.policy_params import policy_params, stage_params

    for policy in POLICIES:
        drv = make_driver(policy, scenario="fiveway")
        if policy in GRAPH_POLICIES:
            assert set(stage_params(drv, "fiveway")) == {"prediction_node", "planner_node", "risk_node",
                                                         "controller_node"}
        else:
            with pytest.raises(ValueError, match="has no node graph"):
                stage_params(drv, "fiveway")
            with pytest.raises(ValueError, match="has no node graph"):
                policy_params(policy, "fiveway")


def test_the_scenario_parameter_files_differ_only_in_their_scenario():
    """params/<scenario>.yaml are one configuration per scenario: apart from the `scenario`
    values every parameter is the same, so a change made in one cannot silently miss the other."""
    import yaml

    from stgat_hrl_ros.config import SCENARIOS, share_dir

    def without_scenario(d):
        if isinstance(d, dict):
            return {k: without_scenario(v) for k, v in d.items() if k != "scenario"}
        return d

    files = {s: yaml.safe_load((share_dir("params") / f"{s}.yaml").read_text()) for s in SCENARIOS}
    for s, d in files.items():
        scen = [p["ros__parameters"].get("scenario") for p in d.values() if "scenario" in p["ros__parameters"]]
        assert scen and set(scen) == {s}, (s, scen)
    first, *rest = [without_scenario(d) for d in files.values()]
    assert all(r == first for r in rest)
