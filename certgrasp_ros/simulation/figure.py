"""Figures in the style of the paper's fig. 12 (convergence) and fig. 13 (vs. force closure).

Colours follow the paper: initial poses grey, goal purple, the certified finger trajectory
blue; the baseline is red. Lengths are drawn in centimetres, errors in the paper's L1 units
(mm + deg) on a log axis, floored at ``ERROR_FLOOR`` so exact convergence is visible.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from certgrasp_ros.simulation.experiment import StrategyOutcome

ERROR_FLOOR = 1e-4  # mm + deg; below this, errors are contact softness and numerics


def _outline(pieces: list, pose: np.ndarray) -> list[np.ndarray]:
    c, s = np.cos(pose[2]), np.sin(pose[2])
    rot = np.array([[c, -s], [s, c]])
    out = []
    for piece in pieces:
        v = np.asarray(piece, dtype=float) @ rot.T + pose[:2]
        out.append(np.vstack([v, v[:1]]))
    return out


def _draw_poses(ax, pieces, poses, color, alpha, lw=0.6):
    for pose in poses:
        for ring in _outline(pieces, pose):
            ax.plot(ring[:, 0] * 100, ring[:, 1] * 100, color=color, alpha=alpha, lw=lw)


def _draw_fingers(ax, waypoints, radius, color):
    import matplotlib.patches as mpatches

    wp = np.asarray(waypoints) * 100
    for i in range(wp.shape[1]):
        ax.plot(wp[:, i, 0], wp[:, i, 1], color=color, lw=1.0, marker=".", ms=3)
        ax.add_patch(mpatches.Circle(wp[-1, i], radius * 100, color=color, alpha=0.8))
        ax.add_patch(mpatches.Circle(wp[0, i], radius * 100, color=color, alpha=0.25))


def _limits(pieces, poses, waypoints_list):
    pts = [np.vstack(_outline(pieces, q)) for q in poses]
    pts += [np.asarray(w).reshape(-1, 2) for w in waypoints_list]
    pts = np.vstack(pts) * 100
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.08 * float(np.max(hi - lo))
    return lo - pad, hi + pad


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _convergence_axes(ax, pieces, radius, poses, outcome: StrategyOutcome):
    """Fig. 12 panel: initial poses grey, goal purple, fingers blue."""
    _draw_poses(ax, pieces, poses, "0.55", 0.3)
    _draw_poses(ax, pieces, [np.zeros(3)], "purple", 1.0, lw=1.4)
    _draw_fingers(ax, outcome.waypoints, radius, "tab:blue")
    lo, hi = _limits(pieces, poses, [outcome.waypoints])
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")


def write_convergence_figure(
    path: str | Path,
    pieces: list,
    finger_radius: float,
    initial_poses: np.ndarray,
    outcome: StrategyOutcome,
    title: str = "",
) -> None:
    """Left: initial poses and the finger trajectory; right: every final pose on the goal."""
    plt = _pyplot()
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(10, 4.8), sharex=True, sharey=True)
    _convergence_axes(ax0, pieces, finger_radius, initial_poses, outcome)
    ax0.set_title(
        f"{len(initial_poses)} initial poses sampled in Q0 (grey), goal (purple)", fontsize=9
    )
    _draw_poses(ax1, pieces, [t.final_pose for t in outcome.trials], "0.3", 0.3)
    _draw_poses(ax1, pieces, [np.zeros(3)], "purple", 0.9, lw=1.0)
    _draw_fingers(ax1, outcome.waypoints, finger_radius, "tab:blue")
    s = outcome.summary()
    ax1.set_title(
        f"final poses: {s['success_rate'] * 100:.0f}% within 2 mm / 1°\n"
        f"median L1 error {s['median_error_l1']:.2g} mm+deg, finger friction "
        f"{s['friction']:g}",
        fontsize=9,
    )
    ax1.set_aspect("equal")
    for ax in (ax0, ax1):
        ax.set_xlabel("x [cm]")
    ax0.set_ylabel("y [cm]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_comparison_figure(
    path: str | Path,
    pieces: list,
    finger_radius: float,
    initial_poses: np.ndarray,
    outcomes: list[StrategyOutcome],
    title: str = "",
) -> None:
    """Fig. 13: initial poses; final poses of baseline (top) and certified (bottom); errors."""
    plt = _pyplot()
    fig = plt.figure(figsize=(13, 7))
    grid = fig.add_gridspec(2, 3, width_ratios=[1.2, 1.0, 1.0])
    ax0 = fig.add_subplot(grid[:, 0])
    lo, hi = _initial_axes(ax0, pieces, initial_poses, outcomes)
    order = list(range(len(outcomes)))[::-1]  # baseline on top, as in the paper
    for row, k in enumerate(order):
        ax = fig.add_subplot(grid[row, 1], sharex=ax0, sharey=ax0)
        _final_axes(ax, pieces, finger_radius, outcomes[k], _outcome_color(k), (lo, hi))
    ax0.set_aspect("equal")
    ax0.set_xlabel("x [cm]")
    ax0.set_ylabel("y [cm]")
    _error_axes(fig.add_subplot(grid[:, 2]), outcomes, order)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _outcome_color(k: int) -> str:
    """Colour of outcomes[k]: the certified strategy (first) blue, the baseline red."""
    return {0: "tab:blue", 1: "tab:red"}.get(k, "tab:green")


def _initial_axes(ax, pieces, initial_poses, outcomes) -> tuple[np.ndarray, np.ndarray]:
    """Fig. 13 left: the initial poses and the goal, on limits that hold every strategy's
    fingers too (returned: the final-pose panels share them)."""
    _draw_poses(ax, pieces, initial_poses, "0.5", 0.3)
    _draw_poses(ax, pieces, [np.zeros(3)], "purple", 1.0, lw=1.4)
    ax.set_title(f"{len(initial_poses)} initial poses sampled in Q0", fontsize=10)
    lo, hi = _limits(pieces, initial_poses, [o.waypoints for o in outcomes])
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    return lo, hi


def _final_axes(ax, pieces, finger_radius, outcome: StrategyOutcome, color, limits) -> None:
    """Fig. 13 middle, one strategy: its final poses over the goal and its fingers; the
    title counts the poses whose centre lies outside the shared `limits` (lo, hi)."""
    lo, hi = limits
    _draw_poses(ax, pieces, [t.final_pose for t in outcome.trials], "0.3", 0.3)
    _draw_poses(ax, pieces, [np.zeros(3)], "purple", 0.9, lw=1.0)
    _draw_fingers(ax, outcome.waypoints, finger_radius, color)
    s = outcome.summary()
    centres = np.array([t.final_pose[:2] for t in outcome.trials]) * 100
    off = int(np.sum(np.any((centres < lo) | (centres > hi), axis=1)))
    ax.set_title(
        f"{outcome.name}: final poses, {s['success_rate'] * 100:.0f}% within "
        f"2 mm / 1°" + (f", {off} off the plot" if off else ""),
        fontsize=9,
    )
    ax.set_aspect("equal")
    ax.set_xlabel("x [cm]")


def _error_axes(ax, outcomes: list[StrategyOutcome], order: list[int]) -> None:
    """Fig. 13 right: each strategy's L1 final-pose errors, box plot and jittered points
    (seeded per strategy, so the figure is reproducible), on a log axis."""
    data = [np.maximum(outcomes[k].errors["l1"], ERROR_FLOOR) for k in order]
    labels = [outcomes[k].name.replace(" ", "\n", 1) for k in order]
    ax.boxplot(data, tick_labels=labels, showfliers=False)
    for pos, (k, d) in enumerate(zip(order, data, strict=True)):
        jitter = np.random.default_rng(k).uniform(-0.15, 0.15, len(d))
        ax.plot(
            np.full(len(d), pos + 1) + jitter,
            d,
            ".",
            ms=4,
            alpha=0.5,
            color=_outcome_color(k),
        )
    ax.axhline(3.0, color="0.5", ls=":", lw=1)  # 2 mm + 1 deg: just above success
    ax.set_yscale("log")
    ax.set_ylabel("final-pose error |dx| + |dy| [mm] + |dθ| [deg]")
    medians = ", ".join(
        f"{outcomes[k].name.split()[0]} {np.median(outcomes[k].errors['l1']):.2g}" for k in order
    )
    ax.set_title(
        f"L1 error; median {medians}\n(floor {ERROR_FLOOR:g}; dotted: 2 mm + 1°)", fontsize=8
    )


def write_benchmark_figure(path: str | Path, panels: list[tuple]) -> None:
    """Fig. 12 for several objects: panels = [(name, pieces, radius, poses, outcome)]."""
    plt = _pyplot()
    n = len(panels)
    cols = min(4, n)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.2 * rows), squeeze=False)
    for ax, (name, pieces, radius, poses, outcome) in zip(axes.ravel(), panels, strict=False):
        _convergence_axes(ax, pieces, radius, poses, outcome)
        s = outcome.summary()
        ax.set_title(f"{name}: {s['success_rate'] * 100:.0f}% of {s['trials']}", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    fig.suptitle(
        "initial poses in Q0 (grey) driven to the goal (purple) by the certified "
        "fingers (blue), MuJoCo, frictionless",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
