"""An eye-in-hand session's data: the flange poses, every frame's marker corners, and the truth where known.

The simulator's sessions (:func:`~armstrong.sim.eye_in_hand.synthetic_samples`, the rendered rig) fill in
the truth; a real session, a kit recording or an imported dataset leaves it NaN.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from armstrong.camera import Intrinsics

__all__ = ["Samples"]


def _unknown() -> np.ndarray:
    return np.full((4, 4), np.nan)


@dataclass
class Samples:
    """Calibration data of one session, and its truth where known (mm, pixels).

    Attributes
    ----------
    T_base_ee : list of numpy.ndarray, each (4, 4)
        The flange's pose at each view, as the arm reports it (mm).
    T_camera_marker : list of numpy.ndarray, each (4, 4)
        The marker's pose at each view: one solvePnP on its frames' mean corners (mm).
    corners_px : list of numpy.ndarray, each (k_i, 4, 2)
        The ``k_i`` detections' corners at view ``i`` (pixels, the kit's corner order).
    intrinsics : Intrinsics
        The camera's, as it reports them.
    marker_size_mm : float
        The marker's printed side.
    T_ee_camera_true, T_base_marker_true : numpy.ndarray, shape (4, 4)
        The truth (synthetic and simulated sessions); all NaN where unknown.
    noise_px, bias_px : float
        The frame-to-frame corner noise and the per-pose bias every frame of a pose shares
        (1 sigma per coordinate) where known; ``noise_px`` NaN and ``bias_px`` 0 otherwise.

    Examples
    --------
    >>> from armstrong.camera import D405_INTRINSICS
    >>> s = Samples([np.eye(4)] * 3, [np.eye(4)] * 3, [np.zeros((2, 4, 2))] * 3, D405_INTRINSICS[(640, 480)], 30.0)
    >>> len(s.subset([0, 2]).T_base_ee), bool(np.isnan(s.T_ee_camera_true).all())
    (2, True)
    """

    T_base_ee: list[np.ndarray]
    T_camera_marker: list[np.ndarray]
    corners_px: list[np.ndarray]
    intrinsics: Intrinsics
    marker_size_mm: float
    T_ee_camera_true: np.ndarray = field(default_factory=_unknown)
    T_base_marker_true: np.ndarray = field(default_factory=_unknown)
    noise_px: float = float("nan")
    bias_px: float = 0.0

    def subset(self, views: Sequence[int]) -> Samples:
        """The same session with only ``views`` (indexes, in that order)."""
        return replace(
            self,
            T_base_ee=[self.T_base_ee[i] for i in views],
            T_camera_marker=[self.T_camera_marker[i] for i in views],
            corners_px=[self.corners_px[i] for i in views],
        )
