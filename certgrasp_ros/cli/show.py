"""Draw a plan: object, finger paths, certified initial poses, C-space slice, limits.

The verdict drawn is the independent verifier's, computed from the plan's object, finger
radius and waypoints every time: a certificate stored in the file is never trusted (it is
only text, and may be stale or edited). Writes a PNG (or .pdf, .svg, .jpg, by the file's
extension); the output is checked before the verifier runs.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from certgrasp_ros.errors import InputError
from certgrasp_ros.file_io import check_output_file, write_with
from certgrasp_ros.plan_file import (
    load_plan,
    plan_finger_radius,
    plan_pieces,
    plan_waypoints,
    requested_box,
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("plan", help="plan JSON file")
    parser.add_argument("-o", "--output", required=True, help="image file to write (.png)")
    parser.add_argument(
        "--samples",
        type=int,
        default=40,
        help="certified initial poses to draw (default %(default)s)",
    )
    parser.add_argument(
        "--dtheta",
        type=float,
        default=0.5,
        metavar="DEG",
        help="verifier orientation cell when it runs (default %(default)s)",
    )
    parser.add_argument(
        "--reverify", action="store_true", help="accepted for old scripts: the verifier always runs"
    )


def main(args: argparse.Namespace) -> int:
    if args.samples < 0 or args.samples > 5000:
        raise InputError(f"--samples must be between 0 and 5000, got {args.samples}")
    out = Path(args.output)
    if not out.parent.is_dir():
        raise InputError(f"output directory does not exist: {out.parent}")
    check_output_file(out, "-o", suffixes=(".png", ".pdf", ".svg", ".jpg", ".jpeg"))
    plan = load_plan(args.plan)
    pieces, radius, wp = plan_pieces(plan), plan_finger_radius(plan), plan_waypoints(plan)
    if not (math.isfinite(args.dtheta) and 0.05 <= args.dtheta <= 5.0):
        raise InputError(f"--dtheta must be in [0.05, 5] degrees, got {args.dtheta}")
    cert = draw_plan(plan, pieces, radius, wp, out, args.samples, dtheta_deg=args.dtheta)
    verdict = "CERTIFIED" if cert["certified"] else "NOT CERTIFIED"
    print(f"wrote {out} ({verdict} by the verifier)")
    return 0


def draw_plan(
    plan: dict,
    pieces,
    radius: float,
    wp: np.ndarray,
    out: Path,
    n_samples: int,
    dtheta_deg: float = 0.5,
) -> dict:
    """Draw `plan` to `out` with a fresh certificate; returns the certificate dict shown.

    The requested Q0 box of the stored certificate (`plan --q0`), if any, is checked again,
    so that the picture shows the box the plan was made for only when the verifier holds it.
    """
    from certgrasp_ros.plotting import save_plan_figure
    from certgrasp_ros.verifier import verify_plan
    from certgrasp_ros.verifier.cspace_cells import components, prepare_pieces, slice_obstacles

    rng = np.random.default_rng(0)
    layer_ranges = None
    result = verify_plan(
        pieces, radius, wp, dtheta_deg=dtheta_deg, q0_box=requested_box(plan.get("certificate"))
    )
    cert = result.to_dict()
    samples = result.sample_q0(n_samples, rng)
    if result.reach is not None:
        dth = math.radians(result.resolution["dtheta_deg"])
        layer_ranges = [
            (lr.layer.ta + 1, lr.layer.tb + 1, lr.k_range[0] * dth, (lr.k_range[1] + 1) * dth)
            for lr in result.reach.layers
        ]
    ps = prepare_pieces(pieces, radius, math.radians(0.5), math.radians(15))
    obstacles = slice_obstacles(ps, wp[0], 0.0)
    cage = next((h for h in components(obstacles).holes if h.covers(_origin())), None)
    footprints = None
    if plan.get("robot"):
        from certgrasp_ros.robot.footprint import plan_footprints

        footprints = plan_footprints(plan)
    write_with(
        out,
        save_plan_figure,
        pieces,
        radius,
        wp,
        cert,
        samples,
        what="-o",
        slice_data={"obstacles": obstacles, "cage": cage},
        layer_ranges=layer_ranges,
        footprints=footprints,
    )
    return cert


def _origin():
    from shapely.geometry import Point

    return Point(0.0, 0.0)
