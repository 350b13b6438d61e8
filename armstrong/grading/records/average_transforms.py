"""Record of ``average_transforms(transforms)`` (notebook 06): the workshop's angle-and-translation mean."""

import numpy as np

from armstrong.grading.records import Example, Mistake, Record
from armstrong.grading.records.build import T, euler, from_euler, random_rotation
from armstrong.transforms import make_transform, rot_x, rot_y, rot_z


def _angles(transforms) -> np.ndarray:
    return np.array([euler(np.asarray(M, dtype=float)[:3, :3]) for M in transforms])


def _t_mean(transforms) -> np.ndarray:
    return np.mean([np.asarray(M, dtype=float)[:3, 3] for M in transforms], axis=0)


def _reversed_order(angles: np.ndarray) -> np.ndarray:
    """``R_x(rx) @ R_y(ry) @ R_z(rz)``: the angles rebuilt in the wrong order."""
    rx, ry, rz = angles
    return rot_x(rx) @ rot_y(ry) @ rot_z(rz)


def _random(rng: np.random.Generator) -> tuple:
    # Near one pose, angles away from +-180 deg (where the workshop's Euler average breaks).
    centre = T(rot_z(rng.uniform(-2.5, 2.5)) @ rot_x(rng.uniform(-2.5, 2.5)), rng.uniform(-500, 500, 3))
    count = int(rng.integers(3, 9))
    return ([centre @ T(random_rotation(rng, 3.0), rng.normal(0.0, 2.0, size=3)) for _ in range(count)],)


RECORD = Record(
    name="average_transforms",
    notebook="06_calibration_simplified",
    returns="transform",
    points=4.0,  # 2 to the collection loop (with 2 of camera_to_base's, which gave 5 to click_and_go)
    assessed=True,
    random_family="3 to 8 transforms near one random pose, angles away from +-180 deg",
    calls=("rotation_x", "rotation_y", "rotation_z"),  # the docstring suggests rebuilding with them
    public=[
        Example(([np.eye(4), make_transform(t=[10, 0, 0])],), "the docstring's example"),
        Example(([make_transform(rot_z(a), [100 + a, 0, 300]) for a in (0.2, 0.25, 0.3)],), "three turns about z"),
        Example(
            (
                [
                    make_transform(rot_z(0.3 + d) @ rot_y(-0.2 + d) @ rot_x(0.9 - d), [50 - d, 20 + 9 * d, 400 * d])
                    for d in (0.0, 0.02, 0.05)
                ],
            ),
            "turns about every axis",
        ),
    ],
    edge=[
        Example(([make_transform(rot_z(0.4) @ rot_x(0.2), [120, -40, 300])],), "a single transform"),
        Example(([make_transform(rot_z(0.4) @ rot_x(0.2), [120, -40, 300])] * 3,), "identical transforms"),
        Example(([make_transform(t=[-10, 0, 0]), make_transform(t=[10, 4, -6])],), "pure translations"),
        Example(([make_transform(rot_z(a)) for a in (-0.1, 0.0, 0.1, 0.2)],), "rotations about z only"),
    ],
    random=_random,
    mistakes=[
        Mistake(
            "first_only",
            "one of the transforms came back, not their average",
            "average over all the transforms in the list: each angle and each translation",
            lambda E, Ms: [np.asarray(Ms[0], float), np.asarray(Ms[-1], float)] if len(Ms) > 1 else None,
        ),
        Mistake(
            "mean_of_matrices",
            "the matrices were averaged entry by entry",
            "the mean of rotation matrices is not a rotation: average the three angles of each rotation, "
            "then build one rotation from the mean angles",
            lambda E, Ms: np.mean(np.asarray(Ms, float), axis=0),
        ),
        Mistake(
            "rotation_not_averaged",
            "only the translation was averaged",
            "average the rotation angles too, not only T[:3, 3]",
            lambda E, Ms: [T(np.asarray(Ms[i])[:3, :3], _t_mean(Ms)) for i in (0, -1)],
        ),
        Mistake(
            "translation_not_averaged",
            "only the rotation was averaged",
            "average the translations T[:3, 3] too",
            lambda E, Ms: [T(E[:3, :3], np.asarray(Ms[i])[:3, 3]) for i in (0, -1)],
        ),
        Mistake(
            "euler_order",
            "the rotation was rebuilt in the wrong order",
            "the angles were read for R = R_z(rz) @ R_y(ry) @ R_x(rx): rebuild in that same order",
            lambda E, Ms: T(_reversed_order(_angles(Ms).mean(0)), _t_mean(Ms)),
        ),
        Mistake(
            "degrees_as_radians",
            "the mean angles (radians, from np.arctan2) were used as degrees",
            "np.arctan2 and np.arcsin return radians, while your rotation_x/y/z take degrees: "
            "convert with np.rad2deg before rebuilding",
            lambda E, Ms: T(from_euler(np.deg2rad(_angles(Ms).mean(0))), _t_mean(Ms)),
        ),
    ],
)
