"""Eye-to-hand: per-sample ``T_base_camera`` through the exercises, the averages, and :func:`calibrate`."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from armstrong.calibration.quality import (
    Finding,
    chi2_outliers,
    depth_scale_ratio,
    flag_outliers,
    quality_verdict,
    residuals,
    systematic_findings,
)
from armstrong.calibration.refinement import (
    Refinement,
    predicted_chi2,
    refine_with_uncertainty,
    refit_freeing,
    reprojection_errors,
)
from armstrong.calibration.samples import Sample, read_samples, sample_T_base_ee, sample_T_camera_tag
from armstrong.calibration.tolerances import rig_tolerances
from armstrong.camera import Intrinsics
from armstrong.errors import ArmstrongError
from armstrong.exercises import Exercises, load
from armstrong.transforms import invert, make_transform, mean_transform, rot_x, rotation_from_axis_angle

#: Verdict codes after which the refined estimate is the diagnostic fit with these parameters
#: freed: the weighted fit puts a mount or arm error into the camera pose (e.g. J2/J3 zero
#: offsets of 0.3 deg: 1.8 mm weighted, 0.9 mm naive, 0.3 mm freed; a focal length 1 % off: about
#: 3 mm weighted, 0.6 mm freed).
FREED_BY_CODE = {
    "intrinsics": ("focal", "ppx", "ppy", "k1"),
    "mount": ("mount_x", "mount_y"),
    "arm_accuracy": ("j2_offset", "j3_offset", "r_offset", "link_lengths"),
}


def per_sample_transforms(samples: Sequence[Sample], ex: Exercises | None = None) -> np.ndarray:
    """Step 2: ``T_base_camera = T_base_ee @ T_ee_tag @ T_tag_camera`` for each sample.

    Every factor comes from the exercises (``get_robot_base_to_ee``, ``get_gripper_to_tag``,
    ``get_camera_to_tag``, ``get_robot_base_to_camera``); ``T_tag_camera`` is the inverse of
    the detector's ``T_camera_tag``.

    Returns
    -------
    numpy.ndarray, shape (N, 4, 4)
        One ``T_base_camera`` (mm) per sample.
    """
    ex = ex if ex is not None else load()
    T_ee_tag = ex.get_gripper_to_tag()
    out = []
    for sample in samples:
        T_tag_camera = invert(sample_T_camera_tag(sample, ex))
        out.append(ex.get_robot_base_to_camera(sample_T_base_ee(sample, ex), T_ee_tag, T_tag_camera))
    return np.array(out).reshape(-1, 4, 4)


@dataclass
class CalibrationResult:
    """A calibration and how it was reached.

    Attributes
    ----------
    T_base_camera : numpy.ndarray, shape (4, 4)
        The chosen estimate (mm): the refined one when refinement ran, else the rotation mean.
    method : str
        ``"refined"``, ``"rotation_mean"``.
    estimates : dict of str to numpy.ndarray
        Every estimate: ``"naive"`` (the workshop's average), ``"rotation_mean"`` and
        ``"refined"`` (when run): the diagnostic fit under the rig's tolerances
        (:attr:`~armstrong.calibration.refinement.Refinement.T_base_camera`), or, when the verdict
        names a fault of :data:`FREED_BY_CODE`, that fit with the fault's parameters freed
        (:func:`~armstrong.calibration.refinement.refit_freeing`); the weighted fit (every
        parameter nominal) is then ``"weighted"``.
    samples : list of Sample
        All samples given.
    used : numpy.ndarray of bool, shape (N,)
        Which samples the averages used (False for dropped outliers).
    per_sample : numpy.ndarray, shape (N, 4, 4)
        Each sample's own ``T_base_camera``.
    rotation_deg, translation_mm : numpy.ndarray, shape (N,)
        Residual of each per-sample transform against the rotation-mean estimate.
    outliers : numpy.ndarray of bool, shape (N,)
    reprojection_px : dict of str to float
        RMS reprojection error of the corners (px) per estimate, when intrinsics were given.
    verdict : list of Finding
        Problems, each with a ``code`` and a message (empty: looks good).
    uncertainty : dict or None
        95 % bounds of the refined estimate's error: ``rotation_deg``, ``translation_mm``
        (the weighted fit's are in ``refinement.uncertainty``).
    floor : dict or None
        The noise floor of the same data: the least-squares covariance at the fitted corner noise
        (RMS ``rotation_deg``, ``translation_mm``; :attr:`Refinement.floor`).
    refinement : Refinement or None
        Everything the refinement found (covariance, corner noise, the diagnostic fit).
    facts : dict
        What the sample file recorded about the rig (``backend``, ``seed``, ``arm``, ``camera``).
    """

    T_base_camera: np.ndarray
    method: str
    estimates: dict[str, np.ndarray]
    samples: list[Sample]
    used: np.ndarray
    per_sample: np.ndarray
    rotation_deg: np.ndarray
    translation_mm: np.ndarray
    outliers: np.ndarray
    reprojection_px: dict[str, float]
    verdict: list[Finding]
    uncertainty: dict[str, float] | None = None
    floor: dict[str, float] | None = None
    refinement: Refinement | None = None
    facts: dict[str, Any] = field(default_factory=dict)

    @property
    def samples_used(self) -> int:
        return int(np.sum(self.used))

    def verdict_text(self) -> str:
        """The verdict as one paragraph (with the 95 % bounds when the refinement ran)."""
        bound = ""
        if self.uncertainty:
            bound = (
                f" (95 %: within {self.uncertainty['rotation_deg']:.2f} deg, "
                f"{self.uncertainty['translation_mm']:.1f} mm)"
            )
        if not self.verdict:
            return f"looks good: {self.samples_used} samples agree{bound}"
        return "check this calibration" + bound + ": " + "; ".join(f"[{v.code}] {v}" for v in self.verdict)


def calibrate(
    samples: Sequence[Sample],
    *,
    intrinsics: Intrinsics | None = None,
    tag_size_mm: float | None = None,
    drop_outliers: bool = False,
    refine_estimate: bool = True,
    ex: Exercises | None = None,
    facts: dict[str, Any] | None = None,
    frames: Sequence[Any] | None = None,
    tolerances: dict[str, float] | None = None,
) -> CalibrationResult:
    """Steps 2, 3 and 5: per-sample transforms, naive and rotation-mean averages, residuals, refinement.

    With ``intrinsics`` and ``tag_size_mm`` the refinement (:func:`refine_with_uncertainty`)
    also gives the 95 % bounds, the noise floor, the outlier test on the corners (a
    sample whose photo matches the previous pose is a stale frame) and the diagnostic fit's
    findings (intrinsics, scale, mount, arm accuracy). The refinement leaves flagged samples out.

    Parameters
    ----------
    samples : sequence of Sample
    intrinsics : armstrong.camera.Intrinsics, optional
        Needed for the refinement and the reprojection errors.
    tag_size_mm : float, optional
        Needed with ``intrinsics``.
    drop_outliers : bool
        Leave flagged samples out of the averages too (they are flagged either way).
    refine_estimate : bool
        Run the refinement (needs ``intrinsics`` and ``tag_size_mm``).
    ex : exercises, optional
        Default :func:`armstrong.exercises.load`.
    facts : dict, optional
        What the sample file says about the rig (``SampleLog.facts``), kept for the calibration file.
    frames : sequence of array_like, each (k_i, 4, 2), optional
        Per sample, every frame's corners at its pose (a recording's ``frame_corners``): the
        refinement then fits each pose's mean corners, weighted by the frame noise over ``k_i``
        plus the per-pose bias (:func:`refine_with_uncertainty`).
    tolerances : dict, optional
        The rig's tolerances for the bounds; default :func:`rig_tolerances` of ``facts``.

    Returns
    -------
    CalibrationResult

    Raises
    ------
    ArmstrongError
        No samples; a stub exercise (``ExerciseNotImplementedError``) passes through.
    """
    samples = list(samples)
    if not samples:
        raise ArmstrongError("no samples to calibrate from: collect some first (every pose was skipped?)")
    if frames is not None:
        samples, frames = _frame_means(samples, frames)
    tolerances = tolerances if tolerances is not None else rig_tolerances(facts or {})
    ex = ex if ex is not None else load()
    per_sample = per_sample_transforms(samples, ex)
    first = mean_transform(per_sample)
    rot, trans = residuals(per_sample, first)
    outliers = flag_outliers(rot, trans, floor=[0.5, 3.0])
    stale: list[int] = []
    refinement = None
    can_refine = refine_estimate and intrinsics is not None and tag_size_mm is not None and len(samples) >= 3
    if can_refine:
        first_fit = refine_with_uncertainty(samples, first, intrinsics, tag_size_mm, ex, frames=frames)
        outliers = chi2_outliers(first_fit.chi2)
        stale = _stale_frames(samples, outliers, first_fit, intrinsics, tag_size_mm, ex)
    used = ~outliers if drop_outliers else np.ones(len(samples), dtype=bool)
    if not np.any(used):
        used = np.ones(len(samples), dtype=bool)
    estimates = {
        "naive": ex.average_transforms(list(per_sample[used])),
        "rotation_mean": mean_transform(per_sample[used]),
    }
    rot, trans = residuals(per_sample, estimates["rotation_mean"])
    method = "rotation_mean"
    reprojection: dict[str, float] = {}
    systematic: list[Finding] = []
    uncertainty: dict[str, float] | None = None
    kept = [s for s, o in zip(samples, outliers, strict=True) if not o] if can_refine else samples
    if can_refine and len(kept) >= 3:
        kept_frames = None if frames is None else [f for f, o in zip(frames, outliers, strict=True) if not o]
        refinement = refine_with_uncertainty(
            kept, estimates["rotation_mean"], intrinsics, tag_size_mm, ex, frames=kept_frames, tolerances=tolerances
        )
        estimates["refined"] = refinement.T_base_camera
        method = "refined"
        systematic = systematic_findings(refinement.nuisance, depth_scale_ratio(kept))
        uncertainty = refinement.uncertainty
        freed = [name for f in systematic for name in FREED_BY_CODE.get(f.code, ())]
        if freed:
            estimates["weighted"] = refinement.T_weighted
            estimates["refined"], uncertainty = refit_freeing(
                kept, refinement, freed, intrinsics, tag_size_mm, ex, tolerances=tolerances
            )
    if intrinsics is not None and tag_size_mm is not None:
        chosen = [s for s, u in zip(samples, used, strict=True) if u]
        for name, T in estimates.items():
            fitted = kept if name in ("refined", "weighted") else chosen
            errors = reprojection_errors(fitted, T, intrinsics, tag_size_mm, ex)
            reprojection[name] = float(np.sqrt(np.mean(errors**2)))
    if refinement is not None:
        weighted = reprojection_errors(kept, refinement.T_weighted, intrinsics, tag_size_mm, ex)
        weighted_px = float(np.sqrt(np.mean(weighted**2)))
    verdict = quality_verdict(
        [s for s, u in zip(samples, used, strict=True) if u],
        rot[used],
        trans[used],
        outliers[used],
        # the weighted fit's: the refined pose fits the corners only with its nuisance parameters
        reprojection_px=weighted_px if refinement is not None else reprojection.get("refined"),
        stale=stale,
        systematic=systematic,
    )
    if drop_outliers and np.any(outliers):
        dropped = [s.index for s, o in zip(samples, outliers, strict=True) if o]
        verdict.append(Finding("outlier", f"dropped {len(dropped)} outlier(s): samples {dropped}"))
    return CalibrationResult(
        T_base_camera=estimates[method],
        method=method,
        estimates=estimates,
        samples=samples,
        used=used,
        per_sample=per_sample,
        rotation_deg=rot,
        translation_mm=trans,
        outliers=outliers,
        reprojection_px=reprojection,
        verdict=verdict,
        uncertainty=uncertainty,
        floor=refinement.floor if refinement else None,
        refinement=refinement,
        facts=dict(facts or {}),
    )


def _frame_means(samples: list[Sample], frames: Sequence[Any]) -> tuple[list[Sample], list[np.ndarray]]:
    """Each sample with its frames' mean corners, and the frames as arrays (k_i, 4, 2)."""
    if len(frames) != len(samples):
        raise ArmstrongError(f"{len(frames)} sets of frames for {len(samples)} samples: give one per sample")
    arrays = [np.asarray(f, dtype=float).reshape(-1, 4, 2) for f in frames]
    return [replace(s, corners_px=f.mean(axis=0)) for s, f in zip(samples, arrays, strict=True)], arrays


def _stale_frames(
    samples: list[Sample],
    outliers: np.ndarray,
    fit: Refinement,
    intrinsics: Intrinsics,
    tag_size_mm: float,
    ex: Exercises,
) -> list[int]:
    """Indexes of flagged samples whose corners fit the previous sample's arm pose (a stale frame).

    Both fits use the refined camera pose, so systematic errors weigh alike: a stale sample fits
    the previous pose about as well as a typical sample fits its own (within 10x), and far
    better (10x) than its own.
    """
    own = predicted_chi2(samples, fit, samples, intrinsics, tag_size_mm, ex)
    typical = float(np.median(own))
    stale = []
    for i in np.flatnonzero(outliers):
        if i == 0:
            continue
        previous = predicted_chi2([samples[i]], fit, [samples[i - 1]], intrinsics, tag_size_mm, ex)[0]
        if previous < 10.0 * typical and previous < own[i] / 10.0:
            stale.append(samples[i].index)
    return stale


def calibrate_file(path: str | os.PathLike[str], **kwargs: Any) -> CalibrationResult:
    """Re-solve a calibration offline from a sample file (intrinsics and tag size from its header).

    Keyword arguments go to :func:`calibrate`.
    """
    log = read_samples(path)
    kwargs.setdefault("facts", log.facts)
    kwargs.setdefault("intrinsics", log.intrinsics)
    kwargs.setdefault("tag_size_mm", float(log.header["tag_size_mm"]))
    return calibrate(log.samples, **kwargs)


def naive_average_failure_case(n: int = 10, spread_deg: float = 2.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample estimates on which the workshop's Euler-angle average fails.

    A camera looking straight down has a roll of 180 degrees about x. Small noise puts
    some samples' roll at +179 deg and others at -179 deg; their mean, about 0, is a camera
    looking *up*. The rotation mean (:func:`armstrong.transforms.mean_transform`) is unmoved.

    Parameters
    ----------
    n : int
        How many samples.
    spread_deg : float
        Noise on each angle (standard deviation, degrees).
    seed : int

    Returns
    -------
    transforms : numpy.ndarray, shape (n, 4, 4)
        Noisy per-sample ``T_base_camera`` (mm).
    T_true : numpy.ndarray, shape (4, 4)
        What they scatter around.

    Examples
    --------
    >>> from armstrong.exercises import load
    >>> from armstrong.transforms import rotation_error_deg
    >>> Ts, T_true = naive_average_failure_case()
    >>> rotation_error_deg(load("solutions").average_transforms(list(Ts)), T_true) > 90
    True
    >>> rotation_error_deg(mean_transform(Ts), T_true) < 2
    True
    """
    rng = np.random.default_rng(seed)
    T_true = make_transform(rot_x(180.0, deg=True), [250.0, 0.0, 450.0])
    out = []
    for _ in range(n):
        noise = rotation_from_axis_angle(rng.normal(0.0, np.deg2rad(spread_deg), 3))
        out.append(make_transform(T_true[:3, :3] @ noise, T_true[:3, 3] + rng.normal(0.0, 1.0, 3)))
    return np.array(out), T_true
