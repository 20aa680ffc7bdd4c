"""Self- and environment collisions of a dual-arm robot, with Pinocchio's collision model (coal).

Planar planning knows the grippers as rectangles on the table; the arms above them are
only seen here. Each arm link is a convex hull (from the robot's collision-hull file, the
shapes of the real links, larger than the URDF's simple cylinders), the fingers and the body
keep the URDF's collision geometry, and the table is the half-space below `table_z`. The
pairs checked are the ones a plan can change: every shape of one arm against every shape of
the other, and every arm shape against the body and the table. Links 1-2 sit on the body
by construction and are not checked against it.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin
import yaml

from certgrasp_ros.errors import InputError
from certgrasp_ros.file_io import read_text
from certgrasp_ros.robot.model import RobotModel

TABLE = "table"


@dataclass(frozen=True)
class Contact:
    """The worst pair at one configuration: signed distance (m, < 0 is penetration)."""

    first: str
    second: str
    distance: float


class CollisionChecker:
    """Signed distances of the relevant link pairs for configurations of `robot`."""

    def __init__(self, robot: RobotModel):
        settings = robot.cfg.collision
        if settings is None:
            raise InputError(f"robot {robot.cfg.name!r} has no collision model (config: collision)")
        self.robot = robot
        self.clearance = settings.clearance
        self.geom = pin.GeometryModel()
        urdf_geom = pin.buildGeomFromUrdf(
            robot.model, str(robot.cfg.urdf), pin.GeometryType.COLLISION
        )
        hulls = load_hulls(settings.hulls)
        groups: dict[str, list[int]] = {}
        for arm, shapes in settings.links.items():
            ids = [
                self._add_hull(f"{link}:{shape}", link, hulls, shape)
                for shape, link in shapes.items()
            ]
            ids += [self._add_urdf(urdf_geom, link) for link in settings.urdf_links.get(arm, ())]
            groups[arm] = [i for sub in ids for i in (sub if isinstance(sub, list) else [sub])]
        static = [i for link in settings.static for i in self._add_urdf(urdf_geom, link)]
        table = self.geom.addGeometryObject(
            pin.GeometryObject(
                TABLE,
                0,
                0,
                pin.SE3.Identity(),
                coal.Halfspace(np.array([0.0, 0.0, 1.0]), float(robot.cfg.table_z)),
            )
        )
        arms = list(groups.values())
        if len(arms) != 2:
            raise InputError("collision.links must name both arms")
        for a in arms[0]:
            for b in arms[1]:
                self.geom.addCollisionPair(pin.CollisionPair(a, b))
        for group in arms:
            for a in group:
                for b in [*static, table]:
                    self.geom.addCollisionPair(pin.CollisionPair(a, b))
        self.data = pin.GeometryData(self.geom)
        self._names = [g.name for g in self.geom.geometryObjects]

    def _frame(self, link: str) -> int:
        model = self.robot.model
        if not model.existFrame(link):
            raise InputError(f"collision: link {link!r} is not in {self.robot.cfg.urdf.name}")
        return model.getFrameId(link)

    def _add_hull(self, name: str, link: str, hulls: dict[str, np.ndarray], shape: str) -> int:
        if shape not in hulls:
            raise InputError(f"collision: no hull {shape!r} in the hull file")
        frame = self.robot.model.frames[self._frame(link)]
        points = coal.StdVec_Vec3s()
        for p in hulls[shape]:
            points.append(p)
        hull = coal.Convex.convexHull(points, False, "")
        return self.geom.addGeometryObject(
            pin.GeometryObject(name, frame.parentJoint, self._frame(link), frame.placement, hull)
        )

    def _add_urdf(self, urdf_geom: pin.GeometryModel, link: str) -> list[int]:
        frame_id = self._frame(link)
        found = [g for g in urdf_geom.geometryObjects if g.parentFrame == frame_id]
        if not found:
            raise InputError(f"collision: link {link!r} has no collision geometry in the URDF")
        return [self.geom.addGeometryObject(pin.GeometryObject(g)) for g in found]

    def worst(self, q: np.ndarray) -> Contact:
        """The pair with the least signed distance at configuration q."""
        pin.updateGeometryPlacements(self.robot.model, self.robot.data, self.geom, self.data, q)
        pin.computeDistances(self.geom, self.data)
        best = None
        for k, pair in enumerate(self.geom.collisionPairs):
            d = self.data.distanceResults[k].min_distance
            if best is None or d < best[0]:
                best = (d, pair.first, pair.second)
        d, a, b = best
        return Contact(self._names[a], self._names[b], float(d))

    def first_collision(self, qs: np.ndarray) -> tuple[int, Contact] | None:
        """(index, contact) of the first configuration closer than the clearance, else None."""
        for i, q in enumerate(qs):
            contact = self.worst(q)
            if contact.distance < self.clearance:
                return i, contact
        return None


def load_hulls(path) -> dict[str, np.ndarray]:
    """Convex-hull vertices per shape name (m, link frames) from a hull file, read once."""
    return _load_hulls(str(path))


@functools.lru_cache(maxsize=4)
def _load_hulls(path: str) -> dict[str, np.ndarray]:
    text = read_text(path, "collision hulls")
    try:
        raw = yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
        hulls = {str(k): np.asarray(v, float) for k, v in raw["links"].items()}
    except (yaml.YAMLError, KeyError, TypeError, ValueError, AttributeError) as exc:
        raise InputError(f"collision hulls {path}: {exc}") from None
    for name, pts in hulls.items():
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 4 or not np.isfinite(pts).all():
            raise InputError(f"collision hulls {path}: {name!r} must be >= 4 finite 3-D points")
        pts.setflags(write=False)
    return hulls
