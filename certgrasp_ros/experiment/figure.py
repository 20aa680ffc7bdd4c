"""The experiment's picture, as the paper's Fig. 11: every run overlaid in the robot's frame.

Start poses grey (placements the executor refused red), final poses purple, the plan's
finger paths blue; centimetres in the robot's base frame (x away from the robot, y left).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from certgrasp_ros.simulation.figure import _draw_fingers, _draw_poses, _limits, _pyplot


def write_experiment_figure(
    path: str | Path, summary: dict, pieces: list, waypoints, finger_radius: float, goal, base_xy
) -> None:
    """waypoints in the goal frame; placements' start/final in the grasp frame."""
    from certgrasp_ros.experiment.placements import compose

    plt = _pyplot()
    base = np.array([float(base_xy[0]), float(base_xy[1]), 0.0])
    frame = compose(base, np.asarray(goal, float))  # goal frame in the robot's base frame

    def in_base(pose) -> np.ndarray:
        return compose(base, np.asarray(pose, float))

    wp = np.asarray(waypoints, float)
    c, s = np.cos(frame[2]), np.sin(frame[2])
    wp_base = wp @ np.array([[c, -s], [s, c]]).T + frame[:2]
    runs = summary["placements"]
    starts = [in_base(r["start"]) for r in runs if r["executed"]]
    refused = [in_base(r["start"]) for r in runs if not r["executed"]]
    finals = [in_base(r["final"]) for r in runs if r["executed"] and r.get("final")]
    fig, ax = plt.subplots(figsize=(6, 6))
    _draw_poses(ax, pieces, starts, "0.55", 0.8)
    _draw_poses(ax, pieces, refused, "tab:red", 0.7, lw=0.8)
    _draw_poses(ax, pieces, finals, "purple", 0.9, lw=1.0)
    _draw_fingers(ax, wp_base, finger_radius, "tab:blue")
    lo, hi = _limits(pieces, starts + refused + finals, [wp_base])
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x in the robot's base frame [cm]")
    ax.set_ylabel("y [cm]")
    rate = summary.get("success_rate")
    inside = sum(1 for r in runs if r["kind"] == "inside")
    ax.set_title(
        f"{summary['object']}"
        + (f", ±{summary['theta_deg']:g}°" if summary["theta_deg"] else "")
        + f", μ = {summary['friction']:g}: "
        + (f"{round(rate * inside)}/{inside} at the goal" if rate is not None else "no runs")
        + f"; {summary['outside_refused']}/{summary['outside']} outside refused",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
