"""Corner noise as a detector gives it: per-frame noise, per-pose bias, a corner's coordinates correlated.

Detect the same still marker in several frames and its corners scatter from frame to frame
(sensor noise: the **frame noise**). Their mean is still off the truth by an error that every
frame of that pose shares (the renderer's or the lens's sampling of that view, the detector's
edge model: the **per-pose bias**). Averaging ``k`` frames divides the first by ``k``, never the
second, so a pose's averaged corner errs by ``frame^2 / k + bias^2`` per coordinate: the weights
and bounds of both calibrations use that, not ``frame^2 / k`` (which counted the frames of a
pose as independent samples of its bias).

A corner's error is not the same along the bisector of its angle (the diagonal from the
marker's centre through the corner) and across it: the two edges that make it shift it in
different ways (on the simulator's rendered tags the per-pose bias is larger across,
``docs/simulator.md``). So each corner's 2x2 covariance is ``along^2 d d^T + across^2 (I - d d^T)``
with ``d`` that diagonal's direction: its image coordinates are correlated, ``|rho| =
|along^2 - across^2| / (along^2 + across^2)`` for a diagonal at 45 degrees.

:func:`split_corner_noise` estimates both parts, along and across, from the repeated frames
of each pose and the residuals a fit leaves on the poses' mean corners (the fit's own
parameters discounted from the residuals' degrees of freedom).

Examples
--------
>>> noise = CornerNoise(frame_px=(0.2, 0.1), bias_px=(0.1, 0.1), frames=4)
>>> round(noise.pose_px, 3)
0.127
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "CornerNoise",
    "split_corner_noise",
    "frame_noise",
    "corner_directions",
    "corner_whiteners",
    "corner_covariances",
    "fit_pose_noise",
    "norm_quantile",
    "joint_bounds",
    "JOINT_LEVEL",
]

#: No corner is found better than this (px, 1 sigma): keeps the weights finite on exact data.
MIN_SIGMA_PX = 1e-3
#: Each of the two 95 % bounds (rotation, translation) is at most this quantile, so both hold at
#: once on at least 95 % (Bonferroni: 2.5 % outside each at most); :func:`joint_bounds` finds the
#: level between 95 % and this one at which both hold at once on 95 %, given their correlation.
JOINT_LEVEL = 0.975
#: 95 % quantiles of the norm of a 3D normal error are found by sampling with this many draws.
_QUANTILE_DRAWS = 20000


def norm_quantile(covariance: ArrayLike, level: float = 0.95) -> float:
    """The ``level`` quantile of ``|e|`` for ``e ~ N(0, covariance)`` (3x3), by sampling (fixed seed).

    Examples
    --------
    >>> round(norm_quantile(np.eye(3)), 1)   # chi with 3 degrees of freedom: 2.80
    2.8
    """
    values = np.clip(np.linalg.eigvalsh(np.asarray(covariance, dtype=float)), 0.0, None)
    draws = np.random.default_rng(95).standard_normal((_QUANTILE_DRAWS, 3)) * np.sqrt(values)
    return float(np.quantile(np.linalg.norm(draws, axis=1), level))


def joint_bounds(covariance: ArrayLike, level: float = 0.95) -> dict[str, float]:
    """Bounds on ``|rotation error|`` (deg) and ``|translation error|`` (mm) that hold *together* with ``level``.

    ``covariance`` is 6x6 or larger, of (rotation vector rad, translation mm) first. Each bound is
    the same quantile of its own error's length, the one at which both hold at once on ``level`` of
    draws from ``N(0, covariance)`` (fixed seed): ``level`` itself for fully correlated errors, up to
    :data:`JOINT_LEVEL` (Bonferroni) for independent ones.

    Examples
    --------
    >>> b = joint_bounds(np.diag([1e-6] * 3 + [1.0] * 3))
    >>> round(b["rotation_deg"], 2), round(b["translation_mm"], 1)
    (0.17, 3.1)
    """
    C = np.asarray(covariance, dtype=float)[:6, :6]
    values, vectors = np.linalg.eigh(0.5 * (C + C.T))
    draws = np.random.default_rng(95).standard_normal((_QUANTILE_DRAWS, 6)) * np.sqrt(np.clip(values, 0.0, None))
    e = draws @ vectors.T
    r, t = np.linalg.norm(e[:, :3], axis=1), np.linalg.norm(e[:, 3:], axis=1)
    low, high = level, 1.0 - (1.0 - level) / 2.0
    for _ in range(30):  # the joint coverage grows with the marginal level: bisect it
        middle = 0.5 * (low + high)
        inside = np.mean((r <= np.quantile(r, middle)) & (t <= np.quantile(t, middle)))
        low, high = (middle, high) if inside < level else (low, middle)
    return {"rotation_deg": float(np.degrees(np.quantile(r, high))), "translation_mm": float(np.quantile(t, high))}


@dataclass(frozen=True)
class CornerNoise:
    """One session's corner noise, split (px, 1 sigma per image coordinate).

    Attributes
    ----------
    frame_px : (float, float)
        The frame-to-frame noise along and across each corner's diagonal; NaN where every pose
        has one frame (it cannot be told from the bias then, which holds both).
    bias_px : (float, float)
        The per-pose bias along and across the diagonal.
    frames : float
        Frames averaged per pose (the harmonic mean over poses).
    """

    frame_px: tuple[float, float]
    bias_px: tuple[float, float]
    frames: float = 1.0

    def pose_variance(self) -> np.ndarray:
        """Along and across variances of a pose's averaged corner (px^2): ``frame^2 / k + bias^2``."""
        frame = np.nan_to_num(np.square(self.frame_px), nan=0.0) / self.frames
        return np.maximum(frame + np.square(self.bias_px), MIN_SIGMA_PX**2)

    @property
    def pose_px(self) -> float:
        """RMS over both directions of a pose's averaged corner error (px, 1 sigma per coordinate)."""
        return float(np.sqrt(np.mean(self.pose_variance())))

    @property
    def correlation(self) -> float:
        """``|rho|`` of a corner's two image coordinates when its diagonal is at 45 degrees."""
        along, across = self.pose_variance()
        return float(abs(along - across) / (along + across))

    def as_dict(self) -> dict[str, float]:
        """JSON-ready: ``frame_px``, ``bias_px`` (RMS over directions), ``pose_px``, ``correlation``, ``frames``."""
        return {
            "frame_px": float(np.sqrt(np.mean(np.square(self.frame_px)))),
            "bias_px": float(np.sqrt(np.mean(np.square(self.bias_px)))),
            "pose_px": self.pose_px,
            "correlation": self.correlation,
            "frames": float(self.frames),
        }


