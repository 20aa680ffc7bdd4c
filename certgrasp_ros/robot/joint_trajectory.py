"""From a certified finger plan to a timed joint trajectory for both arms, or a reason why not.

The plan's fingers move on straight segments between waypoints, given in the goal frame (the
object's goal pose `plan["goal"]` = (x, y, yaw) in the grasp frame, zero by default). Each
gripper holds two of them: per sample along a segment, its centre is their midpoint, its yaw
the direction from its first finger to its second and its opening their distance (which
fixes the gripper joint). The motion is: start `approach_height` above the first waypoint,
descend vertically, follow the waypoints, retreat vertically. Segments are sampled finely
(`cartesian_step`) so that the executor's linear interpolation in joint space stays on the
straight finger segments, and every sample is solved by IK seeded with the previous one (a
fresh multi-seed solve only if that fails).

Nothing is returned unchecked: an independent forward-kinematics pass asserts that every
point puts every finger within `position_tolerance` of its planned position with the finger
axes vertical within `vertical_tolerance`, that joint-space midpoints stay on the segments,
that no joint limit is crossed, that the grippers' footprints keep `hand_clearance` apart
(computed exactly from the forward-kinematics finger positions), that times increase
strictly and that no joint exceeds its velocity limit. Any failure raises `KinematicsError`
naming the waypoint, arm or finger and the size of the error.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from certgrasp_ros.errors import InputError
from certgrasp_ros.robot.config import RobotConfig, load_robot_config
from certgrasp_ros.robot.errors import CollisionError, KinematicsError
from certgrasp_ros.robot.footprint import footprint_polygon, placed_footprint
from certgrasp_ros.robot.ik import arm_seeds, solve_arm_ik, solve_arm_ik_seeds
from certgrasp_ros.robot.model import RobotModel
from certgrasp_ros.robot.time_parametrization import segment_times

_MAX_BRANCH_JUMP = 0.5  # rad: a fresh IK solution this far from the previous point is a jump


@dataclass(frozen=True)
class _Sample:
    fingers: np.ndarray  # (N, 3) planned point-finger positions, grasp frame
    label: str  # where on the plan this sample is, for messages


def plan_goal(plan: dict) -> np.ndarray:
    """The plan's goal pose (x, y, yaw) of the object in the grasp frame; default zero."""
    try:
        goal = np.asarray(plan.get("goal", (0.0, 0.0, 0.0)), dtype=float)
    except (TypeError, ValueError):
        raise InputError("plan goal must be three numbers [x, y, yaw]") from None
    if goal.shape != (3,) or not np.all(np.isfinite(goal)):
        raise InputError("plan goal must be three finite numbers [x, y, yaw]")
    return goal


def _waypoints(plan: dict, n_fingers: int) -> np.ndarray:
    """Plan waypoints (goal frame) expressed in the grasp frame, (N_T, N, 2)."""
    try:
        wp = np.asarray(plan["waypoints"], dtype=float)
    except KeyError:
        raise InputError("plan has no 'waypoints'") from None
    except (TypeError, ValueError):
        raise InputError("plan waypoints must be numbers") from None
    if wp.ndim != 3 or wp.shape[2] != 2 or wp.shape[0] < 1:
        raise InputError(f"plan waypoints must have shape (time steps, fingers, 2), got {wp.shape}")
    if wp.shape[1] != n_fingers:
        raise InputError(
            f"plan has {wp.shape[1]} fingers but the robot's grippers hold {n_fingers}"
        )
    if not np.all(np.isfinite(wp)):
        raise InputError("plan waypoints must be finite")
    x, y, yaw = plan_goal(plan)
    c, s = np.cos(yaw), np.sin(yaw)
    return wp @ np.array([[c, -s], [s, c]]).T + np.array([x, y])


def _segments(wp: np.ndarray, cfg: RobotConfig) -> list[list[_Sample]]:
    """Keyframes (approach, waypoints, retreat) sampled into straight finger segments."""
    lift = np.array([0.0, 0.0, cfg.approach_height])
    flat = [np.column_stack([w, np.zeros(len(w))]) for w in wp]
    keys = [(flat[0] + lift, "approach above waypoint 0")]
    keys += [(f, f"waypoint {k}") for k, f in enumerate(flat)]
    keys.append((flat[-1] + lift, f"retreat above waypoint {len(flat) - 1}"))
    if cfg.approach_height <= 0:
        keys = keys[1:-1]
    segments = [[_Sample(keys[0][0], keys[0][1])]]
    for (a, la), (b, lb) in zip(keys, keys[1:], strict=False):
        travel = float(np.max(np.linalg.norm(b - a, axis=1)))
        if travel < 1e-9:
            continue  # no motion: no new points
        n = max(1, int(np.ceil(travel / cfg.trajectory.cartesian_step)))
        seg = []
        for i in range(1, n + 1):
            s = i / n
            label = lb if i == n else f"between {la} and {lb} (s = {s:.2f})"
            seg.append(_Sample((1 - s) * a + s * b, label))
        segments.append(seg)
    return segments


