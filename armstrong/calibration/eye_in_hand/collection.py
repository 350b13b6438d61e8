"""Eye-in-hand measuring and collection: detect the marker, average a pose's frames, visit the planned views.

The same calls on the real myCobot (``grab`` from ``process_frames``) and on the simulator: a session
is :class:`~armstrong.calibration.eye_in_hand.samples.Samples`, every frame's corners kept.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from armstrong.calibration.eye_in_hand.planning import plan_views
from armstrong.calibration.eye_in_hand.samples import Samples
from armstrong.camera import Intrinsics
from armstrong.errors import ArmstrongError, TagNotVisibleError
from armstrong.markers.pose import pose_from_corners
from armstrong.robots.mycobot import coords_from_transform, transform_from_coords

__all__ = ["detect_marker", "measure_marker", "collect", "collect_samples"]


def detect_marker(image: np.ndarray, intrinsics: Intrinsics, marker: Any) -> np.ndarray:
    """The marker's four corners (pixels, the kit's order) in one image, for an STag or an AprilTag ``marker``.

    ``marker`` has ``kind``, ``marker_id``, ``size_mm`` and ``library_hd`` or ``family``
    (:class:`armstrong.markers.pose.MarkerSpec`). Raises :class:`TagNotVisibleError` if absent.
    """
    if marker.kind == "stag":
        from armstrong.markers.stag import find_stag

        return find_stag(image, intrinsics, marker.size_mm, marker.marker_id, marker.library_hd).corners_px
    from armstrong.markers.apriltag import find_tag

    found = find_tag(image, intrinsics, marker.size_mm, marker.marker_id, marker.family)
    # pupil_apriltags lists the corners from tag (-1, +1) counter-clockwise: bottom-left first.
    return found.corners_px[[3, 2, 1, 0]]


def measure_marker(grab: Any, intrinsics: Intrinsics, marker: Any, frames: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Average the corners of ``frames`` detections, then one pose: ``(T_camera_marker, corners (k, 4, 2))``.

    ``grab()`` returns a colour image (e.g. ``lambda: process_frames(pipeline, align)[0]``).
    A frame without the marker is skipped; fewer than half the frames seeing it is an error.
    """
    seen = []
    for _ in range(int(frames)):
        try:
            seen.append(detect_marker(grab(), intrinsics, marker))
        except TagNotVisibleError:
            continue
    if len(seen) < max(1, frames // 2):
        raise TagNotVisibleError(
            f"the marker was found in {len(seen)} of {frames} frames here: move the arm so the camera sees it "
            "whole, from 10 to 30 cm, not too obliquely"
        )
    corners = np.array(seen)
    # the detectors keep corners undistorted (pinhole pixels): the pose is the pinhole camera's
    return pose_from_corners(corners.mean(axis=0), marker.size_mm, intrinsics.pinhole), corners


def collect(
    arm: Any, grab: Any, intrinsics: Intrinsics, marker: Any, poses: list, *, frames: int = 5, speed: int = 50
) -> Samples:
    """Visit each flange pose, average ``frames`` detections there: the :class:`Samples` of a session.

    Works the same on the real arm (``grab`` from ``process_frames``) and the simulator. A pose
    whose view misses the marker is skipped (the drawing's mount is not the true one).
    """
    if len(poses) < 3:
        raise ArmstrongError(
            f"{len(poses)} poses asked for: the calibration needs at least 3 (10 or more for a good one)"
        )
    T_base_ee, markers, corners = [], [], []
    for T in poses:
        arm.send_coords(coords_from_transform(T), speed)
        try:
            T_camera_marker, seen = measure_marker(grab, intrinsics, marker, frames)
        except TagNotVisibleError:
            continue
        T_base_ee.append(transform_from_coords(arm.get_coords()))
        markers.append(T_camera_marker)
        corners.append(seen)
    if len(T_base_ee) < 3:
        raise ArmstrongError(f"only {len(T_base_ee)} poses saw the marker: at least 3 are needed")
    return Samples(T_base_ee, markers, corners, intrinsics, marker.size_mm)


def collect_samples(world: Any, n_poses: int = 10, *, frames: int = 5, speed: int = 50, seed: int = 0) -> Samples:
    """:func:`collect` on the simulated eye-in-hand world, with its truth filled in."""
    camera, rig = world.camera, world.rig
    intr = camera.intrinsics()
    grab = lambda: camera.render()[0]  # noqa: E731
    first, _ = measure_marker(grab, intr, rig.marker, frames)
    poses = plan_views(world.arm, first, n_poses, seed=seed)
    samples = collect(world.arm, grab, intr, rig.marker, poses, frames=frames, speed=speed)
    samples.T_ee_camera_true, samples.T_base_marker_true = rig.T_ee_camera.copy(), world.T_base_marker()
    return samples
