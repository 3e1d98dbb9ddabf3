"""ament_python / pip package for the GAT-HRL driving stack."""
import glob
import os
import runpy

from setuptools import find_packages, setup

# the node list is config.py's (read without importing the package: nothing is installed yet)
_CONFIG = runpy.run_path(os.path.join(os.path.dirname(os.path.abspath(__file__)), "stgat_hrl_ros", "config.py"))
PACKAGE = _CONFIG["PACKAGE"]
NODES = _CONFIG["NODES"]


def _files(pattern: str) -> list:
    return sorted(p for p in glob.glob(pattern) if os.path.isfile(p))


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["tests", "tests.*"]),
    package_data={PACKAGE: ["weights/*.pt", "weights/*.json"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/params", _files("params/*.yaml")),
        (f"share/{PACKAGE}/msg_schemas", _files("msg_schemas/*.yaml")),
        (f"share/{PACKAGE}/launch", _files("launch/*.launch.py")),
        (f"share/{PACKAGE}/rviz", _files("rviz/*.rviz")),
        (f"share/{PACKAGE}/foxglove", _files("foxglove/*.json")),
    ],
    python_requires=">=3.10",
    install_requires=[
        "numpy>=1.24",
        "torch>=2.2,<3",  # README/.ci install torch==2.13.0 (CPU build) first
        "gymnasium>=1.0",
        "highway-env>=1.10,<1.13",
        "opencv-python-headless>=4.8",
        "tqdm>=4.60",
        "pyyaml>=6",
        "matplotlib>=3.7",
    ],
    extras_require={
        # real rclpy + common_interfaces from PyPI (no ROS install needed)
        "ros": ["ros-jazzy-rclpy[fastrtps]", "ros-jazzy-common-interfaces"],
        # Ray for scale-out (evaluate --backend ray, training rollouts); local by default
        "scale": ["ray>=2.40"],
        # rosbag2 (MCAP) recording and replay without rosbag2 (stgat-hrl record / bag, stgat-hrl-launch --record)
        "bags": ["rosbags>=0.10", "mcap>=1.1"],
        # TensorBoard event files beside the training CSV logs (stgat-hrl train; without it: CSV + PNG only)
        "train": ["tensorboard>=2.14"],
        "test": ["pytest>=7", "colcon-common-extensions", "ray>=2.40", "rosbags>=0.10", "mcap>=1.1",
                 "tensorboard>=2.14"],
        "bench": ["stable-baselines3>=2.3"],
    },
    zip_safe=False,
    maintainer="stgat_hrl_ros developers",
    maintainer_email="dev@stgat-hrl.invalid",
    description="ST-GAT + hierarchical SAC/WCSAC driving stack as ROS 2 nodes on highway-env",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "stgat-hrl = stgat_hrl_ros.cli.main:main",
            "stgat-hrl-launch = stgat_hrl_ros.ros.launcher:main",
        ]
        + [f"{n} = {PACKAGE}.ros.nodes.{n}:main" for n in NODES],
    },
)
