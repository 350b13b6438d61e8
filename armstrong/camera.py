"""The colour camera's model: intrinsics, projection and deprojection.

Pixel coordinates follow OpenCV and librealsense: ``u`` to the right, ``v`` down, the centre
of pixel ``(row, col)`` at ``(u, v) = (col, row)``. Points are in the camera's optical frame
(x right, y down, z forward), in millimetres.

Markers (AprilTag now) are found in :mod:`armstrong.markers`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from armstrong.errors import ImageError
from armstrong.transforms import as_points

__all__ = [
    "Intrinsics",
    "D405_INTRINSICS",
    "D405_LIKE_COEFFS",
    "D405_LIKE_LENS",
    "DISTORTION_MODELS",
    "project_points",
    "deproject_pixels",
    "distort_pixels",
    "undistort_pixels",
    "undistort_image",
    "lens_maps",
]

#: The lens models the kit understands, by librealsense's names (``rs.distortion``). Each maps
#: normalised pinhole coordinates ``(x, y) = (X/Z, Y/Z)`` to the raw image's as librealsense's
#: ``rs2_project_point_to_pixel`` does (librealsense ``src/rs.cpp`` lines 4052-4113 at commit
#: cacc8e7, declared in ``include/librealsense2/rsutil.h``):
#:
#: - ``brown_conrady``: ``(k1, k2, p1, p2, k3)`` as OpenCV's ``distCoeffs`` (rs.cpp 4070-4083);
#: - ``modified_brown_conrady``, ``inverse_brown_conrady``: the same coefficients, the tangential
#:   terms applied to the radially scaled point (rs.cpp 4056-4068: one formula for both);
#: - ``kannala_brandt4``: the fisheye model ``theta (1 + k1 theta^2 + ... + k4 theta^8)``,
#:   ``theta = atan(r)``, coefficients ``(k1, k2, k3, k4, 0)`` (rs.cpp 4096-4109);
#: - ``none``: a rectified stream.
DISTORTION_MODELS = ("brown_conrady", "modified_brown_conrady", "inverse_brown_conrady", "kannala_brandt4", "none")


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of one stream at one resolution (what ``rs.intrinsics`` holds).

    Attributes
    ----------
    width, height : int
        Image size in pixels.
    fx, fy : float
        Focal lengths in pixels.
    ppx, ppy : float
        Principal point in pixels (``u``, ``v`` of the optical axis).
    coeffs : tuple of float
        The lens model's five coefficients, as ``rs.intrinsics.coeffs`` holds them: ``(k1, k2,
        p1, p2, k3)`` for the Brown-Conrady models, ``(k1, k2, k3, k4, 0)`` for Kannala-Brandt
        (all zero: a rectified stream).
    model : str
        One of :data:`DISTORTION_MODELS`: ``"brown_conrady"`` (the default; OpenCV's model),
        ``"inverse_brown_conrady"`` (what librealsense reports for D4xx colour streams),
        ``"modified_brown_conrady"``, ``"kannala_brandt4"`` (fisheye) or ``"none"``.

    Raises
    ------
    ImageError
        A size or focal length that is not positive, a NaN or infinite figure, not five
        coefficients, or an unknown model.

    Examples
    --------
    >>> intr = Intrinsics(640, 480, 600.0, 600.0, 320.0, 240.0)
    >>> intr.camera_params
    (600.0, 600.0, 320.0, 240.0)
    >>> intr.K[0]
    array([600.,   0., 320.])
    >>> Intrinsics(640, 480, float("nan"), 600.0, 320.0, 240.0)
    Traceback (most recent call last):
    ...
    armstrong.errors.ImageError: Intrinsics: fx is nan; expected a finite number of pixels > 0 ...
    """

    width: int
    height: int
    fx: float
    fy: float
    ppx: float
    ppy: float
    coeffs: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)
    model: str = "brown_conrady"

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not float(value).is_integer() or value <= 0:
                raise ImageError(f"Intrinsics: {name} is {value!r}; expected a whole number of pixels > 0")
        for name in ("fx", "fy", "ppx", "ppy"):
            value = float(getattr(self, name))
            if not np.isfinite(value) or (name in ("fx", "fy") and value <= 0):
                need = "> 0" if name in ("fx", "fy") else "(any sign)"
                raise ImageError(
                    f"Intrinsics: {name} is {value}; expected a finite number of pixels {need} "
                    "(read them with get_intrinsics(profile), not by hand)"
                )
        coeffs = tuple(float(c) for c in self.coeffs)
        if len(coeffs) != 5 or not all(np.isfinite(coeffs)):
            raise ImageError(f"Intrinsics: coeffs {self.coeffs!r}; expected the lens model's five finite coefficients")
        if self.model not in DISTORTION_MODELS:
            raise ImageError(
                f"Intrinsics: lens model {self.model!r} is not one the kit can undistort "
                f"({', '.join(DISTORTION_MODELS)}): use a stream that reports one of them (the D4xx colour "
                "and depth streams do)"
            )
        object.__setattr__(self, "coeffs", coeffs)

    @property
    def distorted(self) -> bool:
        """Whether the lens model moves any pixel: nonzero coefficients, or a fisheye (``theta != tan(theta)``)."""
        return self.model == "kannala_brandt4" or (self.model != "none" and any(c != 0.0 for c in self.coeffs))

    @property
    def pinhole(self) -> Intrinsics:
        """The same camera without its lens model: what undistorted pixels (the detectors' corners) are in.

        Examples
        --------
        >>> Intrinsics(640, 480, 600.0, 600.0, 320.0, 240.0, (0.1, 0, 0, 0, 0)).pinhole.distorted
        False
        """
        return replace(self, coeffs=(0.0,) * 5, model="none")

    @property
    def camera_params(self) -> tuple[float, float, float, float]:
        """``(fx, fy, ppx, ppy)``: the order pupil_apriltags' ``camera_params`` wants."""
        return (float(self.fx), float(self.fy), float(self.ppx), float(self.ppy))

    @property
    def K(self) -> np.ndarray:
        """The 3x3 camera matrix ``[[fx, 0, ppx], [0, fy, ppy], [0, 0, 1]]`` (pixels)."""
        return np.array([[self.fx, 0.0, self.ppx], [0.0, self.fy, self.ppy], [0.0, 0.0, 1.0]])


