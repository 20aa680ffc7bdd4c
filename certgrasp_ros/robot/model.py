"""A dual-arm robot in Pinocchio, seen the way the grasp planner needs it.

Pinocchio is asked to parse `<mimic>` tags (`buildModelFromUrdf(path, mimic=True)`): the second
jaw of each gripper then becomes a `JointModelMimic` without its own coordinate, so the
configuration holds exactly one gripper coordinate per hand and both jaws always move
together. (With the default `mimic=False`, Pinocchio 4.1 turns each mimic joint into an
independent joint and a solver could open one jaw alone.)

Per arm we add one operational frame, the *tool* frame: its origin is the midpoint of the
two point fingers, its z axis the finger direction (down when the fingers stand vertical)
and its x axis the closing axis from jaw a to jaw b. A gripper pose in the grasp plane is
then (centre x, y, yaw psi) with the tool frame at R = Rz(psi) Rx(pi) in the grasp frame,
and the opening (distance between the fingers) fixes the gripper joint. Names follow
Pinocchio's habit: `oMf` is the placement of frame f in the model's world frame o, `bM*`
is expressed in the robot's base frame, `gM*` in the grasp frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from certgrasp_ros.errors import InputError
from certgrasp_ros.robot.config import ArmConfig, RobotConfig, load_robot_config

TOOL_FRAME_SUFFIX = "_certgrasp_tool"


@dataclass(frozen=True)
class ArmKinematics:
    """Index bookkeeping for one arm inside the full Pinocchio configuration."""

    config: ArmConfig
    q_idx: np.ndarray  # (7,) indices of the arm joints in q (and in v: revolute joints)
    v_idx: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray  # URDF velocity limits, rad/s
    gripper_q_idx: int
    gripper_v_idx: int
    gripper_lower: float
    gripper_upper: float
    gripper_velocity: float  # URDF limit, m/s
    tool_frame: int
    tip_frames: tuple[int, int]
    opening_at_lower: float  # distance between the point fingers at the lower gripper limit
    opening_per_unit: float  # d(opening)/d(gripper joint)

    @property
    def name(self) -> str:
        return self.config.name

    def opening_range(self) -> tuple[float, float]:
        lo = self.opening_at_lower
        hi = lo + self.opening_per_unit * (self.gripper_upper - self.gripper_lower)
        return (min(lo, hi), max(lo, hi))

    def gripper_value(self, opening: float) -> float:
        """Gripper joint value giving this distance between the two point fingers."""
        return self.gripper_lower + (opening - self.opening_at_lower) / self.opening_per_unit


class RobotModel:
    """Pinocchio model + data of a configured robot, with grasp-plane helpers."""

    def __init__(self, cfg: RobotConfig | str):
        cfg = load_robot_config(cfg)
        self.cfg = cfg
        self.model = pin.buildModelFromUrdf(str(cfg.urdf), True)
        self.base_frame = self._frame_id(cfg.base_frame)
        if self.model.frames[self.base_frame].parentJoint != 0:
            raise InputError(
                f"{cfg.name}: base frame {cfg.base_frame!r} must be fixed to the world"
            )
        self.q_neutral = pin.neutral(self.model)
        for name, value in cfg.locked_joints.items():
            self.q_neutral[self._joint(name).idx_q] = value
        self.data = self.model.createData()
        pin.framesForwardKinematics(self.model, self.data, self.q_neutral)
        self.oMbase = self.data.oMf[self.base_frame].copy()
        self.bMgrasp = pin.SE3(pin.rpy.rpyToMatrix(*cfg.grasp_rpy), np.array(cfg.grasp_xyz))
        self.oMgrasp = self.oMbase * self.bMgrasp
        self.arms = {arm.name: self._arm(arm) for arm in cfg.arms}
        self.data = self.model.createData()  # frames were added: fresh data

    # ----- construction -----------------------------------------------------------------
    def _frame_id(self, name: str) -> int:
        if not self.model.existFrame(name):
            raise InputError(f"{self.cfg.name}: frame {name!r} is not in {self.cfg.urdf.name}")
        return self.model.getFrameId(name)

    def _joint(self, name: str):
        if not self.model.existJointName(name):
            raise InputError(f"{self.cfg.name}: joint {name!r} is not in {self.cfg.urdf.name}")
        joint = self.model.joints[self.model.getJointId(name)]
        if joint.nq != 1 or joint.nv != 1:
            raise InputError(f"{self.cfg.name}: joint {name!r} is not a 1-DoF actuated joint")
        return joint

    def _arm(self, arm: ArmConfig) -> ArmKinematics:
        """One arm's index bookkeeping, limits and gripper line; adds its tool frame."""
        m = self.model
        joints = [self._joint(j) for j in arm.joints]
        q_idx = np.array([j.idx_q for j in joints])
        v_idx = np.array([j.idx_v for j in joints])
        grip = self._joint(arm.gripper_joint)
        g_lo = float(m.lowerPositionLimit[grip.idx_q])
        g_hi = float(m.upperPositionLimit[grip.idx_q])
        gripper_id = self._frame_id(arm.gripper_frame)
        tips = (self._frame_id(arm.jaw_tips[0]), self._frame_id(arm.jaw_tips[1]))
        jaws = self._jaws_in_gripper(grip, gripper_id, tips, (g_lo, 0.5 * (g_lo + g_hi), g_hi))
        gMtool = self._tool_in_gripper(arm, jaws)
        d_lo, d_hi = self._opening_line(arm, jaws)
        tool_id = self._add_tool_frame(arm, gripper_id, gMtool)
        return ArmKinematics(
            config=arm,
            q_idx=q_idx,
            v_idx=v_idx,
            lower=m.lowerPositionLimit[q_idx].copy(),
            upper=m.upperPositionLimit[q_idx].copy(),
            velocity=m.velocityLimit[v_idx].copy(),
            gripper_q_idx=int(grip.idx_q),
            gripper_v_idx=int(grip.idx_v),
            gripper_lower=g_lo,
            gripper_upper=g_hi,
            gripper_velocity=float(m.velocityLimit[grip.idx_v]),
            tool_frame=tool_id,
            tip_frames=tips,
            opening_at_lower=d_lo,
            opening_per_unit=(d_hi - d_lo) / (g_hi - g_lo),
        )

    def _jaws_in_gripper(
        self, grip, gripper_id: int, tips: tuple[int, int], values: tuple[float, ...]
    ) -> list[tuple[np.ndarray, np.ndarray]]:
        """Both jaw tips in the gripper frame at each of the gripper joint `values` (the rest
        of the robot neutral): the tool frame and the opening line come from them."""
        m = self.model
        data = m.createData()  # frames are added per arm: data must match the model
        jaws = []
        for g in values:
            q = self.q_neutral.copy()
            q[grip.idx_q] = g
            pin.framesForwardKinematics(m, data, q)
            oMg = data.oMf[gripper_id]
            jaws.append(
                (
                    oMg.actInv(data.oMf[tips[0]].translation),
                    oMg.actInv(data.oMf[tips[1]].translation),
                )
            )
        return jaws

    def _tool_in_gripper(
        self, arm: ArmConfig, jaws: list[tuple[np.ndarray, np.ndarray]]
    ) -> pin.SE3:
        """The tool frame in the gripper frame from the jaw tips at the lower, middle and
        upper gripper limit: origin at the finger midpoint (which must not move with the
        opening), x along the closing axis, z the configured finger direction (which must be
        perpendicular to it)."""
        (a_lo, b_lo), (a_mid, b_mid), (a_hi, b_hi) = jaws
        centre = 0.5 * (a_lo + b_lo)
        for a, b in ((a_mid, b_mid), (a_hi, b_hi)):
            if np.linalg.norm(0.5 * (a + b) - centre) > 1e-6:
                raise InputError(
                    f"{self.cfg.name}: arm {arm.name}: the jaws do not move "
                    "symmetrically (finger midpoint depends on the opening)"
                )
        x_axis = b_hi - a_hi
        x_axis /= np.linalg.norm(x_axis)
        z_axis = np.asarray(arm.finger_direction, float)
        z_axis /= np.linalg.norm(z_axis)
        if abs(x_axis @ z_axis) > 1e-6:
            raise InputError(
                f"{self.cfg.name}: arm {arm.name}: finger_direction is not "
                "perpendicular to the closing axis"
            )
        return pin.SE3(np.column_stack([x_axis, np.cross(z_axis, x_axis), z_axis]), centre)

    def _opening_line(
        self, arm: ArmConfig, jaws: list[tuple[np.ndarray, np.ndarray]]
    ) -> tuple[float, float]:
        """Distance between the fingers at the lower and upper gripper limit; the opening is
        taken as linear in the gripper joint, so the middle value must lie on that line."""
        d_lo, d_mid, d_hi = (float(np.linalg.norm(b - a)) for a, b in jaws)
        if abs(d_mid - 0.5 * (d_lo + d_hi)) > 1e-9 or abs(d_hi - d_lo) < 1e-6:
            raise InputError(
                f"{self.cfg.name}: arm {arm.name}: the opening is not linear in {arm.gripper_joint}"
            )
        return d_lo, d_hi

    def _add_tool_frame(self, arm: ArmConfig, gripper_id: int, gMtool: pin.SE3) -> int:
        """Add the arm's tool frame (placed `gMtool` in the gripper frame) to the model."""
        gframe = self.model.frames[gripper_id]
        tool = pin.Frame(
            arm.name + TOOL_FRAME_SUFFIX,
            gframe.parentJoint,
            gripper_id,
            gframe.placement * gMtool,
            pin.FrameType.OP_FRAME,
        )
        return self.model.addFrame(tool, False)

    # ----- configuration vectors --------------------------------------------------------
    def joint_names(self) -> list[str]:
        """Trajectory joint order: both arms' joints (config order), then the grippers."""
        names = [j for arm in self.cfg.arms for j in arm.joints]
        return names + [arm.gripper_joint for arm in self.cfg.arms]

    def joint_indices(self) -> np.ndarray:
        arms = list(self.arms.values())
        return np.concatenate([a.q_idx for a in arms] + [[a.gripper_q_idx] for a in arms])

    def seed_configuration(self) -> np.ndarray:
        """Full q with every arm at its configured seed, grippers half open."""
        q = self.q_neutral.copy()
        for arm in self.arms.values():
            q[arm.q_idx] = arm.config.seed
            q[arm.gripper_q_idx] = 0.5 * (arm.gripper_lower + arm.gripper_upper)
        return q

    # ----- grasp plane --------------------------------------------------------------------
    def tool_target(self, centre_xy, yaw: float, height: float = 0.0) -> pin.SE3:
        """World placement of an arm's tool frame for a gripper centre (grasp frame, m),
        yaw psi (closing axis direction, rad) and height above the grasp plane, fingers down."""
        c, s = np.cos(yaw), np.sin(yaw)
        rotation = np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])  # Rz(psi) Rx(pi)
        gMtool = pin.SE3(rotation, np.array([centre_xy[0], centre_xy[1], height], float))
        return self.oMgrasp * gMtool

    def to_grasp(self, p_world: np.ndarray) -> np.ndarray:
        return self.oMgrasp.actInv(np.asarray(p_world, float))

    def forward(self, q: np.ndarray) -> None:
        """Update all frame placements of `self.data` for configuration q."""
        pin.framesForwardKinematics(self.model, self.data, q)

    def fingers_in_grasp(self, q: np.ndarray) -> dict[int, np.ndarray]:
        """Planner finger index -> point-finger position (x, y, z) in the grasp frame."""
        self.forward(q)
        out = {}
        for arm in self.arms.values():
            for finger, tip in zip(arm.config.planner_fingers, arm.tip_frames, strict=True):
                out[finger] = self.to_grasp(self.data.oMf[tip].translation)
        return out

    def finger_links(self) -> list[str]:
        """The frames whose origins are the point fingers, in planner finger order."""
        pairs = sorted(
            (f, tip)
            for arm in self.cfg.arms
            for f, tip in zip(arm.planner_fingers, arm.jaw_tips, strict=True)
        )
        return [tip for _, tip in pairs]

    def tool_axis_tilt(self, arm: ArmKinematics) -> float:
        """Angle (rad) between the arm's finger axis and the grasp plane's downward normal;
        uses the placements of the last `forward` call."""
        z_tool = self.data.oMf[arm.tool_frame].rotation[:, 2]
        down = -self.oMgrasp.rotation[:, 2]
        return float(np.arccos(np.clip(z_tool @ down, -1.0, 1.0)))
