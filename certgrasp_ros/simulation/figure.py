"""The paper's fig. 13 for one plan: initial poses, final poses per strategy, error spread."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from certgrasp_ros.simulation.experiment import StrategyOutcome

_FLOOR_MM = 1e-4  # below the simulator's contact tolerance (1e-5 m) errors are resolution


def _outline(pieces: list, pose: np.ndarray) -> list[np.ndarray]:
    c, s = np.cos(pose[2]), np.sin(pose[2])
    rot = np.array([[c, -s], [s, c]])
    out = []
    for piece in pieces:
        v = np.asarray(piece, dtype=float) @ rot.T + pose[:2]
        out.append(np.vstack([v, v[:1]]))
    return out


def _draw_poses(ax, pieces, poses, color, alpha):
    for pose in poses:
        for ring in _outline(pieces, pose):
            ax.plot(ring[:, 0] * 100, ring[:, 1] * 100, color=color, alpha=alpha, lw=0.6)


def _draw_fingers(ax, waypoints, radius, color):
    import matplotlib.patches as mpatches

    wp = np.asarray(waypoints) * 100
    for i in range(wp.shape[1]):
        ax.plot(wp[:, i, 0], wp[:, i, 1], color=color, lw=1.0, marker=".", ms=3)
        ax.add_patch(mpatches.Circle(wp[-1, i], radius * 100, color=color, alpha=0.8))


def write_comparison_figure(path: str | Path, pieces: list, finger_radius: float,
                            initial_poses: np.ndarray, outcomes: list[StrategyOutcome],
                            title: str = "") -> None:
    """Left: initial poses; middle: final poses per strategy; right: L1 error box plot."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(outcomes)
    fig = plt.figure(figsize=(12.5, 4.5 if n == 1 else 3.8 * n))
    grid = fig.add_gridspec(n, 3, width_ratios=[1.1, 1.1, 1.0])
    ax0 = fig.add_subplot(grid[:, 0])
    _draw_poses(ax0, pieces, initial_poses, "0.45", 0.35)
    _draw_poses(ax0, pieces, [np.zeros(3)], "purple", 1.0)
    ax0.set_title(f"{len(initial_poses)} initial poses sampled in Q0")
    colors = ["tab:blue", "tab:red", "tab:green"]  # plan first, then the baseline(s)
    # view: the sampled object poses and every finger path, so a lost object cannot zoom out
    pts = [np.vstack(_outline(pieces, q)) for q in initial_poses]
    pts += [np.asarray(o.waypoints).reshape(-1, 2) for o in outcomes]
    pts = np.vstack(pts) * 100
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.08 * float(np.max(hi - lo))
    lo, hi = lo - pad, hi + pad
    ax0.set_xlim(lo[0], hi[0])
    ax0.set_ylim(lo[1], hi[1])
    for k, outcome in enumerate(outcomes):
        ax = fig.add_subplot(grid[k, 1], sharex=ax0, sharey=ax0)
        color = colors[k % len(colors)]
        _draw_poses(ax, pieces, [r.final_pose for r in outcome.results], "0.3", 0.35)
        _draw_poses(ax, pieces, [np.zeros(3)], "purple", 0.8)
        _draw_fingers(ax, outcome.waypoints, finger_radius, color)
        rate = outcome.success.mean() * 100
        centres = np.array([r.final_pose[:2] for r in outcome.results]) * 100
        off = int(np.sum(np.any((centres < lo) | (centres > hi), axis=1)))
        lost = f", {off} off the plot" if off else ""
        ax.set_title(f"{outcome.name}: final poses\n{rate:.0f}% within 1 mm / 1°{lost}",
                     fontsize=9)
    for ax in fig.axes:
        ax.set_aspect("equal")
        ax.set_xlabel("x [cm]")
        ax.set_ylabel("y [cm]")
    axe = fig.add_subplot(grid[:, 2])
    data = [np.maximum(o.errors["l1"] * 1e3, _FLOOR_MM) for o in outcomes]
    axe.boxplot(data, tick_labels=[o.name.replace(" ", "\n") for o in outcomes])
    for k, d in enumerate(data):
        jitter = np.random.default_rng(k).uniform(-0.12, 0.12, len(d))
        axe.plot(np.full(len(d), k + 1) + jitter, d, ".", ms=3, alpha=0.5,
                 color=colors[k % len(colors)])
    axe.set_yscale("log")
    axe.set_ylabel("L1 final-pose error |dx|+|dy|+l|dθ|  [mm]")
    axe.set_title(f"final-pose error\n(values < {_FLOOR_MM:g} mm drawn at {_FLOOR_MM:g})",
                  fontsize=9)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