def _d405_vga(hd: Intrinsics) -> Intrinsics:
    # The D4xx stereo imagers give VGA by cropping their native 1280x800 to 4:3 (1066.7x800)
    # and scaling by 0.6 (the D435's depth at 640x480 has fx = 0.6 x its 1280x800 fx).
    scale = 0.6
    return Intrinsics(
        640,
        480,
        hd.fx * scale,
        hd.fy * scale,
        (hd.ppx - (1280 - 1280 * 5 / 6) / 2) * scale,
        (hd.ppy + 40.0) * scale,
    )


# The D405's colour image comes from its left imager (OV9782 RGB, native 1280x800). The table
# holds the pinhole figures; the lens comes on top (D405_LIKE_LENS). Figures of a real unit:
# realsense-ros issue #3289 reports the D405's rectified 848x480 stream at fx = fy = 426.564,
# ppx = 434.611; 848x480 is the 1280x720 image scaled by 848/1280, giving fx = fy = 643.87 and
# ppx = 656.02 at 1280x720. That issue does not give ppy; it is set near the centre, as on
# other D4xx units. The FOV at 1280x720 is then 89.6 x 58.4 degrees, inside the datasheet's
# 87 x 58 (+-3) degrees.
_D405_HD = Intrinsics(1280, 720, 643.87, 643.87, 656.02, 358.91)
#: Distortion coefficients ``(k1, k2, p1, p2, k3)`` of a D400 colour stream as librealsense
#: reports them: a D455's, with the model ``inverse_brown_conrady`` (librealsense issue #9551),
#: which is what librealsense gives every D4xx colour stream, the D405's included
#: (``src/ds/d400/d400-private.cpp`` lines 277 and 371 at commit cacc8e7). The D405's colour
#: comes from a wide OV9782 lens like the D455's; the realistic simulator renders with these.
D405_LIKE_COEFFS = (-0.0565, 0.0682, 0.00037, 0.00069, -0.0218)
#: The D405-like lens in each of librealsense's models, ``rs.intrinsics.coeffs`` order. The
#: Brown-Conrady variants share the coefficients (their formulas differ only in where the
#: tangential terms apply: 0.02 px here). Kannala-Brandt's are a least-squares fit of its
#: ``theta_d(theta)`` to the radial profile out to the 1280x720 image's corners (within 0.1 px
#: of it); that model has no tangential terms, which move the corners by up to 2 px.
D405_LIKE_LENS: dict[str, tuple[float, ...]] = {
    "brown_conrady": D405_LIKE_COEFFS,
    "modified_brown_conrady": D405_LIKE_COEFFS,
    "inverse_brown_conrady": D405_LIKE_COEFFS,
    "kannala_brandt4": (0.2865, 0.0563, 0.3492, -0.1363, 0.0),
    "none": (0.0, 0.0, 0.0, 0.0, 0.0),
}
#: Colour-stream intrinsics of a D405, by ``(width, height)`` (the pinhole part; no lens).
D405_INTRINSICS: dict[tuple[int, int], Intrinsics] = {
    (1280, 720): _D405_HD,
    (640, 480): _d405_vga(_D405_HD),
}


