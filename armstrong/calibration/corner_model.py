"""The corner model the refinement and the diagnostic fit share: predicted pixels, their noise, the weights.

Each sample puts the tag's four corners in the base frame through the arm's pose and the mount
(``get_gripper_to_tag``); a camera pose projects them with the colour intrinsics. :class:`CornerModel`
predicts them, optionally with :data:`~armstrong.calibration.tolerances.NUISANCE` off their
nominal values (the diagnostic fit, :mod:`armstrong.calibration.diagnosis`); :func:`sample_covariance`
is each sample's noise (corner noise plus the arm's pose error) and :func:`weights` whitens by it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from armstrong.calibration.noise import corner_covariances
from armstrong.calibration.samples import Sample, sample_T_base_ee, tag_corners_mm
from armstrong.camera import Intrinsics, project_points
from armstrong.exercises import Exercises, load
from armstrong.robots.magician import absolute_error
from armstrong.transforms import as_transform, invert, make_transform, rot_x, rot_z, rotation_from_axis_angle

#: The Magician's stop error per axis (its 0.2 mm repeatability, ISO 9283), mm: the weights' first
#: guess, and the arm's term when the corner noise is given; otherwise it is fitted to the residuals.
ARM_SIGMA_MM = 0.055


def exercises_or_default(ex: Exercises | None) -> Exercises:
    """``ex``, or the exercises the kit uses now (:func:`armstrong.exercises.load`)."""
    return ex if ex is not None else load()


class CornerModel:
    """Predicted corner pixels as a function of the camera pose and (optionally) the nuisance parameters."""

    def __init__(
        self,
        samples: Sequence[Sample],
        T0: np.ndarray,
        intrinsics: Intrinsics,
        tag_size_mm: float,
        ex: Exercises | None,
    ) -> None:
        ex = exercises_or_default(ex)
        self.T0, self.intr = T0, intrinsics
        self.T_base_ee = [sample_T_base_ee(s, ex) for s in samples]
        self.joints = [np.asarray(s.pose.joints, dtype=float) for s in samples]
        self.T_ee_tag = as_transform(ex.get_gripper_to_tag(), "get_gripper_to_tag()")
        self.corners = tag_corners_mm(tag_size_mm)
        self.observed = np.concatenate([s.corners_px for s in samples])
        self.depth = np.array([s.tag_depth_mm for s in samples], dtype=float)
        self.n = len(samples)

    def corner_residuals(self, pose: np.ndarray, nuisance: np.ndarray | None = None) -> np.ndarray:
        """Predicted minus detected corners, (N, 8) px."""
        return (self.pixels(pose, nuisance) - self.observed).reshape(self.n, 8)

    def tag_z(self, pose: np.ndarray, nuisance: np.ndarray | None = None) -> np.ndarray:
        """Each tag centre's z in the camera frame (mm): what the depth image measures."""
        T_camera_base = invert(self.camera_pose(pose))
        centres = self.p_base(nuisance).reshape(self.n, 4, 3).mean(axis=1)
        return centres @ T_camera_base[2, :3] + T_camera_base[2, 3]

    def camera_pose(self, pose: np.ndarray) -> np.ndarray:
        return make_transform(self.T0[:3, :3] @ rotation_from_axis_angle(pose[:3]), self.T0[:3, 3] + pose[3:])

    def p_base(self, nuisance: np.ndarray | None = None) -> np.ndarray:
        """Every corner in the base frame (N*4, 3)."""
        if nuisance is None:
            corners_ee = self.T_ee_tag[:3, :3] @ self.corners.T + self.T_ee_tag[:3, 3:4]
            return np.concatenate([(T[:3, :3] @ corners_ee + T[:3, 3:4]).T for T in self.T_base_ee])
        _, _, _, scale, mx, my, mz, tilt, j2, j3, r_off, links = nuisance[:12]  # k1 acts in pixels()
        R_tag = self.T_ee_tag[:3, :3] @ rot_x(tilt, deg=True)
        corners_ee = R_tag @ (self.corners.T * (1.0 + scale)) + (self.T_ee_tag[:3, 3] + [mx, my, mz])[:, None]
        out = []
        for T, joints in zip(self.T_base_ee, self.joints, strict=True):
            delta = absolute_error(joints, (j2, j3), r_off, links)
            R = T[:3, :3] @ rot_z(delta[3], deg=True)
            out.append((R @ corners_ee + (T[:3, 3] + delta[:3])[:, None]).T)
        return np.concatenate(out)

    def pixels(self, pose: np.ndarray, nuisance: np.ndarray | None = None) -> np.ndarray:
        T_camera_base = invert(self.camera_pose(pose))
        p_camera = self.p_base(nuisance) @ T_camera_base[:3, :3].T + T_camera_base[:3, 3]
        intr = self.intr
        if nuisance is None:
            return project_points(intr, p_camera)
        f, dx, dy, k1 = 1.0 + nuisance[0], nuisance[1], nuisance[2], nuisance[12]
        # the detector undistorts with the reported lens: what is left is radial, k1 to first order
        xy = p_camera[:, :2] / p_camera[:, 2:3]
        xy = xy * (1.0 + k1 * np.sum(xy**2, axis=1, keepdims=True))
        return np.column_stack([intr.fx * f * xy[:, 0] + intr.ppx + dx, intr.fy * f * xy[:, 1] + intr.ppy + dy])

    def shift_jacobians(self, pose: np.ndarray) -> np.ndarray:
        """Per sample, d(its 8 corner pixels)/d(a shift of the whole tag in the base frame), (N, 8, 3)."""
        base = self.pixels(pose).reshape(self.n, 8)
        T_camera_base = invert(self.camera_pose(pose))
        out = np.empty((self.n, 8, 3))
        p = self.p_base()
        for axis in range(3):
            shifted = p.copy()
            shifted[:, axis] += 1e-3
            uv = project_points(self.intr, shifted @ T_camera_base[:3, :3].T + T_camera_base[:3, 3])
            out[:, :, axis] = (uv.reshape(self.n, 8) - base) / 1e-3
        return out


