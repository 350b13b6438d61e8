"""Record of ``click_and_go(u, v, depth_image, depth_scale, fx, fy, ppx, ppy, T_base_to_camera)`` (notebook 07).

The workshop's click-and-go program as a graded exercise: the depth lookup at the pixel, the
deprojection and the transform to the base (the student's own ``deproject_pixel`` and
``camera_to_base``), then the two stops, above and on the target. The depth images are small
and every pixel's depth differs, so reading ``[u, v]`` instead of ``[v, u]`` shows.
"""

import numpy as np

from armstrong.grading.records import Example, Mistake, Record
from armstrong.grading.records.build import T
from armstrong.transforms import invert, rot_x, rot_z

#: How far above the target the arm stops first (mm): the docstring's 40 mm.
APPROACH_MM = 40.0


def _depth_image(rng: np.random.Generator, height: int = 60, width: int = 80) -> np.ndarray:
    """A small D405-like depth image (units of 0.1 mm): a tilted table with a box, no two pixels alike."""
    rows, columns = np.mgrid[0:height, 0:width]
    depth = 4500.0 + 9.0 * rows + 2.0 * columns + rng.uniform(0, 0.9, (height, width))
    depth[20:40, 30:50] -= 300.0  # an object 30 mm nearer
    return np.round(depth).astype(float)


def _case(rng: np.random.Generator, u: float, v: float) -> tuple:
    # a small image's camera: 80 x 60 pixels, a principal point off the centre, fx != fy
    T_base_camera = T(rot_z(rng.uniform(-0.8, 0.8)) @ rot_x(np.pi - rng.uniform(0.4, 0.8)), [300, -150, 450])
    return (u, v, _depth_image(rng), 0.0001, 61.0, 58.0, 41.5, 29.0, T_base_camera)


def _stops(E: np.ndarray, target: np.ndarray) -> np.ndarray:
    return np.array([target + [0.0, 0.0, APPROACH_MM], target])


def _target_from(u, v, depth, scale, fx, fy, ppx, ppy, T, *, row=None, column=None, mm=1000.0):
    row = int(round(v)) if row is None else row
    column = int(round(u)) if column is None else column
    z = float(np.asarray(depth)[row, column]) * scale * mm
    p_camera = np.array([(u - ppx) / fx * z, (v - ppy) / fy * z, z])
    return np.asarray(T)[:3, :3] @ p_camera + np.asarray(T)[:3, 3], p_camera


def _random(rng: np.random.Generator) -> tuple:
    return _case(rng, float(rng.uniform(5, 55)), float(rng.uniform(3, 57)))


RECORD = Record(
    name="click_and_go",
    notebook="07_click_and_go",
    returns="points",
    points=5.0,
    assessed=False,
    random_family="random pixels, depth images and camera poses over the table",
    calls=("deproject_pixel", "camera_to_base"),
    public=[
        Example(_case(np.random.default_rng(7), 36.0, 22.0), "a click on the object"),
        Example(_case(np.random.default_rng(70), 12.4, 47.6), "a click on the table, between pixels"),
    ],
    edge=[
        Example(_case(np.random.default_rng(71), 41.5, 29.0), "the principal point"),
        Example(_case(np.random.default_rng(72), 0.0, 0.0), "the image's corner"),
        Example(_case(np.random.default_rng(73), 79.0, 59.0), "the far corner"),
    ],
    random=_random,
    mistakes=[
        Mistake(
            "row_column_swapped",
            "the depth was read at [u, v]: the image is indexed [row, column]",
            "u is the column and v the row: a NumPy image is indexed image[row, column]",
            lambda E, u, v, d, s, fx, fy, ppx, ppy, T: (
                _stops(E, _target_from(u, v, d, s, fx, fy, ppx, ppy, T, row=int(round(u)), column=int(round(v)))[0])
                if round(u) < np.shape(d)[0] and round(v) < np.shape(d)[1]
                else None
            ),
        ),
        Mistake(
            "depth_scale_missing",
            "the depth image's units were used as millimetres (depth_scale not applied)",
            "depth_image holds units of depth_scale metres: turn them into mm before deprojecting",
            lambda E, u, v, d, s, fx, fy, ppx, ppy, T: _stops(E, _target_from(u, v, d, 1e-3, fx, fy, ppx, ppy, T)[0]),
        ),
        Mistake(
            "depth_in_metres",
            "the depth went to deproject_pixel in metres, not millimetres",
            "depth_image times depth_scale is in metres; deproject_pixel wants mm",
            lambda E, u, v, d, s, fx, fy, ppx, ppy, T: _stops(
                E, _target_from(u, v, d, s, fx, fy, ppx, ppy, T, mm=1.0)[0]
            ),
        ),
        Mistake(
            "camera_frame",
            "the stops are in the camera frame: the point was not taken to the base",
            "the arm moves in its base frame: map the point with your camera_to_base",
            lambda E, *args: _stops(E, _target_from(*args)[1]),
        ),
        Mistake(
            "inverse_calibration",
            "the point was mapped with the inverse of T_base_to_camera",
            "T_base_to_camera takes camera coordinates to base ones as it is",
            lambda E, u, v, d, s, fx, fy, ppx, ppy, T: _stops(
                E, (invert(T) @ np.append(_target_from(u, v, d, s, fx, fy, ppx, ppy, T)[1], 1.0))[:3]
            ),
        ),
        Mistake(
            "approach_below",
            "the approach point is below the target",
            "the base's z points up: the approach stop is 40 mm higher than the target",
            lambda E, *args: np.array([E[1] - [0.0, 0.0, APPROACH_MM], E[1]]),
        ),
        Mistake(
            "stops_reversed",
            "the stops are in the wrong order: the target first, then above it",
            "the arm must arrive from above: the approach point first, then down onto the target",
            lambda E, *args: E[::-1].copy(),
        ),
        Mistake(
            "no_approach",
            "there is no approach: both stops are the target",
            "stop 40 mm straight above the target first, so the arm comes down onto it",
            lambda E, *args: np.array([E[1], E[1]]),
        ),
    ],
)
