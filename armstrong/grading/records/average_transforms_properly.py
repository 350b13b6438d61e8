"""Record of ``average_transforms_properly(transforms)`` (notebook 06, "fix the average"): a proper rotation mean.

Any proper rotation mean is right (chordal, quaternion, geodesic: they agree far inside the
tolerance at a sample's spread); the workshop's angle average is named where it wraps, as on
a camera looking straight down.
"""

import numpy as np

from armstrong.grading.records import Example, Mistake, Record
from armstrong.grading.records.build import T, euler, from_euler, random_rotation, rotation_means
from armstrong.transforms import make_transform, rot_x, rot_y, rot_z


def _t_mean(Ms) -> np.ndarray:
    return np.mean([np.asarray(M, dtype=float)[:3, 3] for M in Ms], axis=0)


def _around(centre: np.ndarray, rng: np.random.Generator, count: int, spread_deg: float = 2.0) -> tuple:
    samples = [centre @ T(random_rotation(rng, spread_deg), rng.normal(0.0, 2.0, 3)) for _ in range(count)]
    return (samples,)


def _looking_down(rng: np.random.Generator, count: int) -> tuple:
    """A camera straight above the table (roll 180 deg), any yaw: where the angle average wraps."""
    return _around(T(rot_z(rng.uniform(-np.pi, np.pi)) @ rot_x(np.pi), [240.0, 0.0, 560.0]), rng, count)


def _random(rng: np.random.Generator) -> tuple:
    if rng.random() < 0.5:
        return _looking_down(rng, int(rng.integers(4, 10)))
    centre = T(rot_z(rng.uniform(-3, 3)) @ rot_y(rng.uniform(-1, 1)), rng.uniform(-400, 400, 3))
    return _around(centre, rng, int(rng.integers(3, 10)))


RECORD = Record(
    name="average_transforms_properly",
    notebook="06_calibration_simplified",
    returns="transform",
    points=4.0,
    assessed=False,
    random_family="3 to 8 transforms near one random pose, some turned past +-180 deg about one axis",
    public=[
        Example(_looking_down(np.random.default_rng(66), 6), "a camera looking straight down"),
        Example(
            _around(make_transform(rot_z(0.4) @ rot_x(2.3), [300, -150, 450]), np.random.default_rng(67), 5),
            "an oblique camera",
        ),
    ],
    edge=[
        Example(([make_transform(rot_z(0.4) @ rot_x(0.2), [120, -40, 300])],), "a single transform"),
        Example(([make_transform(rot_x(np.pi), [0, 0, 500])] * 3,), "identical transforms, a half turn"),
        Example(([make_transform(t=[-10, 0, 0]), make_transform(t=[10, 4, -6])],), "pure translations"),
    ],
    random=_random,
    accept=lambda E, Ms: [T(R, _t_mean(Ms)) for R in rotation_means(Ms)],
    mistakes=[
        Mistake(
            "angle_average",
            "this is the workshop's angle average: it wraps where an angle crosses +-180 deg",
            "a proper rotation mean works on the rotations themselves, never on their angles",
            lambda E, Ms: T(
                from_euler(np.mean([euler(np.asarray(M, float)[:3, :3]) for M in Ms], axis=0)), _t_mean(Ms)
            ),
        ),
        Mistake(
            "not_projected",
            "the mean of the rotation matrices came back as it is: it is not a rotation",
            "the entry-by-entry mean is only nearly a rotation: find the rotation nearest to it (an SVD)",
            lambda E, Ms: np.mean(np.asarray(Ms, float), axis=0),
        ),
        Mistake(
            "transposed",
            "the rotation is the transpose (the inverse) of the mean",
            "with U, S, Vt = np.linalg.svd(M), the nearest rotation is U @ Vt, not its transpose",
            lambda E, Ms: T(E[:3, :3].T, E[:3, 3]),
        ),
        Mistake(
            "first_only",
            "one of the transforms came back, not their average",
            "average over all the transforms in the list: rotations and translations",
            lambda E, Ms: [np.asarray(Ms[0], float), np.asarray(Ms[-1], float)] if len(Ms) > 1 else None,
        ),
        Mistake(
            "translation_not_averaged",
            "only the rotation was averaged",
            "average the translations T[:3, 3] too",
            lambda E, Ms: [T(E[:3, :3], np.asarray(Ms[i])[:3, 3]) for i in (0, -1)],
        ),
    ],
)