def project_points(intrinsics: Intrinsics, p_camera: ArrayLike) -> np.ndarray:
    """Pixel coordinates of points in the camera frame (pinhole: the undistorted image's pixels).

    Detections are kept in the same undistorted pixels (:mod:`armstrong.markers.apriltag`), so
    model and measurement agree; :func:`distort_pixels` gives the raw image's pixel.

    Parameters
    ----------
    intrinsics : Intrinsics
    p_camera : array_like, shape (N, 3) or (3,)
        Points in the camera's optical frame (x right, y down, z forward), mm.

    Returns
    -------
    numpy.ndarray, shape (N, 2) or (2,)
        ``(u, v)`` in pixels (u right, v down); NaN for a point at or behind the camera
        (``z <= 0``), which has no image.

    Examples
    --------
    >>> intr = Intrinsics(640, 480, 600.0, 600.0, 320.0, 240.0)
    >>> project_points(intr, [[0, 0, 500], [100, -50, 500]])
    array([[320., 240.],
           [440., 180.]])
    """
    points = as_points(p_camera, name="p_camera")
    single = points.ndim == 1
    points = points.reshape(-1, 3)
    z = points[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = np.column_stack(
            [intrinsics.fx * points[:, 0] / z + intrinsics.ppx, intrinsics.fy * points[:, 1] / z + intrinsics.ppy]
        )
    uv[z <= 0] = np.nan
    return uv[0] if single else uv


def _normalised(intrinsics: Intrinsics, uv: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    pixels = np.asarray(uv, dtype=float).reshape(-1, 2)
    return (pixels[:, 0] - intrinsics.ppx) / intrinsics.fx, (pixels[:, 1] - intrinsics.ppy) / intrinsics.fy


def _pixels(intrinsics: Intrinsics, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.column_stack([x * intrinsics.fx + intrinsics.ppx, y * intrinsics.fy + intrinsics.ppy])


def _radial(coeffs: tuple[float, ...], r2: np.ndarray) -> np.ndarray:
    k1, k2, _, _, k3 = coeffs
    return 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))


def _kb4_series(coeffs: tuple[float, ...], theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kannala-Brandt's ``theta_d(theta)`` and its derivative."""
    k1, k2, k3, k4, _ = coeffs
    t2 = theta * theta
    value = theta * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))
    slope = 1.0 + t2 * (3.0 * k1 + t2 * (5.0 * k2 + t2 * (7.0 * k3 + 9.0 * t2 * k4)))
    return value, slope


