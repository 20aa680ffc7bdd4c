"""AprilTag pose accuracy and speed on synthetic D415 frames (4 cm tag at 0.5-0.8 m).

Each frame: the object lies at a random planar pose near the grasp frame origin; the camera
(intrinsics + mild distortion from config/camera_d415.yaml) looks at it from 0.5-0.8 m, up
to 25° off vertical, at a random azimuth. Frames whose tag is not fully inside the image
are redrawn. Reported: medians (and 95th percentiles) of the tag position error (camera
frame), the tag's in-plane axis error (rotation about its normal), the object's planar
position and yaw errors on the grasp plane, the detection rate, and the time per frame of
detection + pose (1280x720, this machine).

    .venv/bin/python bench/bench_apriltag.py [--frames 200] [--refine edge none ...] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

import numpy as np

from certgrasp_ros.paths import config_path
from certgrasp_ros.perception.camera_info import load_camera_info
from certgrasp_ros.perception.detection import DetectorSettings, TagDetector, detect_tags
from certgrasp_ros.perception.pose import (
    PerceptionConfig,
    load_perception_config,
    locate_object,
    look_at,
    planar_transform,
)
from certgrasp_ros.perception.synthetic_camera import RenderSettings, object_tag, render_tags

TAG_SIZE = 0.04  # m


def random_view(
    rng: np.random.Generator, config: PerceptionConfig, tilt_deg: tuple = (0.0, 25.0)
) -> tuple[np.ndarray, tuple]:
    """(base_T_camera, object planar pose in the grasp frame) for one frame; the camera
    looks from `tilt_deg` off the tag's normal."""
    planar = (rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), rng.uniform(-math.pi, math.pi))
    spec = config.objects["T"]
    base_T_tag = config.base_T_grasp @ planar_transform(*planar) @ spec.object_T_tag
    distance = rng.uniform(0.5, 0.8)
    tilt, azimuth = math.radians(rng.uniform(*tilt_deg)), rng.uniform(-math.pi, math.pi)
    direction = np.array(
        [math.sin(tilt) * math.cos(azimuth), math.sin(tilt) * math.sin(azimuth), math.cos(tilt)]
    )
    target = base_T_tag[:3, 3] + rng.normal(0.0, 0.05, 3) * [1, 1, 0]  # tag not always centred
    eye = base_T_tag[:3, 3] + distance * direction
    return look_at(eye, target, up=(1.0, 0.0, 0.0)), planar


