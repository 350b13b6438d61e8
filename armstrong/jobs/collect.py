"""``armstrong collect --out FOLDER``: record a calibration session on the rig in use (``docs/recordings.md``).

On the simulator (the default) or, with ``ARMSTRONG_BACKEND=hardware``, on the lab's Dobot and
D405: plans poses that vary position and ``r``, visits them, and at each saves the arm's pose and
several camera frames (PNG colour, 16-bit depth, the tag's detection in each) into FOLDER, a
line per pose as it is done. ``--resume`` continues a session cut short (Ctrl-C, a cable);
a progress bar shows on stderr. ``--eye-in-hand`` records the myCobot with its flange camera
looking at the marker on the table. ``armstrong calibrate FOLDER`` then solves it.

The same writer saves the students' own loop (``collect_calibration_samples`` in notebook 06),
so their recordings and this command's are read alike.

Examples::

    armstrong collect --out session-1                       # the simulator, 15 poses x 3 frames
    ARMSTRONG_BACKEND=hardware armstrong collect --out lab   # the lab's rig
    armstrong collect --out lab --resume                     # carry on after an interruption
    armstrong collect --eye-in-hand --out flange --samples 12
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from armstrong import settings
from armstrong.backend import resolve as resolve_backend
from armstrong.calibration.collect import camera_facts, collect_samples, rig_facts
from armstrong.calibration.poses import plan_poses, sim_visibility
from armstrong.calibration.recording import Frame, RecordingWriter, read_recording
from armstrong.errors import ArmstrongError, TagNotVisibleError
from armstrong.jobs.report import DEFAULT_SAMPLES
from armstrong.sim.faults import FAULTS, PROFILES

#: Frames detected at each pose: enough to tell frame-to-frame noise from per-pose bias.
DEFAULT_FRAMES = 3
#: The eye-in-hand session's poses (the demo's count).
DEFAULT_VIEWS = 12


def collect(
    out: str | os.PathLike[str],
    *,
    samples: int = DEFAULT_SAMPLES,
    frames: int = DEFAULT_FRAMES,
    resume: bool = False,
    eye_in_hand: bool = False,
    backend: str | None = None,
    port: str | None = None,
    seed: int | str | None = None,
    profile: str | None = None,
    faults: str | list[str] | None = None,
    progress: bool = True,
    devices: tuple[Any, Any, Any, Any] | None = None,
) -> dict[str, Any]:
    """Record a session into ``out``; returns a summary (``folder``, ``backend``, ``saved``, ``skipped``).

    Parameters
    ----------
    out : path-like
        The recording's folder.
    samples : int
        Poses to plan (eye-in-hand: views; at least 3).
    frames : int
        Frames detected and saved at each pose.
    resume : bool
        Continue the recording in ``out`` (its plan wins).
    eye_in_hand : bool
        The myCobot and its flange camera instead of the workshop's Dobot and fixed D405.
    backend : str, optional
        ``"sim"`` or ``"hardware"`` (default ``ARMSTRONG_BACKEND``, else sim).
    port : str, optional
        The arm's serial port on the hardware (default: found by its USB id).
    seed, profile, faults
        The simulated rig (ignored on the hardware, where the devices say what they are).
    progress : bool
        Progress bar and messages on stderr.
    devices : tuple, optional
        ``(dobot, pipeline, stream_profile, align)`` already connected (tests drive
        ``armstrong sim-serial`` and the software camera this way); default: connect them here.

    Raises
    ------
    ArmstrongError
        Fewer than 3 poses asked for, an existing recording without ``resume``, a device missing.
    """
    if int(samples) < 3:
        raise ArmstrongError(f"--samples {samples}: a calibration needs at least 3 poses (15 is a good number)")
    if int(frames) < 1:
        raise ArmstrongError(f"--frames {frames}: at least 1 frame per pose")
    which = resolve_backend(backend)
    if which == "sim" and devices is None:
        seed = settings.SEED.get(None if seed is None else str(seed))
    if eye_in_hand:
        return _collect_eye_in_hand(out, samples, frames, resume, which, port, seed, progress, profile)
    from armstrong import sim
    from armstrong.markers.tag import WORKSHOP_TAG
    from armstrong.realsense import get_depth_scale, get_intrinsics, initialize_pipeline

    if devices is None:
        from armstrong.dobot import connect

        if which == "sim":
            from armstrong.sim.rig import seed_from

            sim.reset(seed_from(seed), profile=profile, faults=",".join(faults) if isinstance(faults, list) else faults)
            dobot = connect(backend="sim")
        else:
            dobot = connect(port, backend="hardware")
        pipeline, stream_profile, align = initialize_pipeline(backend=which)
    else:
        dobot, pipeline, stream_profile, align = devices
    intrinsics = get_intrinsics(stream_profile)
    try:
        facts = rig_facts(dobot, pipeline)
        visible = (
            sim_visibility(sim.get_world(), resolution=(intrinsics.width, intrinsics.height))
            if facts["backend"] == "sim"
            else None
        )
        poses = plan_poses(int(samples), seed=int(facts["seed"] or 0), visible=visible)
        log = collect_samples(
            dobot,
            pipeline,
            align,
            Path(out),
            poses,
            intrinsics=intrinsics,
            tag_size_mm=WORKSHOP_TAG.size_mm,
            tag_id=WORKSHOP_TAG.tag_id,
            tag_family=WORKSHOP_TAG.family,
            resume=resume,
            progress=progress,
            frames_per_pose=int(frames),
            mount=sim.rig_drawing(which),  # the rig's own drawing: the lab's, or a simulated variant
            depth_scale_m=get_depth_scale(stream_profile),
        )
    finally:
        if devices is None:
            dobot.close()
    return {
        "folder": str(out),
        "configuration": "eye_to_hand",
        "backend": facts["backend"],
        "seed": facts["seed"],
        "planned": len(log.header["poses"]),
        "saved": len(log.samples),
        "skipped": {str(i): reason for i, reason in sorted(log.skipped.items())},
    }


def _collect_eye_in_hand(
    out: str | os.PathLike[str],
    views: int,
    frames: int,
    resume: bool,
    which: str,
    port: str | None,
    seed: Any,
    progress: bool,
    profile: str | None = None,
) -> dict[str, Any]:
    """The myCobot session: one sighting of the marker plans the views; each view's frames are saved."""
    from tqdm import tqdm

    from armstrong.calibration import eye_in_hand as eih
    from armstrong.markers.pose import TABLE_STAG
    from armstrong.mycobot import connect, initialize_flange_camera
    from armstrong.realsense import get_depth_scale, get_intrinsics, process_frames
    from armstrong.robots.mycobot import NOMINAL_T_EE_CAMERA, coords_from_transform, transform_from_coords
    from armstrong.sim.eye_in_hand import reset_eye_in_hand

    if which == "sim":
        from armstrong.sim.rig import seed_from

        marker = reset_eye_in_hand(seed_from(seed), profile=profile).rig.marker
    else:
        marker = TABLE_STAG
    arm = connect(port, backend=which)
    pipeline, stream_profile, align = initialize_flange_camera(backend=which)
    intrinsics = get_intrinsics(stream_profile)

    def grab() -> tuple[np.ndarray, np.ndarray]:
        color, depth, _, _ = process_frames(pipeline, align)
        return color, depth

    folder = Path(out)
    if resume and (folder / "samples.jsonl").is_file():
        plan = np.asarray(read_recording(folder).header["poses"], dtype=float)
    else:
        first, _ = eih.measure_marker(lambda: grab()[0], intrinsics, marker, frames=max(frames, 2))
        plan = np.array([coords_from_transform(T) for T in eih.plan_views(arm, first, int(views), seed=0)])
    model = str(getattr(arm.model, "name", arm.model))
    facts = {"backend": arm.backend, "seed": None, "arm": {"backend": arm.backend, "model": model}}
    facts["camera"] = camera_facts(pipeline)
    if which == "sim":
        from armstrong.sim.eye_in_hand import get_eye_in_hand_world

        world = get_eye_in_hand_world()  # its seed and profile: the bounds take the ideal rig's intrinsics as exact
        facts["seed"] = facts["arm"]["seed"] = world.seed
        facts["arm"]["profile"] = world.errors.profile
    tag = {"kind": marker.kind, "family": marker.family or marker.kind, "tag_id": marker.marker_id}
    writer = RecordingWriter(
        folder,
        intrinsics=intrinsics,
        poses=plan,
        facts=facts,
        tag={**tag, "size_mm": marker.size_mm},
        mount=NOMINAL_T_EE_CAMERA,
        configuration="eye_in_hand",
        depth_scale_m=get_depth_scale(stream_profile),
        resume=resume,
    )
    bar = tqdm(writer.todo, desc="eye-in-hand views", unit="pose", file=sys.stderr, disable=not progress, leave=False)
    try:
        for index in bar:
            arm.send_coords(plan[index], 50)
            grab()  # the first frame after a move may be from while it moved
            seen = []
            for _ in range(int(frames)):
                color, depth = grab()
                try:
                    seen.append(Frame(eih.detect_marker(color, intrinsics, marker), color, depth))
                except TagNotVisibleError:
                    continue
            if not seen:
                writer.skip(index, "the marker is not in view (the flange drawing's mount is not the true one)")
                continue
            coords = arm.get_coords()
            writer.save_view(index, transform_from_coords(coords), coords, seen)
    finally:
        bar.close()
        writer.close()
    return {
        "folder": str(folder),
        "configuration": "eye_in_hand",
        "backend": arm.backend,
        "seed": facts["seed"],
        "planned": len(plan),
        "saved": len(writer.views),
        "skipped": {str(i): reason for i, reason in sorted(writer.skipped.items())},
    }


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``armstrong collect`` (those of :func:`collect`)."""
    parser.add_argument("--out", required=True, metavar="FOLDER", help="the recording's folder (made if missing)")
    parser.add_argument(
        "--samples",
        type=int,
        default=None,
        metavar="N",
        help=f"poses to plan (default {DEFAULT_SAMPLES}; eye-in-hand {DEFAULT_VIEWS})",
    )
    parser.add_argument(
        "--frames", type=int, default=DEFAULT_FRAMES, metavar="K", help=f"frames per pose (default {DEFAULT_FRAMES})"
    )
    parser.add_argument("--resume", action="store_true", help="continue the recording in FOLDER")
    parser.add_argument("--eye-in-hand", action="store_true", help="the myCobot with its flange camera")
    parser.add_argument("--port", default=None, help="the arm's serial port on the hardware (default: found by USB id)")
    parser.add_argument("--seed", default=None, help="the simulated rig (default $ARMSTRONG_SEED, else 0)")
    parser.add_argument("--profile", choices=PROFILES, default=None, help="the simulated rig's errors")
    parser.add_argument(
        "--fault", action="append", default=None, metavar="NAME=VALUE", help=f"inject one error ({', '.join(FAULTS)})"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    """``armstrong collect``: run :func:`collect` and print where the recording is."""
    samples = args.samples if args.samples is not None else (DEFAULT_VIEWS if args.eye_in_hand else DEFAULT_SAMPLES)
    summary = collect(
        args.out,
        samples=samples,
        frames=args.frames,
        resume=args.resume,
        eye_in_hand=args.eye_in_hand,
        port=args.port,
        seed=args.seed,
        profile=args.profile,
        faults=args.fault,
        progress=not args.quiet,
    )
    skipped = len(summary["skipped"])
    print(
        f"recorded {summary['saved']} of {summary['planned']} poses ({skipped} skipped) on the "
        f"{summary['backend']} rig into {summary['folder']}; next: armstrong calibrate {summary['folder']}"
    )
    return 0 if summary["saved"] >= 3 else 1
