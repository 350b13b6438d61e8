"""A recording: one calibration session in a folder, in the kit's own format (``docs/recordings.md``).

The folder holds ``samples.jsonl`` (the sample file of :mod:`armstrong.calibration.samples`,
so :func:`~armstrong.calibration.samples.read_samples` reads it as it is), the colour images
as PNG and, where the camera gives it, the depth as 16-bit PNG::

    FOLDER/
      samples.jsonl          header (format, version, intrinsics with the lens model, the rig's
                             facts: backend, serials, mount, tag), then one line per pose
      images/pose_003_0.png  colour of pose 3, frame 0 (BGR as the camera gives it)
      depth/pose_003_0.png   its depth, 16-bit, in units of the header's depth_scale_m

A pose's line is a sample (the first frame's detection, as the existing calibration reads it)
with two more keys: ``frames`` (every frame's corners and detector pose: several frames per pose
separate a detector's frame-to-frame noise from its per-pose bias) and ``images`` (paths of each
frame's PNGs, relative to the folder). Eye-in-hand sessions (``configuration="eye_in_hand"``) write
``view`` lines instead: the flange pose ``T_base_ee`` and every frame's marker corners.

:class:`RecordingWriter` is the one writer: ``armstrong collect``, the demo's collection
(:func:`armstrong.calibration.collect.collect_samples`) and the students' own loop
(``collect_calibration_samples`` in ``utils.py``) all save through it. Every line is flushed and
fsynced, images are written before the line that names them, and ``resume=True`` continues a
session cut short.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from armstrong.calibration.samples import (
    FORMAT_VERSION,
    SAMPLES_FORMAT,
    Sample,
    SampleLog,
    _append_line,
    _now_iso,
    _open_for_append,
    intrinsics_to_dict,
    parse_line,
    read_samples,
)
from armstrong.camera import Intrinsics
from armstrong.errors import CalibrationFileError
from armstrong.transforms import as_transform

#: The recording's own version (the folder layout and the extra keys of its lines).
RECORDING_VERSION = 1
SAMPLES_NAME = "samples.jsonl"
CONFIGURATIONS = ("eye_to_hand", "eye_in_hand")

__all__ = [
    "RECORDING_VERSION",
    "SAMPLES_NAME",
    "CONFIGURATIONS",
    "Frame",
    "RecordingWriter",
    "Recording",
    "read_recording",
    "write_png",
    "read_png",
    "detector_pose",
]


@dataclass(frozen=True)
class Frame:
    """One camera frame at a pose: its detection and images.

    Attributes
    ----------
    detection : object
        A tag detection with ``corners_px`` (4, 2) and either ``pose_R`` (3, 3) and ``pose_t``
        (3,) metres (pupil_apriltags' form) or ``T_camera_tag`` (4, 4) mm (the kit's
        :class:`~armstrong.markers.apriltag.TagDetection`). Eye-in-hand: the corners (4, 2) alone.
    color_image : numpy.ndarray, shape (H, W, 3) uint8, or None
    depth_image : numpy.ndarray, shape (H, W) uint16, or None
    """

    detection: Any
    color_image: np.ndarray | None = None
    depth_image: np.ndarray | None = None


def detector_pose(detection: Any) -> tuple[np.ndarray, np.ndarray]:
    """The detector's ``pose_R`` (3, 3) and ``pose_t`` (3,) **metres** of a detection, in either form.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> R, t = detector_pose(SimpleNamespace(pose_R=np.eye(3), pose_t=[[0.0], [0.0], [0.4]]))
    >>> t
    array([0. , 0. , 0.4])
    """
    pose_R = getattr(detection, "pose_R", None)
    pose_t = getattr(detection, "pose_t", None)
    if pose_R is None or pose_t is None:
        T = as_transform(detection.T_camera_tag, name="T_camera_tag")
        return T[:3, :3], T[:3, 3] / 1000.0
    return np.asarray(pose_R, dtype=float).reshape(3, 3), np.asarray(pose_t, dtype=float).reshape(3)


def write_png(path: str | os.PathLike[str], image: ArrayLike) -> None:
    """Write a colour (H, W, 3) uint8 or a depth (H, W) uint16 image as PNG, losslessly.

    Raises
    ------
    CalibrationFileError
        When the image is neither (e.g. float depth in metres: convert it to the camera's units).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "d.png"
    >>> write_png(target, np.full((2, 3), 4000, np.uint16))
    >>> read_png(target).dtype, int(read_png(target)[1, 2])
    (dtype('uint16'), 4000)
    """
    import cv2

    array = np.asarray(image)
    colour = array.ndim == 3 and array.shape[2] == 3 and array.dtype == np.uint8
    depth = array.ndim == 2 and array.dtype in (np.uint16, np.uint8)
    if not (colour or depth):
        raise CalibrationFileError(
            f"an image of shape {array.shape} and type {array.dtype} cannot be recorded: colour is (H, W, 3) "
            "uint8, depth (H, W) uint16 in the camera's units (not metres)"
        )
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), np.ascontiguousarray(array)):
        raise CalibrationFileError(f"could not write {path}: is the disk full or the folder read-only?")


def read_png(path: str | os.PathLike[str]) -> np.ndarray:
    """Read a PNG exactly as written (colour BGR uint8, depth uint16).

    Raises
    ------
    CalibrationFileError
        When the file is missing or not an image.
    """
    import cv2

    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise CalibrationFileError(f"{path} is missing or not an image: was the recording copied whole?")
    return image


class RecordingWriter:
    """Write a recording folder: the header first, then one line (and its PNGs) per pose.

    Parameters
    ----------
    folder : path-like
        Made if missing. An existing recording in it is an error unless ``resume``. A path
        ending in ``.jsonl`` is a bare sample file instead: the same lines, no images.
    intrinsics : armstrong.camera.Intrinsics
        The colour stream's (with its lens model and coefficients).
    poses : array_like, shape (N, 4) or (N, 6)
        The planned poses: ``x, y, z`` mm and ``r`` deg (the Dobot), or the myCobot's
        coordinates ``x, y, z`` mm and ``rx, ry, rz`` deg.
    facts : dict
        What the devices said (:func:`armstrong.calibration.collect.rig_facts`): ``backend``,
        ``seed``, ``arm``, ``camera`` (serials).
    tag : dict
        ``family`` (or ``kind`` ``"stag"``), ``tag_id``, ``size_mm``.
    mount : array_like, shape (4, 4), optional
        The mount the rig was built to (``T_ee_tag`` eye-to-hand, the flange drawing's
        ``T_ee_camera`` eye-in-hand), mm: a fact of the rig, never the calibration's answer.
    configuration : str
        ``"eye_to_hand"`` or ``"eye_in_hand"``.
    depth_scale_m : float, optional
        Metres per unit of the depth images (1e-4 on a D405).
    resume : bool
        Continue the recording in ``folder``: its plan wins; poses already done are not repeated.

    Examples
    --------
    >>> import tempfile
    >>> from types import SimpleNamespace
    >>> from armstrong.arm import Pose
    >>> from armstrong.camera import Intrinsics
    >>> folder = tempfile.mkdtemp()
    >>> writer = RecordingWriter(folder, intrinsics=Intrinsics(64, 48, 60.0, 60.0, 32.0, 24.0),
    ...     poses=[[200, 0, 50, 0], [210, 0, 50, 10]], facts={"backend": "sim", "seed": 0},
    ...     tag={"family": "tag36h11", "tag_id": 0, "size_mm": 40.0})
    >>> tag = SimpleNamespace(pose_R=np.eye(3), pose_t=[0, 0, 0.3], corners_px=np.ones((4, 2)))
    >>> _ = writer.save(0, Pose.from_xyzr(200, 0, 50, 0), tag, np.zeros((48, 64, 3), np.uint8))
    >>> writer.skip(1, "no tag in the image")
    >>> writer.close()
    >>> rec = read_recording(folder)
    >>> len(rec.samples), rec.skipped, rec.load_color(0).shape, rec.sample_frames()[0].shape
    (1, {1: 'no tag in the image'}, (48, 64, 3), (1, 4, 2))
    """

    def __init__(
        self,
        folder: str | os.PathLike[str],
        *,
        intrinsics: Intrinsics,
        poses: ArrayLike,
        facts: dict[str, Any],
        tag: dict[str, Any],
        mount: ArrayLike | None = None,
        configuration: str = "eye_to_hand",
        depth_scale_m: float | None = None,
        resume: bool = False,
    ) -> None:
        if configuration not in CONFIGURATIONS:
            raise CalibrationFileError(f"configuration {configuration!r}: one of {', '.join(CONFIGURATIONS)}")
        given = Path(folder)
        # A bare sample file (the notebooks' and older callers' form) records no images.
        self.path = given if given.suffix == ".jsonl" else given / SAMPLES_NAME
        self.folder, self.with_images = self.path.parent, given.suffix != ".jsonl"
        planned = np.asarray(poses, dtype=float)
        if planned.ndim != 2 or planned.shape[1] not in (4, 6) or len(planned) == 0:
            raise CalibrationFileError(
                f"poses of shape {planned.shape}: expected (N, 4) x, y, z, r or (N, 6) myCobot coordinates"
            )
        header = {
            "kind": "header",
            "format": SAMPLES_FORMAT,
            "version": FORMAT_VERSION,
            "recording_version": RECORDING_VERSION,
            "configuration": configuration,
            "created": _now_iso(),
            **{k: facts.get(k) for k in ("backend", "seed", "arm", "camera")},
            "tag_family": str(tag.get("family", tag.get("kind", "tag36h11"))),
            "tag_id": int(tag["tag_id"]),
            "tag_size_mm": float(tag["size_mm"]),
            "mount": None if mount is None else as_transform(mount, "mount").tolist(),
            "intrinsics": intrinsics_to_dict(intrinsics),
            "depth_scale_m": None if depth_scale_m is None else float(depth_scale_m),
            "poses": planned.round(4).tolist(),
        }
        self.samples: list[Sample] = []
        self.views: list[dict[str, Any]] = []
        self.skipped: dict[int, str] = {}
        if self.path.exists() and self.path.stat().st_size > 0:
            if not resume:
                raise CalibrationFileError(
                    f"{self.folder} already holds a recording: pass resume=True (--resume) to continue it, "
                    "or choose a new folder"
                )
            old = read_recording(self.folder)
            _check_same_session(old.header, header, self.folder)
            self.header = old.header
            self.samples, self.views, self.skipped = list(old.samples), list(old.views), dict(old.skipped)
            self._handle = _open_for_append(self.path)
        else:
            self.folder.mkdir(parents=True, exist_ok=True)
            self.header = header
            self._handle = open(self.path, "w", encoding="utf-8")
            _append_line(self._handle, header)

    @property
    def poses(self) -> np.ndarray:
        """The planned poses, (N, 4) or (N, 6)."""
        return np.asarray(self.header["poses"], dtype=float)

    @property
    def done(self) -> set[int]:
        """Indexes of the planned poses that have a line already (saved or skipped)."""
        return {s.index for s in self.samples} | {int(v["index"]) for v in self.views} | set(self.skipped)

    @property
    def todo(self) -> list[int]:
        """Indexes of the planned poses still to visit, in order."""
        done = self.done
        return [i for i in range(len(self.poses)) if i not in done]

    def _check_index(self, index: int) -> int:
        index = int(index)
        if not 0 <= index < len(self.poses):
            raise CalibrationFileError(f"pose index {index}: the plan has poses 0 to {len(self.poses) - 1}")
        if index in self.done:
            raise CalibrationFileError(f"pose {index} is in the recording already: each pose is saved once")
        return index

    def _images(self, index: int, frames: Sequence[Frame]) -> dict[str, list[str | None]]:
        paths: dict[str, list[str | None]] = {"color": [], "depth": []}
        for k, frame in enumerate(frames):
            for key, folder, image in (("color", "images", frame.color_image), ("depth", "depth", frame.depth_image)):
                if image is None or not self.with_images:
                    paths[key].append(None)
                    continue
                relative = f"{folder}/pose_{index:03d}_{k}.png"
                write_png(self.folder / relative, image)
                paths[key].append(relative)
        return paths

    def save(
        self, index: int, pose: Any, tag: Any, color_image: ArrayLike | None, depth_image: ArrayLike | None = None
    ) -> Sample:
        """Save pose ``index``: the arm's reported ``pose``, the ``tag`` detected in ``color_image``.

        The students' loop calls this once per pose that saw the tag (:meth:`skip` otherwise).
        ``tag`` is pupil_apriltags' detection (``pose_R``, ``pose_t`` metres, ``corners``) or
        the kit's; ``pose`` what ``dobot.get_pose()`` returned after the move.
        """
        return self.save_frames(index, pose, [Frame(tag, _image(color_image), _image(depth_image))])

    def save_frames(
        self, index: int, pose: Any, frames: Sequence[Frame], *, tag_depth_mm: float = float("nan")
    ) -> Sample:
        """Save pose ``index`` with several frames (the first frame's detection is the sample's)."""
        index = self._check_index(index)
        if not frames:
            raise CalibrationFileError(f"pose {index}: no frames to save (skip the pose instead)")
        paths = self._images(index, frames)
        per_frame = []
        for frame in frames:
            R, t = detector_pose(frame.detection)
            per_frame.append(
                {"corners_px": _corners(frame.detection).tolist(), "pose_R": R.tolist(), "pose_t_m": t.tolist()}
            )
        first = frames[0].detection
        corners = _corners(first)
        R, t = detector_pose(first)
        sample = Sample(
            index=index,
            commanded=tuple(float(c) for c in self.poses[index][:4]),
            pose=pose,
            pose_R=R,
            pose_t_m=t,
            corners_px=corners,
            center_px=np.asarray(getattr(first, "center_px", getattr(first, "center", corners.mean(axis=0))), float),
            decision_margin=float(getattr(first, "decision_margin", float("nan"))),
            pose_err=float(getattr(first, "pose_err", float("nan"))),
            time=time.time(),
            tag_depth_mm=float(tag_depth_mm),
        )
        _append_line(self._handle, {**sample.to_json(), "frames": per_frame, "images": paths})
        self.samples.append(sample)
        return sample

    def save_view(self, index: int, T_base_ee: ArrayLike, coords: ArrayLike, frames: Sequence[Frame]) -> dict[str, Any]:
        """Eye-in-hand: save pose ``index``, the flange pose (mm) and each frame's marker corners (4, 2)."""
        index = self._check_index(index)
        paths = self._images(index, frames)
        view = {
            "kind": "view",
            "index": index,
            "time": time.time(),
            "commanded": self.poses[index].tolist(),
            "coords": [float(c) for c in np.asarray(coords, dtype=float).reshape(6)],
            "T_base_ee": as_transform(T_base_ee, "T_base_ee").tolist(),
            "frames": [{"corners_px": _corners(f.detection).tolist()} for f in frames],
            "images": paths,
        }
        _append_line(self._handle, view)
        self.views.append(view)
        return view

    def skip(self, index: int, reason: str) -> None:
        """Record that pose ``index`` gave no sample, and why (the run goes on)."""
        index = self._check_index(index)
        record = {"kind": "skip", "index": index, "time": time.time(), "commanded": self.poses[index].tolist()}
        _append_line(self._handle, {**record, "reason": str(reason)})
        self.skipped[index] = str(reason)

    def log(self) -> SampleLog:
        """What the sample file holds now, as :func:`read_samples` would read it."""
        return SampleLog(path=self.path, header=self.header, samples=list(self.samples), skipped=dict(self.skipped))

    def close(self) -> None:
        """Close the sample file (every line is on disk already)."""
        self._handle.close()

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _image(image: ArrayLike | None) -> np.ndarray | None:
    return None if image is None else np.asarray(image)


def _corners(detection: Any) -> np.ndarray:
    raw = getattr(detection, "corners_px", None)
    if raw is None:
        raw = getattr(detection, "corners", detection)  # pupil_apriltags' name, or bare corners
    try:
        corners = np.asarray(raw, dtype=float)
    except (TypeError, ValueError):
        raise CalibrationFileError(
            f"a {type(detection).__name__} has no corners: expected 4 finite (u, v) as corners or corners_px"
        ) from None
    if corners.shape != (4, 2) or not np.all(np.isfinite(corners)):
        raise CalibrationFileError(f"a detection's corners have shape {corners.shape}: expected 4 finite (u, v)")
    return corners


def _check_same_session(old: dict[str, Any], new: dict[str, Any], folder: Path) -> None:
    for key in ("configuration", "backend", "seed", "tag_family", "tag_id", "tag_size_mm"):
        if old.get(key) != new.get(key):
            raise CalibrationFileError(
                f"{folder} was recorded with {key}={old.get(key)!r}, this run has {key}={new.get(key)!r}: "
                "resume it with the same rig and settings, or start a new folder"
            )
    old_intr, new_intr = old.get("intrinsics", {}), new["intrinsics"]
    if any(abs(float(old_intr.get(k, np.nan)) - new_intr[k]) > 1e-6 for k in ("fx", "fy", "ppx", "ppy")):
        raise CalibrationFileError(f"{folder} was recorded with other camera intrinsics: start a new folder")


@dataclass
class Recording:
    """A recording read back (:func:`read_recording`).

    Attributes
    ----------
    folder : pathlib.Path
    header : dict
        The sample file's header (intrinsics, facts, tag, mount, plan, versions).
    samples : list of Sample
        Eye-to-hand: one per pose that saw the tag (the first frame's detection).
    frames : dict of int to list of dict
        Per pose index, every frame's ``corners_px`` (4, 2) (and eye-to-hand ``pose_R``, ``pose_t_m``).
    images : dict of int to dict
        Per pose index, ``{"color": [paths], "depth": [paths]}`` relative to ``folder``.
    views : list of dict
        Eye-in-hand: one per pose (``T_base_ee``, ``coords``, ``frames``).
    skipped : dict of int to str
    """

    folder: Path
    header: dict[str, Any]
    samples: list[Sample] = field(default_factory=list)
    frames: dict[int, list[dict[str, Any]]] = field(default_factory=dict)
    images: dict[int, dict[str, list[str | None]]] = field(default_factory=dict)
    views: list[dict[str, Any]] = field(default_factory=list)
    skipped: dict[int, str] = field(default_factory=dict)

    @property
    def configuration(self) -> str:
        return str(self.header.get("configuration", "eye_to_hand"))

    @property
    def intrinsics(self) -> Intrinsics:
        return SampleLog(self.folder, self.header).intrinsics

    @property
    def facts(self) -> dict[str, Any]:
        """``backend``, ``seed``, ``arm``, ``camera``: what the devices said."""
        return SampleLog(self.folder, self.header).facts

    def frame_corners(self, index: int) -> np.ndarray:
        """Every frame's corners at pose ``index``, (k, 4, 2) px."""
        return np.array([f["corners_px"] for f in self.frames[index]], dtype=float).reshape(-1, 4, 2)

    def sample_frames(self) -> list[np.ndarray]:
        """Per sample (in :attr:`samples`' order), every frame's corners at its pose, (k_i, 4, 2) px.

        What :func:`armstrong.calibration.calibrate` takes as ``frames=``; a line saved without
        frames (a bare sample file from before recordings) gives its own corners as its one frame.
        """
        return [self.frame_corners(s.index) if s.index in self.frames else s.corners_px[None] for s in self.samples]

    def load_color(self, index: int, frame: int = 0) -> np.ndarray:
        """The colour image of pose ``index``, frame ``frame`` (BGR uint8)."""
        return self._load(index, frame, "color")

    def load_depth(self, index: int, frame: int = 0) -> np.ndarray:
        """The depth image (uint16, units of ``header["depth_scale_m"]`` metres)."""
        return self._load(index, frame, "depth")

    def _load(self, index: int, frame: int, key: str) -> np.ndarray:
        paths = self.images.get(index, {}).get(key, [])
        if frame >= len(paths) or paths[frame] is None:
            raise CalibrationFileError(f"{self.folder}: pose {index} has no {key} image for frame {frame}")
        return read_png(self.folder / paths[frame])


def read_recording(folder: str | os.PathLike[str]) -> Recording:
    """Read a recording folder (or a bare ``samples.jsonl``, which has no images).

    Raises
    ------
    CalibrationFileError
        No recording there, a corrupt line (saying which), or a newer recording version.
    """

    folder = Path(folder)
    path = folder if folder.is_file() else folder / SAMPLES_NAME
    if not path.is_file():
        raise CalibrationFileError(
            f"no recording at {folder} (no {SAMPLES_NAME}): record one with armstrong collect --out {folder}"
        )
    folder = path.parent
    version = None
    views: list[dict[str, Any]] = []
    extras: dict[int, dict[str, Any]] = {}
    records: list[dict[str, Any]] = []
    with open(path, encoding="utf-8") as handle:
        lines = handle.read().split("\n")[:-1]  # read_samples says so if the last line is unfinished
    for number, line in enumerate(lines, start=1):
        record = parse_line(path, number, line) if line.strip() else {}
        if record:
            records.append(record)
        if record.get("kind") == "header":
            version = record.get("recording_version", 0)
        elif record.get("kind") == "view":
            try:
                T = as_transform(record["T_base_ee"], f"T_base_ee on line {number}")
                np.asarray(record["frames"][0]["corners_px"], dtype=float).reshape(4, 2)
            except (KeyError, IndexError, TypeError, ValueError, ArithmeticError) as exc:
                raise CalibrationFileError(
                    f"{path} line {number}: a view record is malformed ({type(exc).__name__}: {exc}); "
                    "fix or delete that line"
                ) from None
            views.append({**record, "T_base_ee": T})
        elif record.get("kind") == "sample" and "frames" in record:
            extras[int(record["index"])] = record
    if version is not None and int(version) > RECORDING_VERSION:
        raise CalibrationFileError(
            f"{path} is recording version {version}; this kit reads up to {RECORDING_VERSION}: update the kit"
        )
    log = read_samples(path) if not views else _header_only(path, records)
    recording = Recording(folder=folder, header=log.header, samples=log.samples, views=views, skipped=log.skipped)
    for index, record in extras.items():
        recording.frames[index] = record["frames"]
        recording.images[index] = record.get("images", {})
    for view in views:
        recording.frames[int(view["index"])] = view["frames"]
        recording.images[int(view["index"])] = view.get("images", {})
    return recording


def _header_only(path: Path, records: list[dict[str, Any]]) -> SampleLog:
    """An eye-in-hand file: its header and skips (its views are not Dobot samples)."""
    if not records or records[0].get("kind") != "header" or records[0].get("format") != SAMPLES_FORMAT:
        raise CalibrationFileError(f"{path} is not an ArmStrong recording: its first line must be a header")
    try:
        skipped = {int(r["index"]): str(r.get("reason", "")) for r in records if r.get("kind") == "skip"}
    except (KeyError, TypeError, ValueError, AttributeError):
        raise CalibrationFileError(f"{path}: a skip record is malformed; fix or delete that line") from None
    return SampleLog(path=path, header=records[0], skipped=skipped)
