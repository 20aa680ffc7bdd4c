"""plan_file: every malformed plan is refused with one line naming the problem."""

import json
import math

import numpy as np
import pytest

from certgrasp_ros.errors import InputError
from certgrasp_ros.plan_file import (
    load_plan,
    plan_pieces,
    plan_waypoints,
    save_plan,
    validate_plan,
)

SQUARE = [[-0.05, -0.05], [0.05, -0.05], [0.05, 0.05], [-0.05, 0.05]]


def good_plan():
    return {
        "format": "certgrasp-plan/1",
        "object": {"name": "sq", "pieces": [SQUARE]},
        "finger_radius": 0.004,
        "goal": [0, 0, 0],
        "waypoints": [[[0.07, 0.0], [-0.07, 0.0]], [[0.06, 0.0], [-0.06, 0.0]]],
    }


def write(tmp_path, plan, name="p.json"):
    path = tmp_path / name
    path.write_text(json.dumps(plan) if not isinstance(plan, str) else plan)
    return path


def test_round_trip_keeps_keys_and_converts_numpy(tmp_path):
    plan = good_plan()
    plan["waypoints"] = np.array(plan["waypoints"])
    plan["solver"] = {"solve_time_s": np.float64(1.5), "binaries": np.int64(12)}
    save_plan(plan, tmp_path / "out" / "plan.json")
    back = load_plan(tmp_path / "out" / "plan.json")
    assert back["solver"] == {"solve_time_s": 1.5, "binaries": 12}
    assert back["waypoints"] == [[[0.07, 0.0], [-0.07, 0.0]], [[0.06, 0.0], [-0.06, 0.0]]]
    text = (tmp_path / "out" / "plan.json").read_text()
    assert text.startswith('{\n  "format"')  # indent 2
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["plan.json"]  # no temp left


def test_save_refuses_nan(tmp_path):
    plan = good_plan()
    plan["solver"] = {"cost": float("nan")}
    with pytest.raises(ValueError):
        save_plan(plan, tmp_path / "p.json")
    assert not (tmp_path / "p.json").exists()


def test_clockwise_piece_is_made_ccw_and_collinear_vertices_dropped():
    plan = good_plan()
    plan["object"]["pieces"] = [
        [[-0.05, -0.05], [-0.05, 0.05], [0.0, 0.05], [0.05, 0.05], [0.05, -0.05]]
    ]
    (piece,) = plan_pieces(plan)
    assert len(piece) == 4
    x, y = piece[:, 0], piece[:, 1]
    assert np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda p: p.pop("object"), "missing key 'object'"),
        (lambda p: p["object"].pop("pieces"), "missing key 'object.pieces'"),
        (lambda p: p.pop("finger_radius"), "missing key 'finger_radius'"),
        (lambda p: p.pop("waypoints"), "missing key 'waypoints'"),
        (lambda p: p.update(finger_radius=-0.001), "negative"),
        (lambda p: p.update(finger_radius="thin"), "finite number"),
        (lambda p: p.update(finger_radius=3.0), "absurdly large"),
        (lambda p: p["waypoints"][1].append([0.0, 0.1]), "has 3 fingers"),
        (lambda p: p["waypoints"][0].__setitem__(0, [0.1]), "waypoints[0][0]"),
        (lambda p: p["waypoints"][0].__setitem__(0, [math.inf, 0.0]), "finite"),
        (lambda p: p.update(waypoints=[]), "non-empty"),
        (lambda p: p["waypoints"][0].__setitem__(0, [50.0, 0.0]), "more than 10"),
        (
            lambda p: p["object"].update(pieces=[[[0, 0], [0.1, 0], [0.02, 0.02], [0, 0.1]]]),
            "not convex",
        ),
        (lambda p: p["object"].update(pieces=[[[0, 0], [0.1, 0], [0.2, 0]]]), "degenerate"),
        (lambda p: p["object"].update(pieces=[[[0, 0], [0.1, 0]]]), "at least 3"),
        (
            lambda p: p["object"].update(pieces=[[[0, 0], [0.1, 0.1], [0.1, 0], [0, 0.1]]]),
            "not convex",
        ),
        (lambda p: p["object"].update(pieces=[[[0, 0], [5, 0], [5, 5]]]), "table-top"),
        (lambda p: p["object"].update(pieces=[[[0, 0], [1e-4, 0], [0, 1e-4]]]), "too small"),
        (lambda p: p["object"].update(pieces=[]), "non-empty list"),
    ],
)
def test_bad_plans_are_refused_with_one_line(tmp_path, mutate, message):
    plan = good_plan()
    mutate(plan)
    with pytest.raises(InputError) as err:
        load_plan(write(tmp_path, plan))
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_missing_file_and_bad_json(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_plan(tmp_path / "nope.json")
    with pytest.raises(InputError, match="not valid JSON"):
        load_plan(write(tmp_path, '{"object": '))
    with pytest.raises(InputError, match="top level"):
        load_plan(write(tmp_path, "[1, 2]"))


def test_waypoints_array_shape():
    arr = plan_waypoints(validate_plan(good_plan()))
    assert arr.shape == (2, 2, 2)


def test_q0_theta_text_names_the_goal_range_only_when_narrower():
    from certgrasp_ros.plan_file import q0_theta_text

    same = {"theta_range_deg": [-10.0, 10.0], "goal_theta_range_deg": [-10.0, 10.0]}
    assert q0_theta_text(same) == "Q0 theta in [-10.0, 10.0] deg"
    wider = {"theta_range_deg": [-23.5, 23.5], "goal_theta_range_deg": [-15.5, 15.0]}
    assert q0_theta_text(wider) == (
        "Q0 theta in [-23.5, 23.5] deg ([-15.5, 15.0] at the goal position)"
    )
    boxed = {
        **same,
        "required_box": {"x": [-0.002, 0.002], "y": [-0.001, 0.003], "theta_deg": [-10.0, 10.0]},
    }
    assert q0_theta_text(boxed) == (
        "Q0 theta in [-10.0, 10.0] deg, holding the requested box "
        "x [-2, 2] mm, y [-1, 3] mm, θ [-10, 10]°"
    )
    old_file = {"theta_range_deg": [-5.0, 5.0]}  # plans written before the field existed
    assert q0_theta_text(old_file) == "Q0 theta in [-5.0, 5.0] deg"
