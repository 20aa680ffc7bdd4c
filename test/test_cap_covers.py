"""Cap covers: every triangulation of the loop, and the one the thin bar's 6-finger cage needs."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from certgrasp_ros.geometry.objects import load_object
from certgrasp_ros.planner import model as M
from certgrasp_ros.planner.candidates import grasp_candidates
from certgrasp_ros.planner.object_model import build_object_model
from certgrasp_ros.planner.program import LinearProgram, solve
from certgrasp_ros.planner.schedule import make_schedule

CATALAN = {4: 2, 5: 5, 6: 14, 7: 42, 8: 132}  # triangulations of a convex n-gon


def _is_triangulation(cover: list[tuple[int, int, int]], n: int) -> bool:
    """n - 2 triangles; each side of the polygon in one, each diagonal in two or none, and no
    two diagonals crossing."""
    if len(cover) != n - 2:
        return False
    edges: dict[frozenset, int] = {}
    for tri in cover:
        for a, b in itertools.combinations(tri, 2):
            edges[frozenset((a, b))] = edges.get(frozenset((a, b)), 0) + 1
    sides = {frozenset((i, (i + 1) % n)) for i in range(n)}
    if any(edges.get(s) != 1 for s in sides):
        return False
    diagonals = [tuple(sorted(e)) for e in edges if e not in sides]
    if any(edges[frozenset(d)] != 2 for d in diagonals):
        return False
    return not any(
        a < c < b < d or c < a < d < b for (a, b), (c, d) in itertools.combinations(diagonals, 2)
    )


@pytest.mark.parametrize("n", [6, 7, 8])
def test_every_triangulation_is_offered_once_fans_first(n):
    covers = M.cap_covers(n, every=True)
    assert len(covers) == CATALAN[n]
    assert len({frozenset(frozenset(t) for t in c) for c in covers}) == CATALAN[n]
    assert all(_is_triangulation(c, n) for c in covers)
    assert covers[:n] == [
        [(h, (h + j) % n, (h + j + 1) % n) for j in range(1, n - 1)] for h in range(n)
    ]


@pytest.mark.parametrize("n, hubs", [(4, 1), (4, 2), (5, 1), (5, 2)])
def test_small_loops_keep_to_their_fans(n, hubs):
    """Below 6 nodes every triangulation is a fan, and the cheap levels keep one."""
    assert M.cap_covers(n, hubs=hubs, every=True) == M.cap_covers(n, hubs=hubs)
    assert len(M.cap_covers(n, hubs=hubs)) == hubs
    assert all(_is_triangulation(c, n) for c in M.cap_covers(n, hubs=hubs))


def _bar_cap(every: bool) -> str:
    """The start fingers of a certified 6-finger thin-bar plan (cm; two under the bar, one
    at each end, two over it), capped at the level-1 cap of +-7.5 deg (12.4 deg)?"""
    om = build_object_model(load_object("thin_bar"), 0.004)
    cand = grasp_candidates(om.facets, 6, 1.0)[0]
    sch = make_schedule(math.radians(7.5), 3, cap_factor=1.25, cap_extra=math.radians(3.0))
    fingers = np.array(
        [[-3.28, -1.61], [3.28, -1.61], [6.49, -0.08], [5.10, 1.85], [-5.10, 1.85], [-6.49, -0.08]]
    ).T
    prog = LinearProgram()
    p = [prog.variable(f"p[{t}]", (2, 6)) for t in range(3)]
    loop = tuple(range(6))
    model = M.Miqp1(
        prog,
        p,
        sch,
        om,
        cand,
        loop=loop,
        pieces=[M.loop_nodes(loop, None, None, junctions=False), None],
    )
    M.add_convergence(
        model, M.ModelOptions(fingers=6, cap_hubs=6, every_cover=every, caps=(True, False))
    )
    for t in (0, 1):
        for i in range(6):
            prog.add_eq("fixed_fingers", p[t].col(i), fingers[:, i])
    return solve(prog, time_limit=30.0).status


def test_the_thin_bars_cage_is_capped_across_its_diagonal_and_by_no_fan():
    """Turned by 12.4 deg the bar covers one end's upper corner and the other end's lower
    one: no finger's C-obstacle meets every other pair (no fan), a diagonal cover exists."""
    assert _bar_cap(every=False) == "Infeasible"
    assert _bar_cap(every=True) == "Optimal"


def test_with_every_cover_both_ends_of_a_segment_share_the_choice():
    om = build_object_model(load_object("thin_bar"), 0.004)
    cand = grasp_candidates(om.facets, 6, 1.0)[0]
    sch = make_schedule(math.radians(7.5), 3)
    loop = tuple(range(6))
    nodes = M.loop_nodes(loop, None, None, junctions=False)
    for every, choices in ((False, 4), (True, 2)):  # (segment 0: 2 signs x 2 ends)
        prog = LinearProgram()
        p = [prog.variable(f"p[{t}]", (2, 6)) for t in range(3)]
        model = M.Miqp1(prog, p, sch, om, cand, loop=loop, pieces=[nodes, None])
        M.add_convergence(
            model, M.ModelOptions(fingers=6, cap_hubs=6, every_cover=every, caps=(True, False))
        )
        hubs = [b for b in prog.blocks if b.startswith("convergence.cap_hub")]
        assert len(hubs) == choices
        points = [b for b in prog.blocks if b.startswith("convergence.cap_point")]
        # one point per distinct triangle per cap: 20 triangles of a hexagon, 18 in its fans
        # (all but (0, 2, 4) and (1, 3, 5)), not one per fan triangle (6 x 4)
        assert len(points) == (20 if every else 18) * 4
