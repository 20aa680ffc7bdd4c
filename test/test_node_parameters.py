"""Every node's parameter table agrees with the shipped params files and the docs tables.

The tables in certgrasp_ros/nodes/parameters.py are what the nodes declare; a user reads
`config/<node>.params.yaml` and the tables in docs/ros.md and docs/perception.md. These
checks read all three without a ROS graph: a name in one and not in another, or another
default, fails. The yaml comparison is strict about types, since ROS refuses an int for a
double parameter (`theta_range_deg: 0` would stop the planner from starting).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

from certgrasp_ros.nodes import parameters as P
from certgrasp_ros.nodes.parameters import FromConfig, ParamSpec, Unset

ROOT = Path(__file__).resolve().parents[1]

NODES = {  # ROS node name -> (its tables, params file, docs page)
    "certgrasp_planner": (P.PLANNER, "planner.params.yaml", "ros.md"),
    "certgrasp_executor": (P.EXECUTOR, "executor.params.yaml", "ros.md"),
    "certgrasp_mock_hardware": (
        P.MOCK_HARDWARE + P.MOCK_HARDWARE_TWIN,
        "mock_hardware.params.yaml",
        "ros.md",
    ),
    "apriltag_pose": (P.APRILTAG_POSE, None, "perception.md"),
}
UNSET_CELL = "unset"
CONFIG_CELL = "apriltag.yaml"


# --- reading the files ---------------------------------------------------------------


def yaml_parameters(text: str, node: str) -> dict[str, object]:
    """`node: ros__parameters:` of a params file."""
    return yaml.safe_load(text)[node]["ros__parameters"]


def commented_names(text: str) -> set[str]:
    """Names shown commented out (`# joint_names: [...]`), the way to show an unset one."""
    return set(re.findall(r"^\s*#\s*([A-Za-z_][\w.]*):", text, re.MULTILINE))


def _split_top_level(cell: str) -> list[str]:
    """Split at commas outside brackets: `[0.0, 0.0, 0.0]` stays one value."""
    parts, depth, current = [], 0, ""
    for ch in cell:
        depth += ch == "["
        depth -= ch == "]"
        if ch == "," and depth == 0:
            parts.append(current.strip())
            current = ""
        else:
            current += ch
    return [*parts, current.strip()]


def parse_default(cell: str) -> object:
    """A docs default cell as a value: backticks stripped, YAML scalars and lists."""
    cell = cell.strip()
    if cell == UNSET_CELL:
        return Unset("")
    return yaml.safe_load(cell.strip("`")) if cell.strip("`") != '""' else ""


def row_defaults(names: list[str], cell: str) -> dict[str, object]:
    """The defaults of one table row, which may group several names: one value for all,
    or one per name in order ("`stalled_state_cycles`, `stalled_motion` | 25, 0.002")."""
    if cell.startswith(CONFIG_CELL):
        values = [FromConfig(k) for k in re.findall(r"`([^`]+)`", cell)]
    else:
        values = [parse_default(v) for v in _split_top_level(cell)]
    if len(values) == 1:
        values *= len(names)
    if len(values) != len(names):
        raise ValueError(f"row {names}: {len(values)} defaults for {len(names)} names")
    return dict(zip(names, values, strict=True))


def docs_table(text: str, node: str) -> dict[str, object]:
    """Name -> default from the first table after the heading that names `node` in
    backticks (the heading's section ends at the next heading)."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("#") and f"`{node}`" in line)
    found: dict[str, object] = {}
    for line in lines[start + 1 :]:
        if line.startswith("#"):
            break
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if (
            not line.startswith("|")
            or len(cells) < 2
            or cells[0] in ("parameter", "")
            or set(cells[0]) <= set("-")
        ):
            continue
        names = re.findall(r"`([^`]+)`", cells[0])
        for name, value in row_defaults(names, cells[1]).items():
            if name in found:
                raise ValueError(f"{name} listed twice in the table of {node}")
            found[name] = value
    return found


# --- comparing -----------------------------------------------------------------------


def same(expected: object, listed: object, strict: bool) -> bool:
    """Equal defaults; `strict` also asks for the same number type (int vs float)."""
    if isinstance(expected, Unset) or isinstance(listed, Unset):
        return isinstance(expected, Unset) and isinstance(listed, Unset)
    if isinstance(expected, bool) or isinstance(listed, bool):
        return type(expected) is type(listed) and expected == listed
    if isinstance(expected, int | float) and isinstance(listed, int | float):
        return expected == listed and (not strict or type(expected) is type(listed))
    if isinstance(expected, list | tuple) and isinstance(listed, list | tuple):
        return len(expected) == len(listed) and all(
            same(a, b, strict) for a, b in zip(expected, listed, strict=True)
        )
    return type(expected) is type(listed) and expected == listed


def mismatches(
    specs: tuple[ParamSpec, ...],
    listed: dict[str, object],
    where: str,
    strict: bool = False,
    listed_unset: set[str] | None = None,
) -> list[str]:
    """What `where` gets wrong about `specs` (missing, extra or other defaults).

    `listed_unset`: for a params file, the names shown commented out; an Unset parameter
    must be one of them and have no value.
    """
    problems = []
    for spec in specs:
        if isinstance(spec.default, Unset) and listed_unset is not None:
            if spec.name in listed:
                problems.append(f"{where}: {spec.name} has no default but is given one")
            elif spec.name not in listed_unset:
                problems.append(f"{where}: {spec.name} (unset) is not shown commented out")
        elif spec.name not in listed:
            problems.append(f"{where}: {spec.name} is missing")
        elif not same(spec.default, listed[spec.name], strict):
            problems.append(
                f"{where}: {spec.name} is {listed[spec.name]!r}, "
                f"the node's default is {spec.default!r}"
            )
    known = {s.name for s in specs}
    problems += [
        f"{where}: {name} is not a parameter of the node" for name in listed if name not in known
    ]
    return problems


# --- the shipped files ---------------------------------------------------------------


@pytest.mark.parametrize("node", [n for n, (_, f, _) in NODES.items() if f])
def test_the_params_file_lists_exactly_the_node_parameters_and_defaults(node):
    specs, filename, _ = NODES[node]
    text = (ROOT / "config" / filename).read_text()
    assert (
        mismatches(
            specs,
            yaml_parameters(text, node),
            filename,
            strict=True,
            listed_unset=commented_names(text),
        )
        == []
    )


@pytest.mark.parametrize("node", NODES)
def test_the_docs_table_lists_exactly_the_node_parameters_and_defaults(node):
    specs, _, page = NODES[node]
    text = (ROOT / "docs" / page).read_text()
    assert mismatches(specs, docs_table(text, node), page) == []


def test_the_config_defaults_of_apriltag_pose_are_the_keys_of_apriltag_yaml():
    """The FromConfig defaults name keys that config/apriltag.yaml has, and the node's
    defaults read from the loaded file are that file's values."""
    from certgrasp_ros.perception.pose import load_perception_config

    doc = yaml.safe_load((ROOT / "config" / "apriltag.yaml").read_text())

    def at(key):
        node = doc
        for part in key.split("."):
            node = node[part]
        return node

    keys = {s.name: s.default.key for s in P.APRILTAG_POSE if isinstance(s.default, FromConfig)}
    defaults = P.perception_defaults(load_perception_config())
    assert set(defaults) == set(keys)
    for name, key in keys.items():
        raw, value = at(key), defaults[name]
        if callable(value):
            value = value({"size": defaults["size"]})
        if name == "gamma":  # the file's `auto` is the parameter's 0 (estimated per tag)
            raw = 0.0 if raw == "auto" else raw
        if name == "camera.rpy":  # through a rotation matrix and back
            assert value == pytest.approx(raw, abs=1e-12), name
        else:
            assert same(raw, value, strict=False), (name, raw, value)


def test_without_configured_tags_the_tag_lists_default_to_one_entry():
    """ROS infers a type from the default, and an empty list has none."""
    from certgrasp_ros.perception.pose import load_perception_config

    config = load_perception_config()
    config.tags.sizes.clear()
    defaults = P.perception_defaults(config)
    assert defaults["tag.ids"] == [0] and defaults["tag.frames"] == [""]
    assert defaults["tag.sizes"]({"size": 0.03}) == [0.03]


# --- the tables themselves -----------------------------------------------------------

ALL_TABLES = {
    "planner": P.PLANNER,
    "executor": P.EXECUTOR,
    "mock_hardware": P.MOCK_HARDWARE + P.MOCK_HARDWARE_TWIN,
    "apriltag_pose": P.APRILTAG_POSE,
    "twin_camera": P.TWIN_CAMERA,
}


@pytest.mark.parametrize("node", ALL_TABLES)
def test_each_table_names_a_parameter_once_with_its_default_in_its_range(node):
    specs = ALL_TABLES[node]
    names = [s.name for s in specs]
    assert len(names) == len(set(names))
    for s in specs:
        assert s.description, s.name
        assert (s.low is None) == (s.high is None), s.name
        if s.low is not None and not isinstance(s.default, FromConfig):
            assert s.low <= s.default <= s.high, s.name
            if isinstance(s.default, int):  # an integer range: no fractional bounds
                assert s.low == int(s.low) and s.high == int(s.high), s.name


def test_the_copied_choices_match_the_modules_that_own_them():
    from certgrasp_ros.perception.detection import REFINE_METHODS
    from certgrasp_ros.planner.program import SOLVERS

    assert P.SOLVERS == SOLVERS
    assert P.REFINE_CHOICES == tuple(REFINE_METHODS)


def test_the_twin_camera_accepts_what_the_mock_hardware_passes_it():
    """The mock hardware starts the camera with its `robot_config` and `camera_rate_hz`
    (0 = no camera started): the camera's table must admit every such value."""
    twin = {s.name: s for s in P.MOCK_HARDWARE_TWIN}
    camera = {s.name: s for s in P.TWIN_CAMERA}
    assert camera["robot_config"].default == twin["robot_config"].default
    assert twin["camera_rate_hz"].high <= camera["rate_hz"].high
    assert twin["camera_rate_hz"].low == 0.0 < camera["rate_hz"].low


# --- the comparison itself fails on a mismatch ----------------------------------------

SPECS = (
    ParamSpec("rate", 2.0, "r", 0.0, 5.0),
    ParamSpec("a", 1, "a"),
    ParamSpec("b", 0.5, "b"),
    ParamSpec("names", Unset("string_array"), "n"),
    ParamSpec("pose", [0.0, 0.0, 0.0], "p"),
    ParamSpec("flag", True, "o"),
)


def test_the_comparison_reports_missing_extra_and_other_defaults():
    text = """n:
  ros__parameters:
    rate: 2          # an int for a double parameter
    a: 1
    pose: [0.0, 0.0, 0.0]
    flag: 1
    extra: x
"""
    problems = mismatches(
        SPECS, yaml_parameters(text, "n"), "f.yaml", strict=True, listed_unset=commented_names(text)
    )
    assert problems == [
        "f.yaml: rate is 2, the node's default is 2.0",
        "f.yaml: b is missing",
        "f.yaml: names (unset) is not shown commented out",
        "f.yaml: flag is 1, the node's default is True",
        "f.yaml: extra is not a parameter of the node",
    ]
    fixed = (
        text.replace("rate: 2 ", "rate: 2.0")
        .replace("flag: 1", "flag: true")
        .replace("    extra: x\n", "    b: 0.5\n    # names: [...]\n")
    )
    assert (
        mismatches(
            SPECS,
            yaml_parameters(fixed, "n"),
            "f.yaml",
            strict=True,
            listed_unset=commented_names(fixed),
        )
        == []
    )


def test_docs_rows_may_group_names_and_a_wrong_grouped_default_is_found():
    table = """### `n` (`f.yaml`)

| parameter | default | meaning |
|-----------|---------|---------|
| `rate` | 2 | the docs may write 2 for 2.0 |
| `a`, `b` | 1, 0.25 | grouped, one default each |
| `names` | unset | |
| `pose` | `[0.0, 0.0, 0.0]` | one list |
| `flag` | true | |

## Next section

| `outside` | 1 | not in the node's section |
"""
    listed = docs_table(table, "n")
    assert listed["pose"] == [0.0, 0.0, 0.0] and "outside" not in listed
    assert mismatches(SPECS, listed, "d.md") == ["d.md: b is 0.25, the node's default is 0.5"]
    assert mismatches(SPECS, docs_table(table.replace("0.25", "0.5"), "n"), "d.md") == []
    with pytest.raises(ValueError, match="3 defaults for 2 names"):
        docs_table(table.replace("1, 0.25", "1, 0.5, 3"), "n")


def test_declare_all_declares_each_spec_with_its_descriptor():
    """The declaring side (rclpy's descriptor types, no node): FromConfig defaults come
    from the mapping (a callable sees the earlier values), Unset declares by type."""
    from rclpy.parameter import Parameter

    from certgrasp_ros.nodes.node_support import declare_all

    class Recorder:
        def __init__(self):
            self.calls = []

        def declare_parameter(self, name, default, descriptor):
            self.calls.append((name, default, descriptor))
            return type(
                "P", (), {"value": None if isinstance(default, Parameter.Type) else default}
            )()

    specs = (
        ParamSpec("size", FromConfig("size"), "s", 0.001, 2.0),
        ParamSpec("sizes", FromConfig("tag.sizes"), "ss"),
        ParamSpec("n", 3, "n", 0, 9, read_only=True),
        ParamSpec("names", Unset("string_array"), "nn"),
        ParamSpec("mode", "a", "m", constraints="a | b"),
    )
    node = Recorder()
    values = declare_all(
        node, specs, {"size": 0.04, "sizes": lambda declared: [declared["size"]] * 2}
    )
    assert values == {"size": 0.04, "sizes": [0.04, 0.04], "n": 3, "names": None, "mode": "a"}
    desc = {name: d for name, _, d in node.calls}
    assert node.calls[3][1] is Parameter.Type.STRING_ARRAY
    r = desc["size"].floating_point_range[0]
    assert (r.from_value, r.to_value) == (0.001, 2.0) and not desc["size"].integer_range
    r = desc["n"].integer_range[0]
    assert (r.from_value, r.to_value, r.step) == (0, 9, 1) and desc["n"].read_only
    assert desc["mode"].additional_constraints == "a | b" and not desc["mode"].read_only
    with pytest.raises(KeyError):
        declare_all(Recorder(), specs[:1])
