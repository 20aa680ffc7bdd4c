"""Quasi-static, frictionless planar pushing of a polygonal object by disc fingers.

Model (the classic quasi-static pushing model with an ellipsoidal limit surface, e.g.
Lynch & Mason; Zhou et al. 2018 use a richer convex limit surface): the object lies on a
table with uniform support pressure, so it moves only when pushed and, for a given set of
frictionless finger contacts, the object twist V (about the centre of friction) minimises
the dissipation ``V^T diag(1, 1, c^2) V`` subject to non-penetration. The KKT conditions
of that least-norm problem are exactly the quasi-static balance: the twist is proportional
to a non-negative combination of the contact normal wrenches, with complementarity.

Time stepping: the fingers follow the plan's straight segments in sub-steps no longer than
``max_step``; after each sub-step the non-penetration constraints are linearised at the
current contacts and the least-norm twist is found by least-distance programming (LDP,
solved exactly via NNLS, Lawson & Hanson ch. 23); this is repeated, each solve moving the
object at most two sub-steps (a trust region, so a near-singular squeeze is followed rather
than jumped), until penetration is below ``tol``. Fingers are position-controlled but very
stiff springs (``lag_stiffness``): when no object motion can make room for them (the
object is squeezed, jammed, or already immobilised), they stop short of their commanded
position instead of penetrating. A finger lag above ``jam_tol`` is reported as a jam.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import nnls

from certgrasp_ros.errors import InputError
from certgrasp_ros.simulation.contact_geometry import PackedPieces, pack_pieces, piece_distances


@dataclass
class SimulationResult:
    """What happened to the object under one finger trajectory (goal frame, SI units)."""

    final_pose: np.ndarray  # (3,) x, y, theta of the object frame in the goal frame
    poses: np.ndarray  # (M,3) pose after every sub-step, first row = initial pose
    finger_paths: np.ndarray  # (M,N,2) actual finger centres (commanded minus lag)
    waypoint_steps: list[int]  # index into poses at which each waypoint was reached
    max_penetration: float  # m, worst finger-object overlap after contact resolution
    initial_penetration: float  # m, overlap before anything moved (fingers placed on object)
    max_finger_lag: float  # m, largest distance a finger was held back from its command
    jammed: bool  # a finger was held back by more than jam_tol
    n_substeps: int
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        """Summary without the trajectories (those are large)."""
        return {
            "final_pose": [float(v) for v in self.final_pose],
            "max_penetration_m": self.max_penetration,
            "initial_penetration_m": self.initial_penetration,
            "max_finger_lag_m": self.max_finger_lag,
            "jammed": self.jammed,
            "n_substeps": self.n_substeps,
            "notes": list(self.notes),
        }


@dataclass(frozen=True)
class MassProperties:
    """Area, centroid (object frame) and radius of gyration of the union of the pieces."""

    area: float
    centroid: np.ndarray
    radius_of_gyration: float


def mass_properties(pieces: list) -> MassProperties:
    """Uniform-density area moments of non-overlapping convex pieces (a decomposition)."""
    area, first, second = 0.0, np.zeros(2), 0.0
    for piece in pieces:
        v = np.asarray(piece, dtype=float)
        w = np.roll(v, -1, axis=0)
        cross = v[:, 0] * w[:, 1] - w[:, 0] * v[:, 1]
        a = cross.sum() / 2.0
        sign = 1.0 if a >= 0 else -1.0
        area += abs(a)
        first += sign * np.array(
            [((v[:, 0] + w[:, 0]) * cross).sum(), ((v[:, 1] + w[:, 1]) * cross).sum()]
        ) / 6.0
        second += sign * (
            (cross * (v[:, 0] ** 2 + v[:, 0] * w[:, 0] + w[:, 0] ** 2)).sum()
            + (cross * (v[:, 1] ** 2 + v[:, 1] * w[:, 1] + w[:, 1] ** 2)).sum()
        ) / 12.0
    if area <= 0:
        raise InputError("object has zero area")
    centroid = first / area
    polar = second - area * float(centroid @ centroid)  # about the centroid
    return MassProperties(area, centroid, float(np.sqrt(max(polar, 0.0) / area)))


def _rot(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def solve_ldp(g_mat: np.ndarray, h: np.ndarray) -> np.ndarray | None:
    """min ||z|| s.t. G z >= h, exactly, via NNLS (Lawson & Hanson). None if infeasible."""
    m, n = g_mat.shape
    e_mat = np.vstack([g_mat.T, h[None, :]])
    f = np.zeros(n + 1)
    f[n] = 1.0
    u, _ = nnls(e_mat, f, maxiter=50 * max(m, 1))
    r = e_mat @ u - f
    if r[n] > -1e-12:  # residual did not separate from the origin: constraints infeasible
        return None
    return -r[:n] / r[n]


class _Stepper:
    """Contact resolution for one object: holds the packed geometry and model constants."""

    def __init__(self, packed: PackedPieces, radius: float, centroid: np.ndarray,
                 char_length: float, lag_stiffness: float, tol: float, activation: float,
                 max_iter: int, trust: float) -> None:
        self.packed, self.radius, self.centroid = packed, radius, centroid
        self.c, self.sqrt_k = char_length, np.sqrt(lag_stiffness)
        self.tol, self.activation, self.max_iter = tol, activation, max_iter
        self.trust = trust  # m: largest object move (translation or c * rotation) per solve

    def gaps(self, pose: np.ndarray, fingers_w: np.ndarray):
        """Gap (distance - radius) of each finger to each piece, with world normals/points."""
        rot = _rot(pose[2])
        local = (fingers_w - pose[:2]) @ rot  # R^T (p - t), row-wise
        d, n_obj, x_obj = piece_distances(self.packed, local)
        return d - self.radius, n_obj @ rot.T, x_obj @ rot.T + pose[:2]

    def resolve(self, pose: np.ndarray, commanded: np.ndarray, lag: np.ndarray,
                previous: np.ndarray | None = None):
        """Move object (and hold back fingers) until no finger penetrates; returns new state.

        previous: finger centres before this sub-step. If the linearised problem is
        infeasible, or penetration is not resolved within max_iter solves of at most `trust`
        object motion each (a finger wedged, or the object squeezed out faster than the
        linearisation can follow), the object stays where it was and the fingers stay at
        `previous`: the fingers are stuck this sub-step. The trust region keeps every move
        local, so a nearly singular squeeze cannot throw the object away in one solve.
        """
        n_f = commanded.shape[0]
        ok = True
        pose_in = pose.copy()
        for _ in range(self.max_iter):
            fingers = commanded + lag
            gap, n_w, x_w = self.gaps(pose, fingers)
            pen = -float(gap.min())
            if pen <= self.tol and not np.any(lag):
                break
            act_f, act_p = np.nonzero(gap < self.activation)
            if act_f.size == 0:
                lag = np.zeros_like(lag)
                continue
            normals = n_w[act_f, act_p]  # (m,2)
            g_w = pose[:2] + _rot(pose[2]) @ self.centroid
            arm = x_w[act_f, act_p] - g_w
            torque = normals[:, 1] * arm[:, 0] - normals[:, 0] * arm[:, 1]  # n . perp(arm)
            m = act_f.size
            g_mat = np.zeros((m, 3 + 2 * n_f))
            g_mat[:, 0:2] = -normals
            g_mat[:, 2] = -torque / self.c
            cols = 3 + 2 * act_f
            g_mat[np.arange(m), cols] = normals[:, 0] / self.sqrt_k
            g_mat[np.arange(m), cols + 1] = normals[:, 1] / self.sqrt_k
            h = -gap[act_f, act_p] + np.einsum("md,md->m", normals, lag[act_f])
            z = solve_ldp(g_mat, h)
            if z is None:
                ok = False
                if previous is not None:
                    pose, lag = pose_in, previous - commanded
                break
            v, omega = z[0:2], z[2] / self.c
            size = max(float(np.hypot(*v)), abs(float(z[2])))
            if size > self.trust:  # follow the least-norm direction, re-linearise after
                v, omega = v * (self.trust / size), omega * (self.trust / size)
            new_lag = (z[3:] / self.sqrt_k).reshape(n_f, 2)
            new_lag[np.linalg.norm(new_lag, axis=1) < 1e-12] = 0.0
            new_theta = pose[2] + omega
            new_g = g_w + v
            pose = np.array([*(new_g - _rot(new_theta) @ self.centroid), new_theta])
            lag = new_lag
            if pen <= self.tol and np.allclose(lag, 0.0):
                break
        fingers = commanded + lag
        gap, _, _ = self.gaps(pose, fingers)
        pen = max(0.0, -float(gap.min()))
        if ok and pen > 10.0 * self.tol and previous is not None:
            ok = False
            pose, lag = pose_in, previous - commanded
            gap, _, _ = self.gaps(pose, previous)
            pen = max(0.0, -float(gap.min()))
        return pose, lag, pen, ok


def _check_waypoints(waypoints: object) -> np.ndarray:
    try:
        wp = np.asarray(waypoints, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError("waypoints must be a list of time steps of [x, y] finger positions")\
            from exc
    if wp.ndim != 3 or wp.shape[2] != 2 or wp.shape[0] < 1 or wp.shape[1] < 1:
        raise InputError("waypoints must have shape (time steps, fingers, 2)")
    if not np.all(np.isfinite(wp)):
        raise InputError("waypoints contain non-finite values")
    return wp


def simulate_plan(
    pieces: list,
    finger_radius: float,
    waypoints: object,
    initial_pose: object,
    *,
    max_step: float | None = None,
    tol: float = 1e-5,
    lag_stiffness: float = 1e6,
    jam_tol: float = 1e-4,
    char_length: float | None = None,
    max_iter: int = 30,
) -> SimulationResult:
    """Execute a finger plan on the object starting at ``initial_pose`` (goal frame).

    pieces: convex pieces (object frame, metres); waypoints: (N_T, N, 2) finger centres in
    the goal frame, joined by straight segments; initial_pose: (x, y, theta) of the object.
    max_step: longest finger move per sub-step (default finger_radius / 4, >= 0.1 mm);
    char_length: limit-surface length c (default: radius of gyration of the object).
    """
    packed = pack_pieces(pieces)
    if not (isinstance(finger_radius, (int, float)) and finger_radius >= 0
            and np.isfinite(finger_radius)):
        raise InputError("finger_radius must be a non-negative number (metres)")
    wp = _check_waypoints(waypoints)
    pose = np.asarray(initial_pose, dtype=float).reshape(-1)
    if pose.shape != (3,) or not np.all(np.isfinite(pose)):
        raise InputError("initial_pose must be [x, y, theta]")
    props = mass_properties(pieces)
    c = float(char_length) if char_length else max(props.radius_of_gyration, 1e-6)
    step = float(max_step) if max_step else max(finger_radius / 4.0, 1e-4)
    if step <= 0:
        raise InputError("max_step must be positive")
    stepper = _Stepper(packed, float(finger_radius), props.centroid, c, lag_stiffness, tol,
                       activation=2.0 * step + 10.0 * tol, max_iter=max_iter,
                       trust=2.0 * step)

    lag = np.zeros_like(wp[0])
    gap0, _, _ = stepper.gaps(pose, wp[0])
    initial_pen = max(0.0, -float(gap0.min()))
    pose, lag, pen, ok = stepper.resolve(pose, wp[0], lag)
    poses, paths, wp_steps = [pose.copy()], [wp[0] + lag], [0]
    max_pen, max_lag, notes = pen, float(np.linalg.norm(lag, axis=1).max()), []
    if initial_pen > tol:
        notes.append(f"fingers started {initial_pen * 1e3:.2f} mm inside the object")
    for k in range(1, wp.shape[0]):
        seg = wp[k] - wp[k - 1]
        n_sub = max(1, int(np.ceil(np.linalg.norm(seg, axis=1).max() / step)))
        for s in range(1, n_sub + 1):
            commanded = wp[k - 1] + seg * (s / n_sub)
            pose, lag, pen, step_ok = stepper.resolve(pose, commanded, lag,
                                                      previous=paths[-1])
            ok = ok and step_ok
            max_pen = max(max_pen, pen)
            max_lag = max(max_lag, float(np.linalg.norm(lag, axis=1).max()))
            poses.append(pose.copy())
            paths.append(commanded + lag)
        wp_steps.append(len(poses) - 1)
    if not ok:
        notes.append("contact resolution failed at some sub-step (infeasible or unresolved "
                     "within the trust region): fingers held where they were (wedged)")
    return SimulationResult(
        final_pose=pose.copy(), poses=np.array(poses), finger_paths=np.array(paths),
        waypoint_steps=wp_steps, max_penetration=max_pen, initial_penetration=initial_pen,
        max_finger_lag=max_lag, jammed=max_lag > jam_tol, n_substeps=len(poses) - 1,
        notes=notes,
    )
