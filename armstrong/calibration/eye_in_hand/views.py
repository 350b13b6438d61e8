"""Eye-in-hand calibration of one session's views: the call the demo and ``armstrong calibrate`` share.

:func:`calibrate_views` runs every solver, the refinement and its bounds on a session's views,
every frame of each; :func:`recording_views` reads those views from a kit recording.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from armstrong.calibration.eye_in_hand.bounds import bounds
from armstrong.calibration.eye_in_hand.samples import Samples
from armstrong.calibration.eye_in_hand.solvers import refine, solve_all
from armstrong.calibration.importers import Imported
from armstrong.errors import ArmstrongError
from armstrong.markers.pose import marker_corners_mm, pose_from_corners, reprojection_rms_px
from armstrong.transforms import pose_error

__all__ = ["calibrate_views", "recording_views"]


def calibrate_views(samples: Samples, *, tolerances: dict[str, float] | None = None) -> dict[str, Any]:
    """Eye-in-hand: every solver, the refinement and its bounds on one session's views, every frame of each.

    The one call ``armstrong demo --eye-in-hand`` and ``armstrong calibrate`` (on the kit's eye-in-hand
    recordings) make: :func:`~armstrong.calibration.eye_in_hand.solvers.refine`, then
    :func:`~armstrong.calibration.eye_in_hand.bounds.bounds`, whose noise model takes the frame noise from the
    scatter of each pose's frames and fits the per-pose bias (never divided by the frames) and the
    flange's pose error to what the fit leaves on their means.

    Parameters
    ----------
    samples : Samples
        ``corners_px[i]`` every frame's corners at pose ``i``, (k_i, 4, 2).
    tolerances : dict, optional
        The rig's tolerances for the bounds (:func:`armstrong.calibration.tolerances.rig_tolerances`).

    Returns
    -------
    dict
        ``T_ee_camera``, ``T_base_marker`` (4x4 mm), ``estimates`` (per method), ``bounds`` (what
        :func:`~armstrong.calibration.eye_in_hand.bounds.bounds` returns), ``floor`` (its RMS and
        ``corner_noise_px``), ``residuals`` (per view, ``E X C`` against the marker: ``rotation_deg``,
        ``translation_mm``) and ``verdict`` (``[{"code", "message"}]``); ``corner_noise_px`` in
        ``floor`` is the fitted noise of a pose's mean corners (px).

    Examples
    --------
    >>> from armstrong.sim.eye_in_hand import synthetic_samples
    >>> views = calibrate_views(synthetic_samples(8, noise_px=0.3, bias_px=0.1, detections_per_pose=3, seed=1))
    >>> round(views["bounds"]["noise"].frames, 6), [v["code"] for v in views["verdict"]]
    (3.0, [])
    """
    X, M = refine(samples)
    estimates = solve_all(samples, skip=("refined",))  # three_pose: once notebook 09's exercise is written
    estimates["refined"] = X
    fit = bounds(samples, X, M, tolerances=tolerances)
    noise_px = fit["noise"].pose_px
    pairs = zip(samples.T_base_ee, samples.T_camera_marker, strict=True)
    per_view = [pose_error(E @ X @ C, M) for E, C in pairs]
    return {
        "T_ee_camera": X,
        "T_base_marker": M,
        "estimates": estimates,
        "bounds": fit,
        "floor": {**fit["rms"], "corner_noise_px": noise_px},
        "residuals": {"rotation_deg": [r for r, _ in per_view], "translation_mm": [t for _, t in per_view]},
        "verdict": _views_verdict(len(per_view), noise_px),
    }


def _views_verdict(poses: int, corner_noise_px: float) -> list[dict[str, str]]:
    """What to improve, as the eye-to-hand verdict says it: ``{"code", "message"}`` items."""
    verdict = []
    if poses < 6:
        verdict.append({"code": "too_few", "message": f"only {poses} poses: use 10 or more, tilted different ways"})
    if corner_noise_px > 1.0:
        verdict.append(
            {
                "code": "residuals",
                "message": f"the corners fit to {corner_noise_px:.1f} px only: "
                "check the marker is flat and the lighting even",
            }
        )
    return verdict


def recording_views(recording: Any) -> tuple[Samples, Imported]:
    """A kit recording's eye-in-hand views: as the demo's :class:`Samples` and as importer data.

    The samples keep every frame's corners and one solvePnP on their mean (as
    :func:`~armstrong.calibration.eye_in_hand.collection.measure_marker` does); the importer data
    (:class:`~armstrong.calibration.importers.Imported`) hold the means and each view's own fit.

    Raises
    ------
    ArmstrongError
        Fewer than 3 views saw the marker.
    """
    size = float(recording.header["tag_size_mm"])
    intrinsics = recording.intrinsics
    E, C, frames, seen, rms = [], [], [], [], []
    for view in recording.views:
        corners = recording.frame_corners(int(view["index"]))
        E.append(np.asarray(view["T_base_ee"], dtype=float))
        C.append(pose_from_corners(corners.mean(axis=0), size, intrinsics.pinhole))  # corners are kept undistorted
        frames.append(corners)
        seen.append(corners.mean(axis=0))
        rms.append(reprojection_rms_px(C[-1], seen[-1], size, intrinsics))
    if len(E) < 3:
        raise ArmstrongError(f"{recording.folder}: {len(E)} views saw the marker; at least 3 are needed")
    samples = Samples(E, C, frames, intrinsics, size)
    return samples, Imported(
        "eye_in_hand", E, C, intrinsics, size, rms, marker_corners_mm(size), seen, source="armstrong"
    )
