"""Draw a plan: object, finger paths, certified initial poses, C-space slice, limits.

Uses the plan's certificate when it has one (say --reverify to recompute it); otherwise the
verifier runs first. Writes a PNG (or any matplotlib format, by the file's extension).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from certgrasp_ros.errors import InputError
from certgrasp_ros.plan_file import load_plan, plan_finger_radius, plan_pieces, plan_waypoints


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("plan", help="plan JSON file")
    parser.add_argument("-o", "--output", required=True, help="image file to write (.png)")
    parser.add_argument("--samples", type=int, default=40,
                        help="certified initial poses to draw (default %(default)s)")
    parser.add_argument("--dtheta", type=float, default=0.5, metavar="DEG",
                        help="verifier orientation cell when it runs (default %(default)s)")
    parser.add_argument("--reverify", action="store_true",
                        help="run the verifier even if the plan carries a certificate")


def main(args: argparse.Namespace) -> int:
    if args.samples < 0 or args.samples > 5000:
        raise InputError(f"--samples must be between 0 and 5000, got {args.samples}")
    out = Path(args.output)
    if not out.parent.is_dir():
        raise InputError(f"output directory does not exist: {out.parent}")
    if out.suffix.lower() not in {".png", ".pdf", ".svg", ".jpg", ".jpeg"}:
        raise InputError(f"output must end in .png, .pdf, .svg or .jpg: {out.name}")
    plan = load_plan(args.plan)
    pieces, radius, wp = plan_pieces(plan), plan_finger_radius(plan), plan_waypoints(plan)
    draw_plan(plan, pieces, radius, wp, out, args.samples, reverify=args.reverify,
              dtheta_deg=args.dtheta)
    print(f"wrote {out}")
    return 0


def draw_plan(plan: dict, pieces, radius: float, wp: np.ndarray, out: Path, n_samples: int,
              reverify: bool = False, dtheta_deg: float = 0.5) -> dict:
    """Draw `plan` to `out`; returns the certificate dict that was shown."""
    from certgrasp_ros.plotting import save_plan_figure
    from certgrasp_ros.verifier import verify_plan
    from certgrasp_ros.verifier.cspace_cells import components, prepare_pieces, slice_obstacles

    rng = np.random.default_rng(0)
    stored = plan.get("certificate")
    layer_ranges = None
    if isinstance(stored, dict) and "certified" in stored and not reverify:
        cert = stored
        samples = _box_samples(cert, n_samples, rng)
    else:
        result = verify_plan(pieces, radius, wp, dtheta_deg=dtheta_deg)
        cert = result.to_dict()
        samples = result.sample_q0(n_samples, rng)
        if result.reach is not None:
            dth = math.radians(result.resolution["dtheta_deg"])
            layer_ranges = [(lr.layer.ta + 1, lr.layer.tb + 1, lr.k_range[0] * dth,
                             (lr.k_range[1] + 1) * dth) for lr in result.reach.layers]
    ps = prepare_pieces(pieces, radius, math.radians(0.5), math.radians(15))
    obstacles = slice_obstacles(ps, wp[0], 0.0)
    cage = next((h for h in components(obstacles).holes if h.covers(_origin())), None)
    footprints = None
    if plan.get("robot"):
        from certgrasp_ros.robot.footprint import plan_footprints

        footprints = plan_footprints(plan)
    save_plan_figure(out, pieces, radius, wp, cert, samples,
                     slice_data={"obstacles": obstacles, "cage": cage},
                     layer_ranges=layer_ranges, footprints=footprints)
    return cert


def _box_samples(cert: dict, n: int, rng: np.random.Generator) -> np.ndarray:
    from certgrasp_ros.plan_file import certified_box

    box = certified_box(cert)
    if not box or n == 0:
        return np.zeros((0, 3))
    return np.column_stack([rng.uniform(*box["x"], n), rng.uniform(*box["y"], n),
                            np.radians(rng.uniform(*box["theta_deg"], n))])


def _origin():
    from shapely.geometry import Point

    return Point(0.0, 0.0)
