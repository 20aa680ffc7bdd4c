"""Issue 19 fuzz: seeded random malformed object, plan and camera files thrown at `plan`,
`verify`, `show` and `detect`, in-process (the CLI's `main` with argv). Every case must end
with exit code 2, exactly one line on stderr, nothing on stdout and no exception.

Each mutation makes the file invalid by construction (a NaN, a missing key, a strict
prefix of a JSON document, a byte that is not UTF-8, ...), so an answer other than 2 is a
bug, never a file that happens to be valid. The generator is a seeded `random.Random`:
the same cases every run, and a failure names its case and seed.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import random
import warnings
from pathlib import Path

import pytest
import yaml

from certgrasp_ros.cli.main import main
from certgrasp_ros.paths import config_path

SEED = 19
CASES = {"object": 400, "plan": 450, "camera": 300}  # 1150 in all
DATA = Path(__file__).parent / "data"
IMAGE = DATA / "images" / "tag36h11_0_T.jpg"
BASE_PLAN = json.loads((DATA / "plans" / "t_grasp.json").read_text())
BASE_CAMERA = yaml.safe_load(config_path("camera_d415.yaml").read_text())
SQUARE = [[0.0, 0.0], [0.05, 0.0], [0.05, 0.05], [0.0, 0.05]]
L_PIECES = [
    [[0.0, 0.0], [0.05, 0.0], [0.05, 0.02], [0.0, 0.02]],
    [[0.0, 0.02], [0.02, 0.02], [0.02, 0.06], [0.0, 0.06]],
]
NOT_A_NUMBER = [float("nan"), float("inf"), float("-inf"), "abc", None, [], {}, "1,5"]
NOT_A_LIST = [None, "x", 7, {}, {"a": 1}]


# --- the generic mutations of a file's text ---------------------------------------------


def _not_utf8(rng: random.Random, text: str) -> bytes:
    """ASCII text with a byte >= 0x80 inserted: never valid UTF-8 (a lone continuation
    byte, or a lead byte followed by ASCII)."""
    data = text.encode("ascii")
    at = rng.randrange(len(data) + 1)
    return data[:at] + bytes([rng.randrange(0x80, 0x100)]) + data[at:]


def _prefix(rng: random.Random, text: str) -> bytes:
    """A strict prefix of a JSON object: its top-level brace is never closed."""
    return text[: rng.randrange(len(text.rstrip()))].encode()


def _garbage(rng: random.Random) -> bytes:
    return bytes(rng.randrange(256) for _ in range(rng.randrange(1, 200)))


def _nested(rng: random.Random) -> bytes:
    depth = rng.choice([50, 2000, 20_000])
    return ("[" * depth + "]" * depth).encode()


def _file(rng: random.Random, doc, as_json: bool) -> tuple[bytes, str]:
    """Serialized `doc` (a dict already made invalid) or one of the generic mutations of a
    valid-looking document; returns (bytes, what was done)."""
    text = json.dumps(doc) if as_json else yaml.safe_dump(doc)
    roll = rng.random()
    if roll < 0.08:
        return _not_utf8(rng, text), "not UTF-8"
    if roll < 0.14:
        return _garbage(rng), "random bytes"
    if roll < 0.17:
        return _nested(rng), "deep nesting"
    return text.encode(), "mutated document"


# --- objects ----------------------------------------------------------------------------


def _bad_object(rng: random.Random) -> tuple[dict | list | str | int | None, str]:
    obj = (
        {"name": "fuzz", "polygon": copy.deepcopy(SQUARE)}
        if rng.random() < 0.6
        else {"name": "fuzz", "pieces": copy.deepcopy(L_PIECES)}
    )
    rings = [obj["polygon"]] if "polygon" in obj else obj["pieces"]
    kind = rng.choice(
        [
            "number",
            "few",
            "arity",
            "radius",
            "keys",
            "type",
            "scale",
            "bowtie",
            "collinear",
            "nonconvex",
            "disconnected",
            "empty",
            "polygon_type",
        ]
    )
    ring = rng.choice(rings)
    if kind == "number":
        bad = rng.choice(NOT_A_NUMBER + [1e300])
        rng.choice(ring)[rng.randrange(2)] = bad
    elif kind == "few":
        del ring[rng.randrange(3) :]
    elif kind == "arity":
        for vertex in ring:
            vertex.append(0.0) if rng.random() < 0.5 else vertex.pop()
    elif kind == "radius":
        obj["finger_radius"] = rng.choice(
            [-1.0, 0.11, 5, float("nan"), float("inf"), "big", [], {}, "nan"]
        )
    elif kind == "keys":
        if "polygon" in obj:
            obj["pieces"] = copy.deepcopy(L_PIECES)  # both
        else:
            del obj["pieces"]  # neither
    elif kind == "type":
        return rng.choice([[1, 2], "square", 3, None]), "object: not a mapping"
    elif kind == "scale":
        factor = rng.choice([1e-4, 1e3])
        for r in rings:
            for vertex in r:
                vertex[0] *= factor
                vertex[1] *= factor
    elif kind == "bowtie":
        obj = {"polygon": [[0.0, 0.0], [0.05, 0.05], [0.05, 0.0], [0.0, 0.05]]}
    elif kind == "collinear":
        obj = {"polygon": [[0.01 * k, 0.0] for k in range(rng.randrange(3, 8))]}
    elif kind == "nonconvex":
        obj = {"pieces": [[[0, 0], [0.05, 0], [0.05, 0.05], [0.04, 0.01], [0, 0.05]]]}
    elif kind == "disconnected":
        obj = {"pieces": [SQUARE, [[x + 0.5, y] for x, y in SQUARE]]}
    elif kind == "empty":
        obj = {rng.choice(["polygon", "pieces"]): []}
    elif kind == "polygon_type":
        obj = {rng.choice(["polygon", "pieces"]): rng.choice(NOT_A_LIST)}
    return obj, f"object: {kind}"


def _object_case(rng: random.Random, tmp: Path, k: int) -> tuple[list[str], str]:
    doc, what = _bad_object(rng)
    as_json = rng.random() < 0.5
    if as_json and rng.random() < 0.1 and isinstance(doc, dict):
        data, how = _prefix(rng, json.dumps({"polygon": SQUARE})), "JSON prefix"
    else:
        data, how = _file(rng, doc, as_json)
    path = tmp / f"object_{k}.{'json' if as_json else 'yaml'}"
    path.write_bytes(data)
    return ["plan", str(path), "--time-limit", "1"], f"{what}, {how}"


# --- plans ------------------------------------------------------------------------------


def _bad_plan(rng: random.Random) -> tuple[object, str]:
    plan = copy.deepcopy(BASE_PLAN)
    kind = rng.choice(
        [
            "missing",
            "type",
            "waypoint",
            "fingers",
            "steps",
            "vertex",
            "piece",
            "goal",
            "certificate",
            "top",
        ]
    )
    if kind == "missing":
        key = rng.choice(["object", "object.pieces", "finger_radius", "waypoints"])
        if key == "object.pieces":
            del plan["object"]["pieces"]
        else:
            del plan[key]
    elif kind == "type":
        key = rng.choice(["object", "pieces", "finger_radius", "waypoints"])
        if key == "finger_radius":
            plan[key] = rng.choice(
                [None, "x", [], {}, True, -0.01, 0.6, float("nan"), float("inf")]
            )
        elif key == "pieces":
            plan["object"]["pieces"] = rng.choice([None, "x", [], {}, 3])
        else:
            plan[key] = rng.choice([None, "x", [], {}, 3])
    elif kind == "waypoint":
        step = rng.choice(plan["waypoints"])
        step[rng.randrange(len(step))] = rng.choice(
            [
                [float("nan"), 0.0],
                [0.0, float("inf")],
                ["a", 0.0],
                [None, 0.0],
                [True, 0.0],
                [1e3, 0.0],
                [0.0],
                [0.0, 0.0, 0.0],
                "p",
                None,
            ]
        )
    elif kind == "fingers":
        plan["waypoints"][rng.randrange(1, len(plan["waypoints"]))].pop()
    elif kind == "steps":
        plan["waypoints"] = [plan["waypoints"][0]] * rng.choice([501, 2000])
    elif kind == "vertex":
        piece = rng.choice(plan["object"]["pieces"])
        piece[rng.randrange(len(piece))] = rng.choice(
            [[float("nan"), 0.0], ["a", 0.0], [None, 0.0], [0.0], [20.0, 0.0], "v"]
        )
    elif kind == "piece":
        pieces = plan["object"]["pieces"]
        at = rng.randrange(len(pieces))
        pieces[at] = rng.choice(
            [
                pieces[at][:2],
                [[0, 0], [0.05, 0], [0.05, 0.05], [0.04, 0.01], [0, 0.05]],  # not convex
                [[x * 1e4, y * 1e4] for x, y in pieces[at]],  # beyond 10 m
                [[0, 0], [1e-6, 0], [0, 1e-6]],  # degenerate
                [[0, 0], [0.05, 0.05], [0.05, 0], [0, 0.05]],  # self-intersecting
            ]
        )
    elif kind == "goal":
        plan["goal"] = rng.choice(
            [
                [float("nan"), 0, 0],
                [0, 0],
                "x",
                [0, 0, None],
                [100.0, 0, 0],
                [0, 0, float("inf")],
                {},
                [0, 0, True],
            ]
        )
    elif kind == "certificate":
        plan["certificate"] = rng.choice(["yes", 1, [], True, [{"certified": True}]])
    elif kind == "top":
        return rng.choice([[plan], "plan", 5, None]), "plan: not an object"
    return plan, f"plan: {kind}"


def _plan_case(rng: random.Random, tmp: Path, k: int) -> tuple[list[str], str]:
    doc, what = _bad_plan(rng)
    if rng.random() < 0.1:
        data, how = _prefix(rng, json.dumps(BASE_PLAN)), "JSON prefix"
    else:
        data, how = _file(rng, doc, as_json=True)
    path = tmp / f"plan_{k}.json"
    path.write_bytes(data)
    verb = rng.choice(["verify", "show", "detect"])
    argv = {
        "verify": ["verify", str(path)],
        "show": ["show", str(path), "-o", str(tmp / "figure.png")],
        "detect": ["detect", str(IMAGE), "--plan", str(path), "--robot-config", "none"],
    }
    return argv[verb], f"{verb}: {what}, {how}"


# --- camera files -----------------------------------------------------------------------


def _bad_camera(rng: random.Random) -> tuple[object, str]:
    cam = copy.deepcopy(BASE_CAMERA)
    matrices = [
        "camera_matrix",
        "distortion_coefficients",
        "rectification_matrix",
        "projection_matrix",
    ]
    kind = rng.choice(
        ["missing", "size", "matrix", "entry", "count", "shape", "focal", "model", "top"]
    )
    if kind == "missing":
        del cam[
            rng.choice(["image_width", "image_height", "camera_matrix", "distortion_coefficients"])
        ]
    elif kind == "size":
        cam[rng.choice(["image_width", "image_height"])] = rng.choice(
            ["abc", None, [], 0, -5, float("inf"), float("nan"), {}]
        )
    elif kind == "matrix":
        cam[rng.choice(matrices)] = rng.choice(["x", [], None, 3, {"rows": 3}])
    elif kind == "entry":
        data = cam[rng.choice(matrices)]["data"]
        data[rng.randrange(len(data))] = rng.choice(NOT_A_NUMBER)
    elif kind == "count":
        cam[rng.choice(matrices)]["data"].append(0.0)
    elif kind == "shape":
        name = rng.choice(["camera_matrix", "rectification_matrix", "projection_matrix"])
        cam[name]["rows"], cam[name]["cols"] = rng.choice([(2, 6), (1, 9), (6, 2), (4, 3)])
        if cam[name]["rows"] * cam[name]["cols"] != len(cam[name]["data"]):
            cam[name]["data"] = [0.5] * (cam[name]["rows"] * cam[name]["cols"])
        if name == "projection_matrix" and (cam[name]["rows"], cam[name]["cols"]) == (4, 3):
            cam[name]["rows"], cam[name]["cols"] = "x", "y"
    elif kind == "focal":
        cam["camera_matrix"]["data"][rng.choice([0, 4])] = rng.choice([0.0, -915.2])
    elif kind == "model":
        if rng.random() < 0.5:
            cam["distortion_model"] = rng.choice(["fisheye", "equidistant", "banana"])
        else:
            cam["distortion_coefficients"] = {"rows": 1, "cols": 3, "data": [0.1, 0.0, 0.0]}
    elif kind == "top":
        return rng.choice([[1, 2], "camera", 7, None]), "camera: not a mapping"
    return cam, f"camera: {kind}"


def _camera_case(rng: random.Random, tmp: Path, k: int) -> tuple[list[str], str]:
    doc, what = _bad_camera(rng)
    if rng.random() < 0.08:
        data, how = b"camera_matrix: [unclosed\n  rows: 3", "YAML syntax error"
    else:
        data, how = _file(rng, doc, as_json=False)
    path = tmp / f"camera_{k}.yaml"
    path.write_bytes(data)
    return (
        ["detect", str(IMAGE), "--camera", str(path), "--robot-config", "none"],
        f"{what}, {how}",
    )


# --- the test ---------------------------------------------------------------------------


def _run(argv: list[str]) -> tuple[object, str, str]:
    """(exit code or the exception, stdout, stderr); a warning (which `certgrasp` would
    print on stderr, a second line) is added to stderr."""
    out, err = io.StringIO(), io.StringIO()
    with (
        contextlib.redirect_stdout(out),
        contextlib.redirect_stderr(err),
        warnings.catch_warnings(record=True) as caught,
    ):
        warnings.simplefilter("always")
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse: the argv above is well formed
            code = f"SystemExit({exc.code})"
        except Exception as exc:  # the bug this test looks for
            code = f"{type(exc).__name__}: {exc}"
    text = err.getvalue() + "".join(
        f"warning: {w.category.__name__}: {w.message}\n" for w in caught
    )
    return code, out.getvalue(), text


@pytest.mark.slow
def test_issue19_fuzz_malformed_files_give_exit_2_and_one_line(tmp_path):
    rng = random.Random(SEED)
    makers = {"object": _object_case, "plan": _plan_case, "camera": _camera_case}
    failures, counted = [], 0
    for kind, count in CASES.items():
        for k in range(count):
            argv, what = makers[kind](rng, tmp_path, k)
            code, out, err = _run(argv)
            counted += 1
            lines = err.strip().splitlines()
            if code != 2 or len(lines) != 1 or out or "Traceback" in err:
                failures.append(
                    f"{kind} case {k} ({what}): exit {code}, stderr "
                    f"{err.strip()[:300]!r}, stdout {out.strip()[:100]!r}"
                )
    assert counted >= 1000
    assert not failures, f"{len(failures)} of {counted} cases failed:\n" + "\n".join(failures[:15])
