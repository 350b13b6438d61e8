"""Hand-eye calibration of another tool's recording (ViSP's, OpenCV's test data): every solver and an honest bound.

On real data the arm's reported poses carry errors the simulator's corners do not. When the
hand-eye model fits the corners much worse than each view fits them alone (:data:`ARM_NOISE_RATIO`),
the corners are not where the noise is: the pose-space least squares (Park and Martin) is the
estimate, and the 95 % bound is the spread of the estimate over the views (a jackknife, inflated
by Student's t), not the corner noise's Cramér-Rao bound (reported beside it as what it is).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from armstrong.calibration.eye_in_hand.bounds import cramer_rao_bound
from armstrong.calibration.eye_in_hand.model import corner_noise_px
from armstrong.calibration.eye_in_hand.samples import Samples
from armstrong.calibration.eye_in_hand.solvers import refine, solve_all
from armstrong.calibration.importers import Imported, eye_to_hand_as_eye_in_hand, virtual_samples
from armstrong.camera import project_points
from armstrong.methods import axxb
from armstrong.transforms import axis_angle_from_rotation, invert, make_transform, pose_error, transform_points

__all__ = ["ARM_NOISE_RATIO", "CONFIDENCE_95", "calibrate_imported", "corner_residual_px"]

#: The hand-eye model's corner noise beyond this many times each view's own fit's (both with their
#: unknowns discounted): the corners are not where the noise is (the arm's poses are), and the
#: refinement's weights do not hold.
ARM_NOISE_RATIO = 3.0
#: 95 % of a 3D error's length lies within this many times its RMS (chi with 3 degrees of freedom).
CONFIDENCE_95 = float(np.sqrt(7.815 / 3.0))


def calibrate_imported(data: Imported, *, facts: dict[str, Any]) -> dict[str, Any]:
    """Every solver, the refinement, the corner residual and the bounds on importer data.

    Parameters
    ----------
    data : Imported
        One recording, as an importer reads it (:mod:`armstrong.calibration.importers`).
    facts : dict
        The rig's facts, reported as they are.

    Returns
    -------
    dict
        The report ``armstrong calibrate --json`` prints (its module's doc): ``configuration``,
        ``method`` (``refined``, or ``least_squares`` where the arm's poses carry the noise),
        ``T_ee_camera`` and ``T_base_target`` (eye-in-hand) or ``T_base_camera`` and ``T_ee_tag``
        (eye-to-hand; 4x4 mm), ``estimates``, ``uncertainty`` (the jackknife's 95 % bounds),
        ``floor`` (the Cramér-Rao bound at the estimate), ``verdict``, ``residuals``,
        ``reprojection_px``, ``published`` and ``facts``.
    """
    samples = virtual_samples(data)
    X_refined, M_refined = refine(samples, apparent_scale=data.apparent_scale)
    estimates = solve_all(samples, skip=("refined",))  # three_pose: once notebook 09's exercise is written
    estimates["refined"] = X_refined
    noise_px = corner_noise_px(samples, X_refined, M_refined)
    at_estimate = cramer_rao_bound(samples, noise_px, 0.0, T_ee_camera=X_refined, T_base_marker=M_refined)
    floor = {**at_estimate, "corner_noise_px": noise_px}
    X_ls, M_ls = _least_squares(samples)
    model_px = corner_residual_px(data, X_refined, M_refined)
    own_px = float(np.sqrt(np.mean(np.square(data.corner_rms_px)))) if data.corner_rms_px else float("nan")
    arm_noise = bool(np.isfinite(own_px) and _sigma(model_px, data, 12) > ARM_NOISE_RATIO * _sigma(own_px, data, 6))
    method = "least_squares" if arm_noise else "refined"
    X, M = (X_ls, M_ls) if arm_noise else (X_refined, M_refined)
    pairs = list(zip(samples.T_base_ee, samples.T_camera_marker, strict=True))
    per_view = [pose_error(E @ X @ C, M) for E, C in pairs]
    bound = _jackknife_95(samples, method, X, data.apparent_scale)
    verdict = []
    if arm_noise:
        r = np.sqrt(np.mean([p[0] ** 2 for p in per_view]))
        t = np.sqrt(np.mean([p[1] ** 2 for p in per_view]))
        verdict.append(
            {
                "code": "arm_accuracy",
                "message": f"the hand-eye model fits the corners to {model_px:.1f} px RMS where each view alone fits "
                f"them to {own_px:.2f} px: the arm's reported poses carry the error (views disagree by {r:.2f} deg, "
                f"{t:.1f} mm RMS), so the pose-space least squares is the estimate and the bound comes from the "
                "spread over the views",
            }
        )
    if len(pairs) < 6:
        verdict.append(
            {"code": "too_few", "message": f"only {len(pairs)} views: use 10 or more, tilted different ways"}
        )
    T_target = M @ make_transform(None, -np.asarray(data.target_centre_mm, dtype=float))
    names = ("T_ee_camera", "T_base_target") if data.configuration == "eye_in_hand" else ("T_base_camera", "T_ee_tag")
    published = {k: np.asarray(v).tolist() for k, v in data.published.items()}
    return {
        "configuration": data.configuration,
        "method": method,
        "samples": len(pairs),
        names[0]: X.tolist(),
        names[1]: T_target.tolist(),
        "estimates": {k: np.asarray(v).tolist() for k, v in estimates.items()},
        "uncertainty": bound,
        "uncertainty_kind": "jackknife over the views, 95 % (Student's t)",
        "floor": floor,
        "floor_kind": "Cramér-Rao bound of the corner noise the refinement leaves (RMS), at the estimate",
        "verdict": verdict,
        "residuals": {"rotation_deg": [p[0] for p in per_view], "translation_mm": [p[1] for p in per_view]},
        "reprojection_px": {"model": model_px, "each_view_alone": own_px},
        "published": published,
        "facts": facts,
    }


def _sigma(rms_px: float, data: Any, unknowns: int) -> float:
    """A residual RMS as the corner noise it implies, the fit's unknowns discounted (6 per view, or 12 for all)."""
    per_view = 2 * len(data.target_points_mm) if data.target_points_mm is not None else 8
    count = per_view if unknowns == 6 else per_view * len(data.T_base_ee)
    return float(rms_px * np.sqrt(count / max(count - unknowns, 1)))


def _least_squares(samples: Samples) -> tuple[np.ndarray, np.ndarray]:
    return axxb.eye_in_hand(samples.T_base_ee, samples.T_camera_marker)


def corner_residual_px(data: Any, X: np.ndarray, M_centred: np.ndarray) -> float:
    """RMS (px) of every detected corner against the hand-eye model's prediction (NaN without images)."""
    if not data.corners_px or data.target_points_mm is None:
        return float("nan")
    M = M_centred @ make_transform(None, -np.asarray(data.target_centre_mm, dtype=float))
    E = data.T_base_ee if data.configuration == "eye_in_hand" else eye_to_hand_as_eye_in_hand(data.T_base_ee)
    squares = []
    for T, uv in zip(E, data.corners_px, strict=True):
        predicted = project_points(data.intrinsics.pinhole, transform_points(invert(T @ X) @ M, data.target_points_mm))
        squares.append(np.sum((predicted - uv) ** 2, axis=1))
    return float(np.sqrt(np.mean(np.concatenate(squares))))


def _jackknife_95(samples: Samples, method: str, X_full: np.ndarray, apparent_scale: bool) -> dict[str, float]:
    """95 % bounds of ``X``'s error from leave-one-view-out refits (each view's bias counts once)."""
    from scipy import stats  # here: the package's import stays light for the tracking loop and the checks

    n = len(samples.T_base_ee)
    deltas = []
    for k in range(n):
        part = samples.subset([i for i in range(n) if i != k])
        X_k = (
            _least_squares(part)[0]
            if method == "least_squares"
            else refine(part, X_full, apparent_scale=apparent_scale)[0]
        )
        deltas.append(
            np.r_[np.rad2deg(axis_angle_from_rotation(X_full[:3, :3].T @ X_k[:3, :3])), X_k[:3, 3] - X_full[:3, 3]]
        )
    d = np.array(deltas)
    variance = (n - 1) / n * np.sum((d - d.mean(axis=0)) ** 2, axis=0)  # the jackknife's, per component
    inflate = float(stats.t.ppf(0.975, n - 1) / stats.norm.ppf(0.975))
    return {
        "rotation_deg": float(inflate * CONFIDENCE_95 * np.sqrt(variance[:3].sum())),
        "translation_mm": float(inflate * CONFIDENCE_95 * np.sqrt(variance[3:].sum())),
    }
