"""`certgrasp bench --robot`: a robot row counts as certified only with an executable
trajectory, and a bad robot name fails before any planning; `--q0` plans every object for
a box; `--fingers` and `--workers` reach the planner."""

from __future__ import annotations

import json

import pytest

from certgrasp_ros.cli.main import main

THETA = "7.5"  # the square certifies on YuMi at +-7.5 deg in seconds (+-10 deg: ~20 s)


def _bench_json(capsys, *extra: str, theta: str = THETA) -> dict:
    code = main(
        ["bench", "--objects", "square", "--theta", theta, "--json", "--plot", "none", *extra]
    )
    assert code == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.slow
def test_bench_with_robot_certifies_the_square_on_yumi(capsys):
    out = _bench_json(capsys, "--robot", "yumi")
    row = out["results"][0]
    assert out["robot"] == "yumi" and row["robot"] == "yumi"
    assert row["certified"], row["reason"]
    assert row["time_to_certified_s"] <= row["total_time_s"]
    lo, hi = row["theta_range_deg"]
    assert lo <= -float(THETA) + 1e-9 and hi >= float(THETA) - 1e-9


@pytest.mark.slow
def test_bench_with_robot_refuses_a_plan_without_trajectory(capsys, monkeypatch):
    from certgrasp_ros import api

    monkeypatch.setattr(
        api, "add_joint_trajectory", lambda plan, name: "joint yumi_joint_2_r beyond its limit"
    )
    row = _bench_json(capsys, "--robot", "yumi")["results"][0]
    assert not row["certified"] and row["time_to_certified_s"] is None
    assert "no executable joint trajectory: joint yumi_joint_2_r" in row["reason"]


def test_bench_rejects_an_unknown_robot_before_planning(capsys):
    assert main(["bench", "--objects", "square", "--robot", "r2d2", "--plot", "none"]) == 2
    err = capsys.readouterr().err
    assert "r2d2" in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow
def test_bench_with_a_q0_box_plans_for_it(capsys):
    out = _bench_json(capsys, "--q0=-0.002,0.002,-0.002,0.002,-10,10", theta="10")
    row = out["results"][0]
    assert out["q0"] == "-0.002,0.002,-0.002,0.002,-10,10"
    assert row["certified"], row["reason"]
    assert (
        main(
            [
                "bench",
                "--objects",
                "square",
                "--theta",
                "10",
                "--plot",
                "none",
                "--q0=-0.002,0.002,-0.002,0.002,-15,15",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "within the certified range ±10°" in err


def test_bench_plans_with_the_fingers_asked_for(capsys):
    for fingers, words in (("2", "at least 4 fingers"), ("0", "--fingers")):
        assert main(["bench", "--objects", "square", "--fingers", fingers, "--plot", "none"]) == 2
        err = capsys.readouterr().err
        assert words in err and len(err.strip().splitlines()) == 1


def test_workers_reach_the_planner_from_bench_and_plan(capsys, monkeypatch):
    from certgrasp_ros import api

    seen = []
    real = api.plan

    def spy(obj, options=None, **kwargs):
        seen.append(options.workers)
        return real(obj, options, **kwargs)

    monkeypatch.setattr(api, "plan", spy)
    out = _bench_json(capsys, "--workers", "1", theta="10")
    assert out["workers"] == 1 and out["results"][0]["certified"]
    assert main(["plan", "square", "--theta", "10", "--workers", "1"]) == 0
    assert seen == [1, 1]
    for verb in (["bench", "--objects", "square", "--plot", "none"], ["plan", "square"]):
        capsys.readouterr()
        assert main([*verb, "--workers", "0"]) == 2
        err = capsys.readouterr().err
        assert "--workers must be in [1, " in err and len(err.strip().splitlines()) == 1
