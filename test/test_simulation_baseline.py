"""The naive force-closure baseline and the Monte-Carlo comparison around it."""

import numpy as np
import pytest

from certgrasp_ros.errors import InputError
from certgrasp_ros.simulation import (
    compare_strategies,
    force_closure_baseline,
    plan_from_dict,
    pose_errors,
    sample_initial_poses,
)

A, R = 0.02, 0.004
SQUARE = [[[-A, -A], [A, -A], [A, A], [-A, A]]]
GRASP = np.array([[A + R, 0.01], [0.01, A + R], [-(A + R), -0.01], [-0.01, -(A + R)]])
NORMALS = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])


def _plan(waypoints, box=None):
    box = box or {"x": [-0.002, 0.002], "y": [-0.001, 0.003], "theta_deg": [-10, 10]}
    return {
        "object": {"name": "square", "pieces": SQUARE},
        "finger_radius": R,
        "waypoints": np.asarray(waypoints).tolist(),
        "certificate": {"certified": True, "q0": {"inner_box": box}},
    }


def test_baseline_approaches_each_contact_along_its_facet_normal():
    # certified-style plan: fingers start displaced sideways, not along the normals
    start = GRASP + 0.03 * NORMALS + np.array([0.005, -0.004])
    wp = np.array([start, 0.5 * (start + GRASP), GRASP])
    naive = force_closure_baseline(SQUARE, R, wp)
    assert naive.shape == wp.shape
    assert np.allclose(naive[-1], GRASP)
    sep = np.mean(np.linalg.norm(start - GRASP, axis=1))
    assert np.allclose(naive[0], GRASP + sep * NORMALS)
    assert np.allclose(naive[1], GRASP + 0.5 * sep * NORMALS)


def test_baseline_refuses_a_plan_that_does_not_end_in_contact():
    wp = np.array([GRASP + 0.03 * NORMALS, GRASP + 0.01 * NORMALS])
    with pytest.raises(InputError, match="from contact"):
        force_closure_baseline(SQUARE, R, wp)


def test_initial_poses_stay_in_the_q0_box():
    plan = plan_from_dict(_plan([GRASP + 0.02 * NORMALS, GRASP]))
    poses = sample_initial_poses(plan, 500, np.random.default_rng(1), q0="box")
    assert poses.shape == (500, 3)
    assert poses[:, 0].min() >= -0.002 and poses[:, 0].max() <= 0.002
    assert poses[:, 1].min() >= -0.001 and poses[:, 1].max() <= 0.003
    assert np.abs(poses[:, 2]).max() <= np.deg2rad(10) + 1e-12
    assert poses[:, 1].mean() > 0.0005  # not centred on zero: the box is used, not a default


def test_a_held_requested_box_is_sampled_instead_of_the_inner_box():
    data = _plan([GRASP + 0.02 * NORMALS, GRASP])
    data["certificate"]["q0_holds_box"] = True
    data["certificate"]["q0"]["required_box"] = {
        "x": [-0.004, -0.003],
        "y": [0.0, 0.001],
        "theta_deg": [-1, 1],
    }
    poses = sample_initial_poses(plan_from_dict(data), 50, np.random.default_rng(1), q0="box")
    assert poses[:, 0].max() <= -0.003 and np.abs(poses[:, 2]).max() <= np.deg2rad(1) + 1e-12


def test_pose_errors_are_the_papers_l1_in_mm_plus_degrees_with_wrapped_angles():
    e = pose_errors(np.array([[0.001, -0.002, 2 * np.pi - np.deg2rad(0.5)]]))
    assert e["dtheta_deg"][0] == pytest.approx(0.5)
    assert e["l1"][0] == pytest.approx(1.0 + 2.0 + 0.5)
    assert e["translation_mm"][0] == pytest.approx(np.hypot(1.0, 2.0))


def test_comparison_on_a_form_closure_squeeze_succeeds_for_both():
    plan = plan_from_dict(_plan([GRASP + 0.02 * NORMALS, GRASP + 0.01 * NORMALS, GRASP]))
    poses, outcomes = compare_strategies(plan, 3, seed=2, q0="box", baseline_grasp="plan")
    assert poses.shape == (3, 3)
    assert [o.name for o in outcomes] == [
        "plan (file's certificate, not re-verified)",
        "force-closure baseline",
    ]
    for outcome in outcomes:
        summary = outcome.summary()
        assert summary["success_rate"] == 1.0 and summary["jammed"] == 0
        assert summary["immobilised"] == 3 and summary["max_penetration_mm"] < 0.05


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda p: p.pop("object"), "object.pieces"),
        (lambda p: p.update(finger_radius="big"), "finger_radius"),
        (lambda p: p.update(waypoints=[[[0, 0]]]), "waypoints"),
    ],
)
def test_bad_plans_are_input_errors(mutate, message):
    data = _plan([GRASP + 0.02 * NORMALS, GRASP])
    mutate(data)
    with pytest.raises(InputError, match=message):
        plan_from_dict(data)


