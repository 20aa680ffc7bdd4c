"""Is 'certified' really right? Brute-force cross-checks of the verifier's approximations.

* Sure obstacles lie inside the true obstacles at sampled (θ, τ) of their cell, and points
  outside the dilated obstacles are free at sampled θ of their interval (property tests).
* A voxel flood fill of the true free C-space (exact pointwise tests, no shared code)
  finds the caging component bounded when the verifier says caged, finds the escape when
  it says escape, and a forward voxel reachability stays inside the verifier's limit
  orientations at every waypoint.
* Poses sampled from the reported Q0 and its inner box are free and inside the component.
"""

import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from scipy import ndimage
from shapely.geometry import Polygon

from certgrasp_ros.plan_file import load_plan, plan_finger_radius, plan_pieces, plan_waypoints
from certgrasp_ros.verifier import verify_plan, verify_plan_file
from certgrasp_ros.verifier.cspace_cells import (
    dilated_obstacles,
    prepare_pieces,
    sure_obstacles,
)
from certgrasp_ros.verifier.polygons import disc_sum_inner

PLANS = Path(__file__).parent / "data" / "plans"
SQUARE = np.array([[-0.05, -0.05], [0.05, -0.05], [0.05, 0.05], [-0.05, 0.05]])
T_PIECES = plan_pieces(load_plan(PLANS / "t_grasp.json"))


# ---- exact pointwise collision test, written from scratch ------------------------------
def penetration(pieces, radius, fingers, x, y, th):
    """Boolean array: does any finger overlap the object at poses (x, y, th)? (arrays)"""
    hit = np.zeros(np.shape(x), dtype=bool)
    c, s = np.cos(th), np.sin(th)
    for p in fingers:
        dx, dy = p[0] - x, p[1] - y
        u, v = c * dx + s * dy, -s * dx + c * dy  # finger in the object frame
        for piece in pieces:
            hit |= _dist_convex(piece, u, v) < radius if radius > 0 else _inside(piece, u, v)
    return hit


def _inside(piece, u, v):
    ok = np.ones(np.shape(u), dtype=bool)
    for a, b in zip(piece, np.roll(piece, -1, axis=0), strict=True):
        ok &= (b[0] - a[0]) * (v - a[1]) - (b[1] - a[1]) * (u - a[0]) > 0
    return ok


def _dist_convex(piece, u, v):
    d = np.full(np.shape(u), np.inf)
    for a, b in zip(piece, np.roll(piece, -1, axis=0), strict=True):
        e = b - a
        t = np.clip(((u - a[0]) * e[0] + (v - a[1]) * e[1]) / (e @ e), 0, 1)
        d = np.minimum(d, np.hypot(u - a[0] - t * e[0], v - a[1] - t * e[1]))
    return np.where(_inside(piece, u, v), 0.0, d)


def voxel_grid(half_xy, step_xy, half_th_deg, step_th_deg):
    xs = np.arange(-half_xy, half_xy + 1e-12, step_xy)
    ts = np.radians(np.arange(-half_th_deg, half_th_deg + 1e-9, step_th_deg))
    return np.meshgrid(xs, xs, ts, indexing="ij")


def free_voxels(pieces, radius, fingers, grid):
    x, y, t = grid
    return ~penetration(pieces, radius, fingers, x, y, t)


