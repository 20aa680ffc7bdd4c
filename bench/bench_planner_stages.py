"""Where the planner's time goes, per object: the stages of one `api.plan` call.

    .venv/bin/python bench/bench_planner_stages.py [--theta 15] [--workers 1]
        [--objects T,rpg01,...] [--time-limit 60] [--robot yumi] [--json FILE]

Per object: the wall time of the call and its parts. `final_grasps` (form-closure
candidates and, with a robot, the grippers' filter) and `lanes` (caging-loop orders and
their ranking) run once before the first attempt; `build` (the MIQP1 rows), `milp`
(HiGHS), `polish` (the QP with the paper's cost) and `verify` (the independent verifier)
are summed over every attempt. `other` is the wall time none of these account for
(process start-up of the workers, scheduling, the certificate's write-up); with more
than one worker the attempts overlap and the stages can sum to more than the wall time,
so the table is meant for `--workers 1`.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

STAGES = ("final_grasps", "lanes", "build", "milp", "polish", "verify")


def measure(
    name: str,
    theta: float,
    workers: int,
    time_limit: float,
    robot: str | None,
    plans: Path | None = None,
) -> dict:
    """One planning call of `name`, timed by stage (seconds); its plan file goes to
    `plans`/NAME.json when a directory is given and a plan came out."""
    from certgrasp_ros import api
    from certgrasp_ros.planner import PlanOptions

    t0 = time.perf_counter()
    outcome = api.plan(
        name, PlanOptions(workers=workers, time_limit=time_limit), theta_deg=theta, robot=robot
    )
    wall = time.perf_counter() - t0
    res = outcome.result
    if plans is not None and res.waypoints is not None:
        (plans / f"{name}.json").write_text(json.dumps(outcome.plan, indent=1) + "\n")
    row = {"object": name, "certified": outcome.certified, "wall_s": wall}
    row.update({stage: res.prep.get(stage, 0.0) for stage in STAGES[:2]})
    for stage in STAGES[2:]:
        row[stage] = sum(a.stages.get(stage, 0.0) for a in res.attempts)
    row["other"] = wall - sum(row[stage] for stage in STAGES)
    row["attempts"] = len(res.attempts)
    return row


def table(rows: list[dict]) -> str:
    """A markdown table, one row per object and a median row."""
    cols = ("wall_s", *STAGES, "other")
    lines = [
        "| object | certified | attempts | " + " | ".join(cols) + " |",
        "|---|---|---|" + "---|" * len(cols),
    ]
    for r in rows:
        cells = " | ".join(f"{r[c]:.2f}" for c in cols)
        lines.append(
            f"| {r['object']} | {'yes' if r['certified'] else 'no'} | {r['attempts']} | {cells} |"
        )
    med = " | ".join(f"{statistics.median(r[c] for r in rows):.2f}" for c in cols)
    lines.append(f"| median | {sum(r['certified'] for r in rows)}/{len(rows)} | | {med} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from certgrasp_ros.cli.bench import machine
    from certgrasp_ros.geometry.objects import benchmark_names

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--theta", type=float, default=15.0, help="range ±DEG (default 15)")
    parser.add_argument("--workers", type=int, default=1, help="attempts at once (default 1)")
    parser.add_argument("--objects", default=None, help="comma-separated (default: all 13)")
    parser.add_argument("--time-limit", type=float, default=60.0, help="s per object")
    parser.add_argument("--robot", default=None, help="plan with this robot's grippers")
    parser.add_argument("--json", type=Path, default=None, help="also write the rows here")
    parser.add_argument("--plans", type=Path, default=None, help="write each plan file here")
    args = parser.parse_args(argv)
    if args.workers < 1 or not (0 < args.theta < 60) or not args.time_limit > 0:
        print(
            "bench_planner_stages: --workers >= 1, 0 < --theta < 60, --time-limit > 0",
            file=sys.stderr,
        )
        return 2
    names = args.objects.split(",") if args.objects else benchmark_names()
    if args.plans is not None:
        args.plans.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in names:
        rows.append(
            measure(name, args.theta, args.workers, args.time_limit, args.robot, args.plans)
        )
        r = rows[-1]
        print(
            f"{name}: {'certified' if r['certified'] else 'not certified'} in {r['wall_s']:.2f} s",
            file=sys.stderr,
            flush=True,
        )
    print(table(rows))
    if args.json:
        args.json.write_text(
            json.dumps(
                {
                    "machine": machine(),
                    "command": "bench/bench_planner_stages.py " + " ".join(argv or sys.argv[1:]),
                    "rows": rows,
                },
                indent=1,
            )
            + "\n"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
