"""The simulated eye-in-hand rig: a myCobot 320, a D405 on its flange, a marker on the table.

Per seed (a student id can be the seed) the rig draws the camera's mount ``T_ee_camera`` around
the Elephant Robotics camera flange of the article (a camera about 60 mm out along the
flange's axis and 20 mm beside it, looking along the axis; the article's own calibration gives
``t = (-21.5, -0.7, 59.7)`` mm and an 11 degree tilt) and where the marker lies on the table.
The table is the base's ``z = 0`` (the myCobot stands on it).

:class:`EyeInHandWorld` holds the arm (:class:`~armstrong.sim.mycobot_arm.SimMyCobot`), the
camera (:class:`~armstrong.sim.flange_camera.FlangeCamera`) and a clock; the marker may move
along a scripted path (:meth:`EyeInHandWorld.T_base_marker`) for the tracking loop.
:func:`synthetic_samples` makes calibration data without rendering (corners projected and
perturbed), for benchmarks and tests of the solvers.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from armstrong import settings
from armstrong.calibration.eye_in_hand.planning import view_poses
from armstrong.calibration.eye_in_hand.samples import Samples
from armstrong.camera import D405_INTRINSICS, Intrinsics
from armstrong.markers.pose import TABLE_APRILTAG, TABLE_STAG, MarkerSpec, marker_corners_mm, pose_from_corners
from armstrong.robots.mycobot import get_model
from armstrong.sim.rig import seed_from
from armstrong.transforms import invert, make_transform, rot_x, rot_y, rot_z, transform_points

__all__ = [
    "EyeInHandRig",
    "make_eye_in_hand_rig",
    "EyeInHandWorld",
    "get_eye_in_hand_world",
    "reset_eye_in_hand",
    "synthetic_samples",
    "with_noise",
]


@dataclass(frozen=True)
class EyeInHandRig:
    """One seed's eye-in-hand rig (mm)."""

    seed: int
    model: str
    T_ee_camera: np.ndarray
    T_base_marker: np.ndarray
    marker: MarkerSpec
    intrinsics: Intrinsics = field(default_factory=lambda: D405_INTRINSICS[(640, 480)])
    corner_noise_px: float = 0.3


def make_eye_in_hand_rig(seed: int | str | None = 0, *, marker: str = "stag", model: str = "320") -> EyeInHandRig:
    """The rig of a seed: the camera mount drawn around the flange's drawing, the marker near the home view.

    Examples
    --------
    >>> rig = make_eye_in_hand_rig(3)
    >>> rig.T_ee_camera.shape, rig.marker.kind, bool(50 < rig.T_ee_camera[2, 3] < 70)
    ((4, 4), 'stag', True)
    """
    s = seed_from(seed)
    rng = np.random.default_rng([s, 320])
    tilt = rot_x(np.deg2rad(rng.uniform(-8, 8))) @ rot_y(np.deg2rad(rng.uniform(-12, 12)))
    R = rot_z(np.deg2rad(rng.uniform(-10, 10))) @ tilt
    t = [rng.uniform(-30, -12), rng.uniform(-8, 8), rng.uniform(52, 68)]
    T_ee_camera = make_transform(R, t)
    # The marker lies face up (its z into the table) below the home view, turned any way.
    T_base_marker = make_transform(
        rot_z(rng.uniform(-np.pi, np.pi)) @ rot_x(np.pi), [rng.uniform(190, 230), rng.uniform(-110, -70), 0.0]
    )
    specs = {"stag": TABLE_STAG, "apriltag": TABLE_APRILTAG}
    if marker not in specs:
        raise ValueError(f"marker: 'stag' or 'apriltag', not {marker!r}")
    spec = specs[marker]
    return EyeInHandRig(s, get_model(model).name, T_ee_camera, T_base_marker, spec)


class EyeInHandWorld:
    """The arm, the flange camera, the marker and the clock of one eye-in-hand rig.

    Examples
    --------
    >>> world = EyeInHandWorld(0)
    >>> color, depth = world.camera.render()
    >>> color.shape, depth.dtype
    ((480, 640, 3), dtype('uint16'))
    """

    def __init__(
        self, seed: int | str | None = 0, *, marker: str = "stag", model: str = "320", profile: str | None = None
    ) -> None:
        from armstrong.sim.faults import resolve_eye_in_hand
        from armstrong.sim.flange_camera import FlangeCamera
        from armstrong.sim.mycobot_arm import SimMyCobot

        self.rig = make_eye_in_hand_rig(seed, marker=marker, model=model)
        self.seed = self.rig.seed
        self.time_s = 0.0
        #: The rig's errors (``ARMSTRONG_SIM_PROFILE``, or ``profile``): the arm's and the camera's.
        self.errors = resolve_eye_in_hand(self.seed, profile)
        self.arm = SimMyCobot(
            self.rig.model, clock=self, errors=self.errors, rng=np.random.default_rng([self.seed, 322])
        )
        self.camera = FlangeCamera(self, np.random.default_rng([self.seed, 321]))
        self._path: Any = None

    def set_marker_path(self, path: Any) -> None:
        """Make the marker move: ``path(t_s)`` returns its ``(dx, dy)`` mm from its place; None: still."""
        self._path = path

    def T_base_marker(self) -> np.ndarray:
        """The marker's true pose now (mm)."""
        T = self.rig.T_base_marker.copy()
        if self._path is not None:
            dx, dy = self._path(self.time_s)
            T[:2, 3] += (dx, dy)
        return T

    def T_base_camera(self) -> np.ndarray:
        """The flange camera's true pose now (mm)."""
        return self.arm.true_T_base_ee() @ self.rig.T_ee_camera

    def truth(self) -> dict[str, Any]:
        """The rig's ground truth: ``T_ee_camera``, ``T_base_marker``, ``T_base_ee`` (4x4, mm), the marker and time."""
        m = self.rig.marker
        return {
            "seed": self.seed,
            "model": self.rig.model,
            "profile": self.errors.profile,
            "faults": self.errors.as_dict(),
            "intrinsics_true": self.camera.true_intrinsics(),
            "T_ee_camera": self.rig.T_ee_camera.copy(),
            "T_base_marker": self.T_base_marker(),
            "T_base_ee": self.arm.true_T_base_ee(),
            "marker_kind": m.kind,
            "marker_id": m.marker_id,
            "marker_size_mm": m.size_mm,
            "time_s": self.time_s,
        }


