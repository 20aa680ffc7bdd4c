"""Perception core without ROS: camera files, detection, poses, object location."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import yaml

from certgrasp_ros.errors import InputError
from certgrasp_ros.paths import config_path
from certgrasp_ros.perception.camera_info import CameraModel, load_camera_info, save_camera_info
from certgrasp_ros.perception.detection import (
    DetectorSettings,
    TagDetector,
    TagTable,
    detect_tags,
    quaternion_from_matrix,
    tag_object_points,
)
from certgrasp_ros.perception.pose import (
    NO_TAG,
    OK,
    SEVERAL_TAGS,
    WRONG_TAG,
    grasp_frame_from_robot_config,
    invert,
    load_perception_config,
    locate_object,
    look_at,
    planar_pose,
    planar_transform,
    rotation_from_rpy,
    rpy_from_rotation,
    transform,
)
from certgrasp_ros.perception.synthetic_camera import PlacedTag, object_tag, render_tags


@pytest.fixture(scope="module")
def camera() -> CameraModel:
    return load_camera_info(config_path("camera_d415.yaml"))


@pytest.fixture(scope="module")
def config():
    return load_perception_config()


@pytest.fixture(scope="module")
def frame_T(camera, config):
    """One rendered frame: object T at (10 mm, -20 mm, 20°)."""
    spec = config.objects["T"]
    tag = object_tag(
        0, 0.04, config.base_T_grasp, (0.010, -0.020, math.radians(20)), spec.object_T_tag
    )
    return render_tags(camera, config.base_T_camera, [tag], rng=1)


# --- camera files ---------------------------------------------------------------------


def test_camera_file_round_trip(tmp_path, camera):
    path = tmp_path / "cam.yaml"
    save_camera_info(camera, path)
    doc = yaml.safe_load(path.read_text())
    assert set(doc) == {
        "image_width",
        "image_height",
        "camera_name",
        "camera_matrix",
        "distortion_model",
        "distortion_coefficients",
        "rectification_matrix",
        "projection_matrix",
    }
    again = load_camera_info(path)
    assert (again.width, again.height) == (1280, 720)
    np.testing.assert_allclose(again.K, camera.K)
    np.testing.assert_allclose(again.D, camera.D)
    np.testing.assert_allclose(again.P, camera.P)


def test_shipped_camera_is_d415_like(camera):
    assert (camera.width, camera.height) == (1280, 720)
    assert 900 < camera.K[0, 0] < 930 and 900 < camera.K[1, 1] < 930
    assert camera.distortion_model == "plumb_bob" and camera.has_distortion
    assert np.all(np.abs(camera.D) < 0.3)  # mild


@pytest.mark.parametrize(
    "mutate, words",
    [
        (lambda d: d.pop("camera_matrix"), "camera_matrix"),
        (lambda d: d["camera_matrix"].update(rows=2), "camera_matrix"),
        (lambda d: d.update(distortion_model="fisheye_unknown"), "distortion model"),
        (lambda d: d.pop("image_width"), "image_width"),
        (lambda d: d["camera_matrix"].update(data=[0.0] * 9), "focal"),
    ],
)
def test_bad_camera_file_is_one_line_error(tmp_path, camera, mutate, words):
    doc = camera.to_yaml_dict()
    mutate(doc)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(InputError, match=words):
        load_camera_info(path)


def test_missing_and_broken_camera_file(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_camera_info(tmp_path / "none.yaml")
    broken = tmp_path / "broken.yaml"
    broken.write_text("image_width: [1, 2\n")
    with pytest.raises(InputError, match="not valid YAML"):
        load_camera_info(broken)


def test_camera_from_message_fields(camera):
    model = CameraModel.from_message_fields(
        width=1280,
        height=720,
        k=camera.K.ravel(),
        d=camera.D,
        r=[0.0] * 9,
        p=[0.0] * 12,
    )
    np.testing.assert_allclose(model.R, np.eye(3))  # all-zero r/p mean "not given"
    np.testing.assert_allclose(model.P[:, :3], camera.K)
    with pytest.raises(InputError):
        CameraModel.from_message_fields(width=1280, height=720, k=[0.0] * 9, d=[])


# --- frames ---------------------------------------------------------------------------


def test_rpy_round_trip_and_urdf_convention():
    rng = np.random.default_rng(0)
    for _ in range(20):
        rpy = rng.uniform([-3, -1.5, -3], [3, 1.5, 3])
        np.testing.assert_allclose(rpy_from_rotation(rotation_from_rpy(rpy)), rpy, atol=1e-9)
    # yaw of +90°: x axis goes to +y
    np.testing.assert_allclose(
        rotation_from_rpy([0, 0, math.pi / 2]) @ [1, 0, 0], [0, 1, 0], atol=1e-12
    )


def test_look_at_points_optical_axis_at_target():
    T = look_at([0.6, 0.0, 0.6], [0.4, 0.0, 0.0], up=(1, 0, 0))
    z = T[:3, 2]
    target_dir = np.array([-0.2, 0.0, -0.6]) / np.linalg.norm([-0.2, 0.0, -0.6])
    np.testing.assert_allclose(z, target_dir, atol=1e-12)
    assert T[:3, 1] @ [1, 0, 0] < 0  # image down points towards the robot (-x)
    np.testing.assert_allclose(np.linalg.det(T[:3, :3]), 1.0)


def test_quaternion_matches_rotation():
    rng = np.random.default_rng(1)
    for _ in range(20):
        R = rotation_from_rpy(rng.uniform(-3, 3, 3))
        x, y, z, w = quaternion_from_matrix(R)
        Rq = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
            ]
        )
        np.testing.assert_allclose(Rq, R, atol=1e-12)


def test_planar_pose_of_a_tilted_object_keeps_heading():
    T = transform([0.1, 0.2, 0.0], [0.05, -0.03, 0.7])
    x, y, th = planar_pose(T)
    assert (x, y) == pytest.approx((0.1, 0.2))
    assert th == pytest.approx(0.7, abs=2e-3)


# --- detection ------------------------------------------------------------------------


def test_detected_corners_and_pose_match_truth(camera, config, frame_T):
    tags = detect_tags(frame_T.image, camera, config.tags)
    assert [t.id for t in tags] == [0]
    tag = tags[0]
    # own corner order TL, TR, BR, BL = projections of (-L/2, L/2), (L/2, L/2), ...
    np.testing.assert_allclose(tag.corners, frame_T.corners_px[0], atol=0.1)
    truth = frame_T.camera_T_tags[0]
    assert np.linalg.norm(tag.translation - truth[:3, 3]) < 1e-3
    angle = math.acos(min(1.0, (np.trace(tag.rotation.T @ truth[:3, :3]) - 1) / 2))
    assert math.degrees(angle) < 0.5
    assert tag.reprojection_error_px < 0.2
    assert 50 < tag.size_px < 70  # 4 cm at ~0.6 m, fx ≈ 915
    assert tag.frame == "T_tag" and tag.configured
    d = tag.to_dict()
    assert set(d) >= {"id", "corners", "position", "quaternion", "reprojection_error_px"}
    assert np.array(d["corners"]).shape == (4, 2) and len(d["quaternion"]) == 4


def test_tag_frame_axes_follow_convention(camera, config, frame_T):
    """x right, y up, z out of the face: for a tag on the table z points up (to the camera)."""
    tag = detect_tags(frame_T.image, camera, config.tags)[0]
    base_R_tag = config.base_T_camera[:3, :3] @ tag.rotation
    assert base_R_tag[:, 2] @ [0, 0, 1] > 0.999
    # the object's x axis at +20° in the grasp frame is the tag's x axis
    heading = math.atan2(base_R_tag[1, 0], base_R_tag[0, 0])
    assert math.degrees(heading) == pytest.approx(20.0, abs=0.3)


def test_refinement_beats_none(camera, config, frame_T):
    errs = {}
    for refine in ("edge", "none"):
        det = TagDetector(DetectorSettings(refine=refine))
        tag = detect_tags(frame_T.image, camera, config.tags, detector=det)[0]
        errs[refine] = np.abs(tag.corners - frame_T.corners_px[0]).max()
    assert errs["edge"] < 0.1 < errs["none"]


def test_tag_size_scales_distance(camera, config, frame_T):
    small = dataclasses.replace(config.tags, sizes={0: 0.02})
    t_true = detect_tags(frame_T.image, camera, config.tags)[0].translation
    t_half = detect_tags(frame_T.image, camera, small)[0].translation
    np.testing.assert_allclose(t_half, t_true / 2, rtol=1e-6)


def test_rectified_images_use_projection_matrix(config):
    """A rectified image follows P: using K and D on it gives a wrong pose (the old bug)."""
    K = np.array([[915.0, 0, 640], [0, 915.0, 360], [0, 0, 1]])
    P = np.array([[880.0, 0, 632, 0], [0, 880.0, 366, 0], [0, 0, 1, 0]])
    raw = CameraModel(1280, 720, K, [0.08, -0.2, 0.0, 0.0, 0.1], P=P)
    rectified_pinhole = CameraModel(1280, 720, P[:, :3], np.zeros(5))
    camera_T_tag = transform([0.03, -0.02, 0.62], [math.pi, 0, 0.3])
    tag = PlacedTag(3, 0.04, config.base_T_camera @ camera_T_tag)
    frame = render_tags(rectified_pinhole, config.base_T_camera, [tag], rng=2)
    table = TagTable.from_lists(default_size=0.04, ids=[3])
    good = detect_tags(frame.image, raw, table, rectified=True)[0]
    bad = detect_tags(frame.image, raw, table, rectified=False)[0]
    truth = frame.camera_T_tags[3][:3, 3]
    assert np.linalg.norm(good.translation - truth) < 1e-3
    assert np.linalg.norm(bad.translation - truth) > 10e-3


def test_image_size_must_match_camera(camera, config):
    with pytest.raises(InputError, match="640x480"):
        detect_tags(np.zeros((480, 640), np.uint8), camera, config.tags)


def test_tag_lists_must_be_parallel():
    with pytest.raises(InputError, match="tag.sizes"):
        TagTable.from_lists(default_size=0.04, ids=[0, 1], sizes=[0.04])
    with pytest.raises(InputError, match="tag.frames"):
        TagTable.from_lists(default_size=0.04, ids=[0, 1], frames=["a"])
    with pytest.raises(InputError, match="duplicates"):
        TagTable.from_lists(default_size=0.04, ids=[1, 1])
    table = TagTable.from_lists(default_size=0.05, ids=[4])
    assert table.frame_of(4) == "tag36h11:4" and table.size_of(9) == 0.05
    assert not table.is_configured(9)


def test_detector_settings_are_checked():
    with pytest.raises(InputError, match="family"):
        DetectorSettings(family="tag99h99")
    with pytest.raises(InputError, match="refine"):
        DetectorSettings(refine="magic")
    with pytest.raises(InputError, match="max_hamming"):
        TagDetector(DetectorSettings(max_hamming=9))
    assert DetectorSettings(family="tag36h11").family == "36h11"


def test_object_points_order():
    pts = tag_object_points(0.04)
    np.testing.assert_allclose(pts[0], [-0.02, 0.02, 0])  # top-left
    np.testing.assert_allclose(pts[2], [0.02, -0.02, 0])  # bottom-right


# --- object location ------------------------------------------------------------------


def test_object_planar_pose_matches_truth(camera, config, frame_T):
    tags = detect_tags(frame_T.image, camera, config.tags)
    loc = locate_object(tags, config, "T")
    assert loc.status == OK and loc.found
    x, y, th = loc.planar
    assert abs(x - 0.010) < 1e-3 and abs(y + 0.020) < 1e-3
    assert abs(math.degrees(th) - 20.0) < 0.3
    assert abs(loc.height_m) < 2e-3 and math.degrees(loc.tilt_rad) < 0.5
    assert loc.tag_size_px > 50 and loc.reprojection_error_px < 0.2
    # without a name: the object whose tag is in view
    assert locate_object(tags, config).object_name == "T"


def test_no_tag(camera, config):
    frame = render_tags(camera, config.base_T_camera, [], rng=3)
    tags = detect_tags(frame.image, camera, config.tags)
    assert tags == []
    loc = locate_object(tags, config, "T")
    assert loc.status == NO_TAG and "no tag" in loc.message and loc.planar is None


def test_wrong_and_unconfigured_tags(camera, config):
    tags_in_view = [
        object_tag(5, 0.04, config.base_T_grasp, (0.0, 0.05, 0.0), np.eye(4)),
        object_tag(20, 0.04, config.base_T_grasp, (0.0, -0.06, 0.0), np.eye(4)),
    ]
    frame = render_tags(camera, config.base_T_camera, tags_in_view, rng=4)
    tags = detect_tags(frame.image, camera, config.tags)
    assert [(t.id, t.configured) for t in tags] == [(5, True), (20, False)]
    loc = locate_object(tags, config, "T")
    assert loc.status == WRONG_TAG
    assert "20 (not configured)" in loc.message and "T_tag" in loc.message


def test_several_candidate_tags(camera, config):
    twins = [
        object_tag(0, 0.04, config.base_T_grasp, (0.0, 0.05, 0.0), np.eye(4)),
        object_tag(0, 0.04, config.base_T_grasp, (0.0, -0.06, 0.0), np.eye(4)),
        object_tag(1, 0.04, config.base_T_grasp, (0.06, 0.0, 0.0), np.eye(4)),
    ]
    frame = render_tags(camera, config.base_T_camera, twins, rng=5)
    tags = detect_tags(frame.image, camera, config.tags)
    loc = locate_object(tags, config, "T")
    assert loc.status == SEVERAL_TAGS and "2 times" in loc.message
    anon = locate_object(tags, config)  # tags of T and rpg01 in view, no name given
    assert anon.status == SEVERAL_TAGS and "T, rpg01" in anon.message


def test_grasp_frame_prefers_robot_config(tmp_path):
    robot = tmp_path / "yumi.yaml"
    robot.write_text(
        yaml.safe_dump({"grasp_frame": {"xyz": [0.35, 0.01, 0.02], "rpy": [0.0, 0.0, 0.1]}})
    )
    cfg = load_perception_config(robot_config=robot)
    np.testing.assert_allclose(cfg.base_T_grasp, transform([0.35, 0.01, 0.02], [0, 0, 0.1]))
    assert cfg.grasp_frame_source == str(robot)
    robot.write_text(yaml.safe_dump({"robot": "yumi"}))  # no grasp_frame: use apriltag.yaml
    assert grasp_frame_from_robot_config(robot) is None
    cfg = load_perception_config(robot_config=robot)
    assert cfg.grasp_frame_source.endswith("apriltag.yaml")


def test_config_errors(tmp_path):
    doc = yaml.safe_load(config_path("apriltag.yaml").read_text())
    doc["tag"]["sizes"] = doc["tag"]["sizes"][:-1]
    bad = tmp_path / "apriltag.yaml"
    bad.write_text(yaml.safe_dump(doc))
    with pytest.raises(InputError, match="tag.sizes"):
        load_perception_config(bad)
    cfg = load_perception_config()
    with pytest.raises(InputError, match="no tag"):
        cfg.object_tag("banana")


def test_transform_helpers():
    T = transform([0.1, -0.2, 0.3], [0.3, -0.2, 1.0])
    np.testing.assert_allclose(invert(T) @ T, np.eye(4), atol=1e-12)
    np.testing.assert_allclose(planar_pose(planar_transform(0.1, 0.2, -0.4)), (0.1, 0.2, -0.4))


def test_render_object_frame_round_trip(config):
    from certgrasp_ros.perception.pipeline import ObjectPerception
    from certgrasp_ros.perception.q0_guidance import Q0Box
    from certgrasp_ros.perception.synthetic_camera import render_object_frame

    frame = render_object_frame("rpg03", (-0.02, 0.03, -1.0), rng=9)
    box = Q0Box.from_inner_box({"x": [-0.005, 0.005], "y": [-0.005, 0.005], "theta_deg": [-5, 5]})
    result = ObjectPerception(config, frame.camera).process(frame.image, q0=box)
    assert result.location.object_name == "rpg03" and result.location.tag_id == 3
    assert result.location.planar == pytest.approx((-0.02, 0.03, -1.0), abs=1e-3)
    assert not result.advice.inside and "towards the robot" not in result.advice.sentence
    assert "away from the robot" in result.advice.sentence
    assert result.to_dict()["q0"]["inside"] is False


def test_edge_refinement_gives_a_reason_when_a_side_is_hidden(camera, config, frame_T):
    from certgrasp_ros.perception.detection import to_gray
    from certgrasp_ros.perception.tag_edges import refine_tag_corners

    gray = to_gray(frame_T.image).copy()
    white = TagDetector().white_cells(0)
    truth = frame_T.corners_px[0]
    start = truth + 0.3
    a, b = truth[0], truth[1]  # hide the top side (TL-TR) under a grey strip
    lo = np.floor(np.minimum(a, b)).astype(int) - 6
    hi = np.ceil(np.maximum(a, b)).astype(int) + 6
    gray[lo[1] : hi[1], lo[0] : hi[0]] = 120
    hidden = refine_tag_corners(gray, start, white, camera=camera)
    assert not hidden.ok and "side 1 of 4" in hidden.reason
    np.testing.assert_array_equal(hidden.corners, start)
    clean = refine_tag_corners(to_gray(frame_T.image), start, white, camera=camera)
    assert clean.ok and np.abs(clean.corners - truth).max() < 0.05


def test_edges_are_found_in_linear_light(camera, config, frame_T):
    """Gamma-encoded images: a mid-level crossing in encoded values is off by ~0.4 px
    (the black square looks smaller, the tag farther); decoding with the right gamma,
    given or estimated from the border width, removes that."""
    from certgrasp_ros.perception.detection import to_gray
    from certgrasp_ros.perception.tag_edges import refine_tag_corners

    gray = to_gray(frame_T.image)
    white = TagDetector().white_cells(0)
    truth = frame_T.corners_px[0]
    right = refine_tag_corners(gray, truth + 0.2, white, camera=camera, gamma=2.2)
    wrong = refine_tag_corners(gray, truth + 0.2, white, camera=camera, gamma=1.0)
    found = refine_tag_corners(gray, truth + 0.2, white, camera=camera)
    assert np.abs(right.corners - truth).max() < 0.05
    assert np.abs(wrong.corners - truth).max() > 0.15
    assert np.abs(found.corners - truth).max() < 0.05
    assert found.gamma_estimated and found.gamma == pytest.approx(2.2, abs=0.1)
    assert not right.gamma_estimated and right.gamma == 2.2
    with pytest.raises(InputError, match="gamma"):
        DetectorSettings(gamma=0.0)
