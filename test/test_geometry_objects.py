"""Object loading and validation: every bad input is one InputError line naming the problem."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from certgrasp_ros.errors import InputError
from certgrasp_ros.geometry.benchmark_set import benchmark_document
from certgrasp_ros.geometry.objects import (
    PlanarObject,
    benchmark_names,
    load_object,
    object_from_pieces,
    object_from_polygon,
    object_names,
)
from certgrasp_ros.geometry.polygon_ops import is_convex_ccw, signed_area
from certgrasp_ros.geometry.random_polygons import interior_angles

SQUARE = [[0.0, 0.0], [0.1, 0.0], [0.1, 0.1], [0.0, 0.1]]


def _union_matches(obj: PlanarObject) -> float:
    union = shapely.union_all([Polygon(p) for p in obj.pieces])
    return union.symmetric_difference(obj.polygon).area


# --- loading ------------------------------------------------------------------------------


def test_benchmark_set_has_T_and_twelve_random_polygons():
    names = benchmark_names()
    assert names == ["T"] + [f"rpg{k:02d}" for k in range(1, 13)]
    for name in names[1:]:
        obj = load_object(name)
        n = len(obj.polygon.exterior.coords) - 1
        assert 4 <= n <= 6, (name, n)
        assert 0.08 <= obj.diameter <= 0.13, (name, obj.diameter)
        ring = np.asarray(obj.polygon.exterior.coords)[:-1]
        assert np.min(interior_angles(ring)) >= math.radians(40.0) - 1e-9


def test_T_dimensions_and_centroid_at_origin():
    t = load_object("config/objects.yaml#T")
    xmin, ymin, xmax, ymax = t.polygon.bounds
    assert xmax - xmin == pytest.approx(0.103, abs=1e-9)
    assert ymax - ymin == pytest.approx(0.0355 + 0.0825, abs=1e-9)
    assert t.polygon.area == pytest.approx(0.103 * 0.0355 + 0.033 * 0.0825, rel=1e-9)
    assert len(t.pieces) == 2


@pytest.mark.parametrize("name", object_names())
def test_every_shipped_object_is_centred_and_decomposed(name):
    obj = load_object(name)
    c = obj.polygon.centroid
    assert abs(c.x) < 1e-6 and abs(c.y) < 1e-6, name
    assert _union_matches(obj) < 1e-12
    for piece in obj.pieces:
        assert is_convex_ccw(piece)
        assert not piece.flags.writeable


def test_shipped_file_is_reproducible():
    """config/objects.yaml is exactly what write_benchmark_set() produces."""
    import yaml

    from certgrasp_ros.paths import config_path

    shipped = yaml.safe_load(config_path("objects.yaml").read_text())
    assert shipped == json.loads(json.dumps(benchmark_document()))


def test_expected_test_shapes_exist():
    names = set(object_names())
    assert {"triangle", "thin_bar", "square", "L_shape", "square_frame"} <= names
    frame = load_object("square_frame")
    assert len(frame.polygon.interiors) == 1
    assert frame.polygon.area == pytest.approx(0.01 - 0.0025, rel=1e-9)
    assert len(load_object("L_shape").pieces) == 2


def test_load_yaml_and_json_files(tmp_path):
    y = tmp_path / "sq.yaml"
    y.write_text("name: box\nfinger_radius: 0.004\npolygon: [[0,0],[0,0.1],[0.1,0.1],[0.1,0]]\n")
    obj = load_object(y)
    assert obj.name == "box" and obj.finger_radius == 0.004
    assert len(obj.pieces) == 1 and signed_area(obj.pieces[0]) == pytest.approx(0.01)
    j = tmp_path / "frame.json"
    j.write_text(json.dumps({"pieces": benchmark_document()["objects"]["square_frame"]["pieces"]}))
    frame = load_object(str(j))
    assert frame.name == "frame" and len(frame.pieces) == 4
    multi = tmp_path / "many.yml"
    multi.write_text("objects:\n  a: {polygon: [[0,0],[0.1,0],[0,0.1]]}\n")
    assert load_object(f"{multi}#a").name == "a"
    assert load_object({"name": "m", "polygon": SQUARE}).name == "m"


def test_pieces_that_union_to_a_convex_shape_are_merged():
    halves = [
        [[0, 0], [0.05, 0], [0.05, 0.1], [0, 0.1]],
        [[0.05, 0], [0.1, 0], [0.1, 0.1], [0.05, 0.1]],
    ]
    assert len(object_from_pieces(halves).pieces) == 1
    assert len(object_from_pieces(halves, merge=False).pieces) == 2


def test_duplicate_and_closing_vertices_are_cleaned():
    pts = [[0, 0], [0, 0], [0.1, 0], [0.1, 0.1], [0.1, 0.1], [0, 0.1], [0, 0]]
    obj = object_from_polygon(pts)
    assert len(obj.pieces) == 1 and len(obj.pieces[0]) == 4
    near = [[0, 0], [0.1, 0], [0.1 + 1e-10, 1e-10], [0.1, 0.1], [0, 0.1]]  # 0.1 nm apart
    assert len(object_from_polygon(near).pieces[0]) == 4


def test_clockwise_polygon_gives_ccw_pieces():
    obj = object_from_polygon(SQUARE[::-1])
    assert signed_area(obj.pieces[0]) > 0


# --- validation ---------------------------------------------------------------------------

BAD_POLYGONS = [
    ([], "empty"),
    ([[0, 0], [0.1, 0]], "fewer than 3"),
    ([[0, 0], [0.1, 0], [0.1, 0], [0, 0]], "fewer than 3"),
    ([[0, 0], [0.1, float("nan")], [0, 0.1]], "non-finite"),
    ([[0, 0], [0.1, float("inf")], [0, 0.1]], "non-finite"),
    ([[0, 0], [0.1, 0.1], [0.1, 0], [0, 0.1]], "self-intersecting"),
    ([[0, 0], [0.05, 0], [0.1, 0]], "degenerate"),
    ([[0, 0], [0.1, 0], [0.1, 1e-8], [0, 1e-8]], "degenerate"),
    ([[0, 0], [10, 0], [10, 10], [0, 10]], "units are metres"),
    ([[0, 0], [0.001, 0], [0.001, 0.001], [0, 0.001]], "units are metres"),
    ([["a", 0], [1, 0], [0, 1]], "number pairs"),
    ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], "number pairs"),
    ([[0, 0], [0.1, 0], [0.1, 0.1], [0.05, 0], [0, 0.1]], "self-intersecting"),
]


@pytest.mark.parametrize("points,needle", BAD_POLYGONS)
def test_bad_polygons_are_named(points, needle):
    with pytest.raises(InputError) as err:
        object_from_polygon(points, name="bad")
    message = str(err.value)
    assert needle in message and "\n" not in message


BAD_PIECES = [
    ([], "empty"),
    ([[[0, 0], [0.1, 0], [0.1, 0.1], [0.05, 0.02], [0, 0.1]]], "not convex"),
    ([SQUARE, [[0.2, 0], [0.3, 0], [0.3, 0.1]]], "one connected object"),
    ([SQUARE, [[0.1, 0.1], [0.2, 0.1], [0.2, 0.2]]], "one connected object"),  # touch at a point
    ([SQUARE, [[0, 0], [0.1, 0], [0.2, 0]]], "degenerate"),
    ([[[0, 0], [0.1, 0.1], [0.1, 0], [0, 0.1]]], "self-intersecting"),
    ([[[0, 0], [5, 0], [5, 5]]], "units are metres"),
    (  # a pentagram turns left at every vertex but is not a convex piece
        [[[0.05 * np.cos(a), 0.05 * np.sin(a)] for a in np.arange(5) * 4 * np.pi / 5]],
        "self-intersecting",
    ),
    ([SQUARE, [[0, 0], [0.1, 0], [float("nan"), 0.1]]], "piece 1: non-finite"),
]


@pytest.mark.parametrize("pieces,needle", BAD_PIECES)
def test_bad_pieces_are_named(pieces, needle):
    with pytest.raises(InputError) as err:
        object_from_pieces(pieces, name="bad")
    assert needle in str(err.value) and "\n" not in str(err.value)


def test_bad_files_are_one_line(tmp_path):
    cases = []
    broken = tmp_path / "broken.yaml"
    broken.write_text("polygon: [[0, 0], [1, 0]\n")
    cases.append((broken, "malformed YAML"))
    bad_json = tmp_path / "broken.json"
    bad_json.write_text("{polygon: }")
    cases.append((bad_json, "malformed JSON"))
    cases.append((tmp_path / "missing.yaml", "not found"))
    neither = tmp_path / "neither.yaml"
    neither.write_text("name: x\n")
    cases.append((neither, "exactly one of"))
    scalar = tmp_path / "scalar.yaml"
    scalar.write_text("42\n")
    cases.append((scalar, "mapping"))
    radius = tmp_path / "radius.yaml"
    radius.write_text("finger_radius: 4\npolygon: [[0,0],[0.1,0],[0,0.1]]\n")
    cases.append((radius, "finger_radius"))
    for path, needle in cases:
        with pytest.raises(InputError) as err:
            load_object(path)
        assert needle in str(err.value) and "\n" not in str(err.value), (path, str(err.value))
    for spec, needle in [
        ("no_such_object", "unknown object"),
        ("config/objects.yaml#nope", "unknown object"),
        ("config/objects.yaml", "select one"),
        ("", "empty"),
    ]:
        with pytest.raises(InputError) as err:
            load_object(spec)
        assert needle in str(err.value), (spec, str(err.value))
