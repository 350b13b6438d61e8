"""Refinement: a weighted least-squares ``T_base_camera`` from every tag corner of every sample at once.

"Refined" means what a least-squares fit adds to the averages. Each sample puts the tag's four
corners in the base frame through the arm's pose and the mount; the camera pose that best
*reprojects* them onto the detected corners is the refined estimate. The **reprojection
error** of a corner is the distance in pixels between where the detector found it and where
the estimate predicts it.

The fit weighs the errors as the data show them (:func:`sample_covariance`, :func:`_fit_noise`):
each corner's per-pose bias along and across its diagonal (the same in every frame of a pose, never
divided by the frames), the frame noise over each pose's frames where they were recorded, and the
arm's pose error (the same shift on all four corners of a sample), all three fitted by maximum
likelihood to the residuals (the fit's own unknowns discounted), not taken from a datasheet. Its
noise floor (:attr:`Refinement.floor`) is the **least-squares covariance** at that noise: not a
Cramér-Rao bound, since the noise is estimated from the very residuals
(:mod:`armstrong.calibration.noise`). Given the repeated frames of each pose (``frames=``),
:attr:`Refinement.frame_floor` is the Cramér-Rao bound of the random errors alone (frame noise
and the arm's pose error): what the weighted fit would reach if the poses had no bias.

A second fit (:mod:`armstrong.calibration.diagnosis`) frees what a careful lab only knows to a
tolerance (:data:`LAB_TOLERANCES`): the focal length, the principal point, the tag's printed scale
and tilt, the mount, the arm's zero offsets and link lengths, the lens's radial distortion (an
extra ``k1`` on the undistorted corners), the depth's scale. Its estimates tell the verdict which
of them the data show. With depth images (:data:`MIN_DEPTH_SAMPLES`) the **refined estimate** is
that fit again at the fitted noise, under the rig's tolerances as priors. The weighted fit
(:attr:`Refinement.T_weighted`) holds them all at their nominal values instead, so a focal length
off by a fraction moves its camera along the view by that fraction of the tag's distance (0.5 % at
360 mm: 1.8 mm), a fault the verdict need not name to be taken out. Without depth images the focal
length and the distance are barely told apart: the refined estimate is the weighted fit. The 95 %
bound is the weighted fit's either way: to the noise it adds the bias the parameters it takes as
known cause ("consider" covariance), each entering with its mean square given the data (its
estimate squared plus its variance in the diagnostic fit), which averages to its tolerance squared
over rigs within tolerance and grows to the value the data show beyond it. It holds the refined
estimate on more rigs than the weighted fit (whose errors are larger); the diagnostic fit's own
posterior is too narrow for it on the simulator's realistic rigs (docs/simulator.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from armstrong.calibration.corner_model import (
    ARM_SIGMA_MM,
    NUISANCE_STEPS,
    POSE_STEPS,
    CornerModel,
    SampleNoise,
    exercises_or_default,
    numerical_jacobian,
    sample_covariance,
    weights,
    whiteners,
)
from armstrong.calibration.diagnosis import diagnose, diagnose_with_covariance
from armstrong.calibration.noise import MIN_SIGMA_PX, CornerNoise, fit_pose_noise, frame_noise, joint_bounds
from armstrong.calibration.samples import Sample, sample_T_base_ee, tag_corners_mm
from armstrong.calibration.tolerances import _PRIOR, NUISANCE, prior_for
from armstrong.camera import Intrinsics, project_points
from armstrong.errors import ArmstrongError
from armstrong.exercises import Exercises
from armstrong.transforms import as_transform, invert

#: The per-sample chi2 of the outlier test take the corner noise as at least this (px), so
#: that sub-pixel effects no model holds (the lens's residual, blur) are not called outliers;
#: a sample 5 mm off is about 6 px off.
CHI2_SIGMA_FLOOR_PX = 0.2
#: With the depth image's distance on at least this many samples the refined estimate is the
#: diagnostic fit under the rig's tolerances (it tells the focal length from the distance).
MIN_DEPTH_SAMPLES = 3


@dataclass
class Refinement:
    """The refined estimate and what the data say about its accuracy.

    Attributes
    ----------
    T_base_camera : numpy.ndarray, shape (4, 4)
        The refined estimate (mm): with depth images, the diagnostic fit's pose under the rig's
        tolerances at the fitted noise; without them (or the diagnostic fit), the weighted fit's.
    covariance : numpy.ndarray, shape (6, 6)
        Of the weighted fit's error ``(rotation vector rad, translation mm)``, which bounds the
        refined estimate's: noise, scaled by the residuals, plus the bias of the parameters it
        takes as known (their mean square given the data).
    floor : dict
        The least-squares covariance of the same data at the noise the residuals show (the
        noise alone, no tolerances), as RMS ``rotation_deg`` and ``translation_mm``.
    uncertainty : dict
        95 % bounds on the error: ``rotation_deg`` and ``translation_mm``.
    corner_sigma_px : float
        The corner noise the residuals show (px, 1 sigma).
    chi2 : numpy.ndarray, shape (N,)
        Per sample, its weighted squared reprojection error in the diagnostic fit (at most about
        8 for a good sample; the corner noise taken as at least :data:`CHI2_SIGMA_FLOOR_PX`).
    nuisance : dict of str to (float, float)
        The diagnostic fit's estimate and standard deviation of each parameter of :data:`NUISANCE`.
    noise : CornerNoise or None
        The corner noise the weights use: frame noise (NaN without ``frames=``) and per-pose
        bias, along and across each corner's diagonal; None when ``corner_sigma_px`` was given.
    frame_floor : dict or None
        With ``frames=``: the Cramér-Rao bound of the random errors alone (frame noise over the
        frames averaged, the arm's fitted pose error), RMS ``rotation_deg`` and ``translation_mm``.
    arm_sigma_mm : float
        The arm's pose error per axis the residuals show (mm, 1 sigma; fitted, not the datasheet's).
    sample_variance_px2 : numpy.ndarray, shape (N, 2), optional
        Per sample, its mean corners' variance along and across the diagonal (px^2) in the weights.
    T_weighted : numpy.ndarray, shape (4, 4), optional
        The weighted fit of the pose alone, every parameter of :data:`NUISANCE` at its nominal value
        (mm): what :attr:`floor` is the covariance of.
    """

    T_base_camera: np.ndarray
    covariance: np.ndarray
    floor: dict[str, float]
    uncertainty: dict[str, float]
    corner_sigma_px: float
    chi2: np.ndarray
    nuisance: dict[str, tuple[float, float]]
    noise: CornerNoise | None = None
    frame_floor: dict[str, float] | None = None
    arm_sigma_mm: float = ARM_SIGMA_MM
    sample_variance_px2: np.ndarray | None = None
    T_weighted: np.ndarray | None = None


def _corner_model(samples: Sequence[Sample], tag_size_mm: float, ex: Exercises | None) -> tuple[np.ndarray, np.ndarray]:
    """Corners in the base frame (N*4, 3) from the arm and the mount; detected pixels (N*4, 2)."""
    ex = exercises_or_default(ex)
    T_ee_tag = ex.get_gripper_to_tag()
    corners_tag = tag_corners_mm(tag_size_mm)
    p_base = np.concatenate(
        [(sample_T_base_ee(s, ex) @ T_ee_tag)[:3] @ np.c_[corners_tag, np.ones(4)].T for s in samples], axis=1
    ).T
    observed = np.concatenate([s.corners_px for s in samples])
    return p_base, observed


def reprojection_errors(
    samples: Sequence[Sample],
    T_base_camera: ArrayLike,
    intrinsics: Intrinsics,
    tag_size_mm: float,
    ex: Exercises | None = None,
) -> np.ndarray:
    """Per sample, the RMS distance (px) between detected corners and corners predicted by ``T_base_camera``.

    The prediction places the tag with the arm's pose and the mount (``get_gripper_to_tag``)
    and projects its corners with the colour intrinsics.

    Returns
    -------
    numpy.ndarray, shape (N,)
    """
    T_camera_base = invert(as_transform(T_base_camera, "T_base_camera"))
    p_base, observed = _corner_model(samples, tag_size_mm, ex)
    predicted = project_points(intrinsics, p_base @ T_camera_base[:3, :3].T + T_camera_base[:3, 3])
    return np.sqrt(np.mean(np.sum((predicted - observed) ** 2, axis=1).reshape(-1, 4), axis=1))


def _fit_noise(
    model: CornerModel,
    pose: np.ndarray,
    nuisance: np.ndarray | None,
    n_parameters: float,
    frames: Sequence[ArrayLike] | None,
) -> tuple[SampleNoise, CornerNoise]:
    """The noise that makes the fit's residuals most likely: per-pose bias along and across, the arm's sigma.

    Gaussian likelihood of each sample's 8 residuals under :func:`sample_covariance`, the
    residuals scaled by ``sqrt(m / (m - n_parameters))`` for what the fit took from them. The
    frame noise (from ``frames``' scatter, else none) enters each pose as ``frame^2 / k_i``:
    known, not fitted; the per-pose bias is the same in every frame of a pose, so it is never
    divided. The arm's sigma is fitted, not taken from a datasheet: on a real rig (or the
    simulator's realistic profile) the arm's pose error is what it is.
    """
    if frames is None:
        frame_var, counts = np.array([np.nan, np.nan]), np.ones(model.n)
    else:
        frame_var, counts = frame_noise(frames)
    frame_share = np.nan_to_num(frame_var, nan=0.0)[None, :] / counts[:, None]
    residuals = model.corner_residuals(pose, nuisance)
    corners = model.observed.reshape(model.n, 4, 2)
    variance, (arm_mm,) = fit_pose_noise(residuals, corners, frame_share, [model.shift_jacobians(pose)], n_parameters)
    bias = np.sqrt(np.maximum(np.mean(variance - frame_share, axis=0), 0.0))
    split = CornerNoise(
        frame_px=(float(np.sqrt(frame_var[0])), float(np.sqrt(frame_var[1]))),
        bias_px=(float(bias[0]), float(bias[1])),
        frames=float(len(counts) / np.sum(1.0 / counts)),
    )
    return SampleNoise(variance, float(arm_mm)), split


def refine(
    samples: Sequence[Sample],
    T_initial: ArrayLike,
    intrinsics: Intrinsics,
    tag_size_mm: float,
    ex: Exercises | None = None,
    *,
    corner_sigma_px: float | None = None,
) -> np.ndarray:
    """Weighted least-squares ``T_base_camera`` from all samples at once (see :func:`refine_with_uncertainty`).

    Parameters
    ----------
    samples : sequence of Sample
    T_initial : array_like, shape (4, 4)
        Start, e.g. the rotation-mean estimate (mm).
    intrinsics : armstrong.camera.Intrinsics
    tag_size_mm : float
    ex : exercises, optional
    corner_sigma_px : float, optional
        The corner noise (px); estimated from the residuals when not given.

    Returns
    -------
    numpy.ndarray, shape (4, 4)
        The refined ``T_base_camera`` (mm).
    """
    return refine_with_uncertainty(
        samples, T_initial, intrinsics, tag_size_mm, ex, corner_sigma_px=corner_sigma_px, diagnose_fit=False
    ).T_base_camera


def refine_with_uncertainty(
    samples: Sequence[Sample],
    T_initial: ArrayLike,
    intrinsics: Intrinsics,
    tag_size_mm: float,
    ex: Exercises | None = None,
    *,
    corner_sigma_px: float | None = None,
    diagnose_fit: bool = True,
    frames: Sequence[ArrayLike] | None = None,
    tolerances: dict[str, float] | None = None,
) -> Refinement:
    """The weighted refinement, its noise floor, its 95 % bounds and the diagnostic fit.

    1. A robust fit (Huber loss) of the camera pose, with a first guess of the corner noise.
    2. The diagnostic fit (:func:`diagnose`): the pose and :data:`NUISANCE` free under
       :data:`LAB_TOLERANCES`, with the depth image's distance to each tag as extra evidence;
       the corner noise is then estimated from its residuals (unit-variance weighted residuals
       at the median sample), and the per-sample ``chi2`` come from it.
    3. The noise model (:func:`_fit_noise`): the per-pose corner bias along and across each
       corner's diagonal and the arm's pose error, most likely given the diagnostic fit's residuals
       (its unknowns discounted), the frame noise over each pose's frames added where known.
    4. The weighted fit of the pose alone: ``scipy.optimize.least_squares`` of the whitened
       residuals ``L_i (detected - predicted)``, ``L_i^T L_i = Sigma_i^-1`` (:func:`sample_covariance`).
       (:attr:`Refinement.T_weighted`); its least-squares covariance is :attr:`Refinement.floor`.
    5. The 95 % bounds: the weighted fit's least-squares covariance plus the bias of the
       parameters it takes as known (consider covariance). With depth images the refined estimate
       is the diagnostic fit again at that noise, under the rig's tolerances (``tolerances``) as
       priors; without, the weighted fit.

    Parameters
    ----------
    samples, T_initial, intrinsics, tag_size_mm, ex, corner_sigma_px
        As for :func:`refine` (a given ``corner_sigma_px`` is taken as known: isotropic, with the
        datasheet's :data:`ARM_SIGMA_MM`).
    diagnose_fit : bool
        Run step 2 (else the corner noise and ``chi2`` come from the pose-only fit and the
        bounds hold the noise alone).
    frames : sequence of array_like, each (k_i, 4, 2), optional
        Per sample, every frame's corners at its pose (the sample's ``corners_px`` should be
        their mean). Their scatter is the frame noise, which a pose's mean holds divided by
        ``k_i``; the per-pose bias is fitted on top and never divided (:attr:`Refinement.noise`,
        :attr:`Refinement.frame_floor`).
    tolerances : dict of str to float, optional
        The rig's own 1-sigma tolerances on :data:`NUISANCE` for the refined estimate and its
        bounds (default :data:`LAB_TOLERANCES`; 0: known exactly, e.g. the simulator's ``ideal``
        rig, whose refined estimate is then the weighted fit's). The verdict keeps the lab's.

    Returns
    -------
    Refinement

    Raises
    ------
    ArmstrongError
        With fewer than 2 samples.
    """
    if len(samples) < 2:
        raise ArmstrongError(f"refine: {len(samples)} sample(s); a least-squares fit needs at least 2")
    if frames is not None and len(frames) != len(samples):
        raise ArmstrongError(f"refine: {len(frames)} sets of frames for {len(samples)} samples: give one per sample")
    model = CornerModel(samples, as_transform(T_initial, "T_initial"), intrinsics, tag_size_mm, ex)
    sigma = 0.3 if corner_sigma_px is None else float(corner_sigma_px)
    pose = _fit_pose(model, np.zeros(6), sigma, robust=True)
    nuisance: dict[str, tuple[float, float]] = {}
    at: tuple[np.ndarray, np.ndarray | None] = (pose, None)
    used = 6.0
    if diagnose_fit:
        fit = diagnose(model, pose, sigma)
        if corner_sigma_px is None:
            sigma = _corner_sigma(model, fit.x[:6], fit.x[6:])
            fit = diagnose(model, fit.x[:6], sigma)
        chi2 = _chi2(model, fit.x[:6], fit.x[6:], max(sigma, CHI2_SIGMA_FLOOR_PX))
        estimate, spread = fit.x[6:], fit.spread
        nuisance = {name: (float(e), float(s)) for name, e, s in zip(NUISANCE, estimate, spread, strict=True)}
        at, used = (fit.x[:6], fit.x[6:]), fit.used
    elif corner_sigma_px is None:
        sigma = _corner_sigma(model, pose, None)
    if corner_sigma_px is None:
        # the weights: the noise most likely given what the fit leaves (its own unknowns discounted)
        noise, split = _fit_noise(model, *at, used, frames)
    else:
        noise, split = SampleNoise.isotropic(model.n, sigma), None
    pose = _fit_pose(model, pose, noise, robust=False)
    if not diagnose_fit:
        chi2 = _chi2(model, pose, None, max(sigma, CHI2_SIGMA_FLOOR_PX))
    W = weights(model, pose, noise)

    def whitened(x: np.ndarray, n: np.ndarray | None = None) -> np.ndarray:
        return np.einsum("nij,nj->ni", W, model.corner_residuals(x, n)).ravel()

    J = numerical_jacobian(whitened, pose, POSE_STEPS)
    covariance = np.linalg.inv(J.T @ J)  # the least-squares covariance at the fitted noise
    floor = _rms(covariance)
    frame_floor = None
    if split is not None and np.all(np.isfinite(split.frame_px)):
        frame_var = np.maximum(np.square(split.frame_px)[None, :] / split.frames, MIN_SIGMA_PX**2)
        frame_only = SampleNoise(np.broadcast_to(frame_var, (model.n, 2)), noise.arm_mm)
        J_f = np.einsum("nij,njk->nik", weights(model, pose, frame_only), _raw_jacobian(model, pose)).reshape(-1, 6)
        frame_floor = _rms(np.linalg.inv(J_f.T @ J_f))
    T_refined = model.camera_pose(pose)
    prior = _PRIOR if tolerances is None else prior_for(tolerances)
    if diagnose_fit:
        # Consider covariance: the bias the parameters the weighted fit takes as known cause. Each enters
        # with its mean square given the data (estimate^2 + variance), which averages to its
        # tolerance^2 over rigs within tolerance and grows to the value the data show beyond it.
        # (max(tolerance, |estimate|) counted every estimate's scatter as bias: 100 % coverage.)
        declared = None
        if tolerances is not None or np.count_nonzero(np.isfinite(model.depth)) >= MIN_DEPTH_SAMPLES:
            declared = diagnose(model, at[0], noise, prior)
        if tolerances is not None:  # the rig's own tolerances: the same fit under them as priors
            estimate, spread = declared.x[6:], declared.spread
        J_n = numerical_jacobian(
            lambda n: whitened(pose, np.r_[n, 0.0]), np.zeros(len(NUISANCE) - 1), NUISANCE_STEPS[:-1]
        )
        sensitivity = -covariance @ J.T @ J_n
        mean_square = estimate[:-1] ** 2 + spread[:-1] ** 2
        covariance = covariance + sensitivity @ np.diag(mean_square) @ sensitivity.T
        if np.count_nonzero(np.isfinite(model.depth)) >= MIN_DEPTH_SAMPLES:
            # The refined estimate: that fit's pose. Held at their nominal values (the weighted fit), the
            # focal length and the others move the camera by their error times its distance, ~2 mm at
            # 0.5 % focal; the depth images tell that from a camera farther away (docs/methods.md). Its
            # posterior is too narrow on the realistic rigs (RMS error 1.13 mm against 0.86 predicted,
            # 33 of 40 inside): the bound stays the weighted fit's, which holds it on more rigs.
            T_refined = model.camera_pose(declared.x[:6])
    return Refinement(
        T_base_camera=T_refined,
        T_weighted=model.camera_pose(pose),
        covariance=covariance,
        floor=floor,
        uncertainty=joint_bounds(covariance),
        corner_sigma_px=float(np.sqrt(np.mean(noise.variance))),
        chi2=chi2,
        nuisance=nuisance,
        noise=split,
        frame_floor=frame_floor,
        arm_sigma_mm=noise.arm_mm,
        sample_variance_px2=noise.variance,
    )


def _rms(covariance: np.ndarray) -> dict[str, float]:
    """RMS ``rotation_deg`` and ``translation_mm`` of a (rotation vector rad, translation mm) covariance."""
    return {
        "rotation_deg": float(np.degrees(np.sqrt(np.trace(covariance[:3, :3])))),
        "translation_mm": float(np.sqrt(np.trace(covariance[3:6, 3:6]))),
    }


def _raw_jacobian(model: CornerModel, pose: np.ndarray) -> np.ndarray:
    """d(corner residuals) / d(pose), (N, 8, 6) px per rad or mm."""
    J = numerical_jacobian(lambda x: model.corner_residuals(x).ravel(), pose, POSE_STEPS)
    return J.reshape(model.n, 8, 6)


def _fit_pose(model: CornerModel, pose: np.ndarray, sigma: float | SampleNoise, *, robust: bool) -> np.ndarray:
    from scipy.optimize import least_squares

    W = weights(model, pose, sigma)

    def whitened(x: np.ndarray) -> np.ndarray:
        return np.einsum("nij,nj->ni", W, model.corner_residuals(x)).ravel()

    options = {"loss": "huber", "f_scale": 3.0, "method": "trf"} if robust else {"method": "lm"}
    return least_squares(whitened, pose, x_scale=[0.01] * 3 + [5.0] * 3, **options).x


def _chi2(model: CornerModel, pose: np.ndarray, nuisance: np.ndarray | None, sigma: float) -> np.ndarray:
    W = weights(model, pose, sigma)
    return np.sum(np.einsum("nij,nj->ni", W, model.corner_residuals(pose, nuisance)) ** 2, axis=1)


def _corner_sigma(model: CornerModel, pose: np.ndarray, nuisance: np.ndarray | None) -> float:
    """The corner noise that gives unit-variance weighted residuals at the median sample (px)."""
    candidates = np.geomspace(0.02, 10.0, 60)
    scores = [np.median(_chi2(model, pose, nuisance, s)) / 7.34 for s in candidates]  # 7.34: chi2(8)'s median
    return float(np.interp(1.0, np.array(scores)[::-1], candidates[::-1]))


def refit_freeing(
    samples: Sequence[Sample],
    refinement: Refinement,
    names: Sequence[str],
    intrinsics: Intrinsics,
    tag_size_mm: float,
    ex: Exercises | None = None,
    *,
    tolerances: dict[str, float] | None = None,
) -> tuple[np.ndarray, dict[str, float]]:
    """The diagnostic fit again, with ``names`` (of :data:`NUISANCE`) no longer held to their tolerance.

    For a fault the verdict names: the refined estimate holds each parameter to its tolerance
    prior, which pulls a fault far beyond tolerance back towards zero (and its bounds with it).
    Each of ``names`` gets a prior of three times the size ``refinement`` saw (at least its
    tolerance), so the data decide its value.

    Parameters
    ----------
    samples : sequence of Sample
        Those ``refinement`` used.
    refinement : Refinement
        From :func:`refine_with_uncertainty` (its pose, corner noise and nuisance estimates).
    names : sequence of str
    intrinsics, tag_size_mm, ex
        As for :func:`refine`.
    tolerances : dict, optional
        The rig's own tolerances for the others (:func:`refine_with_uncertainty`).

    Returns
    -------
    T_base_camera : numpy.ndarray, shape (4, 4)
        The diagnostic fit's camera pose (mm).
    uncertainty : dict
        Its 95 % bounds, ``rotation_deg`` and ``translation_mm`` (its posterior, all of
        :data:`NUISANCE` free under their priors).
    """
    model = CornerModel(samples, refinement.T_base_camera, intrinsics, tag_size_mm, ex)
    prior = _PRIOR.copy() if tolerances is None else prior_for(tolerances)
    for name in names:
        k = NUISANCE.index(name)
        prior[k] = max(_PRIOR[k], prior[k], 3.0 * abs(refinement.nuisance.get(name, (0.0, 0.0))[0]))
    noise: float | SampleNoise = refinement.corner_sigma_px
    if refinement.sample_variance_px2 is not None and len(refinement.sample_variance_px2) == model.n:
        noise = SampleNoise(refinement.sample_variance_px2, refinement.arm_sigma_mm)
    fit, covariance = diagnose_with_covariance(model, np.zeros(6), noise, prior)
    return model.camera_pose(fit.x[:6]), joint_bounds(covariance)


def predicted_chi2(
    samples: Sequence[Sample],
    refinement: Refinement,
    model_samples: Sequence[Sample],
    intrinsics: Intrinsics,
    tag_size_mm: float,
    ex: Exercises | None = None,
) -> np.ndarray:
    """Each of ``samples``' weighted squared reprojection error against the arm poses of ``model_samples``.

    Used to tell a stale frame (its corners match the previous pose) from another outlier.
    """
    T = refinement.T_base_camera
    model = CornerModel(model_samples, T, intrinsics, tag_size_mm, ex)
    P = model.shift_jacobians(np.zeros(6))
    W = whiteners(sample_covariance(P, refinement.corner_sigma_px))
    observed = np.concatenate([s.corners_px for s in samples])
    r = (model.pixels(np.zeros(6)) - observed).reshape(model.n, 8)
    return np.sum(np.einsum("nij,nj->ni", W, r) ** 2, axis=1)