def _gripper_pose(fingers: np.ndarray, pair: tuple[int, int]) -> tuple[np.ndarray, float, float]:
    """Centre (x, y, height), yaw and opening of a gripper holding fingers pair = (i, j)."""
    pi, pj = fingers[pair[0]], fingers[pair[1]]
    d = pj[:2] - pi[:2]
    return 0.5 * (pi + pj), float(np.arctan2(d[1], d[0])), float(np.linalg.norm(d))


def _solve_sample(
    robot: RobotModel, sample: _Sample, q_prev: np.ndarray, fresh: bool
) -> np.ndarray:
    q = q_prev.copy()
    for arm in robot.arms.values():
        centre, yaw, opening = _gripper_pose(sample.fingers, arm.config.planner_fingers)
        lo, hi = arm.opening_range()
        if not lo - 1e-9 <= opening <= hi + 1e-9:
            i, j = arm.config.planner_fingers
            raise KinematicsError(
                f"{sample.label}: fingers {i} and {j} are {opening * 1e3:.1f} mm apart, outside "
                f"the {arm.name} gripper's range {lo * 1e3:.1f}..{hi * 1e3:.1f} mm"
            )
        q[arm.gripper_q_idx] = np.clip(
            arm.gripper_value(opening), arm.gripper_lower, arm.gripper_upper
        )
        target = robot.tool_target(centre[:2], yaw, float(centre[2]))
        if fresh:  # the first point: of all seeds, the solution farthest from the limits
            result = solve_arm_ik_seeds(
                robot, arm, target, arm_seeds(robot, arm, q, yaw), best_margin=True
            )
        else:
            result = solve_arm_ik(robot, arm, target, q)
            if not result.converged:
                retry = solve_arm_ik_seeds(robot, arm, target, arm_seeds(robot, arm, q, yaw))
                if retry.converged:
                    jump = np.abs(retry.q[arm.q_idx] - q[arm.q_idx])
                    if np.max(jump) > _MAX_BRANCH_JUMP:
                        name = arm.config.joints[int(np.argmax(jump))]
                        raise KinematicsError(
                            f"{sample.label}: {arm.name} arm must switch IK branch ({name} "
                            f"would jump {np.max(jump):.2f} rad): {result.message}"
                        )
                result = retry
        if not result.converged:
            raise KinematicsError(
                f"{sample.label}: {arm.name} arm cannot reach gripper centre "
                f"({centre[0]:.3f}, {centre[1]:.3f}) m, yaw "
                f"{np.rad2deg(yaw):.0f} deg: {result.message}"
            )
        q[arm.q_idx] = result.q[arm.q_idx]
    return q


@dataclass
class _Worst:
    """The largest errors and the least hand gap over the points checked so far: the
    summary of a trajectory that passes."""

    position: float = 0.0  # m, a finger from its planned position
    tilt: float = 0.0  # rad, a finger axis from vertical
    interpolation: float = 0.0  # m, a joint-space midpoint's finger from its segment
    hand_gap: float = np.inf  # m, between the grippers' footprints


def _check(
    robot: RobotModel, samples: list[_Sample], qs: np.ndarray, times: np.ndarray, v_max: np.ndarray
) -> dict:
    """Independent FK checks of the final points; raises KinematicsError on any violation."""
    cfg = robot.cfg
    idx = robot.joint_indices()
    names = robot.joint_names()
    lower, upper = robot.model.lowerPositionLimit[idx], robot.model.upperPositionLimit[idx]
    worst = _Worst()
    polygon = footprint_polygon(robot)
    for k, (sample, q) in enumerate(zip(samples, qs, strict=True)):
        q_full = robot.q_neutral.copy()
        q_full[idx] = q
        _check_limits(sample, q, lower, upper, names)
        fingers = robot.fingers_in_grasp(q_full)
        _check_fingers(sample, fingers, cfg.trajectory.position_tolerance, worst)
        _check_hands(robot, sample, fingers, polygon, worst)  # tilts use this point's FK
        if k > 0:
            q_mid = robot.q_neutral.copy()
            q_mid[idx] = 0.5 * (qs[k - 1] + q)
            _check_midpoint(robot, samples[k - 1], sample, q_mid, worst)
    ratio = _velocity_ratios(samples, qs, times, v_max, names)
    summary = {
        "max_finger_error_m": worst.position,
        "max_tilt_deg": float(np.rad2deg(worst.tilt)),
        "max_interpolation_error_m": worst.interpolation,
        "min_hand_gap_m": worst.hand_gap,
        "max_velocity_ratio": float(np.max(ratio)) if ratio.size else 0.0,
    }
    if cfg.collision is not None:
        summary["min_link_distance_m"] = _check_collisions(robot, samples, qs, times)
    return summary


