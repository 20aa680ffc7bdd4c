"""First-order form closure LP on hand-picked contact sets (must-pass and must-fail)."""

import numpy as np
import pytest

from certgrasp_ros.verifier.form_closure import find_contacts, form_closure

SQUARE = np.array([[-0.05, -0.05], [0.05, -0.05], [0.05, 0.05], [-0.05, 0.05]])
L_SHAPE = [
    np.array([[0, 0], [0.06, 0], [0.06, 0.02], [0, 0.02]], float),
    np.array([[0, 0.02], [0.02, 0.02], [0.02, 0.06], [0, 0.06]], float),
]


def test_mirror_pinwheel_is_closed_with_positive_margin():
    d = 0.015
    fc = form_closure(
        [SQUARE], 0.0, np.array([[0.05, d], [d, 0.05], [-0.05, -d], [-d, -0.05]]), 5e-4
    )
    assert fc.closed and fc.margin == pytest.approx(0.25)
    assert fc.reason == ""


def test_rotational_pinwheel_turns_away():
    d = 0.015  # every torque has the same sign: the square can spin
    fc = form_closure(
        [SQUARE], 0.0, np.array([[0.05, d], [-d, 0.05], [-0.05, -d], [d, -0.05]]), 5e-4
    )
    assert not fc.closed and "cannot balance" in fc.reason


def test_concurrent_and_parallel_normals():
    mid = form_closure(
        [SQUARE], 0.0, np.array([[0.05, 0], [0, 0.05], [-0.05, 0], [0, -0.05]]), 5e-4
    )
    assert not mid.closed and "pass through one point" in mid.reason
    par = form_closure(
        [SQUARE], 0.0, np.array([[0.05, 0.02], [0.05, -0.02], [-0.05, 0.02], [-0.05, -0.02]]), 5e-4
    )
    assert not par.closed and "parallel" in par.reason


def test_fewer_than_four_contacts_and_contact_tolerance():
    fc = form_closure([SQUARE], 0.0, np.array([[0.05, 0.01], [0.0, 0.05], [-0.05, -0.01]]), 5e-4)
    assert not fc.closed and "only 3" in fc.reason
    far = np.array([[0.0515, 0.015], [0.015, 0.05], [-0.05, -0.015], [-0.015, -0.05]])
    assert not form_closure([SQUARE], 0.0, far, 5e-4).closed  # 1.5 mm away is no contact
    assert form_closure([SQUARE], 0.0, far, 2e-3).closed


def test_disc_finger_on_a_corner_pushes_along_the_diagonal():
    r = 0.004
    corner = np.array([0.05 + r / np.sqrt(2), 0.05 + r / np.sqrt(2)])
    (c,) = find_contacts([SQUARE], r, corner[None], 5e-4)
    np.testing.assert_allclose(c.normals[0], [1 / np.sqrt(2), 1 / np.sqrt(2)], atol=1e-9)


def test_point_finger_on_a_convex_vertex_is_judged_by_its_worst_normal():
    # Point fingers on the four corners: each could be pushed by either facet; choosing
    # all x-facets leaves y free, so it is not (certifiably) form closure.
    corners = SQUARE.copy()
    fc = form_closure([SQUARE], 0.0, corners, 5e-4)
    assert all(len(c.normals) == 2 for c in fc.contacts)
    assert not fc.closed


def test_point_finger_in_a_reflex_corner_touches_both_facets():
    (a, b) = find_contacts(L_SHAPE, 0.0, np.array([[0.02, 0.02]]), 1e-6)
    normals = sorted(map(tuple, np.round([a.normals[0], b.normals[0]], 9)))
    assert normals == [(0.0, 1.0), (1.0, 0.0)]
