"""Certify a part catalogue: plan and verify every object, one plan file and one row each.

INPUT is a directory of object files, a YAML catalogue (NAME: {polygon: ...} or {pieces:
...}, at the top level or under `objects:`), or random:N:SEED (N random polygons like the
benchmark set's). Writes OUT_DIR/plans/NAME.json and OUT_DIR/results.csv (one row per
object, appended as it finishes). Runs on a local process pool, or as Ray tasks with
--ray. Exit 0 when every object is certified, 1 when any is not (bad objects included:
each has its row and reason), 2 for a bad INPUT or option, 130 when interrupted
(--resume continues).
"""

from __future__ import annotations

import argparse
import json
import sys

from certgrasp_ros.api import WIDEST_FIRST


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "input", metavar="INPUT", help="directory of object files, YAML catalogue, or random:N:SEED"
    )
    parser.add_argument(
        "-o",
        "--out",
        required=True,
        metavar="OUT_DIR",
        help="output directory (results.csv, plans/)",
    )
    parser.add_argument(
        "--theta",
        type=float,
        default=None,
        metavar="DEG",
        help="certified rotation range +-DEG (default: the widest of "
        + ", ".join(f"{t:g}" for t in WIDEST_FIRST)
        + " that certifies, "
        "as `certgrasp plan`)",
    )
    parser.add_argument(
        "--robot",
        default=None,
        metavar="NAME",
        help="plan with the robot's gripper constraints (config/NAME.yaml); "
        "certified only with an executable joint trajectory",
    )
    parser.add_argument(
        "--time-limit",
        type=float,
        default=60.0,
        metavar="S",
        help="planning limit per object and range (default 60)",
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="local worker processes (default: one per core); the planner's "
        "own parallelism fills the cores left",
    )
    parser.add_argument(
        "--ray",
        default=None,
        metavar="auto|ADDRESS",
        help="run as Ray tasks on a cluster: auto (the one running here), "
        "HOST:PORT or ray://HOST:PORT, or local (start one here); "
        "needs pip install '.[ray]'",
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue OUT_DIR: skip objects with a row (and its plan file)",
    )
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")


def main(args: argparse.Namespace) -> int:
    from pathlib import Path

    from certgrasp_ros.batch import BatchOptions, run_batch

    summary = run_batch(
        BatchOptions(
            input=args.input,
            out_dir=Path(args.out),
            theta_deg=args.theta,
            robot=args.robot,
            time_limit=args.time_limit,
            workers=args.workers,
            ray=args.ray,
            resume=args.resume,
        )
    )
    if args.json:
        print(json.dumps(summary.to_dict()))
    else:
        print(summary_text(summary, args.theta))
    if summary.interrupted:
        print(
            f"certgrasp batch: interrupted with {summary.to_dict()['done']}/"
            f"{summary.objects} objects done; run again with --resume to finish",
            file=sys.stderr,
        )
        return 130
    if summary.failed:
        print(
            f"certgrasp batch: {len(summary.failed)} of {summary.objects} objects not "
            f"certified (reasons in {summary.results})",
            file=sys.stderr,
        )
        return 1
    return 0


def summary_text(s, theta_deg: float | None) -> str:
    """The closing lines: certified count, times, throughput, where the results are."""
    at = f" at ±{theta_deg:g}°" if theta_deg is not None else ""
    lines = [
        f"certified {s.certified}/{s.objects}{at}"
        + (f" ({s.skipped} from the earlier run)" if s.skipped else "")
    ]
    if s.median_time_to_certified_s is not None:
        lines.append(
            f"time to certified: median {s.median_time_to_certified_s:.2f} s, "
            f"worst {s.worst_time_to_certified_s:.2f} s"
        )
    if s.planned_now:
        lines.append(
            f"planned {s.planned_now} objects in {s.elapsed_s:.1f} s: "
            f"{s.objects_per_minute:.2f} objects per minute on {s.runner}"
        )
    if s.dropped:
        lines.append(f"resume: dropped {s.dropped} incomplete line(s) of results.csv")
    for f in s.failed[:10]:
        lines.append(f"  not certified: {f['object']}: {f['reason']}")
    if len(s.failed) > 10:
        lines.append(f"  ... and {len(s.failed) - 10} more in {s.results}")
    lines.append(f"results: {s.results}")
    return "\n".join(lines)
