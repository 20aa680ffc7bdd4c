"""tools/search_start_cage.py scores start cages with the verifier (a development tool, but
the evidence in the README comes from it, so its score is tested)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from certgrasp_ros.geometry.objects import load_object
from certgrasp_ros.robot.demo_plans import pinwheel_plan

TOOL = Path(__file__).resolve().parents[1] / "tools" / "search_start_cage.py"


def _tool():
    spec = importlib.util.spec_from_file_location("search_start_cage", TOOL)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def square_case():
    """The tool, its scorer for the square and the certified pinwheel's start (Q0 +-6.5 deg)."""
    tool = _tool()
    square = load_object("square")
    start = np.asarray(
        pinwheel_plan(half_size=0.05, finger_radius=0.004, along=0.03)["waypoints"][0]
    )
    return tool, square, tool.Scorer(square, 0.004), start


def test_score_is_the_caged_goal_axis_range(square_case):
    _, _, score, start = square_case
    s = score(start)
    # the pinwheel's certified Q0 spans +-6.5 deg; its start cage holds the goal axis a few
    # degrees at least, and no more than the fingers 4 mm off the facets allow
    assert 2.0 <= s < 15.0
    assert s <= score.axis_free(start) + 0.1  # capped by the free axis (+ the tie-break)
    spread = start * 1.5  # fingers far out: the square escapes between them
    assert score(spread) == -1.0
    inside = start.copy()
    inside[0] = (0.0, 0.0)  # a finger in the object at the goal
    assert score.axis_free(inside) == 0.0 and score(inside) == -1.0


def test_a_climb_never_loses_score(square_case):
    tool, square, score, start = square_case
    space = tool.FreeFingers(start, tool.Polygon(square.pieces[0]))
    best, fingers = tool.climb(space, score, 30, np.random.default_rng(0), 0.004)
    assert best >= score(start) and space.feasible(fingers, 0.004)
