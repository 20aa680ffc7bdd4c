"""OUT_DIR/results.csv and OUT_DIR/plans: one row and one plan file per object, kept whole.

Only the driver writes here, one object at a time: the plan file first (temp file and
rename), then the row, appended as one line and fsynced. A batch killed at any point
leaves complete rows, at most one partial last line (no newline yet) and possibly a plan
without its row; `open_results(resume=True)` drops those and rewrites the file
atomically, so the objects are planned again and no row is duplicated or lost.
"""

from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

from certgrasp_ros.errors import InputError

RESULTS = "results.csv"
PLANS = "plans"
SETTINGS = "batch.json"  # the INPUT and options a resumed batch must match
COLUMNS = (
    "object",
    "certified",
    "reason",
    "theta_deg",
    "time_to_certified_s",
    "total_time_s",
    "q0_theta_min_deg",
    "q0_theta_max_deg",
    "box_x_min_m",
    "box_x_max_m",
    "box_y_min_m",
    "box_y_max_m",
    "box_theta_min_deg",
    "box_theta_max_deg",
    "solver",
    "plan_file",
)


@dataclass
class Existing:
    """What a resumed batch finds: the complete rows kept, by object name, and how many
    lines were dropped (a partial last line, rows whose plan file is gone)."""

    rows: dict[str, dict]
    dropped: int = 0


def to_row(result: dict, plan_file: str) -> dict:
    """The CSV row (strings) of a job result; `plan_file` relative to OUT_DIR, or ''."""
    theta = result.get("q0_theta_range_deg") or (None, None)
    box = result.get("inner_box") or {}
    values = {
        "object": result["object"],
        "certified": "true" if result["certified"] else "false",
        "reason": " ".join(str(result.get("reason") or "").split()),  # one physical line
        "theta_deg": result.get("theta_deg"),
        "time_to_certified_s": result.get("time_to_certified_s"),
        "total_time_s": result.get("total_time_s"),
        "q0_theta_min_deg": _round(theta[0], 3),
        "q0_theta_max_deg": _round(theta[1], 3),
        "solver": result.get("solver") or "",
        "plan_file": plan_file,
    }
    for key, unit in (("x", "m"), ("y", "m"), ("theta", "deg")):
        lo, hi = box.get(key if key != "theta" else "theta_deg") or (None, None)
        digits = 6 if unit == "m" else 3
        values[f"box_{key}_min_{unit}"] = _round(lo, digits)
        values[f"box_{key}_max_{unit}"] = _round(hi, digits)
    return {k: "" if values[k] is None else str(values[k]) for k in COLUMNS}


def check_settings(out_dir: Path, settings: dict, resume: bool) -> None:
    """Write OUT_DIR/batch.json for a new batch; a resumed one must match it (InputError):
    rows planned with another range or robot would not be one batch."""
    path = out_dir / SETTINGS
    results = out_dir / RESULTS
    if not resume:
        if results.exists() and results.read_text(errors="replace").strip() not in (
            "",
            ",".join(COLUMNS),
        ):  # anything beyond the header
            raise InputError(
                f"{results} exists: pass --resume to continue that batch, or choose another -o"
            )
        _write_atomic(path, json.dumps(settings, indent=2) + "\n")
        return
    if not path.exists():
        if results.exists():
            raise InputError(f"{path} is missing: {results} is not from `certgrasp batch`")
        _write_atomic(path, json.dumps(settings, indent=2) + "\n")
        return
    try:
        before = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        raise InputError(f"{path}: unreadable; remove it to resume anyway") from None
    diff = [k for k in settings if before.get(k) != settings[k]]
    if diff:
        what = ", ".join(f"{k} {before.get(k)!r} then, {settings[k]!r} now" for k in diff)
        raise InputError(f"--resume: {out_dir} was started with other settings ({what})")


def read_existing(out_dir: Path) -> Existing:
    """Complete rows of results.csv whose plan file (if they name one) exists; the file is
    rewritten atomically without the other lines when there are any."""
    path = out_dir / RESULTS
    if not path.exists():
        return Existing({})
    data = path.read_bytes()
    complete, _, partial = data.rpartition(b"\n")
    dropped = 1 if partial.strip() else 0
    rows: dict[str, dict] = {}
    try:
        reader = csv.DictReader(io.StringIO(complete.decode("utf-8") + "\n" if complete else ""))
        if complete and tuple(reader.fieldnames or ()) != COLUMNS:
            raise InputError(f"{path}: header is not that of `certgrasp batch`")
        for row in reader:
            if None in row or None in row.values() or not row["object"]:
                dropped += 1  # a short or long row: not written by this module
                continue
            plan = row["plan_file"]
            if (plan and not (out_dir / plan).is_file()) or row["object"] in rows:
                dropped += 1
                continue
            rows[row["object"]] = row
    except (UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"{path}: not a results file of `certgrasp batch` ({exc})") from None
    if dropped:
        _write_atomic(path, _csv_text([*rows.values()], header=True))
    return Existing(rows, dropped)


class ResultsWriter:
    """Appends rows to results.csv (header first on an empty file), one fsync per row."""

    def __init__(self, out_dir: Path) -> None:
        self.out_dir = out_dir
        self.plans = out_dir / PLANS
        self.plans.mkdir(parents=True, exist_ok=True)
        self._fd = os.open(out_dir / RESULTS, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        if os.fstat(self._fd).st_size == 0:
            self._append(_csv_text([], header=True))

    def write(self, result: dict, plan_name: str) -> dict:
        """Save the plan (if any) and append the row; returns the row."""
        plan_file = ""
        if result.get("plan") is not None:
            from certgrasp_ros.plan_file import save_plan

            save_plan(result["plan"], self.plans / plan_name)
            plan_file = f"{PLANS}/{plan_name}"
        row = to_row(result, plan_file)
        self._append(_csv_text([row], header=False))
        return row

    def close(self) -> None:
        os.close(self._fd)

    def _append(self, text: str) -> None:
        data = text.encode("utf-8")
        while data:  # one write(2) for a row in practice; a short write is continued
            data = data[os.write(self._fd, data) :]
        os.fsync(self._fd)


def _csv_text(rows: list[dict], header: bool) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=COLUMNS, lineterminator="\n")
    if header:
        writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _round(value, digits: int):
    return None if value is None else round(float(value), digits)


def plan_content(plan):
    """The plan without its timings (keys ending in `_time_s`, at any depth): what two runs
    of one request agree on, locally or on Ray, however fast their machines were."""
    if isinstance(plan, dict):
        return {k: plan_content(v) for k, v in plan.items() if not str(k).endswith("_time_s")}
    if isinstance(plan, list):
        return [plan_content(v) for v in plan]
    return plan