def _check_limits(
    sample: _Sample, q: np.ndarray, lower: np.ndarray, upper: np.ndarray, names: list[str]
) -> None:
    """KinematicsError naming the first joint of point `q` outside its limits."""
    bad = np.flatnonzero((q < lower - 1e-9) | (q > upper + 1e-9))
    if bad.size:
        j = bad[0]
        raise KinematicsError(
            f"{sample.label}: joint {names[j]} = {q[j]:.4f} outside its "
            f"limits [{lower[j]:.4f}, {upper[j]:.4f}]"
        )


def _check_fingers(
    sample: _Sample, fingers: dict[int, np.ndarray], tolerance: float, worst: _Worst
) -> None:
    """KinematicsError when a finger is farther than `tolerance` from its planned position."""
    for f, planned in enumerate(sample.fingers):
        err = float(np.linalg.norm(fingers[f] - planned))
        worst.position = max(worst.position, err)
        if err > tolerance:
            raise KinematicsError(
                f"{sample.label}: finger {f} is {err * 1e3:.2f} mm from its "
                f"planned position (tolerance "
                f"{tolerance * 1e3:.1f} mm)"
            )


def _check_hands(
    robot: RobotModel, sample: _Sample, fingers: dict[int, np.ndarray], polygon, worst: _Worst
) -> None:
    """KinematicsError when an arm's fingers tilt too far from vertical (placements of the
    last forward kinematics) or the grippers' footprints come closer than hand_clearance."""
    tr = robot.cfg.trajectory
    hands = []
    for arm in robot.arms.values():
        tilt = robot.tool_axis_tilt(arm)
        worst.tilt = max(worst.tilt, tilt)
        if tilt > tr.vertical_tolerance:
            raise KinematicsError(
                f"{sample.label}: {arm.name} fingers tilt "
                f"{np.rad2deg(tilt):.2f} deg from vertical (tolerance "
                f"{np.rad2deg(tr.vertical_tolerance):.1f} deg)"
            )
        i, j = arm.config.planner_fingers
        hands.append(footprint(fingers[i][:2], fingers[j][:2], polygon))
    gap = float(hands[0].distance(hands[1]))
    worst.hand_gap = min(worst.hand_gap, gap)
    if gap < robot.cfg.hand_clearance - 1e-9:
        raise KinematicsError(
            f"{sample.label}: the grippers' footprints are "
            f"{gap * 1e3:.1f} mm apart, less than hand_clearance "
            f"{robot.cfg.hand_clearance * 1e3:.1f} mm"
        )


def _check_midpoint(
    robot: RobotModel, previous: _Sample, sample: _Sample, q_mid: np.ndarray, worst: _Worst
) -> None:
    """KinematicsError when the joint-space midpoint `q_mid` (full configuration) of two
    points moves a finger farther than interpolation_tolerance from the straight segment
    between them."""
    tolerance = robot.cfg.trajectory.interpolation_tolerance
    mid = robot.fingers_in_grasp(q_mid)
    for f in range(len(sample.fingers)):
        line = 0.5 * (previous.fingers[f] + sample.fingers[f])
        err = float(np.linalg.norm(mid[f] - line))
        worst.interpolation = max(worst.interpolation, err)
        if err > tolerance:
            raise KinematicsError(
                f"{sample.label}: joint interpolation moves finger {f} "
                f"{err * 1e3:.2f} mm off its straight segment"
            )


