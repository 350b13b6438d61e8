"""Record of ``solve_three_pose_eye_in_hand(Es, Cs)`` (notebook 09): AX = XB in closed form from three poses."""

import numpy as np

from armstrong.grading.records import Example, Mistake, Record
from armstrong.grading.records.build import T, inverse, random_rotation
from armstrong.transforms import invert, make_transform, rot_x, rot_y, rot_z


def _session(T_ee_camera: np.ndarray, T_base_marker: np.ndarray, turns: list) -> tuple:
    """Three flange poses looking down at the marker, turned as ``turns`` says, and what the camera sees."""
    E = tuple(
        T(rot_x(np.pi) @ rot_x(a) @ rot_y(b) @ rot_z(c), [220.0 + 40 * a, -80.0 + 30 * b, 260.0]) for a, b, c in turns
    )
    C = tuple(inverse(e @ T_ee_camera) @ T_base_marker for e in E)  # unchecked: the same bits as invert
    return E, C


_MOUNT = make_transform(rot_z(0.15) @ rot_y(0.19), [-21.5, -0.7, 59.7])  # the article's camera flange
_MARKER = make_transform(rot_z(0.6) @ rot_x(np.pi), [215.0, -90.0, 0.0])


def _random(rng: np.random.Generator) -> tuple:
    mount = T(random_rotation(rng, 20.0), rng.uniform([-40, -20, 40], [0, 20, 80]))
    marker = T(rot_z(rng.uniform(-np.pi, np.pi)) @ rot_x(np.pi), [rng.uniform(180, 250), 0.0, 0.0])
    turns = [
        (0.0, 0.0, 0.0),
        (rng.uniform(0.2, 0.5), 0.0, rng.uniform(-0.5, 0.5)),
        (0.0, rng.uniform(-0.5, -0.2), rng.uniform(-0.5, 0.5)),
    ]
    E, C = _session(mount, marker, turns)
    # The detector's noise (0.2 deg, 0.3 mm): with it only this closed form gives this answer, not
    # any AX = XB solver (a least-squares one, e.g. armstrong.methods.axxb.eye_in_hand, differs).
    noisy = tuple(c @ T(random_rotation(rng, 0.2), rng.normal(0.0, 0.3, 3)) for c in C)
    return E, noisy


def _variant(E, C, make_B=lambda C, k: C[k] @ invert(C[0]), transpose: bool = False):
    """The closed form with one slip: another marker motion ``make_B``, or R_X transposed before t is solved."""
    from armstrong.methods.axxb import _kabsch
    from armstrong.transforms import axis_angle_from_rotation

    A = [invert(E[k]) @ E[0] for k in (1, 2)]
    B = [make_B(C, k) for k in (1, 2)]
    a = np.array([axis_angle_from_rotation(M[:3, :3]) for M in A])
    b = np.array([axis_angle_from_rotation(M[:3, :3]) for M in B])
    R = _kabsch(np.vstack([b, np.cross(b[0], b[1])]), np.vstack([a, np.cross(a[0], a[1])]))
    R = R.T if transpose else R
    M = np.vstack([A_k[:3, :3] - np.eye(3) for A_k in A])
    d = np.concatenate([R @ B_k[:3, 3] - A_k[:3, 3] for A_k, B_k in zip(A, B, strict=True)])
    X = np.eye(4)
    X[:3, :3], X[:3, 3] = R, np.linalg.lstsq(M, d, rcond=None)[0]
    return X


RECORD = Record(
    name="solve_three_pose_eye_in_hand",
    notebook="09_eye_in_hand_calibration",
    returns="transform",
    points=6.0,
    assessed=True,
    random_family="three noisy flange poses turned about two axes",
    public=[
        Example(
            _session(_MOUNT, _MARKER, [(0, 0, 0), (0.35, 0, 0.2), (0, -0.3, -0.25)]), "the article's camera flange"
        ),
        Example(
            _session(
                make_transform(rot_x(-0.2) @ rot_z(1.2), [15.0, -30.0, 45.0]),
                _MARKER,
                [(0, 0, 0.1), (-0.4, 0, -0.3), (0.1, 0.45, 0.4)],
            ),
            "a camera turned on its mount",
        ),
    ],
    edge=[
        Example(
            _session(make_transform(t=[0.0, 0.0, 60.0]), _MARKER, [(0, 0, 0), (0.3, 0, 0), (0, 0.3, 0)]),
            "a camera on the flange's axis, looking along it",
        ),
        Example(_session(_MOUNT, _MARKER, [(0, 0, 0), (1.2, 0, 0.9), (0, -1.1, -1.0)]), "large turns (about 80 deg)"),
    ],
    random=_random,
    mistakes=[
        Mistake(
            "inverse_returned",
            "the camera's pose was returned the other way round (T_camera_ee)",
            "X = T_ee_camera is the camera's pose in the flange frame; you returned its inverse",
            lambda E, Es, Cs: invert(E),
        ),
        Mistake(
            "marker_motion_reversed",
            "the marker's motion was taken as inv(C_k) @ C_0",
            "with the camera on the flange the marker's apparent motion is B_k = C_k @ inv(C_0) "
            "(inv(C_k) @ C_0 is the eye-to-hand formula)",
            lambda E, Es, Cs: _variant(Es, Cs, lambda C, k: invert(C[k]) @ C[0]),
        ),
        Mistake(
            "translation_sign",
            "the translation has the wrong sign",
            "(R_A - I) t_X = R_X t_B - t_A: move t_A to the right-hand side with its minus sign",
            lambda E, Es, Cs: make_transform(E[:3, :3], -E[:3, 3]),
        ),
        Mistake(
            "rotation_transposed",
            "R_X came out transposed (the SVD's U and V swapped)",
            "R_X maps the marker's axes b onto the flange's a: svd(B.T @ A), then R = Vt.T @ D @ U.T",
            lambda E, Es, Cs: _variant(Es, Cs, transpose=True),
        ),
    ],
)
