"""Malformed input (wrong layout, NaN, wrong frame) is rejected, counted on /diagnostics, and the
node keeps running and still answers the next good frame."""
import numpy as np
import pytest
from ros_helpers import node_cmd, spin_until  # noqa: E402

from stgat_hrl_ros.core.types import EGO_FIELDS, OBJ_FIELDS
from stgat_hrl_ros.ros import codecs as codec

pytestmark = pytest.mark.slow      # starts node processes


def _ego():
    e = np.zeros(len(EGO_FIELDS))
    e[EGO_FIELDS.index("speed")] = 5.0
    e[EGO_FIELDS.index("vx")] = 5.0
    e[EGO_FIELDS.index("length")], e[EGO_FIELDS.index("width")] = 5.0, 2.0
    return e


def _objects():
    o = np.zeros((2, len(OBJ_FIELDS)))
    o[:, 0] = [3, 8]
    o[:, 1] = [20.0, 30.0]          # ahead of the ego, inside the front camera wedge
    o[:, OBJ_FIELDS.index("length")] = 4.5
    o[:, OBJ_FIELDS.index("width")] = 1.8
    return o


def test_perception_node_rejects_counts_and_keeps_running(procs, rclpy_node):
    node = rclpy_node
    p = procs(node_cmd("perception_node", "-p", "diagnostics_period_s:=0.2"))
    pub = {t: node.create_publisher(codec.schema(t).msg_class(), t, codec.schema(t).qos_profile())
           for t in ("/sim/objects", "/sim/ego/state")}
    graphs, diags = [], []
    gs = codec.schema("/perception/graph")
    node.create_subscription(gs.msg_class(), gs.topic, graphs.append, gs.qos_profile())
    ds = codec.schema("/diagnostics")
    node.create_subscription(ds.msg_class(), ds.topic,
                             lambda m: diags.extend(s for s in m.status if s.name == "perception_node"),
                             ds.qos_profile())
    assert spin_until(node, lambda: pub["/sim/objects"].get_subscription_count() > 0 and
                      gs.topic in dict(node.get_topic_names_and_types()) and
                      node.count_publishers(gs.topic) > 0, 60), "perception_node did not come up"
    spin_until(node, lambda: False, 0.5)

    s1, s2, s3, s4 = (codec.NS_PER_S * k for k in (1, 2, 3, 4))
    # 1: objects with a field missing (layout)
    m = codec.encode_objects(s1, _objects())
    m.fields = list(m.fields)[:-1]
    pub["/sim/objects"].publish(m)
    # 2: ego state with NaN
    e = _ego()
    e[EGO_FIELDS.index("vx")] = np.nan
    pub["/sim/ego/state"].publish(codec.encode_ego_state(s2, 0.1, 1, 0, e))
    # 3: objects in the wrong frame
    m = codec.encode_objects(s3, _objects())
    m.header.frame_id = "base_link"
    pub["/sim/objects"].publish(m)
    # 4: a good frame
    pub["/sim/objects"].publish(codec.encode_objects(s4, _objects()))
    pub["/sim/ego/state"].publish(codec.encode_ego_state(s4, 0.30000000000000004, 3, 0, _ego()))

    def counted():
        return diags and {kv.key: kv.value for kv in diags[-1].values}.get("rejected_total") == "3"

    assert spin_until(node, lambda: graphs and counted(), 30), (len(graphs), [
        {kv.key: kv.value for kv in d.values} for d in diags[-1:]])
    assert p.poll() is None, "perception_node died"
    vals = {kv.key: kv.value for kv in diags[-1].values}
    assert vals["rejected//sim/objects"] == "2" and vals["rejected//sim/ego/state"] == "1"
    assert "frame" in vals["last_reject"] and "base_link" in vals["last_reject"]
    assert any(d.level == d.WARN for d in diags)
    # the good frame went through, with the exact time and only its stamp
    assert [codec.header_ns(g) for g in graphs] == [s4]
    g = codec.decode_graph(graphs[0])
    assert g.t == 0.30000000000000004 and list(g.ids) == [-1, 3, 8] and g.mask[-1].all()
