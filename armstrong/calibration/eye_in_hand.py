"""Eye-in-hand calibration of ``T_ee_camera``: a camera on the flange, a marker fixed on the table.

Every pose ``i`` gives ``T_base_ee_i @ T_ee_camera @ T_camera_marker_i = T_base_marker`` (the
marker does not move). The solvers, on the same :class:`~armstrong.sim.eye_in_hand.Samples`:

- ``three_pose``: the closed form from three poses: notebook 09's exercise ``solve_three_pose_eye_in_hand``
  as the exercises' file has it (:func:`armstrong.exercises.load`: the student's own, or the reference
  with ``ARMSTRONG_UTILS=solutions``), on poses :func:`armstrong.methods.axxb.three_poses` checked;
  :func:`solve_all` leaves it out until it is written;
- ``least_squares``: its generalisation to every pair of poses (Park and Martin,
  :func:`armstrong.methods.axxb.eye_in_hand`);
- ``opencv_tsai``, ``opencv_park``, ``opencv_horaud``, ``opencv_andreff``, ``opencv_daniilidis``:
  ``cv2.calibrateHandEye`` with eye-in-hand's arguments (gripper->base = ``T_base_ee``,
  target->camera = ``T_camera_marker``; it returns camera->gripper = ``T_ee_camera``);
- ``robot_world_shah``, ``robot_world_li``: ``cv2.calibrateRobotWorldHandEye`` (world = the
  marker: world->camera = ``T_camera_marker``, base->gripper = ``inv(T_base_ee)``; it returns
  gripper->camera = ``T_camera_ee``, inverted here);
- ``refined``: Levenberg-Marquardt on the corners' reprojection error over ``T_ee_camera`` and
  ``T_base_marker`` together, started from every closed form, then weighted by the corner
  noise the fit shows (:mod:`armstrong.calibration.noise`): the maximum-likelihood estimate
  when the corners carry the noise, so it approaches :func:`cramer_rao_bound`.

Detections are averaged per pose as the article does (it averages 30 STag detections): the
corners of every frame at a pose are averaged, then one solvePnP gives that pose's marker.

Two bounds, named for what they are. :func:`cramer_rao_bound` is the Cramér-Rao bound where the
noise is *known* (synthetic samples: Gaussian frame noise ``noise_px`` and per-pose bias
``bias_px``). :func:`bounds` is what a real session can have: the least-squares covariance at the
noise the data show (the frame noise from the scatter of each pose's frames; the per-pose bias and
the flange's pose error fitted to what the fit leaves on their means; averaging ``k`` frames
divides only the first by ``k``: the bias is the same in every frame of a pose), with the marker's
apparent scale as a 13th unknown (every pose's corners sit out along their diagonals by a share of
their distance from the marker's centre), plus the bias the camera's intrinsics cause at the lab's
tolerances.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from armstrong.calibration.noise import (
    CornerNoise,
    corner_covariances,
    fit_pose_noise,
    frame_noise,
    joint_bounds,
)
from armstrong.calibration.tolerances import LAB_TOLERANCES
from armstrong.camera import Intrinsics
from armstrong.errors import ArmstrongError, ExerciseNotImplementedError, TagNotVisibleError, TransformError
from armstrong.exercises import load
from armstrong.markers.pose import marker_corners_mm, pose_from_corners
from armstrong.methods import axxb
from armstrong.robots.mycobot import coords_from_transform, transform_from_coords
from armstrong.transforms import (
    invert,
    make_transform,
    pose_error,
    rotation_from_axis_angle,
)

__all__ = [
    "OPENCV_METHODS",
    "METHODS",
    "detect_marker",
    "measure_marker",
    "collect_samples",
    "collect",
    "plan_views",
    "solve",
    "solve_all",
    "refine",
    "cramer_rao_bound",
    "corner_noise",
    "corner_noise_px",
    "bounds",
    "method_errors",
]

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
#: What the bounds take as known to the lab's tolerances: the camera's focal length and principal point.
INTRINSICS = ("focal", "ppx", "ppy")
#: The marker's apparent scale (the refinement's 13th unknown) is held to this (1 sigma, a fraction): a
#: marker printed to the lab's tolerance; the rendered STag's is 0.05 %. Free, arm error on real views
#: can push it anywhere: 6 % on ViSP's recording, 18.6 mm off ViSP's mount.
SCALE_PRIOR = LAB_TOLERANCES["tag_scale"]
#: Every method, in the order tables list them.
METHODS = ("three_pose", "least_squares", *OPENCV_METHODS, *_ROBOT_WORLD, "refined")


# -- measuring ------------------------------------------------------------------------------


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
    return pose_from_corners(corners.mean(axis=0), marker.size_mm, intrinsics), corners


def plan_views(arm: Any, T_camera_marker: np.ndarray, n_poses: int, *, seed: int = 0) -> list[np.ndarray]:
    """``n_poses`` reachable flange poses that see the marker, planned from one sighting of it.

    The marker's place comes from the arm's pose now, the camera flange's drawing
    (:data:`~armstrong.sim.eye_in_hand.NOMINAL_T_EE_CAMERA`: what is known before calibrating)
    and ``T_camera_marker`` seen from here; the views vary tilt and roll around it.
    """
    from armstrong.sim.eye_in_hand import NOMINAL_T_EE_CAMERA, view_poses

    T_base_marker = transform_from_coords(arm.get_coords()) @ NOMINAL_T_EE_CAMERA @ np.asarray(T_camera_marker)
    model = getattr(getattr(arm, "model", None), "name", None)
    name = f"the myCobot {model}" if model else "the arm"
    return view_poses(
        n_poses, T_base_marker, seed=seed, T_ee_camera=NOMINAL_T_EE_CAMERA, plan=arm.plan_coords, arm_name=name
    )


def collect(arm: Any, grab: Any, intrinsics: Intrinsics, marker: Any, poses: list, *, frames: int = 5, speed: int = 50):
    """Visit each flange pose, average ``frames`` detections there: the :class:`Samples` of a session.

    Works the same on the real arm (``grab`` from ``process_frames``) and the simulator. A pose
    whose view misses the marker is skipped (the drawing's mount is not the true one).
    """
    from armstrong.sim.eye_in_hand import Samples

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
    nan = np.full((4, 4), np.nan)
    return Samples(T_base_ee, markers, corners, intrinsics, marker.size_mm, nan, nan, float("nan"))


def collect_samples(world: Any, n_poses: int = 10, *, frames: int = 5, speed: int = 50, seed: int = 0):
    """:func:`collect` on the simulated eye-in-hand world, with its truth filled in."""
    camera, rig = world.camera, world.rig
    intr = camera.intrinsics()
    grab = lambda: camera.render()[0]  # noqa: E731
    first, _ = measure_marker(grab, intr, rig.marker, frames)
    poses = plan_views(world.arm, first, n_poses, seed=seed)
    samples = collect(world.arm, grab, intr, rig.marker, poses, frames=frames, speed=speed)
    samples.T_ee_camera_true, samples.T_base_marker_true = rig.T_ee_camera.copy(), world.T_base_marker()
    return samples


# -- solving --------------------------------------------------------------------------------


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


# -- refinement and its bound ---------------------------------------------------------------


def _perturb(T: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """``T @ exp(delta)``: ``delta`` = (rotation vector rad, translation mm) in T's own frame."""
    return T @ make_transform(rotation_from_axis_angle(delta[:3]), delta[3:])


def _project_all(X: np.ndarray, M: np.ndarray, samples: Any) -> np.ndarray:
    """(n, 4, 2) predicted corners at every pose for mount X and marker M (pinhole)."""
    E = np.asarray(samples.T_base_ee)
    T_camera_marker = np.linalg.inv(E @ X) @ M  # (n, 4, 4)
    corners = marker_corners_mm(samples.marker_size_mm)
    p = np.einsum("nij,kj->nki", T_camera_marker[:, :3, :3], corners) + T_camera_marker[:, None, :3, 3]
    intr = samples.intrinsics
    return np.stack([intr.fx * p[..., 0] / p[..., 2] + intr.ppx, intr.fy * p[..., 1] / p[..., 2] + intr.ppy], -1)


def _residuals(params: np.ndarray, X0: np.ndarray, M0: np.ndarray, samples: Any, observed: np.ndarray) -> np.ndarray:
    predicted = _project_all(_perturb(X0, params[:6]), _perturb(M0, params[6:]), samples)
    return (predicted[:, None] - observed).ravel()


def _observed(samples: Any) -> np.ndarray:
    """(n_poses, k, 4, 2) corners; poses with unequal detection counts use their mean (one per pose)."""
    counts = {len(c) for c in samples.corners_px}
    if len(counts) == 1:
        return np.array(samples.corners_px)
    return np.array([np.mean(c, axis=0, keepdims=True) for c in samples.corners_px])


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
    observed = _observed(samples)
    best = None
    for X0 in starts:
        M0 = _mean_marker(samples, X0)
        fit = least_squares(_residuals, np.zeros(12), args=(X0, M0, samples, observed), method="lm", x_scale="jac")
        X = _perturb(X0, fit.x[:6])
        # With few poses a far mount can fit the corners a little better: a camera a flange
        # carries is never that far from it, so such minima rank after every plausible one.
        rank = (bool(np.linalg.norm(X[:3, 3]) > MAX_MOUNT_OFFSET_MM), fit.cost)
        if best is None or rank < best[0]:
            best = (rank, X, _perturb(M0, fit.x[6:]))
    if best is None:
        raise ArmstrongError("no solver gave a starting mount to refine: are the samples finite?")
    X, M = best[1], best[2]
    # The weighted fit: each pose's mean corners, whitened by the noise this fit shows, and the marker's
    # apparent scale estimated with the mount (rendered STag corners sit out along their diagonals by
    # 0.5-0.9e-3 of their distance from the centre, more in px the nearer the view: docs/simulator.md).
    W = _pose_whiteners(samples, X, M, _noise_model(samples, X, M))
    means = _pose_means(samples)
    D = _scale_directions(means[:, 0]) if apparent_scale else None
    args = (X, M, samples, means, W, D)
    if apparent_scale:
        fit = least_squares(
            lambda p: np.r_[_whitened(p, *args), p[12] / SCALE_PRIOR], np.zeros(13), method="lm", x_scale="jac"
        )
    else:
        fit = least_squares(_whitened, np.zeros(12), args=args, method="lm", x_scale="jac")
    return _perturb(X, fit.x[:6]), _perturb(M, fit.x[6:12])


def _scale_directions(corners: np.ndarray) -> np.ndarray:
    """(n, 8): how each pose's corners move (px) when the marker looks larger by a fraction: their offsets
    from its centre in the image (along each corner's diagonal, as far as it is from the centre)."""
    c = np.asarray(corners, dtype=float).reshape(-1, 4, 2)
    return (c - c.mean(axis=1, keepdims=True)).reshape(-1, 8)


def _pose_means(samples: Any) -> np.ndarray:
    """(n, 1, 4, 2): each pose's corners averaged over its frames."""
    return np.array([np.mean(c, axis=0, keepdims=True) for c in samples.corners_px])


@dataclass(frozen=True)
class _PoseNoise:
    """Per pose, its mean corners' variance along and across (n, 2, px^2); the arm's pose error (rad, mm)."""

    variance: np.ndarray
    arm_rad: float = 0.0
    arm_mm: float = 0.0
    split: CornerNoise | None = None


def _arm_jacobians(samples: Any, X: np.ndarray, M: np.ndarray) -> np.ndarray:
    """Per pose, d(its 8 predicted corners) / d(an error of the flange pose ``T_base_ee @ exp(delta)``), (n, 8, 6)."""
    E = np.asarray(samples.T_base_ee)
    out = []
    for j in range(6):
        step = np.zeros(6)
        step[j] = 1e-6 if j < 3 else 1e-4
        up, down = (_project_all(X, M, replace(samples, T_base_ee=E @ _perturb(np.eye(4), h))) for h in (step, -step))
        out.append((up - down).reshape(len(E), 8) / (2 * step[j]))
    return np.stack(out, axis=-1)


def _pose_covariances(samples: Any, X: np.ndarray, M: np.ndarray, noise: _PoseNoise) -> np.ndarray:
    """(n, 8, 8): each pose's mean corners' covariance: frame noise over ``k_i`` plus bias, and the arm's pose error."""
    C = corner_covariances(_pose_means(samples)[:, 0], noise.variance)
    if noise.arm_rad > 0 or noise.arm_mm > 0:
        P = _arm_jacobians(samples, X, M)
        C = C + noise.arm_rad**2 * P[..., :3] @ np.swapaxes(P[..., :3], 1, 2)
        C = C + noise.arm_mm**2 * P[..., 3:] @ np.swapaxes(P[..., 3:], 1, 2)
    return C


def _pose_whiteners(samples: Any, X: np.ndarray, M: np.ndarray, noise: _PoseNoise) -> np.ndarray:
    """(n, 8, 8): ``L_i`` with ``L_i^T L_i`` the inverse of pose ``i``'s :func:`_pose_covariances`."""
    return np.linalg.inv(np.linalg.cholesky(_pose_covariances(samples, X, M, noise)))


def _whitened(
    params: np.ndarray,
    X0: np.ndarray,
    M0: np.ndarray,
    samples: Any,
    means: np.ndarray,
    W: np.ndarray,
    directions: np.ndarray | None = None,
) -> np.ndarray:
    """Whitened residuals of the pose means; with ``directions`` (n, 8: :func:`_scale_directions`),
    ``params[12]`` scales every pose's predicted marker about its centre: its apparent scale (fraction)."""
    r = _residuals(params[:12], X0, M0, samples, means).reshape(-1, 8)
    if directions is not None:
        r = r + params[12] * directions
    return np.einsum("nij,nj->ni", W, r).ravel()


def _mean_marker(samples: Any, X: np.ndarray) -> np.ndarray:
    from armstrong.transforms import mean_transform

    return mean_transform([E @ X @ C for E, C in zip(samples.T_base_ee, samples.T_camera_marker, strict=True)])


def _noise_model(samples: Any, X: np.ndarray, M: np.ndarray) -> _PoseNoise:
    """The noise most likely given this fit's residuals on the pose means (its 13 unknowns discounted).

    The residuals are the weighted fit's: the marker's apparent scale (:func:`refine`'s 13th unknown)
    that best fits them is taken out first, as the fit takes it. Frame noise from each pose's frames
    about their mean (divided by the frames); per-pose bias along and across each corner's diagonal
    (never divided: every frame of a pose shares it); the arm's pose error, a rotation and a translation
    of the flange (isotropic), which moves a pose's corners together
    (:func:`~armstrong.calibration.noise.fit_pose_noise`).
    """
    means = _pose_means(samples)
    r = _residuals(np.zeros(12), X, M, samples, means).ravel()
    D = _scale_directions(means[:, 0]).ravel()
    r = (r - D * (D @ r) / (D @ D)).reshape(-1, 8)
    frame_var, counts = frame_noise(samples.corners_px)
    frame_share = np.nan_to_num(frame_var, nan=0.0)[None, :] / counts[:, None]
    P = _arm_jacobians(samples, X, M)
    variance, (arm_rad, arm_mm) = fit_pose_noise(-r, means[:, 0], frame_share, [P[..., :3], P[..., 3:]], 13)
    bias = np.sqrt(np.maximum(np.mean(variance - frame_share, axis=0), 0.0))
    split = CornerNoise(
        frame_px=(float(np.sqrt(frame_var[0])), float(np.sqrt(frame_var[1]))),
        bias_px=(float(bias[0]), float(bias[1])),
        frames=float(len(counts) / np.sum(1.0 / counts)),
    )
    return _PoseNoise(variance, float(arm_rad), float(arm_mm), split)


def corner_noise(samples: Any, T_ee_camera: np.ndarray, T_base_marker: np.ndarray) -> CornerNoise:
    """The corner noise at this fit, split into frame noise and per-pose bias (along, across), px.

    The arm's share of the residuals is told apart and left out (:func:`bounds` reports it).
    """
    return _noise_model(samples, T_ee_camera, T_base_marker).split


def corner_noise_px(samples: Any, T_ee_camera: np.ndarray, T_base_marker: np.ndarray) -> float:
    """One detection's corner noise as :func:`cramer_rao_bound` takes it (px, 1 sigma per coordinate).

    ``sqrt(frame^2 + k bias^2)``: over a pose's ``k`` frames it gives the pose's
    ``frame^2 / k + bias^2``, so ``samples.noise_px = corner_noise_px(...)`` then
    ``cramer_rao_bound(samples)`` is the least-squares covariance at the noise this fit shows
    (isotropic; :func:`bounds` has it per direction and its 95 % bounds).
    """
    noise = corner_noise(samples, T_ee_camera, T_base_marker)
    return float(np.sqrt(noise.frames) * noise.pose_px)


def _jacobian(samples: Any, X: np.ndarray, M: np.ndarray, W: np.ndarray, offset: bool = False) -> np.ndarray:
    """d(whitened pose-mean residuals) / d(12 unknowns, and the marker's apparent scale with ``offset``) at X, M."""
    zero = np.zeros((len(samples.T_base_ee), 1, 4, 2))
    J = []
    for j in range(12):
        step = np.zeros(12)
        step[j] = 1e-6
        J.append((_whitened(step, X, M, samples, zero, W) - _whitened(-step, X, M, samples, zero, W)) / 2e-6)
    if not offset:
        return np.column_stack(J)
    D = _scale_directions(_project_all(X, M, samples))
    J.append(np.einsum("nij,nj->ni", W, D).ravel())
    prior = np.zeros((1, 13))
    prior[0, 12] = 1.0 / SCALE_PRIOR  # :data:`SCALE_PRIOR`'s row, as the fit has it
    return np.vstack([np.column_stack(J), prior])


def _rms(covariance: np.ndarray) -> dict[str, float]:
    return {
        "rotation_deg": float(np.rad2deg(np.sqrt(np.trace(covariance[:3, :3])))),
        "translation_mm": float(np.sqrt(np.trace(covariance[3:6, 3:6]))),
    }


def cramer_rao_bound(samples: Any, noise_px: float | None = None, bias_px: float | None = None) -> dict[str, float]:
    """The Cramér-Rao bound of ``T_ee_camera`` from these poses for a *known* noise: RMS errors no estimator beats.

    The corners of a pose's ``k`` frames carry independent Gaussian noise ``noise_px`` each and
    a per-pose bias ``bias_px`` they share (1 sigma per coordinate; default the samples'), so the
    pose's mean corner errs by ``noise_px^2 / k + bias_px^2``. The Fisher information of the
    means about the 12 unknowns (``T_ee_camera`` and ``T_base_marker``) at the truth, inverted;
    the mount's block gives ``{"rotation_deg", "translation_mm"}`` (square roots of the traces).
    On a real session the noise is not known: :func:`bounds` gives the least-squares covariance.

    Examples
    --------
    >>> from armstrong.sim.eye_in_hand import synthetic_samples
    >>> bound = cramer_rao_bound(synthetic_samples(10, noise_px=0.5, seed=1))
    >>> bool(0 < bound["rotation_deg"] < 0.5), bool(0 < bound["translation_mm"] < 3)
    (True, True)
    """
    sigma = samples.noise_px if noise_px is None else float(noise_px)
    bias = getattr(samples, "bias_px", 0.0) if bias_px is None else float(bias_px)
    if not sigma > 0 and not bias > 0:
        raise ArmstrongError("the Cramér-Rao bound needs the corner noise (noise_px > 0 or bias_px > 0)")
    counts = np.array([len(c) for c in samples.corners_px], dtype=float)
    variance = np.repeat((sigma**2 / counts + bias**2)[:, None], 2, axis=1)
    X, M = samples.T_ee_camera_true, samples.T_base_marker_true
    J = _jacobian(samples, X, M, _pose_whiteners(samples, X, M, _PoseNoise(variance)))
    return _rms(np.linalg.inv(J.T @ J))


def bounds(
    samples: Any, T_ee_camera: np.ndarray, T_base_marker: np.ndarray, *, tolerances: dict[str, float] | None = None
) -> dict[str, Any]:
    """The fit's accuracy: the least-squares covariance at the noise the data show, plus the intrinsics' bias.

    The fit takes the camera's reported intrinsics as exact. A focal length or principal point
    off by its tolerance biases it (a principal point ``d`` px off turns the camera by ``d / f``,
    which no set of views tells from a turn of the mount), so the bounds add that bias for the
    lab's tolerances (:data:`~armstrong.calibration.tolerances.LAB_TOLERANCES` ``focal``, ``ppx``,
    ``ppy``: "consider" covariance) to the noise's least-squares covariance.

    Parameters
    ----------
    samples : Samples
    T_ee_camera, T_base_marker : numpy.ndarray, shape (4, 4)
        The fit (:func:`refine`), mm.
    tolerances : dict, optional
        The rig's own 1-sigma tolerances on ``focal`` (fraction), ``ppx``, ``ppy`` (px); default
        the lab's; zeros for a camera whose intrinsics are exact (the simulator's ideal rig).

    Returns
    -------
    dict
        ``covariance`` (13x13: ``T_ee_camera``'s rotation vector rad and translation
        mm, then ``T_base_marker``'s, then the marker's apparent scale, a fraction), ``rms``
        (``rotation_deg``, ``translation_mm``: its square roots of the traces), ``uncertainty``
        (bounds on the length of each error that hold together on 95 %: the joint_bounds of the
        covariance), ``frame_noise_rms`` (the same RMS for the frame noise alone, as if the poses
        had no bias: what more frames per pose could reach; NaN with one frame per pose),
        ``noise`` (:class:`~armstrong.calibration.noise.CornerNoise`), ``arm`` (the flange's
        pose error per axis the residuals show, 1 sigma: ``rotation_deg``, ``translation_mm``)
        and ``noise_rms`` (the noise's share of ``rms``, the intrinsics left out).

    Examples
    --------
    >>> from armstrong.sim.eye_in_hand import synthetic_samples
    >>> s = synthetic_samples(10, noise_px=0.3, bias_px=0.1, detections_per_pose=4, seed=1)
    >>> X, M = refine(s)
    >>> b = bounds(s, X, M)
    >>> bool(b["uncertainty"]["translation_mm"] > b["rms"]["translation_mm"] > b["frame_noise_rms"]["translation_mm"])
    True
    """
    X, M = T_ee_camera, T_base_marker
    noise = _noise_model(samples, X, M)
    W = _pose_whiteners(samples, X, M, noise)
    J = _jacobian(samples, X, M, W, offset=True)  # :func:`refine` estimates the marker's apparent scale too
    least_squares = np.linalg.inv(J.T @ J)
    tolerance = np.array([(LAB_TOLERANCES | (tolerances or {}))[name] for name in INTRINSICS])
    # d(predicted corners) / d(focal fraction, ppx, ppy): (u - ppx, v - ppy), (1, 0), (0, 1)
    uv = _project_all(X, M, samples).reshape(len(W), 4, 2) - [samples.intrinsics.ppx, samples.intrinsics.ppy]
    J_n = np.stack([uv, np.broadcast_to([1.0, 0.0], uv.shape), np.broadcast_to([0.0, 1.0], uv.shape)], -1)
    J_n = np.einsum("nij,njk->nik", W, J_n.reshape(len(W), 8, 3)).reshape(-1, 3)
    J_n = np.vstack([J_n, np.zeros((1, 3))])  # the scale prior's row does not depend on the intrinsics
    sensitivity = -least_squares @ J.T @ J_n
    covariance = least_squares + sensitivity @ np.diag(tolerance**2) @ sensitivity.T
    split = noise.split
    if np.all(np.isfinite(split.frame_px)):
        counts = np.array([len(c) for c in samples.corners_px], dtype=float)
        frame_only = _PoseNoise(np.square(split.frame_px)[None, :] / counts[:, None])
        J_f = _jacobian(samples, X, M, _pose_whiteners(samples, X, M, frame_only), offset=True)
        frame_rms = _rms(np.linalg.inv(J_f.T @ J_f))
    else:
        frame_rms = {"rotation_deg": float("nan"), "translation_mm": float("nan")}
    return {
        "covariance": covariance,
        "rms": _rms(covariance),
        "noise_rms": _rms(least_squares),
        "uncertainty": joint_bounds(covariance),  # both at once on 95 %
        "frame_noise_rms": frame_rms,
        "noise": split,
        "arm": {"rotation_deg": float(np.rad2deg(noise.arm_rad)), "translation_mm": noise.arm_mm},
    }