def corner_directions(corners_px: ArrayLike) -> np.ndarray:
    """Each corner's diagonal: the unit vector from the marker's centre to it, (n, 4, 2).

    Examples
    --------
    >>> corner_directions([[[0, 0], [2, 0], [2, 2], [0, 2]]])[0, 0].round(3)
    array([-0.707, -0.707])
    """
    c = np.asarray(corners_px, dtype=float).reshape(-1, 4, 2)
    d = c - c.mean(axis=1, keepdims=True)
    return d / np.maximum(np.linalg.norm(d, axis=2, keepdims=True), 1e-12)


def _along_across(vectors: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Components of (..., 4, 2) vectors along and across (..., 4, 2) unit directions."""
    along = np.sum(vectors * directions, axis=-1)
    across = vectors[..., 1] * directions[..., 0] - vectors[..., 0] * directions[..., 1]
    return along, across


def corner_whiteners(corners_px: ArrayLike, variance_along_across: ArrayLike) -> np.ndarray:
    """Per corner, ``W`` with ``W^T W`` the inverse of its 2x2 covariance, (n, 4, 2, 2).

    ``W``'s rows are the diagonal and its normal, each over its standard deviation.

    Examples
    --------
    >>> W = corner_whiteners([[[0, 0], [2, 0], [2, 2], [0, 2]]], [4.0, 1.0])
    >>> W.shape, round(float(np.linalg.norm(W[0, 0] @ [-0.7071, -0.7071])), 3)
    ((1, 4, 2, 2), 0.5)
    """
    d = corner_directions(corners_px)
    sigma_along, sigma_across = np.sqrt(np.asarray(variance_along_across, dtype=float))
    normal = np.stack([-d[..., 1], d[..., 0]], axis=-1)
    return np.stack([d / sigma_along, normal / sigma_across], axis=-2)


def frame_noise(frames_per_pose: Sequence[ArrayLike]) -> tuple[np.ndarray, np.ndarray]:
    """The frame-to-frame variance along and across each corner's diagonal (px^2), and the frames per pose.

    Each pose's frames about their own mean, pooled (a pose of ``k`` frames gives ``k - 1``
    degrees of freedom per corner and direction); NaN where every pose has one frame.

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> square = np.array([[0, 0], [40, 0], [40, 40], [0, 40]], float)
    >>> variance, counts = frame_noise([square + rng.normal(scale=0.1, size=(6, 4, 2)) for _ in range(50)])
    >>> np.sqrt(variance).round(1), counts[:2]
    (array([0.1, 0.1]), array([6., 6.]))
    """
    frames = [np.asarray(f, dtype=float).reshape(-1, 4, 2) for f in frames_per_pose]
    counts = np.array([len(f) for f in frames], dtype=float)
    dof = float(np.sum(counts - 1.0)) * 4.0
    if dof <= 0:
        return np.array([np.nan, np.nan]), counts
    sums = np.zeros(2)
    for f in frames:
        along, across = _along_across(f - f.mean(axis=0), corner_directions(f.mean(axis=0)[None])[0])
        sums += [np.sum(along**2), np.sum(across**2)]
    return sums / dof, counts


def split_corner_noise(frames_per_pose: Sequence[ArrayLike], residuals_px: ArrayLike, n_parameters: int) -> CornerNoise:
    """Frame noise from the repeated frames of each pose; per-pose bias from what a fit leaves on their means.

    Parameters
    ----------
    frames_per_pose : sequence of array_like, each (k_i, 4, 2)
        Every detection's corners at each pose (px); one frame per pose is allowed.
    residuals_px : array_like, shape (n, 4, 2)
        Each pose's mean corners minus what the fit predicts (px).
    n_parameters : int
        The fit's unknowns (their share of the residuals' spread is discounted).

    Returns
    -------
    CornerNoise

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> square = np.array([[0, 0], [40, 0], [40, 40], [0, 40]], float)
    >>> bias = rng.normal(scale=0.2, size=(400, 4, 2))
    >>> frames = [square + b + rng.normal(scale=0.1, size=(5, 4, 2)) for b in bias]
    >>> means = np.array([f.mean(axis=0) for f in frames])
    >>> noise = split_corner_noise(frames, means - square, 0)
    >>> [round(v, 1) for v in (*noise.frame_px, *noise.bias_px)]
    [0.1, 0.1, 0.2, 0.2]
    """
    frame_var, counts = frame_noise(frames_per_pose)
    r = np.asarray(residuals_px, dtype=float).reshape(-1, 4, 2)
    means = np.array([np.asarray(f, dtype=float).reshape(-1, 4, 2).mean(axis=0) for f in frames_per_pose])
    along, across = _along_across(r, corner_directions(means))
    m = r.size
    inflate = m / max(m - n_parameters, 1)
    total = np.array([np.mean(along**2), np.mean(across**2)]) * inflate
    k = float(len(counts) / np.sum(1.0 / counts))
    # the mean of k_i frames carries frame^2 / k_i of the frame noise; the rest is the pose's bias
    share = np.nan_to_num(frame_var, nan=0.0) * float(np.mean(1.0 / counts))
    bias_var = np.maximum(total - share, 0.0)
    return CornerNoise(
        frame_px=(float(np.sqrt(frame_var[0])), float(np.sqrt(frame_var[1]))),
        bias_px=(float(np.sqrt(bias_var[0])), float(np.sqrt(bias_var[1]))),
        frames=k,
    )


def corner_covariances(corners_px: ArrayLike, variance_along_across: ArrayLike) -> np.ndarray:
    """Each pose's covariance of its 8 corner coordinates (u0, v0, ..., u3, v3): (n, 8, 8), px^2.

    Block-diagonal: corner ``c``'s block is ``along^2 d d^T + across^2 (I - d d^T)``, ``d`` its
    diagonal; ``variance_along_across`` is one ``(along^2, across^2)`` pair or one per pose (n, 2).

    Examples
    --------
    >>> C = corner_covariances([[[0, 0], [2, 0], [2, 2], [0, 2]]], [0.04, 0.01])
    >>> C.shape, C[0, :2, :2].round(3).tolist()
    ((1, 8, 8), [[0.025, 0.015], [0.015, 0.025]])
    """
    d = corner_directions(corners_px)
    n = len(d)
    variance = np.broadcast_to(np.asarray(variance_along_across, dtype=float).reshape(-1, 2), (n, 2))
    outer = np.einsum("nci,ncj->ncij", d, d)
    blocks = variance[:, 0, None, None, None] * outer + variance[:, 1, None, None, None] * (np.eye(2) - outer)
    C = np.zeros((n, 8, 8))
    for c in range(4):
        C[:, 2 * c : 2 * c + 2, 2 * c : 2 * c + 2] = blocks[:, c]
    return C


def fit_pose_noise(
    residuals_px: ArrayLike,
    corners_px: ArrayLike,
    frame_variance: ArrayLike,
    pose_jacobians: Sequence[np.ndarray] = (),
    n_parameters: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """The per-pose corner bias and pose-error sigmas most likely given a fit's residuals (Gaussian).

    Each pose's 8 residuals have covariance ``corner_covariances(frame + bias) + sum_j s_j^2 P_j P_j^T``:
    the frame noise each pose's mean holds (known, ``frame_variance`` (n, 2)), the per-pose bias
    along and across (fitted, the same for every pose), and per group ``j`` of ``pose_jacobians``
    ((n, 8, q) each: how the corners move under an error of the arm's pose, in mm or rad) an
    isotropic error ``s_j`` (fitted). The residuals are scaled by ``sqrt(m / (m - n_parameters))``
    for what the fit took from them.

    Parameters
    ----------
    residuals_px : array_like, shape (n, 8)
    corners_px : array_like, shape (n, 4, 2)
        Each pose's mean corners (their diagonals orient the bias).
    frame_variance : array_like, shape (n, 2)
        Each pose mean's frame noise, along and across (px^2; 0 where unknown).
    pose_jacobians : sequence of numpy.ndarray, each (n, 8, q)
    n_parameters : float
        The fit's unknowns (or the degrees of freedom it used).

    Returns
    -------
    variance : numpy.ndarray, shape (n, 2)
        Each pose's corner variance along and across (frame share plus bias, px^2).
    sigmas : numpy.ndarray, shape (len(pose_jacobians),)

    Examples
    --------
    >>> rng = np.random.default_rng(2)
    >>> corners = np.tile([[0, 0], [40, 0], [40, 40], [0, 40]], (300, 1, 1)).astype(float)
    >>> P = np.broadcast_to(np.tile(np.eye(2), (4, 1)), (300, 8, 2))  # a shift moves all four corners
    >>> r = rng.normal(scale=0.2, size=(300, 8)) + np.einsum("nij,nj->ni", P, rng.normal(scale=0.5, size=(300, 2)))
    >>> variance, sigmas = fit_pose_noise(r, corners, np.zeros((300, 2)), [P])
    >>> np.sqrt(variance[0]).round(1), sigmas.round(1)
    (array([0.2, 0.2]), array([0.5]))
    """
    from scipy.optimize import minimize

    r = np.asarray(residuals_px, dtype=float).reshape(-1, 8)
    r = r * np.sqrt(r.size / max(r.size - float(n_parameters), 1.0))
    corners = np.asarray(corners_px, dtype=float).reshape(-1, 4, 2)
    frame = np.asarray(frame_variance, dtype=float).reshape(-1, 2)
    lowrank = [np.einsum("nik,njk->nij", P, P) for P in pose_jacobians]

    def variance(theta: np.ndarray) -> np.ndarray:
        return np.maximum(frame + np.exp(theta[:2]), MIN_SIGMA_PX**2)

    def nll(theta: np.ndarray) -> float:
        if np.any(np.abs(theta) > 40.0):  # variances beyond e^+-40: no detector's, and the sums lose precision
            return float("inf")
        C = corner_covariances(corners, variance(theta))
        for s2, PP in zip(np.exp(theta[2:]), lowrank, strict=True):
            C = C + s2 * PP
        try:
            L = np.linalg.cholesky(C)
        except np.linalg.LinAlgError:  # a pose term so large that the corners' share is lost in rounding
            return float("inf")
        z = np.linalg.solve(L, r[..., None])
        return float(np.sum(z**2) + 2.0 * np.sum(np.log(np.diagonal(L, axis1=1, axis2=2))))

    # start: the residuals' own spread at the corners, a small share of it in each pose term
    start = np.log(np.r_[np.full(2, max(np.mean(r**2), MIN_SIGMA_PX**2)), np.full(len(lowrank), 1e-4)])
    # Nelder-Mead can stall on a ridge short of the optimum (its simplex collapses): restarting from
    # where it stopped, with a fresh simplex, until a restart gains nothing, reaches it.
    options = {"xatol": 1e-3, "fatol": 1e-6, "maxiter": 2000}
    best = minimize(nll, start, method="Nelder-Mead", options=options)
    for _ in range(5):
        again = minimize(nll, best.x, method="Nelder-Mead", options=options)
        if not again.fun < best.fun - 1e-6:
            break
        best = again
    theta = best.x
    return variance(theta), np.sqrt(np.exp(theta[2:]))
