"""A plain colour camera (a USB webcam, no depth) looking straight down at the simulated table.

The methods article's 2D camera (section 2.2): colour only, usually mounted over the work
surface looking down. It shares the simulated world (:class:`armstrong.sim.SimWorld`): the same
arm, table and objects, drawn by the same renderer (:mod:`armstrong.sim.render`) from the
webcam's own pose and lens; the renderer's depth is thrown away.

Looking straight down, the table's image is (nearly) an affine copy of the table: the
three-landmark method's assumption holds here, where the D405 on its stand, looking at the
table from 50-68 degrees, breaks it.
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace
from typing import Any

import numpy as np

from armstrong.camera import Intrinsics
from armstrong.errors import ArmstrongError, ImageError
from armstrong.markers.tag import WORKSHOP_TAG
from armstrong.sim.render import SimCamera
from armstrong.transforms import look_at, make_transform, rot_z

__all__ = ["WEBCAM_INTRINSICS", "T_BASE_WEBCAM", "Webcam"]

#: A typical 640 x 480 USB webcam: 57 degrees across, its principal point a little off centre.
WEBCAM_INTRINSICS = Intrinsics(640, 480, 590.0, 590.0, 323.5, 236.0)
#: The webcam 650 mm above the base's origin, over the middle of the workspace, looking straight down.
T_BASE_WEBCAM = look_at(np.array([250.0, 0.0, 650.0]), np.array([250.0, 0.001, -64.0]))


class _WebcamRender(SimCamera):
    """The simulated D405's renderer with a webcam's lens (640 x 480 only)."""

    def intrinsics(self, width: int = 640, height: int = 480) -> Intrinsics:
        if (int(width), int(height)) != (WEBCAM_INTRINSICS.width, WEBCAM_INTRINSICS.height):
            raise ImageError(f"the simulated webcam streams at 640x480, not {width}x{height}")
        return WEBCAM_INTRINSICS


class Webcam:
    """A plain colour camera over a simulated world's table.

    Parameters
    ----------
    world : armstrong.sim.SimWorld
    T_base_camera : array_like, shape (4, 4), optional
        Its pose (mm); default :data:`T_BASE_WEBCAM`.
    seed : int
        Its sensor noise.

    Examples
    --------
    >>> from armstrong import sim
    >>> webcam = Webcam(sim.reset(0))
    >>> webcam.frame().shape
    (480, 640, 3)
    """

    def __init__(self, world: Any, T_base_camera: Any = None, seed: int = 0) -> None:
        self.world = world
        self.T_base_camera = np.array(T_BASE_WEBCAM if T_base_camera is None else T_base_camera, dtype=float)
        rig = dataclasses.replace(world.rig, T_base_camera=self.T_base_camera)
        self._render = _WebcamRender(SimpleNamespace(rig=rig, arm=world.arm), np.random.default_rng([seed, 5]))

    @property
    def intrinsics(self) -> Intrinsics:
        """What the webcam reports (640 x 480)."""
        return self._render.intrinsics()

    def frame(self) -> np.ndarray:
        """A new colour frame (BGR, uint8, 480 x 640 x 3): no depth."""
        color, _ = self._render.render(WEBCAM_INTRINSICS.width, WEBCAM_INTRINSICS.height)
        return color

    def tag_points(self, targets: Any) -> tuple[np.ndarray, np.ndarray]:
        """Move the world's arm to each target ``(x, y, z, r)`` and find the tag in the webcam's frame.

        Returns
        -------
        (uv, p_base)
            The tag centre's pixel (N, 2) and where the arm says it is (N, 3), mm, for the
            targets where the tag was found.
        """
        from armstrong.markers.apriltag import find_tag

        uv, p_base = [], []
        arm = self.world.arm
        for x, y, z, r in np.atleast_2d(np.asarray(targets, dtype=float)):
            arm.move_to(x, y, z, r)
            try:
                found = find_tag(self.frame(), self.intrinsics, WORKSHOP_TAG.size_mm, family=WORKSHOP_TAG.family)
            except ArmstrongError:
                continue
            p = arm.get_pose().position
            uv.append(np.asarray(found.center_px, dtype=float))
            p_base.append(
                (make_transform(rot_z(p.r, deg=True), [p.x, p.y, p.z]) @ self.world.rig.T_ee_tag_drawing)[:3, 3]
            )
        return np.array(uv).reshape(-1, 2), np.array(p_base).reshape(-1, 3)
