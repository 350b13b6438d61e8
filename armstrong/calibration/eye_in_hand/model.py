"""The eye-in-hand measurement model the refinement and the bounds share: predicted corners and their noise.

A pose's predicted corners are the marker's, seen from ``T_base_ee @ T_ee_camera`` (pinhole, mm and
pixels); the residuals are the observed corners' differences from them. The noise model fitted to a
fit's residuals (:func:`noise_model`) has three parts: frame noise (the scatter of each pose's frames
about their mean, divided by the frames), a per-pose bias along and across each corner's diagonal
(shared by every frame of the pose: never divided) and the flange's pose error
(:func:`~armstrong.calibration.noise.fit_pose_noise`). Its names are the package's own: the public
calls are :func:`corner_noise` and :func:`corner_noise_px`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from armstrong.calibration.noise import CornerNoise, corner_covariances, fit_pose_noise, frame_noise
from armstrong.calibration.tolerances import LAB_TOLERANCES
from armstrong.markers.pose import marker_corners_mm
from armstrong.transforms import make_transform, mean_transform, rotation_from_axis_angle

__all__ = ["SCALE_PRIOR", "corner_noise", "corner_noise_px"]

#: The marker's apparent scale (the refinement's 13th unknown) is held to this (1 sigma, a fraction): a
#: marker printed to the lab's tolerance; the rendered STag's is 0.05 %. Free, arm error on real views
#: can push it anywhere: 6 % on ViSP's recording, 18.6 mm off ViSP's mount.
SCALE_PRIOR = LAB_TOLERANCES["tag_scale"]


def perturb(T: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """``T @ exp(delta)``: ``delta`` = (rotation vector rad, translation mm) in T's own frame."""
    return T @ make_transform(rotation_from_axis_angle(delta[:3]), delta[3:])


def project_all(X: np.ndarray, M: np.ndarray, samples: Any) -> np.ndarray:
    """(n, 4, 2) predicted corners at every pose for mount X and marker M (pinhole)."""
    E = np.asarray(samples.T_base_ee)
    T_camera_marker = np.linalg.inv(E @ X) @ M  # (n, 4, 4)
    corners = marker_corners_mm(samples.marker_size_mm)
    p = np.einsum("nij,kj->nki", T_camera_marker[:, :3, :3], corners) + T_camera_marker[:, None, :3, 3]
    intr = samples.intrinsics
    return np.stack([intr.fx * p[..., 0] / p[..., 2] + intr.ppx, intr.fy * p[..., 1] / p[..., 2] + intr.ppy], -1)


def residuals(params: np.ndarray, X0: np.ndarray, M0: np.ndarray, samples: Any, observed: np.ndarray) -> np.ndarray:
    """Predicted minus ``observed`` corners (flat, px) at ``X0``, ``M0`` perturbed by ``params`` (12)."""
    predicted = project_all(perturb(X0, params[:6]), perturb(M0, params[6:]), samples)
    return (predicted[:, None] - observed).ravel()


def observed_corners(samples: Any) -> np.ndarray:
    """(n_poses, k, 4, 2) corners; poses with unequal detection counts use their mean (one per pose)."""
    counts = {len(c) for c in samples.corners_px}
    if len(counts) == 1:
        return np.array(samples.corners_px)
    return np.array([np.mean(c, axis=0, keepdims=True) for c in samples.corners_px])


def scale_directions(corners: np.ndarray) -> np.ndarray:
    """(n, 8): how each pose's corners move (px) when the marker looks larger by a fraction: their offsets
    from its centre in the image (along each corner's diagonal, as far as it is from the centre)."""
    c = np.asarray(corners, dtype=float).reshape(-1, 4, 2)
    return (c - c.mean(axis=1, keepdims=True)).reshape(-1, 8)


def pose_means(samples: Any) -> np.ndarray:
    """(n, 1, 4, 2): each pose's corners averaged over its frames."""
    return np.array([np.mean(c, axis=0, keepdims=True) for c in samples.corners_px])


@dataclass(frozen=True)
class PoseNoise:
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
        up, down = (project_all(X, M, replace(samples, T_base_ee=E @ perturb(np.eye(4), h))) for h in (step, -step))
        out.append((up - down).reshape(len(E), 8) / (2 * step[j]))
    return np.stack(out, axis=-1)


