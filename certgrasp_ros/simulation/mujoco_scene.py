"""The MuJoCo scene of one trial: an extruded object on a viscous table, kinematic fingers.

Why this model (docs/simulation.md has the measurements):

* **Planar object.** The object is one body with slide-x, slide-y and hinge-z joints whose
  origin is the area centroid, so it cannot tip over under a finger pushed at some height,
  and its pose is exactly the planar pose the certificates talk about. Each convex piece of
  the plan is a convex ``mesh`` geom, the piece's polygon at two heights (an extrusion).
* **Table friction, quasi-static.** The table is a viscous support under a uniform
  pressure: a surface element moving at v is resisted by -k v. Integrated over the area
  this is exactly joint damping ``b`` on the two slides and ``b rho^2`` on the hinge at the
  centroid (rho: radius of gyration), i.e. the ellipsoidal limit surface of the classical
  quasi-static pushing model. The body's mass is
  ``b * tau`` with tau = 1 ms, far below the time a slow finger takes to cross a millimetre,
  so inertia is negligible: the object moves only while pushed and stops when the push
  stops (quasi-static). Implicit integration keeps the heavy damping stable.
* **Fingers** are heavy bodies on two slide joints each, carrying vertical cylinders of the
  plan's finger radius, taller than the object so only their sides touch it. Every step
  their position *and velocity* are set from the plan (kinematic: nothing stops them).
  Mocap bodies would be simpler but have zero velocity for the contact solver, which
  then reads a steadily pushed object as one moving away and lets the finger sink in by
  (contact damping / stiffness) x speed, 0.1 mm at 10 mm/s. A finger that cannot move on
  without pushing *through* the object shows up as penetration: that is how a jam is
  detected (``trial.py``).
* **Finger-object friction** is the geoms' sliding friction; 0 means ``condim=1`` (no
  tangential force at all, the paper's frictionless model).

Contacts are MuJoCo's soft constraints with a 1 ms time constant (two steps of 0.5 ms),
critically damped, and an impedance of 0.99: steady pushing penetrates < 1 µm, the sudden
turns of a squeeze a few tens of µm (docs/simulation.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from certgrasp_ros.errors import InputError
from certgrasp_ros.simulation.mass_properties import MassProperties, mass_properties

FINGER_MASS = 1e3  # kg: contact forces cannot move a finger noticeably within one step


@dataclass(frozen=True)
class SceneOptions:
    """Physical and numerical constants of the scene (SI units)."""

    finger_friction: float = 0.0  # finger-object sliding friction coefficient
    timestep: float = 5e-4  # s
    damping: float = 100.0  # N s / m: table drag per unit of object velocity
    inertia_time: float = 1e-3  # s: mass / damping, << the time a finger needs per mm
    contact_time: float = 1e-3  # s: solref time constant (>= 2 timesteps)
    height: float = 0.02  # m: extrusion height of the object
    # Fingers also slide vertically (a third joint; cylinder from the finger tip upwards):
    # a robot's fingers come down from above, and only touch the object's sides once their
    # tips are below its top face.
    vertical_fingers: bool = False


def _mesh_vertices(piece: np.ndarray, height: float) -> str:
    top = np.column_stack([piece, np.full(len(piece), height)])
    bottom = np.column_stack([piece, np.zeros(len(piece))])
    return " ".join(f"{v:.9g}" for v in np.vstack([bottom, top]).ravel())


def scene_xml(
    pieces: list,
    props: MassProperties,
    finger_radius: float,
    n_fingers: int,
    options: SceneOptions = SceneOptions(),
) -> str:
    """MJCF text of the scene; the object body frame sits at the area centroid."""
    if not finger_radius > 0:
        raise InputError("the simulator needs fingers of positive radius")
    if not options.finger_friction >= 0:
        raise InputError("finger friction must be >= 0")
    c, rho = props.centroid, props.radius_of_gyration
    mass = options.damping * options.inertia_time
    inertia = mass * rho * rho
    contact = _contact_attributes(options)
    meshes, geoms = _object_pieces(pieces, c, contact, options)
    fingers = _finger_bodies(finger_radius, n_fingers, contact, options)
    damp_t, damp_r = options.damping, options.damping * rho * rho
    return f"""<mujoco model="certgrasp_trial">
  <compiler angle="radian"/>
  <option timestep="{options.timestep:.6g}" gravity="0 0 0" integrator="implicitfast"
          cone="elliptic"/>
  <asset>{"".join(meshes)}</asset>
  <worldbody>
    <body name="object" pos="{c[0]:.9g} {c[1]:.9g} 0">
      <joint name="x" type="slide" axis="1 0 0" damping="{damp_t:.6g}"/>
      <joint name="y" type="slide" axis="0 1 0" damping="{damp_t:.6g}"/>
      <joint name="theta" type="hinge" axis="0 0 1" damping="{damp_r:.6g}"/>
      <inertial pos="0 0 {options.height / 2:.6g}" mass="{mass:.6g}"
                diaginertia="{inertia:.6g} {inertia:.6g} {inertia:.6g}"/>
      {"".join(geoms)}
    </body>
    {"".join(fingers)}
  </worldbody>