def component_of_goal(free):
    labels, _ = ndimage.label(free)
    centre = tuple(n // 2 for n in free.shape)
    assert free[centre], "goal voxel must be free"
    return labels == labels[centre]


def touches_border(mask):
    return any(mask.take(i, axis=a).any() for a in range(3) for i in (0, -1))


def theta_range(mask, grid):
    ts = grid[2][mask]
    return float(ts.min()), float(ts.max())


# ---- property tests of the approximations ------------------------------------------------
def test_disc_sum_inner_is_inside_and_on_the_true_boundary():
    piece = T_PIECES[1]
    inner = disc_sum_inner(piece, 0.004, math.radians(15))
    true = Polygon(piece).buffer(0.004, quad_segs=256)
    # Every vertex is on ∂(P ⊕ disc) and P ⊕ disc is convex, so the hull is inside it.
    d = np.array([Polygon(piece).exterior.distance(shapely.Point(p)) for p in inner])
    np.testing.assert_allclose(d, 0.004, atol=1e-12)
    assert Polygon(inner).convex_hull.area == pytest.approx(Polygon(inner).area, rel=1e-12)
    assert Polygon(inner).area <= true.area + 1e-12
    assert true.area - Polygon(inner).area < 0.004**2 * 0.05  # corners are close


@pytest.mark.parametrize("radius", [0.0, 0.004])
def test_sure_obstacles_are_inside_true_obstacles_over_the_whole_cell(radius):
    rng = np.random.default_rng(1)
    dtheta = math.radians(2.0)
    ps = prepare_pieces(T_PIECES, radius, dtheta, math.radians(15))
    pa = np.array([[0.03, -0.02], [-0.03, 0.0], [0.0, 0.06], [0.03, 0.0]])
    pb = pa + np.array([[-0.004, 0.0], [0.004, 0.0], [0.0, -0.004], [0.0, 0.004]])
    for k in (-5, 0, 7):
        (union,) = sure_obstacles(ps, pa, pb, dtheta, [k])
        pts = _points_in(union, 300, rng)
        for _ in range(15):
            s, th = rng.uniform(), rng.uniform(k * dtheta, (k + 1) * dtheta)
            fingers = pa + s * (pb - pa)
            assert penetration(T_PIECES, radius, fingers, pts[:, 0], pts[:, 1], th).all()


@pytest.mark.parametrize("radius", [0.0, 0.004])
def test_outside_dilated_obstacles_is_free_over_the_whole_interval(radius):
    rng = np.random.default_rng(2)
    dtheta = math.radians(2.0)
    ps = prepare_pieces(T_PIECES, radius, dtheta, math.radians(15))
    p = np.array([[0.03, -0.02], [-0.03, 0.0], [0.0, 0.06], [0.03, 0.0]])
    for k in (-4, 0, 9):
        (union,) = dilated_obstacles(ps, p, dtheta, [k])
        pts = rng.uniform(-0.06, 0.06, size=(4000, 2))
        out = pts[~shapely.covers(union, shapely.points(pts))]
        assert len(out) > 100
        for th in np.linspace(k * dtheta, (k + 1) * dtheta, 9):
            assert not penetration(T_PIECES, radius, p, out[:, 0], out[:, 1], th).any()


def _points_in(geom, n, rng):
    x0, y0, x1, y1 = geom.bounds
    pts = rng.uniform([x0, y0], [x1, y1], size=(n * 20, 2))
    pts = pts[shapely.contains_xy(geom, pts[:, 0], pts[:, 1])]
    return pts[:n]


# ---- brute force against whole verdicts --------------------------------------------------
@pytest.fixture(scope="module")
def pinwheel():
    path = PLANS / "square_pinwheel.json"
    plan = load_plan(path)
    return verify_plan_file(path, dtheta_deg=1.0), plan_waypoints(plan)


def test_certified_start_is_a_bounded_component_inside_the_reported_range(pinwheel):
    cert, wp = pinwheel
    assert cert.certified
    grid = voxel_grid(0.02, 0.0005, 40.0, 0.5)
    comp = component_of_goal(free_voxels([SQUARE], 0.0, wp[0], grid))
    assert not touches_border(comp)  # the voxel flood fill agrees: caged
    lo, hi = theta_range(comp, grid)
    vlo, vhi = cert.limit_orientations[0]
    assert vlo <= lo and hi <= vhi  # verifier's range contains the true one
    assert hi - lo > 0.5 * (vhi - vlo)  # and is not uselessly wide


def test_escape_verdict_is_a_real_escape():
    wp = plan_waypoints(load_plan(PLANS / "square_pinwheel_far.json"))
    grid = voxel_grid(0.05, 0.001, 20.0, 1.0)
    comp = component_of_goal(free_voxels([SQUARE], 0.0, wp[0], grid))
    assert touches_border(comp)


def test_forward_voxel_reach_stays_inside_the_limit_orientations(pinwheel):
    cert, wp = pinwheel
    grid = voxel_grid(0.012, 0.0005, 26.0, 0.5)
    reach = component_of_goal(free_voxels([SQUARE], 0.0, wp[0], grid))
    compared = 0
    for w in range(1, len(wp)):
        for s in np.linspace(0.0, 1.0, 11)[1:]:  # finger steps of 0.25 mm
            fingers = wp[w - 1] + s * (wp[w] - wp[w - 1])
            free = free_voxels([SQUARE], 0.0, fingers, grid)
            labels, _ = ndimage.label(free)
            grown = ndimage.binary_dilation(reach) & free
            keep = np.unique(labels[grown])
            reach = np.isin(labels, keep[keep > 0])
        if not reach.any():
            break  # the component is now thinner than a voxel
        assert not touches_border(reach)
        lo, hi = theta_range(reach, grid)
        vlo, vhi = cert.limit_orientations[w]
        assert vlo - 1e-9 <= lo and hi <= vhi + 1e-9, (w, lo, hi, vlo, vhi)
        compared += 1
    assert compared >= 3  # waypoints 2..4 at least; the last one may be below a voxel


@pytest.mark.parametrize("name", ["square_pinwheel.json", "t_grasp.json"])
def test_q0_samples_and_inner_box_are_free_and_caged(name):
    path = PLANS / name
    plan = load_plan(path)
    pieces, r, wp = plan_pieces(plan), plan_finger_radius(plan), plan_waypoints(plan)
    cert = verify_plan_file(path, dtheta_deg=1.0)
    assert cert.certified
    rng = np.random.default_rng(3)
    q = cert.sample_q0(400, rng)
    assert len(q) == 400
    assert not penetration(pieces, r, wp[0], q[:, 0], q[:, 1], q[:, 2]).any()
    box = cert.q0["inner_box"]
    bx = rng.uniform(*box["x"], 3000)
    by = rng.uniform(*box["y"], 3000)
    bt = np.radians(rng.uniform(*box["theta_deg"], 3000))
    corners = np.array(np.meshgrid(box["x"], box["y"], np.radians(box["theta_deg"]))).reshape(3, -1)
    bx, by, bt = (np.concatenate([a, c]) for a, c in zip((bx, by, bt), corners, strict=True))
    assert not penetration(pieces, r, wp[0], bx, by, bt).any()
    # Inside the caging component: same voxel label as the goal.
    grid = voxel_grid(0.02, 0.0005, 30.0, 0.5)
    comp = component_of_goal(free_voxels(pieces, r, wp[0], grid))
    assert not touches_border(comp)
    lo, hi = theta_range(comp, grid)
    vlo, vhi = cert.limit_orientations[0]
    assert vlo <= lo and hi <= vhi
    ix = np.rint((q[:, 0] + 0.02) / 0.0005).astype(int)
    iy = np.rint((q[:, 1] + 0.02) / 0.0005).astype(int)
    it = np.rint((np.degrees(q[:, 2]) + 30.0) / 0.5).astype(int)
    on = comp[ix, iy, it]
    # Nearest voxels of free poses can fall on an obstacle voxel at the very edge only.
    assert on.mean() > 0.97


def _random_case(seed):
    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0, 2 * np.pi, 6))
    radii = rng.uniform(0.03, 0.05, 6)
    pts = np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
    hull = shapely.MultiPoint(pts).convex_hull
    piece = np.asarray(hull.exterior.coords)[:-1]
    if Polygon(piece).exterior.is_ccw is False:
        piece = piece[::-1]
    ring = Polygon(piece).exterior
    fingers = []
    for s in (np.arange(4) + rng.uniform(-0.2, 0.2, 4)) / 4 + rng.uniform(0, 0.25):
        a = ring.interpolate(s % 1.0, normalized=True)
        b = ring.interpolate((s + 1e-4) % 1.0, normalized=True)
        t = np.array([b.x - a.x, b.y - a.y])
        n = np.array([t[1], -t[0]]) / np.linalg.norm(t)  # outward for a CCW ring
        fingers.append(np.array([a.x, a.y]) + n * rng.uniform(0.002, 0.012))
    return [piece], np.array(fingers)


@pytest.mark.parametrize("seed", range(8))
def test_random_cages_agree_with_a_voxel_flood_fill(seed):
    """Voxels under-estimate the component (they miss necks thinner than a voxel, seen in
    seed 3, where exact slices confirm the verifier's wider range), so only the sound
    direction is asserted in general: a verifier cage must be a voxel cage, with a wider θ
    range. For these seeds every verifier escape is also a voxel escape."""
    pieces, fingers = _random_case(seed)
    cert = verify_plan(
        pieces, 0.0, [fingers, fingers], dtheta_deg=1.0, theta_max_deg=60, eps_theta_deg=3
    )
    grid = voxel_grid(0.07, 0.0015, 60.0, 1.5)
    comp = component_of_goal(free_voxels(pieces, 0.0, fingers, grid))
    escapes = touches_border(comp)
    if cert.checks["caged_at_start"]:
        assert not escapes  # sound: a certified cage has no voxel escape
        lo, hi = theta_range(comp, grid)
        vlo, vhi = cert.limit_orientations[0]
        assert vlo <= lo and hi <= vhi
    else:
        assert any("escape" in r or "rotate" in r for r in cert.reasons)
        assert escapes  # and not uselessly conservative: the voxels escape too
