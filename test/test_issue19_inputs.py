"""Issue 19, items 3-9: output files, unwritable places, undecodable and hostile inputs, the
bag commands' exit codes and the flags that disagreed. Each test names its item; the
in-process tests call the CLI's `main` with argv (as `certgrasp` does)."""

from __future__ import annotations

import errno
import json
import os
import re
import signal
import stat
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
import yaml

from certgrasp_ros.cli.main import main

DATA = Path(__file__).parent / "data"
PLANS = DATA / "plans"
IMAGE = DATA / "images" / "tag36h11_0_T.jpg"
BAGS = DATA / "bags"
NOT_UTF8 = b"\xff\xfe\x00polygon: [[0, 0]]\n\x80\x81"


def cli(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(err: str, *words: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for word in words:
        assert word in err, err


@pytest.fixture
def no_planning(monkeypatch):
    """`plan` fails the test if it gets as far as planning."""
    from certgrasp_ros import api

    def planned(*_a, **_k):
        raise AssertionError("planning started before the output was checked")

    monkeypatch.setattr(api, "plan", planned)


@pytest.fixture(scope="module")
def square_outcome():
    """One real planning outcome for the square at +-12.5 deg, shared by the tests of what
    `plan` does with its output after planning (planning itself is not what they test)."""
    from certgrasp_ros import api
    from certgrasp_ros.planner import PlanOptions

    outcome = api.plan("square", PlanOptions(time_limit=20.0, workers=1), theta_deg=12.5)
    assert outcome.certified, outcome.reason
    return outcome


@pytest.fixture
def planned_square(monkeypatch, square_outcome):
    """`plan square` answers at once with the shared outcome."""
    from certgrasp_ros import api

    monkeypatch.setattr(api, "plan", lambda *a, **k: square_outcome)


# --- item 3: --out replaces special files and changes modes ----------------------------


def test_issue19_item3_out_refuses_special_files_before_planning(capsys, tmp_path, no_planning):
    fifo = tmp_path / "plan.fifo"
    os.mkfifo(fifo)
    directory = tmp_path / "adir.json"
    directory.mkdir()
    link_to_fifo = tmp_path / "link.json"
    link_to_fifo.symlink_to(fifo)
    for target, kind in ((fifo, "a FIFO"), (directory, "a directory"), (link_to_fifo, "a FIFO")):
        code, _, err = cli(capsys, "plan", "square", "--out", target)
        assert code == 2, err
        one_line_error(err, kind, "refusing")
    assert stat.S_ISFIFO(os.stat(fifo).st_mode) and directory.is_dir()
    assert link_to_fifo.is_symlink()


def test_issue19_item3_devices_are_refused_without_writing():
    from certgrasp_ros.errors import InputError
    from certgrasp_ros.file_io import check_output_file

    before = os.stat("/dev/null")
    with pytest.raises(InputError, match="is a device"):
        check_output_file("/dev/null", "--out")
    after = os.stat("/dev/null")
    assert stat.S_ISCHR(after.st_mode) and after.st_ino == before.st_ino


def test_issue19_item3_out_keeps_the_mode_and_writes_a_symlinks_target(
    capsys, tmp_path, planned_square
):
    from certgrasp_ros.plan_file import save_plan

    target = tmp_path / "target.json"
    target.write_text("old\n")
    target.chmod(0o640)
    link = tmp_path / "link.json"
    link.symlink_to(target.name)
    code, out, err = cli(capsys, "plan", "square", "--theta", "12.5", "--out", link)
    assert code == 0, err
    assert f"wrote {link}" in out
    assert link.is_symlink() and os.readlink(link) == target.name
    assert stat.S_IMODE(target.stat().st_mode) == 0o640
    assert json.loads(target.read_text())["format"] == "certgrasp-plan/1"
    existing = tmp_path / "existing.json"
    existing.write_text("old\n")
    existing.chmod(0o644)
    save_plan(json.loads(target.read_text()), existing)  # the planner node's writer
    assert stat.S_IMODE(existing.stat().st_mode) == 0o644
    assert json.loads(existing.read_text()) == json.loads(target.read_text())
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "existing.json",
        "link.json",
        "target.json",
    ]  # no temp left


def test_issue19_item3_new_files_get_the_umask_mode(tmp_path):
    from certgrasp_ros.file_io import write_text

    mask = os.umask(0o027)
    try:
        write_text(tmp_path / "new.json", "{}\n")
    finally:
        os.umask(mask)
    assert stat.S_IMODE((tmp_path / "new.json").stat().st_mode) == 0o640


def test_issue19_item3_figures_and_bags_refuse_special_files(capsys, tmp_path, monkeypatch):
    import certgrasp_ros.cli.bench as bench_cli

    monkeypatch.setattr(bench_cli, "run_object", lambda *a, **k: pytest.fail("benchmarked"))
    directory = tmp_path / "fig.png"
    directory.mkdir()
    plan = PLANS / "square_pinwheel_radius.json"
    for argv in (
        ["show", plan, "-o", directory],
        ["simulate", plan, "--trials", "1", "-o", directory],
        ["compare", "--plan", plan, "--trials", "1", "-o", directory],
        ["reach", "-o", directory],
        ["bench", "--objects", "square", "--plot", directory],
    ):
        code, _, err = cli(capsys, *argv)
        assert code == 2, (argv, err)
        one_line_error(err, "a directory")
    not_a_dir = tmp_path / "file.txt"
    not_a_dir.write_text("x")
    dangling = tmp_path / "dangling"
    dangling.symlink_to(tmp_path / "nowhere")
    for out, words in ((not_a_dir / "bag", "not a directory"), (dangling, "already exists")):
        code, _, err = cli(capsys, "bag", "record", out, "--topics", "/joint_states")
        assert code == 2, err
        one_line_error(err, words)
    assert not (tmp_path / "nowhere").exists()


# --- item 4: a finished plan lost with a traceback --------------------------------------


def _unwritable(monkeypatch, directory: Path) -> None:
    """`directory` refuses new files: by its mode, and for root (whom modes do not stop) by
    the EACCES a read-only mount gives."""
    directory.chmod(0o555)
    real = tempfile.mkstemp

    def mkstemp(*args, **kwargs):
        where = kwargs.get("dir", args[2] if len(args) > 2 else None)
        if where is not None and Path(where).resolve() == directory.resolve():
            raise PermissionError(errno.EACCES, "Permission denied")
        return real(*args, **kwargs)

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)


