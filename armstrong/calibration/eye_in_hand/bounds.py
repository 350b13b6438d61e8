"""Eye-in-hand bounds, each named for what it is.

:func:`cramer_rao_bound` is the Cramér-Rao bound where the noise is *known* (synthetic samples:
Gaussian frame noise and a per-pose bias). :func:`bounds` is what a real session can have: the
least-squares covariance at the noise the data show (:func:`~armstrong.calibration.eye_in_hand.model.noise_model`),
with the marker's apparent scale as a 13th unknown, plus the bias the camera's intrinsics cause at the
lab's tolerances ("consider" covariance), and its 95 % bounds.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from armstrong.calibration.eye_in_hand.model import (
    SCALE_PRIOR,
    PoseNoise,
    noise_model,
    pose_whiteners,
    project_all,
    scale_directions,
    whitened,
)
from armstrong.calibration.noise import joint_bounds
from armstrong.calibration.tolerances import LAB_TOLERANCES
from armstrong.errors import ArmstrongError

__all__ = ["INTRINSICS", "cramer_rao_bound", "bounds"]

#: What the bounds take as known to the lab's tolerances: the camera's focal length and principal point.
INTRINSICS = ("focal", "ppx", "ppy")


def _jacobian(samples: Any, X: np.ndarray, M: np.ndarray, W: np.ndarray, offset: bool = False) -> np.ndarray:
    """d(whitened pose-mean residuals) / d(12 unknowns, and the marker's apparent scale with ``offset``) at X, M."""
    zero = np.zeros((len(samples.T_base_ee), 1, 4, 2))
    J = []
    for j in range(12):
        step = np.zeros(12)
        step[j] = 1e-6
        J.append((whitened(step, X, M, samples, zero, W) - whitened(-step, X, M, samples, zero, W)) / 2e-6)
    if not offset:
        return np.column_stack(J)
    D = scale_directions(project_all(X, M, samples))
    J.append(np.einsum("nij,nj->ni", W, D).ravel())
    prior = np.zeros((1, 13))
    prior[0, 12] = 1.0 / SCALE_PRIOR  # :data:`SCALE_PRIOR`'s row, as the fit has it
    return np.vstack([np.column_stack(J), prior])


def _rms(covariance: np.ndarray) -> dict[str, float]:
    return {
        "rotation_deg": float(np.rad2deg(np.sqrt(np.trace(covariance[:3, :3])))),
        "translation_mm": float(np.sqrt(np.trace(covariance[3:6, 3:6]))),
    }


def cramer_rao_bound(
    samples: Any,
    noise_px: float | None = None,
    bias_px: float | None = None,
    *,
    T_ee_camera: np.ndarray | None = None,
    T_base_marker: np.ndarray | None = None,
) -> dict[str, float]:
    """The Cramér-Rao bound of ``T_ee_camera`` from these poses for a *known* noise: RMS errors no estimator beats.

    The corners of a pose's ``k`` frames carry independent Gaussian noise ``noise_px`` each and
    a per-pose bias ``bias_px`` they share (1 sigma per coordinate; default the samples'), so the
    pose's mean corner errs by ``noise_px^2 / k + bias_px^2``. The Fisher information of the
    means about the 12 unknowns (``T_ee_camera`` and ``T_base_marker``) at the truth (or at the
    estimate given, where the truth is unknown), inverted; the mount's block gives
    ``{"rotation_deg", "translation_mm"}`` (square roots of the traces). On a real session the
    noise is not known: :func:`bounds` gives the least-squares covariance.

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
    X = samples.T_ee_camera_true if T_ee_camera is None else np.asarray(T_ee_camera, dtype=float)
    M = samples.T_base_marker_true if T_base_marker is None else np.asarray(T_base_marker, dtype=float)
    J = _jacobian(samples, X, M, pose_whiteners(samples, X, M, PoseNoise(variance)))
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
    >>> from armstrong.calibration.eye_in_hand import refine
    >>> from armstrong.sim.eye_in_hand import synthetic_samples
    >>> s = synthetic_samples(10, noise_px=0.3, bias_px=0.1, detections_per_pose=4, seed=1)
    >>> X, M = refine(s)
    >>> b = bounds(s, X, M)
    >>> bool(b["uncertainty"]["translation_mm"] > b["rms"]["translation_mm"] > b["frame_noise_rms"]["translation_mm"])
    True
    """
    X, M = T_ee_camera, T_base_marker
    noise = noise_model(samples, X, M)
    W = pose_whiteners(samples, X, M, noise)
    J = _jacobian(samples, X, M, W, offset=True)  # :func:`refine` estimates the marker's apparent scale too
    least_squares = np.linalg.inv(J.T @ J)
    tolerance = np.array([(LAB_TOLERANCES | (tolerances or {}))[name] for name in INTRINSICS])
    # d(predicted corners) / d(focal fraction, ppx, ppy): (u - ppx, v - ppy), (1, 0), (0, 1)
    uv = project_all(X, M, samples).reshape(len(W), 4, 2) - [samples.intrinsics.ppx, samples.intrinsics.ppy]
    J_n = np.stack([uv, np.broadcast_to([1.0, 0.0], uv.shape), np.broadcast_to([0.0, 1.0], uv.shape)], -1)
    J_n = np.einsum("nij,njk->nik", W, J_n.reshape(len(W), 8, 3)).reshape(-1, 3)
    J_n = np.vstack([J_n, np.zeros((1, 3))])  # the scale prior's row does not depend on the intrinsics
    sensitivity = -least_squares @ J.T @ J_n
    covariance = least_squares + sensitivity @ np.diag(tolerance**2) @ sensitivity.T
    split = noise.split
    if np.all(np.isfinite(split.frame_px)):
        counts = np.array([len(c) for c in samples.corners_px], dtype=float)
        frame_only = PoseNoise(np.square(split.frame_px)[None, :] / counts[:, None])
        J_f = _jacobian(samples, X, M, pose_whiteners(samples, X, M, frame_only), offset=True)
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
