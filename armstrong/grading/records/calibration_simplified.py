"""Record of ``calibration_simplified(poses, pose_Rs, pose_ts)`` (notebook 06): the slides' whole calibration.

Its inputs are what notebook 06 collects: the Dobot's poses and the detector's ``pose_R``,
``pose_t`` (metres) for each sample, from a rig whose camera looks at the table obliquely
(so that the workshop's Euler-angle average stays away from +-180 deg), with detector noise.
The student's function calls the student's own exercises, so a wrong helper makes it fail
too: ``calls`` names them, and the feedback says to fix those first. Among them is
``get_gripper_to_tag``, the student's own rig's mount: so every case is made on a rig with a
given mount (:func:`~armstrong.grading.records.build.on_mount`), the public and edge ones
once per mount a rig may carry, and a student is checked on their own rig's.
"""

import threading

import numpy as np

from armstrong.grading.records import Example, Mistake, Record
from armstrong.grading.records.build import (
    Rz,
    T,
    case_mount,
    euler,
    from_euler,
    inverse,
    pose,
    random_rotation,
    rotation_means,
    xyz,
)
from armstrong.markers.tag import mounts_in_use
from armstrong.transforms import rot_x, rot_z


def _rig(rng: np.random.Generator, count: int, T_ee_tag: np.ndarray | None = None) -> tuple:
    """``count`` samples of a random oblique rig with this mount (default :func:`case_mount`), noisy detections."""
    T_ee_tag = case_mount() if T_ee_tag is None else T_ee_tag
    T_base_camera = T(
        rot_z(rng.uniform(-0.6, 0.6)) @ rot_x(np.deg2rad(rng.uniform(115, 145))),
        [rng.uniform(150, 300), rng.uniform(250, 400), rng.uniform(300, 450)],
    )
    T_camera_base = inverse(T_base_camera)
    poses, pose_Rs, pose_ts = [], [], []
    for _ in range(count):
        p = pose(rng.uniform(170, 290), rng.uniform(-90, 90), rng.uniform(0, 120), rng.uniform(-60, 60))
        T_camera_tag = T_camera_base @ T(Rz(p["r"]), xyz(p)) @ T_ee_tag
        poses.append(p)
        # A rough detector (1-2.5 deg, ~2 mm): enough spread that averaging the matrices
        # entry by entry, or using one sample, shows.
        pose_Rs.append(T_camera_tag[:3, :3] @ random_rotation(rng, 2.5))
        pose_ts.append(((T_camera_tag[:3, 3] + rng.normal(0.0, 2.0, 3)) / 1e3).reshape(3, 1))
    return tuple(poses), tuple(pose_Rs), tuple(pose_ts)


#: The last case's estimates, per thread (grading threads judge cases at once), by variant.
_LAST = threading.local()


def _estimates(poses, pose_Rs, pose_ts, **variant):
    """Each sample's T_base_camera, made as :func:`_variant_estimates` makes them, once per case and variant.

    A wrong answer's judging asks for the same ones up to four times (the accepted means, one
    sample, the entry-by-entry mean): they are kept for the case being judged (its arguments,
    the same objects, and its rig's mount) and shared, never written to.
    """
    case = (poses, pose_Rs, pose_ts, case_mount().tobytes())
    kept = getattr(_LAST, "kept", None)
    if kept is None or kept[0][3] != case[3] or any(a is not b for a, b in zip(kept[0][:3], case[:3], strict=True)):
        kept = _LAST.kept = (case, {})
    key = tuple(sorted(variant.items()))
    if key not in kept[1]:
        kept[1][key] = _variant_estimates(poses, pose_Rs, pose_ts, **variant)
    return list(kept[1][key])


def _variant_estimates(poses, pose_Rs, pose_ts, *, invert_detection=True, invert_mount=False, mm=1e3):
    T_ee_tag, out = (inverse(case_mount()) if invert_mount else case_mount()), []
    for p, R, t in zip(poses, pose_Rs, pose_ts, strict=True):
        T_camera_tag = T(R, np.ravel(t) * mm)
        link = inverse(T_camera_tag) if invert_detection else T_camera_tag
        out.append(T(Rz(p["r"]), xyz(p)) @ T_ee_tag @ link)
    return out


def _euler_mean(estimates) -> np.ndarray:
    angles = np.mean([euler(M[:3, :3]) for M in estimates], axis=0)
    return T(from_euler(angles), np.mean([M[:3, 3] for M in estimates], axis=0))


def _proper_means(estimates) -> list[np.ndarray]:
    """Each proper rotation mean of the samples' estimates, with their mean translation."""
    t = np.mean([M[:3, 3] for M in estimates], axis=0)
    return [T(R, t) for R in rotation_means(estimates)]


RECORD = Record(
    name="calibration_simplified",
    notebook="06_calibration_simplified",
    returns="transform",
    points=8.0,
    assessed=True,
    random_family="random rigs: 3 to 9 samples of a camera over the table",
    calls=(
        "get_robot_base_to_ee",
        "get_gripper_to_tag",
        "get_camera_to_tag",
        "invert_transform",
        "get_robot_base_to_camera",
        "average_transforms",
    ),
    time_limit_s=4.0,
    public=[
        Example(_rig(np.random.default_rng(seed), count, M), label, mount=name)
        for name, M in mounts_in_use().items()
        for seed, count, label in ((6, 4, "four samples"), (60, 7, "seven samples"))
    ],
    edge=[
        Example(_rig(np.random.default_rng(seed), count, M), label, mount=name)
        for name, M in mounts_in_use().items()
        for seed, count, label in ((61, 1, "a single sample"), (62, 2, "two samples"), (63, 15, "fifteen samples"))
    ],
    random=lambda rng: _rig(rng, int(rng.integers(3, 10))),
    # the workshop's angle average is the reference; a proper rotation mean is right too
    accept=lambda E, *args: _proper_means(_estimates(*args)),
    mistakes=[
        Mistake(
            "detection_not_inverted",
            "the detection was chained without inverting it",
            "the detector gives T_camera_tag; the chain needs the tag-to-camera direction",
            lambda E, *args: _euler_mean(_estimates(*args, invert_detection=False)),
        ),
        Mistake(
            "mount_inverted",
            "the mount was chained the wrong way round: T_tag_ee instead of T_ee_tag",
            "get_gripper_to_tag already returns the direction the chain needs: use it as it is, not inverted",
            # named wherever it shows: on a mount that is not its own inverse (the slides' is)
            lambda E, *args: (
                None
                if np.allclose(inverse(case_mount()), case_mount())
                else _euler_mean(_estimates(*args, invert_mount=True))
            ),
        ),
        Mistake(
            "one_sample",
            "only one sample was used",
            "compute T_base_camera for every sample in the loop, collect them in a list, "
            "then return average_transforms(list)",
            lambda E, *args: [_estimates(*args)[0], _estimates(*args)[-1]] if len(args[0]) > 1 else None,
        ),
        Mistake(
            "mean_of_matrices",
            "the samples were averaged entry by entry",
            "average with your average_transforms (angles and translations), not np.mean of the matrices",
            lambda E, *args: np.mean(_estimates(*args), axis=0),
        ),
        Mistake(
            "metres",
            "the detector's translations were used in metres",
            "get_camera_to_tag converts the detector's metres to mm: use it on each detection",
            lambda E, *args: _euler_mean(_estimates(*args, mm=1.0)),
        ),
    ],
)
