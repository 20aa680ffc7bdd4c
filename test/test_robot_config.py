"""Robot configuration loading: names, files, and one-line errors for bad input."""

from __future__ import annotations

import pytest

from certgrasp_ros.errors import InputError
from certgrasp_ros.paths import config_path
from certgrasp_ros.robot.config import example_robot_data_dirs, load_robot_config, resolve_urdf
from certgrasp_ros.robot.model import RobotModel


def test_yumi_config_values():
    cfg = load_robot_config("yumi")
    assert cfg.base_frame == "yumi_base_link" and cfg.stream_rate_hz == 250
    assert [a.name for a in cfg.arms] == ["right", "left"]
    assert cfg.arm("right").joints[2] == "yumi_joint_7_r"  # kinematic order 1, 2, 7, 3, ...
    assert 0 < cfg.velocity_scale <= 1
    assert load_robot_config(config_path("yumi.yaml")) == cfg  # by path too


def test_grasp_frame_is_on_the_table_in_front(tmp_path):
    cfg = load_robot_config("yumi")
    assert 0.3 <= cfg.grasp_xyz[0] <= 0.5 and cfg.grasp_xyz[1] == 0.0
    assert cfg.grasp_xyz[2] > cfg.table_z  # finger ends above the table


def test_example_robot_data_is_found():
    assert example_robot_data_dirs(), "example-robot-data (requirements.txt) not installed?"
    assert resolve_urdf("example-robot-data://baxter_description/urdf/baxter.urdf").is_file()
    with pytest.raises(InputError, match="not found"):
        resolve_urdf("example-robot-data://nope/nope.urdf")


def test_unknown_robot_is_one_line_input_error():
    with pytest.raises(InputError, match="unknown robot 'r2d2'"):
        load_robot_config("r2d2")


@pytest.mark.parametrize(
    "edit, message",
    [
        (("robot: yumi", "robot_name: yumi"), "missing key 'robot'"),
        (
            ("seed: [1.44, -1.46, -1.42, 0.44, -2.45, 1.33, -2.21]", "seed: [1.44]"),
            "seed must have 7 numbers",
        ),
        (("planner_fingers: [2, 3]", "planner_fingers: [1, 3]"), "planner_fingers"),
        (("velocity_scale: 0.25", "velocity_scale: 2.5"), "velocity_scale"),
        (("urdf: yumi.urdf", "urdf: missing.urdf"), "URDF 'missing.urdf' not found"),
    ],
)
def test_bad_config_files(tmp_path, edit, message):
    text = config_path("yumi.yaml").read_text()
    assert edit[0] in text
    path = tmp_path / "bad.yaml"
    path.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(InputError, match=message):
        load_robot_config(path)


def test_frames_must_exist(tmp_path):
    text = (
        config_path("yumi.yaml")
        .read_text()
        .replace("gripper_frame: gripper_r_base", "gripper_frame: gripper_x_base")
    )
    path = tmp_path / "frames.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match="frame 'gripper_x_base' is not in yumi.urdf"):
        RobotModel(path)


def test_not_yaml(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("robot: [unclosed\n")
    with pytest.raises(InputError, match="not valid YAML"):
        load_robot_config(path)