def test_issue19_item4_unwritable_out_fails_before_planning(
    capsys, tmp_path, monkeypatch, no_planning
):
    readonly = tmp_path / "ro"
    readonly.mkdir()
    _unwritable(monkeypatch, readonly)
    try:
        code, _, err = cli(capsys, "plan", "square", "--out", readonly / "plan.json")
        assert code == 2
        one_line_error(err, "Permission denied", str(readonly))
        code, _, err = cli(capsys, "plan", "square", "--out", tmp_path)  # a directory
        assert code == 2
        one_line_error(err, "is a directory")
    finally:
        readonly.chmod(0o755)


def test_issue19_item4_a_failed_write_after_planning_keeps_the_plan(
    capsys, tmp_path, monkeypatch, planned_square
):
    from certgrasp_ros.plan_file import load_plan
    from certgrasp_ros.verifier import verify_plan

    out = tmp_path / "out" / "plan.json"
    fallback_dir = tmp_path / "tmp"
    fallback_dir.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(fallback_dir))
    real_replace = os.replace

    def replace(src, dst):
        if Path(dst) == out:
            raise OSError(errno.ENOSPC, "No space left on device")
        real_replace(src, dst)

    monkeypatch.setattr(os, "replace", replace)
    code, out_text, err = cli(capsys, "plan", "square", "--theta", "12.5", "--out", out)
    assert code == 2
    one_line_error(err, "No space left on device", "saved in")
    saved = Path(re.search(r"saved in (\S+) instead", err).group(1))
    assert saved.parent == fallback_dir and str(saved) in out_text
    plan = load_plan(saved)
    assert verify_plan(plan["object"]["pieces"], plan["finger_radius"], plan["waypoints"]).certified
    assert not out.exists() and list(out.parent.iterdir()) == []  # no temp file left


# --- item 5: files that are not UTF-8 ---------------------------------------------------


