"""`colcon build` lays the package out the way `ros2 run` expects, and the installed nodes work."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from stgat_hrl_ros.config import NODES

pytestmark = pytest.mark.slow      # colcon build, installed node processes

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def install(tmp_path_factory):
    colcon = shutil.which("colcon") or str(Path(sys.executable).with_name("colcon"))
    if not Path(colcon).exists():
        pytest.skip("colcon not installed (pip install colcon-common-extensions)")
    ws = tmp_path_factory.mktemp("ws")
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}:{os.environ.get('PATH', '')}")
    r = subprocess.run([colcon, "--log-base", str(ws / "log"), "build", "--base-paths", str(REPO),
                        "--build-base", str(ws / "build"), "--install-base", str(ws / "install"),
                        "--event-handlers", "console_direct-"], cwd=ws, env=env, capture_output=True, text=True,
                       timeout=240)
    assert r.returncode == 0, r.stdout + r.stderr
    return ws / "install"


def test_colcon_layout_has_every_node_and_the_ament_index(install):
    pkg = install / "stgat_hrl_ros"
    for n in NODES:
        exe = pkg / "lib" / "stgat_hrl_ros" / n
        assert exe.is_file() and os.access(exe, os.X_OK), n
    assert (pkg / "share" / "ament_index" / "resource_index" / "packages" / "stgat_hrl_ros").is_file()
    share = pkg / "share" / "stgat_hrl_ros"
    assert (share / "package.xml").is_file()
    assert {p.name for p in (share / "msg_schemas").glob("*.yaml")} == {p.name for p in (REPO / "msg_schemas").glob("*.yaml")}
    assert {"roundabout.yaml", "fiveway.yaml"} <= {p.name for p in (share / "params").glob("*.yaml")}
    assert (share / "launch" / "graph.launch.py").is_file()          # ros2 launch stgat_hrl_ros graph.launch.py


def test_installed_node_runs_and_reads_the_installed_schemas(install):
    pkg = install / "stgat_hrl_ros"
    site = next((pkg / "lib").glob("python3*/site-packages"))
    env = dict(os.environ, AMENT_PREFIX_PATH=str(pkg), PYTHONPATH=str(site))
    r = subprocess.run([sys.executable, "-c", "from stgat_hrl_ros import config; from stgat_hrl_ros.ros import codecs; "
                        "print(config.share_dir('msg_schemas')); print(config.share_dir('params')); "
                        "print(codecs.__file__); codecs.load_schemas()"],
                       env=env, capture_output=True, text=True, timeout=60, cwd=str(install))
    assert r.returncode == 0, r.stderr
    schema_dir, params_dir, module = r.stdout.split()
    assert schema_dir == str(pkg / "share" / "stgat_hrl_ros" / "msg_schemas")
    assert params_dir == str(pkg / "share" / "stgat_hrl_ros" / "params")
    # the `ros2 run stgat_hrl_ros planner_node` executable: refuses a bad parameter by name
    r = subprocess.run([str(pkg / "lib" / "stgat_hrl_ros" / "planner_node"), "--ros-args", "-p", "period:=0"],
                       env=env, capture_output=True, text=True, timeout=60, start_new_session=True)
    assert r.returncode == 2 and "invalid parameter 'period'" in r.stderr, r.stdout + r.stderr