def _largest(change: np.ndarray) -> float:
    """The largest finite ``|change|`` (NaN pixels stay NaN and do not hold the iteration up)."""
    finite = np.abs(change[np.isfinite(change)])
    return float(finite.max(initial=0.0))


#: Below this normalised radius a fisheye point is the axis (librealsense's ``FLT_EPSILON``).
_KB4_AXIS = float(np.finfo(np.float32).eps)


def distort_pixels(intrinsics: Intrinsics, uv_ideal: ArrayLike) -> np.ndarray:
    """Where the lens puts pixels of the ideal pinhole image: the stream's lens model, as librealsense.

    ``distort_pixels(intr, project_points(intr, p))`` is librealsense's
    ``rs2_project_point_to_pixel(intr, p)`` for every model of :data:`DISTORTION_MODELS`
    (``tests/test_lens_models.py`` checks it against pyrealsense2).

    Parameters
    ----------
    intrinsics : Intrinsics
    uv_ideal : array_like, shape (N, 2)
        Pixels of the undistorted (pinhole) image.

    Returns
    -------
    numpy.ndarray, shape (N, 2)
        The same points in the camera's raw image.

    Examples
    --------
    >>> intr = Intrinsics(640, 480, 600.0, 600.0, 320.0, 240.0, (-0.05, 0.0, 0.0, 0.0, 0.0))
    >>> np.round(distort_pixels(intr, [[320, 240], [620, 240]]), 2)
    array([[320.  , 240.  ],
           [616.25, 240.  ]])
    """
    x, y = _normalised(intrinsics, uv_ideal)
    c, model = intrinsics.coeffs, intrinsics.model
    if model == "none":
        return _pixels(intrinsics, x, y)
    if model == "kannala_brandt4":
        r = np.maximum(np.hypot(x, y), _KB4_AXIS)
        scale = _kb4_series(c, np.arctan(r))[0] / r
        return _pixels(intrinsics, x * scale, y * scale)
    r2 = x * x + y * y
    p1, p2 = c[2], c[3]
    xr, yr = x * _radial(c, r2), y * _radial(c, r2)
    # Brown-Conrady's tangential terms use the undistorted point; the modified and inverse
    # models' use the radially scaled one (rs.cpp 4064-4065 against 4078-4079).
    xt, yt = (x, y) if model == "brown_conrady" else (xr, yr)
    xd = xr + 2.0 * p1 * xt * yt + p2 * (r2 + 2.0 * xt * xt)
    yd = yr + 2.0 * p2 * xt * yt + p1 * (r2 + 2.0 * yt * yt)
    return _pixels(intrinsics, xd, yd)


def undistort_pixels(intrinsics: Intrinsics, uv_raw: ArrayLike) -> np.ndarray:
    """The pinhole pixels of raw image pixels: the inverse of :func:`distort_pixels`, by iteration.

    As librealsense's ``rs2_deproject_pixel_to_point`` (``src/rs.cpp`` 4123-4208): fixed-point
    iteration for the Brown-Conrady models, Newton's method on ``theta`` for Kannala-Brandt.
    librealsense iterates 10 and 4 times; the kit iterates until the change is below 1e-12
    (at most 50 times). librealsense does not undistort ``modified_brown_conrady`` (rs.cpp 4125:
    "Cannot deproject from a forward-distorted image"); the kit inverts its projection, which
    is the same as ``inverse_brown_conrady``'s.

    Parameters
    ----------
    intrinsics : Intrinsics
    uv_raw : array_like, shape (N, 2)
        Pixels of the camera's image (what a click or the detector gives).

    Returns
    -------
    numpy.ndarray, shape (N, 2)
        The pixels where a pinhole camera with the same ``fx, fy, ppx, ppy`` sees those points;
        the input unchanged when the stream has no distortion; NaN for a pixel no point gives
        (outside where a strong lens model folds back on itself).

    Examples
    --------
    >>> intr = Intrinsics(640, 480, 600.0, 600.0, 320.0, 240.0, (-0.05, 0.0, 0.0, 0.0, 0.0))
    >>> np.round(undistort_pixels(intr, distort_pixels(intr, [[620.0, 400.0]])), 6)
    array([[620., 400.]])
    >>> fisheye = Intrinsics(640, 480, 600.0, 600.0, 320.0, 240.0, (0.02, -0.01, 0.0, 0.0, 0.0), "kannala_brandt4")
    >>> np.round(undistort_pixels(fisheye, distort_pixels(fisheye, [[620.0, 400.0]])), 6)
    array([[620., 400.]])
    """
    uv = np.asarray(uv_raw, dtype=float).reshape(-1, 2)
    if not intrinsics.distorted:
        return uv.copy()
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # a diverging pixel ends as NaN
        pinhole = _invert_lens(intrinsics, uv)
        # Beyond the radius where a strong lens folds back, no pinhole point gives the pixel:
        # say so (NaN) rather than return where the iteration stopped.
        missed = ~(np.abs(distort_pixels(intrinsics, pinhole) - uv).max(axis=1) < 1e-3)
    pinhole[missed] = np.nan
    return pinhole


