"""Inverse kinematics of one arm's tool frame: damped least squares with joint limits.

Each iteration linearises the SE(3) error (Pinocchio's log6 of the current-to-target
placement, in the tool frame) with the frame Jacobian restricted to the arm's joints, takes a
damped least-squares step, adds a null-space pull towards the arm's preferred posture (the
7-DoF arms are redundant: this keeps the elbow where the configuration wants it), limits the
step and clamps the joints inside their limits minus a margin. Non-convergence comes back
as a result with `converged=False` and a message; callers decide how to report it.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from certgrasp_ros.robot.config import IKSettings
from certgrasp_ros.robot.model import ArmKinematics, RobotModel

_STALL_ITERATIONS = 25  # iterations without a 2 % error decrease: give up
_POSTURE_OFF_ERROR = 1e-3  # |log6 error| below which the posture term is switched off
_POSTURE_MAX_STEP = 0.02  # rad: cap of the null-space pull per iteration
_LIMIT_ZONE = 0.5  # rad: joint-limit avoidance acts this close to a limit (inside the margin)
_LIMIT_GAIN = 0.2  # per iteration, times the depth into the zone


@dataclass(frozen=True)
class IKResult:
    q: np.ndarray  # full configuration (only this arm's joints changed)
    converged: bool
    iterations: int
    position_error: float  # m, tool frame origin vs target
    rotation_error: float  # rad
    message: str


def _tool_error(
    robot: RobotModel, arm: ArmKinematics, q: np.ndarray, oMtarget: pin.SE3
) -> tuple[np.ndarray, pin.SE3]:
    m, d = robot.model, robot.data
    pin.computeJointJacobians(m, d, q)
    pin.updateFramePlacement(m, d, arm.tool_frame)
    iMd = d.oMf[arm.tool_frame].actInv(oMtarget)
    return pin.log6(iMd).vector, iMd


def _posture_pull(
    posture_gain: float,
    size: float,
    q_pref: np.ndarray,
    q_now: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
) -> np.ndarray:
    """The null-space motion of one IK step: towards the preferred posture, away from the
    joint limits, capped. `size`: the squared task error."""
    # Posture pull only while the task error is large: near the target its second-order
    # effect on the task would otherwise leave a small steady-state error.
    gain = posture_gain if size > _POSTURE_OFF_ERROR**2 else 0.0
    posture = gain * (q_pref - q_now)
    posture[-1] = 0.0  # the last joint sets the yaw; it has no preferred value
    # Joint-limit avoidance (all joints, the last one too): inside a zone near a limit,
    # push back in proportion to the depth. Without it a long motion can wind the wrist
    # into its limit, and the only way on is a 2 pi branch switch.
    depth_lo = np.maximum(0.0, (lo + _LIMIT_ZONE) - q_now)
    depth_hi = np.maximum(0.0, q_now - (hi - _LIMIT_ZONE))
    posture += _LIMIT_GAIN * (depth_lo - depth_hi)
    # a gentle drift: the null-space motion per iteration is capped
    biggest_pull = float(np.max(np.abs(posture)))
    if biggest_pull > _POSTURE_MAX_STEP:
        posture *= _POSTURE_MAX_STEP / biggest_pull
    return posture


def solve_arm_ik(
    robot: RobotModel,
    arm: ArmKinematics,
    oMtarget: pin.SE3,
    q_seed: np.ndarray,
    *,
    settings: IKSettings | None = None,
    preferred: np.ndarray | None = None,
) -> IKResult:
    """Joint positions of `arm` placing its tool frame at `oMtarget`, starting at `q_seed`."""
    s = settings or robot.cfg.ik
    m, d = robot.model, robot.data
    lo = arm.lower + s.joint_margin
    hi = arm.upper - s.joint_margin
    q_pref = np.asarray(arm.config.preferred if preferred is None else preferred, float)
    q = np.array(q_seed, float)
    q[arm.q_idx] = np.clip(q[arm.q_idx], lo, hi)
    best, best_it = np.inf, 0
    for it in range(s.max_iterations + 1):
        err, iMd = _tool_error(robot, arm, q, oMtarget)
        pos_err, rot_err = float(np.linalg.norm(err[:3])), float(np.linalg.norm(err[3:]))
        if pos_err <= s.tol_position and rot_err <= s.tol_rotation:
            return IKResult(q, True, it, pos_err, rot_err, "converged")
        if it == s.max_iterations:
            break
        size = float(err @ err)
        if size < 0.98 * best:
            best, best_it = size, it
        elif it - best_it >= _STALL_ITERATIONS:
            return _failure(
                arm, q, lo, hi, it, pos_err, rot_err, f"IK stalled after {it} iterations"
            )
        jac = pin.getFrameJacobian(m, d, arm.tool_frame, pin.ReferenceFrame.LOCAL)[:, arm.v_idx]
        jac_err = -pin.Jlog6(iMd.inverse()) @ jac
        # Levenberg-style damping grows with the error: big steps far away, exact near the goal.
        damping = s.damping + float(err @ err)
        posture = _posture_pull(s.posture_gain, size, q_pref, q[arm.q_idx], lo, hi)
        q_arm = q[arm.q_idx]
        dq = _limited_step(jac_err, err, damping, posture, q_arm, lo, hi, s.max_step)
        q[arm.q_idx] = np.clip(q_arm + dq, lo, hi)
    return _failure(
        arm,
        q,
        lo,
        hi,
        s.max_iterations,
        pos_err,
        rot_err,
        f"IK did not converge in {s.max_iterations} iterations",
    )


def _limited_step(
    jac_err: np.ndarray,
    err: np.ndarray,
    damping: float,
    posture: np.ndarray,
    q_arm: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    max_step: float,
) -> np.ndarray:
    """One IK step of the arm's joints: damped least squares on the task error `err`
    (Jacobian `jac_err`) plus the null-space `posture` pull, without the joints at a limit
    that the step would push further out, scaled down to at most `max_step` per joint."""
    eye6 = np.eye(6)
    # Active set: a joint at a limit whose step would push it further out is frozen and
    # the step recomputed without it (plain clipping would fight the task forever).
    free = np.ones(len(q_arm), bool)
    for _ in range(len(free)):
        dq = np.zeros(len(free))
        jf = jac_err[:, free]
        jac_damped = jf.T @ np.linalg.solve(jf @ jf.T + damping * eye6, eye6)
        # The posture pull goes through the exact null-space projector: a damped one would
        # leak it into the task and leave a steady-state error.
        null = np.eye(int(free.sum())) - np.linalg.pinv(jf, rcond=1e-6) @ jf
        dq[free] = -jac_damped @ err + null @ posture[free]
        pushing_out = ((q_arm <= lo + 1e-12) & (dq < 0)) | ((q_arm >= hi - 1e-12) & (dq > 0))
        blocked = free & pushing_out
        if not blocked.any():
            break
        free &= ~blocked
    biggest = float(np.max(np.abs(dq)))
    if biggest > max_step:
        dq *= max_step / biggest
    return dq


def _failure(
    arm: ArmKinematics,
    q: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    iterations: int,
    pos_err: float,
    rot_err: float,
    what: str,
) -> IKResult:
    q_arm = q[arm.q_idx]
    at_limit = np.flatnonzero((q_arm <= lo + 1e-9) | (q_arm >= hi - 1e-9))
    names = [arm.config.joints[i] for i in at_limit]
    why = f"; at joint limits: {', '.join(names)}" if names else ""
    return IKResult(
        q,
        False,
        iterations,
        pos_err,
        rot_err,
        f"{what}: position error {pos_err * 1e3:.2f} mm, rotation error "
        f"{np.rad2deg(rot_err):.2f} deg{why}",
    )


def solve_arm_ik_seeds(
    robot: RobotModel,
    arm: ArmKinematics,
    oMtarget: pin.SE3,
    seeds: Iterable[np.ndarray],
    *,
    best_margin: bool = False,
    **kwargs,
) -> IKResult:
    """Try seeds in order; the first converged result (or, with best_margin, the converged one
    farthest from its joint limits, relative to each range), else the closest failure."""
    best: IKResult | None = None
    chosen: IKResult | None = None
    chosen_margin = -np.inf
    for seed in seeds:
        result = solve_arm_ik(robot, arm, oMtarget, seed, **kwargs)
        if result.converged:
            if not best_margin:
                return result
            q_arm = result.q[arm.q_idx]
            margin = float(
                np.min(np.minimum(q_arm - arm.lower, arm.upper - q_arm) / (arm.upper - arm.lower))
            )
            if margin > chosen_margin:
                chosen, chosen_margin = result, margin
        elif best is None or result.position_error < best.position_error:
            best = result
    if chosen is not None:
        return chosen
    if best is None:
        raise ValueError("solve_arm_ik_seeds needs at least one seed")
    return best


def tool_yaw(robot: RobotModel, arm: ArmKinematics, q: np.ndarray) -> float:
    """Yaw of the arm's closing axis in the grasp plane at configuration q (rad)."""
    robot.forward(q)
    x_axis = robot.oMgrasp.rotation.T @ robot.data.oMf[arm.tool_frame].rotation[:, 0]
    return float(np.arctan2(x_axis[1], x_axis[0]))


