"""`certgrasp batch`: a catalogue with malformed objects gives one failure row each and exit
1, the same catalogue as Ray tasks gives the same rows and plans, a worker that dies has its
object planned once more (then a failure row), and results.csv survives a partial line.

The objects are rectangles the planner certifies with its first MILP at ±10° (about a
second each), so the plans do not depend on how loaded the machine is.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import socket
import sys
from pathlib import Path

import pytest
import yaml

from certgrasp_ros.batch import BatchOptions, run_batch
from certgrasp_ros.batch.catalogue import load_catalogue, random_catalogue
from certgrasp_ros.batch.job import run_job
from certgrasp_ros.batch.results import COLUMNS, plan_content, read_existing
from certgrasp_ros.cli.main import main
from certgrasp_ros.errors import InputError

SIZES = [(10, 10), (11, 11), (12, 12), (12, 10), (11, 9), (12, 8), (11, 8)]  # cm
MALFORMED = {
    "bowtie": ({"polygon": [[0, 0], [0.1, 0.1], [0.1, 0], [0, 0.1]]}, "self-intersecting"),
    "millimetres": ({"polygon": [[0, 0], [100, 0], [100, 100], [0, 100]]}, "units are metres"),
    "no_geometry": ({"finger_radius": 0.004}, "exactly one of 'polygon' or 'pieces'"),
}
ARGS = ["--theta", "10", "--time-limit", "30"]  # slack: a timed-out attempt changes the row


def rectangle(w_cm: float, h_cm: float) -> dict:
    w, h = w_cm / 200.0, h_cm / 200.0
    return {"polygon": [[-w, -h], [w, -h], [w, h], [-w, h]]}


def write_catalogue(path: Path, sizes=SIZES, malformed=MALFORMED) -> Path:
    objects = {f"rect{w}x{h}": rectangle(w, h) for w, h in sizes}
    objects.update({name: entry for name, (entry, _) in malformed.items()})
    path.write_text(yaml.safe_dump({"objects": objects}))
    return path


def read_rows(out: Path) -> list[dict]:
    with open(out / "results.csv", newline="") as f:
        return list(csv.DictReader(f))


def plans(out: Path, rows: list[dict]) -> dict[str, dict]:
    return {
        r["object"]: plan_content(json.loads((out / r["plan_file"]).read_text()))
        for r in rows
        if r["plan_file"]
    }


@pytest.fixture(scope="module")
def local_batch(tmp_path_factory):
    """The 10-object catalogue planned by two local workers through the CLI."""
    tmp = tmp_path_factory.mktemp("batch")
    catalogue = write_catalogue(tmp / "catalogue.yaml")
    out = tmp / "local"
    import io
    from contextlib import redirect_stderr, redirect_stdout

    stdout, stderr = io.StringIO(), io.StringIO()
    with redirect_stdout(stdout), redirect_stderr(stderr):
        code = main(["batch", str(catalogue), "-o", str(out), "--workers", "2", *ARGS])
    return catalogue, out, code, stdout.getvalue(), stderr.getvalue()


@pytest.mark.slow
def test_malformed_objects_get_a_row_each_and_exit_1(local_batch):
    _, out, code, stdout, stderr = local_batch
    assert code == 1
    assert "Traceback" not in stderr and "Traceback" not in stdout
    assert "3 of 10 objects not certified" in stderr.strip().splitlines()[-1]
    rows = read_rows(out)
    assert len(rows) == 10 and len({r["object"] for r in rows}) == 10
    by_name = {r["object"]: r for r in rows}
    for name, (_, why) in MALFORMED.items():
        row = by_name[name]
        assert row["certified"] == "false" and why in row["reason"] and not row["plan_file"]
    good = [r for r in rows if r["object"] not in MALFORMED]
    assert len(good) == 7
    for row in good:
        assert row["certified"] == "true", row["reason"]
        assert row["plan_file"] == f"plans/{row['object']}.json"
        assert (out / row["plan_file"]).is_file()
        assert float(row["q0_theta_min_deg"]) <= -10 and float(row["q0_theta_max_deg"]) >= 10
        assert float(row["box_x_min_m"]) < float(row["box_x_max_m"])
        assert 0 < float(row["time_to_certified_s"]) <= float(row["total_time_s"])
        assert row["solver"] == "highs" and row["theta_deg"] == "10.0"
    assert "certified 7/10 at ±10°" in stdout and "objects per minute" in stdout
    from certgrasp_ros.verifier import verify_plan_file

    assert verify_plan_file(out / good[0]["plan_file"]).certified


@pytest.fixture(scope="module")
def unplannable_batch(tmp_path_factory):
    """A finished batch of malformed objects only: rows and settings on disk as any
    batch leaves them, written without planning (no object needs a worker)."""
    tmp = tmp_path_factory.mktemp("unplannable")
    catalogue = write_catalogue(tmp / "catalogue.yaml", sizes=[])
    out = tmp / "out"
    import io
    from contextlib import redirect_stderr, redirect_stdout

    with redirect_stdout(io.StringIO()), redirect_stderr(io.StringIO()):
        code = main(["batch", str(catalogue), "-o", str(out), *ARGS])
    assert code == 1 and len(read_rows(out)) == len(MALFORMED)
    return catalogue, out


def test_existing_results_need_resume(unplannable_batch, capsys):
    """The settings are checked before anything is planned: a batch whose rows needed no
    planning tests them as well as a planned one."""
    catalogue, out = unplannable_batch
    assert main(["batch", str(catalogue), "-o", str(out), *ARGS]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--resume" in err[0]
    # resumed with another range: refused, not mixed into one results file
    assert (
        main(
            [
                "batch",
                str(catalogue),
                "-o",
                str(out),
                "--resume",
                "--theta",
                "15",
                "--time-limit",
                "10",
            ]
        )
        == 2
    )
    assert "other settings" in capsys.readouterr().err


@pytest.fixture(scope="module")
def markers(tmp_path_factory):
    """Where `dies_once` marks the objects it killed a worker for: set before Ray starts,
    so its workers inherit it."""
    path = tmp_path_factory.mktemp("markers")
    os.environ["CERTGRASP_TEST_MARKERS"] = str(path)
    yield path
    del os.environ["CERTGRASP_TEST_MARKERS"]


@pytest.fixture(scope="module")
def ray_session(markers):
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])  # for dies_once
    yield ray
    ray.shutdown()


@pytest.mark.slow
def test_ray_gives_the_local_rows_and_plans(local_batch, ray_session, tmp_path, capsys):
    """Five of the local batch's rectangles and its malformed objects as Ray tasks. Not
    rect11x11: its model is the smallest, so its QP polish has the smallest HiGHS time
    budget (past it ProxQP answers, with an optimum that differs in the last digits), and
    on a loaded machine that budget, not the runner, can decide the plan."""
    local_catalogue, local_out, *_ = local_batch
    five = [size for size in SIZES if size != (11, 11)][:5]
    catalogue = write_catalogue(tmp_path / "five.yaml", sizes=five)
    out = tmp_path / "ray"
    assert main(["batch", str(catalogue), "-o", str(out), "--ray", "auto", *ARGS]) == 1
    assert "Ray tasks" in capsys.readouterr().out
    ray_rows = read_rows(out)
    names = {r["object"] for r in ray_rows}
    local_rows = [r for r in read_rows(local_out) if r["object"] in names]
    assert len(ray_rows) == len(local_rows) == 8
    timing = ("time_to_certified_s", "total_time_s")

    def same(rows, source):  # a reason may name the catalogue file
        return sorted(
            tuple(r[c].replace(str(source), "CATALOGUE") for c in COLUMNS if c not in timing)
            for r in rows
        )

    # the certified set, the reasons, Q0 and the plan files
    assert same(ray_rows, catalogue) == same(local_rows, local_catalogue)
    ray_plans, local_plans = plans(out, ray_rows), plans(local_out, local_rows)
    assert len(ray_plans) == 5
    differ = {
        name: (ray_plans[name]["solver"], local_plans[name]["solver"])
        for name in ray_plans
        if ray_plans[name] != local_plans.get(name)
    }
    assert not differ


def dies_once(name: str, obj, settings):
    """run_job, but the process running it is SIGKILLed the first time for *_once objects
    and every time for *_always ones (a marker file remembers the first time)."""
    marker = Path(os.environ["CERTGRASP_TEST_MARKERS"]) / name
    if name.endswith("_always") or not marker.exists():
        marker.touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return run_job(name, obj, settings)


@pytest.mark.parametrize("runner", ["local", "ray"])
@pytest.mark.slow
def test_a_worker_that_dies_reruns_its_object_once(runner, request, markers, tmp_path):
    if runner == "ray":
        request.getfixturevalue("ray_session")
    once, always = f"rect12_{runner}_once", f"rect11_{runner}_always"
    catalogue = tmp_path / "c.yaml"
    catalogue.write_text(yaml.safe_dump({once: rectangle(12, 12), always: rectangle(11, 11)}))
    summary = run_batch(
        BatchOptions(
            str(catalogue),
            tmp_path / "out",
            theta_deg=10,
            time_limit=10,
            workers=2 if runner == "local" else None,
            ray="auto" if runner == "ray" else None,
            progress=False,
        ),
        job_fn=dies_once,
    )
    rows = {r["object"]: r for r in read_rows(tmp_path / "out")}
    assert (markers / once).exists()  # its first worker was killed
    assert rows[once]["certified"] == "true", rows[once]["reason"]
    assert rows[always]["certified"] == "false"
    reason = rows[always]["reason"]
    if runner == "local":
        assert "died twice" in reason and "SIGKILL" in reason
    else:
        assert "re-run" in reason and "WorkerCrashedError" in reason
    assert summary.certified == 1 and len(summary.failed) == 1


def test_resume_drops_a_partial_line_and_rows_without_their_plan(tmp_path):
    out = tmp_path / "out"
    (out / "plans").mkdir(parents=True)
    (out / "plans" / "a.json").write_text("{}")
    header = ",".join(COLUMNS)
    row_a = "a,true,,10.0,1.0,1.0,-10,10,0,0.001,0,0.001,-5,5,highs,plans/a.json"
    row_b = "b,true,,10.0,1.0,1.0,-10,10,0,0.001,0,0.001,-5,5,highs,plans/b.json"  # no plan
    row_c = 'c,false,"bad, really",10.0,,,,,,,,,,,,'
    (out / "results.csv").write_text(f"{header}\n{row_a}\n{row_b}\n{row_c}\nd,tr")
    existing = read_existing(out)
    assert set(existing.rows) == {"a", "c"} and existing.dropped == 2
    assert existing.rows["c"]["reason"] == "bad, really"
    assert (out / "results.csv").read_text() == f"{header}\n{row_a}\n{row_c}\n"


def test_random_catalogue_is_reproducible_and_checked():
    first, again = random_catalogue("random:4:7"), load_catalogue("random:6:7")
    assert [e.name for e in first] == ["rand7_000", "rand7_001", "rand7_002", "rand7_003"]
    for a, b in zip(first, again, strict=False):  # object k does not depend on N
        assert a.error == "" and a.name == b.name
        assert [p.tolist() for p in a.obj.pieces] == [p.tolist() for p in b.obj.pieces]
        assert 0.08 <= a.obj.diameter <= 0.13
    assert [len(e.obj.polygon.exterior.coords) - 1 for e in first] == [4, 5, 6, 4]
    assert (
        first[0].obj.pieces[0].tolist() != random_catalogue("random:1:8")[0].obj.pieces[0].tolist()
    )
    for bad in ("random:0:1", "random:x:1", "random:3", "random:3:-1"):
        with pytest.raises(InputError, match="random:N:SEED|N must be"):
            load_catalogue(bad)
    with pytest.raises(InputError, match="no such directory"):
        load_catalogue("/nonexistent/catalogue")


def test_a_directory_catalogue_names_objects_by_file(tmp_path):
    (tmp_path / "plate.yaml").write_text(yaml.safe_dump(rectangle(10, 8)))
    (tmp_path / "bar.json").write_text(json.dumps(rectangle(12, 1.5)))
    (tmp_path / "bad.yaml").write_text("polygon: [[0, 0], [1")
    (tmp_path / "notes.txt").write_text("not an object")
    entries = {e.name: e for e in load_catalogue(str(tmp_path))}
    assert sorted(entries) == ["bad", "bar", "plate"]
    assert entries["plate"].obj.name == "plate" and entries["bar"].error == ""
    assert entries["bad"].obj is None and "malformed YAML" in entries["bad"].error
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no object files"):
        load_catalogue(str(tmp_path / "empty"))


@pytest.mark.slow
def test_bad_input_or_no_ray_cluster_is_one_line_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["batch", str(tmp_path / "missing"), "-o", str(out)]) == 2
    assert main(["batch", "random:2:1", "-o", str(out), "--ray", "auto", "--workers", "2"]) == 2
    assert main(["batch", "random:2:1", "-o", str(out), "--theta", "75"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(line.startswith("certgrasp batch: error:") for line in err)
    with socket.socket() as sock:  # a loopback port that nothing listens on
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    assert main(["batch", "random:2:1", "-o", str(out), "--ray", f"127.0.0.1:{port}"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot reach the Ray head" in err
    assert not out.exists()
