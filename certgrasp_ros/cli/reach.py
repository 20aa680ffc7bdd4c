"""Draw each arm's reach over the grasp plane (samples + convex region) to a PNG.

Top view in the grasp frame, the robot at the bottom: x (forward) up, y (left) to the left.
Dots are the sampled gripper centres reachable with vertical fingers for every yaw candidate,
on the plane and at the approach height; the outlines are the convex regions the planner uses.
`--recompute` samples again (tens of seconds) and refreshes the user cache; `--ship` also
rewrites the default shipped in config/ (do that after editing the URDF or the robot config).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from certgrasp_ros.errors import InputError

_COLOURS = ("tab:blue", "tab:orange")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--robot",
        default="yumi",
        help="robot name (config/<robot>.yaml) or a robot YAML file (default: yumi)",
    )
    parser.add_argument("-o", "--output", required=True, type=Path, help="PNG file to write")
    parser.add_argument(
        "--recompute",
        action="store_true",
        help="sample reachability again instead of using the cached regions",
    )
    parser.add_argument(
        "--ship",
        action="store_true",
        help="with --recompute: also write the regions to the package's config/ "
        "file named by the robot config (the default shipped with the package)",
    )


def main(args: argparse.Namespace) -> int:
    from certgrasp_ros.paths import config_path
    from certgrasp_ros.robot.config import load_robot_config
    from certgrasp_ros.robot.reach import (
        cache_dir,
        compute_reach_regions,
        reach_regions,
        write_reach_cache,
    )

    if args.ship and not args.recompute:
        raise InputError("--ship needs --recompute")
    from certgrasp_ros.file_io import check_output_file, write_with

    check_output_file(args.output, "-o", suffixes=(".png",))
    cfg = load_robot_config(args.robot)
    if cfg.reach is None:
        raise InputError(f"robot {cfg.name!r} has no 'reach' settings in its config")
    if args.recompute:
        t0 = time.perf_counter()
        regions = compute_reach_regions(cfg)
        seconds = time.perf_counter() - t0
        write_reach_cache(
            cfg, regions, cache_dir() / f"reach_{cfg.name}_{cfg.fingerprint()}.json", seconds
        )
        print(f"sampled reachability in {seconds:.1f} s")
        if args.ship:
            shipped = config_path(cfg.reach.cache)
            write_reach_cache(cfg, regions, shipped, seconds)
            print(f"wrote {shipped}")
    else:
        regions = reach_regions(cfg)
    write_with(args.output, lambda path: draw_reach(cfg, regions, path), what="-o")
    for name, region in regions.items():
        x_lo, y_lo = region.vertices.min(axis=0)
        x_hi, y_hi = region.vertices.max(axis=0)
        print(
            f"{name}: area {region.area:.4f} m^2, x {x_lo:+.3f}..{x_hi:+.3f} m, "
            f"y {y_lo:+.3f}..{y_hi:+.3f} m, {len(region.b)} half-planes"
        )
    print(f"wrote {args.output}")
    return 0


def draw_reach(cfg, regions: dict, output: Path) -> None:
    """Top view of the reach samples and regions (grasp frame)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from certgrasp_ros.robot.model import RobotModel

    robot = RobotModel(cfg)
    fig, ax = plt.subplots(figsize=(8.0, 5.0))
    for (name, region), colour in zip(regions.items(), _COLOURS, strict=False):
        gx, gy = np.meshgrid(region.grid_x, region.grid_y)
        ok = region.reachable
        ax.scatter(
            gy[ok],
            gx[ok],
            s=5,
            color=colour,
            alpha=0.35,
            linewidths=0,
            label=f"{name}: reachable samples",
        )
        poly = np.vstack([region.vertices, region.vertices[:1]])
        ax.plot(
            poly[:, 1],
            poly[:, 0],
            color=colour,
            lw=2,
            label=f"{name}: convex region ({region.area:.3f} m²)",
        )
    xs = (cfg.reach.x[0], cfg.reach.x[1], cfg.reach.x[1], cfg.reach.x[0], cfg.reach.x[0])
    ys = (cfg.reach.y[0], cfg.reach.y[0], cfg.reach.y[1], cfg.reach.y[1], cfg.reach.y[0])
    ax.plot(ys, xs, "k--", lw=0.8, label="sampled box")
    base = robot.oMgrasp.actInv(robot.oMbase.translation)
    ax.plot(base[1], base[0], "ks", ms=8, label=f"{cfg.base_frame} origin")
    ax.plot(0.0, 0.0, "k+", ms=14, mew=2, label="grasp frame (goal) origin")
    ax.set_xlabel("grasp frame y [m] (left is +y)")
    ax.set_ylabel("grasp frame x [m] (forward)")
    ax.invert_xaxis()
    ax.set_aspect("equal")
    ax.grid(True, lw=0.3)
    ax.set_title(
        f"{cfg.name}: gripper-centre reach, fingers vertical, "
        f"{len(cfg.yaw_candidates)} yaws, 0 and {cfg.approach_height * 100:.0f} cm up",
        fontsize=9,
    )
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    output.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(output, dpi=130, bbox_inches="tight")
    plt.close(fig)
