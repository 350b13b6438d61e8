"""ViSP's hand-eye data folders, read as ViSP's tutorials lay them out (``armstrong calibrate --format visp``).

The layout (ViSP, ``doc/tutorial/calibration/tutorial-calibration-extrinsic-eye-in-hand.dox`` and
``...-eye-to-hand.dox``; ``apps/calibration/hand-eye/data-eye-in-hand`` and ``data-eye-to-hand``):

- ``<prefix>pose_rPe_<N>.yaml``: the end-effector's pose in the robot frame, a ``vpPoseVector``
  (``tx ty tz`` metres, then θu, axis times angle, radians) as a 6x1 YAML matrix;
- ``<prefix>image-<N>.png``: the image taken there;
- ``*.xml``: the intrinsics in ``vpXmlParserCamera``'s format (``px``, ``py``, ``u0``, ``v0`` and,
  for ``perspectiveProjWithDistortion``, ``kud``: undistorted to distorted);
- ``chessboard-data.txt`` (eye-in-hand: ``9 x 6`` inner corners, ``square size: 0.0236 m``) or
  ``apriltag-data.txt`` (eye-to-hand: a 36h11 tag on the hand, ``size: 0.048 m``).

Frames (ViSP's names): r the robot base, e the end-effector, c the camera, o the target. The
chessboard's frame is ViSP's ``visp-compute-chessboard-poses.cpp`` one (``calcChessboardCorners``:
corner ``(i, j)`` at ``(j * square, i * square, 0)``, OpenCV's corner order), so ``rMo`` compares
with ViSP's; the corners are found as ViSP finds them (``cv::findChessboardCorners`` with adaptive
threshold, fast check and normalisation, then ``cv::cornerSubPix`` 11x11, 30 iterations or 0.1).
ViSP's ``kud`` model is ``u = u0 + px x (1 + kud r^2)`` (``vpCameraParameters``), Brown-Conrady's k1.
"""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from armstrong.calibration.importers import Imported
from armstrong.camera import Intrinsics, undistort_pixels
from armstrong.errors import CalibrationFileError, ImageError
from armstrong.transforms import make_transform, rotation_from_axis_angle

__all__ = [
    "read_pose_vector",
    "write_pose_vector",
    "read_camera_xml",
    "write_camera_xml",
    "read_target_file",
    "chessboard_points_mm",
    "detect_chessboard",
    "read_visp",
]

_IMAGE = re.compile(r"^(.*)image-(\d+)\.png$")
_POSE = re.compile(r"^(.*)pose_rPe_(\d+)\.yaml$")


