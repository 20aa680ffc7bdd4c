"""Known-answer tests of the quasi-static frictionless pushing simulator."""

import numpy as np
import pytest
from shapely.affinity import rotate, translate
from shapely.geometry import Point, Polygon
from shapely.ops import unary_union

from certgrasp_ros.errors import InputError
from certgrasp_ros.simulation import mass_properties, simulate_plan
from certgrasp_ros.simulation.contact_geometry import pack_pieces, piece_distances
from certgrasp_ros.simulation.quasistatic import solve_ldp

A = 0.02  # half side of the square, m
R = 0.004  # finger radius, m
SQUARE = [[[-A, -A], [A, -A], [A, A], [-A, A]]]
# T: bar 10 x 2.5 cm on a 2.5 x 7.5 cm stem, as two convex pieces (clockwise stem on purpose)
T_PIECES = [
    [[-0.05, 0.0], [0.05, 0.0], [0.05, 0.025], [-0.05, 0.025]],
    [[-0.0125, 0.0], [-0.0125, -0.075], [0.0125, -0.075], [0.0125, 0.0]],
]
# four frictionless contacts in first-order form closure (torques of opposite pairs disagree)
GRASP = np.array([[A + R, 0.01], [0.01, A + R], [-(A + R), -0.01], [-0.01, -(A + R)]])
NORMALS = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])


def _union(pieces, pose):
    poly = unary_union([Polygon(p) for p in pieces])
    return translate(rotate(poly, pose[2], origin=(0, 0), use_radians=True), pose[0], pose[1])


def test_ldp_matches_hand_solutions():
    z = solve_ldp(np.eye(2), np.array([1.0, 2.0]))
    assert np.allclose(z, [1.0, 2.0])
    z = solve_ldp(np.array([[1.0, 1.0]]), np.array([2.0]))
    assert np.allclose(z, [1.0, 1.0])
    assert np.allclose(solve_ldp(np.eye(2), np.array([-1.0, -1.0])), 0.0)
    assert solve_ldp(np.array([[1.0], [-1.0]]), np.array([1.0, 0.0])) is None


def test_piece_distances_agree_with_shapely():
    rng = np.random.default_rng(3)
    packed = pack_pieces(T_PIECES)
    pts = rng.uniform([-0.07, -0.09], [0.07, 0.04], size=(200, 2))
    d, normal, nearest = piece_distances(packed, pts)
    for j, piece in enumerate(T_PIECES):
        poly = Polygon(piece)
        for i, p in enumerate(pts):
            sd = poly.exterior.distance(Point(p)) * (-1 if poly.contains(Point(p)) else 1)
            assert d[i, j] == pytest.approx(sd, abs=1e-12)
            assert np.linalg.norm(normal[i, j]) == pytest.approx(1.0)
            assert poly.exterior.distance(Point(nearest[i, j])) < 1e-12


def test_mass_properties_of_square_and_t():
    sq = mass_properties(SQUARE)
    assert sq.area == pytest.approx(4 * A * A)
    assert np.allclose(sq.centroid, 0.0)
    assert sq.radius_of_gyration == pytest.approx(A * np.sqrt(2.0 / 3.0))
    t = mass_properties(T_PIECES)
    union = _union(T_PIECES, (0, 0, 0))
    assert t.area == pytest.approx(union.area)
    assert np.allclose(t.centroid, [union.centroid.x, union.centroid.y])


def test_finger_moving_away_does_nothing():
    start = np.array([0.004, -0.003, 0.1])
    wp = [[[A + R + 0.01, 0.0]], [[A + 0.05, 0.01]]]
    res = simulate_plan(SQUARE, R, wp, start)
    assert np.array_equal(res.final_pose, start)
    assert res.max_penetration == 0.0 and not res.jammed


def test_push_through_centre_translates_without_turning():
    wp = [[[-0.05, 0.0]], [[0.01, 0.0]]]  # finger travels 6 cm towards +x along y = 0
    res = simulate_plan(SQUARE, R, wp, [0.0, 0.0, 0.0])
    # contact starts when the finger reaches x = -A - R, then pushes the square along
    assert res.final_pose[0] == pytest.approx(0.01 + A + R, abs=2e-5)
    assert abs(res.final_pose[1]) < 1e-9 and abs(res.final_pose[2]) < 1e-9