def _invert_lens(intrinsics: Intrinsics, uv: np.ndarray) -> np.ndarray:
    xd, yd = _normalised(intrinsics, uv)
    c = intrinsics.coeffs
    if intrinsics.model == "kannala_brandt4":
        rd = np.maximum(np.hypot(xd, yd), _KB4_AXIS)
        theta = rd.copy()
        for _ in range(50):
            value, slope = _kb4_series(c, theta)
            step = (value - rd) / slope
            theta = theta - step
            if _largest(step) < 1e-12:
                break
        scale = np.tan(theta) / rd
        return _pixels(intrinsics, xd * scale, yd * scale)
    p1, p2 = c[2], c[3]
    after_radial = intrinsics.model != "brown_conrady"
    x, y = xd.copy(), yd.copy()
    for _ in range(50):
        r2 = x * x + y * y
        radial = _radial(c, r2)
        xt, yt = (x * radial, y * radial) if after_radial else (x, y)
        x_new = (xd - 2.0 * p1 * xt * yt - p2 * (r2 + 2.0 * xt * xt)) / radial
        y_new = (yd - 2.0 * p2 * xt * yt - p1 * (r2 + 2.0 * yt * yt)) / radial
        change = _largest(np.concatenate([x_new - x, y_new - y]))
        x, y = x_new, y_new
        if change < 1e-12:
            break
    return _pixels(intrinsics, x, y)


def undistort_image(intrinsics: Intrinsics, image: ArrayLike) -> np.ndarray:
    """The image a pinhole camera with the same ``fx, fy, ppx, ppy`` would take: the lens undone.

    Each pixel of the result is sampled (bilinearly) where the lens model puts it in the raw
    image (:func:`distort_pixels`); pixels the raw image does not cover are black. Straight
    lines come out straight, and a detector that assumes a pinhole camera (pupil_apriltags'
    pose) is then right on it.

    Parameters
    ----------
    intrinsics : Intrinsics
        Of the stream the image came from.
    image : array_like, shape (H, W) or (H, W, 3)
        The raw image (``H, W`` the intrinsics' height and width).

    Returns
    -------
    numpy.ndarray
        Same shape and dtype; a copy of the input when the stream has no distortion.

    Examples
    --------
    >>> intr = Intrinsics(64, 48, 40.0, 40.0, 32.0, 24.0, (-0.3, 0.0, 0.0, 0.0, 0.0))
    >>> image = np.zeros((48, 64), np.uint8)
    >>> image[24, 32] = 255
    >>> out = undistort_image(intr, image)
    >>> out.shape, int(out[24, 32])
    ((48, 64), 255)
    """
    import cv2

    pixels = np.asarray(image)
    if pixels.shape[:2] != (intrinsics.height, intrinsics.width):
        raise ImageError(
            f"image is {pixels.shape[1] if pixels.ndim > 1 else '?'}x{pixels.shape[0]} but the intrinsics are for "
            f"{intrinsics.width}x{intrinsics.height}: use the intrinsics of the stream the image came from"
        )
    if not intrinsics.distorted:
        return pixels.copy()
    map_u, map_v = lens_maps(intrinsics, "raw")
    return cv2.remap(np.ascontiguousarray(pixels), map_u, map_v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)


