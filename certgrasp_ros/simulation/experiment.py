"""Monte-Carlo validation of a plan: sample initial poses in Q0, simulate, score final poses.

This reproduces the paper's experiments (§7, "Simulated Experiments" and "Comparison with
pure force-closure grasping"): initial poses are drawn from the verifier's certified Q0, the
same poses are run through the certified plan (and through the naive force-closure
baseline), and the final poses are scored. The error is the paper's L1 pose distance with
translation in millimetres and rotation in degrees, |dx| + |dy| + |dtheta|; a trial succeeds
when the final translation is within 2 mm (Euclidean) and the rotation within 1 degree.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from certgrasp_ros.errors import InputError
from certgrasp_ros.plan_file import load_plan as read_plan_file
from certgrasp_ros.simulation.force_closure_baseline import force_closure_baseline
from certgrasp_ros.simulation.mujoco_scene import SceneOptions, build_scene
from certgrasp_ros.simulation.trial import TrialOptions, TrialResult, run_trial

SUCCESS_TRANSLATION_MM = 2.0
SUCCESS_ROTATION_DEG = 1.0


@dataclass(frozen=True)
class PlanForSimulation:
    """The parts of a plan file (certgrasp_ros/plan_file.py) the simulator needs."""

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
    if not isinstance(radius, (int, float)) or isinstance(radius, bool) or not radius > 0:
        raise InputError(f"{source}: finger_radius must be a positive number")
    try:
        wp = np.asarray(data.get("waypoints"), dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{source}: waypoints must be numbers") from exc
    if wp.ndim != 3 or wp.shape[2] != 2 or wp.shape[0] < 2 or wp.shape[1] < 1:
        raise InputError(f"{source}: waypoints must be (time steps >= 2, fingers, [x, y])")
    if not np.all(np.isfinite(wp)):
        raise InputError(f"{source}: waypoints contain non-finite values")
    cert = data.get("certificate") or {}
    if not isinstance(cert, dict):
        raise InputError(f"{source}: certificate must be an object")
    return PlanForSimulation(str(obj.get("name", "object")), obj["pieces"], float(radius), wp, cert)


def load_plan(path: str | Path) -> PlanForSimulation:
    """Read a plan file with the project's plan reader, then take the fields used here."""
    return plan_from_dict(read_plan_file(path), str(path))


def q0_box(certificate: dict) -> np.ndarray:
    """The certificate's box of Q0 (`plan_file.certified_box`: a held `--q0` box, else the
    inner box) as [[x1,x2],[y1,y2],[t1,t2]] (metres, radians)."""
    from certgrasp_ros.plan_file import certified_box

    q0 = certificate.get("q0") if isinstance(certificate, dict) else None
    box = certified_box(certificate) if isinstance(q0, dict) else None
    try:
        out = np.array([box["x"], box["y"], np.deg2rad(box["theta_deg"])], dtype=float)
    except (TypeError, KeyError, ValueError) as exc:
        raise InputError("plan certificate has no q0.inner_box {x, y, theta_deg}") from exc
    if out.shape != (3, 2) or not np.all(np.isfinite(out)) or np.any(out[:, 1] < out[:, 0]):
        raise InputError("plan certificate q0.inner_box must hold [lo, hi] ranges")
    return out


def sample_initial_poses(
    plan: PlanForSimulation, n: int, rng: np.random.Generator, q0: str = "verifier"
) -> np.ndarray:
    """n initial poses (n,3) drawn from the plan's certified initial set.

    q0="verifier": re-verify the plan (certgrasp_ros.verifier) and sample its exact Q0
    (uniform by area x orientation), as the paper samples "initial configurations certified
    by our model"; InputError if the verifier does not certify the plan. q0="box": uniform
    in the stored certificate's q0.inner_box (trusts the file; lets an edited or
    uncertified plan be run from the poses its certificate describes).
    """
    if n < 1:
        raise InputError("number of trials must be at least 1")
    if q0 == "box":
        box = q0_box(plan.certificate)
        return box[:, 0] + rng.random((n, 3)) * (box[:, 1] - box[:, 0])
    if q0 != "verifier":
        raise InputError(f"unknown Q0 sampler {q0!r} (use 'verifier' or 'box')")
    from certgrasp_ros.verifier import verify_plan

    cert = verify_plan(
        [np.asarray(p, dtype=float) for p in plan.pieces], plan.finger_radius, plan.waypoints
    )
    poses = cert.sample_q0(n, rng)
    if not cert.certified or len(poses) < n:
        reasons = "; ".join(cert.to_dict().get("reasons", [])) or "empty Q0"
        raise InputError(
            f"verifier does not certify this plan ({reasons}); "
            "use --q0 box to simulate it from its stored Q0 box anyway"
        )
    return np.asarray(poses, dtype=float)


