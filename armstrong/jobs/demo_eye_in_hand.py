"""``armstrong demo --eye-in-hand``: calibrate the simulated myCobot's flange camera, then track a moving marker.

What a student with a myCobot and a flange camera does, on the simulator (only there is the
truth known):

1. moves the arm to views of the STag on the table (planned with the camera flange's drawing),
   averaging several detections per pose (the article's habit);
2. calibrates ``T_ee_camera`` by every method (the three-pose closed form, least squares,
   OpenCV's five, robot-world, the refinement on the corners) and prints each one's error
   against the truth, beside the least-squares covariance of the same poses at the corner
   noise the fit shows (frame noise and per-pose bias, :func:`armstrong.calibration.eye_in_hand.bounds`);
3. runs the article's tracking loop with the refined calibration: the marker moves on a
   circle, the arm keeps the camera above it; prints the tracking error.

Examples::

    armstrong demo --eye-in-hand --seed 3
    armstrong demo --eye-in-hand --seed 3 --json > run.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

import numpy as np

from armstrong import settings
from armstrong.calibration import eye_in_hand as eih
from armstrong.errors import TagNotVisibleError
from armstrong.jobs.report import DEFAULT_OUT_DIR, DEFAULT_SAMPLES, json_safe
from armstrong.transforms import pose_error

__all__ = ["run_eye_in_hand_demo", "format_report", "add_eye_in_hand_arguments", "run"]

DEFAULT_POSES = 12
DEFAULT_FRAMES = 5
DEFAULT_TRACK_S = 5.0
#: How high the tracking loop holds the camera above the marker (mm).
OFFSET_MM = 160.0


def run_eye_in_hand_demo(
    seed: int | str | None = 0,
    *,
    poses: int = DEFAULT_POSES,
    frames: int = DEFAULT_FRAMES,
    marker: str = "stag",
    track_s: float = DEFAULT_TRACK_S,
    progress: bool = True,
    profile: str | None = None,
) -> dict[str, Any]:
    """The whole eye-in-hand job on a fresh simulated rig; returns the report (see the module's doc).

    Examples
    --------
    >>> report = run_eye_in_hand_demo(1, poses=6, frames=2, track_s=1.0, progress=False)
    >>> sorted(report["tracking_error_mm"])
    ['max', 'median']
    """
    from armstrong.calibration.eye_in_hand.views import calibrate_views
    from armstrong.calibration.tolerances import rig_tolerances
    from armstrong.jobs.tracking import circle_path, flange_above, track
    from armstrong.mycobot import MyCobot
    from armstrong.robots.mycobot import coords_from_transform, forward
    from armstrong.sim.eye_in_hand import reset_eye_in_hand
    from armstrong.sim.mycobot_arm import HOME_ANGLES_DEG
    from armstrong.transforms import make_transform

    started = time.monotonic()
    world = reset_eye_in_hand(0 if seed is None else seed, marker=marker, profile=profile)
    say = (lambda text: print(text, file=sys.stderr)) if progress else (lambda text: None)
    say(f"eye-in-hand demo: seed {world.seed}, myCobot {world.rig.model}, {marker} marker; collecting {poses} poses")
    samples = eih.collect_samples(world, poses, frames=frames, seed=world.seed)
    say(f"calibrating on {len(samples.T_base_ee)} poses by {len(eih.METHODS)} methods")
    # The same call as armstrong calibrate's on a recording. The floor: the least-squares covariance of these
    # poses at the noise the fit shows; the bounds add the camera's intrinsics at the lab's tolerances (none on
    # the ideal rig, whose intrinsics are exact).
    views = calibrate_views(
        samples, tolerances=rig_tolerances({"arm": {"backend": "sim", "profile": world.errors.profile}})
    )
    T_ee_camera, T_base_marker, estimates, fit = (
        views[k] for k in ("T_ee_camera", "T_base_marker", "estimates", "bounds")
    )

    say(f"tracking the moving marker for {track_s:g} s (simulated time)")
    arm = MyCobot(world.arm, backend="sim", model=world.rig.model)
    # Start with the flange looking straight down, the camera above the marker's estimate.
    R_down = forward(HOME_ANGLES_DEG, world.rig.model)[:3, :3]
    start = flange_above(T_base_marker[:3, 3], T_ee_camera, R_down, OFFSET_MM)
    arm.send_coords([*start, *coords_from_transform(make_transform(R_down))[3:]], 40)
    world.set_marker_path(circle_path(35.0, 10.0, start_s=world.time_s))
    intr, spec = world.camera.intrinsics(), world.rig.marker

    def see() -> np.ndarray:
        return eih.measure_marker(lambda: world.camera.render()[0], intr, spec, frames=1)[0]

    log = track(
        arm,
        see,
        T_ee_camera,
        duration_s=track_s,
        offset_mm=OFFSET_MM,
        clock=lambda: world.time_s,
        truth=lambda: (world.T_base_camera(), world.T_base_marker()),
    )
    rotation_deg, translation_mm = pose_error(T_ee_camera, world.rig.T_ee_camera)
    return {
        "backend": "sim",
        "mode": "eye_in_hand",
        "seed": world.seed,
        "model": world.rig.model,
        "marker": {"kind": spec.kind, "id": spec.marker_id, "size_mm": spec.size_mm},
        "samples": len(samples.T_base_ee),
        "frames_per_pose": frames,
        "T_ee_camera_estimate": T_ee_camera.tolist(),
        "T_ee_camera_true": world.rig.T_ee_camera.tolist(),
        "T_base_marker_estimate": T_base_marker.tolist(),
        "T_base_marker_true": samples.T_base_marker_true.tolist(),
        "error": {"rotation_deg": rotation_deg, "translation_mm": translation_mm},
        "methods": eih.method_errors(samples, estimates),
        "floor": views["floor"],
        "profile": world.errors.profile,
        "faults": world.errors.as_dict(),
        "uncertainty": fit["uncertainty"],
        "corner_noise": fit["noise"].as_dict(),
        "residuals": views["residuals"],  # per pose: how far its own marker pose (E X C) lies from the fitted one
        "verdict": views["verdict"],
        "tracking_error_mm": log.summary(),
        "tracking": {"cycles": len(log.error_mm), "lost": log.lost, "refused": log.refused, "seconds": track_s},
        "elapsed_s": time.monotonic() - started,
    }


def format_report(report: dict[str, Any]) -> str:
    """The report as tables for a terminal."""
    lines = [
        f"Eye-in-hand demo: simulated myCobot {report['model']}, seed {report['seed']}, "
        f"{report['marker']['kind']} {report['marker']['id']} ({report['marker']['size_mm']:g} mm), "
        f"{report['samples']} poses x {report['frames_per_pose']} frames",
        "",
        f"{'method':<20} {'rotation (deg)':>15} {'translation (mm)':>17}",
    ]
    for name, error in report["methods"].items():
        lines.append(f"{name:<20} {error['rotation_deg']:>15.3f} {error['translation_mm']:>17.2f}")
    floor = report["floor"]
    lines += [
        f"{'least-squares RMS':<20} {floor['rotation_deg']:>15.3f} {floor['translation_mm']:>17.2f}",
        f"{'95 % bound':<20} {report['uncertainty']['rotation_deg']:>15.3f} "
        f"{report['uncertainty']['translation_mm']:>17.2f}",
        "",
        "T_ee_camera estimate (refined):",
        np.array2string(np.array(report["T_ee_camera_estimate"]), precision=3, suppress_small=True),
        "T_ee_camera true:",
        np.array2string(np.array(report["T_ee_camera_true"]), precision=3, suppress_small=True),
        "",
        f"tracking: {report['tracking']['cycles']} cycles, "
        f"error median {report['tracking_error_mm']['median']:.1f} mm, "
        f"max {report['tracking_error_mm']['max']:.1f} mm (lost {report['tracking']['lost']}, "
        f"refused {report['tracking']['refused']})",
        f"({report['elapsed_s']:.1f} s)",
    ]
    return "\n".join(lines)


def add_eye_in_hand_arguments(parser: argparse.ArgumentParser) -> None:
    """The options ``armstrong demo`` gains for the eye-in-hand rig (``--samples`` is its pose count)."""
    parser.add_argument(
        "--eye-in-hand", action="store_true", help="the 6-axis myCobot with a flange camera instead of the workshop rig"
    )
    parser.add_argument("--marker", choices=("stag", "apriltag"), default="stag", help="eye-in-hand: the table marker")
    parser.add_argument(
        "--track-seconds", type=float, default=DEFAULT_TRACK_S, help="eye-in-hand: how long to track (simulated s)"
    )


def run(args: argparse.Namespace) -> int:
    """``armstrong demo --eye-in-hand``: run :func:`run_eye_in_hand_demo` and print its report."""
    ignored = [
        flag
        for flag, given in (
            ("--fault", bool(args.fault)),
            ("--out", args.out != DEFAULT_OUT_DIR),
            ("--drop-outliers", args.drop_outliers),
            ("--no-refine", args.no_refine),
            ("--resume", args.resume),
            ("--utils", args.utils != "auto"),
            ("--no-picture", args.no_picture),
        )
        if given
    ]
    if ignored:
        print(
            f"armstrong demo --eye-in-hand: {', '.join(ignored)} "
            f"{'applies' if len(ignored) == 1 else 'apply'} to the workshop rig only (the eye-in-hand "
            "rig takes --profile but no single faults, and writes no files, docs/eye_in_hand.md): drop them",
            file=sys.stderr,
        )
        return 2
    if settings.SIM_FAULTS.raw():
        print(
            f"armstrong demo --eye-in-hand: {settings.SIM_FAULTS.name} is ignored: faults apply to the workshop "
            "rig only (the eye-in-hand rig takes a profile, --profile, but no single faults)",
            file=sys.stderr,
        )
    poses = DEFAULT_POSES if args.samples == DEFAULT_SAMPLES else args.samples
    try:
        report = run_eye_in_hand_demo(
            args.seed,
            poses=poses,
            marker=args.marker,
            track_s=args.track_seconds,
            progress=not args.quiet,
            profile=args.profile,
        )
    except TagNotVisibleError as exc:
        print(f"armstrong demo --eye-in-hand: {exc}", file=sys.stderr)
        return 1
    print(json.dumps(json_safe(report), allow_nan=False) if args.json else format_report(report))
    return 0
