"""One call from an image to tags + object pose + Q0 advice (shared by the node and the CLI)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from certgrasp_ros.perception.camera_info import CameraModel
from certgrasp_ros.perception.detection import RejectedTag, TagDetection, TagDetector, scan_tags
from certgrasp_ros.perception.pose import ObjectLocation, PerceptionConfig, locate_object
from certgrasp_ros.perception.q0_guidance import PlacementAdvice, Q0Box, advise_placement


@dataclass(frozen=True)
class PerceptionResult:
    tags: list[TagDetection]
    location: ObjectLocation
    advice: PlacementAdvice | None  # None without a Q0 or without an object pose
    rejected: tuple[RejectedTag, ...] = ()  # decoded tags left without a pose, and why

    @property
    def gamma(self) -> float | None:
        """The decoding gamma of this frame: the object's tag's, else the median over the
        posed tags (None: no tag refined)."""
        if self.location.found and self.location.gamma is not None:
            return self.location.gamma
        values = [t.gamma for t in self.tags if t.gamma is not None]
        return float(np.median(values)) if values else None

    @property
    def gamma_estimated(self) -> bool:
        return any(t.gamma_estimated for t in self.tags)

    def to_dict(self) -> dict:
        return {
            "tags": [t.to_dict() for t in self.tags],
            "rejected_tags": [t.to_dict() for t in self.rejected],
            "object": self.location.to_dict() if self.location.found else None,
            "status": self.location.status,
            "message": self.location.message,
            "gamma": self.gamma,
            "gamma_estimated": self.gamma_estimated,
            "q0": self.advice.to_dict() if self.advice is not None else None,
        }


class ObjectPerception:
    """Configured once (detector, camera, frames), then `process(image)` per frame."""

    def __init__(
        self,
        config: PerceptionConfig,
        camera: CameraModel,
        *,
        object_name: str | None = None,
        rectified: bool | None = None,
    ) -> None:
        self.config = config
        self.camera = camera
        # None: whichever configured object's tag is in view (checked per frame)
        self.object_name = (
            None if object_name is None else config.object_tag(object_name).object_name
        )
        self.rectified = config.rectified if rectified is None else rectified
        self.detector = TagDetector(config.detector)

    def process(
        self,
        image: np.ndarray,
        *,
        q0: Q0Box | None = None,
        goal: tuple[float, float, float] = (0.0, 0.0, 0.0),
        camera: CameraModel | None = None,
    ) -> PerceptionResult:
        """Detect, locate the object, and advise against Q0 when one is given."""
        tags, rejected = scan_tags(
            image,
            camera or self.camera,
            self.config.tags,
            detector=self.detector,
            rectified=self.rectified,
        )
        location = locate_object(tags, self.config, self.object_name, rejected)
        advice = None
        if q0 is not None and location.found:
            advice = advise_placement(
                location.planar, q0, goal=goal, base_T_grasp=self.config.base_T_grasp
            )
        return PerceptionResult(tags, location, advice, tuple(rejected))
