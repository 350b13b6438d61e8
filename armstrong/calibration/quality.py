"""Quality: per-sample residuals, outliers and the verdict (a list of :class:`Finding`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from armstrong.calibration.samples import Sample
from armstrong.transforms import as_transform, rotation_error_deg

#: Verdict thresholds: below these a calibration is called weak (see :func:`quality_verdict`).
MIN_SAMPLES = 8
MIN_R_SPAN_DEG = 30.0
MIN_POSITION_SPAN_MM = 60.0
MAX_MEDIAN_ROTATION_DEG = 1.5
MAX_MEDIAN_TRANSLATION_MM = 10.0
MAX_REPROJECTION_PX = 2.0
#: A residual is an outlier when it exceeds median + OUTLIER_K * 1.4826 * MAD. Residuals are
#: norms of 3D errors (skewed to the right), so the usual 3.5 would flag a sample in one set
#: of 15 in ten on pure noise; 5 flags about one in forty and still catches an 8-sigma error.
OUTLIER_K = 5.0
#: With corner reprojections: a sample is an outlier when its weighted squared error, over the
#: median sample's scale, exceeds chi-square(8 dof)'s 99.9 % point (1.5 % false alarms in 15).
CHI2_OUTLIER = 26.12
#: The data must show a tolerance-sized error this clearly (estimate / its sigma) to be named ...
SIGNIFICANT = 3.0
#: ... and be at least this large (beyond what a careful lab has anyway).
PRACTICAL = {
    # a focal length off by f moves the weighted fit's camera along its view by f times the tags'
    # distance (at most 600 mm; 300-430 mm on average on the kit's rigs): 2 mm / 600 mm, issue #20's
    # budget. With depth images the refined estimate frees the focal length, named or not (docs/methods.md)
    "focal": 0.0033,
    "ppx": 4.0,
    "ppy": 4.0,
    "mount_x": 1.5,
    "mount_y": 1.5,
    "tag_scale": 0.012,
    "j2_offset": 0.2,
    "j3_offset": 0.2,
    "r_offset": 0.5,
    "link_lengths": 0.005,
    # 10 % of the reported k1 (-0.0565): about 0.6 px at the image's edge at 1280x720
    "k1": 0.0057,
}
#: The tag's distance by depth against by its pose: a difference beyond this (fraction) is named.
MAX_SCALE_MISMATCH = 0.018
#: Codes a verdict entry may carry (docs/conventions.md).
CODES = ("scale", "intrinsics", "mount", "arm_accuracy", "outlier", "stale_frame", "too_few", "spread", "residuals")


class Finding(str):
    """One verdict entry: a message (it is the ``str``) with a machine-readable ``code``.

    Examples
    --------
    >>> f = Finding("too_few", "too few samples: 3 (collect at least 8)")
    >>> f.code, f.startswith("too few")
    ('too_few', True)
    >>> f.as_dict()["code"]
    'too_few'
    """

    code: str

    def __new__(cls, code: str, message: str) -> Finding:
        if code not in CODES:
            raise ValueError(f"unknown verdict code {code!r}; one of {', '.join(CODES)}")
        self = super().__new__(cls, message)
        self.code = code
        return self

    @property
    def message(self) -> str:
        return str(self)

    def as_dict(self) -> dict[str, str]:
        """``{"code", "message"}``, as the files and ``demo --json`` carry it."""
        return {"code": self.code, "message": str(self)}


def chi2_outliers(chi2: ArrayLike) -> np.ndarray:
    """Flag samples whose weighted squared reprojection error stands out (8 coordinates per sample).

    The scale is the median sample's (systematic errors inflate every sample alike), so a
    sample is flagged when ``chi2 / max(1, median / 7.34) > CHI2_OUTLIER``.

    Examples
    --------
    >>> chi2_outliers([7, 9, 6, 8, 300]).tolist()
    [False, False, False, False, True]
    """
    x = np.asarray(chi2, dtype=float)
    if x.size == 0:
        return np.zeros(0, dtype=bool)
    scale = max(1.0, float(np.median(x)) / 7.34)
    return x / scale > CHI2_OUTLIER


def depth_scale_ratio(samples: Sequence[Sample]) -> float:
    """Median over samples of the tag's depth (depth image) over its distance from its pose; NaN if unknown.

    The detector's distance scales with the tag size it is told and the focal length; the
    depth image's does not. A ratio of 1.03 means the poses put the tag 3 % too near.

    Examples
    --------
    >>> depth_scale_ratio([])
    nan
    """
    ratios = [s.tag_depth_mm / (1000.0 * s.pose_t_m[2]) for s in samples if np.isfinite(s.tag_depth_mm)]
    return float(np.median(ratios)) if len(ratios) >= 3 else float("nan")


def _named(nuisance: dict[str, tuple[float, float]], name: str) -> bool:
    value, sigma = nuisance.get(name, (0.0, np.inf))
    return abs(value) > max(SIGNIFICANT * sigma, PRACTICAL[name])


def systematic_findings(nuisance: dict[str, tuple[float, float]], scale_ratio: float = float("nan")) -> list[Finding]:
    """What the diagnostic fit and the depth check show beyond a careful lab's tolerances.

    Parameters
    ----------
    nuisance : dict of str to (estimate, sigma)
        From :class:`armstrong.calibration.refinement.Refinement`.
    scale_ratio : float
        :func:`depth_scale_ratio`.

    Examples
    --------
    >>> [f.code for f in systematic_findings({"mount_x": (5.0, 0.2)})]
    ['mount']
    """
    nuisance = {name: nuisance.get(name, (0.0, np.inf)) for name in (*PRACTICAL, "mount_z", "tag_tilt")}
    found: list[Finding] = []
    focal, _ = nuisance["focal"]
    if any(_named(nuisance, n) for n in ("focal", "ppx", "ppy", "k1")):
        dx, dy, k1 = nuisance["ppx"][0], nuisance["ppy"][0], nuisance["k1"][0]
        found.append(
            Finding(
                "intrinsics",
                f"the camera's intrinsics look off: the corners fit best with the focal length {100 * focal:+.1f} %, "
                f"the principal point moved by ({dx:+.1f}, {dy:+.1f}) px and the lens's k1 off by {k1:+.4f}. "
                "Recalibrate the camera (Intel's on-chip calibration, or a chessboard) and read the intrinsics "
                "and the lens model from the device, not by hand",
            )
        )
    tag_scale, _ = nuisance.get("tag_scale", (0.0, np.inf))
    mismatch = scale_ratio / (1.0 + focal) - 1.0 if np.isfinite(scale_ratio) else 0.0
    if _named(nuisance, "tag_scale") or abs(mismatch) > MAX_SCALE_MISMATCH:
        seen = f"the depth image puts the tag {100 * mismatch:+.1f} % farther than its pose does"
        found.append(
            Finding(
                "scale",
                f"scale: {seen} (corners: tag scale {100 * tag_scale:+.1f} %). The printed tag's black square is "
                "likely not tag_size_mm: measure it with calipers and give that size (or the depth scale is off)",
            )
        )
    if _named(nuisance, "mount_x") or _named(nuisance, "mount_y"):
        mx, my = nuisance["mount_x"][0], nuisance["mount_y"][0]
        found.append(
            Finding(
                "mount",
                f"the tag mount differs from its drawing: the data put the tag ({mx:+.1f}, {my:+.1f}) mm off in the "
                "gripper's x, y. Measure the mount, fix get_gripper_to_tag or the part (its height cannot be seen "
                "this way: it moves every view alike, as the camera's own height would)",
            )
        )
    if any(_named(nuisance, n) for n in ("j2_offset", "j3_offset", "r_offset", "link_lengths")):
        j2, j3, r = (nuisance[n][0] for n in ("j2_offset", "j3_offset", "r_offset"))
        found.append(
            Finding(
                "arm_accuracy",
                f"the arm is not where it reports: zero offsets J2 {j2:+.2f} deg, J3 {j3:+.2f} deg, J4 {r:+.2f} deg "
                f"(links {100 * nuisance['link_lengths'][0]:+.2f} %) fit the corners best. Home the arm again "
                "(its limit switches set the zeros) and keep the samples in the part of the workspace you will use",
            )
        )
    return found


def residuals(transforms: ArrayLike, T_estimate: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """How far each per-sample transform is from an estimate: rotation (deg) and translation (mm).

    Examples
    --------
    >>> from armstrong.transforms import make_transform
    >>> rot, trans = residuals([np.eye(4), make_transform(t=[0, 3, 4])], np.eye(4))
    >>> trans
    array([0., 5.])
    """
    T_estimate = as_transform(T_estimate, "T_estimate")
    Ts = np.asarray(transforms, dtype=float).reshape(-1, 4, 4)
    rot = np.array([rotation_error_deg(T[:3, :3], T_estimate[:3, :3]) for T in Ts])
    trans = np.linalg.norm(Ts[:, :3, 3] - T_estimate[:3, 3], axis=1)
    return rot, trans


def flag_outliers(*values: ArrayLike, k: float = OUTLIER_K, floor: Sequence[float] | None = None) -> np.ndarray:
    """Flag values far above the rest: ``x > median + k * 1.4826 * MAD`` (robust to the outliers themselves).

    Parameters
    ----------
    *values : array_like, each shape (N,)
        Non-negative residuals (e.g. rotation in deg, translation in mm), one entry per sample.
    k : float
        How many robust standard deviations count as far.
    floor : sequence of float, optional
        Per array, the smallest spread to assume (stops a near-zero MAD from flagging noise).

    Returns
    -------
    numpy.ndarray of bool, shape (N,)
        True where any of the arrays flags the sample.

    Examples
    --------
    >>> flag_outliers([1.0, 1.1, 0.9, 1.0, 1.2, 9.0]).tolist()
    [False, False, False, False, False, True]
    """
    flags = None
    for i, value in enumerate(values):
        x = np.asarray(value, dtype=float).reshape(-1)
        median = np.median(x)
        spread = 1.4826 * np.median(np.abs(x - median))
        if floor is not None:
            spread = max(spread, float(floor[i]))
        flagged = x > median + k * max(spread, 1e-12)
        flags = flagged if flags is None else flags | flagged
    return np.zeros(0, dtype=bool) if flags is None else flags


def quality_verdict(
    samples: Sequence[Sample],
    rotation_deg: ArrayLike,
    translation_mm: ArrayLike,
    outliers: ArrayLike,
    *,
    reprojection_px: float | None = None,
    stale: Sequence[int] = (),
    systematic: Sequence[Finding] = (),
) -> list[Finding]:
    """The calibration's weak points, each a :class:`Finding` (code and message); empty: it looks good.

    Checks: enough samples (``too_few``); enough spread in ``r`` and in position
    (``spread``); median residuals and the refinement's reprojection error (``residuals``);
    outliers (``outlier``), stale frames (``stale_frame``, indexes in ``stale``) and the
    ``systematic`` findings (:func:`systematic_findings`).

    Examples
    --------
    >>> quality_verdict([], [], [], [])
    ['too few samples: 0 (collect at least 8)']
    """
    problems: list[Finding] = []
    n = len(samples)
    if n < MIN_SAMPLES:
        problems.append(Finding("too_few", f"too few samples: {n} (collect at least {MIN_SAMPLES})"))
    if n == 0:
        return problems
    r = np.array([s.pose.position.r for s in samples])
    xyz = np.array([s.pose.position[:3] for s in samples])
    if np.ptp(r) < MIN_R_SPAN_DEG:
        problems.append(
            Finding(
                "spread",
                f"too little variation in r: {np.ptp(r):.0f} deg (turn the tag through {MIN_R_SPAN_DEG:.0f}+ deg)",
            )
        )
    span = float(np.max(np.ptp(xyz, axis=0))) if n > 1 else 0.0
    if span < MIN_POSITION_SPAN_MM:
        problems.append(
            Finding(
                "spread",
                f"too little variation in position: {span:.0f} mm (move {MIN_POSITION_SPAN_MM:.0f}+ mm apart)",
            )
        )
    rot, trans = np.asarray(rotation_deg, dtype=float), np.asarray(translation_mm, dtype=float)
    if np.median(rot) > MAX_MEDIAN_ROTATION_DEG or np.median(trans) > MAX_MEDIAN_TRANSLATION_MM:
        problems.append(
            Finding(
                "residuals",
                f"residuals too large: median {np.median(rot):.2f} deg, {np.median(trans):.1f} mm "
                f"(expect under {MAX_MEDIAN_ROTATION_DEG} deg, {MAX_MEDIAN_TRANSLATION_MM} mm): check the tag size, "
                "the tag mount (get_gripper_to_tag) and that the arm stood still for each photo"
                + (
                    "; the flagged samples below pull the average: leave them out (drop_outliers=True)"
                    if np.any(np.asarray(outliers, dtype=bool)) or stale
                    else ""
                ),
            )
        )
    stale = set(stale)
    for sample, is_out, rot_i, trans_i in zip(samples, np.asarray(outliers, dtype=bool), rot, trans, strict=True):
        if sample.index in stale:
            problems.append(
                Finding(
                    "stale_frame",
                    f"sample {sample.index}: its photo shows the tag where the previous pose had it, a stale frame "
                    "(the camera's queue still held a frame from before the move): drop more frames after each move "
                    "(settle_frames) and take this pose again",
                )
            )
        elif is_out:
            problems.append(
                Finding(
                    "outlier",
                    f"sample {sample.index}: residual too large ({rot_i:.2f} deg, {trans_i:.1f} mm), an outlier: "
                    "look at its photo (blur, glare, the tag half hidden?) and take it again or leave it out",
                )
            )
    if reprojection_px is not None and reprojection_px > MAX_REPROJECTION_PX:
        problems.append(
            Finding(
                "residuals",
                f"reprojection error {reprojection_px:.2f} px after refinement "
                f"(expect under {MAX_REPROJECTION_PX} px): the intrinsics, tag size or tag mount may be wrong",
            )
        )
    problems.extend(systematic)
    return problems