</mujoco>"""


def _contact_attributes(options: SceneOptions) -> str:
    """Contact attributes shared by the object's and the fingers' geoms: frictionless
    (condim 1) unless the fingers have friction, soft constraints with the contact time."""
    mu = options.finger_friction
    condim = 1 if mu == 0 else 3
    friction = f"{max(mu, 0.0):.6g} 0 0"
    solref = f"{options.contact_time:.6g} 1"
    return f'condim="{condim}" friction="{friction}" solref="{solref}" solimp="0.99 0.99 0.001"'


def _object_pieces(
    pieces: list, centroid: np.ndarray, contact: str, options: SceneOptions
) -> tuple[list[str], list[str]]:
    """One extruded convex mesh asset and one geom per piece, in the body frame at the
    `centroid`."""
    meshes, geoms = [], []
    for i, piece in enumerate(pieces):
        v = np.asarray(piece, dtype=float) - centroid
        meshes.append(f'<mesh name="piece{i}" vertex="{_mesh_vertices(v, options.height)}"/>')
        geoms.append(
            f'<geom name="piece{i}" type="mesh" mesh="piece{i}" {contact} '
            'contype="1" conaffinity="2" rgba="0.6 0.4 0.8 1"/>'
        )
    return meshes, geoms


def _finger_bodies(
    finger_radius: float, n_fingers: int, contact: str, options: SceneOptions
) -> list[str]:
    """The fingers' bodies: cylinders twice the object's height on slide joints in x and y,
    centred at half its height so that only their sides touch it; with `vertical_fingers`
    also on a slide in z, the cylinder standing on the body origin (the finger tip)."""
    half = options.height
    body_z, geom_z, lift = options.height / 2, 0.0, ""
    if options.vertical_fingers:
        body_z, geom_z = 0.0, half
        lift = '<joint name="finger{k}_z" type="slide" axis="0 0 1"/>'
    return [
        f'<body name="finger{k}" pos="0 0 {body_z:.6g}">'
        f'<joint name="finger{k}_x" type="slide" axis="1 0 0"/>'
        f'<joint name="finger{k}_y" type="slide" axis="0 1 0"/>'
        + lift.format(k=k)
        + f'<geom name="finger{k}" type="cylinder" pos="0 0 {geom_z:.6g}" '
        f'size="{finger_radius:.9g} {half:.6g}" '
        f'mass="{FINGER_MASS:.6g}" {contact} contype="2" conaffinity="1" '
        'rgba="0.2 0.4 0.9 1"/></body>'
        for k in range(n_fingers)
    ]


@dataclass
class Scene:
    """A compiled scene plus the conversions between object pose and joint coordinates."""

    model: object  # mujoco.MjModel
    data: object  # mujoco.MjData
    centroid: np.ndarray
    radius_of_gyration: float
    n_fingers: int

    def set_pose(self, pose: np.ndarray) -> None:
        """Place the object at pose (x, y, theta) of its own frame, at rest."""
        x, y, th = (float(v) for v in pose)
        rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
        g = np.array([x, y]) + rot @ self.centroid
        self.data.qpos[:3] = [g[0] - self.centroid[0], g[1] - self.centroid[1], th]
        self.data.qvel[:3] = 0.0

    def pose(self) -> np.ndarray:
        """Current (x, y, theta) of the object frame (the goal frame is the world)."""
        gx, gy, th = (float(v) for v in self.data.qpos[:3])
        rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
        g = np.array([gx, gy]) + self.centroid
        return np.array([*(g - rot @ self.centroid), th])

    def set_fingers(self, xy: np.ndarray, velocity: np.ndarray | None = None) -> None:
        """Put the fingers at xy (N,2) moving at velocity (N,2): they are kinematic."""
        self.data.qpos[3:] = np.asarray(xy, dtype=float).ravel()
        self.data.qvel[3:] = 0.0 if velocity is None else np.asarray(velocity).ravel()


def build_scene(
    pieces: list, finger_radius: float, n_fingers: int, options: SceneOptions = SceneOptions()
) -> Scene:
    """Compile the scene (a few ms); InputError if MuJoCo rejects the geometry."""
    import mujoco

    props = mass_properties(pieces)
    xml = scene_xml(pieces, props, finger_radius, n_fingers, options)
    try:
        model = mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:
        raise InputError(f"MuJoCo cannot build the object: {exc}") from exc
    return Scene(model, mujoco.MjData(model), props.centroid, props.radius_of_gyration, n_fingers)
