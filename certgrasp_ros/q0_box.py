"""The box of initial poses a plan is asked to certify (`plan --q0`, the nodes' `q0_box`).

Its own module because four layers read it: the CLI and the nodes parse the text, the
planner models the box in the MIP, the verifier checks that Q0 contains it, and plan files
name it in their certificate. Units: x1, x2, y1, y2 in metres, th1, th2 in degrees.
"""

from __future__ import annotations

import math

from certgrasp_ros.errors import InputError


def check_q0_box(q0_box, theta: float | None = None) -> tuple[float, ...] | None:
    """The box as six floats (m, m, m, m, deg, deg), or InputError; None stays None. With
    `theta` (deg) its θ range must also lie within ±theta, the range a plan certifies."""
    if q0_box is None:
        return None
    try:
        box = tuple(float(v) for v in q0_box)
    except (TypeError, ValueError):
        raise InputError(
            f"q0_box must be six numbers x1,x2,y1,y2,th1,th2, got {q0_box!r}"
        ) from None
    if len(box) != 6 or not all(math.isfinite(v) for v in box):
        raise InputError(f"q0_box must be six finite numbers x1,x2,y1,y2,th1,th2, got {q0_box!r}")
    x1, x2, y1, y2, t1, t2 = box
    if not (x1 <= 0 <= x2 and y1 <= 0 <= y2 and t1 <= 0 <= t2):
        raise InputError(
            "the Q0 box must contain the goal (x1 <= 0 <= x2, y1 <= 0 <= y2, th1 <= 0 <= th2)"
        )
    if theta is not None and (t1 < -theta - 1e-9 or t2 > theta + 1e-9):
        raise InputError(
            f"--q0 θ range [{t1:g}, {t2:g}]° must lie within the certified "
            f"range ±{theta:g}° (--theta)"
        )
    return box


def parse_q0_box(text: str | None, theta: float | None = None) -> tuple[float, ...] | None:
    """A --q0 / q0_box text as (x1, x2, y1, y2 in m, th1, th2 in degrees), or InputError;
    here, not in a CLI module, because the nodes parse the same text. With `theta` (deg)
    its θ range must also lie within ±theta, the range a plan certifies."""
    if text is None:
        return None
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        vals = ()
    if len(vals) != 6:
        raise InputError(f"--q0 '{text}': expected six numbers x1,x2,y1,y2,th1,th2")
    return check_q0_box(vals, theta)


def box_text(box: tuple[float, ...]) -> str:
    """x [a, b] mm, y [c, d] mm, θ [e, f]° for a box in m, m, m, m, deg, deg."""
    x1, x2, y1, y2, t1, t2 = box
    return (
        f"x [{x1 * 1e3:g}, {x2 * 1e3:g}] mm, y [{y1 * 1e3:g}, {y2 * 1e3:g}] mm, θ [{t1:g}, {t2:g}]°"
    )
