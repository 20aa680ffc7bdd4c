"""The planner says where its time goes: per attempt (model rows, MILP, polish, verifier) and
before the first attempt (final grasps, loop orders); bench/bench_planner_stages.py adds
them up per object."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from certgrasp_ros import api
from certgrasp_ros.batch.results import plan_content
from certgrasp_ros.planner import PlanOptions

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def outcome():
    return api.plan("square", PlanOptions(time_limit=20.0, workers=1), theta_deg=10.0)


def test_every_attempt_times_its_stages_within_its_own_time(outcome):
    assert outcome.certified, outcome.reason
    attempts = outcome.result.attempts
    assert attempts
    for a in attempts:
        answered = a.status.lower() not in ("infeasible", "time limit reached")
        expected = {"build", "milp", "polish", "verify"} if answered else {"build", "milp"}
        assert expected <= set(a.stages), a.stages
        assert all(v >= 0.0 for v in a.stages.values())
        assert sum(a.stages.values()) == pytest.approx(a.solve_time_s, abs=1e-6)
    assert set(outcome.result.prep) == {"final_grasps", "lanes"}
    spent = sum(outcome.result.prep.values()) + sum(a.solve_time_s for a in attempts)
    assert spent <= outcome.result.total_time_s + 1e-6


def test_the_stage_benchmark_adds_the_stages_up_to_the_wall_time(monkeypatch):
    spec = importlib.util.spec_from_file_location(
        "bench_planner_stages", ROOT / "bench" / "bench_planner_stages.py"
    )
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    row = bench.measure("square", 10.0, 1, 20.0, None)
    assert row["certified"] and row["attempts"] >= 1
    parts = sum(row[s] for s in bench.STAGES) + row["other"]
    assert parts == pytest.approx(row["wall_s"])
    assert 0.0 <= row["other"] < row["wall_s"]
    assert "| square | yes |" in bench.table([row])


@pytest.mark.slow
def test_the_same_request_gives_the_same_plan_in_fresh_processes(tmp_path):
    """Two `certgrasp plan` processes with different hash seeds (set and dict orders of
    hashed keys differ between them) and two workers return the same plan file, timings
    aside: nothing in the model or the answer's choice depends on an iteration order."""
    import json
    import os
    import subprocess
    import sys

    plans = []
    for seed in ("1", "2"):
        out = tmp_path / f"plan_{seed}.json"
        env = dict(os.environ, PYTHONHASHSEED=seed)
        cmd = [sys.executable, "-m", "certgrasp_ros.cli.main", "plan", "square", "--theta", "10"]
        done = subprocess.run(cmd + ["--out", str(out)], env=env, capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
        plans.append(json.loads(out.read_text()))

    assert plan_content(plans[0]) == plan_content(plans[1])
    assert plans[0]["certificate"]["certified"] is True
