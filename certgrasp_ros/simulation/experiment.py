"""Monte-Carlo validation of a plan: sample initial poses in Q0, simulate, score final poses.

This reproduces the paper's experiment (§7, "Comparison with pure force-closure grasping"):
the same initial poses are run through the certified plan and through the naive
force-closure baseline, and the final-pose errors are compared. The error is the L1 pose
distance |dx| + |dy| + l |dtheta| (metres), with l the object's radius of gyration, i.e. the
same length that weighs rotation against translation in the simulator.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from certgrasp_ros.errors import InputError
from certgrasp_ros.simulation.force_closure_baseline import force_closure_baseline
from certgrasp_ros.simulation.quasistatic import SimulationResult, mass_properties, simulate_plan

SUCCESS_TRANSLATION_M = 1e-3
SUCCESS_ROTATION_RAD = np.deg2rad(1.0)


@dataclass(frozen=True)
class PlanForSimulation:
    """The parts of a plan file (DESIGN §6) the simulator needs."""

    name: str
    pieces: list
    finger_radius: float
    waypoints: np.ndarray
    certificate: dict


def plan_from_dict(data: object, source: str = "plan") -> PlanForSimulation:
    """Validate the plan fields used here; InputError names the first missing/bad one."""
    if not isinstance(data, dict):
        raise InputError(f"{source}: a plan must be a JSON object")
    obj = data.get("object")
    if not isinstance(obj, dict) or not isinstance(obj.get("pieces"), list):
        raise InputError(f"{source}: missing object.pieces")
    radius = data.get("finger_radius")
    if not isinstance(radius, (int, float)) or isinstance(radius, bool) or radius < 0:
        raise InputError(f"{source}: finger_radius must be a non-negative number")
    try:
        wp = np.asarray(data.get("waypoints"), dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{source}: waypoints must be numbers") from exc
    if wp.ndim != 3 or wp.shape[2] != 2 or wp.shape[0] < 2:
        raise InputError(f"{source}: waypoints must be (time steps >= 2, fingers, [x, y])")
    cert = data.get("certificate") or {}
    if not isinstance(cert, dict):
        raise InputError(f"{source}: certificate must be an object")
    return PlanForSimulation(str(obj.get("name", "object")), obj["pieces"], float(radius), wp,
                             cert)


def load_plan(path: str | Path) -> PlanForSimulation:
    """Read a plan JSON file for simulation (through certgrasp_ros.plan_file when present)."""
    try:
        from certgrasp_ros.plan_file import load_plan as load_plan_file
    except ImportError:  # the shared reader is optional here; plain JSON carries the fields
        load_plan_file = None
    if load_plan_file is not None:
        return plan_from_dict(load_plan_file(path), str(path))
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError as exc:
        raise InputError(f"{path}: no such file") from exc
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{path}: not a readable JSON plan ({exc.__class__.__name__})") from exc
    return plan_from_dict(data, str(path))


def q0_box(certificate: dict) -> np.ndarray:
    """The certificate's inner box of Q0 as [[x1,x2],[y1,y2],[t1,t2]] (metres, radians)."""
    q0 = certificate.get("q0") if isinstance(certificate, dict) else None
    box = q0.get("inner_box") if isinstance(q0, dict) else None
    try:
        out = np.array([box["x"], box["y"], np.deg2rad(box["theta_deg"])], dtype=float)
    except (TypeError, KeyError, ValueError) as exc:
        raise InputError("plan certificate has no q0.inner_box {x, y, theta_deg}") from exc
    if out.shape != (3, 2) or not np.all(np.isfinite(out)) or np.any(out[:, 1] < out[:, 0]):
        raise InputError("plan certificate q0.inner_box must hold [lo, hi] ranges")
    return out


def sample_initial_poses(plan: PlanForSimulation, n: int, rng: np.random.Generator,
                         q0: str = "verifier") -> np.ndarray:
    """n initial poses (n,3) drawn from the plan's certified initial set.

    q0="verifier": re-verify the plan (certgrasp_ros.verifier) and sample its exact Q0
    (uniform by area x orientation), as the paper samples "initial configurations certified
    by our model"; InputError if the verifier does not certify the plan. q0="box": uniform
    in the stored certificate's q0.inner_box (fast, smaller, trusts the stored certificate).
    """
    if n < 1:
        raise InputError("number of samples must be at least 1")
    if q0 == "box":
        box = q0_box(plan.certificate)
        return box[:, 0] + rng.random((n, 3)) * (box[:, 1] - box[:, 0])
    if q0 != "verifier":
        raise InputError(f"unknown Q0 sampler {q0!r} (use 'verifier' or 'box')")
    from certgrasp_ros.verifier import verify_plan

    cert = verify_plan([np.asarray(p, dtype=float) for p in plan.pieces], plan.finger_radius,
                       plan.waypoints)
    poses = cert.sample_q0(n, rng)
    if not cert.certified or len(poses) < n:
        reasons = "; ".join(cert.to_dict().get("reasons", [])) or "empty Q0"
        raise InputError(f"verifier does not certify this plan ({reasons}); "
                         "use the box sampler to simulate it anyway")
    return np.asarray(poses, dtype=float)