def test_offset_push_turns_the_square_the_right_way():
    wp = [[[-0.05, 0.01]], [[-0.01, 0.01]]]  # pushing +x above the centre turns clockwise
    res = simulate_plan(SQUARE, R, wp, [0.0, 0.0, 0.0])
    assert res.final_pose[0] > 0.0 and res.final_pose[2] < -0.05


@pytest.mark.parametrize("theta", [0.3, -0.25])
def test_two_finger_squeeze_aligns_the_square(theta):
    wp = [[[-0.05, 0.0], [0.05, 0.0]], [[-(A + R), 0.0], [A + R, 0.0]]]
    res = simulate_plan(SQUARE, R, wp, [0.003, 0.004, theta])
    assert abs(res.final_pose[2]) < np.deg2rad(1.0)
    assert abs(res.final_pose[0]) < 1e-4  # centred between the fingers
    assert res.max_penetration <= 2e-5 and not res.jammed


@pytest.mark.parametrize("theta", [-0.2, 0.25])
def test_no_penetration_along_a_form_closure_squeeze_checked_with_shapely(theta):
    wp = [GRASP + 0.02 * NORMALS, GRASP + 0.01 * NORMALS, GRASP]
    res = simulate_plan(SQUARE, R, wp, [0.002, -0.003, theta], max_step=0.002)
    assert res.max_penetration <= 1e-5
    for pose, fingers in zip(res.poses, res.finger_paths, strict=True):
        obj = _union(SQUARE, pose)
        for f in fingers:
            assert obj.distance(Point(f)) >= R - 1.5e-5
    assert np.allclose(res.final_pose, 0.0, atol=1e-5)  # the squeeze ends in the grasp


def test_overshooting_squeeze_is_reported_as_a_jam_without_penetration():
    overshoot = 0.001
    wp = [[[-0.05, 0.0], [0.05, 0.0]], [[-(A + R - overshoot), 0.0], [A + R - overshoot, 0.0]]]
    res = simulate_plan(SQUARE, R, wp, [0.0, 0.0, 0.0])
    assert res.jammed
    assert res.max_finger_lag == pytest.approx(overshoot, rel=0.05)
    assert res.max_penetration <= 1e-5


def test_fingers_placed_inside_the_object_push_it_out_and_say_so():
    res = simulate_plan(SQUARE, R, [[[A - 0.002, 0.0]], [[A - 0.002, 0.0]]], [0, 0, 0])
    assert res.initial_penetration == pytest.approx(R + 0.002)
    assert res.max_penetration <= 1e-5 and res.notes
    assert _union(SQUARE, res.final_pose).distance(Point(A - 0.002, 0.0)) >= R - 1e-5


@pytest.mark.parametrize(
    "pieces, waypoints, pose",
    [
        ([[[0, 0], [1, 0]]], [[[0, 0]]], [0, 0, 0]),
        (SQUARE, [[0.0, 0.0]], [0, 0, 0]),
        (SQUARE, [[[0.0, np.nan]]], [0, 0, 0]),
        (SQUARE, [[[0.1, 0.0]]], [0, 0]),
        ([[[0, 0], [1, 0], [0.5, 0.1], [1, 1], [0, 1]]], [[[2.0, 0.0]]], [0, 0, 0]),
    ],
)
def test_bad_input_raises_input_error(pieces, waypoints, pose):
    with pytest.raises(InputError):
        simulate_plan(pieces, R, waypoints, pose)


def test_contacts_whose_torques_agree_leave_a_turned_square_free():
    """Not form closure (all four contact torques positive): a turned square escapes."""
    same_sense = np.array([[A + R, 0.01], [-0.01, A + R], [-(A + R), -0.01], [0.01, -(A + R)]])
    wp = [same_sense + 0.02 * NORMALS, same_sense]
    res = simulate_plan(SQUARE, R, wp, [0.0, 0.0, 0.2])
    assert res.final_pose[2] > 0.1 and not res.jammed
    obj = _union(SQUARE, res.final_pose)
    assert min(obj.distance(Point(f)) for f in same_sense) >= R - 1.5e-5


