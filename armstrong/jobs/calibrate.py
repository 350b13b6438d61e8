"""``armstrong calibrate FOLDER``: solve a recording, the kit's own or another tool's, and say how good it is.

``--format armstrong`` (the default) reads a folder ``armstrong collect`` (or the students' loop)
wrote, and runs the demos' own call on every frame of each pose: eye-to-hand
:func:`calibrate_eye_to_hand` (:func:`armstrong.calibration.calibrate`: the per-sample chain, the
averages, the refinement on the corners, the verdict and the 95 % bounds), eye-in-hand
(``--eye-in-hand``, or the recording's own header)
:func:`~armstrong.calibration.eye_in_hand.views.calibrate_views` (every solver of
:mod:`armstrong.calibration.eye_in_hand`, its refinement and bounds). Each pose's frames give the
frame noise, and what the fit leaves on their means the per-pose bias (``uncertainty["corner_noise"]``).
The imported formats (one image per view) run every solver and the refinement on their views:

- ``--format visp``: ViSP's hand-eye folders (``data-eye-in-hand``: a chessboard seen by a camera
  on the flange; ``data-eye-to-hand``: an AprilTag on the hand seen by a fixed camera);
- ``--format opencv``: the text files of OpenCV's ``robot_world_hand_eye_calibration`` test data.

On real data the arm's reported poses carry errors the simulator's corners do not: where the corners
are not where the noise is, the pose-space least squares is the estimate and the 95 % bound the
jackknife's over the views (:mod:`armstrong.calibration.eye_in_hand.imported`).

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
    :func:`~armstrong.calibration.eye_in_hand.views.calibrate_views`, the demos' own calls): their
    scatter is the frame noise, and what the fit leaves on their means the per-pose bias, both
    reported in ``uncertainty["corner_noise"]``.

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
                from armstrong.calibration.collect import redetect_tags

                redetect_tags(recording)
            report = _eye_to_hand_recording(recording, utils)
        else:
            report = _eye_in_hand_recording(recording)
    else:
        from armstrong.calibration.eye_in_hand.imported import calibrate_imported
        from armstrong.calibration.importers.opencv import read_opencv
        from armstrong.calibration.importers.visp import read_visp

        data = read_visp(folder) if format == "visp" else read_opencv(folder)
        _agree(data.configuration, eye_in_hand, folder)
        report = calibrate_imported(data, facts={"backend": None, "seed": None, "source": data.source})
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


def _eye_in_hand_recording(recording: Any) -> dict[str, Any]:
    """The eye-in-hand demo's calibration (``calibrate_views``) on a kit recording's views."""
    from armstrong.calibration.eye_in_hand.imported import corner_residual_px
    from armstrong.calibration.eye_in_hand.views import calibrate_views, recording_views
    from armstrong.calibration.tolerances import rig_tolerances

    samples, data = recording_views(recording)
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
        "reprojection_px": {"model": corner_residual_px(data, X, M), "each_view_alone": own_px},
        "facts": recording.facts,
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