def read_pose_vector(path: str | os.PathLike[str]) -> np.ndarray:
    """A ``vpPoseVector`` YAML file as a 4x4 transform (mm).

    Raises
    ------
    CalibrationFileError
        Not six numbers after ``data:``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "pose.yaml"
    >>> write_pose_vector(path, make_transform(None, [100.0, 0.0, 50.0]))
    >>> read_pose_vector(path)[:3, 3]
    array([100.,   0.,  50.])
    """
    text = Path(path).read_text(encoding="utf-8", errors="replace")
    body = text.split("data:", 1)[1] if "data:" in text else ""
    numbers = [float(v) for v in re.findall(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?", body)]
    if len(numbers) != 6:
        raise CalibrationFileError(
            f"{path}: a vpPoseVector has 6 numbers after 'data:' (tx ty tz in m, θu in rad), found {len(numbers)}"
        )
    t_m, theta_u = np.array(numbers[:3]), np.array(numbers[3:])
    return make_transform(rotation_from_axis_angle(theta_u), t_m * 1000.0)


def write_pose_vector(path: str | os.PathLike[str], T: np.ndarray) -> None:
    """Write a 4x4 transform (mm) as ViSP's ``vpPoseVector::saveYAML`` does (metres, θu radians)."""
    from armstrong.transforms import axis_angle_from_rotation

    T = np.asarray(T, dtype=float)
    values = [*(T[:3, 3] / 1000.0), *axis_angle_from_rotation(T[:3, :3])]
    Path(path).write_text("rows: 6\ncols: 1\ndata: \n" + "".join(f"  - [{v:.12g}]\n" for v in values), encoding="utf-8")


def read_camera_xml(path: str | os.PathLike[str]) -> Intrinsics:
    """ViSP's camera XML (``vpXmlParserCamera``): the first camera's model with distortion if it has one.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "camera.xml"
    >>> write_camera_xml(path, Intrinsics(640, 480, 600.0, 601.0, 320.0, 240.0, (0.05, 0, 0, 0, 0)))
    >>> read_camera_xml(path).coeffs[0], read_camera_xml(path).fy
    (0.05, 601.0)
    """
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise CalibrationFileError(f"{path} is not ViSP camera XML ({exc})") from None
    camera = root.find("camera")
    if camera is None:
        raise CalibrationFileError(f"{path}: no <camera> element (vpXmlParserCamera's format)")
    models = {(m.findtext("type") or "").strip(): m for m in camera.findall("model")}
    model = models.get("perspectiveProjWithDistortion", models.get("perspectiveProjWithoutDistortion"))
    if model is None:
        raise CalibrationFileError(f"{path}: no perspectiveProj model in <camera>")

    def number(element, name: str, default: float | None = None) -> float:
        text = element.findtext(name)
        if text is None:
            if default is None:
                raise CalibrationFileError(f"{path}: <{name}> is missing")
            return default
        try:
            return float(text)
        except ValueError:
            raise CalibrationFileError(f"{path}: <{name}> is {text.strip()!r}, not a number") from None

    kud = number(model, "kud", 0.0)
    width, height = (number(camera, f"image_{side}") for side in ("width", "height"))
    try:
        return Intrinsics(
            int(width) if width.is_integer() else width,  # Intrinsics refuses a fraction of a pixel
            int(height) if height.is_integer() else height,
            number(model, "px"),
            number(model, "py"),
            number(model, "u0"),
            number(model, "v0"),
            (kud, 0.0, 0.0, 0.0, 0.0),
            "brown_conrady" if kud else "none",
        )
    except ImageError as exc:
        raise CalibrationFileError(f"{path}: {exc}") from None


def write_camera_xml(path: str | os.PathLike[str], intrinsics: Intrinsics) -> None:
    """Write intrinsics in ViSP's camera XML (k1 as ``kud``; ``kdu`` its first-order inverse)."""
    i, kud = intrinsics, float(intrinsics.coeffs[0])
    Path(path).write_text(
        '<?xml version="1.0"?>\n<root>\n  <camera>\n    <name>Camera</name>\n'
        f"    <image_width>{i.width}</image_width>\n    <image_height>{i.height}</image_height>\n"
        "    <model>\n      <type>perspectiveProjWithDistortion</type>\n"
        f"      <px>{i.fx!r}</px>\n      <py>{i.fy!r}</py>\n      <u0>{i.ppx!r}</u0>\n      <v0>{i.ppy!r}</v0>\n"
        f"      <kud>{kud!r}</kud>\n      <kdu>{-kud!r}</kdu>\n    </model>\n  </camera>\n</root>\n",
        encoding="utf-8",
    )


def read_target_file(path: str | os.PathLike[str]) -> dict[str, float | int | str]:
    """``chessboard-data.txt`` (``kind``, ``width``, ``height``, ``square_mm``) or ``apriltag-data.txt`` (``size_mm``).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "chessboard-data.txt"
    >>> _ = path.write_text("Chessboard\\n9 x 6\\nsquare size: 0.0236 m\\n")
    >>> read_target_file(path)
    {'kind': 'chessboard', 'width': 9, 'height': 6, 'square_mm': 23.6}
    """
    text = Path(path).read_text(encoding="utf-8", errors="replace")
    size = re.search(r"size:\s*([0-9.eE+-]+)\s*m", text)
    if size is None:
        raise CalibrationFileError(f"{path}: no 'size: <metres> m' line")
    metres = float(size.group(1))
    grid = re.search(r"(\d+)\s*x\s*(\d+)", text)
    if "chessboard" in text.lower():
        if grid is None:
            raise CalibrationFileError(f"{path}: no '<width> x <height>' line of inner corners")
        return {
            "kind": "chessboard",
            "width": int(grid.group(1)),
            "height": int(grid.group(2)),
            "square_mm": metres * 1e3,
        }
    return {"kind": "apriltag", "size_mm": metres * 1e3}


def chessboard_points_mm(width: int, height: int, square_mm: float) -> np.ndarray:
    """The inner corners in the board's frame, ViSP's order and frame: ``(j * square, i * square, 0)``, (W*H, 3).

    Examples
    --------
    >>> chessboard_points_mm(3, 2, 10.0)[[0, 1, 3]]
    array([[ 0.,  0.,  0.],
           [10.,  0.,  0.],
           [ 0., 10.,  0.]])
    """
    i, j = np.mgrid[0:height, 0:width]
    return np.column_stack([j.ravel() * square_mm, i.ravel() * square_mm, np.zeros(width * height)])


def detect_chessboard(image: np.ndarray, width: int, height: int) -> np.ndarray | None:
    """The inner corners (W*H, 2) px as ViSP finds them, or None when the board is not found whole.

    Examples
    --------
    >>> detect_chessboard(np.full((48, 64), 128, np.uint8), 9, 6) is None
    True
    """
    import cv2

    gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_FAST_CHECK | cv2.CALIB_CB_NORMALIZE_IMAGE
    found, corners = cv2.findChessboardCorners(gray, (int(width), int(height)), flags=flags)
    if not found:
        return None
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 30, 0.1)
    corners = cv2.cornerSubPix(gray, corners, (11, 11), (-1, -1), criteria)
    return corners.reshape(-1, 2).astype(float)


def _pose_and_rms(points_mm: np.ndarray, uv: np.ndarray, intrinsics: Intrinsics) -> tuple[np.ndarray, float]:
    """``T_camera_target`` (mm) from every point (OpenCV's iterative PnP) and its RMS reprojection (px)."""
    import cv2

    dist = np.asarray(intrinsics.coeffs, dtype=float)
    ok, rvec, tvec = cv2.solvePnP(points_mm, uv, intrinsics.K, dist, flags=cv2.SOLVEPNP_ITERATIVE)
    if not ok:
        raise CalibrationFileError("solvePnP found no pose for the detected target")
    rvec, tvec = cv2.solvePnPRefineLM(points_mm, uv, intrinsics.K, dist, rvec, tvec)
    projected, _ = cv2.projectPoints(points_mm, rvec, tvec, intrinsics.K, dist)
    rms = float(np.sqrt(np.mean(np.sum((projected.reshape(-1, 2) - uv) ** 2, axis=1))))
    return make_transform(rotation_from_axis_angle(rvec.reshape(3)), tvec.reshape(3)), rms


def _numbered(folder: Path, pattern: re.Pattern[str]) -> dict[int, Path]:
    found = {}
    for path in folder.iterdir():
        match = pattern.match(path.name)
        if match:
            found[int(match.group(2))] = path
    return found


def read_visp(folder: str | os.PathLike[str]) -> Imported:
    """Read a ViSP hand-eye folder: eye-in-hand with ``chessboard-data.txt``, eye-to-hand with ``apriltag-data.txt``.

    Views whose image shows no target are left out (ViSP leaves them out too).

    Raises
    ------
    CalibrationFileError
        A missing file (which one, and what ViSP calls it), fewer than 3 usable views.

    Examples
    --------
    >>> import tempfile
    >>> read_visp(tempfile.mkdtemp())
    Traceback (most recent call last):
    ...
    armstrong.errors.CalibrationFileError: ...: no camera XML (ViSP's franka_camera.xml) with the intrinsics
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise CalibrationFileError(f"{folder} is not a folder: give ViSP's data folder (e.g. data-eye-in-hand)")
    xml = sorted(folder.glob("*.xml"))
    if not xml:
        raise CalibrationFileError(f"{folder}: no camera XML (ViSP's franka_camera.xml) with the intrinsics")
    intrinsics = read_camera_xml(xml[0])
    targets = [folder / name for name in ("chessboard-data.txt", "apriltag-data.txt") if (folder / name).is_file()]
    if not targets:
        raise CalibrationFileError(
            f"{folder}: neither chessboard-data.txt (eye-in-hand) nor apriltag-data.txt (eye-to-hand)"
        )
    target = read_target_file(targets[0])
    images, poses = _numbered(folder, _IMAGE), _numbered(folder, _POSE)
    numbers = sorted(set(images) & set(poses))
    if len(numbers) < 3:
        raise CalibrationFileError(
            f"{folder}: {len(numbers)} views with both an image (*image-N.png) and a pose (*pose_rPe_N.yaml): "
            "a calibration needs at least 3"
        )
    read = _read_chessboard_views if target["kind"] == "chessboard" else _read_tag_views
    data = read(folder, numbers, images, poses, intrinsics, target)
    if len(data.T_base_ee) < 3:
        raise CalibrationFileError(f"{folder}: the target was found in only {len(data.T_base_ee)} images")
    return data


def _read_chessboard_views(folder, numbers, images, poses, intrinsics, target) -> Imported:
    from armstrong.calibration.recording import read_png

    points = chessboard_points_mm(target["width"], target["height"], target["square_mm"])
    E, C, rms, seen = [], [], [], []
    for n in numbers:
        uv = detect_chessboard(read_png(images[n]), target["width"], target["height"])
        if uv is None:
            continue
        T, error = _pose_and_rms(points, uv, intrinsics)
        E.append(read_pose_vector(poses[n]))
        C.append(T)
        rms.append(error)
        seen.append(
            undistort_pixels(intrinsics, uv) if intrinsics.distorted else uv
        )  # the kit's pixels are undistorted
    span = float(np.ptp(points[:, 0]))
    return Imported(
        "eye_in_hand",
        E,
        C,
        intrinsics,
        span,
        rms,
        points,
        seen,
        source=f"ViSP eye-in-hand folder {folder}",
        target_centre_mm=points.mean(axis=0),
    )


def _read_tag_views(folder, numbers, images, poses, intrinsics, target) -> Imported:
    """ViSP's ``apriltag-data.txt`` names no id: the tag seen in the most images is the one on the hand."""
    from collections import Counter

    from armstrong.calibration.recording import read_png
    from armstrong.markers.apriltag import detect_tags
    from armstrong.markers.pose import marker_corners_mm

    size = float(target["size_mm"])
    found = {n: detect_tags(read_png(images[n]), intrinsics, size, family="tag36h11") for n in numbers}
    ids = Counter(d.tag_id for seen in found.values() for d in seen)
    if not ids:
        return Imported("eye_to_hand", [], [], intrinsics, size, source=f"ViSP eye-to-hand {folder}")
    tag_id = ids.most_common(1)[0][0]
    E, C, rms, seen = [], [], [], []
    for n in numbers:
        mine = [d for d in found[n] if d.tag_id == tag_id]
        if not mine:
            continue
        uv = max(mine, key=lambda d: d.decision_margin).corners_px[[3, 2, 1, 0]]  # to marker_corners_mm's order
        T, error = _pose_and_rms(marker_corners_mm(size), uv, intrinsics.pinhole)  # detect_tags undistorts
        E.append(read_pose_vector(poses[n]))
        C.append(T)
        rms.append(error)
        seen.append(uv)
    return Imported(
        "eye_to_hand",
        E,
        C,
        intrinsics,
        size,
        rms,
        marker_corners_mm(size),
        seen,
        source=f"ViSP eye-to-hand {folder}",
        apparent_scale=True,  # the virtual square is the tag itself: its corners found from its edges
    )
