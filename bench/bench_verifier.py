"""Verifier speed on the hand-made plans (target: each decided in < 30 s on 2 cores).

    .venv/bin/python bench/bench_verifier.py [--dtheta 0.5] [--repeat 1]
Prints one line per plan: verdict, wall time, cells evaluated, time cells.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from certgrasp_ros.verifier import verify_plan_file

ROOT = Path(__file__).resolve().parents[1]
PLANS = sorted((ROOT / "test" / "data" / "plans").glob("*.json")) + [
    ROOT / "config" / "example_plan.json"
]
TARGET_S = 30.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dtheta", type=float, default=0.5)
    parser.add_argument("--max-finger-step", type=float, default=0.002)
    parser.add_argument("--repeat", type=int, default=1)
    args = parser.parse_args()
    worst = 0.0
    print(f"dtheta {args.dtheta} deg, max finger step {args.max_finger_step * 1e3:.1f} mm")
    for path in PLANS:
        best = float("inf")
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            cert = verify_plan_file(
                path, dtheta_deg=args.dtheta, max_finger_step=args.max_finger_step
            )
            best = min(best, time.perf_counter() - t0)
        worst = max(worst, best)
        verdict = "certified" if cert.certified else "not certified"
        why = "" if cert.certified else f" ({cert.reasons[0]})"
        print(
            f"{path.name:32s} {best:6.2f} s  cells {cert.stats['cells']:5d}  "
            f"time cells {cert.stats['time_intervals']:3d}  {verdict}{why}"
        )
    status = "OK" if worst < TARGET_S else "SLOW"
    print(f"worst {worst:.2f} s (target < {TARGET_S:.0f} s): {status}")
    return 0 if worst < TARGET_S else 1


if __name__ == "__main__":
    raise SystemExit(main())