def _velocity_ratios(
    samples: list[_Sample], qs: np.ndarray, times: np.ndarray, v_max: np.ndarray, names: list[str]
) -> np.ndarray:
    """Each joint's speed over its limit per interval between points; KinematicsError when
    the times do not increase or a joint is too fast."""
    dt = np.diff(times)
    if dt.size and np.min(dt) <= 0:
        k = int(np.argmin(dt)) + 1
        raise KinematicsError(f"{samples[k].label}: time_from_start not strictly increasing")
    n_joints = len(names)
    speed = np.abs(np.diff(qs, axis=0)) / dt[:, None] if dt.size else np.zeros((0, n_joints))
    ratio = speed / v_max if speed.size else np.zeros((0, n_joints))
    if ratio.size and np.max(ratio) > 1.0 + 1e-9:
        k, j = np.unravel_index(np.argmax(ratio), ratio.shape)
        raise KinematicsError(
            f"{samples[k + 1].label}: joint {names[j]} moves at "
            f"{speed[k, j]:.3f}, above its limit {v_max[j]:.3f}"
        )
    return ratio


def _check_collisions(
    robot: RobotModel, samples: list[_Sample], qs: np.ndarray, times: np.ndarray
) -> float:
    """Least link distance (m) over every stream point; raises KinematicsError on contact."""
    from certgrasp_ros.execution.trajectory import JointTrajectory, stream_samples
    from certgrasp_ros.robot.collision import CollisionChecker

    checker = CollisionChecker(robot)
    idx = robot.joint_indices()
    sampled = stream_samples(
        JointTrajectory(tuple(robot.joint_names()), times, qs), robot.cfg.stream_rate_hz
    )
    stream = sampled.positions
    follows = np.clip(np.searchsorted(times, sampled.times, side="right") - 1, 0, len(samples) - 1)
    least = np.inf
    for k, q in enumerate(stream):
        q_full = robot.q_neutral.copy()
        q_full[idx] = q
        contact = checker.worst(q_full)
        least = min(least, contact.distance)
        if contact.distance < checker.clearance:
            depth = -contact.distance * 1e3
            raise CollisionError(
                f"{samples[int(follows[k])].label} (t = {sampled.times[k]:.3f} s): "
                f"{contact.first} and {contact.second} "
                + (
                    f"overlap by {depth:.1f} mm"
                    if depth > 0
                    else f"are {-depth:.1f} mm apart, less than the clearance "
                    f"{checker.clearance * 1e3:.1f} mm"
                )
            )
    return float(least)


def footprint(finger_a: np.ndarray, finger_b: np.ndarray, polygon):
    """A gripper's footprint on the plane (shapely polygon): `polygon` (tool frame, x along
    the closing axis) around the midpoint of its two fingers, turned with them."""
    from shapely.geometry import Polygon

    return Polygon(placed_footprint(finger_a, finger_b, polygon))


def check_joint_trajectory(plan: dict, cfg: RobotConfig | str) -> dict:
    """Re-check a plan's `joint_trajectory` from the plan alone (e.g. a loaded plan file):
    every point's fingers lie on the planned path (approach, straight segments between the
    waypoints, retreat) within `position_tolerance`, every waypoint is passed in order, plus
    the vertical / limit / hand-distance / time / velocity checks. Raises KinematicsError."""
    cfg = load_robot_config(cfg)
    robot = RobotModel(cfg)
    wp = _waypoints(plan, sum(len(a.planner_fingers) for a in cfg.arms))
    traj = plan.get("joint_trajectory")
    if not isinstance(traj, dict) or not traj.get("points"):
        raise KinematicsError("plan has no joint_trajectory points")
    if list(traj.get("joint_names", [])) != robot.joint_names():
        raise KinematicsError(
            f"joint_names differ from {cfg.name}'s: expected {robot.joint_names()}"
        )
    qs = np.asarray([p["positions"] for p in traj["points"]], float)
    ts = np.asarray([p["time_from_start"] for p in traj["points"]], float)
    if qs.ndim != 2 or qs.shape[1] != len(robot.joint_names()):
        raise KinematicsError("joint_trajectory positions do not match joint_names")
    segments = _segments(wp, cfg)
    keys = [seg[-1].fingers for seg in segments]
    labels = [seg[-1].label for seg in segments]
    tol = cfg.trajectory.position_tolerance
    idx = robot.joint_indices()
    samples: list[_Sample] = []
    seg, matched = 0, 0  # on segment keys[seg-1] -> keys[seg]; keys[:matched] passed in order
    for k, q in enumerate(qs):
        q_full = robot.q_neutral.copy()
        q_full[idx] = q
        fingers = robot.fingers_in_grasp(q_full)
        p = np.array([fingers[f] for f in range(len(keys[0]))])
        while matched < len(keys) and np.max(np.linalg.norm(p - keys[matched], axis=1)) <= tol:
            matched += 1
        while True:
            a, b = keys[max(seg - 1, 0)], keys[seg]
            d = b - a
            s = float(np.clip(np.sum((p - a) * d) / max(float(np.sum(d * d)), 1e-18), 0.0, 1.0))
            foot = a + s * d
            err = float(np.max(np.linalg.norm(p - foot, axis=1)))
            if err <= tol:
                break
            if matched <= seg:
                raise KinematicsError(
                    f"trajectory point {k}: moves on without reaching "
                    f"{labels[seg]} (fingers {err * 1e3:.2f} mm off the path)"
                )
            if seg + 1 >= len(keys):
                raise KinematicsError(
                    f"trajectory point {k}: fingers {err * 1e3:.2f} mm off "
                    f"the planned path after {labels[seg]}"
                )
            seg += 1
        samples.append(_Sample(foot, f"trajectory point {k}"))
    if matched < len(keys):
        raise KinematicsError(
            f"the trajectory never reaches {labels[matched]} within {tol * 1e3:.1f} mm"
        )
    return _check(robot, samples, qs, ts, velocity_limits(robot))