def pose_errors(final_poses: np.ndarray, goal: np.ndarray | None = None) -> dict:
    """Per-trial |dx|, |dy| [mm], |dtheta| [deg] (wrapped), translation [mm] and L1."""
    final = np.asarray(final_poses, dtype=float).reshape(-1, 3)
    d = final - (np.zeros(3) if goal is None else np.asarray(goal, dtype=float))
    dth = np.rad2deg(np.abs((d[:, 2] + np.pi) % (2 * np.pi) - np.pi))
    dx, dy = np.abs(d[:, 0]) * 1e3, np.abs(d[:, 1]) * 1e3
    return {
        "dx_mm": dx,
        "dy_mm": dy,
        "dtheta_deg": dth,
        "l1": dx + dy + dth,
        "translation_mm": np.hypot(dx, dy),
    }


@dataclass
class StrategyOutcome:
    """All trials of one finger trajectory from the same initial poses."""

    name: str
    waypoints: np.ndarray
    trials: list[TrialResult]
    errors: dict
    friction: float
    speed: float  # m/s

    @property
    def success(self) -> np.ndarray:
        return (self.errors["translation_mm"] <= SUCCESS_TRANSLATION_MM) & (
            self.errors["dtheta_deg"] <= SUCCESS_ROTATION_DEG
        )

    def summary(self) -> dict:
        """The `simulate --json` keys (issue 7) first, then diagnostics."""
        l1 = self.errors["l1"]
        return {
            "trials": len(self.trials),
            "success_rate": float(self.success.mean()),
            "median_error_l1": float(np.median(l1)),
            "max_error_l1": float(l1.max()),
            "friction": self.friction,
            "strategy": self.name,
            "p90_error_l1": float(np.percentile(l1, 90)),
            "max_translation_mm": float(self.errors["translation_mm"].max()),
            "max_rotation_deg": float(self.errors["dtheta_deg"].max()),
            "jammed": int(sum(t.jammed for t in self.trials)),
            "immobilised": int(sum(t.immobilised for t in self.trials)),
            "success_and_immobilised": int(
                sum(
                    bool(s) and t.immobilised
                    for s, t in zip(self.success, self.trials, strict=True)
                )
            ),
            "started_in_collision": int(sum(t.initial_penetration > 1e-6 for t in self.trials)),
            "max_penetration_mm": float(max(t.max_penetration for t in self.trials) * 1e3),
            "finger_speed_mm_s": self.speed * 1e3,
            "error_units": "L1 = |dx| mm + |dy| mm + |dtheta| deg",
        }


def run_strategy(
    name: str,
    plan: PlanForSimulation,
    waypoints: np.ndarray,
    initial_poses: np.ndarray,
    friction: float = 0.0,
    trial_options: TrialOptions | None = None,
) -> StrategyOutcome:
    """Simulate one finger trajectory from every initial pose (one compiled scene)."""
    trial_options = trial_options or TrialOptions()
    wp = np.asarray(waypoints, dtype=float)
    scene = build_scene(
        plan.pieces, plan.finger_radius, wp.shape[1], SceneOptions(finger_friction=float(friction))
    )
    trials = [run_trial(scene, wp, q, trial_options) for q in initial_poses]
    errors = pose_errors(np.array([t.final_pose for t in trials]))
    return StrategyOutcome(name, wp, trials, errors, float(friction), trial_options.speed)


def simulate_plan(
    plan: PlanForSimulation,
    trials: int,
    seed: int = 0,
    *,
    friction: float = 0.0,
    q0: str = "verifier",
    trial_options: TrialOptions | None = None,
) -> tuple[np.ndarray, StrategyOutcome]:
    """Sample `trials` initial poses in Q0 and run the plan from each."""
    poses = sample_initial_poses(plan, trials, np.random.default_rng(seed), q0=q0)
    # Only the verifier's own verdict (q0="verifier" re-verifies, else raises) earns the
    # name; with q0="box" the certificate stored in the file is trusted, not checked.
    name = "certified" if q0 == "verifier" else "plan (file's certificate, not re-verified)"
    return poses, run_strategy(name, plan, plan.waypoints, poses, friction, trial_options)


def compare_strategies(
    plan: PlanForSimulation,
    trials: int,
    seed: int = 0,
    *,
    friction: float = 0.0,
    baseline_grasp: str = "search",
    q0: str = "verifier",
    trial_options: TrialOptions | None = None,
) -> tuple[np.ndarray, list[StrategyOutcome]]:
    """The certified plan and the force-closure baseline from the same initial poses.

    baseline_grasp: "search" (the paper's baseline: the best-quality form-closure grasp,
    found independently of the plan) or "plan" (the plan's own final contacts, approached
    perpendicularly: isolates the reaching motion).
    """
    poses, certified = simulate_plan(
        plan, trials, seed, friction=friction, q0=q0, trial_options=trial_options
    )
    naive = force_closure_baseline(
        plan.pieces, plan.finger_radius, plan.waypoints, grasp=baseline_grasp, clear_of=poses
    )
    baseline = run_strategy("force-closure baseline", plan, naive, poses, friction, trial_options)
    return poses, [certified, baseline]
