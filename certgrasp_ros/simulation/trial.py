"""One simulated execution of a finger plan in MuJoCo, and what became of the object.

The fingers follow the plan's waypoints along straight segments, every segment timed so the
fastest finger moves at ``speed``; then they hold still for ``settle`` seconds and the
final pose is read. Two more verdicts:

* **jammed**: at some instant a finger was more than ``jam_depth`` inside the object. The
  fingers are kinematic, so when the object cannot get out of their way (squeezed between
  fingers, wedged by friction) they push into it; a real finger would stall or crush the
  object. Normal pushing penetrates about a micrometre (docs/simulation.md).
* **immobilised**: with the fingers held at their final positions, six small test loads
  (+-x, +-y, +-torque; each a load that would drag the free object at ``probe_speed``,
  3 mm in ``probe_time``) are applied in turn, each from the same saved final state. The
  object is immobilised if under every load it moves less than ``probe_bound`` (0.25 mm;
  translation plus radius of gyration times rotation). A held object yields only by the
  soft contacts' compliance: measured up to ~50 µm (more as the grasp's closure margin
  shrinks, in steps when a contact point jumps along an edge, plus a few µm of chatter).
  A free or caged-but-loose object moves by millimetres, and one wedged by friction that
  slips at more than ~1/12 of the free speed passes the bound within the probe.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from certgrasp_ros.errors import InputError
from certgrasp_ros.simulation.mujoco_scene import Scene


@dataclass(frozen=True)
class TrialOptions:
    """Execution and verdict settings (SI units)."""

    speed: float = 0.01  # m/s, fastest finger along each segment
    settle: float = 0.1  # s, fingers still before the final pose is read
    jam_depth: float = 2e-4  # m of finger-object penetration that counts as a jam
    probe_time: float = 0.3  # s per immobilisation test load
    probe_speed: float = 0.01  # m/s the free object would move at under a test load
    probe_bound: float = 2.5e-4  # m: moving further than this under a test load: not held


@dataclass
class TrialResult:
    """Outcome of one trial (object pose in the goal frame, SI units)."""

    initial_pose: np.ndarray
    final_pose: np.ndarray
    max_penetration: float  # m, deepest finger-object overlap during the trajectory
    initial_penetration: float  # m, fingers placed on the object at t = 0
    jammed: bool
    immobilised: bool
    probe_displacement: float  # m, largest displacement under the test loads
    path: np.ndarray = field(repr=False)  # (M,3) object pose at every waypoint, then final
    notes: list[str] = field(default_factory=list)


def _penetration(scene: Scene) -> float:
    n = scene.data.ncon
    return max(0.0, -float(scene.data.contact.dist[:n].min())) if n else 0.0


def run_trial(
    scene: Scene,
    waypoints: np.ndarray,
    initial_pose: np.ndarray,
    options: TrialOptions = TrialOptions(),
) -> TrialResult:
    """Execute waypoints (N_T, N, 2) from initial_pose (x, y, theta) in a compiled scene."""
    import mujoco

    if not options.speed > 0:
        raise InputError("finger speed must be positive")
    wp = np.asarray(waypoints, dtype=float)
    if wp.ndim != 3 or wp.shape[1] != scene.n_fingers or wp.shape[2] != 2:
        raise InputError(f"waypoints must have shape (time steps, {scene.n_fingers}, 2)")
    m, d = scene.model, scene.data
    dt = m.opt.timestep
    mujoco.mj_resetData(m, d)
    scene.set_pose(initial_pose)
    scene.set_fingers(wp[0])
    mujoco.mj_forward(m, d)
    initial_pen = _penetration(scene)
    notes = []
    if initial_pen > options.jam_depth:
        notes.append(f"fingers start {initial_pen * 1e3:.2f} mm inside the object")
    max_pen, path = 0.0, [scene.pose()]
    for k in range(1, wp.shape[0]):
        seg = wp[k] - wp[k - 1]
        n = max(1, int(np.ceil(np.linalg.norm(seg, axis=1).max() / options.speed / dt)))
        vel = seg / (n * dt)
        for s in range(n):
            scene.set_fingers(wp[k - 1] + seg * (s / n), vel)
            mujoco.mj_step(m, d)
            if d.ncon:
                max_pen = max(max_pen, _penetration(scene))
        path.append(scene.pose())
    for _ in range(int(round(options.settle / dt))):
        scene.set_fingers(wp[-1])
        mujoco.mj_step(m, d)
    final = scene.pose()
    path.append(final)
    probe = _probe(scene, wp[-1], options)
    jammed = max_pen > options.jam_depth
    if jammed:
        notes.append(f"fingers pushed {max_pen * 1e3:.2f} mm into the object (jam)")
    return TrialResult(
        np.asarray(initial_pose, dtype=float),
        final,
        max_pen,
        initial_pen,
        jammed,
        probe < options.probe_bound,
        probe,
        np.array(path),
        notes,
    )


def _probe(scene: Scene, fingers: np.ndarray, options: TrialOptions) -> float:
    """Largest displacement of the object under the six test loads (m)."""
    import mujoco

    m, d = scene.model, scene.data
    kind = mujoco.mjtState.mjSTATE_INTEGRATION
    saved = np.empty(mujoco.mj_stateSize(m, kind))
    mujoco.mj_getState(m, d, saved, kind)
    force = float(m.dof_damping[0]) * options.probe_speed
    rho = scene.radius_of_gyration
    loads = [
        (force, 0, 0),
        (-force, 0, 0),
        (0, force, 0),
        (0, -force, 0),
        (0, 0, force * rho),
        (0, 0, -force * rho),
    ]
    steps = max(1, int(round(options.probe_time / m.opt.timestep)))
    start = d.qpos[:3].copy()
    worst = 0.0
    for load in loads:
        mujoco.mj_setState(m, d, saved, kind)
        d.qfrc_applied[:3] = load
        for _ in range(steps):
            scene.set_fingers(fingers)
            mujoco.mj_step(m, d)
            q = d.qpos[:3] - start
            moved = float(np.hypot(q[0], q[1]) + rho * abs(q[2]))
            worst = max(worst, moved)
            if moved >= options.probe_bound:  # not held: no need to watch it go further
                break
    d.qfrc_applied[:] = 0.0
    mujoco.mj_setState(m, d, saved, kind)
    return worst
