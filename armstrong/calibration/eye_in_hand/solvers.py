"""Eye-in-hand solvers of ``T_ee_camera``: the closed forms, OpenCV's, and the refinement on the corners.

Every pose ``i`` gives ``T_base_ee_i @ T_ee_camera @ T_camera_marker_i = T_base_marker``; the
methods (:data:`METHODS`) are listed in :mod:`armstrong.calibration.eye_in_hand`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from armstrong.calibration.eye_in_hand.model import (
    SCALE_PRIOR,
    mean_marker,
    noise_model,
    observed_corners,
    perturb,
    pose_means,
    pose_whiteners,
    residuals,
    scale_directions,
    whitened,
)
from armstrong.errors import ArmstrongError, ExerciseNotImplementedError, TransformError
from armstrong.exercises import load
from armstrong.methods import axxb
from armstrong.transforms import invert, make_transform, pose_error

__all__ = ["OPENCV_METHODS", "METHODS", "MAX_MOUNT_OFFSET_MM", "solve", "solve_all", "refine", "method_errors"]

#: OpenCV's five AX = XB solvers, by the kit's method name.
OPENCV_METHODS = {
    "opencv_tsai": "CALIB_HAND_EYE_TSAI",
    "opencv_park": "CALIB_HAND_EYE_PARK",
    "opencv_horaud": "CALIB_HAND_EYE_HORAUD",
    "opencv_andreff": "CALIB_HAND_EYE_ANDREFF",
    "opencv_daniilidis": "CALIB_HAND_EYE_DANIILIDIS",
}
_ROBOT_WORLD = {
    "robot_world_shah": "CALIB_ROBOT_WORLD_HAND_EYE_SHAH",
    "robot_world_li": "CALIB_ROBOT_WORLD_HAND_EYE_LI",
}
#: A flange camera's distance from the flange, at most (mm): farther minima of the refinement are implausible.
MAX_MOUNT_OFFSET_MM = 100.0
#: Every method, in the order tables list them.
METHODS = ("three_pose", "least_squares", *OPENCV_METHODS, *_ROBOT_WORLD, "refined")


def _opencv_hand_eye(samples: Any, flag: str) -> np.ndarray:
    import cv2

    E, C = samples.T_base_ee, samples.T_camera_marker
    try:
        R, t = cv2.calibrateHandEye(
            [e[:3, :3] for e in E],
            [e[:3, 3] for e in E],
            [c[:3, :3] for c in C],
            [c[:3, 3] for c in C],
            method=getattr(cv2, flag),
        )
    except cv2.error:  # e.g. Horaud's "determinant(R) is null" on motions about one axis
        return np.full((4, 4), np.nan)
    return _as_answer(R, t)


def _as_answer(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """OpenCV's answer as a 4x4, or all NaN where it found none.

    On degenerate data OpenCV may raise, return NaN, or return a "rotation" that is not one (a
    reflection, a matrix far from orthonormal) without an error: none of those is an answer.
    """
    try:
        return make_transform(R, np.asarray(t, dtype=float).reshape(3))
    except TransformError:
        return np.full((4, 4), np.nan)


def _opencv_robot_world(samples: Any, flag: str) -> np.ndarray:
    import cv2

    C = samples.T_camera_marker
    E_inv = [invert(e) for e in samples.T_base_ee]
    try:
        _, _, R_camera_ee, t_camera_ee = cv2.calibrateRobotWorldHandEye(
            [c[:3, :3] for c in C],
            [c[:3, 3:] for c in C],
            [e[:3, :3] for e in E_inv],
            [e[:3, 3:] for e in E_inv],
            method=getattr(cv2, flag),
        )
    except cv2.error:
        return np.full((4, 4), np.nan)
    T_camera_ee = _as_answer(R_camera_ee, t_camera_ee)
    return T_camera_ee if np.isnan(T_camera_ee[0, 0]) else invert(T_camera_ee)


def solve(samples: Any, method: str = "refined") -> np.ndarray:
    """``T_ee_camera`` (mm) by one of :data:`METHODS`.

    Examples
    --------
    >>> from armstrong.sim.eye_in_hand import synthetic_samples
    >>> s = synthetic_samples(8, seed=2)
    >>> [bool(e < 1.0) for e in pose_error(solve(s), s.T_ee_camera_true)]
    [True, True]
    """
    if method == "three_pose":  # the exercise's own implementation: the bundle holds no copy of it
        E, C = axxb.three_poses(samples.T_base_ee[:3], samples.T_camera_marker[:3])
        return load().solve_three_pose_eye_in_hand(E, C)
    if method == "least_squares":
        return axxb.eye_in_hand(samples.T_base_ee, samples.T_camera_marker)[0]
    if method in OPENCV_METHODS:
        return _opencv_hand_eye(samples, OPENCV_METHODS[method])
    if method in _ROBOT_WORLD:
        return _opencv_robot_world(samples, _ROBOT_WORLD[method])
    if method == "refined":
        return refine(samples)[0]
    raise ValueError(f"unknown method {method!r}: one of {', '.join(METHODS)}")


def solve_all(samples: Any, skip: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    """Every method's ``T_ee_camera`` on the same samples (but ``skip``'s; ``three_pose`` once it is written)."""
    found = {}
    for name in (m for m in METHODS if m not in skip):
        try:
            found[name] = solve(samples, name)
        except ExerciseNotImplementedError:
            continue  # three_pose, before notebook 09's exercise is written
    return found


def method_errors(samples: Any, estimates: dict[str, np.ndarray]) -> dict[str, dict[str, float]]:
    """Each estimate's ``{"rotation_deg", "translation_mm"}`` error against the samples' truth."""
    errors = {}
    for name, T in estimates.items():
        if not np.all(np.isfinite(T)):  # a method that found no answer
            errors[name] = {"rotation_deg": float("nan"), "translation_mm": float("nan")}
            continue
        r_deg, t_mm = pose_error(T, samples.T_ee_camera_true)
        errors[name] = {"rotation_deg": r_deg, "translation_mm": t_mm}
    return errors


def refine(
    samples: Any, T_ee_camera_init: np.ndarray | None = None, *, apparent_scale: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Minimise the corners' reprojection error over ``T_ee_camera`` and ``T_base_marker``: both (4, 4), mm.

    Every detection of every pose counts (averaging first would weigh them the same way). ``apparent_scale``: also
    the marker's apparent scale, which a square marker's detected corners show (``importers.Imported.apparent_scale``).
    """
    from scipy.optimize import least_squares

    if T_ee_camera_init is not None:
        starts = [np.asarray(T_ee_camera_init, float)]
    else:  # every closed form's answer: the fit is not convex, and few poses leave far minima
        starts = []
        for name in METHODS[:-1]:  # skip answers that start the fit from (almost) the same place
            try:
                T = solve(samples, name)
            except ArmstrongError:  # e.g. the three-pose form on three poses about one axis: not a start
                continue
            if np.all(np.isfinite(T)) and all(max(pose_error(T, other)) > 1.0 for other in starts):
                starts.append(T)
    starts = [X0 for X0 in starts if np.all(np.isfinite(X0))]
    observed = observed_corners(samples)
    best = None
    for X0 in starts:
        M0 = mean_marker(samples, X0)
        fit = least_squares(residuals, np.zeros(12), args=(X0, M0, samples, observed), method="lm", x_scale="jac")
        X = perturb(X0, fit.x[:6])
        # With few poses a far mount can fit the corners a little better: a camera a flange
        # carries is never that far from it, so such minima rank after every plausible one.
        rank = (bool(np.linalg.norm(X[:3, 3]) > MAX_MOUNT_OFFSET_MM), fit.cost)
        if best is None or rank < best[0]:
            best = (rank, X, perturb(M0, fit.x[6:]))
    if best is None:
        raise ArmstrongError("no solver gave a starting mount to refine: are the samples finite?")
    X, M = best[1], best[2]
    # The weighted fit: each pose's mean corners, whitened by the noise this fit shows, and the marker's
    # apparent scale estimated with the mount (rendered STag corners sit out along their diagonals by
    # 0.5-0.9e-3 of their distance from the centre, more in px the nearer the view: docs/simulator.md).
    W = pose_whiteners(samples, X, M, noise_model(samples, X, M))
    means = pose_means(samples)
    D = scale_directions(means[:, 0]) if apparent_scale else None
    args = (X, M, samples, means, W, D)
    if apparent_scale:
        fit = least_squares(
            lambda p: np.r_[whitened(p, *args), p[12] / SCALE_PRIOR], np.zeros(13), method="lm", x_scale="jac"
        )
    else:
        fit = least_squares(whitened, np.zeros(12), args=args, method="lm", x_scale="jac")
    return perturb(X, fit.x[:6]), perturb(M, fit.x[6:12])