def yaw_adjusted(
    robot: RobotModel, arm: ArmKinematics, q: np.ndarray, yaw: float, margin: float = 0.0
) -> list[np.ndarray]:
    """Copies of q whose last arm joint is turned so the closing axis points at `yaw`.

    Local IK cannot wrap the wrist through a joint limit; turning the last joint (whose axis is
    the finger axis on wrist-flange grippers) before solving gives it the right branch. The
    variants, within limits, come nearest first; if the last joint does not turn the tool about
    its finger axis the list is just [q].
    """
    last = len(arm.q_idx) - 1
    step = 1e-4
    q_probe = np.array(q, float)
    yaw0 = tool_yaw(robot, arm, q_probe)
    q_probe[arm.q_idx[last]] += step
    rate = _wrap(tool_yaw(robot, arm, q_probe) - yaw0) / step
    if abs(abs(rate) - 1.0) > 1e-3:
        return [np.array(q, float)]
    delta = _wrap(yaw - yaw0)
    out = []
    for turn in sorted((delta + k * 2.0 * np.pi for k in (-1, 0, 1)), key=abs):
        value = q[arm.q_idx[last]] + turn / rate
        if arm.lower[last] + margin <= value <= arm.upper[last] - margin:
            alt = np.array(q, float)
            alt[arm.q_idx[last]] = value
            out.append(alt)
    return out or [np.array(q, float)]


def _wrap(angle: float) -> float:
    return float((angle + np.pi) % (2.0 * np.pi) - np.pi)


def arm_seeds(
    robot: RobotModel, arm: ArmKinematics, q: np.ndarray, yaw: float | None = None
) -> list[np.ndarray]:
    """Seeds for a solve: the given configuration, then the arm's configured seed and preferred
    posture (changing only this arm's joints); with `yaw`, each also wrist-turned to it."""
    bases = [np.array(q, float)]
    for posture in (arm.config.seed, arm.config.preferred):
        alt = np.array(q, float)
        alt[arm.q_idx] = posture
        bases.append(alt)
    if yaw is None:
        return bases
    margin = robot.cfg.ik.joint_margin
    out: list[np.ndarray] = []
    for base in bases:
        for cand in yaw_adjusted(robot, arm, base, yaw, margin):
            if not any(np.allclose(cand, o) for o in out):
                out.append(cand)
    return out
