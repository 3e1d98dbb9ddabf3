"""Layering: stgat_hrl_ros/core/ is the ROS-free, simulator-free algorithm layer (numpy/torch).

Every module under core/ is parsed with `ast` (nothing of it is imported or run). None may import
-- at module level or inside a function, absolutely, relatively (a relative import that climbs out
of core/ is resolved and checked like an absolute one) or through importlib.import_module /
__import__ with a literal name:
* the package's outer layers: stgat_hrl_ros.sim, .ros, .cli, .training, .drivers, .evaluation,
  .policies;
* ROS: rclpy, rcl_interfaces, ament_index_python, or any ROS message package: a top-level package
  named *_msgs / *_srvs / *_interfaces, one that holds rosidl-generated type support, or one
  installed by a ROS distribution (ros-* on PyPI).
"""
import ast
import importlib.metadata
import importlib.util
from functools import lru_cache
from pathlib import Path

PKG = "stgat_hrl_ros"
ROOT = Path(__file__).resolve().parents[1]
CORE = ROOT / PKG / "core"

OUTER_LAYERS = ("sim", "ros", "cli", "training", "drivers", "evaluation", "policies")
ROS_MODULES = {"rclpy", "rcl_interfaces", "ament_index_python", "builtin_interfaces", "rosidl_runtime_py",
               "rosidl_parser", "rpyutils", "launch", "launch_ros", "ros2cli", "rosbag2_py", "tf2_ros",
               "message_filters"}
ROS_SUFFIXES = ("_msgs", "_srvs", "_interfaces", "_actions")
BEYOND = "<relative import beyond the top-level package>"


def core_modules(core: Path = CORE):
    return sorted(p for p in core.rglob("*.py") if "__pycache__" not in p.parts)


def module_name(path: Path, root: Path = ROOT) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


@lru_cache(maxsize=None)
def _distributions():
    return importlib.metadata.packages_distributions()


@lru_cache(maxsize=None)
def _is_ros_package(top: str) -> bool:
    """Installed by a ROS distribution, or holding rosidl type support (found without importing)."""
    if any(d.lower().replace("_", "-").startswith("ros-") for d in _distributions().get(top, ())):
        return True
    try:
        spec = importlib.util.find_spec(top)
    except (ImportError, ValueError):
        return False
    for loc in (spec.submodule_search_locations or []) if spec else []:
        if any(Path(loc).glob("*rosidl_typesupport*")):
            return True
    return False


def forbidden(name: str):
    """Why core/ may not import the absolute module `name`, or None."""
    if name == BEYOND:
        return "climbs out of the package"
    parts = name.split(".")
    if parts[0] == PKG:
        return f"outer layer {PKG}.{parts[1]}" if len(parts) > 1 and parts[1] in OUTER_LAYERS else None
    top = parts[0]
    if top in ROS_MODULES or top.endswith(ROS_SUFFIXES):
        return "ROS"
    if _is_ros_package(top):
        return "ROS package"
    return None


def _resolve_relative(package: str, level: int, target) -> str:
    """Absolute name of `from <level dots><target> import ...` inside package `package`."""
    base = package.split(".")
    if level - 1 >= len(base):
        return BEYOND
    base = base[:len(base) - (level - 1)]
    return ".".join(base + ([target] if target else []))


def imported_names(path: Path, root: Path = ROOT):
    """(line, absolute module name) of every import in the file; `from X import y` gives X and
    X.y (y may be a submodule)."""
    mod = module_name(path, root)
    package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    tree = ast.parse(path.read_text(), filename=str(path))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _resolve_relative(package, node.level, node.module) if node.level else node.module
            out.append((node.lineno, base))
            if base != BEYOND:
                out += [(node.lineno, f"{base}.{a.name}") for a in node.names if a.name != "*"]
        elif isinstance(node, ast.Call):
            f = node.func
            fname = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", None)
            if fname not in ("import_module", "__import__") or not node.args:
                continue
            arg = node.args[0]
            if not (isinstance(arg, ast.Constant) and isinstance(arg.value, str)):
                continue
            name = arg.value
            if name.startswith("."):                       # import_module(".x", package=...)
                level = len(name) - len(name.lstrip("."))
                pkg_node = node.args[1] if len(node.args) > 1 else next(
                    (k.value for k in node.keywords if k.arg == "package"), None)
                anchor = pkg_node.value if isinstance(pkg_node, ast.Constant) else package
                name = _resolve_relative(anchor, level, name.lstrip(".") or None)
            out.append((node.lineno, name))
    return out


