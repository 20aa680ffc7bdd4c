"""Known-answer tests of the MuJoCo scene and trials, then a certified and a non-caged plan."""

import numpy as np
import pytest

from certgrasp_ros.errors import InputError
from certgrasp_ros.paths import config_path
from certgrasp_ros.simulation import (
    SceneOptions,
    TrialOptions,
    build_scene,
    load_plan,
    run_strategy,
    run_trial,
    sample_initial_poses,
)

A, R = 0.02, 0.004  # half side of the square, finger radius (m)
SQUARE = [[[-A, -A], [A, -A], [A, A], [-A, A]]]
T_PIECES = [  # bar on a stem, centroid well away from the origin
    [[-0.05, 0.0], [0.05, 0.0], [0.05, 0.025], [-0.05, 0.025]],
    [[-0.0125, 0.0], [-0.0125, -0.075], [0.0125, -0.075], [0.0125, 0.0]],
]
FAST = TrialOptions(speed=0.02, settle=0.05, probe_time=0.05)


def _run(pieces, waypoints, pose, friction=0.0, options=FAST):
    wp = np.asarray(waypoints, dtype=float)
    scene = build_scene(pieces, R, wp.shape[1], SceneOptions(finger_friction=friction))
    return run_trial(scene, wp, np.asarray(pose, dtype=float), options)


def test_pose_round_trips_through_the_joints_of_an_off_centre_object():
    scene = build_scene(T_PIECES, R, 1)
    for pose in ([0.0, 0.0, 0.0], [0.01, -0.02, 0.4], [-0.003, 0.002, -1.2]):
        scene.set_pose(np.array(pose))
        assert np.allclose(scene.pose(), pose, atol=1e-12)


def test_finger_moving_past_the_object_leaves_it_where_it_was():
    res = _run(SQUARE, [[[A + R + 0.01, 0.0]], [[A + 0.05, 0.01]]], [0.004, -0.003, 0.1])
    assert np.allclose(res.final_pose, [0.004, -0.003, 0.1], atol=1e-12)
    assert res.max_penetration == 0.0 and not res.jammed and not res.immobilised


def test_push_through_the_centre_translates_without_turning():
    res = _run(SQUARE, [[[-0.05, 0.0]], [[0.01, 0.0]]], [0.0, 0.0, 0.0])
    # contact starts when the finger reaches x = -A - R, then it pushes the square along
    assert res.final_pose[0] == pytest.approx(0.01 + A + R, abs=2e-5)
    assert abs(res.final_pose[1]) < 1e-6 and abs(res.final_pose[2]) < 1e-5
    assert res.max_penetration < 2e-5 and not res.immobilised


def test_offset_push_turns_the_square_clockwise():
    res = _run(SQUARE, [[[-0.05, 0.01]], [[-0.01, 0.01]]], [0.0, 0.0, 0.0])
    assert res.final_pose[0] > 0.0 and res.final_pose[2] < -0.05


@pytest.mark.parametrize("theta", [0.3, -0.25])
def test_two_finger_squeeze_aligns_and_centres_a_turned_square(theta):
    wp = [[[-0.05, 0.0], [0.05, 0.0]], [[-(A + R), 0.0], [A + R, 0.0]]]
    res = _run(SQUARE, wp, [0.003, 0.004, theta])
    assert abs(np.rad2deg(res.final_pose[2])) < 1.0  # soft contacts: ~0.2 deg is left
    assert abs(res.final_pose[0]) < 1e-4  # centred between the fingers
    assert not res.jammed
    assert not res.immobilised  # two opposite contacts: free to slide along y


def test_over_squeeze_is_a_jam():
    over = 0.001
    wp = [[[-0.05, 0.0], [0.05, 0.0]], [[-(A + R - over), 0.0], [A + R - over, 0.0]]]
    res = _run(SQUARE, wp, [0.0, 0.0, 0.0])
    assert res.jammed and res.max_penetration == pytest.approx(over, rel=0.2)
    assert any("jam" in note for note in res.notes)


def test_finger_friction_drags_a_squeezed_square_and_frictionless_fingers_do_not():
    """Squeeze by 0.1 mm, then carry both fingers 1 cm along y: only friction carries it."""
    grip = A + R - 0.0001
    wp = [[[-0.04, 0.0], [0.04, 0.0]], [[-grip, 0.0], [grip, 0.0]], [[-grip, 0.01], [grip, 0.01]]]
    options = TrialOptions(speed=0.02, settle=0.05, probe_time=0.05, jam_depth=1e-3)
    slippery = _run(SQUARE, wp, [0.0, 0.0, 0.0], friction=0.0, options=options)
    sticky = _run(SQUARE, wp, [0.0, 0.0, 0.0], friction=0.5, options=options)
    assert abs(slippery.final_pose[1]) < 1e-5
    assert sticky.final_pose[1] > 0.009


def test_bad_scene_and_trial_input_are_input_errors():
    with pytest.raises(InputError):
        build_scene(SQUARE, 0.0, 1)
    with pytest.raises(InputError):
        build_scene(SQUARE, R, 1, SceneOptions(finger_friction=-0.1))
    scene = build_scene(SQUARE, R, 2)
    with pytest.raises(InputError, match="shape"):
        run_trial(scene, np.zeros((3, 1, 2)), np.zeros(3))
    with pytest.raises(InputError, match="speed"):
        run_trial(scene, np.zeros((3, 2, 2)), np.zeros(3), TrialOptions(speed=0.0))


@pytest.fixture(scope="module")
def t_plan_and_poses():
    plan = load_plan(config_path("example_plan.json"))
    poses = sample_initial_poses(plan, 3, np.random.default_rng(7))
    return plan, poses


def test_certified_t_plan_drives_poses_from_q0_to_the_goal(t_plan_and_poses):
    plan, poses = t_plan_and_poses
    outcome = run_strategy("certified", plan, plan.waypoints, poses)
    s = outcome.summary()
    assert s["trials"] == 3 and s["success_rate"] == 1.0
    assert s["max_error_l1"] < 0.01  # mm + deg
    assert s["immobilised"] == 3 and s["jammed"] == 0


def test_fingers_two_cm_further_out_do_not_cage_and_fail(t_plan_and_poses):
    plan, poses = t_plan_and_poses
    assert np.all(np.abs(np.rad2deg(poses[:, 2])) > 1.0)  # so a failure is visible
    wp = plan.waypoints.copy()
    outward = wp[-1] - np.mean(wp[-1], axis=0)
    wp += 0.02 * outward / np.linalg.norm(outward, axis=1, keepdims=True)
    outcome = run_strategy("not caged", plan, wp, poses)
    s = outcome.summary()
    assert s["success_rate"] == 0.0 and s["immobilised"] == 0
    assert s["median_error_l1"] > 1.0