def pose_errors(final_poses: np.ndarray, goal: np.ndarray, char_length: float) -> dict:
    """Per-run |dx|, |dy|, |dtheta| (wrapped) and their L1 combination (metres)."""
    d = np.asarray(final_poses, dtype=float) - np.asarray(goal, dtype=float)
    dth = np.abs((d[:, 2] + np.pi) % (2 * np.pi) - np.pi)
    dx, dy = np.abs(d[:, 0]), np.abs(d[:, 1])
    return {"dx": dx, "dy": dy, "dtheta": dth, "l1": dx + dy + char_length * dth,
            "translation": np.hypot(dx, dy)}


@dataclass
class StrategyOutcome:
    """All runs of one strategy from the same initial poses."""

    name: str
    waypoints: np.ndarray
    results: list[SimulationResult]
    errors: dict

    @property
    def success(self) -> np.ndarray:
        return (self.errors["translation"] <= SUCCESS_TRANSLATION_M) & (
            self.errors["dtheta"] <= SUCCESS_ROTATION_RAD)

    def summary(self) -> dict:
        l1 = self.errors["l1"]
        return {
            "strategy": self.name,
            "runs": len(self.results),
            "success_rate": float(self.success.mean()),
            "l1_error_m": {"median": float(np.median(l1)), "p90": float(np.percentile(l1, 90)),
                           "max": float(l1.max()), "mean": float(l1.mean())},
            "max_translation_error_m": float(self.errors["translation"].max()),
            "max_rotation_error_deg": float(np.rad2deg(self.errors["dtheta"].max())),
            "jammed_runs": int(sum(r.jammed for r in self.results)),
            "started_in_collision": int(sum(r.initial_penetration > 1e-5 for r in self.results)),
            "max_penetration_m": float(max(r.max_penetration for r in self.results)),
            "mean_finger_travel_m": float(np.mean(np.linalg.norm(
                self.waypoints[0] - self.waypoints[-1], axis=1))),
        }


def run_strategy(name: str, plan: PlanForSimulation, waypoints: np.ndarray,
                 initial_poses: np.ndarray, **sim_options) -> StrategyOutcome:
    """Simulate one finger trajectory from every initial pose."""
    results = [simulate_plan(plan.pieces, plan.finger_radius, waypoints, q, **sim_options)
               for q in initial_poses]
    c = mass_properties(plan.pieces).radius_of_gyration
    errors = pose_errors(np.array([r.final_pose for r in results]), np.zeros(3), c)
    return StrategyOutcome(name, np.asarray(waypoints), results, errors)


def compare_strategies(plan: PlanForSimulation, n_samples: int, seed: int, *,
                       baseline: bool = True, baseline_grasp: str = "plan",
                       q0: str = "verifier", **sim_options) -> tuple[np.ndarray, list]:
    """Sample Q0 once, run the certified plan (and the baseline) from the same poses.

    baseline_grasp: "plan" (baseline ends at the plan's final contacts), "search"
    (baseline ends at an independently searched best form-closure grasp) or "both"; q0: see
    sample_initial_poses.
    """
    rng = np.random.default_rng(seed)
    poses = sample_initial_poses(plan, n_samples, rng, q0=q0)
    # with the verifier sampler the plan was just certified; otherwise trust the file
    certified = q0 == "verifier" or bool(plan.certificate.get("certified"))
    label = "certified" if certified else "plan (not certified)"
    outcomes = [run_strategy(label, plan, plan.waypoints, poses, **sim_options)]
    if baseline:
        if baseline_grasp not in ("plan", "search", "both"):
            raise InputError(f"unknown baseline grasp {baseline_grasp!r}")
        grasps = ["plan", "search"] if baseline_grasp == "both" else [baseline_grasp]
        for grasp in grasps:
            naive = force_closure_baseline(plan.pieces, plan.finger_radius, plan.waypoints,
                                           grasp=grasp, seed=seed, clear_of=poses)
            name = "force-closure baseline" + (" (searched grasp)" if grasp == "search"
                                               else "")
            outcomes.append(run_strategy(name, plan, naive, poses, **sim_options))
    return poses, outcomes