def test_missing_q0_box_is_an_input_error():
    plan = plan_from_dict({**_plan([GRASP, GRASP]), "certificate": {"certified": False}})
    with pytest.raises(InputError, match="inner_box"):
        sample_initial_poses(plan, 3, np.random.default_rng(0), q0="box")


def test_verifier_sampler_refuses_a_plan_it_cannot_certify():
    # perpendicular squeeze from 3 cm: the square can escape between the fingers at t = 1
    plan = plan_from_dict(_plan([GRASP + 0.03 * NORMALS, GRASP]))
    with pytest.raises(InputError, match="does not certify"):
        sample_initial_poses(plan, 3, np.random.default_rng(0), q0="verifier")


def test_form_closure_quality_separates_closure_from_same_sense_torques():
    from certgrasp_ros.simulation.force_closure_baseline import form_closure_quality

    points = GRASP - R * NORMALS
    assert form_closure_quality(points, NORMALS, np.zeros(2), 0.016) > 0.05
    same = np.array([[A, 0.01], [-0.01, A], [-A, -0.01], [0.01, -A]])
    assert form_closure_quality(same, NORMALS, np.zeros(2), 0.016) < 0.0
    assert form_closure_quality(points[:3], NORMALS[:3], np.zeros(2), 0.016) < 0.0


def test_searched_grasp_is_form_closure_in_contact_and_deterministic():
    from certgrasp_ros.simulation.force_closure_baseline import search_form_closure_grasp

    centres, normals, quality = search_form_closure_grasp(SQUARE, R, 4)
    assert quality > 0.0
    d = np.max(np.abs(centres), axis=1)  # square: distance to the nearest face plane
    assert np.allclose(d, A + R)
    again = search_form_closure_grasp(SQUARE, R, 4)
    assert np.array_equal(centres, again[0])
    with pytest.raises(InputError, match="4 fingers"):
        search_form_closure_grasp(SQUARE, R, 3)


@pytest.mark.slow
def test_searched_grasp_beats_every_sampled_contact_set_and_the_closed_form_is_the_hull():
    from certgrasp_ros.simulation.force_closure_baseline import (
        boundary_samples,
        contact_wrenches,
        form_closure_quality,
        search_form_closure_grasp,
        tetrahedron_quality,
    )
    from certgrasp_ros.simulation.mass_properties import mass_properties

    t_shape = [
        [[-0.0165, -0.075], [0.0165, -0.075], [0.0165, 0.0075], [-0.0165, 0.0075]],
        [[-0.0515, 0.0075], [0.0515, 0.0075], [0.0515, 0.043], [-0.0515, 0.043]],
    ]
    _, _, best = search_form_closure_grasp(t_shape, R, 4)
    points, normals, centres = boundary_samples(t_shape, R)
    props = mass_properties(t_shape)
    rng = np.random.default_rng(3)
    closures = 0
    for _ in range(400):
        idx = rng.choice(len(points), 4, replace=False)
        hull = form_closure_quality(
            points[idx], normals[idx], props.centroid, props.radius_of_gyration
        )
        w = contact_wrenches(points[idx], normals[idx], props.centroid, props.radius_of_gyration)
        closed = tetrahedron_quality(w[None])[0]
        if hull > 0:
            closures += 1
            assert closed == pytest.approx(hull, abs=1e-9)
        else:
            assert closed <= 1e-12
        gaps = np.linalg.norm(centres[idx, None] - centres[None, idx], axis=2) + np.eye(4)
        if gaps.min() >= 2 * R + 1e-4:
            assert hull <= best + 1e-12
    assert closures > 10  # the sample did contain form-closure sets to compare against
    _, _, six = search_form_closure_grasp(t_shape, R, 6)
    assert six >= best  # more contacts never shrink the wrench hull


def test_baseline_start_is_pushed_out_until_no_finger_starts_on_the_object():
    wp = np.array([GRASP + 0.002 * NORMALS, GRASP])
    turned = np.array([[0.0, 0.0, np.deg2rad(20)]])  # corners sweep ~ 8 mm past the faces
    naive = force_closure_baseline(SQUARE, R, wp, clear_of=turned)
    sep = np.linalg.norm(naive[0] - naive[-1], axis=1)
    assert np.allclose(sep, sep[0]) and 0.004 < sep[0] < 0.03
    assert np.isclose((sep[0] - 0.002) / 1e-3, round((sep[0] - 0.002) / 1e-3))
    from certgrasp_ros.simulation import build_scene, run_trial

    scene = build_scene(SQUARE, R, 4)
    assert run_trial(scene, naive, turned[0]).initial_penetration == 0.0
    smaller = force_closure_baseline(SQUARE, R, wp, separation=sep[0] - 1e-3)
    assert run_trial(scene, smaller, turned[0]).initial_penetration > 0.0
