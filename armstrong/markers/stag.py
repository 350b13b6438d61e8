"""STag markers (the eye-in-hand article's choice): drawn from their codebooks, found by stag-python.

stag-python detects STag markers but cannot draw them, so :func:`stag_image` draws one from
its codeword and the marker's geometry (``data/stag/``: the STag project's codebooks, MIT
licence, and the geometry of its marker generator). :func:`detect_stags` finds them with
``stag.detectMarkers`` and measures each pose from the four corners with ``solvePnP``.

The marker frame is the kit's: origin at the black square's centre, x right, y down as seen
on its face, z into the marker; ``size_mm`` is the black square's edge.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache, lru_cache
from importlib import resources

import numpy as np
from numpy.typing import ArrayLike

from armstrong.camera import Intrinsics, undistort_pixels
from armstrong.errors import ImageError, TagNotVisibleError
from armstrong.markers.pose import pose_from_corners

__all__ = ["LIBRARIES", "MARGIN", "codeword", "stag_image", "MarkerDetection", "detect_stags", "find_stag"]

#: The codebooks shipped (minimum Hamming distance -> number of markers).
LIBRARIES = {15: 766, 17: 157, 19: 38, 21: 12, 23: 6}
#: White margin around the black square, as a fraction of its edge (the image is 1 + 2 * MARGIN wide).
MARGIN = 0.125
_WHITE_DISC = 0.40
_CODE_R = 0.35
_CIRCLE_RATIO = 0.062482177287080  # code circle radius / code region diameter
# (rho, theta) of the 12 circles of one quadrant, as fractions of the code region's diameter.
_QUADRANT = [
    (0.088363142525988, 0.785398163397448),
    (0.206935928182607, 0.459275804122858),
    (0.206935928182607, np.pi / 2 - 0.459275804122858),
    (0.313672146827381, 0.200579720495241),
    (0.327493143484516, 0.591687617505840),
    (0.327493143484516, np.pi / 2 - 0.591687617505840),
    (0.313672146827381, np.pi / 2 - 0.200579720495241),
    (0.437421957035861, 0.145724938287167),
    (0.437226762361658, 0.433363129825345),
    (0.430628029742607, 0.785398163397448),
    (0.437226762361658, np.pi / 2 - 0.433363129825345),
    (0.437421957035861, np.pi / 2 - 0.145724938287167),
]


@cache
def _codebook(library_hd: int) -> tuple[str, ...]:
    if library_hd not in LIBRARIES:
        raise ImageError(f"STag library HD{library_hd} is not shipped: use one of {sorted(LIBRARIES)}")
    text = resources.files("armstrong.markers").joinpath(f"data/stag/HD{library_hd}.txt").read_text()
    return tuple(line.strip() for line in text.splitlines() if line.strip())


def codeword(marker_id: int, library_hd: int = 21) -> np.ndarray:
    """The 48 bits of STag ``marker_id`` in library HD``library_hd`` (1 = black circle).

    Examples
    --------
    >>> bits = codeword(0)
    >>> bits.shape, bits.dtype
    ((48,), dtype('uint8'))
    """
    book = _codebook(int(library_hd))
    if not 0 <= int(marker_id) < len(book):
        raise ImageError(f"STag id {marker_id} does not exist in HD{library_hd} (ids 0..{len(book) - 1})")
    return np.frombuffer(book[int(marker_id)].encode(), np.uint8) - ord("0")


def _circle_centres() -> np.ndarray:
    """(48, 2) centres in code-region units: (0, 0) its bounding square's top-left, (1, 1) bottom-right."""
    centres = []
    for q in range(4):
        for rho, theta in _QUADRANT:
            angle = theta + q * np.pi / 2
            centres.append((0.5 + rho * np.cos(angle), 0.5 - rho * np.sin(angle)))
    return np.array(centres)


@lru_cache(maxsize=32)
def stag_image(marker_id: int = 0, library_hd: int = 21, pixels: int = 1000) -> np.ndarray:
    """STag ``marker_id`` with its white margin, as a grey image (0 black, 255 white).

    Drawn at 1000 pixels as the STag generator draws it (code circles, fillers between close
    black circles, a morphological closing of the black shapes inside the code region, the
    circles redrawn), then resized by area to ``pixels``. The black square spans
    ``[MARGIN, 1 + MARGIN]`` of the ``1 + 2 * MARGIN`` wide image.

    Returns
    -------
    numpy.ndarray, shape (pixels, pixels), uint8 (read-only)

    Examples
    --------
    >>> image = stag_image(3, 21, 250)
    >>> image.shape, int(image[0, 0]), int(image[40, 40])
    ((250, 250), 255, 0)
    """
    import cv2

    bits = codeword(marker_id, library_hd)
    n = 1000
    unit = n / (1 + 2 * MARGIN)  # pixels per black-square edge
    image = np.full((n, n), 255, np.uint8)
    lo, hi = round(MARGIN * unit), round((1 + MARGIN) * unit)
    image[lo:hi, lo:hi] = 0
    centre = n / 2
    shift = 4  # draw with sub-pixel precision
    scale = 1 << shift

    def disc(img, xy, radius, value):
        centre_px = (round(xy[0] * scale), round(xy[1] * scale))
        cv2.circle(img, centre_px, round(radius * scale), value, -1, cv2.LINE_AA, shift)

    disc(image, (centre, centre), _WHITE_DISC * unit, 255)
    diameter = 2 * _CODE_R * unit
    corner = centre - _CODE_R * unit
    centres = corner + _circle_centres() * diameter
    radius = _CIRCLE_RATIO * diameter
    code = np.full((n, n), 255, np.uint8)
    black = np.flatnonzero(bits)
    for j in black:
        disc(code, centres[j], radius, 0)
    for a in range(len(black)):
        for b in range(a + 1, len(black)):
            pa, pb = centres[black[a]], centres[black[b]]
            if np.linalg.norm(pa - pb) < 4 * radius:
                disc(code, (pa + pb) / 2, 0.7 * radius, 0)
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (25, 25))
    code = 255 - cv2.morphologyEx(255 - code, cv2.MORPH_CLOSE, kernel)
    for j, bit in enumerate(bits):
        disc(code, centres[j], radius, 0 if bit else 255)
    region = np.zeros((n, n), np.uint8)
    disc(region, (centre, centre), _CODE_R * unit, 255)
    image = np.where(region > 127, code, image).astype(np.uint8)
    if pixels != n:
        image = cv2.resize(image, (int(pixels), int(pixels)), interpolation=cv2.INTER_AREA)
    image.setflags(write=False)
    return image


