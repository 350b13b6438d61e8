"""Calibration data from other tools, as the kit's eye-in-hand :class:`~armstrong.calibration.eye_in_hand.Samples`.

- :mod:`~armstrong.calibration.importers.visp`: ViSP's hand-eye folders (``--format visp``);
- :mod:`~armstrong.calibration.importers.opencv`: the text files of OpenCV's
  ``robot_world_hand_eye_calibration`` test data (Tabb and Ahmad's real poses, ``--format opencv``).

Both give, per view, the arm's ``T_base_ee`` and the target's ``T_camera_target`` (mm). The kit's
eye-in-hand solvers and refinement (:mod:`armstrong.calibration.eye_in_hand`) fit the four corners
of a square marker; a chessboard's pose (from all its corners) or a pose read from a file is
given to them as the four corners of a virtual square through that pose (:func:`virtual_samples`):
the refinement then weighs each view's pose as the image of a target of that size would.

Eye-to-hand data (camera fixed, target on the hand) fit the same equations with the arm's poses
inverted: ``inv(T_base_ee_i) @ T_base_camera @ T_camera_target_i = T_ee_target``
(:func:`eye_to_hand_as_eye_in_hand`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from armstrong.calibration.eye_in_hand.samples import Samples
from armstrong.camera import Intrinsics, project_points
from armstrong.markers.pose import marker_corners_mm
from armstrong.transforms import as_transform, invert, make_transform, transform_points

__all__ = ["Imported", "virtual_samples", "eye_to_hand_as_eye_in_hand", "centred"]


@dataclass
class Imported:
    """A data set read from another tool's files.

    Attributes
    ----------
    configuration : str
        ``"eye_in_hand"`` or ``"eye_to_hand"``.
    T_base_ee : list of numpy.ndarray, each (4, 4)
        The arm's poses (mm).
    T_camera_target : list of numpy.ndarray, each (4, 4)
        The target's pose in the camera at each (mm).
    intrinsics : armstrong.camera.Intrinsics
    target_size_mm : float
        The size of the virtual square the refinement sees (the target's span).
    target_centre_mm : numpy.ndarray, shape (3,)
        Where, in the target's frame, the virtual square is centred (a chessboard's middle).
    corner_rms_px : list of float
        Per view, the RMS of its own pose fit over every detected corner (px; empty when the
        files give poses only): what the detector and the intrinsics leave, before the arm.
    target_points_mm, corners_px
        The target's points in its frame (M, 3) and each view's detected pixels (M, 2),
        undistorted, where images were read: for the corner residual of a calibration.
    published : dict
        The tool's own answer where its documentation gives it (4x4 mm, by name).
    source : str
    apparent_scale : bool
        Whether the four corners the refinement sees are a square marker's detected corners
        (an AprilTag's, an STag's): a detector finds such a corner from the square's edges, so
        blur and its threshold move the corners out along their diagonals, the marker looking
        larger by the same fraction at every pose, which the refinement then estimates (within a
        printed marker's tolerance). False for a chessboard (its corners are saddle points, which
        ``cv::cornerSubPix`` finds where the gradient is symmetric: growing the dark squares does
        not move them) and for poses read from files: their virtual square's corners are
        projected from a pose, and its scale is only a change of every view's depth, which soaks
        up the arm's pose errors instead
        (``docs/methods.md``, ViSP's eye-in-hand data).
    """

    configuration: str
    T_base_ee: list[np.ndarray]
    T_camera_target: list[np.ndarray]
    intrinsics: Intrinsics
    target_size_mm: float
    corner_rms_px: list[float] = field(default_factory=list)
    target_points_mm: np.ndarray | None = None
    corners_px: list[np.ndarray] = field(default_factory=list)
    published: dict[str, np.ndarray] = field(default_factory=dict)
    source: str = ""
    target_centre_mm: np.ndarray = field(default_factory=lambda: np.zeros(3))
    apparent_scale: bool = False


def eye_to_hand_as_eye_in_hand(T_base_ee: Sequence[ArrayLike]) -> list[np.ndarray]:
    """The arm's poses inverted: eye-to-hand data then solve as eye-in-hand for ``X = T_base_camera``.

    Examples
    --------
    >>> from armstrong.transforms import make_transform
    >>> eye_to_hand_as_eye_in_hand([make_transform(t=[100, 0, 0])])[0][:3, 3]
    array([-100.,    0.,    0.])
    """
    return [invert(as_transform(T, f"T_base_ee[{i}]")) for i, T in enumerate(T_base_ee)]


def virtual_samples(data: Imported) -> Samples:
    """The eye-in-hand :class:`~armstrong.calibration.eye_in_hand.Samples` of ``data``: one virtual square per view.

    Each view's ``T_camera_target`` places a square of ``target_size_mm`` (centred on
    ``target_centre_mm``, in the target's plane); its four corners, projected pinhole, are the view's
    "detection". Eye-to-hand data come with the arm's poses inverted. The truth fields are NaN
    (a real data set has none).

    Examples
    --------
    >>> from armstrong.camera import D405_INTRINSICS
    >>> C = [make_transform(t=[0, 0, 300]), make_transform(t=[10, 0, 320])]
    >>> data = Imported("eye_in_hand", [np.eye(4)] * 2, C, D405_INTRINSICS[(640, 480)], 100.0)
    >>> virtual_samples(data).corners_px[0].shape
    (1, 4, 2)
    """
    intrinsics = data.intrinsics.pinhole
    square = marker_corners_mm(data.target_size_mm)
    markers = [centred(C, data.target_centre_mm) for C in data.T_camera_target]
    corners = [project_points(intrinsics, transform_points(C, square))[None] for C in markers]
    E = list(data.T_base_ee) if data.configuration == "eye_in_hand" else eye_to_hand_as_eye_in_hand(data.T_base_ee)
    return Samples(E, markers, corners, intrinsics, data.target_size_mm)


def centred(T_camera_target: ArrayLike, centre_mm: ArrayLike) -> np.ndarray:
    """``T_camera_target`` moved to a point of the target (its centre), axes unchanged.

    Examples
    --------
    >>> centred(np.eye(4), [10.0, 5.0, 0.0])[:3, 3]
    array([10.,  5.,  0.])
    """
    return as_transform(T_camera_target) @ make_transform(None, np.asarray(centre_mm, dtype=float))