def lens_maps(intrinsics: Intrinsics, into: str) -> tuple[np.ndarray, np.ndarray]:
    """``cv2.remap``'s maps over the whole image: where each pixel is in the other image.

    Parameters
    ----------
    intrinsics : Intrinsics
    into : str
        ``"raw"``: for each pinhole pixel, where the lens puts it (:func:`distort_pixels`; to
        undistort an image). ``"pinhole"``: for each raw pixel, where it is in the pinhole image
        (:func:`undistort_pixels`; to render through the lens).

    Returns
    -------
    map_u, map_v : numpy.ndarray, shape (H, W), float32

    Examples
    --------
    >>> intr = Intrinsics(64, 48, 40.0, 40.0, 32.0, 24.0, (-0.3, 0.0, 0.0, 0.0, 0.0))
    >>> map_u, map_v = lens_maps(intr, "raw")
    >>> float(map_u[24, 32]), float(map_u[24, 63]) < 63
    (32.0, True)
    """
    if into not in ("raw", "pinhole"):
        raise ImageError(f"lens_maps: into is {into!r}; expected 'raw' or 'pinhole'")
    v, u = np.mgrid[0 : intrinsics.height, 0 : intrinsics.width]
    grid = np.column_stack([u.ravel(), v.ravel()]).astype(float)
    mapped = distort_pixels(intrinsics, grid) if into == "raw" else undistort_pixels(intrinsics, grid)
    return mapped[:, 0].reshape(u.shape).astype(np.float32), mapped[:, 1].reshape(u.shape).astype(np.float32)


def deproject_pixels(intrinsics: Intrinsics, uv: ArrayLike, depth_mm: ArrayLike) -> np.ndarray:
    """The camera-frame points seen at pixels ``uv`` at depths ``depth_mm`` (inverse of projection).

    A raw pixel is first undistorted with the stream's lens model (:func:`undistort_pixels`),
    as librealsense's ``rs2_deproject_pixel_to_point`` does. A depth of 0 (no depth) gives
    the camera's origin and NaN gives NaN: check the depth first (``clickgo.depth_at_pixel``).

    Parameters
    ----------
    intrinsics : Intrinsics
    uv : array_like, shape (N, 2) or (2,)
        Pixel coordinates (u right, v down).
    depth_mm : array_like, shape (N,) or scalar
        The points' ``z`` in the camera frame (what a depth image holds), mm.

    Returns
    -------
    numpy.ndarray, shape (N, 3) or (3,)
        Points in the camera frame, mm.

    Examples
    --------
    >>> intr = Intrinsics(640, 480, 600.0, 600.0, 320.0, 240.0)
    >>> deproject_pixels(intr, [440, 180], 500.0)
    array([100., -50., 500.])
    """
    pixels = np.asarray(uv, dtype=float)
    if pixels.shape[-1:] != (2,) or pixels.ndim > 2:
        raise ImageError(f"uv: expected a pixel (2,) or pixels (N, 2), got shape {pixels.shape}")
    single = pixels.ndim == 1
    pixels = undistort_pixels(intrinsics, pixels.reshape(-1, 2))
    z = np.broadcast_to(np.asarray(depth_mm, dtype=float).reshape(-1), (len(pixels),))
    points = np.column_stack(
        [(pixels[:, 0] - intrinsics.ppx) / intrinsics.fx * z, (pixels[:, 1] - intrinsics.ppy) / intrinsics.fy * z, z]
    )
    return points[0] if single else points
