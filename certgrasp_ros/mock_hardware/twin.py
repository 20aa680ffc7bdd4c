"""Physics twin behind the mock hardware: the object on the table, pushed by the streamed joints.

Mirror mode only says that joint states follow commands; nothing checks that those joints
move the object where the certificate says. The twin closes that loop. Its joint state is
the mirror's (state = latest command), and a MuJoCo scene (`simulation.mujoco_scene`, the
same quasi-static table model as `certgrasp simulate`) holds the object and one cylinder per
finger. At every physics step each cylinder is put where forward kinematics (Pinocchio, the
robot's URDF) puts that finger for the latest commanded joints, so the fingers move exactly
as the stream says, including anything wrong in IK, time parametrisation, frames or the
stream itself. Between commands the fingers hold the last reference.

The fingers have a vertical joint too: the tips come down from the approach height and touch
the object's sides only once they are below its top face. A finger that lands on the object
or is driven into it shows up as penetration (`max_penetration`), which the experiment
reports as a jam.

Everything is in the grasp frame (the robot config's table frame): object poses are
(x, y, θ) of the object frame there, as `/mock_hardware/object_pose` publishes them.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from certgrasp_ros.errors import InputError
from certgrasp_ros.mock_hardware.mirror import MirrorHardware
from certgrasp_ros.simulation.mujoco_scene import Scene, SceneOptions, build_scene

MOVING_WINDOW_S = 0.1  # a reference that changed this recently counts as a running stream
PARKED = 10.0  # m: where a finger waits while its joints are unknown (far off the table)
MAX_ADVANCE_S = 0.1  # a stalled caller does not make the next step integrate for seconds


@dataclass(frozen=True)
class TwinSettings:
    """Physics knobs of the twin (SI units)."""

    friction: float = 0.0  # finger-object sliding friction (0: the paper's frictionless model)
    object_height: float = 0.015  # m: the printed objects' thickness (the tag sits on top)
    timestep: float = 5e-4  # s: MuJoCo step (the scene's contact time constant is 2 steps)


class TwinHardware:
    """Mirrored joint state + the object's physics; thread-safe (commands, ticks, placing)."""

    def __init__(
        self,
        robot,
        pieces: Sequence,
        settings: TwinSettings = TwinSettings(),
        mirror: MirrorHardware | None = None,
    ) -> None:
        if not settings.friction >= 0:
            raise InputError(f"twin friction must be >= 0, got {settings.friction}")
        self.robot = robot
        self.mirror = mirror or MirrorHardware()
        self.settings = settings
        self.n_fingers = sum(len(a.config.planner_fingers) for a in robot.arms.values())
        options = SceneOptions(
            finger_friction=settings.friction,
            timestep=settings.timestep,
            height=settings.object_height,
            vertical_fingers=True,
        )
        self.scene: Scene = build_scene(
            [np.asarray(p, float) for p in pieces], robot.cfg.finger_radius, self.n_fingers, options
        )
        self._index = {name: k for k, name in enumerate(robot.joint_names())}
        self._q_idx = robot.joint_indices()
        self._lock = threading.Lock()
        self._time: float | None = None
        self._last_command: dict[str, float] = {}
        self.last_motion: float | None = None
        self._fingers = np.tile([PARKED, PARKED, 1.0], (self.n_fingers, 1))
        self.max_penetration = 0.0
        self.place((0.0, 0.0, 0.0))

    # --- inputs -------------------------------------------------------------------------
    def command(self, names: Sequence[str], positions: Sequence[float], now: float) -> None:
        new = {n: float(v) for n, v in zip(names, positions, strict=False) if math.isfinite(v)}
        if any(abs(v - self._last_command.get(n, math.inf)) > 1e-9 for n, v in new.items()):
            self.last_motion = now
        self._last_command.update(new)
        self.mirror.command(names, positions, now)

    def moving(self, now: float) -> bool:
        """Whether a stream is moving the joints (a held reference is not motion)."""
        return self.last_motion is not None and now - self.last_motion < MOVING_WINDOW_S

    def place(self, pose: Sequence[float]) -> None:
        """Put the object at rest at (x, y, θ) in the grasp frame; resets the jam record."""
        x, y, th = (float(v) for v in pose)
        if not all(math.isfinite(v) for v in (x, y, th)):
            raise InputError(f"object pose must be finite numbers, got {list(pose)}")
        import mujoco

        with self._lock:
            self.scene.set_pose(np.array([x, y, th]))
            self._set_fingers(self._fingers, np.zeros_like(self._fingers))
            mujoco.mj_forward(self.scene.model, self.scene.data)
            self.max_penetration = 0.0

    # --- outputs ------------------------------------------------------------------------
    def state(self) -> tuple[list[str], list[float], list[float]]:
        return self.mirror.state()

    def object_pose(self) -> np.ndarray:
        with self._lock:
            return self.scene.pose()

    def fingers(self) -> np.ndarray:
        """(N, 3) finger tip positions in the grasp frame at the last step (parked: far)."""
        with self._lock:
            return self._fingers.copy()

    # --- physics ------------------------------------------------------------------------
    def finger_positions(self) -> np.ndarray:
        """Forward kinematics of the mirrored joints: (N, 3) tips in the grasp frame."""
        names, positions, _ = self.mirror.state()
        if not set(self._index) <= set(names):
            return np.tile([PARKED, PARKED, 1.0], (self.n_fingers, 1))
        q = self.robot.seed_configuration()
        values = dict(zip(names, positions, strict=True))
        q[self._q_idx] = [values[n] for n in self.robot.joint_names()]
        tips = self.robot.fingers_in_grasp(q)
        return np.array([tips[k] for k in range(self.n_fingers)])

    def advance(self, now: float) -> None:
        """Integrate up to monotonic time `now` with the fingers at the latest reference."""
        import mujoco

        target = self.finger_positions()
        with self._lock:
            if self._time is None:
                self._time = now
            dt = min(now - self._time, MAX_ADVANCE_S)
            self._time = now
            m, d = self.scene.model, self.scene.data
            steps = int(round(dt / m.opt.timestep))
            if steps <= 0:
                return
            # the finger moved to `target` during this interval: its velocity over it lets the
            # contact solver see a push rather than a finger appearing inside the object
            velocity = (target - self._fingers) / (steps * m.opt.timestep)
            velocity[np.abs(self._fingers[:, 0]) >= PARKED] = 0.0
            self._fingers = target
            for _ in range(steps):
                self._set_fingers(target, velocity)
                mujoco.mj_step(m, d)
                if d.ncon:
                    depth = -float(d.contact.dist[: d.ncon].min())
                    self.max_penetration = max(self.max_penetration, depth)

    def _set_fingers(self, xyz: np.ndarray, velocity: np.ndarray) -> None:
        d = self.scene.data
        d.qpos[3:] = np.asarray(xyz, float).ravel()
        d.qvel[3:] = np.asarray(velocity, float).ravel()
