"""`certgrasp detect`: the offline command, its JSON, and its one-line errors."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from certgrasp_ros.cli.main import main

IMAGES = Path(__file__).parent / "data" / "images"
PLANS = Path(__file__).parent / "data" / "plans"
IMAGE = IMAGES / "tag36h11_0_T.jpg"
TRUTH = json.loads(IMAGE.with_suffix(".json").read_text())


def run(capsys, *argv) -> tuple[int, str, str]:
    # the grasp frame the shipped image was rendered with, whatever config/yumi.yaml says now
    code = main(["detect", *map(str, argv), "--robot-config", "none"])
    out, err = capsys.readouterr()
    return code, out, err


def test_text_output(capsys):
    code, out, _ = run(capsys, IMAGE)
    assert code == 0
    lines = out.splitlines()
    assert lines[0].startswith("tag 0 (T_tag): position [")
    m = re.match(
        r"object T: x ([+-][\d.]+) mm, y ([+-][\d.]+) mm, θ ([+-][\d.]+)° in the grasp "
        r"frame \(height [+-][\d.]+ mm, tilt [\d.]+°\)$",
        lines[1],
    )
    assert m, lines[1]
    x, y, th = (float(v) for v in m.groups())
    assert (x, y, th) == pytest.approx((12.0, -18.0, 25.0), abs=0.3)


def test_json_output_matches_truth(capsys):
    code, out, _ = run(capsys, IMAGE, "--json", "--object", "T")
    assert code == 0
    doc = json.loads(out)
    (tag,) = doc["tags"]
    assert set(tag) >= {"id", "corners", "position", "quaternion", "reprojection_error_px"}
    truth = TRUTH["tags"][0]
    np.testing.assert_allclose(tag["corners"], truth["corners_px"], atol=0.15)  # JPEG
    camera_T_tag = np.array(truth["camera_T_tag"])
    assert np.linalg.norm(np.subtract(tag["position"], camera_T_tag[:3, 3])) < 1e-3
    assert np.linalg.norm(tag["quaternion"]) == pytest.approx(1.0)
    obj = doc["object"]
    x, y, th = truth["planar"]
    assert math.hypot(obj["x"] - x, obj["y"] - y) < 1e-3
    assert abs(obj["theta"] - th) < math.radians(0.3)
    assert doc["q0"] is None
    # the image is gamma-encoded (2.2) and no gamma is configured: the detector finds it
    assert doc["gamma_estimated"] is True and tag["gamma_estimated"] is True
    assert doc["gamma"] == pytest.approx(2.2, abs=0.15) and obj["gamma"] == doc["gamma"]
    assert doc["rejected_tags"] == []


def test_gamma_flag_overrides_the_estimate(capsys):
    code, out, _ = run(capsys, IMAGE, "--json", "--gamma", "1.0")
    doc = json.loads(out)
    assert code == 0 and doc["gamma"] == 1.0 and doc["gamma_estimated"] is False
    code, out, _ = run(capsys, IMAGE)
    m = re.search(r", gamma (\d\.\d\d) \(estimated\)$", out.splitlines()[0])
    assert m and float(m.group(1)) == pytest.approx(2.2, abs=0.15), out
    code, _, err = run(capsys, IMAGE, "--gamma", "9")
    assert code == 2 and "gamma must be in [0.2, 5]" in err and "Traceback" not in err


def test_tag_size_flag_scales_distance(capsys):
    _, out, _ = run(capsys, IMAGE, "--json")
    _, out_half, _ = run(capsys, IMAGE, "--json", "--tag-size", "0.02")
    z = json.loads(out)["tags"][0]["position"][2]
    z_half = json.loads(out_half)["tags"][0]["position"][2]
    assert z_half == pytest.approx(z / 2, rel=1e-6)


@pytest.mark.slow
def test_plan_gives_q0_advice(capsys, tmp_path):
    from certgrasp_ros.verifier import verify_plan

    plan = json.loads((PLANS / "t_grasp.json").read_text())
    box = verify_plan(plan["object"]["pieces"], plan["finger_radius"], plan["waypoints"]).to_dict()[
        "q0"
    ]["inner_box"]
    # a stored certificate is not used: the verifier's Q0 is, whatever the file says
    plan["certificate"] = {
        "certified": True,
        "q0": {"inner_box": {"x": [-0.1, 0.1], "y": [-0.1, 0.1], "theta_deg": [-40, 40]}},
    }
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(plan))
    code, out, _ = run(capsys, IMAGE, "--plan", path)
    assert code == 0
    # object at (12, -18) mm, 25°: back 2 mm (1°) inside the verifier's box
    m = re.fullmatch(
        r"Outside Q0\. Move the object ([\d.]+) mm towards the robot and ([\d.]+) mm to the "
        r"robot's left, then rotate it ([\d.]+)° clockwise \(seen from above\) about its "
        r"origin\.",
        out.splitlines()[-1],
    )
    assert m, out
    expected = (
        12 - (1e3 * box["x"][1] - 2),
        (1e3 * box["y"][0] + 2) + 18,
        25 - (box["theta_deg"][1] - 1),
    )
    assert tuple(float(v) for v in m.groups()) == pytest.approx(expected, abs=0.5)
    _, out, _ = run(capsys, IMAGE, "--plan", path, "--json")
    assert json.loads(out)["q0"]["inside"] is False
    plan["waypoints"] = [[[x + 0.5, y] for x, y in step] for step in plan["waypoints"]]
    path.write_text(json.dumps(plan))
    code, out, err = run(capsys, IMAGE, "--plan", path)
    assert code == 1 and "not certified by the verifier" in err and "Q0" not in out


def test_no_tag_exits_1(capsys, tmp_path):
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((720, 1280), 128, np.uint8))
    code, out, _ = run(capsys, blank, "--object", "T")
    assert code == 1
    assert "no tags detected" in out and "not found: no tag seen" in out


@pytest.mark.parametrize(
    "argv, words",
    [
        (["/nonexistent/image.png"], "image not found: /nonexistent/image.png"),
        ([IMAGE, "--camera", "/nonexistent/cam.yaml"], "camera file not found"),
        ([IMAGE, "--tag-size", "-1"], "--tag-size must be positive"),
        ([IMAGE, "--object", "banana"], "object 'banana' has no tag"),
    ],
)
def test_bad_input_is_one_line_exit_2(capsys, argv, words):
    code, _, err = run(capsys, *argv)
    assert code == 2
    assert words in err and len(err.strip().splitlines()) == 1


def test_not_an_image_and_bad_camera_file(capsys, tmp_path):
    junk = tmp_path / "junk.png"
    junk.write_text("not a png")
    code, _, err = run(capsys, junk)
    assert code == 2 and "cannot read image" in err
    cam = tmp_path / "cam.yaml"
    cam.write_text("image_width: 1280\n")
    code, _, err = run(capsys, IMAGE, "--camera", cam)
    assert code == 2 and "image_height" in err and len(err.strip().splitlines()) == 1


def test_real_command_line():
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "certgrasp_ros.cli.main",
            "detect",
            str(IMAGE),
            "--json",
            "--robot-config",
            "none",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["object"]["name"] == "T"


def test_grasp_frame_from_robot_config(capsys, tmp_path):
    robot = tmp_path / "robot.yaml"
    robot.write_text("grasp_frame: {xyz: [0.41, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}\n")
    _, out, _ = run(capsys, IMAGE, "--json")
    code = main(["detect", str(IMAGE), "--json", "--robot-config", str(robot)])
    shifted = json.loads(capsys.readouterr().out)["object"]
    assert code == 0
    assert shifted["x"] == pytest.approx(json.loads(out)["object"]["x"] - 0.01, abs=1e-9)
    assert main(["detect", str(IMAGE), "--robot-config", str(tmp_path / "no.yaml")]) == 2
    assert "robot config not found" in capsys.readouterr().err
