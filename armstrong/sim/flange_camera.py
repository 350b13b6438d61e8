"""The simulated D405 on the myCobot's flange: it moves with the arm and looks at the table.

The same camera model as the stationary one (``armstrong.camera.D405_INTRINSICS``, the depth
noise and depth units of :mod:`armstrong.sim.render`), but a different scene: seen from the
flange, the world is the table plane with the marker on it, so each pixel's ray is cut with
that plane (exact for any pose and for the intrinsics' distortion), its point looked up in the
marker's image (an STag from :func:`armstrong.markers.stag.stag_image` or an AprilTag from
:func:`armstrong.sim.tag_image.tag_bits`) or the table's, at 2x2 samples per pixel. Colour gets
the stationary camera's blur and sensor noise; depth is the plane's z plus the D4xx noise, and
none closer than the D405's minimum range (70 mm at 640x480).

:func:`start_pipeline` serves these frames through a pyrealsense2 software device, so the
workshop's ``process_frames`` and ``get_camera_intrinsics`` work on the flange camera as they
do on the stationary one.
"""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache
from typing import Any

import numpy as np

from armstrong.camera import D405_INTRINSICS, D405_LIKE_LENS, Intrinsics, undistort_pixels
from armstrong.errors import ImageError
from armstrong.sim.faults import true_intrinsics
from armstrong.sim.render import DEPTH_UNITS_M, depth_sigma_mm
from armstrong.transforms import invert

__all__ = ["FlangeCamera", "marker_texture", "start_pipeline", "MIN_RANGE_MM"]

#: The D405's nearest depth by resolution (datasheet "min-Z"), mm.
MIN_RANGE_MM = {(640, 480): 70.0, (1280, 720): 100.0}
#: Camera frames per second (the rig's clock advances by one frame per capture).
FPS = 30.0
_SUPERSAMPLE = 2
_COLOR_NOISE = 2.0
_BLUR_SIGMA = 0.7
_TABLE_MM_PER_PX = 1.0
_TABLE_HALF_MM = 450.0
_BACKGROUND = 60.0
#: Noise banks are this many pixels larger than a frame; each frame takes a random window.
_BANK_PAD = 64


def marker_texture(spec: Any, pixels: int) -> tuple[np.ndarray, float]:
    """The marker's printed image (grey, read-only) and its white margin as a fraction of the black square.

    Examples
    --------
    >>> from armstrong.markers.pose import MarkerSpec
    >>> image, margin = marker_texture(MarkerSpec("apriltag", 0, 40.0), 96)
    >>> image.shape, margin
    ((96, 96), 0.25)
    """
    return _texture(spec.kind, spec.marker_id, spec.library_hd, spec.family, int(pixels))


@lru_cache(maxsize=32)
def _texture(kind: str, marker_id: int, library_hd: int, family: str, pixels: int) -> tuple[np.ndarray, float]:
    import cv2

    if kind == "stag":
        from armstrong.markers.stag import MARGIN, stag_image

        return stag_image(marker_id, library_hd, pixels), MARGIN
    if kind == "apriltag":
        from armstrong.sim.tag_image import tag_bits

        bits = tag_bits(marker_id, family)
        margin_cells = 2
        plate = np.pad(bits, margin_cells, constant_values=1) * np.uint8(255)
        image = cv2.resize(plate, (pixels, pixels), interpolation=cv2.INTER_NEAREST)
        image.setflags(write=False)
        return image, margin_cells / bits.shape[0]
    raise ImageError(f"unknown marker kind {kind!r}: 'stag' or 'apriltag'")


@lru_cache(maxsize=4)
def _rays(intr: Intrinsics) -> np.ndarray:
    """(H*s, W*s, 2) float32: each sample's ray (x/z, y/z) in the camera frame, distortion undone.

    The lens is undone by the kit's inverse of librealsense's projection
    (:func:`armstrong.camera.undistort_pixels`, every model); NaN where a pixel sees no ray.
    """
    s = _SUPERSAMPLE
    u = (np.arange(intr.width * s) + 0.5) / s - 0.5
    v = (np.arange(intr.height * s) + 0.5) / s - 0.5
    uv = np.stack(np.meshgrid(u, v), axis=-1).reshape(-1, 2)
    xy = (undistort_pixels(intr, uv) - [intr.ppx, intr.ppy]) / [intr.fx, intr.fy]
    return xy.reshape(intr.height * s, intr.width * s, 2).astype(np.float32)


