"""Reach regions: the convex inner fit, the shipped cache, caching, planner constraint data."""

from __future__ import annotations

import numpy as np
import pytest

from certgrasp_ros.paths import config_path
from certgrasp_ros.robot import reach as reach_mod
from certgrasp_ros.robot.config import load_robot_config
from certgrasp_ros.robot.ik import arm_seeds, solve_arm_ik_seeds
from certgrasp_ros.robot.model import RobotModel
from certgrasp_ros.robot.planning_constraints import (
    CLEARANCE_MARGIN,
    gripper_constraint_data,
    gripper_constraints,
)
from certgrasp_ros.robot.reach import convex_inner_polygon, reach_regions


def _grid_inside(poly, xs, ys):
    gx, gy = np.meshgrid(xs, ys)
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    return reach_mod._inside(poly, pts, 1e-9).reshape(gx.shape)


def test_inner_polygon_of_an_l_shape_is_convex_and_inside():
    xs = ys = np.linspace(0.0, 1.0, 21)
    gx, gy = np.meshgrid(xs, ys)
    mask = (gx <= 0.4) | (gy <= 0.4)
    poly = convex_inner_polygon(xs, ys, mask)
    inside = _grid_inside(poly, xs, ys)
    assert np.all(mask[inside])  # every grid point of the region is reachable
    x, y = poly[:, 0], poly[:, 1]
    area = 0.5 * abs(x @ np.roll(y, -1) - y @ np.roll(x, -1))
    assert area >= 0.4  # at least one full arm of the L (0.4 x 1.0)
    e1 = np.roll(poly, -1, 0) - poly
    e2 = np.roll(poly, -2, 0) - np.roll(poly, -1, 0)
    cross = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    assert np.all(cross >= -1e-12)  # convex, counter-clockwise


def test_inner_polygon_avoids_a_hole():
    xs = ys = np.linspace(-1.0, 1.0, 41)
    gx, gy = np.meshgrid(xs, ys)
    mask = ~((np.abs(gx - 0.2) < 0.15) & (np.abs(gy) < 0.15))
    poly = convex_inner_polygon(xs, ys, mask)
    assert np.all(mask[_grid_inside(poly, xs, ys)])
    assert not reach_mod._inside(poly, np.array([[0.2, 0.0]]), 0.0)[0]


def test_shipped_regions_match_the_shipped_configuration():
    """Nothing heavy at plan time: config/reach_yumi.json matches URDF + config/yumi.yaml.
    (If this fails after editing either, run `certgrasp reach --robot yumi --recompute` and
    copy the cache file to config/.)"""
    for robot in ("yumi", "baxter"):
        cfg = load_robot_config(robot)
        assert config_path(cfg.reach.cache).is_file()
        regions = reach_regions(cfg, compute=False)
        assert set(regions) == {"right", "left"}
        for region in regions.values():
            assert region.area > 0.05


def test_yumi_regions_are_sound_at_random_interior_points():
    cfg = load_robot_config("yumi")
    robot = RobotModel(cfg)
    regions = reach_regions(cfg, compute=False)
    rng = np.random.default_rng(3)
    for name, region in regions.items():
        arm = robot.arms[name]
        lo, hi = region.vertices.min(axis=0), region.vertices.max(axis=0)
        tested = 0
        while tested < 4:
            p = rng.uniform(lo, hi)
            if not region.contains(p):
                continue
            tested += 1
            for yaw in cfg.yaw_candidates:
                res = solve_arm_ik_seeds(
                    robot,
                    arm,
                    robot.tool_target(p, yaw, 0.0),
                    arm_seeds(robot, arm, robot.seed_configuration(), yaw),
                )
                assert res.converged, f"{name} at {p}, yaw {yaw}: {res.message}"
    right, left = regions["right"], regions["left"]
    assert right.contains([0.0, -0.09]) and left.contains([0.0, 0.09])
    assert not right.contains([0.0, 0.2]) and not left.contains([0.0, -0.2])


