"""Tag poses at several camera gammas: this package against pupil-apriltags and OpenCV.

Frames are rendered physically: printed tag, 3x3 area integration and optical blur in
linear light, sensor noise in linear light (shot noise over a read-noise floor), then
encoding with gamma 1.0 (raw / mono sensors), 1.8, 2.2 (sRGB-like colour cameras) and 2.6.
A 4 cm tag36h11 at 0.5-0.8 m, camera 15-50 deg off the tag's normal at a random azimuth,
random object yaw, 1280x720 with config/camera_d415.yaml (fx 915 px, mild distortion).
Every gamma sees the same views; every detector the same frames.

Detectors: this package with its default settings (no gamma configured: it estimates one
per tag), the same with gamma 2.2 configured, the AprilTag 3 library (pupil-apriltags, as
apriltag_ros uses it: no decimation, edge refinement on) and OpenCV's
CORNER_REFINE_APRILTAG. The references' corners (pixel centres at +0.5 in the AprilTag
convention, shifted back) go through the same undistortion and IPPE-square pose as this
package's, so what differs is the corner localisation alone.

Reported per gamma and detector: detection rate; median, 95th percentile and max of the
tag position error (camera frame), the object's position and yaw errors on the grasp
plane (what the Q0 check uses); time per frame (wall clock and process CPU time of the
detector's call, in this process); for this package the gamma it found.

    .venv/bin/python bench/bench_apriltag_gamma.py [--frames 40] [--opencv-frames 20]
                     [--json bench/results/latest/apriltag_gamma.json]
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
from bench_apriltag import TAG_SIZE, random_view

from certgrasp_ros.paths import config_path
from certgrasp_ros.perception.camera_info import load_camera_info
from certgrasp_ros.perception.detection import (
    DetectorSettings,
    TagDetection,
    TagDetector,
    estimate_tag_pose,
    scan_tags,
    to_gray,
)
from certgrasp_ros.perception.pose import load_perception_config, locate_object
from certgrasp_ros.perception.synthetic_camera import RenderSettings, object_tag, render_tags

GAMMAS = (1.0, 1.8, 2.2, 2.6)
TILT_DEG = (15.0, 50.0)
DETECTORS = ("certgrasp", "certgrasp_gamma2.2", "pupil_apriltags", "opencv_apriltag")


def render_frames(
    count: int, gamma: float, seed: int, blur: float, noise: float, camera, config
) -> list:
    """`count` frames with the tag fully inside the image; the same views for any gamma."""
    rng = np.random.default_rng(seed)
    settings = RenderSettings(
        blur_sigma_px=blur, noise_sigma=noise, gamma=gamma, noise_space="linear"
    )
    spec = config.objects["T"]
    frames = []
    while len(frames) < count:
        base_T_camera, planar = random_view(rng, config, tilt_deg=TILT_DEG)
        tag = object_tag(0, TAG_SIZE, config.base_T_grasp, planar, spec.object_T_tag)
        frame = render_tags(camera, base_T_camera, [tag], settings=settings, rng=rng)
        c = frame.corners_px[0]
        if (
            c.min() > 10
            and c[:, 0].max() < camera.width - 10
            and c[:, 1].max() < camera.height - 10
        ):
            frames.append((frame, planar))
    return frames


def _order_like(corners: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """The cyclic order (either direction) of `corners` closest to `reference`: the
    AprilTag library starts and turns differently; only the order is taken from the truth."""
    options = [np.roll(c, k, axis=0) for c in (corners, corners[::-1]) for k in range(4)]
    return min(options, key=lambda c: float(np.abs(c - reference).max()))


class PupilDetector:
    """pupil-apriltags with apriltag_ros's accuracy settings; corners to OpenCV's pixels."""

    def __init__(self) -> None:
        from pupil_apriltags import Detector

        self.detector = Detector(
            families="tag36h11",
            nthreads=1,
            quad_decimate=1.0,
            quad_sigma=0.0,
            refine_edges=1,
            decode_sharpening=0.25,
        )

    def corners(self, gray: np.ndarray, reference: np.ndarray) -> np.ndarray | None:
        found = [d for d in self.detector.detect(gray) if d.tag_id == 0]
        if len(found) != 1:
            return None
        return _order_like(np.asarray(found[0].corners, dtype=float) - 0.5, reference)

    def close(self) -> None:
        """Free the detector before its tag families: the binding's destructor frees them
        the other way round and then crashes now and then (pupil-labs/apriltags#46)."""
        d = self.detector
        if d.tag_detector_ptr is None:
            return
        d.libc.apriltag_detector_destroy.restype = None
        d.libc.apriltag_detector_destroy(d.tag_detector_ptr)
        for family, tf in d.tag_families.items():
            destroy = getattr(d.libc, f"{family}_destroy")
            destroy.restype = None
            destroy(tf)
        d.tag_detector_ptr = None


def _pose(corners: np.ndarray, camera, config, gamma=None, estimated=False) -> TagDetection:
    R, t, err = estimate_tag_pose(corners, TAG_SIZE, camera)
    return TagDetection(
        0,
        corners,
        TAG_SIZE,
        R,
        t,
        err,
        frame=config.tags.frame_of(0),
        gamma=gamma,
        gamma_estimated=estimated,
    )


def detect_one(name: str, gray: np.ndarray, frame, camera, config, tools: dict):
    """Tag 0's detection by one detector (None if it does not find exactly one)."""
    if name.startswith("certgrasp"):
        tags = [
            t for t in scan_tags(gray, camera, config.tags, detector=tools[name])[0] if t.id == 0
        ]
        return tags[0] if len(tags) == 1 else None
    if name == "pupil_apriltags":
        c = tools[name].corners(gray, frame.corners_px[0])
        return None if c is None else _pose(c, camera, config)
    found = [f for f in tools[name].detect_corners(gray, camera) if f.id == 0]
    return _pose(found[0].corners, camera, config) if len(found) == 1 else None


def best_times(frames: list, camera, config, tools: dict, repeats: int) -> dict:
    """Per detector, the median over frames of the fastest of `repeats` calls (wall clock),
    the detectors taking turns on each frame so that load from other processes falls on
    all of them alike."""
    best = {name: [] for name in DETECTORS}
    for frame, _ in frames:
        gray = to_gray(frame.image)
        runs = {name: [] for name in DETECTORS}
        for _ in range(repeats):
            for name in DETECTORS:
                t0 = time.perf_counter()
                detect_one(name, gray, frame, camera, config, tools)
                runs[name].append(time.perf_counter() - t0)
        for name in DETECTORS:
            best[name].append(min(runs[name]))
    return {
        name: {"median_ms": float(np.median(v) * 1e3), "max_ms": float(np.max(v) * 1e3)}
        for name, v in best.items()
    }


def run_detector(name: str, frames: list, camera, config, tools: dict) -> dict:
    pos, obj, yaw, wall, cpu, gammas = [], [], [], [], [], []
    detected = 0
    for frame, planar in frames:
        gray = to_gray(frame.image)
        truth = frame.camera_T_tags[0]
        t0, c0 = time.perf_counter(), time.process_time()
        tag = detect_one(name, gray, frame, camera, config, tools)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        if tag is None:
            continue
        detected += 1
        pos.append(float(np.linalg.norm(tag.translation - truth[:3, 3])))
        config.base_T_camera = frame.base_T_camera
        loc = locate_object([tag], config, "T")
        obj.append(math.hypot(loc.planar[0] - planar[0], loc.planar[1] - planar[1]))
        yaw.append(abs(math.remainder(loc.planar[2] - planar[2], 2 * math.pi)))
        if tag.gamma is not None:
            gammas.append(tag.gamma)

    def stats(values, scale):
        v = np.asarray(values, dtype=float) * scale
        if not len(v):
            return {}
        return {
            "median": float(np.median(v)),
            "p95": float(np.percentile(v, 95)),
            "max": float(v.max()),
        }

    result = {
        "frames": len(frames),
        "detection_rate": detected / len(frames),
        "tag_position_error_mm": stats(pos, 1e3),
        "object_position_error_mm": stats(obj, 1e3),
        "object_yaw_error_deg": stats(yaw, 180 / math.pi),
        "time_per_frame_ms": stats(wall, 1e3),
        "cpu_time_per_frame_ms": stats(cpu, 1e3),
    }
    if gammas:
        result["gamma_found"] = stats(gammas, 1.0)
    return result


def machine() -> dict:
    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
            cwd=Path(__file__).parent,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = ""
    from importlib.metadata import version

    return {
        "utc": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "cpu": model,
        "cores": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "opencv": cv2.__version__,
        "opencv_threads": cv2.getNumThreads(),
        "pupil_apriltags": version("pupil-apriltags"),
        "git_commit": commit,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=40, help="frames per gamma")
    parser.add_argument(
        "--opencv-frames",
        type=int,
        default=20,
        help="of those, how many OpenCV's CORNER_REFINE_APRILTAG gets (it takes ~0.4 s a frame)",
    )
    parser.add_argument("--gammas", type=float, nargs="+", default=list(GAMMAS))
    parser.add_argument("--seed", type=int, default=11)
    parser.add_argument("--blur", type=float, default=0.8, help="optical blur sigma (px)")
    parser.add_argument(
        "--noise", type=float, default=2.0, help="sensor noise sigma at white (linear grey levels)"
    )
    parser.add_argument(
        "--timing-frames",
        type=int,
        default=10,
        help="frames (of the last gamma) timed best-of-3, detectors in turn",
    )
    parser.add_argument("--json", metavar="OUT.json", help="also write the results here")
    args = parser.parse_args()
    if args.frames < 1 or args.opencv_frames < 0:
        print("bench_apriltag_gamma: --frames must be >= 1, --opencv-frames >= 0", file=sys.stderr)
        return 2
    camera = load_camera_info(config_path("camera_d415.yaml"))
    config = load_perception_config()
    tools = {
        "certgrasp": TagDetector(DetectorSettings()),
        "certgrasp_gamma2.2": TagDetector(DetectorSettings(gamma=2.2)),
        "pupil_apriltags": PupilDetector(),
        "opencv_apriltag": TagDetector(DetectorSettings(refine="apriltag")),
    }
    load_before = os.getloadavg()
    results, timing = [], {}
    try:
        for gamma in args.gammas:
            frames = render_frames(
                args.frames, gamma, args.seed, args.blur, args.noise, camera, config
            )
            row = {"gamma": gamma}
            for name in DETECTORS:
                use = frames[: args.opencv_frames] if name == "opencv_apriltag" else frames
                if use:
                    row[name] = run_detector(name, use, camera, config, tools)
            results.append(row)
            _print_row(row)
        if args.timing_frames > 0:
            timing = best_times(frames[: args.timing_frames], camera, config, tools, 3)
            timing = {
                "frames": min(args.timing_frames, len(frames)),
                "gamma": gamma,
                "repeats": 3,
                **timing,
            }
            print(
                "time per frame, fastest of 3, median over "
                f"{timing['frames']} frames (gamma {gamma}): "
                + ", ".join(f"{n} {timing[n]['median_ms']:.1f} ms" for n in DETECTORS)
            )
    finally:
        tools["pupil_apriltags"].close()
    report = {
        "benchmark": "bench/bench_apriltag_gamma.py",
        "conditions": {
            "tag": "tag36h11, 0.04 m",
            "distance_m": [0.5, 0.8],
            "tilt_deg": list(TILT_DEG),
            "image": f"{camera.width}x{camera.height}",
            "fx_px": float(camera.K[0, 0]),
            "blur_sigma_px": args.blur,
            "noise_sigma_at_white": args.noise,
            "noise": "linear light, shot noise over a read-noise floor, before the encoding",
            "frames_per_gamma": args.frames,
            "opencv_frames_per_gamma": args.opencv_frames,
            "seed": args.seed,
            "pupil_apriltags_settings": "nthreads 1, quad_decimate 1, quad_sigma 0, "
            "refine_edges 1, decode_sharpening 0.25 (the "
            "binding passes it as an integer, i.e. 0)",
        },
        "machine": {
            **machine(),
            "load_average_1min_before": load_before[0],
            "load_average_1min_after": os.getloadavg()[0],
        },
        "results": results,
        "time_per_frame_best_of_3": timing,
    }
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    print(
        f"load average (1 min) {load_before[0]:.1f} before, {os.getloadavg()[0]:.1f} after; "
        "the machine may be shared, so times are indicative"
    )
    return 0


def _med_max(stats: dict, fmt: str) -> str:
    return f"{stats['median']:{fmt}}/{stats['max']:{fmt}}" if stats else "-"


def _print_row(row: dict) -> None:
    print(f"gamma {row['gamma']}:")
    print(
        f"  {'detector':20s} {'det.':>5s} {'tag pos mm med/max':>19s} "
        f"{'planar mm med/max':>18s} {'yaw deg med/max':>16s} {'ms wall/cpu':>12s}  gamma"
    )
    for name in DETECTORS:
        r = row.get(name)
        if r is None:
            continue
        g = r.get("gamma_found")
        found = f"{g['median']:.2f} [max {g['max']:.2f}]" if g else ""
        print(
            f"  {name:20s} {100 * r['detection_rate']:4.0f}% "
            f"{_med_max(r['tag_position_error_mm'], '.2f'):>19s} "
            f"{_med_max(r['object_position_error_mm'], '.2f'):>18s} "
            f"{_med_max(r['object_yaw_error_deg'], '.3f'):>16s} "
            f"{r['time_per_frame_ms']['median']:5.1f}/"
            f"{r['cpu_time_per_frame_ms']['median']:5.1f}  {found}"
        )


if __name__ == "__main__":
    raise SystemExit(main())
