"""MIQP1 constraint groups checked with hand-made points that must satisfy or violate them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from certgrasp_ros.geometry.objects import object_from_polygon
from certgrasp_ros.planner import model as M
from certgrasp_ros.planner.candidates import extreme_rays, grasp_candidates
from certgrasp_ros.planner.object_model import build_object_model
from certgrasp_ros.planner.program import Affine, LinearProgram, solve
from certgrasp_ros.planner.schedule import make_schedule

SQUARE = [[-0.05, -0.05], [0.05, -0.05], [0.05, 0.05], [-0.05, 0.05]]


@pytest.fixture(scope="module")
def square_model():
    om = build_object_model(object_from_polygon(SQUARE, name="square"), 0.004)
    cand = grasp_candidates(om.facets, 4, 1.0)[0]
    return om, cand


def test_affine_algebra_matches_numbers():
    prog = LinearProgram()
    x = prog.variable("x", (2, 2))
    expr = np.array([[1.0, 2.0]]) @ (x.col(0) - 2.0 * x.col(1)) + 3.0
    vals = prog.stack({"x": [[1.0, 5.0], [2.0, 7.0]]})
    assert expr.value(vals)[0] == pytest.approx(1 * (1 - 10) + 2 * (2 - 14) + 3)


def test_member_accepts_inside_and_rejects_outside():
    """x ∈ R(theta) P: the unit square rotated by 45° holds (0, 0.65) but not (0.45, 0.45)."""
    piece = M.Piece(
        np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]),
        np.array([[0.0, -1.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]]),
        np.full(4, 0.5),
    )
    prog = LinearProgram()
    x = prog.variable("x", 2)
    M.member(prog, "g", piece, math.pi / 4, x.col(0), margin=0.0)
    assert prog.violations({"x": [0.0, 0.65]}) == {}
    assert "g" in prog.violations({"x": [0.45, 0.45]})


def test_member_with_choice_is_relaxed_when_off():
    piece = M.Piece(np.zeros((0, 2)), np.array([[1.0, 0.0]]), np.array([1.0]))
    prog = LinearProgram()
    prog.variable("x", 1)
    z = prog.binary("z", 1)
    xx = Affine([0], [[1.0], [0.0]], [0.0, 0.0])
    M.member(prog, "g", piece, 0.0, xx, 0.0, z[0, 0], radius=5.0)
    assert "g" in prog.violations({"x": [3.0], "z": [1.0]})
    assert prog.violations({"x": [3.0], "z": [0.0]}) == {}


def test_extreme_rays_of_a_square_and_of_parallel_normals():
    forces = np.array([[0, -1, 0, 1], [1, 0, -1, 0]], float)  # -n of a square's facets
    rays = extreme_rays(forces)
    assert len(rays) == 2 and all(np.allclose(forces @ r, 0) for r in rays)
    assert extreme_rays(np.array([[1, -1, 1, -1], [0, 0, 0, 0]], float)) == []


def test_observability_contacts_and_form_closure(square_model):
    om, cand = square_model
    prog = LinearProgram()
    model = M.Miqp1(prog, [prog.variable("p[0]", (2, 4))], make_schedule(0.3, 3), om, cand)
    M.add_observability(model, M.ModelOptions())
    good = M.final_contacts_guess(om, cand) + M.CONTACT_CLEARANCE * np.array(
        [om.facets[j].normal for j in cand.facets]
    )
    assert prog.violations({"p[0]": good.T, "observability.rho": cand.rho}, tol=1e-7) == {}
    # all four contacts at the facet midpoints: balanced torques, no form closure margin
    mid = np.array([om.facets[j].point(0.5) for j in cand.facets]) + M.CONTACT_CLEARANCE * np.array(
        [om.facets[j].normal for j in cand.facets]
    )
    bad = prog.violations({"p[0]": mid.T, "observability.rho": np.full(4, 0.5)})
    assert any(k.startswith("observability.form_closure") for k in bad)
    off = good.copy()
    off[0] += 0.5 * om.facets[cand.facets[0]].normal
    assert "observability.contact" in prog.violations(
        {"p[0]": off.T, "observability.rho": cand.rho}
    )


def test_enclosure_sectors_accept_a_winding_loop_and_reject_a_one_sided_one():
    layouts = M.two_line_layouts(np.radians([45.0, 135.0, 225.0, 315.0]), 1)
    prog = LinearProgram()
    w = prog.variable("w", (2, 4))
    M.add_enclosure(prog, "", w, 4, 20.0, layouts)
    around = np.array([[3, 3], [-3, 3], [-3, -3], [3, -3]], float).T
    assert prog.violations({"w": around, "invariance.sector_layout": [1.0]}) == {}
    one_side = np.array([[3, 3], [2, 3], [1, 3], [3, 1]], float).T
    assert "invariance.sector" in prog.violations(
        {"w": one_side, "invariance.sector_layout": [1.0]}
    )


def test_two_line_layouts_need_ccw_witnesses():
    assert M.two_line_layouts(np.radians([10.0, 100.0, 190.0, 280.0]), 1) is not None
    assert M.two_line_layouts(np.radians([10.0, 20.0, 30.0, 40.0]), 1) is None


def test_cap_cover_requires_three_fingers_inside_one_pose(square_model):
    """Fingers on the square's facet midpoints, 2 mm out: rotated by 30° about the centre the
    square holds every finger (its boundary is 5/cos(30°) = 5.77 cm away there)."""
    om, cand = square_model
    sch = make_schedule(math.radians(20.0), 3)
    prog = LinearProgram()
    p = [prog.variable(f"p[{t}]", (2, 4)) for t in range(3)]
    nodes = M.loop_nodes((0, 1, 2, 3), None, None, junctions=False)  # one-piece square
    model = M.Miqp1(prog, p, sch, om, cand, loop=(0, 1, 2, 3), pieces=[nodes, None])
    M.add_convergence(model, M.ModelOptions(cap_hubs=1, caps=(True, False)))
    fingers = np.array([[0, -5.6], [5.6, 0], [0, 5.6], [-5.6, 0]]).T
    values = {"p[0]": fingers, "p[1]": fingers}
    for name in prog.blocks:
        if name.startswith("convergence.cap_hub"):
            values[name] = [1.0]
    assert prog.violations(values) == {}
    far = fingers * 1.3  # 7.3 cm out: no 30° pose of the square holds three of them
    values.update({"p[0]": far, "p[1]": far})
    assert "convergence.cap_cover" in prog.violations(values)


def test_free_region_rejects_a_finger_inside_the_object(square_model):
    om, cand = square_model
    sch = make_schedule(math.radians(10.0), 3)
    prog = LinearProgram()
    p = [prog.variable(f"p[{t}]", (2, 4)) for t in range(3)]
    model = M.Miqp1(prog, p, sch, om, cand)
    M.add_non_penetration(model, M.ModelOptions(regions_near_contact=False))
    inside = np.zeros((2, 4))
    region_blocks = [b for b in prog.blocks if b.startswith("non_penetration.region")]
    for r in range(len(om.regions)):  # no region choice makes the centre of the square free
        values = {"p[0]": inside, "p[1]": inside, "p[2]": inside}
        for name in region_blocks:
            z = np.zeros((len(om.regions), 4))
            z[r] = 1.0
            values[name] = z
        assert "non_penetration.free_region" in prog.violations(values)


def test_smoothness_bound():
    prog = LinearProgram()
    p = [prog.variable(f"p[{t}]", (2, 1)) for t in range(3)]
    model = M.Miqp1(prog, p, make_schedule(0.2, 3), None, None)
    M.add_smoothness(model, M.ModelOptions(accel_max=1.0))
    ok = {"p[0]": [[0], [0]], "p[1]": [[1], [0]], "p[2]": [[2.5], [0]]}
    assert prog.violations(ok) == {}
    assert prog.quadratic_value(prog.stack(ok)) == pytest.approx(0.25)
    bad = {"p[0]": [[0], [0]], "p[1]": [[1], [0]], "p[2]": [[4], [0]]}
    assert "smoothness.accel_bound" in prog.violations(bad)


def _in_own_sectors(beta: np.ndarray, angles: np.ndarray) -> bool:
    n = len(beta)
    for i, a in enumerate(angles):
        lo, hi = beta[i], beta[(i + 1) % n] + (2 * math.pi if i == n - 1 else 0.0)
        if not (0.0 < (a - lo) % (2 * math.pi) < hi - lo):
            return False
    return True


def test_equal_sectors_fit_a_five_finger_loop_whose_first_witness_is_below_the_goal():
    """Square, 5 fingers, two on the bottom facet: witness 0 (between the two bottom
    fingers) lies below the goal. Sectors rotated within one width only never held it."""
    angles = np.radians([-90.0, -45.0, 45.0, 135.0, 225.0])
    for variants in (1, 3):
        layouts = M.equal_sector_layouts(5, variants, angles)
        assert len(layouts) == variants
        assert all(_in_own_sectors(beta, angles) for beta in layouts)
    # no estimates (or none that fit): every rotation, so any witness 0 angle has a layout
    every = M.equal_sector_layouts(5, 3)
    assert len(every) == 15
    for a0 in np.radians(np.arange(-180.0, 180.0, 7.0)):
        est = a0 + np.radians([0.0, 72.0, 144.0, 216.0, 288.0])
        assert any(_in_own_sectors(beta, est) for beta in every)


def test_milp_and_qp_through_casadi_highs():
    prog = LinearProgram()
    x = prog.variable("x", 2, lb=-10, ub=10)
    z = prog.binary("z", 1)
    prog.add_le("pick", x[0, 0] - 10.0 * z[0, 0], -1.0)  # x0 <= -1 unless z = 1
    prog.add("floor", x[0, 0], lb=2.0)  # ... so z must be 1
    res = solve(prog)
    assert res.success and res.x[prog.blocks["z"].start] == 1.0
    prog.squares.append(x.col(0) - np.array([3.0, 4.0]))
    qp = solve(prog, quadratic=True, fixed={prog.blocks["z"].start: 1.0})
    assert qp.success and np.allclose(qp.x[:2], [3.0, 4.0], atol=1e-4)


def test_junction_must_not_change_the_winding():
    """With junctions (columns 2i junction of finger i, 2i+1 witness i) a junction between
    witnesses i-1 and i is allowed anywhere in their two sectors, not beyond them."""
    layouts = M.two_line_layouts(np.radians([45.0, 135.0, 225.0, 315.0]), 1)
    prog = LinearProgram()
    w = prog.variable("w", (2, 8))
    M.add_enclosure(prog, "", w, 4, 20.0, layouts, junctions=True)
    wit = np.array([[3, 3], [-3, 3], [-3, -3], [3, -3]], float)
    junction = np.array([[4, 0.5], [0, 4], [-4, -0.5], [0, -4]], float)  # between i-1 and i
    cols = np.empty((8, 2))
    cols[1::2], cols[0::2] = wit, junction
    assert prog.violations({"w": cols.T, "invariance.sector_layout": [1.0]}) == {}
    cols[0] = [-1.0, -4.0]  # junction 0 behind the line through witnesses 3 and 0's sectors
    assert "invariance.sector" in prog.violations({"w": cols.T, "invariance.sector_layout": [1.0]})