def velocity_limits(robot: RobotModel) -> np.ndarray:
    """Trajectory velocity limits (joint_names order): velocity_scale x URDF limits."""
    arms = list(robot.arms.values())
    urdf = np.concatenate([a.velocity for a in arms] + [[a.gripper_velocity] for a in arms])
    return robot.cfg.velocity_scale * urdf


def plan_joint_trajectory(plan: dict, cfg: RobotConfig | str) -> dict:
    """A copy of `plan` with `joint_trajectory`, `grasp_frame`, `finger_links`, `robot` and a
    `kinematics` summary added; raises KinematicsError when any check fails."""
    t0 = time.perf_counter()
    cfg = load_robot_config(cfg)
    robot = RobotModel(cfg)
    n_fingers = sum(len(a.planner_fingers) for a in cfg.arms)
    wp = _waypoints(plan, n_fingers)
    radius = plan.get("finger_radius")
    if radius is not None and abs(float(radius) - cfg.finger_radius) > 1e-6:
        raise KinematicsError(
            f"plan finger radius {float(radius) * 1e3:.1f} mm differs from "
            f"{cfg.name}'s fingers ({cfg.finger_radius * 1e3:.1f} mm): its "
            "certificate does not hold for this robot"
        )
    segments = _segments(wp, cfg)
    v_max = velocity_limits(robot)
    samples, qs, ts = _solve_points(robot, segments, v_max)
    summary = _check(robot, samples, qs, ts, v_max)
    summary.update(
        {
            "points": len(qs),
            "duration_s": float(ts[-1]),
            "compute_time_s": time.perf_counter() - t0,
        }
    )
    out = dict(plan)
    out["joint_trajectory"] = {
        "joint_names": robot.joint_names(),
        "points": [
            {"positions": [float(v) for v in q], "time_from_start": float(t)}
            for q, t in zip(qs, ts, strict=True)
        ],
    }
    out["grasp_frame"] = {"xyz": list(cfg.grasp_xyz), "rpy": list(cfg.grasp_rpy)}
    out["finger_links"] = robot.finger_links()
    out["robot"] = cfg.name
    out["kinematics"] = summary
    return out


def _solve_points(
    robot: RobotModel, segments: list[list[_Sample]], v_max: np.ndarray
) -> tuple[list[_Sample], np.ndarray, np.ndarray]:
    """Every sample solved by IK seeded with the previous one (the first from the robot's
    seed configuration) and timed segment by segment within `v_max`: the samples, their
    joint positions (joint_names order) and times from start."""
    idx = robot.joint_indices()
    q_full = robot.seed_configuration()
    samples: list[_Sample] = []
    points: list[np.ndarray] = []
    times: list[float] = []
    t_end = 0.0
    for n_seg, seg in enumerate(segments):
        q_seg = []
        for k, sample in enumerate(seg):
            q_full = _solve_sample(robot, sample, q_full, fresh=(n_seg == 0 and k == 0))
            q_seg.append(q_full[idx].copy())
        q_seg = np.asarray(q_seg)
        if n_seg == 0:
            local = np.zeros(1)
        else:
            # prepend the segment's start (last point so far) to time the chords from it
            q_with_start = np.vstack([points[-1], q_seg])
            s = np.linspace(0.0, 1.0, len(q_with_start))
            local = segment_times(q_with_start, s, v_max, robot.cfg.trajectory.accel_time)[1:]
        samples += seg
        points += list(q_seg)
        times += list(t_end + local)
        t_end = times[-1]
    return samples, np.asarray(points), np.asarray(times)
