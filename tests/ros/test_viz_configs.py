"""rviz/graph.rviz and foxglove/graph.json name only topics the graph publishes, with the QoS the
schemas give them (RViz refuses a reliable subscription to a best-effort topic)."""
import json
import re
from pathlib import Path

import yaml

from stgat_hrl_ros.ros import codecs

REPO = Path(__file__).resolve().parents[2]


def test_rviz_displays_subscribe_to_schema_topics_with_their_qos():
    cfg = yaml.safe_load((REPO / "rviz" / "graph.rviz").read_text())
    schemas = codecs.load_schemas()
    topics = [d for d in cfg["Visualization Manager"]["Displays"] if "Topic" in d]
    assert {d["Topic"]["Value"] for d in topics} >= {"/sim/ego/odometry", "/sim/ego/route", "/planning/trajectory",
                                                      "/prediction/markers", "/sim/camera/image"}
    for d in topics:
        sch = schemas[d["Topic"]["Value"]]
        assert d["Topic"]["Reliability Policy"].lower().replace(" ", "_") == sch.qos.reliability, d["Name"]
        assert d["Topic"]["Durability Policy"].lower().replace(" ", "_") == sch.qos.durability, d["Name"]
    assert cfg["Visualization Manager"]["Global Options"]["Fixed Frame"] == "map"


def test_foxglove_layout_names_schema_topics_and_named_values():
    cfg = json.loads((REPO / "foxglove" / "graph.json").read_text())
    schemas = codecs.load_schemas()
    text = json.dumps(cfg)
    for topic in set(re.findall(r'"(/[a-z_/]+?)(?:\.|")', text)):
        assert topic in schemas, topic
    plot = cfg["configById"]["Plot!command"]["paths"]
    names = codecs.schema("/control/command").names
    for p in plot:   # position[i] is the i-th named value (JointState named values)
        i = int(re.search(r"position\[(\d+)\]", p["value"]).group(1))
        assert names[i] == p["label"]
    for p in cfg["configById"]["Plot!risk"]["paths"]:
        i = int(re.search(r"position\[(\d+)\]", p["value"]).group(1))
        assert codecs.schema("/risk/assessment").names[i] == p["label"].split(" ")[0]