def _pose_covariances(samples: Any, X: np.ndarray, M: np.ndarray, noise: PoseNoise) -> np.ndarray:
    """(n, 8, 8): each pose's mean corners' covariance: frame noise over ``k_i`` plus bias, and the arm's pose error."""
    C = corner_covariances(pose_means(samples)[:, 0], noise.variance)
    if noise.arm_rad > 0 or noise.arm_mm > 0:
        P = _arm_jacobians(samples, X, M)
        C = C + noise.arm_rad**2 * P[..., :3] @ np.swapaxes(P[..., :3], 1, 2)
        C = C + noise.arm_mm**2 * P[..., 3:] @ np.swapaxes(P[..., 3:], 1, 2)
    return C


def pose_whiteners(samples: Any, X: np.ndarray, M: np.ndarray, noise: PoseNoise) -> np.ndarray:
    """(n, 8, 8): ``L_i`` with ``L_i^T L_i`` the inverse of pose ``i``'s :func:`_pose_covariances`."""
    return np.linalg.inv(np.linalg.cholesky(_pose_covariances(samples, X, M, noise)))


def whitened(
    params: np.ndarray,
    X0: np.ndarray,
    M0: np.ndarray,
    samples: Any,
    means: np.ndarray,
    W: np.ndarray,
    directions: np.ndarray | None = None,
) -> np.ndarray:
    """Whitened residuals of the pose means; with ``directions`` (n, 8: :func:`scale_directions`),
    ``params[12]`` scales every pose's predicted marker about its centre: its apparent scale (fraction)."""
    r = residuals(params[:12], X0, M0, samples, means).reshape(-1, 8)
    if directions is not None:
        r = r + params[12] * directions
    return np.einsum("nij,nj->ni", W, r).ravel()


def mean_marker(samples: Any, X: np.ndarray) -> np.ndarray:
    """``T_base_marker`` as mount ``X`` puts it, averaged over the views."""
    return mean_transform([E @ X @ C for E, C in zip(samples.T_base_ee, samples.T_camera_marker, strict=True)])


def noise_model(samples: Any, X: np.ndarray, M: np.ndarray) -> PoseNoise:
    """The noise most likely given this fit's residuals on the pose means (its 13 unknowns discounted).

    The residuals are the weighted fit's: the marker's apparent scale (:func:`refine`'s 13th unknown)
    that best fits them is taken out first, as the fit takes it. Frame noise from each pose's frames
    about their mean (divided by the frames); per-pose bias along and across each corner's diagonal
    (never divided: every frame of a pose shares it); the arm's pose error, a rotation and a translation
    of the flange (isotropic), which moves a pose's corners together
    (:func:`~armstrong.calibration.noise.fit_pose_noise`).
    """
    means = pose_means(samples)
    r = residuals(np.zeros(12), X, M, samples, means).ravel()
    D = scale_directions(means[:, 0]).ravel()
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
    return PoseNoise(variance, float(arm_rad), float(arm_mm), split)


def corner_noise(samples: Any, T_ee_camera: np.ndarray, T_base_marker: np.ndarray) -> CornerNoise:
    """The corner noise at this fit, split into frame noise and per-pose bias (along, across), px.

    The arm's share of the residuals is told apart and left out (:func:`bounds` reports it).
    """
    return noise_model(samples, T_ee_camera, T_base_marker).split


def corner_noise_px(samples: Any, T_ee_camera: np.ndarray, T_base_marker: np.ndarray) -> float:
    """One detection's corner noise as :func:`cramer_rao_bound` takes it (px, 1 sigma per coordinate).

    ``sqrt(frame^2 + k bias^2)``: over a pose's ``k`` frames it gives the pose's
    ``frame^2 / k + bias^2``, so ``cramer_rao_bound(samples, corner_noise_px(...), 0.0)`` at the fit
    is the least-squares covariance at the noise this fit shows (isotropic;
    :func:`~armstrong.calibration.eye_in_hand.bounds.bounds` has it per direction and its 95 % bounds).
    """
    noise = corner_noise(samples, T_ee_camera, T_base_marker)
    return float(np.sqrt(noise.frames) * noise.pose_px)