def test_compute_then_cache(tmp_path, monkeypatch):
    """A coarse configuration is sampled once, written under ~/.cache/certgrasp_ros/ and read
    back without sampling again."""
    text = config_path("yumi.yaml").read_text()
    text = text.replace(
        "reach: {x: [-0.28, 0.34], y: [-0.50, 0.50], step: 0.02, validation_samples: 200,",
        "reach: {x: [-0.1, 0.1], y: [-0.2, 0.2], step: 0.1, validation_samples: 3,",
    )
    text = text.replace("cache: reach_yumi.json", "cache: reach_coarse_test.json")
    assert "reach_coarse_test" in text and "step: 0.1," in text
    path = tmp_path / "coarse.yaml"
    path.write_text(text)
    monkeypatch.setenv("HOME", str(tmp_path))
    cfg = load_robot_config(path)
    first = reach_regions(cfg)
    cached = list((tmp_path / ".cache" / "certgrasp_ros").glob("reach_yumi_*.json"))
    assert len(cached) == 1
    for region in first.values():
        inside = _grid_inside(region.vertices, region.grid_x, region.grid_y)
        assert np.all(region.reachable[inside])

    def no_sampling(*args, **kwargs):
        raise AssertionError("sampled again despite the cache")

    monkeypatch.setattr(reach_mod, "compute_reach_regions", no_sampling)
    again = reach_regions(cfg)
    for name in first:
        np.testing.assert_allclose(again[name].A, first[name].A)


def test_gripper_constraint_data():
    cfg = load_robot_config("yumi")
    data = gripper_constraint_data(cfg, compute=False)
    # the planner keeps a margin beyond the trajectory check's clearance
    assert data["hand_clearance"] == pytest.approx(cfg.hand_clearance + CLEARANCE_MARGIN)
    footprint = np.asarray(data["grippers"][0]["footprint"])
    assert all(np.array_equal(np.asarray(g["footprint"]), footprint) for g in data["grippers"])
    # the gripper body's collision hull seen from above: about 90 mm along the jaws, 78 across
    assert np.ptp(footprint[:, 0]) == pytest.approx(0.090, abs=0.002)
    assert np.ptp(footprint[:, 1]) == pytest.approx(0.078, abs=0.002)
    # the left hand is kept on the left of the right one (directions in the goal frame)
    assert all(np.sin(a) > 0.5 for a in data["directions"])
    by_name = {g["name"]: g for g in data["grippers"]}
    assert by_name["right"]["fingers"] == (0, 1) and by_name["left"]["fingers"] == (2, 3)
    for g in data["grippers"]:
        assert g["opening"] == pytest.approx((0.009, 0.057))
        assert g["yaw_candidates"] == cfg.yaw_candidates
        assert g["reach_A"].shape == (len(g["reach_b"]), 2)
        np.testing.assert_allclose(np.linalg.norm(g["reach_A"], axis=1), 1.0)


def test_constraints_move_into_the_goal_frame():
    """A grasp-frame centre c satisfies the grasp-frame region iff its goal-frame coordinates
    R^T (c - t) satisfy the region handed to the planner for goal (t, yaw)."""
    cfg = load_robot_config("yumi")
    goal = (0.05, -0.03, 0.7)
    plain = gripper_constraint_data(cfg, compute=False)
    moved = gripper_constraint_data(cfg, goal=goal, compute=False)
    c, s = np.cos(goal[2]), np.sin(goal[2])
    rot = np.array([[c, -s], [s, c]])
    rng = np.random.default_rng(0)
    for g0, g1 in zip(plain["grippers"], moved["grippers"], strict=True):
        for centre in rng.uniform([-0.3, -0.5], [0.3, 0.5], size=(200, 2)):
            local = rot.T @ (centre - np.array(goal[:2]))
            inside0 = np.all(g0["reach_A"] @ centre <= g0["reach_b"])
            inside1 = np.all(g1["reach_A"] @ local <= g1["reach_b"])
            assert inside0 == inside1
        for psi0, psi1 in zip(g0["yaw_candidates"], g1["yaw_candidates"], strict=True):
            assert np.isclose(np.exp(1j * (psi0 - goal[2])), np.exp(1j * psi1))


def test_gripper_constraints_dataclasses():
    module = pytest.importorskip("certgrasp_ros.planner.gripper_constraints")
    gc = gripper_constraints("yumi", compute=False)
    assert isinstance(gc, module.GripperConstraints)
    assert [g.fingers for g in gc.grippers] == [(0, 1), (2, 3)]
    assert gc.hand_clearance == pytest.approx(0.005 + CLEARANCE_MARGIN)
    assert all(g.yaw_half_width == pytest.approx(np.pi / 8) for g in gc.grippers)
    assert all(len(g.footprint) >= 8 for g in gc.grippers)
