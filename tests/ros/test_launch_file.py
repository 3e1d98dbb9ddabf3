"""launch/graph.launch.py and launch/node.launch.py start the same node table as stgat-hrl-launch
(ros/launcher.node_table, defined once). Loads the launch files as modules; needs neither `launch`
nor `launch_ros`."""
import importlib.util
from pathlib import Path

import pytest

from stgat_hrl_ros.config import BRIDGE_NODE, NODES, STAGE_NODES

REPO = Path(__file__).resolve().parents[2]
LAUNCH_FILE = REPO / "launch" / "graph.launch.py"


def _load(path=LAUNCH_FILE):
    spec = importlib.util.spec_from_file_location(path.stem.replace(".", "_"), path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)   # launch / launch_ros are imported only when the description is built
    return mod


def test_launch_file_declares_the_issue_arguments():
    mod = _load()
    assert {"scenario", "policy", "sensor", "mode", "episodes", "seed_start", "namespace", "params_file",
            "record"} <= set(mod.ARGUMENTS)


@pytest.mark.parametrize("scenario,policy", [("fiveway", "gat-hrl"), ("roundabout", "classical")])
def test_launch_file_node_table_equals_the_launchers(tmp_path, scenario, policy):
    from stgat_hrl_ros.ros.launcher import GraphLauncher

    mod = _load()
    extra = tmp_path / "extra.yaml"
    extra.write_text("planner_node:\n  ros__parameters: {}\n")
    rec = str(tmp_path / "rec.json")
    lau = GraphLauncher(scenario, 3, 100_000, rec, policy=policy, params_files=[str(extra)], sensor="surround",
                        overrides={BRIDGE_NODE: {"mode": "real_time"}}, verbose=False, record_dir=str(tmp_path / "bag"))
    got = mod.table(scenario=scenario, policy=policy, sensor="surround", mode="real_time", episodes="3",
                    seed_start="100000", params_file=str(extra), json=rec, record=str(tmp_path / "bag"))
    assert got == lau.table()
    assert [s.name for s in got] == list(STAGE_NODES) + [BRIDGE_NODE]
    assert {s.executable for s in got} == set(NODES)            # the console scripts `ros2 run` finds
    assert got[-1].parameters["episodes"] == 3 and got[-1].parameters["results_json"] == rec
    assert "stgat_hrl_recorder" in got[-1].parameters["require_nodes"]      # the bridge waits for the recorder


def test_launch_file_takes_the_risk_response():
    from stgat_hrl_ros.ros.launcher import GraphLauncher

    mod = _load()
    got = mod.table(scenario="fiveway", policy="gat-hrl", risk_response="on")
    assert got == GraphLauncher("fiveway", 1, 100_000, None, verbose=False, options={"risk_response": True}).table()
    risk = next(s for s in got if s.name == "risk_node")
    assert risk.parameters["anomaly"]["enabled"] is True
    assert next(s for s in mod.table() if s.name == "risk_node").parameters["anomaly"] == {"enabled": False}
    wcsac = lambda t: next(s for s in t if s.name == "controller_node").parameters["wcsac"]   # noqa: E731
    assert wcsac(got)["aeb_hold_queue"] is True and wcsac(got)["aeb_hold_s"] > 0     # the response's hold
    no_hold = mod.table(scenario="fiveway", policy="gat-hrl", risk_response="on", aeb_hold="off")
    assert wcsac(no_hold)["aeb_hold_s"] == 0.0
    assert no_hold == GraphLauncher("fiveway", 1, 100_000, None, verbose=False,
                                    options={"risk_response": True, "aeb_hold": "off"}).table()
    with pytest.raises(ValueError, match="risk_response"):
        mod.table(risk_response="yes")
    with pytest.raises(ValueError, match="aeb_hold must be one of"):
        mod.table(aeb_hold="sometimes")


def test_launch_file_defaults_are_the_launchers_defaults():
    from stgat_hrl_ros.ros.launcher import GraphLauncher

    mod = _load()
    defaults = {k: d for k, (d, _) in mod.ARGUMENTS.items()}
    lau = GraphLauncher(defaults["scenario"], 1, 100_000, None, verbose=False)
    assert mod.table(**defaults) == lau.table()




@pytest.mark.parametrize("node", NODES)
def test_node_launch_file_starts_that_entry_of_the_graphs_table(tmp_path, node):
    from stgat_hrl_ros.ros.launcher import graph_table

    one = _load(REPO / "launch" / "node.launch.py")
    got = one.table(node=node, scenario="fiveway", policy="gat-hrl-mapless", sensor="surround", namespace="/car1")
    want = [s for s in graph_table("fiveway", namespace="/car1", policy="gat-hrl-mapless", sensor="surround")
            if s.name == node]
    assert got == want and len(got) == 1 and got[0].executable == node


def test_node_launch_file_refuses_an_unknown_node():
    one = _load(REPO / "launch" / "node.launch.py")
    with pytest.raises(ValueError, match="planner_nod.*not one of the graph's"):
        one.table(node="planner_nod")


@pytest.mark.parametrize("name", ["graph.launch.py", "node.launch.py"])
def test_launch_descriptions_build_when_launch_is_installed(name):
    pytest.importorskip("launch")
    pytest.importorskip("launch_ros")
    mod = _load(REPO / "launch" / name)
    ld = mod.generate_launch_description()
    names = {a.name for a in ld.entities if type(a).__name__ == "DeclareLaunchArgument"}
    assert set(mod.ARGUMENTS) <= names
