"""Detect AprilTags in an image and print the object's planar pose (and Q0 advice with --plan).

Exit codes: 0 the object was found, 1 it was not (no tag, wrong tag, several candidates)
or --plan is not certified, 2 bad input (image, camera file, config, plan).

With --plan the verifier runs on the plan first (a stored certificate is not trusted),
and the object looked for is the plan's: a plan for another object is refused.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from pathlib import Path

import cv2

from certgrasp_ros.errors import InputError
from certgrasp_ros.paths import config_path
from certgrasp_ros.perception.camera_info import load_camera_info
from certgrasp_ros.perception.pipeline import ObjectPerception
from certgrasp_ros.perception.pose import load_perception_config
from certgrasp_ros.perception.q0_guidance import q0_of_plan_file


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("image", help="image file (PNG, JPEG, ...)")
    parser.add_argument(
        "--camera",
        metavar="CAMERA.yaml",
        help="camera-info YAML (default: the one named in the AprilTag config)",
    )
    parser.add_argument(
        "--tag-size",
        type=float,
        metavar="M",
        help="tag edge in metres (outer black square), overrides the config",
    )
    parser.add_argument("--object", metavar="NAME", help="object whose tag to look for")
    parser.add_argument(
        "--config",
        metavar="APRILTAG.yaml",
        help="perception config (default: config/apriltag.yaml)",
    )
    parser.add_argument(
        "--robot-config",
        metavar="ROBOT.yaml",
        help="robot config whose grasp_frame is the grasp plane (default "
        "config/yumi.yaml; 'none': the AprilTag config's grasp_frame)",
    )
    parser.add_argument(
        "--plan",
        metavar="PLAN.json",
        help="certified plan: also say whether the object lies in its Q0 "
        "(re-verified; the object is the plan's)",
    )
    parser.add_argument(
        "--gamma",
        type=float,
        metavar="G",
        help="decode intensities with this gamma instead of estimating it "
        "from each tag (2.2 sRGB-like, 1.0 linear)",
    )
    parser.add_argument(
        "--rectified",
        action="store_true",
        help="the image is rectified: use the projection matrix P",
    )
    parser.add_argument("--json", action="store_true", help="print JSON")


def main(args: argparse.Namespace) -> int:
    config = load_perception_config(args.config, robot_config=args.robot_config)
    if args.tag_size is not None:
        if not args.tag_size > 0:  # the range: TagTable
            raise InputError(f"--tag-size must be positive (metres), got {args.tag_size}")
        config.tags = dataclasses.replace(
            config.tags,
            default_size=args.tag_size,
            sizes={i: args.tag_size for i in config.tags.sizes},
        )
    if args.gamma is not None:
        config.detector = dataclasses.replace(config.detector, gamma=args.gamma)
    camera_file = args.camera or config_path(config.camera_info_file or "camera_d415.yaml")
    camera = load_camera_info(camera_file)
    if not Path(args.image).is_file():
        raise InputError(f"image not found: {args.image}")
    image = cv2.imread(str(args.image), cv2.IMREAD_GRAYSCALE)
    if image is None:
        raise InputError(f"cannot read image {args.image} (not an image file?)")
    q0, goal, object_name = None, (0.0, 0.0, 0.0), args.object
    if args.plan:  # after the cheap checks: the verifier takes a second or so
        q0, goal, plan_object = q0_of_plan_file(args.plan, args.object)
        object_name = object_name or plan_object
    perception = ObjectPerception(
        config, camera, object_name=object_name, rectified=args.rectified or None
    )
    result = perception.process(image, q0=q0, goal=goal)
    if args.json:
        print(json.dumps(result.to_dict(), indent=2))
    else:
        _print_text(result)
    return 0 if result.location.found else 1


def _print_text(result) -> None:
    if not result.tags:
        print("no tags detected")
    for tag in result.tags:
        x, y, z = tag.translation
        note = "" if tag.configured else ", not configured"
        print(
            f"tag {tag.id} ({tag.frame}{note}): position [{x:+.4f}, {y:+.4f}, {z:+.4f}] m "
            f"in the camera frame, {tag.size_px:.0f} px, reprojection "
            f"{tag.reprojection_error_px:.2f} px{_gamma_note(tag)}"
        )
    for tag in result.rejected:
        print(f"tag {tag.id} ({tag.frame}): not located: {tag.reason}")
    loc = result.location
    if loc.found:
        x, y, th = loc.planar
        print(
            f"object {loc.object_name}: x {x * 1e3:+.1f} mm, y {y * 1e3:+.1f} mm, "
            f"θ {math.degrees(th):+.1f}° in the grasp frame "
            f"(height {loc.height_m * 1e3:+.1f} mm, tilt {math.degrees(loc.tilt_rad):.1f}°)"
        )
    else:
        print(f"object {loc.object_name}: not found: {loc.message}")
    if result.advice is not None:
        print(result.advice.sentence)


def _gamma_note(tag) -> str:
    if tag.gamma is None:
        return ""
    return f", gamma {tag.gamma:.2f} ({'estimated' if tag.gamma_estimated else 'configured'})"