_world: EyeInHandWorld | None = None


def get_eye_in_hand_world(seed: int | str | None = None) -> EyeInHandWorld:
    """The process's eye-in-hand world (made on first use, or anew for another seed).

    Without ``seed`` it is ``ARMSTRONG_SEED``'s rig, as the workshop's: every student's flange
    camera and marker stand somewhere else.
    """
    global _world
    if seed is None and _world is not None:
        return _world
    wanted = seed_from(settings.SEED.raw() if seed is None else seed)
    if _world is None or wanted != _world.seed:
        _world = EyeInHandWorld(wanted)
    return _world


def reset_eye_in_hand(
    seed: int | str | None = 0, *, marker: str = "stag", model: str = "320", profile: str | None = None
) -> EyeInHandWorld:
    """A fresh eye-in-hand world (arm at home, clock at 0); ``profile`` default ``ARMSTRONG_SIM_PROFILE``."""
    global _world
    _world = EyeInHandWorld(seed, marker=marker, model=model, profile=profile)
    return _world


def _detections(clean: np.ndarray, noise_px: float, bias_px: float, k: int, rng: np.random.Generator) -> np.ndarray:
    """``k`` detections of clean corners (4, 2): one bias for the pose, fresh noise per frame."""
    bias = rng.normal(scale=bias_px, size=(1, 4, 2)) if bias_px > 0 else 0.0
    return clean + bias + rng.normal(scale=noise_px, size=(k, 4, 2))


def synthetic_samples(
    n_poses: int,
    *,
    noise_px: float = 0.3,
    detections_per_pose: int = 1,
    seed: int = 0,
    marker_size_mm: float = 50.0,
    bias_px: float = 0.0,
    model: str = "320",
) -> Samples:
    """Eye-in-hand samples without rendering: true corners projected, Gaussian noise of ``noise_px`` added.

    ``bias_px`` adds a per-pose bias that all ``detections_per_pose`` frames of a pose share
    (a detector's, :mod:`armstrong.calibration.noise`); ``model`` is the myCobot's.

    Each pose's ``T_camera_marker`` is solvePnP's on the mean of its detections' corners (the
    article's averaging of many detections per pose).

    Examples
    --------
    >>> s = synthetic_samples(5, seed=1)
    >>> len(s.T_base_ee), s.corners_px[0].shape
    (5, (1, 4, 2))
    """
    from armstrong.camera import project_points
    from armstrong.sim.mycobot_arm import SimMyCobot

    rig = make_eye_in_hand_rig(seed, model=model)
    rng = np.random.default_rng([seed, 7])
    arm = SimMyCobot(rig.model)
    poses = view_poses(n_poses, rig.T_base_marker, seed=seed, plan=arm.plan_coords, arm_name=f"the myCobot {model}")
    corners_mm = marker_corners_mm(marker_size_mm)
    markers, corners = [], []
    for T_base_ee in poses:
        T_camera_marker = invert(T_base_ee @ rig.T_ee_camera) @ rig.T_base_marker
        uv = project_points(rig.intrinsics, transform_points(T_camera_marker, corners_mm))
        seen = _detections(uv, noise_px, bias_px, detections_per_pose, rng)
        corners.append(seen)
        markers.append(pose_from_corners(seen.mean(axis=0), marker_size_mm, rig.intrinsics))
    return Samples(
        poses, markers, corners, rig.intrinsics, marker_size_mm, rig.T_ee_camera, rig.T_base_marker, noise_px, bias_px
    )


def with_noise(
    exact: Samples,
    noise_px: float,
    rng: np.random.Generator,
    *,
    n_poses: int | None = None,
    detections: int = 1,
    bias_px: float = 0.0,
) -> Samples:
    """The first ``n_poses`` of noise-free samples, with fresh corner noise of ``noise_px`` (the same poses).

    ``bias_px``: a fresh per-pose bias too, shared by the ``detections`` frames of each pose.

    Examples
    --------
    >>> exact = synthetic_samples(6, noise_px=0.0, seed=2)
    >>> noisy = with_noise(exact, 0.5, np.random.default_rng(0), n_poses=4)
    >>> len(noisy.T_base_ee), noisy.noise_px
    (4, 0.5)
    """
    n = len(exact.T_base_ee) if n_poses is None else int(n_poses)
    corners, markers = [], []
    for clean in exact.corners_px[:n]:
        seen = _detections(clean.mean(axis=0), noise_px, bias_px, detections, rng)
        corners.append(seen)
        markers.append(pose_from_corners(seen.mean(axis=0), exact.marker_size_mm, exact.intrinsics))
    return Samples(
        exact.T_base_ee[:n],
        markers,
        corners,
        exact.intrinsics,
        exact.marker_size_mm,
        exact.T_ee_camera_true,
        exact.T_base_marker_true,
        float(noise_px),
        float(bias_px),
    )