def _angle_about(axis: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Angle (rad) from a to b after projecting both onto the plane normal to `axis`."""
    a = a - (a @ axis) * axis
    b = b - (b @ axis) * axis
    return abs(math.atan2(np.cross(a, b) @ axis, a @ b))


def run(
    frames: int,
    refine: str,
    seed: int = 7,
    blur: float = 0.7,
    noise: float = 2.0,
    gamma: float = 2.2,
    detector_gamma: float | None = None,
) -> dict:
    camera = load_camera_info(config_path("camera_d415.yaml"))
    config = load_perception_config()
    detector_gamma = gamma if detector_gamma is None else detector_gamma
    detector = TagDetector(DetectorSettings(refine=refine, gamma=detector_gamma))
    spec = config.objects["T"]
    rng = np.random.default_rng(seed)
    settings = RenderSettings(blur_sigma_px=blur, noise_sigma=noise, gamma=gamma)
    pos_err, axis_err, normal_err, obj_pos_err, yaw_err, dist = [], [], [], [], [], []
    times, cpu = [], []  # wall clock, and CPU time of this process (all its threads)
    detected = 0
    for _ in range(frames):
        while True:  # a view with the tag fully visible (10 px away from the border)
            base_T_camera, planar = random_view(rng, config)
            tag = object_tag(0, TAG_SIZE, config.base_T_grasp, planar, spec.object_T_tag)
            frame = render_tags(camera, base_T_camera, [tag], settings=settings, rng=rng)
            c = frame.corners_px[0]
            inside = c.min() > 10 and c[:, 0].max() < camera.width - 10
            if inside and c[:, 1].max() < camera.height - 10:
                break
        truth = frame.camera_T_tags[0]
        dist.append(float(np.linalg.norm(truth[:3, 3])))
        t0, c0 = time.perf_counter(), time.process_time()
        tags = detect_tags(frame.image, camera, config.tags, detector=detector)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        tags = [t for t in tags if t.id == 0]
        if len(tags) != 1:
            continue
        detected += 1
        tag_est = tags[0]
        pos_err.append(np.linalg.norm(tag_est.translation - truth[:3, 3]))
        axis_err.append(_angle_about(truth[:3, 2], truth[:3, 0], tag_est.rotation[:, 0]))
        normal_err.append(math.acos(min(1.0, float(truth[:3, 2] @ tag_est.rotation[:, 2]))))
        config.base_T_camera = base_T_camera
        loc = locate_object(tags, config, "T")
        obj_pos_err.append(math.hypot(loc.planar[0] - planar[0], loc.planar[1] - planar[1]))
        yaw_err.append(abs(math.remainder(loc.planar[2] - planar[2], 2 * math.pi)))

    def stats(values, scale):
        v = np.asarray(values) * scale
        return {"median": float(np.median(v)), "p95": float(np.percentile(v, 95))} if len(v) else {}

    return {
        "refine": refine,
        "frames": frames,
        "blur_sigma_px": blur,
        "noise_sigma": noise,
        "gamma": gamma,
        "detector_gamma": detector_gamma,
        "distance_m": [float(min(dist)), float(max(dist))],
        "detection_rate": detected / frames,
        "tag_position_error_mm": stats(pos_err, 1e3),
        "tag_in_plane_axis_error_deg": stats(axis_err, 180 / math.pi),
        "tag_normal_error_deg": stats(normal_err, 180 / math.pi),
        "object_position_error_mm": stats(obj_pos_err, 1e3),
        "object_yaw_error_deg": stats(yaw_err, 180 / math.pi),
        "time_per_frame_ms": stats(times, 1e3),
        "cpu_time_per_frame_ms": stats(cpu, 1e3),
        "load_average_1min": os.getloadavg()[0],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument(
        "--refine",
        nargs="+",
        default=["edge"],
        help="refinement methods to compare (edge apriltag subpix contour none)",
    )
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--blur", type=float, default=0.7, help="optical blur sigma (px)")
    parser.add_argument("--noise", type=float, default=2.0, help="sensor noise sigma (grey levels)")
    parser.add_argument(
        "--gamma", type=float, default=2.2, help="camera output encoding (2.2 sRGB-like, 1 linear)"
    )
    parser.add_argument(
        "--detector-gamma", type=float, help="gamma the detector assumes (default: the true one)"
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    results = [
        run(args.frames, refine, args.seed, args.blur, args.noise, args.gamma, args.detector_gamma)
        for refine in args.refine
    ]
    if args.json:
        print(json.dumps(results, indent=2))
        return
    targets = {
        "tag_position_error_mm": 2.0,
        "tag_in_plane_axis_error_deg": 0.5,
        "object_position_error_mm": 2.0,
        "object_yaw_error_deg": 0.5,
        "time_per_frame_ms": 30.0,
    }
    for r in results:
        print(
            f"refine={r['refine']} (blur {r['blur_sigma_px']} px, noise {r['noise_sigma']}, "
            f"gamma {r['gamma']}, detector gamma {r['detector_gamma']}): "
            f"{r['frames']} frames, tag at "
            f"{r['distance_m'][0]:.2f}-{r['distance_m'][1]:.2f} m, "
            f"detection rate {100 * r['detection_rate']:.1f}% (target >= 99%), "
            f"load average {r['load_average_1min']:.1f}"
        )
        for key in (
            "tag_position_error_mm",
            "tag_in_plane_axis_error_deg",
            "tag_normal_error_deg",
            "object_position_error_mm",
            "object_yaw_error_deg",
            "time_per_frame_ms",
            "cpu_time_per_frame_ms",
        ):
            s = r[key]
            goal = f"  (target median <= {targets[key]})" if key in targets else ""
            print(
                f"  {key:30s} median {s.get('median', float('nan')):7.3f}   "
                f"p95 {s.get('p95', float('nan')):7.3f}{goal}"
            )


if __name__ == "__main__":
    main()