def test_issue19_item5_non_utf8_files_are_one_line_exit_2(capsys, tmp_path):
    for name in ("binary.yaml", "binary.json"):
        (tmp_path / name).write_bytes(NOT_UTF8)
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_bytes(NOT_UTF8)
    cases = [
        ["plan", tmp_path / "binary.yaml"],
        ["plan", f"{tmp_path / 'binary.yaml'}#T"],
        ["verify", tmp_path / "binary.json"],
        ["show", tmp_path / "binary.json", "-o", tmp_path / "x.png"],
        ["simulate", tmp_path / "binary.json", "--trials", "1"],
        ["detect", IMAGE, "--camera", tmp_path / "binary.yaml"],
        ["detect", IMAGE, "--config", tmp_path / "binary.yaml"],
        ["detect", IMAGE, "--plan", tmp_path / "binary.json"],
        ["bag", "info", bag],
    ]
    for argv in cases:
        code, _, err = cli(capsys, *argv)
        assert code == 2, (argv, err)
        one_line_error(err)
        assert "UTF-8" in err or "cannot be opened" in err, err


@pytest.mark.ros  # starts a node process
def test_issue19_item5_planner_node_rejects_an_undecodable_file_and_lives(
    probe, node_procs, tmp_path
):
    from conftest import set_remote_parameters

    binary_object = tmp_path / "binary.yaml"
    binary_object.write_bytes(NOT_UTF8)
    binary_plan = tmp_path / "binary.json"
    binary_plan.write_bytes(NOT_UTF8)
    planner = node_procs("planner_node", {"output_dir": str(tmp_path)})
    for name, path in (("object", binary_object), ("plan_file", binary_plan)):
        (result,) = set_remote_parameters(probe, "certgrasp_planner", {name: str(path)})
        assert not result.successful
        assert "not UTF-8" in result.reason, result.reason
    assert planner.alive()
    (ok,) = set_remote_parameters(probe, "certgrasp_planner", {"object": "square"})
    assert ok.successful and planner.alive()


@pytest.mark.ros  # starts a node process
def test_issue19_item5_apriltag_node_stops_with_one_line_on_an_undecodable_plan(
    node_procs, tmp_path
):
    binary_plan = tmp_path / "binary.json"
    binary_plan.write_bytes(NOT_UTF8)
    node = node_procs("apriltag_pose_node", {"plan_file": str(binary_plan)})
    node.proc.wait(timeout=60)
    assert node.proc.returncode == 2
    assert "not UTF-8" in node.output() and "Traceback" not in node.output()


# --- item 6: bag record and play end with exit code 0 -----------------------------------


