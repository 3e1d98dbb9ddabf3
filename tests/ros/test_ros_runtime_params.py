"""Parameters settable at run time where safe (the bridge's real-time factor and camera), checked
like start values and refused naming the parameter; the others read-only, the descriptor saying
why (params.READ_ONLY_WHY)."""
import pytest

from ros_helpers import node_cmd

pytestmark = pytest.mark.slow      # a bridge process


def _call(node, srv_type, name, req, timeout=30):
    import rclpy

    cli = node.create_client(srv_type, name)
    assert cli.wait_for_service(timeout_sec=timeout), name
    fut = cli.call_async(req)
    rclpy.spin_until_future_complete(node, fut, timeout_sec=timeout)
    node.destroy_client(cli)
    return fut.result()


def test_bridge_parameters_settable_where_safe_and_refused_by_name(procs, rclpy_node):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters

    ns = "/sim_bridge_node"
    procs(node_cmd("sim_bridge_node", "-p", "startup_timeout_s:=120.0", "-p", "camera_enabled:=false"))

    def set_(name, value):
        v = ParameterValue()
        if isinstance(value, float):
            v.type, v.double_value = ParameterType.PARAMETER_DOUBLE, value
        elif isinstance(value, str):
            v.type, v.string_value = ParameterType.PARAMETER_STRING, value
        else:
            v.type, v.integer_value = ParameterType.PARAMETER_INTEGER, value
        return _call(rclpy_node, SetParameters, f"{ns}/set_parameters",
                     SetParameters.Request(parameters=[Parameter(name=name, value=v)])).results[0]

    assert set_("real_time_factor", 2.5).successful
    got = _call(rclpy_node, GetParameters, f"{ns}/get_parameters", GetParameters.Request(names=["real_time_factor"]))
    assert got.values[0].double_value == 2.5
    r = set_("real_time_factor", 0.0)                               # outside [0.01, 100]
    assert not r.successful
    assert set_("camera_view", "map").successful
    r = set_("camera_view", "fisheye")
    assert not r.successful and "camera_view" in r.reason and "fisheye" in r.reason
    r = set_("camera_period", "x")
    assert not r.successful
    r = set_("scenario", "fiveway")                                 # read-only: refused, the descriptor says why
    assert not r.successful and "read-only" in r.reason.lower()
    d = _call(rclpy_node, DescribeParameters, f"{ns}/describe_parameters",
              DescribeParameters.Request(names=["scenario", "real_time_factor"])).descriptors
    assert d[0].read_only and "restart the node" in d[0].description
    assert not d[1].read_only and "settable at run time" in d[1].description
