"""Measure issue 7's targets in MuJoCo: certified plans, the force-closure baseline, friction.

Run: .venv/bin/python bench/bench_simulation.py [--trials N] [--seeds K] [--replan]
Plans: config/example_plan.json (the hand-made certified T), then the planner's plans in
bench/simulation_plans/ (the T at +-15 and +-22.5 deg, rpg01..rpg12 at +-15 deg; made with
`certgrasp plan NAME --theta DEG --out ...` when missing or with --replan). For every plan
the verifier certifies: N trials from its Q0, frictionless (timed: sampling, re-verification
and the trials), then the same poses with finger friction 0.2 and 0.5. For the three T plans:
certified vs. the force-closure baseline for K seeds (each seed: new poses; the baseline
grasp, the best-quality one, is the same for all). Writes bench/results/latest/simulation.json,
docs/simulation.png (fig. 13), docs/simulation_benchmark.png (fig. 12) and
docs/simulation_friction.png; prints tables.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from certgrasp_ros.errors import InputError
from certgrasp_ros.paths import config_path
from certgrasp_ros.simulation import (
    TrialOptions,
    compare_strategies,
    load_plan,
    run_strategy,
    sample_initial_poses,
)
from certgrasp_ros.simulation.figure import write_benchmark_figure, write_comparison_figure

ROOT = Path(__file__).resolve().parents[1]
PLANS = ROOT / "bench" / "simulation_plans"
# The T also at +-22.5 deg: what `certgrasp compare T` plans by default.
PLANNED = [("T", 15.0), ("T", 22.5)] + [(f"rpg{i:02d}", 15.0) for i in range(1, 13)]
FRICTIONS = (0.2, 0.5)


def plan_files(replan: bool) -> list[tuple[str, Path]]:
    """(label, plan file) for the example T and each planner plan (made when missing)."""
    out = [("T (example plan)", config_path("example_plan.json"))]
    PLANS.mkdir(parents=True, exist_ok=True)
    for name, theta in PLANNED:
        path = PLANS / f"{name}_{theta:g}.json"
        if replan or not path.exists():
            cmd = [
                str(Path(sys.executable).with_name("certgrasp")),
                "plan",
                name,
                "--theta",
                f"{theta:g}",
                "--out",
                str(path),
            ]
            subprocess.run(cmd, check=False, capture_output=True)
        if path.exists():
            out.append((f"{name} (planner, ±{theta:g}°)", path))
    return out


def row(outcome, seconds: float | None = None) -> dict:
    s = outcome.summary()
    keep = (
        "trials",
        "success_rate",
        "median_error_l1",
        "max_error_l1",
        "friction",
        "jammed",
        "immobilised",
        "success_and_immobilised",
        "max_penetration_mm",
    )
    out = {k: s[k] for k in keep}
    if seconds is not None:
        out["time_s"] = round(seconds, 2)
    return out


def machine() -> dict:
    import mujoco

    cpu = platform.processor()
    try:
        cpu = next(
            line.split(":", 1)[1].strip()
            for line in open("/proc/cpuinfo")
            if line.startswith("model name")
        )
    except (OSError, StopIteration):
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "mujoco": mujoco.__version__,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=100)
    parser.add_argument("--seeds", type=int, default=5, help="baseline seeds on the T")
    parser.add_argument("--replan", action="store_true")
    parser.add_argument(
        "--out", default=str(ROOT / "bench" / "results" / "latest" / "simulation.json")
    )
    args = parser.parse_args()
    results = {"machine": machine(), "trials": args.trials, "objects": [], "t_baseline": []}
    panels = []
    print(
        "plan | certified trials: success, median / max L1 (mm+deg), immobilised, jammed, "
        "time | mu=0.2 | mu=0.5"
    )
    plans = plan_files(args.replan)
    for label, path in plans:
        plan = load_plan(path)
        if plan.certificate.get("certified") is False:  # the planner wrote its best try
            print(f"{label} | not certified by the planner: skipped", flush=True)
            results["objects"].append({"plan": label, "certified": False})
            continue
        t0 = time.perf_counter()
        try:  # re-verifies: the example plan carries no certificate
            poses = sample_initial_poses(plan, args.trials, np.random.default_rng(0))
        except InputError as exc:
            print(f"{label} | {exc}: skipped", flush=True)
            results["objects"].append({"plan": label, "certified": False})
            continue
        outcome = run_strategy("certified", plan, plan.waypoints, poses)
        seconds = time.perf_counter() - t0
        entry = {
            "plan": label,
            "file": str(path.relative_to(ROOT)),
            "certified": True,
            "frictionless": row(outcome, seconds),
        }
        if not label.startswith("T (planner"):
            panels.append((label.split()[0], plan.pieces, plan.finger_radius, poses, outcome))
        texts = []
        for mu in FRICTIONS:
            rough = run_strategy("certified", plan, plan.waypoints, poses, friction=mu)
            entry[f"friction_{mu:g}"] = r = row(rough)
            bad = [i for i, t in enumerate(rough.trials) if t.jammed or not rough.success[i]]
            entry[f"friction_{mu:g}"]["failed_or_jammed_poses"] = [
                [round(float(v), 5) for v in poses[i]] for i in bad[:10]
            ]
            r["wedged"] = r["immobilised"] - r["success_and_immobilised"]  # held off goal
            texts.append(
                f"{r['success_rate'] * 100:.0f}%, jammed {r['jammed']}, "
                f"immobilised {r['immobilised']}, wedged {r['wedged']}, "
                f"max L1 {r['max_error_l1']:.3g}"
            )
        results["objects"].append(entry)
        f = entry["frictionless"]
        print(
            f"{label} | {f['success_rate'] * 100:.0f}% of {f['trials']}, "
            f"{f['median_error_l1']:.2g} / {f['max_error_l1']:.2g}, {f['immobilised']}, "
            f"{f['jammed']}, {seconds:.1f} s | " + " | ".join(texts),
            flush=True,
        )
    print(
        "\nT: certified vs force-closure baseline (searched grasp), seed: certified "
        "median L1 | baseline success, median, p90, max | median ratio"
    )
    for label, path in [(label, path) for label, path in plans if label.startswith("T ")]:
        plan = load_plan(path)
        for seed in range(args.seeds):
            t0 = time.perf_counter()
            poses, (cert, base) = compare_strategies(plan, args.trials, seed)
            seconds = time.perf_counter() - t0
            c, b = row(cert), row(base)
            b["p90_error_l1"] = base.summary()["p90_error_l1"]
            b["mean_error_l1"] = float(np.mean(base.errors["l1"]))
            c["mean_error_l1"] = float(np.mean(cert.errors["l1"]))
            ratio = b["median_error_l1"] / c["median_error_l1"]
            results["t_baseline"].append(
                {
                    "plan": label,
                    "seed": seed,
                    "certified": c,
                    "baseline": b,
                    "median_ratio": ratio,
                    "time_s": round(seconds, 1),
                }
            )
            print(
                f"{label} seed {seed}: {c['median_error_l1']:.2g} | "
                f"{b['success_rate'] * 100:.0f}%, {b['median_error_l1']:.2g}, "
                f"{b['p90_error_l1']:.3g}, {b['max_error_l1']:.3g} | {ratio:.1f}x "
                f"({seconds:.1f} s)",
                flush=True,
            )
            if label.startswith("T (example") and seed == 0:
                write_comparison_figure(
                    ROOT / "docs" / "simulation.png",
                    plan.pieces,
                    plan.finger_radius,
                    poses,
                    [cert, base],
                    title=f"T (config/example_plan.json): {args.trials} "
                    "initial poses in Q0, MuJoCo, frictionless",
                )
    print(
        "\nquasi-static check, T example plan, 50 poses (seed 0): finger speed -> success "
        "certified / baseline, baseline median L1"
    )
    results["speed_check"] = []
    plan = load_plan(plans[0][1])
    for speed in (0.005, 0.01, 0.02, 0.04):
        _, (cert, base) = compare_strategies(plan, 50, 0, trial_options=TrialOptions(speed=speed))
        c, b = row(cert), row(base)
        results["speed_check"].append({"speed_mm_s": speed * 1e3, "certified": c, "baseline": b})
        print(
            f"{speed * 1e3:g} mm/s: {c['success_rate'] * 100:.0f}% / "
            f"{b['success_rate'] * 100:.0f}%, {b['median_error_l1']:.2g}",
            flush=True,
        )
    if panels:
        write_benchmark_figure(ROOT / "docs" / "simulation_benchmark.png", panels)
    write_friction_figure(results["objects"], ROOT / "docs" / "simulation_friction.png")
    Path(args.out).write_text(json.dumps(results, indent=1))
    print(f"\nwrote {args.out}; machine: {results['machine']}")


def write_friction_figure(entries: list[dict], path: Path) -> None:
    """Success rate and jammed trials per plan at finger friction 0, 0.2, 0.5."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    entries = [e for e in entries if e.get("certified")]
    if not entries:
        return
    names = [e["plan"].split(" (")[0] + (" ex." if "example" in e["plan"] else "") for e in entries]
    keys = ["frictionless"] + [f"friction_{mu:g}" for mu in FRICTIONS]
    x = np.arange(len(entries))
    fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
    for k, key in enumerate(keys):
        mu = entries[0][key]["friction"]
        shift = x + (k - 1) * 0.27
        axes[0].bar(
            shift, [100 * e[key]["success_rate"] for e in entries], 0.27, label=f"μ = {mu:g}"
        )
        axes[1].bar(shift, [e[key]["trials"] - e[key]["immobilised"] for e in entries], 0.27)
        axes[2].bar(shift, [e[key]["jammed"] for e in entries], 0.27)
    axes[0].set_ylabel("success [%]\n(2 mm / 1°)")
    axes[0].legend(fontsize=8, ncol=3, loc="lower right")
    axes[1].set_ylabel("not immobilised\n(trials)")
    axes[2].set_ylabel("jammed\n(trials)")
    axes[2].set_xticks(x, names, rotation=45)
    fig.suptitle(
        "certified plans with finger-object friction (MuJoCo, same initial poses)", fontsize=10
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