def violations(paths, root: Path = ROOT):
    """'path:line imports name (why)' for each forbidden import; `from X import y` is reported
    once, as X, when X itself is forbidden."""
    bad = []
    for p in paths:
        hits = {(line, name): forbidden(name) for line, name in imported_names(p, root)}
        hits = {k: v for k, v in hits.items() if v}
        for (line, name), why in hits.items():
            if not any(ln == line and name.startswith(other + ".") for ln, other in hits):
                bad.append((str(p.relative_to(root)), line, f"imports {name} ({why})"))
    return [f"{f}:{line} {what}" for f, line, what in sorted(set(bad))]


def test_the_checker_catches_every_kind_of_import(tmp_path):
    """The checker itself, on a fake package: absolute, from-, relative (climbing out of core/),
    function-level and importlib imports are caught; core-internal and third-party ones are not."""
    core = tmp_path / PKG / "core"
    (core / "sub").mkdir(parents=True)
    for f in (tmp_path / PKG / "__init__.py", core / "__init__.py", core / "types.py"):
        f.write_text("")
    (core / "sub" / "__init__.py").write_text("from ... import sim\n")
    (core / "sub" / "m.py").write_text(
        "import numpy as np\n"                                          # 1
        "from ..types import EGO\n"                                     # 2 core-internal: fine
        "from . import other\n"                                         # 3
        "from ...ros import codec\n"                                    # 4
        "from ... import policies\n"                                    # 5
        "import stgat_hrl_ros.cli.main\n"                               # 6
        "from stgat_hrl_ros import training\n"                          # 7
        "def f():\n"                                                    # 8
        "    import rclpy\n"                                            # 9
        "    from sensor_msgs.msg import PointCloud2\n"                 # 10
        "    from ament_index_python.packages import get_package_share_directory\n"   # 11
        "    import importlib, torch, yaml\n"                           # 12
        "    importlib.import_module('stgat_hrl_ros.drivers.learned')\n"              # 13
        "    __import__('rcl_interfaces.msg')\n"                        # 14
        "    from .... import evaluation\n"                             # 15 beyond the top package
        "    importlib.import_module('...evaluation', 'stgat_hrl_ros.core.sub')\n"    # 16
        "    from ..prediction import stgat\n")                         # 17 core-internal: fine
    got = violations(core_modules(core), tmp_path)
    text = "\n".join(got)
    for want in ("sub/__init__.py:1 imports stgat_hrl_ros.sim ", "m.py:4 imports stgat_hrl_ros.ros ",
                 "m.py:5 imports stgat_hrl_ros.policies ", "m.py:6 imports stgat_hrl_ros.cli.main ",
                 "m.py:7 imports stgat_hrl_ros.training ", "m.py:9 imports rclpy ", "m.py:10 imports sensor_msgs",
                 "m.py:11 imports ament_index_python", "m.py:13 imports stgat_hrl_ros.drivers.learned ",
                 "m.py:14 imports rcl_interfaces.msg ", "m.py:15 imports <relative",
                 "m.py:16 imports stgat_hrl_ros.evaluation "):
        assert want in text, (want, got)
    assert not [g for g in got if any(f"m.py:{n} " in g for n in (1, 2, 3, 12, 17))], got
    assert forbidden("std_msgs.msg") and forbidden("example_interfaces.srv") and forbidden("rclpy.node")
    assert not forbidden("numpy") and not forbidden("stgat_hrl_ros.core.types") and not forbidden("gymnasium")


def test_core_is_where_the_test_looks():
    mods = core_modules()
    assert len(mods) >= 10 and all(module_name(p).startswith(f"{PKG}.core") for p in mods)


def test_core_imports_no_outer_layer_and_nothing_of_ros():
    bad = violations(core_modules())
    assert not bad, ("core/ must stay ROS-free and below sim/ros/cli/training/drivers/evaluation/policies:\n"
                     + "\n".join(bad))
