"""Q0 check and the placement sentence a person follows."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from certgrasp_ros.errors import InputError, NotCertifiedError
from certgrasp_ros.perception.pose import transform
from certgrasp_ros.perception.q0_guidance import Q0Box, advise_placement, placement_sentence

BOX = Q0Box.from_inner_box({"x": [-0.005, 0.005], "y": [-0.004, 0.004], "theta_deg": [-10, 10]})


def test_inside():
    advice = advise_placement((0.003, -0.001, math.radians(2)), BOX)
    assert advice.inside and advice.correction == (0.0, 0.0, 0.0)
    assert advice.sentence.startswith("The object is inside Q0")


def test_too_far_from_robot_moves_towards_it():
    advice = advise_placement((0.017, 0.0, 0.0), BOX)
    assert not advice.inside
    # aims 2 mm inside the edge: 17 mm -> 3 mm, so 14 mm towards the robot
    assert advice.correction_base[0] == pytest.approx(-0.014)
    assert advice.sentence == "Outside Q0. Move the object 14 mm towards the robot."
    assert BOX.contains(*advice.target)


def test_translation_and_rotation_sentence():
    advice = advise_placement((-0.006, -0.009, math.radians(15)), BOX)
    assert advice.sentence == (
        "Outside Q0. Move the object 3.0 mm away from the robot and 7.0 mm to the robot's "
        "left, then rotate it 6.0° clockwise (seen from above) about its origin."
    )
    assert BOX.contains(*advice.target)


def test_rotation_only_counter_clockwise():
    advice = advise_placement((0.0, 0.0, math.radians(-30)), BOX)
    assert advice.sentence == (
        "Outside Q0. Rotate the object 21° counter-clockwise (seen from above) about its origin."
    )


def test_angles_wrap():
    advice = advise_placement((0.0, 0.0, math.radians(355)), BOX)  # = -5°
    assert advice.inside
    assert math.degrees(advice.pose[2]) == pytest.approx(-5.0)


def test_tiny_box_aims_at_centre_and_says_so():
    tiny = Q0Box.from_inner_box({"x": [0.0, 0.0004], "y": [-0.004, 0.004], "theta_deg": [-1, 1]})
    advice = advise_placement((0.003, 0.0, 0.0), tiny)
    assert advice.narrow_axes == ("x",)
    assert advice.target[0] == pytest.approx(0.0002)
    assert "narrower than the placement margin in x" in advice.sentence
    assert tiny.contains(*advice.target)
    point = Q0Box.from_inner_box({"x": [0.001, 0.001], "y": [0, 0], "theta_deg": [0, 0]})
    advice = advise_placement((0.0, 0.0, 0.1), point)
    assert advice.target == pytest.approx((0.001, 0.0, 0.0))
    assert point.contains(*advice.target)


def test_goal_and_grasp_frame_rotate_directions():
    # goal rotated 90°: goal-frame +x is grasp/base +y (robot's left)
    advice = advise_placement((0.0, 0.020, math.pi / 2), BOX, goal=(0.0, 0.0, math.pi / 2))
    assert advice.pose == pytest.approx((0.020, 0.0, 0.0), abs=1e-12)
    assert advice.correction_base[:2] == pytest.approx((0.0, -0.017), abs=1e-12)
    assert "17 mm to the robot's right" in advice.sentence
    # grasp frame yawed -90° in the base: grasp +x is base -y
    base_T_grasp = transform([0.4, 0, 0], [0, 0, -math.pi / 2])
    advice = advise_placement((0.010, 0.0, 0.0), BOX, base_T_grasp=base_T_grasp)
    assert advice.correction_base[:2] == pytest.approx((0.0, 0.007), abs=1e-12)


def test_box_from_certificate_and_key_values():
    cert = {
        "certified": True,
        "q0": {"inner_box": {"x": [-0.002, 0.003], "y": [-0.001, 0.001], "theta_deg": [-5.0, 4.0]}},
    }
    box = Q0Box.from_certificate(cert)
    assert box.theta == pytest.approx((math.radians(-5), math.radians(4)))
    values = {
        "certificate.certified": "true",
        "certificate.q0.inner_box.x": json.dumps([-0.002, 0.003]),
        "certificate.q0.inner_box.y": json.dumps([-0.001, 0.001]),
        "certificate.q0.inner_box.theta_deg": json.dumps([-5.0, 4.0]),
    }
    assert Q0Box.from_key_values(values) == box
    with pytest.raises(NotCertifiedError, match="not certified"):
        Q0Box.from_key_values({**values, "certificate.certified": "false"})
    with pytest.raises(NotCertifiedError, match="not certified"):
        Q0Box.from_certificate({**cert, "certified": False})


def test_a_box_the_plan_was_asked_for_is_used_once_the_verifier_holds_it():
    inner = {"x": [-0.002, 0.003], "y": [-0.001, 0.001], "theta_deg": [-5.0, 4.0]}
    asked = {"x": [-0.004, 0.004], "y": [-0.004, 0.004], "theta_deg": [-10.0, 10.0]}
    cert = {
        "certified": True,
        "q0_holds_box": True,
        "q0": {"inner_box": inner, "required_box": asked},
    }
    assert Q0Box.from_certificate(cert).x == (-0.004, 0.004)
    assert Q0Box.from_certificate({**cert, "q0_holds_box": False}).x == (-0.002, 0.003)
    values = {
        "certificate.certified": "true",
        "certificate.q0_holds_box": "true",
        **{
            f"certificate.q0.{name}.{k}": json.dumps(v)
            for name, box in (("inner_box", inner), ("required_box", asked))
            for k, v in box.items()
        },
    }
    assert Q0Box.from_key_values(values) == Q0Box.from_certificate(cert)
    values["certificate.q0_holds_box"] = "false"
    assert Q0Box.from_key_values(values).theta[1] == pytest.approx(math.radians(4.0))


def test_bad_boxes():
    with pytest.raises(InputError, match="empty"):
        Q0Box.from_inner_box({"x": [0.01, 0.0], "y": [0, 0], "theta_deg": [0, 0]})
    with pytest.raises(InputError, match="theta_deg"):
        Q0Box.from_inner_box({"x": [0, 0], "y": [0, 0]})
    with pytest.raises(InputError, match="two numbers"):
        Q0Box.from_inner_box({"x": [0, 0], "y": "wide", "theta_deg": [0, 0]})


def test_sentence_rounding_and_nothing_to_do():
    assert placement_sentence(0.0, 0.0, 0.0) == "No move needed."
    assert placement_sentence(-0.0123, 0.0, 0.0) == "Move the object 12 mm towards the robot."
    assert placement_sentence(0.0, -0.0004, 0.0) == "Move the object 0.4 mm to the robot's right."


def test_advice_numbers_in_dict():
    d = advise_placement((0.017, 0.0, np.radians(12)), BOX).to_dict()
    assert d["move_forward_mm"] == pytest.approx(-14.0)
    assert d["rotate_ccw_deg"] == pytest.approx(-3.0)