@dataclass
class MarkerDetection:
    """One marker found in an image.

    Attributes
    ----------
    marker_id : int
    corners_px : numpy.ndarray, shape (4, 2)
        The black square's corners ``(u, v)``: top-left, top-right, bottom-right, bottom-left
        as seen on the marker's face (the order of :func:`armstrong.markers.pose.marker_corners_mm`),
        in undistorted (pinhole) pixels on a stream with a lens, as
        :func:`armstrong.camera.project_points` gives them.
    T_camera_marker : numpy.ndarray, shape (4, 4)
        The marker's pose in the camera frame, mm (solvePnP on the corners).
    """

    marker_id: int
    corners_px: np.ndarray
    T_camera_marker: np.ndarray


def _gray(image: ArrayLike) -> np.ndarray:
    import cv2

    pixels = np.asarray(image)
    if pixels.dtype != np.uint8 or pixels.ndim not in (2, 3):
        raise ImageError(f"expected a uint8 grey (H, W) or BGR (H, W, 3) image, got {pixels.dtype} {pixels.shape}")
    return cv2.cvtColor(pixels, cv2.COLOR_BGR2GRAY) if pixels.ndim == 3 else pixels


def detect_stags(
    image: ArrayLike, intrinsics: Intrinsics, size_mm: float, library_hd: int = 21
) -> list[MarkerDetection]:
    """Find STag markers with stag-python and measure each one's pose ``T_camera_marker`` (mm).

    Examples
    --------
    >>> from armstrong.camera import D405_INTRINSICS
    >>> detect_stags(np.full((480, 640), 200, np.uint8), D405_INTRINSICS[(640, 480)], 50.0)
    []
    """
    import stag

    gray = _gray(image)
    if gray.shape != (intrinsics.height, intrinsics.width):
        raise ImageError(
            f"image is {gray.shape[1]}x{gray.shape[0]} but the intrinsics are for "
            f"{intrinsics.width}x{intrinsics.height}: use the intrinsics of the stream the image came from"
        )
    corners, ids, _ = stag.detectMarkers(np.ascontiguousarray(gray), int(library_hd))
    found = []
    for quad, marker_id in zip(corners, np.asarray(ids).reshape(-1), strict=True):
        # stag-python's corners already follow the kit's pixel convention (pixel centres at integers)
        # and its order (top-left, top-right, bottom-right, bottom-left as seen on the face). They are
        # found in the raw image; on a stream with a lens (a real D405's colour) they are kept
        # undistorted, as AprilTag's are, so that every model of the kit projects pinhole.
        uv = undistort_pixels(intrinsics, np.asarray(quad, dtype=float).reshape(4, 2))
        if np.all(np.isfinite(uv)):
            found.append(MarkerDetection(int(marker_id), uv, pose_from_corners(uv, size_mm, intrinsics.pinhole)))
    return found


def find_stag(
    image: ArrayLike, intrinsics: Intrinsics, size_mm: float, marker_id: int, library_hd: int = 21
) -> MarkerDetection:
    """The one STag with ``marker_id``, or a :class:`TagNotVisibleError` that says what to do.

    Examples
    --------
    >>> from armstrong.camera import D405_INTRINSICS
    >>> find_stag(np.full((480, 640), 200, np.uint8), D405_INTRINSICS[(640, 480)], 50.0, 0)
    Traceback (most recent call last):
    ...
    armstrong.errors.TagNotVisibleError: STag 0 (HD21) not visible: ...
    """
    found = detect_stags(image, intrinsics, size_mm, library_hd)
    for detection in found:
        if detection.marker_id == int(marker_id):
            return detection
    others = sorted(d.marker_id for d in found)
    seen = f" (the camera sees STag(s) {others}: is the id right?)" if others else ""
    raise TagNotVisibleError(
        f"STag {marker_id} (HD{library_hd}) not visible: move the arm so the marker is inside the image, "
        "at least 7 cm from the camera (the D405's minimum range) and not seen too obliquely; check the "
        f"lighting{seen}"
    )