def test_small_offset_push_matches_the_ellipsoidal_limit_surface_rate():
    """Pushing at offset b: omega / u = -b / (c^2 + b^2), v_x / u = c^2 / (c^2 + b^2)."""
    b, push = 0.01, 0.0004
    c = A * np.sqrt(2.0 / 3.0)
    wp = [[[-(A + R), b]], [[-(A + R) + push, b]]]
    res = simulate_plan(SQUARE, R, wp, [0.0, 0.0, 0.0], max_step=2e-5, tol=1e-8)
    assert res.final_pose[2] == pytest.approx(-b * push / (c * c + b * b), rel=0.03)
    assert res.final_pose[0] == pytest.approx(c * c * push / (c * c + b * b), rel=0.03)


def test_infeasible_contact_step_holds_fingers_back_instead_of_penetrating(monkeypatch):
    """If the linearised step has no solution, nothing moves this sub-step (a wedge)."""
    import certgrasp_ros.simulation.quasistatic as qs

    monkeypatch.setattr(qs, "solve_ldp", lambda g, h: None)
    wp = [[[-(A + R) - 0.001, 0.0]], [[-(A + R) + 0.003, 0.0]]]  # would push 3 mm into it
    res = qs.simulate_plan(SQUARE, R, wp, [0.0, 0.0, 0.0], max_step=0.001)
    assert np.array_equal(res.final_pose, [0.0, 0.0, 0.0])
    assert res.max_penetration <= 1e-5
    assert np.allclose(res.finger_paths[-1], [[-(A + R), 0.0]], atol=1e-9)
    assert res.jammed and res.max_finger_lag == pytest.approx(0.003, abs=1e-9)
    assert any("wedged" in note for note in res.notes)


def test_squeezed_wedge_squirts_out_at_the_geometric_rate():
    """Two fingers closing by d on a wedge of half-angle a push it d / tan(a) away.

    At a = 10 deg one 1 mm sub-step moves the object ~5.7 mm: several trust-region solves
    must chain exactly, with no jump and no rotation (the squeeze is symmetric).
    """
    alpha, height = np.deg2rad(10.0), 0.06
    base = height * np.tan(alpha)
    wedge = [[[-base, 0.0], [base, 0.0], [0.0, height]]]
    length = np.hypot(height, base)
    y = 0.03
    x0 = (R * length + height * base - base * y) / height  # finger centre touching at y
    close = 0.002
    wp = [[[-x0, y], [x0, y]], [[-(x0 - close), y], [x0 - close, y]]]
    res = simulate_plan(wedge, R, wp, [0.0, 0.0, 0.0])
    assert res.final_pose[1] == pytest.approx(-close / np.tan(alpha), rel=1e-3)
    assert abs(res.final_pose[0]) < 1e-7 and abs(res.final_pose[2]) < 1e-6
    assert res.max_penetration <= 1e-5 and not res.jammed
    steps = np.linalg.norm(np.diff(res.poses[:, :2], axis=0), axis=1)
    assert steps.max() < 1.2 * (close / np.tan(alpha)) / (len(steps) - 1) + 1e-4


def test_near_singular_squeeze_moves_the_object_continuously():
    """Regression: four fingers closing on a diamond's corners from a turned pose once made
    one least-norm solve turn the object by 0.93 rad in a single 1 mm sub-step."""
    h = 0.05734314575050762
    diamond = [[[h, 0.0], [0.0, h], [-h, 0.0], [0.0, -h]]]
    start = np.array([[-0.01337, 0.06434], [0.01974, 0.05797], [-0.01337, -0.06434],
                      [0.01974, -0.05797]])
    end = np.array([[-0.00601, 0.05699], [0.01239, 0.05061], [-0.00601, -0.05699],
                    [0.01239, -0.05061]])
    wp = [start + f * (end - start) for f in np.linspace(0.0, 1.0, 5)]
    res = simulate_plan(diamond, R, wp, [-0.001829, -0.007366, 0.065242])
    dpose = np.abs(np.diff(res.poses, axis=0))
    assert dpose[:, 2].max() < 0.1 and dpose[:, :2].max() < 0.005
    assert res.max_penetration <= 1e-5
