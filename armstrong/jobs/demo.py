"""The kit's main job on the simulated rig: calibrate, save, then click and go, and compare with the truth.

``armstrong demo`` (or :func:`run_demo`) does, on the simulator, what a student does in the lab:

1. plans poses that keep the gripper's AprilTag in view and varies position and ``r``;
2. moves the arm through them, detecting the tag at each (samples saved to
   ``OUT/samples.jsonl`` as they are taken);
3. calibrates ``T_base_camera`` (the workshop's naive average, the rotation mean, and a
   least-squares refinement on the tag corners' reprojection error) and saves it to
   ``OUT/calibration.json``;
4. clicks on every object on the table (the pixel where its top centre appears) and runs
   click and go with the *estimated* calibration, by depth and by plane projection; the
   arm moves above each object, then onto it;
5. prints the calibration's error and the click-and-go errors against the simulator's
   truth, with the floor (the same pixels and depth with the *true* ``T_base_camera``),
   the refined estimate's 95 % bounds (and whether the truth lies inside them), the
   noise floor (least-squares covariance) and the verdict with its codes, and draws the rig to ``OUT/rig.png``.

The simulated rig errs like a real one by default (``--profile realistic``: a careful lab's
systematic errors, drawn per seed); ``--profile ideal`` has none, and ``--fault NAME=VALUE``
injects one (``armstrong.sim.faults``), e.g. ``--fault focal=+3%`` or ``--fault stale_frames=1``.

The demo always uses the simulator (only there is the truth known) and the exercises that
``ARMSTRONG_UTILS`` selects: with stubs in ``armstrong/utils.py`` it stops at once, naming
the exercise to implement. Files in ``OUT`` from an earlier demo are replaced, unless
``--resume`` continues an interrupted collection from ``OUT/samples.jsonl``.

Examples::

    armstrong demo --seed 3                    # tables on stdout
    armstrong demo --seed 3 --json > run.json  # one JSON object (progress on stderr)
    armstrong demo --fault mount_x=+5mm        # does the verdict name it?
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from armstrong import settings
from armstrong.backend import resolve as resolve_backend
from armstrong.calibration import (
    CalibrationResult,
    collect_samples,
    load_calibration,
    naive_average_failure_case,
    plan_poses,
    read_recording,
    sample_T_base_ee,
    save_calibration,
    sim_visibility,
)
from armstrong.camera import Intrinsics
from armstrong.errors import ArmstrongError, NoDepthError, UnsafeTargetError
from armstrong.exercises import Exercises, describe, load_on_rig
from armstrong.jobs.calibrate import calibrate_eye_to_hand
from armstrong.jobs.clickgo import go_to_point, pixel_of_point, point_from_depth, point_from_plane
from armstrong.jobs.report import DEFAULT_OUT_DIR, DEFAULT_SAMPLES, json_safe
from armstrong.markers.tag import WORKSHOP_TAG
from armstrong.sim.faults import FAULTS, PROFILES
from armstrong.sim.rig import seed_label

#: Where the arm waits while the user clicks: beside the workspace, on the side away from the
#: camera, so that neither the arm nor the tag on its post hides an object (at home it does).
PARK_MM = (60.0, 200.0, 60.0, 0.0)


def _preflight(ex: Exercises) -> None:
    """Call each exercise once on a simple input, so a stub stops the demo before any motion."""
    from armstrong.arm import Pose
    from armstrong.transforms import invert

    T_base_ee = ex.get_robot_base_to_ee(Pose.from_xyzr(200.0, 0.0, 50.0, 0.0))
    T_ee_tag = ex.get_gripper_to_tag()
    T_camera_tag = ex.get_camera_to_tag(np.eye(3), np.array([[0.0], [0.0], [0.5]]))
    T_base_camera = ex.get_robot_base_to_camera(T_base_ee, T_ee_tag, invert(T_camera_tag))
    ex.average_transforms([T_base_camera, T_base_camera])
    ex.camera_to_base(T_base_camera, ex.deproject_pixel(320.0, 240.0, 500.0, 600.0, 600.0, 320.0, 240.0))


def _stats(errors: list[float]) -> dict[str, float | int | None]:
    values = np.asarray(errors, dtype=float)
    if values.size == 0:
        return {"n": 0, "mean": None, "std": None, "max": None}
    return {"n": int(values.size), "mean": float(values.mean()), "std": float(values.std()), "max": float(values.max())}


def run_demo(
    seed: int | str | None = None,
    samples: int = DEFAULT_SAMPLES,
    out_dir: str | os.PathLike[str] = DEFAULT_OUT_DIR,
    *,
    refine: bool = True,
    drop_outliers: bool = False,
    picture: bool = True,
    progress: bool = True,
    resume: bool = False,
    utils: str | os.PathLike[str] = "auto",
    profile: str | None = None,
    faults: str | dict[str, Any] | Sequence[str] | None = None,
) -> dict[str, Any]:
    """Calibrate the simulated rig, click and go on every object, and measure the errors.

    Parameters
    ----------
    seed : int or str, optional
        The rig (an int or a student id); default ``ARMSTRONG_SEED``, else 0.
    samples : int
        How many calibration poses to plan (poses whose photo shows no tag are skipped).
    out_dir : path-like
        Where ``samples.jsonl``, ``calibration.json`` and ``rig.png`` go (made if missing).
    refine : bool
        Refine the calibration by reprojection error (the result then uses the refined estimate).
    drop_outliers : bool
        Leave out samples flagged as outliers.
    picture : bool
        Draw ``rig.png``.
    progress : bool
        Show progress bars on stderr.
    resume : bool
        Continue the collection in ``out_dir/samples.jsonl`` (after a Ctrl-C) instead of
        starting a new one.
    utils : str or path-like
        Which exercises to run (``armstrong.exercises.utils_path``): ``"auto"`` (default:
        ``$ARMSTRONG_UTILS`` if set, else the reference solutions where this copy has them, else
        your ``armstrong/utils.py``), ``"student"``, ``"solutions"`` or a path.
    profile : str, optional
        The simulated rig's errors: ``"realistic"`` or ``"ideal"`` (default ``ARMSTRONG_SIM_PROFILE``).
    faults : str, dict or list of str, optional
        Single faults on top (``"focal=+3%,mount_x=5mm"``, a dict, or ``["focal=+3%", ...]``
        as ``--fault`` gives them); default ``ARMSTRONG_SIM_FAULTS``.

    Returns
    -------
    dict
        JSON-ready: ``backend``, ``seed``, ``samples`` (used), ``T_base_camera_estimate`` and
        ``T_base_camera_true`` (4x4 lists, mm), ``click_and_go`` (per object: ``name``,
        ``pixel``, ``estimate_mm``, ``true_mm``, ``error_mm``, ``floor_error_mm``, the plane
        method's ``plane_estimate_mm`` and errors, ``reached_mm``), ``calibration_error``
        (deg, mm per estimate), ``click_and_go_error_mm`` (mean, std, max per method and its
        floor), ``reprojection_px``, ``files``, ``timings_s``, and ``profile``, ``faults``
        (every error in force), ``verdict`` (``[{"code", "message"}]``), ``uncertainty`` and
        ``floor`` (``{"rotation_deg", "translation_mm"}``: 95 % bounds, and the noise floor, the
        least-squares covariance at the fitted corner noise),
        ``truth_inside`` (whether the refined error is within the bounds) and ``residuals``
        (``{"rotation_deg": [...], "translation_mm": [...]}`` per sample).
    """
    from armstrong import sim
    from armstrong.dobot import connect
    from armstrong.realsense import get_depth_scale, get_intrinsics, initialize_pipeline, process_frames
    from armstrong.sim.rig import seed_from
    from armstrong.transforms import mean_transform, pose_error

    started = time.perf_counter()
    seed_text = settings.SEED.get(None if seed is None else str(seed))
    ex = load_on_rig(utils, seed_text)  # the reference solutions, if they run, with this rig's own mount
    print(f"ArmStrong demo: using {describe(utils)}", file=sys.stderr)
    if resolve_backend() == "hardware":
        print(
            "ArmStrong demo: ARMSTRONG_BACKEND=hardware is ignored: the demo runs on the simulator only "
            "(only there is the truth known); for the real rig, use the notebooks",
            file=sys.stderr,
        )
    _preflight(ex)
    seed = seed_from(seed_text)
    if int(samples) < 3:
        raise ArmstrongError(f"--samples {samples}: a calibration needs at least 3 poses (15 is a good number)")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    samples_path, calibration_path, picture_path = out / "samples.jsonl", out / "calibration.json", out / "rig.png"
    if not resume:
        samples_path.unlink(missing_ok=True)

    if isinstance(faults, list | tuple):
        faults = ",".join(faults)
    world = sim.reset(seed, profile=profile, faults=faults)
    dobot = connect(backend="sim", seed=seed)
    pipeline, stream_profile, align = initialize_pipeline(backend="sim")
    truth = sim.truth()
    T_true = np.asarray(truth["T_base_camera"], dtype=float)
    intrinsics = get_intrinsics(stream_profile)  # the colour stream's, which the aligned depth shares
    tag_size_mm = WORKSHOP_TAG.size_mm  # what the kit believes; the rig's print may differ
    timings: dict[str, float] = {}

    try:
        t = time.perf_counter()
        poses = plan_poses(
            int(samples), seed=seed, visible=sim_visibility(world, resolution=(intrinsics.width, intrinsics.height))
        )
        log = collect_samples(
            dobot,
            pipeline,
            align,
            samples_path,
            poses,
            intrinsics=intrinsics,
            tag_size_mm=tag_size_mm,
            tag_id=WORKSHOP_TAG.tag_id,
            tag_family=WORKSHOP_TAG.family,
            resume=resume,
            progress=progress,
        )
        timings["collect"] = time.perf_counter() - t

        t = time.perf_counter()
        # armstrong calibrate's call on the recording collect_samples wrote (every frame of each pose)
        recording = read_recording(samples_path)
        result = calibrate_eye_to_hand(recording, ex, drop_outliers=drop_outliers, refine_estimate=refine)
        save_calibration(calibration_path, result)
        T_estimate = load_calibration(calibration_path)
        timings["calibrate"] = time.perf_counter() - t

        t = time.perf_counter()
        x, y, z, r = PARK_MM
        dobot.move_to(x, -y if T_estimate[1, 3] > 0 else y, z, r)  # park, then take the photo to click on
        color_image, depth_image, _, _ = process_frames(pipeline, align)
        depth_scale = get_depth_scale(stream_profile)
        clicks = []
        for obj in truth["objects"]:
            clicks.append(
                _click_object(
                    dobot,
                    obj,
                    intrinsics=intrinsics,
                    depth_image=depth_image,
                    depth_scale=depth_scale,
                    T_estimate=T_estimate,
                    T_true=T_true,
                    ex=ex,
                )
            )
        dobot.home()
        timings["click_and_go"] = time.perf_counter() - t
    finally:
        dobot.close()

    # The rig's camera looks down at 50-68 degrees, where Euler angles do not wrap; show where they do.
    near_180, T_near_180 = naive_average_failure_case()
    naive_failure = {
        "naive_deg": pose_error(ex.average_transforms(list(near_180)), T_near_180)[0],
        "rotation_mean_deg": pose_error(mean_transform(near_180), T_near_180)[0],
    }
    calibration_error = {}
    for name, T in result.estimates.items():
        rotation_deg, translation_mm = pose_error(T, T_true)
        calibration_error[name] = {"rotation_deg": rotation_deg, "translation_mm": translation_mm}
    truth_inside = None
    if result.uncertainty is not None:
        refined = calibration_error["refined"]
        truth_inside = bool(
            refined["rotation_deg"] <= result.uncertainty["rotation_deg"]
            and refined["translation_mm"] <= result.uncertainty["translation_mm"]
        )
    done = [c for c in clicks if "failed" not in c]
    summary = {
        "depth": _stats([c["error_mm"] for c in done]),
        "depth_floor": _stats([c["floor_error_mm"] for c in done]),
        "plane": _stats([c["plane_error_mm"] for c in done]),
        "plane_floor": _stats([c["plane_floor_error_mm"] for c in done]),
    }
    files = {"samples": str(samples_path), "calibration": str(calibration_path)}
    if picture:
        t = time.perf_counter()
        _draw_rig(picture_path, result, T_true, truth, clicks, ex)
        files["picture"] = str(picture_path)
        timings["picture"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - started
    return {
        "backend": "sim",
        "utils": describe(utils),
        "seed": seed,
        "seed_label": seed_label(seed_text),
        "samples": result.samples_used,
        "samples_planned": int(len(poses)),
        "samples_skipped": {str(i): reason for i, reason in sorted(log.skipped.items())},
        "method": result.method,
        "T_base_camera_estimate": np.asarray(T_estimate).tolist(),
        "T_base_camera_true": T_true.tolist(),
        "T_base_camera_estimates": {name: np.asarray(T).tolist() for name, T in result.estimates.items()},
        "calibration_error": calibration_error,
        "reprojection_px": result.reprojection_px,
        "profile": truth["profile"],
        "faults": truth["faults"],
        "verdict": [v.as_dict() for v in result.verdict],
        "uncertainty": result.uncertainty,
        "floor": result.floor,
        "truth_inside": truth_inside,
        "residuals": {
            "rotation_deg": [float(v) for v in result.rotation_deg],
            "translation_mm": [float(v) for v in result.translation_mm],
        },
        "click_and_go": clicks,
        "click_and_go_error_mm": summary,
        "naive_average_near_180": naive_failure,
        "files": files,
        "timings_s": {k: round(v, 3) for k, v in timings.items()},
    }


def _click_object(
    dobot: Any,
    obj: dict[str, Any],
    *,
    intrinsics: Intrinsics,
    depth_image: np.ndarray,
    depth_scale: float,
    T_estimate: np.ndarray,
    T_true: np.ndarray,
    ex: Exercises,
) -> dict[str, Any]:
    """Click one object (the pixel of its true top centre, rounded as a mouse gives it) and go there."""
    p_true = np.asarray(obj["top_center_base_mm"], dtype=float)
    u, v = (float(c) for c in np.round(pixel_of_point(intrinsics, T_true, p_true)))
    record: dict[str, Any] = {"name": obj["name"], "pixel": [u, v], "true_mm": p_true.tolist()}
    try:
        estimate = point_from_depth(u, v, depth_image, depth_scale, intrinsics, T_estimate, ex=ex)
        floor = point_from_depth(u, v, depth_image, depth_scale, intrinsics, T_true, ex=ex)
        plane = point_from_plane(u, v, intrinsics, T_estimate, p_true[2], ex=ex)
        plane_floor = point_from_plane(u, v, intrinsics, T_true, p_true[2], ex=ex)
        moves = go_to_point(dobot, estimate.p_base)
    except (NoDepthError, UnsafeTargetError) as exc:
        record.update({"estimate_mm": None, "failed": str(exc)})
        print(f"click on {obj['name']} at ({u:.0f}, {v:.0f}): {exc}", file=sys.stderr)
        return record
    reached = dobot.get_pose().position
    dobot.move_to(*moves[0])  # back up above the object before going on (move_to checks it)
    record.update(
        {
            "estimate_mm": estimate.p_base.tolist(),
            "error_mm": float(np.linalg.norm(estimate.p_base - p_true)),
            "floor_error_mm": float(np.linalg.norm(floor.p_base - p_true)),
            "depth_mm": estimate.depth_mm,
            "plane_estimate_mm": plane.p_base.tolist(),
            "plane_error_mm": float(np.linalg.norm(plane.p_base - p_true)),
            "plane_floor_error_mm": float(np.linalg.norm(plane_floor.p_base - p_true)),
            "reached_mm": [reached.x, reached.y, reached.z],
        }
    )
    return record


def _draw_rig(
    path: Path,
    result: CalibrationResult,
    T_true: np.ndarray,
    truth: dict[str, Any],
    clicks: list[dict[str, Any]],
    ex: Exercises,
) -> None:
    """Frames base, ee, tag and camera (estimated) in 3D, with the tag's places, the clicked targets and the truth."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from armstrong.teaching.plotting import plot_frames

    first = result.samples[0]
    T_base_ee = sample_T_base_ee(first, ex)
    T_ee_tag = ex.get_gripper_to_tag()
    tags = np.array([(sample_T_base_ee(s, ex) @ T_ee_tag)[:3, 3] for s in result.samples])
    points: dict[str, Any] = {"tag during calibration": tags}
    estimates = [c["estimate_mm"] for c in clicks if "failed" not in c]
    if estimates:
        points["clicked targets (estimate)"] = np.array(estimates)
    points["objects' tops (true)"] = np.array([o["top_center_base_mm"] for o in truth["objects"]])
    points["camera (true)"] = T_true[:3, 3]
    frames = {"base": np.eye(4), "ee": T_base_ee, "tag": T_base_ee @ T_ee_tag, "camera": result.T_base_camera}
    fig = plot_frames(frames, points, title=f"simulated rig, seed {truth['seed']}: frames as calibrated")
    fig.set_size_inches(7, 6)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def format_report(report: dict[str, Any]) -> str:
    """The demo's result as the tables ``armstrong demo`` prints."""
    lines = [
        f"ArmStrong demo: simulated rig, seed {report.get('seed_label', report['seed'])}, profile {report['profile']}"
        + (f" + faults {', '.join(report['faults']['injected'])}" if report["faults"]["injected"] else "")
        + f": {report['samples']} of {report['samples_planned']} planned samples used; estimate: {report['method']}",
        "",
        "calibration error against the truth",
        f"  {'method':<16}{'rotation (deg)':>16}{'translation (mm)':>18}{'reprojection (px)':>19}",
    ]
    for name, error in report["calibration_error"].items():
        reprojection = report["reprojection_px"].get(name, float("nan"))
        lines.append(f"  {name:<16}{error['rotation_deg']:>16.3f}{error['translation_mm']:>18.2f}{reprojection:>19.2f}")
    bound, floor = report.get("uncertainty"), report.get("floor")
    if bound and floor:
        inside = "inside" if report["truth_inside"] else "OUTSIDE"
        lines.append(
            f"  95 % bound of the refined estimate: {bound['rotation_deg']:.3f} deg, {bound['translation_mm']:.2f} mm "
            f"(the truth is {inside}); noise floor {floor['rotation_deg']:.3f} deg, "
            f"{floor['translation_mm']:.2f} mm"
        )
    residuals = report.get("residuals")
    if residuals and residuals["rotation_deg"]:
        lines.append(
            f"  per-sample residuals (median): {np.median(residuals['rotation_deg']):.2f} deg, "
            f"{np.median(residuals['translation_mm']):.2f} mm"
        )
    lines += ["", "click and go (mm, base frame)"]
    lines.append(f"  {'object':<16}{'pixel':>12}{'depth err':>11}{'floor':>8}{'plane err':>11}{'floor':>8}")
    for click in report["click_and_go"]:
        pixel = f"({click['pixel'][0]:.0f}, {click['pixel'][1]:.0f})"
        if "failed" in click:
            lines.append(f"  {click['name']:<16}{pixel:>12}  failed: {click['failed']}")
            continue
        lines.append(
            f"  {click['name']:<16}{pixel:>12}{click['error_mm']:>11.2f}{click['floor_error_mm']:>8.2f}"
            f"{click['plane_error_mm']:>11.2f}{click['plane_floor_error_mm']:>8.2f}"
        )
    lines.append(f"  {'':<16}{'':>12}{'mean':>11}{'std':>8}{'max':>8}")
    for name, stats in report["click_and_go_error_mm"].items():
        if stats["n"]:
            lines.append(f"  {name:<28}{stats['mean']:>11.2f}{stats['std']:>8.2f}{stats['max']:>8.2f}")
    failure = report["naive_average_near_180"]
    lines += [
        "",
        f"the naive average on a camera looking straight down (angles near +-180 deg): "
        f"{failure['naive_deg']:.1f} deg off; the rotation mean: {failure['rotation_mean_deg']:.2f} deg",
    ]
    verdict = report["verdict"]
    lines += ["", "verdict: " + ("looks good" if not verdict else "")]
    lines += [f"  [{v['code']}] {v['message']}" for v in verdict]
    lines.append("files: " + ", ".join(report["files"].values()))
    lines.append(f"time: {report['timings_s']['total']:.1f} s")
    return "\n".join(lines)


def _seed_argument(text: str) -> str:
    """``--seed``'s value, checked as ``ARMSTRONG_SEED`` is (argparse then prints the message)."""
    try:
        return settings.SEED.parse(text)
    except ArmstrongError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``armstrong demo``."""
    parser.add_argument(
        "--seed",
        default=None,
        type=_seed_argument,
        help="which simulated rig: a whole number 0 or more, or a student id (default: $ARMSTRONG_SEED, else 0)",
    )
    parser.add_argument(
        "--samples",
        type=int,
        default=DEFAULT_SAMPLES,
        metavar="N",
        help=f"how many calibration poses to plan (default {DEFAULT_SAMPLES})",
    )
    parser.add_argument(
        "--out",
        default=DEFAULT_OUT_DIR,
        metavar="DIR",
        help=f"folder for samples.jsonl, calibration.json and rig.png (default ./{DEFAULT_OUT_DIR}/)",
    )
    parser.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object on stdout (messages and progress go to stderr)",
    )
    parser.add_argument("--drop-outliers", action="store_true", help="leave samples flagged as outliers out")
    parser.add_argument(
        "--no-refine", action="store_true", help="skip the least-squares refinement (use the rotation mean)"
    )
    parser.add_argument(
        "--profile",
        choices=PROFILES,
        default=None,
        help="how the simulated rig errs: realistic (a careful lab's errors) or ideal (none); "
        "default: $ARMSTRONG_SIM_PROFILE, else realistic",
    )
    parser.add_argument(
        "--fault",
        action="append",
        default=None,
        metavar="NAME=VALUE",
        help="inject one error on top of the profile, e.g. focal=+3%%, mount_x=+5mm, stale_frames=1 "
        f"(repeatable; names: {', '.join(FAULTS)}); default: $ARMSTRONG_SIM_FAULTS",
    )
    parser.add_argument("--no-picture", action="store_true", help="do not draw rig.png")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    parser.add_argument("--resume", action="store_true", help="continue an interrupted collection in DIR/samples.jsonl")
    parser.add_argument(
        "--utils",
        default="auto",
        metavar="WHICH",
        help="whose exercises: student (your armstrong/utils.py), solutions, a path to a utils.py, or auto "
        "(default: $ARMSTRONG_UTILS if set, else the reference solutions if this copy has them, else yours)",
    )
    from armstrong.jobs.demo_eye_in_hand import add_eye_in_hand_arguments

    add_eye_in_hand_arguments(parser)


def run(args: argparse.Namespace) -> int:
    """``armstrong demo``: run :func:`run_demo` with the command's options and print its result."""
    if args.eye_in_hand:
        from armstrong.jobs.demo_eye_in_hand import run as run_eye_in_hand

        return run_eye_in_hand(args)
    report = run_demo(
        seed=args.seed,
        samples=args.samples,
        out_dir=args.out,
        refine=not args.no_refine,
        drop_outliers=args.drop_outliers,
        picture=not args.no_picture,
        progress=not args.quiet,
        resume=args.resume,
        utils=args.utils,
        profile=args.profile,
        faults=args.fault,
    )
    if args.json:
        print(json.dumps(json_safe(report), allow_nan=False))
    else:
        print(format_report(report))
    return 0
