"""Collection: move the arm through planned poses, detect the tag, append each sample to its file."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from armstrong.arm import check_target
from armstrong.calibration.recording import Frame, Recording, RecordingWriter
from armstrong.calibration.samples import Sample, SampleLog
from armstrong.camera import Intrinsics, distort_pixels
from armstrong.errors import ArmstrongError, CalibrationFileError, TagNotVisibleError, UnsafeTargetError
from armstrong.transforms import as_transform


class DetectedTag:
    """One detection as pupil_apriltags gives it (``pose_R``, ``pose_t`` metres, ``corners``) and the kit's.

    Attributes
    ----------
    pose_R : numpy.ndarray, shape (3, 3)
    pose_t : numpy.ndarray, shape (3, 1)
        Metres (the slides' ``tag.pose_t``).
    corners, corners_px : numpy.ndarray, shape (4, 2)
    center_px : numpy.ndarray, shape (2,)
    T_camera_tag : numpy.ndarray, shape (4, 4)
        The same pose in mm.
    decision_margin, pose_err : float
    """

    def __init__(self, found: Any) -> None:
        self.T_camera_tag = as_transform(found.T_camera_tag, "T_camera_tag")
        self.pose_R = self.T_camera_tag[:3, :3].copy()
        self.pose_t = (self.T_camera_tag[:3, 3] / 1000.0).reshape(3, 1)
        self.corners = self.corners_px = np.asarray(found.corners_px, dtype=float)
        self.center_px = np.asarray(found.center_px, dtype=float)
        self.tag_id = int(getattr(found, "tag_id", 0))
        self.decision_margin = float(getattr(found, "decision_margin", float("nan")))
        self.pose_err = float(getattr(found, "pose_err", float("nan")))


class TagCamera:
    """The camera as a collection loop uses it: ``process_frames()`` and ``detect_tag(color_image)``.

    Parameters
    ----------
    pipeline, align
        From :func:`armstrong.realsense.initialize_pipeline` (the simulated D405 or the real one).
    intrinsics : armstrong.camera.Intrinsics
    tag_size_mm : float
    tag_id, tag_family
        The gripper's tag.
    """

    def __init__(
        self,
        pipeline: Any,
        align: Any,
        intrinsics: Intrinsics,
        tag_size_mm: float,
        tag_id: int = 0,
        tag_family: str = "tag36h11",
    ) -> None:
        self.pipeline, self.align, self.intrinsics = pipeline, align, intrinsics
        self.tag_size_mm, self.tag_id, self.tag_family = float(tag_size_mm), int(tag_id), tag_family

    def process_frames(self) -> tuple[np.ndarray, np.ndarray, Any, Any]:
        """The next frame: ``(color_image, depth_image, color_frame, depth_frame)`` (see :mod:`armstrong.realsense`)."""
        from armstrong.realsense import process_frames

        return process_frames(self.pipeline, self.align)

    def detect_tag(self, color_image: np.ndarray) -> DetectedTag | None:
        """The gripper's tag in ``color_image``, or None when it is not found."""
        from armstrong.markers import apriltag

        try:
            return DetectedTag(
                apriltag.find_tag(color_image, self.intrinsics, self.tag_size_mm, self.tag_id, self.tag_family)
            )
        except TagNotVisibleError:
            return None


def collect_samples(
    dobot: Any,
    pipeline: Any,
    align: Any,
    path: str | os.PathLike[str],
    poses: ArrayLike,
    *,
    intrinsics: Intrinsics,
    tag_size_mm: float,
    tag_id: int = 0,
    tag_family: str = "tag36h11",
    backend: str | None = None,
    seed: int | None = None,
    resume: bool = False,
    progress: bool = True,
    settle_frames: int = 1,
    frames_per_pose: int = 1,
    mount: ArrayLike | None = None,
    depth_scale_m: float | None = None,
    on_sample: Callable[[Sample], None] | None = None,
) -> SampleLog:
    """Step 1: move through ``poses``, detect the tag at each, save each sample as it is taken.

    At each pose: the safety check (:func:`armstrong.arm.check_target`), the move, the
    arm's reported pose, fresh colour frames and the tag detections. A pose whose frames
    show no tag is recorded as skipped, with the reason, and the run goes on. Everything goes
    through :class:`~armstrong.calibration.recording.RecordingWriter`, the writer the students'
    own loop and ``armstrong collect`` use.

    Parameters
    ----------
    dobot : armstrong.dobot.Dobot
        A connected arm (``connect()``).
    pipeline, align
        From :func:`armstrong.realsense.initialize_pipeline`.
    path : path-like
        A recording folder (``samples.jsonl`` and the images: ``docs/recordings.md``), or a
        bare sample file ending in ``.jsonl`` (no images).
    poses : array_like, shape (N, 4)
        ``x, y, z`` (mm), ``r`` (deg) to visit, e.g. from :func:`plan_poses`.
    intrinsics : armstrong.camera.Intrinsics
        The colour camera's intrinsics (after alignment, the depth shares them).
    tag_size_mm : float
        Edge of the tag's black square, mm.
    tag_id, tag_family
        Which tag to look for.
    backend, seed
        Normally left out: the header records what the devices say about themselves
        (:func:`rig_facts`: the arm's and the camera's backend, serials, the simulator's
        seed). Given, they must agree with the devices.
    resume : bool
        Continue an existing recording (its planned poses win; poses already done are not
        repeated). Without it an existing one is an error, so nothing is overwritten.
    progress : bool
        Show a progress bar (tqdm, on stderr).
    settle_frames : int
        Frames to read and throw away after each move before the ones that are used: a real
        camera's queue may still hold a frame taken while the arm was moving.
    frames_per_pose : int
        Frames detected at each pose (all recorded: they separate the detector's frame-to-frame
        noise from its per-pose bias); the first that shows the tag is the sample's.
    mount : array_like, shape (4, 4), optional
        The tag mount the rig was built to (``T_ee_tag``, mm), recorded as a fact of the rig.
    depth_scale_m : float, optional
        Metres per depth unit, recorded with the depth images.
    on_sample : callable, optional
        Called with each new :class:`Sample` (benchmarks record the simulator's truth here).

    Returns
    -------
    SampleLog
        Everything in the sample file afterwards (old and new samples).

    Raises
    ------
    CalibrationFileError
        ``path`` holds a recording and ``resume`` is False, or it belongs to another rig or tag.
    KeyboardInterrupt
        Passed on after saying how many samples are safe in the file.
    """
    from tqdm import tqdm

    facts = rig_facts(dobot, pipeline)
    for name, given in (("backend", backend), ("seed", seed)):
        if given is not None and given != facts[name]:
            raise CalibrationFileError(
                f"collect_samples({name}={given!r}) but the devices in use say {name}={facts[name]!r}: "
                f"leave {name} out, the file records what the devices say"
            )
    path = Path(path)
    writer = RecordingWriter(
        path,
        intrinsics=intrinsics,
        poses=np.asarray(poses, dtype=float).reshape(-1, 4),
        facts=facts,
        tag={"family": tag_family, "tag_id": tag_id, "size_mm": tag_size_mm},
        mount=mount,
        depth_scale_m=depth_scale_m,
        resume=resume,
    )
    if resume and not np.allclose(writer.poses, np.asarray(poses, dtype=float).reshape(-1, 4)):
        _say(f"note: resuming {writer.path} with the poses it planned, not the ones given now")
    camera = TagCamera(pipeline, align, intrinsics, tag_size_mm, tag_id, tag_family)
    bar = tqdm(writer.todo, desc="calibration samples", unit="pose", file=sys.stderr, disable=not progress, leave=False)
    try:
        for index in bar:
            x, y, z, r = (float(v) for v in writer.poses[index])
            try:
                check_target(x, y, z, r, table_z_mm=getattr(dobot, "table_z_mm", None))
                dobot.move_to(x, y, z, r, wait=True)
            except UnsafeTargetError as exc:
                reason = f"unsafe pose, not visited: {exc}"
            else:
                pose = dobot.get_pose()
                for _ in range(int(settle_frames)):
                    camera.process_frames()
                frames, depth_frame = [], None
                for _ in range(max(1, int(frames_per_pose))):
                    color_image, depth_image, _, depth = camera.process_frames()
                    found = camera.detect_tag(color_image)
                    if found is not None:
                        frames.append(Frame(found, color_image, depth_image))
                        depth_frame = depth_frame or depth
                if frames:
                    depth_mm = _tag_depth_mm(depth_frame, frames[0].detection.corners_px, intrinsics)
                    sample = writer.save_frames(index, pose, frames, tag_depth_mm=depth_mm)
                    if on_sample is not None:
                        on_sample(sample)
                    bar.set_postfix_str(f"{len(writer.samples)} saved")
                    continue
                reason = (
                    f"no tag {tag_id} in the image: it may be outside the view, turned too far from "
                    "the camera, hidden by the arm, blurred or badly lit"
                )
            writer.skip(index, reason)
            _say(f"pose {index} ({x:.0f}, {y:.0f}, {z:.0f}, r={r:.0f}) skipped: {reason}", bar)
    except KeyboardInterrupt:
        _say(
            f"interrupted: {len(writer.samples)} samples are safe in {writer.path}; run again with resume=True "
            "(--resume) to finish",
            bar,
        )
        raise
    finally:
        bar.close()
        writer.close()
    if progress:
        _say(f"{len(writer.samples)} samples, {len(writer.skipped)} poses skipped, in {writer.path}")
    return writer.log()


def redetect_tags(recording: Recording) -> None:
    """Find the tag again in every saved colour image of an eye-to-hand ``recording``, in place.

    Each pose's frames get the new detections, and its sample the first frame's (as collection
    makes it). A frame without an image keeps its saved detection, and a pose without images is
    kept as saved: use it after changing the detector's settings (``armstrong calibrate --redetect``).

    Raises
    ------
    TagNotVisibleError
        A saved image in which the tag is no longer found (which image it is).
    """
    from dataclasses import replace

    from armstrong.markers.apriltag import find_tag

    header = recording.header
    for n, sample in enumerate(recording.samples):
        paths = recording.images.get(sample.index, {}).get("color", [])
        frames = recording.frames.get(sample.index, [])
        first = None
        for k, frame in enumerate(frames):
            if k >= len(paths) or not paths[k]:
                continue
            image = recording.load_color(sample.index, k)
            try:
                found = find_tag(
                    image, recording.intrinsics, header["tag_size_mm"], header["tag_id"], header["tag_family"]
                )
            except TagNotVisibleError as error:
                raise TagNotVisibleError(f"{paths[k]}: {error}") from None
            tag = DetectedTag(found)
            frames[k] = {
                **frame,
                "corners_px": tag.corners_px.tolist(),
                "pose_R": np.asarray(tag.pose_R).tolist(),
                "pose_t_m": tag.pose_t.reshape(3).tolist(),
            }
            first = tag if k == 0 else first
        if first is not None:
            recording.samples[n] = replace(
                sample,
                pose_R=first.pose_R,
                pose_t_m=first.pose_t.reshape(3),
                corners_px=first.corners_px,
                center_px=first.center_px,
                decision_margin=first.decision_margin,
                pose_err=first.pose_err,
            )


def rig_facts(dobot: Any, pipeline: Any) -> dict[str, Any]:
    """What the arm and the camera in use say about themselves, for the files' headers.

    Parameters
    ----------
    dobot : armstrong.dobot.Dobot
        Its ``info()`` (backend, port, serial, the simulator's seed) when it has one, else its
        ``backend`` and ``port`` attributes.
    pipeline : pyrealsense2.pipeline
        A started pipeline: its device's name, serial number and firmware (librealsense's
        ``camera_info``; the simulated D405 registers its own).

    Returns
    -------
    dict
        ``backend`` (the arm's: ``"sim"`` or ``"hardware"``), ``seed`` (the simulator's, else
        None), ``arm`` and ``camera`` (dicts of what each device reported).

    Raises
    ------
    ArmstrongError
        When the arm says neither its backend nor has an ``info()``: nothing is assumed.
    """
    info = getattr(dobot, "info", None)
    arm = dict(info()) if callable(info) else {}
    arm.setdefault("backend", getattr(dobot, "backend", None))
    arm.setdefault("port", getattr(dobot, "port", None))
    if arm["backend"] not in ("sim", "hardware"):
        raise ArmstrongError(
            f"the arm {dobot!r} does not say which backend it is: connect it with armstrong.dobot.connect()"
        )
    if arm["backend"] == "sim" and arm.get("seed") is None:
        from armstrong import sim

        arm["seed"] = sim.get_world().seed
    return {
        "backend": arm["backend"],
        "seed": arm.get("seed") if arm["backend"] == "sim" else None,
        "arm": _json_ready(arm),
        "camera": camera_facts(pipeline),
    }


def camera_facts(pipeline: Any) -> dict[str, Any]:
    """What a started pipeline's device says: ``name``, ``serial``, ``firmware`` (empty for a stand-in)."""
    try:
        import pyrealsense2 as rs

        device = pipeline.get_active_profile().get_device()
    except Exception:  # not a started librealsense pipeline (a test's stand-in): nothing to read
        return {}
    facts = {}
    for key, info in (("name", "name"), ("serial", "serial_number"), ("firmware", "firmware_version")):
        field = getattr(rs.camera_info, info)
        facts[key] = device.get_info(field) if device.supports(field) else None
    return facts


def _json_ready(record: dict[str, Any]) -> dict[str, Any]:
    return {k: v if isinstance(v, str | int | float | bool | list | type(None)) else str(v) for k, v in record.items()}


def _tag_depth_mm(depth_frame: Any, corners_px: np.ndarray, intrinsics: Intrinsics) -> float:
    """Median depth (mm) over the tag's inner square, read at the raw image's pixels; NaN if none."""
    centre = corners_px.mean(axis=0)
    inner = centre + 0.6 * (np.asarray(corners_px) - centre)  # well inside the black border
    grid = [
        inner[0] + a * (inner[1] - inner[0]) + b * (inner[3] - inner[0])
        for a in np.linspace(0, 1, 5)
        for b in np.linspace(0, 1, 5)
    ]
    raw = distort_pixels(intrinsics, np.array(grid)) if intrinsics.distorted else np.array(grid)
    depths = []
    for u, v in np.rint(raw).astype(int):
        if 0 <= u < intrinsics.width and 0 <= v < intrinsics.height:
            depths.append(depth_frame.get_distance(int(u), int(v)) * 1000.0)
    depths = [d for d in depths if d > 0]
    return float(np.median(depths)) if len(depths) >= 5 else float("nan")


def _say(message: str, bar: Any = None) -> None:
    if bar is not None and not bar.disable:
        bar.write(message, file=sys.stderr)
    else:
        print(message, file=sys.stderr)
