"""Rigid transforms as 4x4 homogeneous matrices.

Conventions (see ``shared/conventions.md``): ``T_a_b`` is the pose of frame ``b`` in
frame ``a``; it maps points ``p_a = T_a_b @ p_b``; translations are in millimetres; angles
are radians unless a function says ``deg``.

Every public function here, and every public entry of the kit that takes a transform,
passes its input through :func:`as_transform` (or :func:`as_rotation`), the one validator
whose messages say what is wrong.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from armstrong.errors import TransformError

__all__ = [
    "as_rotation",
    "as_transform",
    "as_points",
    "make_transform",
    "rot_x",
    "rot_y",
    "rot_z",
    "invert",
    "compose",
    "transform_points",
    "rotation_angle",
    "rotation_error_deg",
    "translation_error_mm",
    "pose_error",
    "mean_rotation",
    "mean_transform",
    "euler_xyz_from_rotation",
    "rotation_from_euler_xyz",
    "rotation_from_axis_angle",
    "axis_angle_from_rotation",
    "look_at",
]

#: How far ``R.T @ R`` may be from the identity (max abs entry) for ``R`` to count as a
#: rotation. Loose enough for float32 input and a few products, tight enough to catch a
#: scaled or sheared matrix.
ORTHONORMAL_TOL = 1e-4


def _as_float_array(value: ArrayLike, name: str) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TransformError(f"{name}: expected numbers in an array, got {type(value).__name__} ({exc})") from None
    return array


def as_rotation(R: ArrayLike, name: str = "R") -> np.ndarray:
    """Convert and check a 3x3 rotation matrix.

    Parameters
    ----------
    R : array_like, shape (3, 3)
        Candidate rotation (any numeric array-like: list, float32, ...).
    name : str
        How to name the matrix in an error message.

    Returns
    -------
    numpy.ndarray, shape (3, 3), float64
        A copy of ``R``.

    Raises
    ------
    TransformError
        With a message that says what is wrong: shape, NaN, not orthonormal, reflection.

    Examples
    --------
    >>> as_rotation(np.eye(3)).shape
    (3, 3)
    >>> as_rotation(np.diag([1.0, 1.0, -1.0]))
    Traceback (most recent call last):
    ...
    armstrong.errors.TransformError: R: det(R) is -1.000: this is a reflection, not a rotation ...
    """
    array = _as_float_array(R, name)
    if array.shape != (3, 3):
        raise TransformError(f"{name}: expected a 3x3 rotation matrix, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise TransformError(f"{name}: contains NaN or infinity")
    det = float(np.linalg.det(array))
    if det < 0:
        raise TransformError(
            f"{name}: det(R) is {det:.3f}: this is a reflection, not a rotation (did you flip just one axis?)"
        )
    deviation = float(np.max(np.abs(array.T @ array - np.eye(3))))
    if deviation > ORTHONORMAL_TOL:
        raise TransformError(
            f"{name}: the rotation part is not orthonormal (R.T @ R differs from the identity "
            f"by {deviation:.3g}); its columns must be unit length and at right angles. "
            "Is it scaled (mm vs m), or built from degrees used as radians?"
        )
    return array.copy()


def as_transform(T: ArrayLike, name: str = "T") -> np.ndarray:
    """Convert and check a 4x4 homogeneous rigid transform.

    Parameters
    ----------
    T : array_like, shape (4, 4)
        Candidate transform; translation in millimetres.
    name : str
        How to name the matrix in an error message (e.g. ``"T_base_camera"``).

    Returns
    -------
    numpy.ndarray, shape (4, 4), float64
        A copy of ``T``.

    Raises
    ------
    TransformError
        If the shape is not (4, 4), an entry is not finite, the bottom row is not
        ``[0, 0, 0, 1]`` or the upper-left 3x3 is not a rotation.

    Examples
    --------
    >>> as_transform([[1, 0, 0, 10], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])[0, 3]
    np.float64(10.0)
    >>> as_transform(np.eye(3), name="T_base_ee")
    Traceback (most recent call last):
    ...
    armstrong.errors.TransformError: T_base_ee: expected a 4x4 homogeneous matrix, got shape (3, 3)
    """
    array = _as_float_array(T, name)
    if array.shape != (4, 4):
        hint = ""
        if array.shape == (3, 4):
            hint = " (the bottom row [0, 0, 0, 1] is missing)"
        raise TransformError(f"{name}: expected a 4x4 homogeneous matrix, got shape {array.shape}{hint}")
    if not np.all(np.isfinite(array)):
        raise TransformError(f"{name}: contains NaN or infinity")
    if not np.allclose(array[3], [0.0, 0.0, 0.0, 1.0], atol=1e-9):
        raise TransformError(f"{name}: the bottom row must be [0, 0, 0, 1], got {np.round(array[3], 6).tolist()}")
    as_rotation(array[:3, :3], name=f"{name} (rotation part)")
    return array.copy()


def as_points(points: ArrayLike, name: str = "points") -> np.ndarray:
    """Convert and check 3D points: shape (3,) or (N, 3), finite.

    Examples
    --------
    >>> as_points([1, 2, 3]).shape
    (3,)
    """
    array = _as_float_array(points, name)
    if array.shape[-1:] != (3,) or array.ndim > 2:
        raise TransformError(f"{name}: expected a point (3,) or points (N, 3), got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise TransformError(f"{name}: contains NaN or infinity")
    return array.copy()


def make_transform(R: ArrayLike | None = None, t: ArrayLike | None = None) -> np.ndarray:
    """Build ``[[R, t], [0, 1]]``.

    Parameters
    ----------
    R : array_like, shape (3, 3), optional
        Rotation; identity if omitted.
    t : array_like, shape (3,), optional
        Translation in millimetres; zero if omitted.

    Returns
    -------
    numpy.ndarray, shape (4, 4)

    Examples
    --------
    >>> make_transform(t=[1, 2, 3])[:3, 3]
    array([1., 2., 3.])
    """
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = as_rotation(R)
    if t is not None:
        translation = _as_float_array(t, "t").reshape(-1)
        if translation.shape != (3,) or not np.all(np.isfinite(translation)):
            raise TransformError(f"t: expected 3 finite numbers, got {np.asarray(t).tolist()}")
        T[:3, 3] = translation
    return T


def _angle(angle: float, deg: bool) -> float:
    value = float(angle)
    if not np.isfinite(value):
        raise TransformError(f"angle: expected a finite number, got {angle}")
    return float(np.deg2rad(value)) if deg else value


def rot_x(angle: float, *, deg: bool = False) -> np.ndarray:
    """Rotation about x by ``angle`` (radians, or degrees with ``deg=True``), shape (3, 3).

    Examples
    --------
    >>> np.round(rot_x(90, deg=True) @ [0, 1, 0], 6) + 0.0
    array([0., 0., 1.])
    """
    a = _angle(angle, deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float, *, deg: bool = False) -> np.ndarray:
    """Rotation about y by ``angle`` (radians, or degrees with ``deg=True``), shape (3, 3).

    Examples
    --------
    >>> np.round(rot_y(90, deg=True) @ [0, 0, 1], 6) + 0.0
    array([1., 0., 0.])
    """
    a = _angle(angle, deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float, *, deg: bool = False) -> np.ndarray:
    """Rotation about z by ``angle`` (radians, or degrees with ``deg=True``), shape (3, 3).

    Examples
    --------
    >>> np.round(rot_z(90, deg=True) @ [1, 0, 0], 6) + 0.0
    array([0., 1., 0.])
    """
    a = _angle(angle, deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def invert(T: ArrayLike) -> np.ndarray:
    """Inverse of a rigid transform, ``[[R.T, -R.T t], [0, 1]]`` (exact, no general inverse).

    Examples
    --------
    >>> T = make_transform(rot_z(0.3), [10, 20, 30])
    >>> np.allclose(invert(T) @ T, np.eye(4))
    True
    """
    T = as_transform(T)
    R, t = T[:3, :3], T[:3, 3]
    return make_transform(R.T, -R.T @ t)


def compose(*transforms: ArrayLike) -> np.ndarray:
    """Product of transforms, left to right: ``compose(T_a_b, T_b_c) == T_a_c``.

    Examples
    --------
    >>> T_a_b = make_transform(t=[1, 0, 0])
    >>> T_b_c = make_transform(t=[0, 2, 0])
    >>> compose(T_a_b, T_b_c)[:3, 3]
    array([1., 2., 0.])
    """
    result = np.eye(4)
    for index, T in enumerate(transforms):
        result = result @ as_transform(T, name=f"transform {index + 1}")
    return result


def transform_points(T_a_b: ArrayLike, p_b: ArrayLike) -> np.ndarray:
    """Map points from frame ``b`` to frame ``a``: ``p_a = R p_b + t``.

    Parameters
    ----------
    T_a_b : array_like, shape (4, 4)
    p_b : array_like, shape (3,) or (N, 3)
        Points in frame ``b``, mm.

    Returns
    -------
    numpy.ndarray, same shape as ``p_b``
        Points in frame ``a``, mm.

    Examples
    --------
    >>> transform_points(make_transform(rot_z(90, deg=True), [0, 0, 5]), [1, 0, 0]).round(6) + 0.0
    array([0., 1., 5.])
    """
    T = as_transform(T_a_b, name="T_a_b")
    points = as_points(p_b, name="p_b")
    return points @ T[:3, :3].T + T[:3, 3]


def rotation_angle(R: ArrayLike) -> float:
    """Angle of a rotation (radians, in [0, pi]), robust near 0 and pi.

    Examples
    --------
    >>> round(float(np.rad2deg(rotation_angle(rot_y(30, deg=True)))), 6)
    30.0
    """
    R = as_rotation(R)
    # The arctan2 form keeps precision where arccos((tr - 1) / 2) loses it (near 0 and pi).
    sin_half_norm = np.linalg.norm([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2
    cos_angle = (np.trace(R) - 1.0) / 2.0
    return float(np.arctan2(sin_half_norm, cos_angle))


def rotation_error_deg(R_estimate: ArrayLike, R_true: ArrayLike) -> float:
    """Angle of ``R_estimate.T @ R_true`` in degrees; accepts 3x3 rotations or 4x4 transforms.

    Examples
    --------
    >>> round(rotation_error_deg(rot_z(10, deg=True), rot_z(12, deg=True)), 6)
    2.0
    """
    Ra = _rotation_part(R_estimate, "R_estimate")
    Rb = _rotation_part(R_true, "R_true")
    return float(np.rad2deg(rotation_angle(Ra.T @ Rb)))


def translation_error_mm(T_estimate: ArrayLike, T_true: ArrayLike) -> float:
    """Distance between the translations of two transforms (mm).

    Examples
    --------
    >>> translation_error_mm(make_transform(t=[3, 4, 0]), np.eye(4))
    5.0
    """
    Ta = as_transform(T_estimate, "T_estimate")
    Tb = as_transform(T_true, "T_true")
    return float(np.linalg.norm(Ta[:3, 3] - Tb[:3, 3]))


def pose_error(T_estimate: ArrayLike, T_true: ArrayLike) -> tuple[float, float]:
    """``(rotation error in degrees, translation error in mm)`` between two transforms.

    Examples
    --------
    >>> pose_error(make_transform(rot_x(1, deg=True), [0, 0, 2]), np.eye(4))
    (1.0, 2.0)
    """
    return (
        round(rotation_error_deg(T_estimate, T_true), 12),
        round(translation_error_mm(T_estimate, T_true), 12),
    )


def _rotation_part(M: ArrayLike, name: str) -> np.ndarray:
    array = _as_float_array(M, name)
    if array.shape == (4, 4):
        return as_transform(array, name)[:3, :3]
    return as_rotation(array, name)


def mean_rotation(rotations: Iterable[ArrayLike], weights: Sequence[float] | None = None) -> np.ndarray:
    """The chordal L2 mean of rotations: the rotation nearest to their (weighted) sum.

    Averaging Euler angles breaks where an angle wraps at +-180 degrees; this does not.
    The sum is projected back onto SO(3) with an SVD (Hartley et al., "Rotation Averaging",
    IJCV 2013, section 5.3).

    Parameters
    ----------
    rotations : iterable of array_like, each (3, 3) or (4, 4)
        Rotations (the rotation part of a transform is used).
    weights : sequence of float, optional
        Non-negative weights, one per rotation.

    Returns
    -------
    numpy.ndarray, shape (3, 3)

    Examples
    --------
    >>> R = mean_rotation([rot_z(179, deg=True), rot_z(-179, deg=True)])
    >>> round(float(np.rad2deg(rotation_angle(R))), 6)
    180.0
    """
    matrices = [_rotation_part(R, f"rotation {i + 1}") for i, R in enumerate(rotations)]
    if not matrices:
        raise TransformError("mean_rotation: no rotations to average")
    w = np.ones(len(matrices)) if weights is None else np.asarray(weights, dtype=float)
    if w.shape != (len(matrices),) or np.any(w < 0) or not np.any(w > 0):
        raise TransformError("mean_rotation: expected one non-negative weight per rotation")
    M = np.einsum("i,ijk->jk", w, np.stack(matrices))
    U, _, Vt = np.linalg.svd(M)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    return U @ D @ Vt


def mean_transform(transforms: Iterable[ArrayLike], weights: Sequence[float] | None = None) -> np.ndarray:
    """Mean of rigid transforms: :func:`mean_rotation` and the mean translation.

    Examples
    --------
    >>> T = mean_transform([make_transform(t=[0, 0, 0]), make_transform(t=[2, 0, 0])])
    >>> T[:3, 3]
    array([1., 0., 0.])
    """
    matrices = [as_transform(T, f"transform {i + 1}") for i, T in enumerate(transforms)]
    if not matrices:
        raise TransformError("mean_transform: no transforms to average")
    w = np.ones(len(matrices)) if weights is None else np.asarray(weights, dtype=float)
    R = mean_rotation(matrices, w)
    t = np.einsum("i,ij->j", w, np.stack([T[:3, 3] for T in matrices])) / w.sum()
    return make_transform(R, t)


def euler_xyz_from_rotation(R: ArrayLike) -> np.ndarray:
    """Angles ``(rx, ry, rz)`` in radians with ``R = rot_z(rz) @ rot_y(ry) @ rot_x(rx)``.

    This is the roll-pitch-yaw convention (extrinsic x, then y, then z). ``rx`` and ``rz``
    lie in (-pi, pi], ``ry`` in [-pi/2, pi/2].

    Examples
    --------
    >>> angles = euler_xyz_from_rotation(rot_z(0.3) @ rot_y(0.2) @ rot_x(0.1))
    >>> np.round(angles, 6)
    array([0.1, 0.2, 0.3])
    """
    R = as_rotation(R)
    ry = float(np.arcsin(np.clip(-R[2, 0], -1.0, 1.0)))
    if abs(R[2, 0]) < 1.0 - 1e-9:
        rx = float(np.arctan2(R[2, 1], R[2, 2]))
        rz = float(np.arctan2(R[1, 0], R[0, 0]))
    else:  # gimbal lock: only rz - rx (or rz + rx) is defined; put it all in rz
        rx = 0.0
        rz = float(np.arctan2(-R[0, 1], R[1, 1]))
    return np.array([rx, ry, rz])


def rotation_from_euler_xyz(angles: ArrayLike, *, deg: bool = False) -> np.ndarray:
    """Inverse of :func:`euler_xyz_from_rotation`: ``rot_z(rz) @ rot_y(ry) @ rot_x(rx)``.

    Examples
    --------
    >>> np.allclose(rotation_from_euler_xyz([0, 0, 90], deg=True), rot_z(90, deg=True))
    True
    """
    values = _as_float_array(angles, "angles").reshape(-1)
    if values.shape != (3,):
        raise TransformError(f"angles: expected (rx, ry, rz), got shape {values.shape}")
    rx, ry, rz = values
    return rot_z(rz, deg=deg) @ rot_y(ry, deg=deg) @ rot_x(rx, deg=deg)


def rotation_from_axis_angle(rotation_vector: ArrayLike) -> np.ndarray:
    """Rodrigues' formula: a rotation vector (axis times angle, radians) to a 3x3 rotation.

    Examples
    --------
    >>> np.allclose(rotation_from_axis_angle([0, 0, np.pi / 2]), rot_z(np.pi / 2))
    True
    """
    w = _as_float_array(rotation_vector, "rotation_vector").reshape(-1)
    if w.shape != (3,) or not np.all(np.isfinite(w)):
        raise TransformError(f"rotation_vector: expected 3 finite numbers, got {w.tolist()}")
    theta = float(np.linalg.norm(w))
    if theta < 1e-12:
        return np.eye(3)
    k = w / theta
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(theta) * K + (1.0 - np.cos(theta)) * (K @ K)


def axis_angle_from_rotation(R: ArrayLike) -> np.ndarray:
    """A 3x3 rotation to its rotation vector (axis times angle in radians, angle in [0, pi]).

    Examples
    --------
    >>> np.round(axis_angle_from_rotation(rot_x(0.5)), 6)
    array([0.5, 0. , 0. ])
    """
    R = as_rotation(R)
    theta = rotation_angle(R)
    if theta < 1e-12:
        return np.zeros(3)
    if np.pi - theta < 1e-6:
        # Near pi the antisymmetric part vanishes; take the axis from R + I instead.
        B = (R + np.eye(3)) / 2.0
        axis = B[:, int(np.argmax(np.diag(B)))]
        return axis / np.linalg.norm(axis) * theta
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (2 * np.sin(theta))
    return axis * theta


def look_at(camera_position_mm: ArrayLike, target_mm: ArrayLike, roll_deg: float = 0.0) -> np.ndarray:
    """``T_base_camera`` of an optical frame (x right, y down, z forward) at a point, aimed at another (mm).

    ``roll_deg`` turns the camera about its optical axis; x stays horizontal at ``roll_deg=0``.

    Examples
    --------
    >>> T = look_at(np.array([0.0, 0, 500]), np.array([0.0, 1, 0]))
    >>> np.round(T[:3, 2], 3) + 0.0   # the optical axis points (almost straight) down
    array([ 0.   ,  0.002, -1.   ])
    """
    eye = _as_float_array(camera_position_mm, "camera_position_mm").reshape(3)
    z = _as_float_array(target_mm, "target_mm").reshape(3) - eye
    z = z / np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x = x / np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.column_stack([x, y, z])
    c, s = np.cos(np.deg2rad(roll_deg)), np.sin(np.deg2rad(roll_deg))
    R = R @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return make_transform(R, eye)


def format_transform(T: ArrayLike, name: str = "T") -> str:
    """A 4x4 transform as one readable line: translation in mm, rotation as angles in degrees.

    The angles are the roll-pitch-yaw of :func:`euler_xyz_from_rotation`
    (``R = Rz(rz) @ Ry(ry) @ Rx(rx)``), followed by the rotation's total angle about its axis.

    Parameters
    ----------
    T : array_like, shape (4, 4)
        A homogeneous transform, translation in millimetres (e.g. ``T_base_camera``).
    name : str
        What to call it on the line.

    Returns
    -------
    str
        ``"name: t = (x, y, z) mm; rpy = (rx, ry, rz) deg (R = Rz·Ry·Rx), angle a deg"``.

    Examples
    --------
    >>> print(format_transform(make_transform(rot_z(90, deg=True), [200, 0, 50]), "T_base_ee"))
    T_base_ee: t = (200.0, 0.0, 50.0) mm; rpy = (0.0, 0.0, 90.0) deg (R = Rz·Ry·Rx), angle 90.0 deg
    """
    T = as_transform(T, name=name)
    t = ", ".join(f"{value:.1f}" for value in T[:3, 3] + 0.0)
    rpy_deg = np.rad2deg(euler_xyz_from_rotation(T[:3, :3])).round(1) + 0.0
    rpy = ", ".join(f"{value:.1f}" for value in rpy_deg)
    angle_deg = float(np.rad2deg(rotation_angle(T[:3, :3])))
    return f"{name}: t = ({t}) mm; rpy = ({rpy}) deg (R = Rz·Ry·Rx), angle {angle_deg:.1f} deg"
