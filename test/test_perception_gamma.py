"""Tag poses without knowing the camera's gamma, and clean refusals for occluded tags.

Frames are rendered physically (blur and sensor noise in linear light, then the camera's
encoding); the detector is given no gamma and must find it from the tag's black border.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from certgrasp_ros.perception.detection import DetectorSettings, TagDetector, to_gray
from certgrasp_ros.perception.pipeline import ObjectPerception
from certgrasp_ros.perception.pose import (
    NO_TAG,
    TAG_NOT_LOCATED,
    load_perception_config,
    look_at,
    planar_transform,
)
from certgrasp_ros.perception.q0_guidance import Q0Box
from certgrasp_ros.perception.synthetic_camera import RenderSettings, object_tag, render_tags

PLANAR = (0.012, -0.018, math.radians(35.0))
BOX = Q0Box.from_inner_box({"x": [-0.02, 0.02], "y": [-0.03, 0.03], "theta_deg": [-50, 50]})


@pytest.fixture(scope="module")
def config():
    return load_perception_config(robot_config="none")


@pytest.fixture(scope="module")
def camera():
    from certgrasp_ros.paths import config_path
    from certgrasp_ros.perception.camera_info import load_camera_info

    return load_camera_info(config_path("camera_d415.yaml"))


def _frame(config, camera, gamma: float, seed: int = 5):
    """The object's tag seen from 0.72 m, 40° off its normal (the range the detector must
    cover: 0.5-0.8 m, 15-50°), encoded with `gamma`."""
    spec = config.objects["T"]
    base_T_tag = config.base_T_grasp @ planar_transform(*PLANAR) @ spec.object_T_tag
    tilt, azimuth = math.radians(40.0), math.radians(120.0)
    eye = base_T_tag[:3, 3] + 0.72 * np.array(
        [math.sin(tilt) * math.cos(azimuth), math.sin(tilt) * math.sin(azimuth), math.cos(tilt)]
    )
    settings = RenderSettings(gamma=gamma, blur_sigma_px=0.8, noise_sigma=2.0, noise_space="linear")
    tag = object_tag(0, 0.04, config.base_T_grasp, PLANAR, spec.object_T_tag)
    config.base_T_camera = look_at(eye, base_T_tag[:3, 3])
    return render_tags(camera, config.base_T_camera, [tag], settings=settings, rng=seed)


@pytest.mark.parametrize("gamma", [1.0, 1.8, 2.2, 2.6])
def test_pose_within_a_millimetre_at_any_gamma_without_configuring_it(config, camera, gamma):
    frame = _frame(config, camera, gamma)
    perception = ObjectPerception(config, camera, object_name="T")
    assert perception.config.detector.gamma is None  # the shipped config leaves it open
    result = perception.process(frame.image)
    assert result.location.found, result.location.message
    (tag,) = result.tags
    truth = frame.camera_T_tags[0]
    assert np.linalg.norm(tag.translation - truth[:3, 3]) < 1e-3
    x, y, th = result.location.planar
    assert math.hypot(x - PLANAR[0], y - PLANAR[1]) < 1e-3
    assert abs(math.degrees(th - PLANAR[2])) < 0.2
    assert result.gamma_estimated and result.gamma == pytest.approx(gamma, abs=0.1)
    assert result.to_dict()["object"]["gamma"] == result.gamma


def test_a_configured_gamma_is_used_as_given(config, camera):
    """The override is honoured, and assuming 2.2 on linear data is what goes wrong."""
    frame = _frame(config, camera, 1.0)
    settings = DetectorSettings(gamma=2.2)
    perception = ObjectPerception(config, camera, object_name="T")
    perception.detector = TagDetector(settings)
    result = perception.process(frame.image)
    (tag,) = result.tags
    assert tag.gamma == 2.2 and not tag.gamma_estimated and not result.gamma_estimated
    assert np.linalg.norm(tag.translation - frame.camera_T_tags[0][:3, 3]) > 2e-3


def _cover(image: np.ndarray, polygon: np.ndarray, level: int) -> np.ndarray:
    grey = to_gray(image).copy()
    cv2.fillPoly(grey, [np.round(polygon).astype(np.int32)], level)
    return grey


def test_half_occluded_tag_gives_no_pose_and_a_reason(config, camera):
    frame = _frame(config, camera, 2.2)
    tl, tr, br, bl = frame.corners_px[0]
    # a hand over the tag's left half, white margin included
    top, bottom = tl + 0.5 * (tr - tl), bl + 0.5 * (br - bl)
    outside = 0.6
    polygon = np.array(
        [
            top + outside * (tl - bl) / 4,
            bottom + outside * (bl - tl) / 4,
            bl + outside * (bl - br) / 2 + outside * (bl - tl) / 4,
            tl + outside * (tl - tr) / 2 + outside * (tl - bl) / 4,
        ]
    )
    result = ObjectPerception(config, camera, object_name="T").process(
        _cover(frame.image, polygon, 120), q0=BOX
    )
    assert not result.location.found and result.location.planar is None
    assert result.location.status in (NO_TAG, TAG_NOT_LOCATED)
    assert result.location.message and result.advice is None
    assert result.to_dict()["object"] is None


def test_partly_covered_side_gives_no_pose_and_a_reason(config, camera):
    """Something over the middle of one side: OpenCV still decodes the tag, but the side's
    edge is not straight; no pose is better than one several millimetres off."""
    frame = _frame(config, camera, 2.2)
    tl, tr, br, bl = frame.corners_px[0]
    inward = (bl - tl) / 8.0  # one cell from the top side towards the centre
    s0, s1 = tl + 0.2 * (tr - tl), tl + 0.8 * (tr - tl)
    polygon = np.array([s0 - 1.5 * inward, s1 - 1.5 * inward, s1 + 0.3 * inward, s0 + 0.3 * inward])
    perception = ObjectPerception(config, camera, object_name="T")
    result = perception.process(_cover(frame.image, polygon, 215), q0=BOX)
    assert result.location.status == TAG_NOT_LOCATED, result.location.message
    assert "side 1 of 4 is not straight" in result.location.message
    assert result.location.planar is None and result.advice is None and not result.tags
    (rejected,) = result.to_dict()["rejected_tags"]
    assert rejected["id"] == 0 and "occluded" in rejected["reason"]
    # the same frame uncovered is located
    assert perception.process(frame.image, q0=BOX).location.found


@pytest.mark.slow
def test_gamma_benchmark_runs_and_reports_the_three_detectors(tmp_path, monkeypatch, capsys):
    """One frame at one gamma: the benchmark's plumbing (references included) works."""
    import json
    import sys
    from pathlib import Path

    bench = Path(__file__).parent.parent / "bench"
    monkeypatch.syspath_prepend(str(bench))
    import bench_apriltag_gamma

    out = tmp_path / "result.json"
    monkeypatch.setattr(
        sys,
        "argv",
        [
            "bench_apriltag_gamma.py",
            "--frames",
            "1",
            "--opencv-frames",
            "0",
            "--gammas",
            "1.0",
            "--json",
            str(out),
        ],
    )
    assert bench_apriltag_gamma.main() == 0
    report = json.loads(out.read_text())
    (row,) = report["results"]
    assert row["gamma"] == 1.0 and "opencv_apriltag" not in row
    for name in ("certgrasp", "pupil_apriltags"):
        assert row[name]["detection_rate"] == 1.0
        assert row[name]["tag_position_error_mm"]["max"] < 2.0
    assert row["certgrasp"]["gamma_found"]["median"] == pytest.approx(1.0, abs=0.1)
    assert report["machine"]["cores"] >= 1 and "certgrasp" in capsys.readouterr().out