def sample_covariance(
    shift_jacobians: np.ndarray,
    corner_sigma_px: float | ArrayLike,
    arm_sigma_mm: float = ARM_SIGMA_MM,
    corners_px: ArrayLike | None = None,
) -> np.ndarray:
    """Each sample's covariance of its 8 corner coordinates: corner noise plus the arm's pose error.

    ``Sigma_i = C_i + s_arm^2 P_i P_i^T``, where ``P_i`` (8x3) maps a shift of the tag to its
    corners' pixels: the arm's error moves all four corners together, the corner noise each alone.
    ``C_i`` is ``s_c^2 I`` for one ``corner_sigma_px``; with ``(along, across)`` sigmas (one pair,
    or one per sample, shape (N, 2)) and ``corners_px`` (N, 4, 2) each corner's 2x2 block is
    ``along^2 d d^T + across^2 (I - d d^T)``, ``d`` its diagonal (:mod:`armstrong.calibration.noise`).

    Examples
    --------
    >>> cov = sample_covariance(np.zeros((2, 8, 3)), 0.3)
    >>> cov.shape, float(cov[0, 0, 0])
    ((2, 8, 8), 0.09)
    >>> square = [[[0, 0], [2, 0], [2, 2], [0, 2]]]
    >>> sample_covariance(np.zeros((1, 8, 3)), (0.2, 0.1), corners_px=square)[0, :2, :2].round(3)
    array([[0.025, 0.015],
           [0.015, 0.025]])
    """
    P = np.asarray(shift_jacobians, dtype=float)
    arm = arm_sigma_mm**2 * P @ np.transpose(P, (0, 2, 1))
    sigma = np.asarray(corner_sigma_px, dtype=float)
    if sigma.ndim == 0:
        return sigma**2 * np.eye(8) + arm
    return corner_covariances(np.asarray(corners_px, dtype=float).reshape(len(P), 4, 2), np.square(sigma)) + arm


@dataclass(frozen=True)
class SampleNoise:
    """What the weights hold: per sample, its corners' variance along and across (N, 2, px^2); the arm's sigma (mm)."""

    variance: np.ndarray
    arm_mm: float

    @classmethod
    def isotropic(cls, n: int, sigma_px: float) -> SampleNoise:
        return cls(np.full((n, 2), float(sigma_px) ** 2), ARM_SIGMA_MM)

    def covariance(self, model: CornerModel, pose: np.ndarray) -> np.ndarray:
        return sample_covariance(model.shift_jacobians(pose), np.sqrt(self.variance), self.arm_mm, model.observed)


def _noise(model: CornerModel, noise: float | SampleNoise) -> SampleNoise:
    return noise if isinstance(noise, SampleNoise) else SampleNoise.isotropic(model.n, noise)


def weights(model: CornerModel, pose: np.ndarray, noise: float | SampleNoise) -> np.ndarray:
    """Per sample, ``L_i`` with ``L_i^T L_i = Sigma_i^-1`` (N, 8, 8); a float is an isotropic corner sigma (px)."""
    return whiteners(_noise(model, noise).covariance(model, pose))


def whiteners(covariance: np.ndarray) -> np.ndarray:
    """Per sample, ``L_i`` with ``L_i^T L_i`` the inverse of its covariance (N, 8, 8): ``inv(cholesky(C_i))``.

    Examples
    --------
    >>> whiteners(np.full((1, 8, 8), 0.0) + 4.0 * np.eye(8))[0, 0, 0]
    np.float64(0.5)
    """
    return np.linalg.inv(np.linalg.cholesky(covariance))


def numerical_jacobian(function: Callable[[np.ndarray], np.ndarray], x: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """``d function / d x`` at ``x`` by central differences, one column per step of ``steps``.

    Examples
    --------
    >>> numerical_jacobian(lambda v: np.array([v[0] * v[1]]), np.array([2.0, 3.0]), np.array([1e-6, 1e-6])).round(6)
    array([[3., 2.]])
    """
    columns = []
    for i, h in enumerate(steps):
        up, down = x.copy(), x.copy()
        up[i] += h
        down[i] -= h
        columns.append((function(up) - function(down)) / (2 * h))
    return np.column_stack(columns)


#: The steps of :func:`numerical_jacobian` for the pose (rotation vector rad, translation mm) ...
POSE_STEPS = np.array([1e-5] * 3 + [1e-3] * 3)
#: ... and for each of :data:`~armstrong.calibration.tolerances.NUISANCE`, in its units.
NUISANCE_STEPS = np.array([1e-5, 1e-3, 1e-3, 1e-5, 1e-3, 1e-3, 1e-3, 1e-3, 1e-4, 1e-4, 1e-4, 1e-6, 1e-5, 1e-5])
