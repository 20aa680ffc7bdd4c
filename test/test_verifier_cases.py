"""The verifier decides the hand-made plans in test/data/plans correctly, with the reason.

Plans are drawn by hand (test/data/plans/make_plans.py), not by the planner.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from certgrasp_ros.cli.main import main as cli
from certgrasp_ros.verifier import verify_plan, verify_plan_file

PLANS = Path(__file__).parent / "data" / "plans"
SQUARE = np.array([[-0.05, -0.05], [0.05, -0.05], [0.05, 0.05], [-0.05, 0.05]])


@pytest.fixture(scope="module")
def pinwheel():
    return verify_plan_file(PLANS / "square_pinwheel.json")


def test_a_pinwheel_just_outside_is_certified(pinwheel):
    d = pinwheel.to_dict()
    assert d["certified"] is True, d["reasons"]
    assert d["reasons"] == []
    for key in (
        "goal_free",
        "caged_at_start",
        "compact_throughout",
        "unique_throughout",
        "monotone_shrinking",
        "converges_to_goal",
        "form_closure",
    ):
        assert d[key] is True, key
    assert d["form_closure_margin"] > 0.1
    lo, hi = d["q0"]["theta_range_deg"]
    assert lo < -10 and hi > 10  # a real orientation range is certified
    assert 3e-4 < d["q0"]["area_at_theta0_m2"] <= 4e-4 + 1e-12  # ±1 cm slide, exactly 4 cm²
    box = d["q0"]["inner_box"]
    assert box["x"][0] < 0 < box["x"][1] and box["y"][0] < 0 < box["y"][1]
    widths = [b - a for a, b in d["limit_orientations_deg"]]
    assert widths == sorted(widths, reverse=True)
    assert d["final_extent_mm"] < 1.5 and d["final_extent_deg"] <= 1.5
    assert d["resolution"]["dtheta_deg"] == 0.5


def test_b_same_fingers_two_cm_further_escape():
    cert = verify_plan_file(PLANS / "square_pinwheel_far.json")
    assert not cert.certified
    assert not cert.checks["caged_at_start"]
    assert cert.checks["form_closure"]  # the final grasp alone is fine
    assert any("escape" in r and "t = 1" in r for r in cert.reasons), cert.reasons


def test_c_midpoints_immobilise_but_are_not_first_order_closed():
    cert = verify_plan_file(PLANS / "square_midpoints.json", dtheta_deg=1.0)
    assert not cert.certified
    assert cert.checks["caged_at_start"] and cert.checks["compact_throughout"]
    assert cert.checks["converges_to_goal"]  # second-order immobilisation
    assert not cert.checks["form_closure"]
    assert cert.reasons == [
        "final contacts are not in first-order form closure: "
        "all contact normals pass through one point"
    ]


def test_penetrating_plan_is_rejected():
    cert = verify_plan_file(PLANS / "square_penetrating.json", dtheta_deg=1.0)
    assert not cert.certified
    assert not cert.checks["goal_free"]
    assert "finger 1 penetrates the object at the goal (depth 1.000 mm)" in cert.reasons


def test_cage_opening_mid_way_is_rejected():
    cert = verify_plan_file(PLANS / "square_cage_opens.json", dtheta_deg=1.0)
    assert not cert.certified
    assert cert.checks["caged_at_start"] and cert.checks["form_closure"]
    assert not cert.checks["compact_throughout"]
    (reason,) = cert.reasons
    assert reason.startswith("the object can escape at t = 2.")  # between waypoints 2 and 3


def test_two_fingers_are_not_form_closure():
    cert = verify_plan_file(PLANS / "square_two_fingers.json", dtheta_deg=1.0)
    assert not cert.certified and not cert.checks["form_closure"]
    assert any("only 2 finger contact(s)" in r for r in cert.reasons)


def test_finger_radius_is_part_of_the_geometry():
    cert = verify_plan_file(PLANS / "square_pinwheel_radius.json", dtheta_deg=1.0)
    assert cert.certified, cert.reasons
    # The same waypoints with point fingers leave a 4 mm gap at the end: not converged.
    plan = json.loads((PLANS / "square_pinwheel_radius.json").read_text())
    loose = verify_plan([SQUARE], 0.0, plan["waypoints"], dtheta_deg=1.0)
    assert not loose.certified
    assert not loose.checks["converges_to_goal"] and not loose.checks["form_closure"]
    # And a larger radius than planned penetrates.
    fat = verify_plan([SQUARE], 0.006, plan["waypoints"], dtheta_deg=1.0)
    assert not fat.checks["goal_free"]


def test_two_piece_t_example_is_certified():
    cert = verify_plan_file(
        Path(__file__).parents[1] / "config" / "example_plan.json", dtheta_deg=1.0
    )
    assert cert.certified, cert.reasons


def test_rotating_freely_is_not_caged():
    # Fingers far from a small square, but closer than its width: can spin, not escape.
    small = SQUARE * 0.3  # 3 cm square
    ring = [[0.025 * np.cos(a), 0.025 * np.sin(a)] for a in np.linspace(0, 2 * np.pi, 7)[:-1]]
    cert = verify_plan(
        [small], 0.0, [ring, ring], dtheta_deg=2.0, theta_max_deg=60, eps_theta_deg=2.0
    )
    assert not cert.checks["caged_at_start"]
    assert any("rotate" in r for r in cert.reasons), cert.reasons


def test_cli_exit_codes_and_json(tmp_path, capsys):
    ok = cli(["verify", str(PLANS / "square_pinwheel_radius.json"), "--json", "--dtheta", "1"])
    out = capsys.readouterr()
    assert ok == 0, out.err
    d = json.loads(out.out)
    assert d["certified"] and d["resolution"]["dtheta_deg"] == 1.0
    assert set(d["q0"]) == {
        "theta_range_deg",
        "goal_theta_range_deg",
        "area_at_theta0_m2",
        "inner_box",
    }
    assert cli(["verify", str(PLANS / "square_pinwheel_far.json")]) == 1
    out = capsys.readouterr().out
    assert "NOT CERTIFIED" in out and "escape" in out
    (tmp_path / "x.json").write_text('{"object": {"pieces": []}}')
    assert cli(["verify", str(tmp_path / "x.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "object.pieces" in err
    assert cli(["verify", str(PLANS / "square_pinwheel_far.json"), "--dtheta", "-1"]) == 2


def test_starting_in_contact_certifies_nothing():
    d = 0.015
    grasp = [[0.05, d], [d, 0.05], [-0.05, -d], [-d, -0.05]]
    cert = verify_plan([SQUARE], 0.0, [grasp])
    assert cert.checks["form_closure"] and cert.checks["converges_to_goal"]
    assert not cert.checks["q0_nonempty"] and not cert.certified
    assert "Q0 is empty" in cert.reasons[0]


def test_goal_theta_range_stops_where_the_goal_position_leaves_q0():
    """Q0 slices k = -2..3 (0.5 deg each); at k = 2 and 3 only poses shifted 1 cm off the
    goal are certified: the set spans [-1, 2] deg, the goal position only [-1, 1] deg."""
    import math

    from shapely.geometry import box

    from certgrasp_ros.verifier.initial_set import InitialSet

    d = math.radians(0.5)
    near, off = box(-0.002, -0.002, 0.002, 0.002), box(0.008, -0.002, 0.012, 0.002)
    q0 = InitialSet(
        dtheta=d, regions={-2: [near], -1: [near], 0: [near], 1: [near], 2: [off], 3: [near, off]}
    )
    assert q0.theta_range() == (-2 * d, 4 * d)
    assert q0.goal_theta_range() == (-2 * d, 2 * d)
    assert InitialSet(dtheta=d, regions={0: [off]}).goal_theta_range() == (0.0, 0.0)


def test_holds_box_needs_the_rectangle_in_every_orientation_interval_it_meets():
    """Q0 slices k = -2..1 (0.5 deg each), 4 mm squares, and k = 1 only half of it."""
    import math

    from shapely.geometry import box

    from certgrasp_ros.verifier.initial_set import InitialSet

    d = math.radians(0.5)
    full, half = box(-0.002, -0.002, 0.002, 0.002), box(-0.002, -0.002, 0.0, 0.002)
    q0 = InitialSet(dtheta=d, regions={-2: [full], -1: [full], 0: [full], 1: [half]})
    assert q0.holds_box((-0.002, 0.002, -0.002, 0.002, -2 * d, d))  # k = -2..0
    assert not q0.holds_box((-0.002, 0.002, -0.002, 0.002, -2 * d, 1.5 * d))  # k = 1: half
    assert q0.holds_box((-0.002, 0.0, -0.001, 0.001, -2 * d, 2 * d))  # the half, k = -2..1
    assert not q0.holds_box((-0.002, 0.0, -0.001, 0.001, -2 * d, 2.5 * d))  # k = 2 missing
    assert not q0.holds_box((-0.002, 0.0, -0.001, 0.001, -2.5 * d, 0.0))  # k = -3 missing
    assert not q0.holds_box((-0.003, 0.002, -0.002, 0.002, 0.0, 0.0))  # wider than the slice
    assert q0.holds_box((0.0, 0.0, 0.0, 0.0, 0.0, 0.0))  # the goal itself, a point


def test_a_requested_box_is_a_check_of_its_own(pinwheel):
    """The same plan certifies a box inside its Q0 and refuses one that is not, saying so."""
    plan = json.loads((PLANS / "square_pinwheel.json").read_text())
    args = (plan["object"]["pieces"], plan["finger_radius"], plan["waypoints"])
    lo, hi = pinwheel.q0["goal_theta_range_deg"]
    inside = verify_plan(*args, q0_box=(-0.0005, 0.0005, -0.0005, 0.0005, lo / 2, hi / 2))
    assert inside.certified and inside.checks["q0_holds_box"]
    assert inside.q0["required_box"]["theta_deg"] == [lo / 2, hi / 2]
    outside = verify_plan(*args, q0_box=(-0.0005, 0.0005, -0.0005, 0.0005, lo - 5, hi))
    assert not outside.certified and not outside.checks["q0_holds_box"]
    assert outside.reasons == [
        f"the certified initial set Q0 does not contain the requested box x [-0.5, 0.5] mm, "
        f"y [-0.5, 0.5] mm, θ [{lo - 5:g}, {hi:g}]°"
    ]
    with pytest.raises(ValueError, match="must contain the goal"):
        verify_plan(*args, q0_box=(0.001, 0.002, -0.001, 0.001, -1, 1))


def test_verify_cli_checks_a_box_when_asked(capsys):
    plan = str(PLANS / "square_pinwheel.json")
    assert cli(["verify", plan, "--q0=-0.0005,0.0005,-0.0005,0.0005,-1,1"]) == 0
    assert "Q0 holds the requested box x [-0.5, 0.5] mm" in capsys.readouterr().out
    assert cli(["verify", plan, "--q0=-0.0005,0.0005,-0.0005,0.0005,-60,1"]) == 1
    assert "Q0 does NOT hold the requested box" in capsys.readouterr().out
    assert cli(["verify", plan, "--q0=1,2"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "expected six numbers" in err


def test_options_are_one_frozen_checked_record():
    from dataclasses import FrozenInstanceError

    from certgrasp_ros.errors import InputError
    from certgrasp_ros.verifier import DEFAULTS
    from certgrasp_ros.verifier.certificate import VerifierOptions

    opt = VerifierOptions.given(dtheta_deg=None, eps_xy=2e-3, q0_box=[-0.001, 0, 0, 0, -1, 1])
    assert opt.dtheta_deg == DEFAULTS["dtheta_deg"] and opt.eps_xy == 2e-3
    assert opt.q0_box == (-0.001, 0.0, 0.0, 0.0, -1.0, 1.0)
    assert isinstance(VerifierOptions(contact_tol=1).contact_tol, float)
    with pytest.raises(FrozenInstanceError):
        opt.dtheta_deg = 1.0
    for bad, message in [
        ({"dtheta_deg": 0}, "dtheta_deg must be a positive number"),
        ({"eps_xy": True}, "eps_xy must be a positive number"),
        ({"dtheta_deg": 11, "eps_theta_deg": 12}, "too coarse"),
        ({"eps_theta_deg": 0.25}, "at least dtheta"),
        ({"theta_max_deg": 200}, "theta_max"),
        ({"max_finger_step": 0.2}, "max finger step"),
        ({"q0_box": (0.001, 0.002, 0, 0, 0, 0)}, "must contain the goal"),
    ]:
        with pytest.raises(InputError, match=message):
            VerifierOptions(**bad)
        with pytest.raises(InputError, match=message):  # verify_plan checks before any work
            verify_plan([SQUARE], 0.0, np.zeros((2, 4, 2)), **bad)