@lru_cache(maxsize=4)
def _table_texture(seed: int) -> np.ndarray:
    """A light wooden table top, grey levels, one pixel per mm over +-450 mm around the base."""
    import cv2

    rng = np.random.default_rng([seed, 9])
    n = int(2 * _TABLE_HALF_MM / _TABLE_MM_PER_PX)
    coarse = cv2.resize(rng.standard_normal((24, 24)).astype(np.float32), (n, n), interpolation=cv2.INTER_CUBIC)
    grain = np.sin(np.linspace(0, 140 * np.pi, n, dtype=np.float32))[None, :] * 0.5
    fine = cv2.GaussianBlur(rng.standard_normal((n, n)).astype(np.float32), (0, 0), 1.5)
    return np.clip(150 + 12 * coarse + 6 * grain + 4 * fine, 0, 255).astype(np.float32)


class FlangeCamera:
    """The flange camera of an :class:`~armstrong.sim.eye_in_hand.EyeInHandWorld`.

    Parameters
    ----------
    world : EyeInHandWorld
        Provides ``T_base_camera()``, ``T_base_marker()``, ``rig`` and the clock ``time_s``.
    rng : numpy.random.Generator
        All of the camera's noise.
    """

    def __init__(self, world: Any, rng: np.random.Generator) -> None:
        self.world = world
        self.rng = rng
        self.frames = 0
        self._bank_seed = int(rng.integers(2**63))
        self._banks: dict = {}

    def intrinsics(self, width: int = 640, height: int = 480) -> Intrinsics:
        """The D405's colour (and aligned depth) intrinsics at a resolution.

        On a rig with a lens (the realistic profile) they carry the D405-like coefficients with the
        model ``inverse_brown_conrady``, as a real D405 reports them (the stationary camera's lens).
        """
        try:
            nominal = D405_INTRINSICS[(int(width), int(height))]
        except KeyError:
            sizes = ", ".join(f"{w}x{h}" for w, h in D405_INTRINSICS)
            raise ImageError(f"the simulated D405 streams at {sizes}, not {width}x{height}") from None
        if not getattr(getattr(self.world, "errors", None), "lens", False):
            return nominal
        return replace(nominal, coeffs=D405_LIKE_LENS["inverse_brown_conrady"], model="inverse_brown_conrady")

    def true_intrinsics(self, width: int = 640, height: int = 480) -> Intrinsics:
        """What the flange camera's optics really are: the reported intrinsics off by the rig's errors."""
        reported = self.intrinsics(width, height)
        errors = getattr(self.world, "errors", None)
        return reported if errors is None else true_intrinsics(reported, errors)

    def true_T_camera_marker(self) -> np.ndarray:
        """The marker's true pose in the camera frame now (mm)."""
        return invert(self.world.T_base_camera()) @ self.world.T_base_marker()

    def render(self, width: int = 640, height: int = 480) -> tuple[np.ndarray, np.ndarray]:
        """A new frame (the clock advances by one frame): BGR colour and depth aligned to it.

        Returns
        -------
        color_bgr : numpy.ndarray, shape (H, W, 3), uint8
        depth : numpy.ndarray, shape (H, W), uint16
            The camera frame's z in units of :data:`armstrong.sim.render.DEPTH_UNITS_M`; 0 where none.
        """
        import cv2

        intr = self.true_intrinsics(width, height)  # drawn as the optics are; reported as the camera says
        rays = _rays(intr)
        T_marker_camera = invert(self.world.T_base_marker()) @ self.world.T_base_camera()
        R, o = T_marker_camera[:3, :3].astype(np.float32), T_marker_camera[:3, 3].astype(np.float32)
        # A ray o + s * R (x, y, 1) meets the marker's plane z = 0 (the table top) at s = -o_z / (R (x, y, 1))_z;
        # s is also the point's depth (camera z), since the ray's own z is 1.
        dz = rays[..., 0] * R[2, 0] + rays[..., 1] * R[2, 1] + R[2, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            s = -o[2] / dz
        visible = np.isfinite(s) & (s > 0)
        s = np.where(visible, s, 0).astype(np.float32)
        mx = o[0] + s * (rays[..., 0] * R[0, 0] + rays[..., 1] * R[0, 1] + R[0, 2])
        my = o[1] + s * (rays[..., 0] * R[1, 0] + rays[..., 1] * R[1, 1] + R[1, 2])
        gray = self._shade_table(mx, my, visible)
        self._draw_marker(gray, mx, my, s, intr)
        gray = np.where(visible, gray, np.float32(_BACKGROUND))
        gray = cv2.resize(gray, (intr.width, intr.height), interpolation=cv2.INTER_AREA)
        blur = float(getattr(getattr(self.world, "errors", None), "blur", 0.0))
        gray = cv2.GaussianBlur(gray, (0, 0), float(np.hypot(_BLUR_SIGMA, blur)))
        tint = np.array([0.93, 1.0, 1.06], np.float32)  # warm white light
        color_noise, depth_noise = self._noise(intr)
        sensor = np.float32(_COLOR_NOISE * max(1.0, blur))  # a blurred bench is a dimmer one: more noise
        color = np.clip(gray[..., None] * tint + color_noise * sensor, 0, 255).astype(np.uint8)
        depth_mm = cv2.resize(s, (intr.width, intr.height), interpolation=cv2.INTER_AREA)
        depth_mm = depth_mm + depth_noise * depth_sigma_mm(depth_mm, intr.fx).astype(np.float32)
        near = MIN_RANGE_MM.get((intr.width, intr.height), 70.0)
        depth = np.where(depth_mm > near, np.round(depth_mm / (DEPTH_UNITS_M * 1000.0)), 0)
        self.frames += 1
        self.world.time_s += 1.0 / FPS
        return color, np.clip(depth, 0, 65535).astype(np.uint16)

    def _noise(self, intr: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
        """Unit Gaussian noise for a frame: a random window of banks drawn once per resolution (fast)."""
        key = (intr.width, intr.height)
        if key not in self._banks:
            bank_rng = np.random.default_rng(self._bank_seed)
            shape = (intr.height + _BANK_PAD, intr.width + _BANK_PAD)
            self._banks[key] = (
                bank_rng.standard_normal((*shape, 3), dtype=np.float32),
                bank_rng.standard_normal(shape, dtype=np.float32),
            )
        color_bank, depth_bank = self._banks[key]
        (cy, cx), (dy, dx) = self.rng.integers(_BANK_PAD, size=(2, 2))
        h, w = intr.height, intr.width
        return color_bank[cy : cy + h, cx : cx + w], depth_bank[dy : dy + h, dx : dx + w]

    def _shade_table(self, mx: np.ndarray, my: np.ndarray, visible: np.ndarray) -> np.ndarray:
        import cv2

        # Table coordinates: marker-plane points back in the base frame (x, y), then texture pixels.
        T_base_marker = self.world.T_base_marker()
        R, t = T_base_marker[:2, :2].astype(np.float32), T_base_marker[:2, 3].astype(np.float32)
        bx = R[0, 0] * mx + R[0, 1] * my + t[0]
        by = R[1, 0] * mx + R[1, 1] * my + t[1]
        scale = np.float32(1.0 / _TABLE_MM_PER_PX)
        map_x = (bx + _TABLE_HALF_MM) * scale - 0.5
        map_y = (by + _TABLE_HALF_MM) * scale - 0.5
        texture = _table_texture(self.world.seed)
        border = {"borderMode": cv2.BORDER_CONSTANT, "borderValue": _BACKGROUND}
        return cv2.remap(texture, map_x, map_y, cv2.INTER_LINEAR, **border)

    def _draw_marker(self, gray: np.ndarray, mx: np.ndarray, my: np.ndarray, s: np.ndarray, intr: Intrinsics) -> None:
        import cv2

        spec = self.world.rig.marker
        # Pick the texture's resolution from the marker's size on screen (no aliasing, no blur).
        z = abs(float(self.true_T_camera_marker()[2, 3]))
        on_screen = spec.size_mm * intr.fx * _SUPERSAMPLE / max(z, 1.0)
        pixels = int(min(2000, max(64, 2 ** np.ceil(np.log2(on_screen * 1.5)))))
        image, margin = marker_texture(spec, pixels)
        plate = spec.size_mm * (1 + 2 * margin)
        per_mm = np.float32(pixels / plate)
        inside = (np.abs(mx) < plate / 2) & (np.abs(my) < plate / 2) & (s > 0)
        rows, cols = np.flatnonzero(inside.any(axis=1)), np.flatnonzero(inside.any(axis=0))
        if rows.size == 0:
            return
        box = np.s_[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1]  # remap only around the marker
        map_x = (mx[box] + np.float32(plate / 2)) * per_mm - 0.5
        map_y = (my[box] + np.float32(plate / 2)) * per_mm - 0.5
        paper = cv2.remap(image.astype(np.float32), map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        # Printed ink is not pure black, paper not pure white.
        ink = np.float32(28.0) + paper * np.float32((232.0 - 28.0) / 255.0)
        gray[box] = np.where(inside[box], ink, gray[box])


def start_pipeline(world: Any, width: int = 640, height: int = 480, fps: int = 30) -> tuple[Any, Any]:
    """``(pipeline, align)`` of the flange camera through a pyrealsense2 software device.

    The frames come from ``world.camera`` (an :class:`armstrong.sim.eye_in_hand.EyeInHandWorld`) and pass
    through the real librealsense: ``armstrong.realsense.process_frames(pipeline, align)``
    returns them as it does on the stationary camera.
    """
    from armstrong import realsense
    from armstrong.sim import d405

    rs = realsense._pyrealsense2()
    pipeline, _profile = d405.start(rs, world, width, height, fps, camera=world.camera)
    return pipeline, rs.align(rs.stream.color)
