"""``armstrong calibrate FOLDER``: solve a recording, the kit's own or another tool's, and say how good it is.

``--format armstrong`` (the default) reads a folder ``armstrong collect`` (or the students' loop)
wrote, and runs the demos' own call on every frame of each pose: eye-to-hand
:func:`calibrate_eye_to_hand` (:func:`armstrong.calibration.calibrate`: the per-sample chain, the
averages, the refinement on the corners, the verdict and the 95 % bounds), eye-in-hand
(``--eye-in-hand``, or the recording's own header) :func:`calibrate_views` (every solver of
:mod:`armstrong.calibration.eye_in_hand`, its refinement and bounds). Each pose's frames give the
frame noise, and what the fit leaves on their means the per-pose bias (``uncertainty["corner_noise"]``).
The imported formats (one image per view) run every solver and the refinement on their views:

- ``--format visp``: ViSP's hand-eye folders (``data-eye-in-hand``: a chessboard seen by a camera
  on the flange; ``data-eye-to-hand``: an AprilTag on the hand seen by a fixed camera);
- ``--format opencv``: the text files of OpenCV's ``robot_world_hand_eye_calibration`` test data.

On real data the arm's reported poses carry errors the simulator's corners do not: when the
hand-eye model fits the corners much worse than each view fits them alone, the corners are not
where the noise is, so the pose-space least squares (Park and Martin) is the estimate, and the
95 % bound is the spread of the estimate over the views (a jackknife, inflated by Student's t),
not the corner noise's Cramér-Rao bound (which is printed beside it as what it is).

It writes ``calibration.json`` in the folder (or ``--out``) and prints a table; ``--json`` prints
one object with ``configuration``, the transform (``T_base_camera`` or ``T_ee_camera``, 4x4 mm)
and the other unknown (``T_ee_tag`` or ``T_base_target``), ``uncertainty``, ``verdict``,
``residuals`` and ``reprojection_px``.

Examples::

    armstrong calibrate session-1
    armstrong calibrate ../shared/data/visp-eye-in-hand --format visp --json
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from armstrong.errors import ArmstrongError, CalibrationFileError
from armstrong.jobs.report import json_safe

FORMATS = ("armstrong", "visp", "opencv")
#: The hand-eye model's corner noise beyond this many times each view's own fit's (both with their
#: unknowns discounted): the corners are not where the noise is (the arm's poses are), and the
#: refinement's weights do not hold.
ARM_NOISE_RATIO = 3.0
#: 95 % of a 3D error's length lies within this many times its RMS (chi with 3 degrees of freedom).
CONFIDENCE_95 = float(np.sqrt(7.815 / 3.0))


def calibrate_recording(
    folder: str | os.PathLike[str],
    *,
    format: str = "armstrong",
    eye_in_hand: bool | None = None,
    out: str | os.PathLike[str] | None = None,
    utils: str | os.PathLike[str] = "auto",
    redetect: bool = False,
) -> dict[str, Any]:
    """Calibrate from a recording; writes the calibration file and returns the report (see the module doc).

    Parameters
    ----------
    folder : path-like
        The recording (or ViSP's folder, or the folder of OpenCV's text files).
    format : str
        ``"armstrong"``, ``"visp"`` or ``"opencv"``.
    eye_in_hand : bool, optional
        Must agree with the recording when given (an armstrong recording says which it is).
    out : path-like, optional
        The calibration file, or a folder (existing, or ending in ``/``) to write ``calibration.json``
        in (default the recording's folder; for read-only data give another).
    utils : str or path-like
        Whose exercises the eye-to-hand chain uses (as ``armstrong demo --utils``).
    redetect : bool
        A kit recording: find the tag again in every frame's colour image instead of using the
        detections saved with it (e.g. after changing the detector's settings).

    Every frame of each pose goes to the fit (eye-to-hand: :func:`calibrate_eye_to_hand`; eye-in-hand:
    :func:`calibrate_views`, the demos' own calls): their scatter is the frame noise, and what the fit
    leaves on their means the per-pose bias, both reported in ``uncertainty["corner_noise"]``.

    Raises
    ------
    ArmstrongError
        An unknown format, a configuration that disagrees, unreadable files or an unwritable
        calibration file (saying which).

    Examples
    --------
    >>> import tempfile
    >>> calibrate_recording(tempfile.mkdtemp())
    Traceback (most recent call last):
    ...
    armstrong.errors.CalibrationFileError: no recording at ...: record one with armstrong collect --out ...
    """
    if format not in FORMATS:
        raise ArmstrongError(f"--format {format}: one of {', '.join(FORMATS)}")
    folder = Path(folder)
    if format == "armstrong":
        from armstrong.calibration.recording import read_recording

        recording = read_recording(folder)
        _agree(recording.configuration, eye_in_hand, folder)
        if recording.configuration == "eye_to_hand":
            if redetect:
                _redetect(recording)
            report = _eye_to_hand_recording(recording, utils)
        else:
            report = _eye_in_hand_recording(recording)
    else:
        from armstrong.calibration.importers.opencv import read_opencv
        from armstrong.calibration.importers.visp import read_visp

        data = read_visp(folder) if format == "visp" else read_opencv(folder)
        _agree(data.configuration, eye_in_hand, folder)
        report = _hand_eye(data, facts={"backend": None, "seed": None, "source": data.source})
    report["format"] = format
    target = Path(out) if out is not None else (folder if folder.is_dir() else folder.parent)
    if target.is_dir() or str(out).endswith(("/", os.sep)):  # a folder (the default, or --out DIR/): the file in it
        target = target / "calibration.json"
    report["files"] = {"calibration": str(_write_calibration(target, report))}
    return report


def _agree(configuration: str, eye_in_hand: bool | None, folder: Path) -> None:
    if eye_in_hand is not None and (configuration == "eye_in_hand") != bool(eye_in_hand):
        flag = "--eye-in-hand" if eye_in_hand else "no --eye-in-hand"
        raise ArmstrongError(f"{folder} holds an {configuration.replace('_', '-')} session, but {flag} was given")


def calibrate_eye_to_hand(recording: Any, ex: Any, **options: Any) -> Any:
    """Eye-to-hand: :func:`armstrong.calibration.calibrate` on a recording, every frame of each pose.

    The one call ``armstrong demo`` and ``armstrong calibrate`` make: the samples, the header's
    intrinsics and tag size, the rig's facts, and each pose's frames (``frames=``), whose scatter
    is the frame noise and the rest of what the fit leaves on their means the per-pose bias.

    Parameters
    ----------
    recording : armstrong.calibration.Recording
    ex : Exercises
        Whose chain (:func:`armstrong.exercises.load_on_rig`).
    **options
        ``drop_outliers``, ``refine_estimate`` (as :func:`~armstrong.calibration.calibrate`).

    Returns
    -------
    armstrong.calibration.CalibrationResult

    Examples
    --------
    >>> import tempfile
    >>> from armstrong.calibration import read_recording
    >>> from armstrong.exercises import load_on_rig
    >>> from armstrong.jobs.collect import collect
    >>> folder = collect(tempfile.mkdtemp(), samples=4, frames=2, seed=0, progress=False)["folder"]
    >>> result = calibrate_eye_to_hand(read_recording(folder), load_on_rig("solutions", 0))
    >>> round(result.refinement.noise.frames, 6), bool(result.refinement.noise.frame_px[0] > 0)
    (2.0, True)
    """
    from armstrong.calibration import calibrate

    return calibrate(
        recording.samples,
        intrinsics=recording.intrinsics,
        tag_size_mm=float(recording.header["tag_size_mm"]),
        ex=ex,
        facts=recording.facts,
        frames=recording.sample_frames(),
        **options,
    )


def _eye_to_hand_recording(recording: Any, utils: Any) -> dict[str, Any]:
    """The demo's calibration on the recording's samples (the same call, the same exercises)."""
    from armstrong.exercises import load_on_rig

    facts = recording.facts  # a simulated session's seed: the reference solutions get that rig's mount
    ex = load_on_rig(utils, facts.get("seed") if facts.get("backend") == "sim" else None)
    result = calibrate_eye_to_hand(recording, ex)
    noise = result.refinement.noise if result.refinement is not None else None
    uncertainty = None
    if result.uncertainty is not None:
        uncertainty = {**result.uncertainty, "corner_noise": noise.as_dict() if noise is not None else None}
    return {
        "configuration": "eye_to_hand",
        "method": result.method,
        "samples": result.samples_used,
        "T_base_camera": np.asarray(result.T_base_camera).tolist(),
        "T_ee_tag": np.asarray(ex.get_gripper_to_tag()).tolist(),
        "estimates": {name: np.asarray(T).tolist() for name, T in result.estimates.items()},
        "uncertainty": uncertainty,
        "uncertainty_kind": "least-squares covariance at the noise the frames and residuals show (frame noise over "
        "each pose's frames, per-pose corner bias, the arm's pose error) plus the lab's tolerances; rotation and "
        "translation together at 95 %",
        "floor": result.floor,
        "verdict": [v.as_dict() for v in result.verdict],
        "residuals": {
            "rotation_deg": [float(v) for v in result.rotation_deg],
            "translation_mm": [float(v) for v in result.translation_mm],
        },
        "reprojection_px": result.reprojection_px,
        "facts": result.facts,
    }


def _redetect(recording: Any) -> None:
    """Find the tag again in every saved colour image: each pose's frames, and its sample from the first.

    A frame without an image keeps its saved detection (a pose without images is kept as saved).
    """
    from dataclasses import replace

    from armstrong.calibration.collect import DetectedTag
    from armstrong.markers.apriltag import find_tag

    header = recording.header
    for n, sample in enumerate(recording.samples):
        paths = recording.images.get(sample.index, {}).get("color", [])
        frames = recording.frames.get(sample.index, [])
        first = None
        for k, frame in enumerate(frames):
            if k >= len(paths) or not paths[k]:
                continue
            image = recording.load_color(sample.index, k)
            tag = DetectedTag(
                find_tag(image, recording.intrinsics, header["tag_size_mm"], header["tag_id"], header["tag_family"])
            )
            frames[k] = {
                **frame,
                "corners_px": tag.corners_px.tolist(),
                "pose_R": np.asarray(tag.pose_R).tolist(),
                "pose_t_m": tag.pose_t.reshape(3).tolist(),
            }
            first = tag if k == 0 else first
        if first is not None:
            tag = first
            recording.samples[n] = replace(
                sample,
                pose_R=tag.pose_R,
                pose_t_m=tag.pose_t.reshape(3),
                corners_px=tag.corners_px,
                center_px=tag.center_px,
                decision_margin=tag.decision_margin,
                pose_err=tag.pose_err,
            )


def _recording_data(recording: Any) -> tuple[Any, Any]:
    """An eye-in-hand recording's views: as the demo's :class:`~armstrong.sim.eye_in_hand.Samples` (every frame's
    corners, one solvePnP on their mean, as ``measure_marker`` does), and as importer data (the means)."""
    from armstrong.calibration.importers import Imported
    from armstrong.markers.pose import marker_corners_mm, pose_from_corners, reprojection_rms_px
    from armstrong.sim.eye_in_hand import Samples

    size = float(recording.header["tag_size_mm"])
    intrinsics = recording.intrinsics
    E, C, frames, seen, rms = [], [], [], [], []
    for view in recording.views:
        corners = recording.frame_corners(int(view["index"]))
        E.append(np.asarray(view["T_base_ee"], dtype=float))
        C.append(pose_from_corners(corners.mean(axis=0), size, intrinsics))
        frames.append(corners)
        seen.append(corners.mean(axis=0))
        rms.append(reprojection_rms_px(C[-1], seen[-1], size, intrinsics))
    if len(E) < 3:
        raise ArmstrongError(f"{recording.folder}: {len(E)} views saw the marker; at least 3 are needed")
    nan = np.full((4, 4), np.nan)
    samples = Samples(E, C, frames, intrinsics, size, nan, nan, float("nan"))
    return samples, Imported(
        "eye_in_hand", E, C, intrinsics, size, rms, marker_corners_mm(size), seen, source="armstrong"
    )


def calibrate_views(samples: Any, *, tolerances: dict[str, float] | None = None) -> dict[str, Any]:
    """Eye-in-hand: every solver, the refinement and its bounds on one session's views, every frame of each.

    The one call ``armstrong demo --eye-in-hand`` and ``armstrong calibrate`` (on the kit's eye-in-hand
    recordings) make: :func:`~armstrong.calibration.eye_in_hand.refine`, then
    :func:`~armstrong.calibration.eye_in_hand.bounds`, whose noise model takes the frame noise from the
    scatter of each pose's frames and fits the per-pose bias (never divided by the frames) and the
    flange's pose error to what the fit leaves on their means.

    Parameters
    ----------
    samples : armstrong.sim.eye_in_hand.Samples
        ``corners_px[i]`` every frame's corners at pose ``i``, (k_i, 4, 2); ``noise_px`` is set here
        (the fitted noise of a pose's mean corners, px).
    tolerances : dict, optional
        The rig's tolerances for the bounds (:func:`armstrong.calibration.tolerances.rig_tolerances`).

    Returns
    -------
    dict
        ``T_ee_camera``, ``T_base_marker`` (4x4 mm), ``estimates`` (per method), ``bounds`` (what
        :func:`~armstrong.calibration.eye_in_hand.bounds` returns), ``floor`` (its RMS and
        ``corner_noise_px``), ``residuals`` (per view, ``E X C`` against the marker: ``rotation_deg``,
        ``translation_mm``) and ``verdict`` (``[{"code", "message"}]``).

    Examples
    --------
    >>> from armstrong.sim.eye_in_hand import synthetic_samples
    >>> views = calibrate_views(synthetic_samples(8, noise_px=0.3, bias_px=0.1, detections_per_pose=3, seed=1))
    >>> round(views["bounds"]["noise"].frames, 6), [v["code"] for v in views["verdict"]]
    (3.0, [])
    """
    from armstrong.calibration import eye_in_hand as eih
    from armstrong.transforms import pose_error

    X, M = eih.refine(samples)
    estimates = eih.solve_all(samples, skip=("refined",))  # three_pose: once notebook 09's exercise is written
    estimates["refined"] = X
    fit = eih.bounds(samples, X, M, tolerances=tolerances)
    samples.noise_px = fit["noise"].pose_px
    pairs = zip(samples.T_base_ee, samples.T_camera_marker, strict=True)
    per_view = [pose_error(E @ X @ C, M) for E, C in pairs]
    return {
        "T_ee_camera": X,
        "T_base_marker": M,
        "estimates": estimates,
        "bounds": fit,
        "floor": {**fit["rms"], "corner_noise_px": samples.noise_px},
        "residuals": {"rotation_deg": [r for r, _ in per_view], "translation_mm": [t for _, t in per_view]},
        "verdict": _views_verdict(len(per_view), samples.noise_px),
    }


def _views_verdict(poses: int, corner_noise_px: float) -> list[dict[str, str]]:
    """What to improve, as the eye-to-hand verdict says it: ``{"code", "message"}`` items."""
    verdict = []
    if poses < 6:
        verdict.append({"code": "too_few", "message": f"only {poses} poses: use 10 or more, tilted different ways"})
    if corner_noise_px > 1.0:
        verdict.append(
            {
                "code": "residuals",
                "message": f"the corners fit to {corner_noise_px:.1f} px only: "
                "check the marker is flat and the lighting even",
            }
        )
    return verdict


def _eye_in_hand_recording(recording: Any) -> dict[str, Any]:
    """The eye-in-hand demo's calibration (:func:`calibrate_views`) on a kit recording's views."""
    from armstrong.calibration.tolerances import rig_tolerances

    samples, data = _recording_data(recording)
    views = calibrate_views(samples, tolerances=rig_tolerances(recording.facts))
    X, M, fit = views["T_ee_camera"], views["T_base_marker"], views["bounds"]
    own_px = float(np.sqrt(np.mean(np.square(data.corner_rms_px))))
    return {
        "configuration": "eye_in_hand",
        "method": "refined",
        "samples": len(samples.T_base_ee),
        "T_ee_camera": X.tolist(),
        "T_base_target": M.tolist(),
        "estimates": {k: np.asarray(v).tolist() for k, v in views["estimates"].items()},
        "uncertainty": {**fit["uncertainty"], "corner_noise": fit["noise"].as_dict()},
        "uncertainty_kind": "least-squares covariance at the noise the frames and residuals show (frame noise over "
        "each pose's frames, per-pose corner bias, the flange's pose error) plus the intrinsics at the lab's "
        "tolerances; rotation and translation together at 95 %",
        "floor": views["floor"],
        "floor_kind": "least-squares covariance at that noise, the intrinsics left out (RMS)",
        "arm": fit["arm"],
        "verdict": views["verdict"],
        "residuals": views["residuals"],
        "reprojection_px": {"model": _corner_residual(data, X, M), "each_view_alone": own_px},
        "facts": recording.facts,
    }


def _hand_eye(data: Any, *, facts: dict[str, Any]) -> dict[str, Any]:
    """Every solver, the refinement, the corner residual and the bounds on importer data."""
    from armstrong.calibration import eye_in_hand as eih
    from armstrong.calibration.importers import virtual_samples
    from armstrong.transforms import make_transform, pose_error

    samples = virtual_samples(data)
    X_refined, M_refined = eih.refine(samples, apparent_scale=data.apparent_scale)
    estimates = {name: eih.solve(samples, name) for name in eih.METHODS if name != "refined"}
    estimates["refined"] = X_refined
    samples.noise_px = eih.corner_noise_px(samples, X_refined, M_refined)
    samples.T_ee_camera_true, samples.T_base_marker_true = X_refined, M_refined  # the bound at the estimate
    floor = {**eih.cramer_rao_bound(samples), "corner_noise_px": samples.noise_px}
    X_ls, M_ls = _least_squares(samples)
    model_px = _corner_residual(data, X_refined, M_refined)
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


def _least_squares(samples: Any) -> tuple[np.ndarray, np.ndarray]:
    from armstrong.methods import axxb

    return axxb.eye_in_hand(samples.T_base_ee, samples.T_camera_marker)


def _corner_residual(data: Any, X: np.ndarray, M_centred: np.ndarray) -> float:
    """RMS (px) of every detected corner against the hand-eye model's prediction (NaN without images)."""
    from armstrong.calibration.importers import eye_to_hand_as_eye_in_hand, pinhole
    from armstrong.camera import project_points
    from armstrong.transforms import invert, make_transform, transform_points

    if not data.corners_px or data.target_points_mm is None:
        return float("nan")
    M = M_centred @ make_transform(None, -np.asarray(data.target_centre_mm, dtype=float))
    E = data.T_base_ee if data.configuration == "eye_in_hand" else eye_to_hand_as_eye_in_hand(data.T_base_ee)
    squares = []
    for T, uv in zip(E, data.corners_px, strict=True):
        predicted = project_points(pinhole(data.intrinsics), transform_points(invert(T @ X) @ M, data.target_points_mm))
        squares.append(np.sum((predicted - uv) ** 2, axis=1))
    return float(np.sqrt(np.mean(np.concatenate(squares))))


def _jackknife_95(samples: Any, method: str, X_full: np.ndarray, apparent_scale: bool) -> dict[str, float]:
    """95 % bounds of ``X``'s error from leave-one-view-out refits (each view's bias counts once)."""
    from scipy import stats

    from armstrong.calibration import eye_in_hand as eih
    from armstrong.sim.eye_in_hand import Samples
    from armstrong.transforms import axis_angle_from_rotation

    n = len(samples.T_base_ee)
    deltas = []
    for k in range(n):
        keep = [i for i in range(n) if i != k]
        part = Samples(
            [samples.T_base_ee[i] for i in keep],
            [samples.T_camera_marker[i] for i in keep],
            [samples.corners_px[i] for i in keep],
            samples.intrinsics,
            samples.marker_size_mm,
            samples.T_ee_camera_true,
            samples.T_base_marker_true,
            samples.noise_px,
        )
        X_k = (
            _least_squares(part)[0]
            if method == "least_squares"
            else eih.refine(part, X_full, apparent_scale=apparent_scale)[0]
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


def _write_calibration(path: Path, report: dict[str, Any]) -> Path:
    """The calibration file, written atomically (the kit's format; eye-to-hand loads with ``load_calibration``)."""
    from armstrong.calibration.samples import CALIBRATION_FORMAT, FORMAT_VERSION, _now_iso

    record = {"format": CALIBRATION_FORMAT, "version": FORMAT_VERSION, "units": "mm", "created": _now_iso()}
    record.update(json_safe({k: v for k, v in report.items() if k != "files"}))
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            json.dump(record, handle, indent=2, allow_nan=False)
            handle.write("\n")
        os.replace(tmp, path)
    except OSError as exc:  # a read-only folder (public data), a file where a folder should be
        raise CalibrationFileError(
            f"could not write the calibration file {path} ({exc.strerror or exc}): give --out a file or folder "
            "you can write to"
        ) from None
    return path


def format_report(report: dict[str, Any]) -> str:
    """The report as a table for a terminal."""
    from armstrong.transforms import pose_error

    key = "T_ee_camera" if report["configuration"] == "eye_in_hand" else "T_base_camera"
    chosen = np.asarray(report[key])
    lines = [
        f"{report['configuration'].replace('_', '-')} calibration from {report['samples']} views "
        f"({report['format']} format): {key} by {report['method']}",
        np.array2string(chosen, precision=3, suppress_small=True),
        "",
        f"  {'method':<20}{'rotation (deg)':>16}{'translation (mm)':>18}   (from the estimate)",
    ]
    for name, T in report["estimates"].items():
        T = np.asarray(T, dtype=float)
        if np.all(np.isfinite(T)):
            r, t = pose_error(T, chosen)
            lines.append(f"  {name:<20}{r:>16.3f}{t:>18.2f}")
        else:
            lines.append(f"  {name:<20}{'no answer':>16}")
    for name, T in report.get("published", {}).items():
        r, t = pose_error(np.asarray(T), chosen)
        lines.append(f"  {'published ' + name:<20}{r:>16.3f}{t:>18.2f}")
    bound = report.get("uncertainty")
    if bound:
        lines.append(
            f"  95 % bound: {bound['rotation_deg']:.3f} deg, {bound['translation_mm']:.2f} mm "
            f"({report['uncertainty_kind']})"
        )
    noise = (bound or {}).get("corner_noise")
    if noise and np.isfinite(noise["frame_px"]):
        lines.append(
            f"  corner noise: {noise['frame_px']:.3f} px frame to frame, {noise['bias_px']:.3f} px per-pose bias "
            f"({noise['frames']:.3g} frames per pose)"
        )
    elif noise:
        lines.append(
            f"  corner noise: {noise['bias_px']:.3f} px per pose (one frame each: not split into frame and bias)"
        )
    floor = report.get("floor")
    if floor:
        lines.append(f"  floor: {floor['rotation_deg']:.3f} deg, {floor['translation_mm']:.2f} mm")
    lines.append("  reprojection (px): " + ", ".join(f"{k} {v:.2f}" for k, v in report["reprojection_px"].items()))
    lines += ["", "verdict: " + ("looks good" if not report["verdict"] else "")]
    lines += [f"  [{v['code']}] {v['message']}" for v in report["verdict"]]
    lines.append("files: " + ", ".join(report["files"].values()))
    return "\n".join(lines)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``armstrong calibrate`` (those of :func:`calibrate_recording`)."""
    parser.add_argument("folder", help="the recording (or ViSP's data folder, or OpenCV's text files' folder)")
    parser.add_argument("--format", choices=FORMATS, default="armstrong", help="whose layout (default armstrong)")
    parser.add_argument(
        "--eye-in-hand", action="store_true", default=None, help="the data are eye-in-hand (checked against the files)"
    )
    parser.add_argument(
        "--out", default=None, help="the calibration file, or a folder for calibration.json (default: FOLDER's)"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    parser.add_argument("--utils", default="auto", help="whose exercises the eye-to-hand chain uses (as demo)")
    parser.add_argument(
        "--redetect", action="store_true", help="find the tag again in the recorded images (the kit's recordings)"
    )


def run(args: argparse.Namespace) -> int:
    """``armstrong calibrate``: run :func:`calibrate_recording` and print its report."""
    report = calibrate_recording(
        args.folder,
        format=args.format,
        eye_in_hand=args.eye_in_hand,
        out=args.out,
        utils=args.utils,
        redetect=args.redetect,
    )
    print(json.dumps(json_safe(report), allow_nan=False) if args.json else format_report(report))
    return 0