def _certgrasp(*argv) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "certgrasp_ros.cli.main", *map(str, argv)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait_for_line(proc: subprocess.Popen, prefix: str, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if line.startswith(prefix):
            return
        if not line and proc.poll() is not None:
            break
    pytest.fail(f"no line {prefix!r} from {proc.args}: {proc.communicate()}")


@pytest.mark.slow
def test_issue19_item6_bag_record_with_a_duration_exits_0(tmp_path):
    recorded = tmp_path / "recorded"
    record = _certgrasp("bag", "record", recorded, "--topics", "/joint_states", "--duration", "0.5")
    out, err = record.communicate(timeout=60)
    assert record.returncode == 0, err
    assert "terminate called" not in err and "Traceback" not in err
    assert "recorded /joint_states: 0" in out and (recorded / "metadata.yaml").is_file()


@pytest.mark.slow
def test_issue19_item6_bag_play_and_ctrl_c_on_record_exit_0(tmp_path):
    recorded = tmp_path / "recorded"
    record = _certgrasp("bag", "record", recorded, "--topics", "/joint_states")
    try:
        _wait_for_line(record, "recording")
        play = _certgrasp(
            "bag",
            "play",
            BAGS / "default_plan_joint_states",
            "--latch-wait",
            "0",
            "--topics",
            "/joint_states",
            "--rate",
            "4",
        )
        play_out, play_err = play.communicate(timeout=60)
        assert play.returncode == 0, play_err
        counts = {
            t["topic_metadata"]["name"]: t["message_count"]
            for t in yaml.safe_load(
                (BAGS / "default_plan_joint_states" / "metadata.yaml").read_text()
            )["rosbag2_bagfile_information"]["topics_with_message_count"]
        }
        assert f"published {counts['/joint_states']} messages" in play_out
        assert "terminate called" not in play_err and "Traceback" not in play_err
        record.send_signal(signal.SIGINT)  # Ctrl-C
        out, err = record.communicate(timeout=30)
    finally:
        if record.poll() is None:
            record.kill()
    assert record.returncode == 0, err
    assert "Traceback" not in err and "terminate called" not in err
    assert re.search(r"recorded /joint_states: \d+", out), out
    assert (recorded / "metadata.yaml").is_file()


# --- item 7: tracebacks instead of one line ---------------------------------------------


def _camera_with_nan(tmp_path: Path) -> Path:
    import yaml

    from certgrasp_ros.paths import config_path

    doc = yaml.safe_load(config_path("camera_d415.yaml").read_text())
    doc["camera_matrix"]["data"][0] = float("nan")
    path = tmp_path / "nan_camera.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_issue19_item7_one_line_instead_of_a_traceback(capsys, tmp_path, monkeypatch):
    binary = tmp_path / "binary.json"
    binary.write_bytes(NOT_UTF8)
    plan = json.loads((PLANS / "t_grasp.json").read_text())
    plan["certificate"] = "yes"
    yes = tmp_path / "yes.json"
    yes.write_text(json.dumps(plan))
    readonly = tmp_path / "ro"
    readonly.mkdir()
    _unwritable(monkeypatch, readonly)
    square = PLANS / "square_pinwheel_radius.json"
    cases = [
        (["simulate", square, "--seed", "-1", "--trials", "1"], "--seed"),
        (["show", square, "-o", readonly / "x.png"], "Permission denied"),
        (["detect", IMAGE, "--plan", binary], "UTF-8"),
        (["detect", IMAGE, "--plan", yes], "'certificate' must be a JSON object"),
        (["detect", IMAGE, "--camera", _camera_with_nan(tmp_path)], "non-finite"),
        (["detect", IMAGE, "--tag-size", "1e9"], "outside"),
        (["detect", IMAGE, "--tag-size", "1e-9"], "outside"),
    ]
    try:
        for argv, words in cases:
            code, _, err = cli(
                capsys, *argv, *(["--robot-config", "none"] if argv[0] == "detect" else [])
            )
            assert code == 2, (argv, err)
            one_line_error(err, words)
    finally:
        readonly.chmod(0o755)


# --- item 8: wrong answers with exit code 0 ---------------------------------------------


def test_issue19_item8_detect_rejects_nonsense_and_reverifies_the_plan(capsys, tmp_path):
    def detect(*argv):
        return cli(capsys, "detect", IMAGE, "--robot-config", "none", *argv)

    code, out, err = detect("--tag-size", "inf")
    assert code == 2 and "found" not in out
    one_line_error(err, "outside")
    t_plan = json.loads((PLANS / "t_grasp.json").read_text())
    nan_goal = tmp_path / "nan_goal.json"
    nan_goal.write_text(json.dumps({**t_plan, "goal": [float("nan"), 0.0, 0.0]}))
    code, out, err = detect("--plan", nan_goal)
    assert code == 2 and "Q0" not in out
    one_line_error(err, "'goal'")
    # another object's plan, its certificate forged to hold the object's pose
    forged = json.loads((PLANS / "square_pinwheel_radius.json").read_text())
    forged["certificate"] = {
        "certified": True,
        "q0": {"inner_box": {"x": [-0.1, 0.1], "y": [-0.1, 0.1], "theta_deg": [-40, 40]}},
    }
    other = tmp_path / "other.json"
    other.write_text(json.dumps(forged))
    code, out, err = detect("--plan", other, "--object", "T")
    assert code == 2 and "inside Q0" not in out
    one_line_error(err, "is for object 'square', not 'T'")
    code, out, err = detect("--plan", other)  # the plan's object (tag 13) is not in view
    assert code == 1 and "inside Q0" not in out and "object square: not found" in out
    # the T's own plan with its fingers 0.5 m away and the same forged certificate
    t_plan["waypoints"] = [[[x + 0.5, y] for x, y in step] for step in t_plan["waypoints"]]
    t_plan["certificate"] = forged["certificate"]
    far = tmp_path / "far.json"
    far.write_text(json.dumps(t_plan))
    code, out, err = detect("--plan", far)
    assert code == 1 and "inside Q0" not in out
    one_line_error(err, "not certified by the verifier")


def test_issue19_item8_show_draws_the_verifiers_verdict_not_the_stored_one(capsys, tmp_path):
    plan = json.loads((PLANS / "square_pinwheel_far.json").read_text())
    plan["certificate"] = {
        "certified": True,
        "reasons": [],
        "q0": {"inner_box": {"x": [-0.01, 0.01], "y": [-0.01, 0.01], "theta_deg": [-10, 10]}},
    }
    forged = tmp_path / "forged.json"
    forged.write_text(json.dumps(plan))
    code, out, _ = cli(capsys, "show", forged, "-o", tmp_path / "f.png", "--samples", "5")
    assert code == 0
    assert "(NOT CERTIFIED by the verifier)" in out


# --- item 9: inconsistencies ------------------------------------------------------------


def test_issue19_item9_q0_with_a_negative_first_value(capsys):
    box = "-0.001,0.001,-0.001,0.001,-5,5"
    with pytest.raises(SystemExit) as exit_info:
        main(["verify", str(PLANS / "square_pinwheel_radius.json"), "--q0", box])
    assert exit_info.value.code == 2
    one_line_error(capsys.readouterr().err, f"--q0={box}")
    code, out, err = cli(
        capsys, "verify", PLANS / "square_pinwheel_radius.json", "--dtheta", "1", f"--q0={box}"
    )
    assert code == 0, err
    assert "holds the requested box" in out


def test_issue19_item9_fingers_and_finger_radius_agree(capsys, tmp_path):
    for fingers in ("3", "9"):
        code, _, err = cli(capsys, "plan", "square", "--fingers", fingers)
        assert code == 2, err
        one_line_error(err, "fingers")
    code, _, flag_err = cli(capsys, "plan", "square", "--finger-radius", "1")
    assert code == 2
    one_line_error(flag_err, "[0, 0.1] m")
    obj = tmp_path / "big_fingers.yaml"
    obj.write_text("polygon: [[0, 0], [0.05, 0], [0.05, 0.05], [0, 0.05]]\nfinger_radius: 1\n")
    code, _, file_err = cli(capsys, "plan", obj)
    assert code == 2
    one_line_error(file_err, "[0, 0.1] m")


@pytest.mark.slow
def test_issue19_item9_time_limit_help_says_what_it_bounds(capsys):
    from certgrasp_ros.cli import plan as plan_cli
    from certgrasp_ros.planner import solve

    assert plan_cli.OVERRUN_GRACE == solve.OVERRUN_GRACE
    with pytest.raises(SystemExit):
        main(["plan", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "per rotation range" in text
    assert f"up to {solve.OVERRUN_GRACE:g} s more" in text
    # what the help promises, measured: one range, MIPs stopped at 1 s plus the grace
    t0 = time.perf_counter()
    code, out, _ = cli(capsys, "plan", "triangle", "--theta", "7.5", "--time-limit", "1", "--json")
    wall = time.perf_counter() - t0
    assert code in (0, 1)
    assert json.loads(out)["total_time_s"] <= 1 + solve.OVERRUN_GRACE + 1.0, wall


def test_issue19_item9_bag_play_rate_must_be_a_number(capsys):
    for rate in ("nan", "inf", "0"):
        code, _, err = cli(
            capsys, "bag", "play", BAGS / "default_plan_joint_states", "--rate", rate
        )
        assert code == 2
        one_line_error(err, "--rate")


def test_issue19_item9_huge_plans_are_refused_quickly(capsys, tmp_path):
    from certgrasp_ros.plan_file import MAX_PLAN_BYTES, MAX_STEPS

    plan = json.loads((PLANS / "square_pinwheel_radius.json").read_text())
    long_plan = tmp_path / "long.json"
    steps = [plan["waypoints"][0]] * (MAX_STEPS + 1)
    long_plan.write_text(json.dumps({**plan, "waypoints": steps}))
    big_plan = tmp_path / "big.json"
    big_plan.write_text(json.dumps({**plan, "padding": "x" * MAX_PLAN_BYTES}))
    cases = [
        ([long_plan], f"more than the {MAX_STEPS} accepted"),
        ([big_plan], "MB"),
        ([PLANS / "square_pinwheel_radius.json", "--dtheta", "1e-5"], "--dtheta"),
    ]
    for argv, words in cases:
        t0 = time.perf_counter()
        code, _, err = cli(capsys, "verify", *argv)
        assert code == 2 and time.perf_counter() - t0 < 5.0
        one_line_error(err, words)
