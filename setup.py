"""ament_python package: `colcon build` with a full ROS, or `pip install .` into a venv."""

from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "certgrasp_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*")),
        (f"share/{PACKAGE}/urdf", glob("urdf/*")),
        # The recordings the demo plays (mock hardware playback, camera frames).
        *[
            (f"share/{PACKAGE}/bags/{Path(bag).name}", glob(f"{bag}/*"))
            for bag in sorted(glob("test/data/bags/*"))
            if Path(bag).is_dir()
        ],
    ],
    install_requires=["setuptools"],
    # `certgrasp batch --ray`: the same jobs as Ray tasks on a cluster (same pin as
    # requirements.txt)
    extras_require={"ray": ["ray==2.60.0"]},
    zip_safe=True,
    maintainer="certgrasp_ros maintainers",
    maintainer_email="maintainers@certgrasp.invalid",
    description="Certified grasp planning and open-loop execution for a dual-arm ABB YuMi.",
    license="BSD-3-Clause",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "certgrasp = certgrasp_ros.cli.main:main",
            "planner = certgrasp_ros.nodes.planner_node:main",
            "executor = certgrasp_ros.nodes.executor_node:main",
            "mock_hardware = certgrasp_ros.nodes.mock_hardware_node:main",
            "apriltag_pose = certgrasp_ros.nodes.apriltag_pose_node:main",
        ],
    },
)
