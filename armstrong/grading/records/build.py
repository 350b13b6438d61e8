"""Building blocks for records: inputs as plain data, random rotations, unchecked matrices.

Instructor-only, like the records (``armstrong release`` drops this folder).
"""

from __future__ import annotations

import contextlib
import contextvars
import math
from collections.abc import Iterator
from typing import Any

import numpy as np

from armstrong.markers.tag import T_EE_TAG

_I3 = np.eye(3)  # read only: a term of a sum, never changed
_CASE_MOUNT: contextvars.ContextVar[np.ndarray] = contextvars.ContextVar("case_mount", default=T_EE_TAG)


@contextlib.contextmanager
def on_mount(T_ee_tag: Any) -> Iterator[None]:
    """Make and judge cases on a rig with this tag mount (``T_ee_tag``, 4x4, mm); ``None`` keeps the current.

    Examples
    --------
    >>> with on_mount(T(np.eye(3), [0, 0, 100])):
    ...     case_mount()[2, 3]
    np.float64(100.0)
    >>> case_mount()[2, 3]   # outside: the slides' mount
    np.float64(153.0)
    """
    token = None if T_ee_tag is None else _CASE_MOUNT.set(np.asarray(T_ee_tag, dtype=float))
    try:
        yield
    finally:
        if token is not None:
            _CASE_MOUNT.reset(token)


def case_mount() -> np.ndarray:
    """The tag mount (``T_ee_tag``, mm) of the rig the current case is made on (:func:`on_mount`).

    Examples
    --------
    >>> case_mount()[:3, 3]   # no case's rig: the slides' mount
    array([ 30.,   0., 153.])
    """
    return _CASE_MOUNT.get()


def pose(x: float, y: float, z: float, r: float) -> dict[str, float]:
    """A Dobot pose as plain data (the worker rebuilds an ``armstrong.arm.Pose`` from it).

    Examples
    --------
    >>> pose(200, 0, 50, 90)
    {'x': 200.0, 'y': 0.0, 'z': 50.0, 'r': 90.0}
    """
    return {"x": float(x), "y": float(y), "z": float(z), "r": float(r)}


def xyz(p: dict[str, float]) -> list[float]:
    """A pose's position ``[x, y, z]`` (mm)."""
    return [p["x"], p["y"], p["z"]]


def T(R: Any, t: Any = (0.0, 0.0, 0.0)) -> np.ndarray:
    """``[[R, t], [0, 1]]`` without validation: a mistake's R need not be a rotation.

    Examples
    --------
    >>> T(2 * np.eye(3), [1, 2, 3])[:, 3]
    array([1., 2., 3., 1.])
    """
    M = np.zeros((4, 4))  # np.eye's bits, at a tenth of its cost (thousands a student)
    M[:3, :3] = R
    M[:3, 3] = np.ravel(t)
    M[3, 3] = 1.0
    return M


def inverse(M: Any) -> np.ndarray:
    """The rigid inverse ``[[R.T, -R.T t], [0, 1]]`` without validation (fast, for variants).

    Examples
    --------
    >>> inverse(T(np.eye(3), [1, 2, 3]))[:3, 3]
    array([-1., -2., -3.])
    """
    M = np.asarray(M, dtype=float)
    return T(M[:3, :3].T, -M[:3, :3].T @ M[:3, 3])


def Rz(angle_deg: float) -> np.ndarray:
    """The rotation about z by ``angle_deg`` degrees, unchecked (fast, for variants)."""
    a = np.deg2rad(angle_deg)
    return np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])


def euler(R: Any) -> np.ndarray:
    """Roll-pitch-yaw ``(rx, ry, rz)`` in radians, ``R = R_z @ R_y @ R_x``, unchecked (away from ry = +-90 deg).

    Examples
    --------
    >>> euler(from_euler([0.1, 0.2, 0.3])).round(6)
    array([0.1, 0.2, 0.3])
    """
    R = np.asarray(R, dtype=float)
    return np.array(
        [np.arctan2(R[2, 1], R[2, 2]), np.arcsin(np.clip(-R[2, 0], -1.0, 1.0)), np.arctan2(R[1, 0], R[0, 0])]
    )


def from_euler(angles: Any) -> np.ndarray:
    """``R_z(rz) @ R_y(ry) @ R_x(rx)`` from ``(rx, ry, rz)`` in radians, unchecked."""
    (cx, cy, cz), (sx, sy, sz) = np.cos(angles), np.sin(angles)
    return np.array(
        [
            [cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx],
            [sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx],
            [-sy, cy * sx, cy * cx],
        ]
    )


def rotation_of(w: np.ndarray) -> np.ndarray:
    """Rodrigues' formula for a finite rotation vector ``w`` (3,), radians, unchecked.

    The very arithmetic of :func:`armstrong.transforms.rotation_from_axis_angle`, so the same
    bits, without converting and checking its input (a third of its cost).

    Examples
    --------
    >>> from armstrong.transforms import rotation_from_axis_angle
    >>> w = np.array([0.3, -1.2, 0.5])
    >>> rotation_of(w).tobytes() == rotation_from_axis_angle(w).tobytes()
    True
    """
    theta = math.sqrt(w.dot(w))  # np.linalg.norm's own arithmetic for a float vector, without its dispatch
    if theta < 1e-12:
        return np.eye(3)
    k = w / theta
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return _I3 + np.sin(theta) * K + (1.0 - np.cos(theta)) * (K @ K)


def random_rotation(rng: np.random.Generator, max_deg: float = 180.0) -> np.ndarray:
    """A random rotation: a uniformly random axis, an angle up to ``max_deg`` (at least a few deg)."""
    axis = rng.normal(size=3)
    axis /= math.sqrt(axis.dot(axis))
    return rotation_of(axis * np.deg2rad(rng.uniform(min(5.0, max_deg / 2), max_deg)))


def random_transform(rng: np.random.Generator, reach_mm: float = 400.0) -> np.ndarray:
    """A random rigid transform with translation up to ``reach_mm`` per axis (made proper: not checked again)."""
    return T(random_rotation(rng), rng.uniform(-reach_mm, reach_mm, size=3))


def random_angle_deg(rng: np.random.Generator) -> float:
    """An angle in degrees, away from 0 and +-180 (where mistakes hide), either sign."""
    return float(rng.choice([-1.0, 1.0]) * rng.uniform(10.0, 170.0))


def _quaternion(R: np.ndarray) -> np.ndarray:
    """A unit quaternion ``(w, x, y, z)`` of a rotation (Shepperd's method, stable at every angle)."""
    trace = np.trace(R)
    candidates = [trace, R[0, 0], R[1, 1], R[2, 2]]
    k = int(np.argmax(candidates))
    if k == 0:
        w = np.sqrt(1.0 + trace) / 2
        q = [w, (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w)]
    else:
        i, j, m = k - 1, k % 3, (k + 1) % 3
        s = np.sqrt(1.0 + R[i, i] - R[j, j] - R[m, m]) * 2
        q = [0.0, 0.0, 0.0, 0.0]
        q[0] = (R[m, j] - R[j, m]) / s
        q[1 + i] = s / 4
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + m] = (R[m, i] + R[i, m]) / s
    return np.asarray(q) / np.linalg.norm(q)


def _from_quaternion(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def rotation_means(rotations: Any) -> list[np.ndarray]:
    """Every proper mean of rotations a student may write, each right: chordal, quaternion, geodesic.

    The chordal L2 mean (the SVD projection of the mean matrix), Markley's quaternion mean (the
    top eigenvector of the sum of q q^T), the normalised sum of sign-aligned quaternions, and
    the geodesic (Karcher) mean. Near each other they differ in the third order of the spread.

    Examples
    --------
    >>> means = rotation_means([Rz(179.0), Rz(-179.0)])
    >>> [round(float(abs(M[0, 0])), 6) for M in means]
    [1.0, 1.0, 1.0, 1.0]
    """
    Rs = [np.asarray(R, dtype=float)[:3, :3] for R in rotations]
    U, _, Vt = np.linalg.svd(np.mean(Rs, axis=0))
    chordal = U @ np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))]) @ Vt
    qs = np.array([_quaternion(R) for R in Rs])
    markley = _from_quaternion(np.linalg.eigh(qs.T @ qs)[1][:, -1])
    aligned = qs * np.sign(qs @ qs[0] + 1e-300)[:, None]
    summed = _from_quaternion(aligned.sum(axis=0))
    karcher = chordal
    for _ in range(30):
        step = np.mean([log_rotation(karcher.T @ R) for R in Rs], axis=0)
        karcher = karcher @ rotation_of(step)
        if np.linalg.norm(step) < 1e-13:
            break
    return [chordal, markley, summed, karcher]


def log_rotation(R: np.ndarray) -> np.ndarray:
    """The rotation vector (axis times angle, radians) of a rotation, unchecked."""
    # The very arithmetic of armstrong.transforms.axis_angle_from_rotation (and its rotation_angle),
    # so the same bits, without its two conversions and checks of R (most of its cost).
    R = np.asarray(R, dtype=float)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    theta = float(np.arctan2(math.sqrt(v.dot(v)) / 2, (np.trace(R) - 1.0) / 2.0))
    if theta < 1e-12:
        return np.zeros(3)
    if np.pi - theta < 1e-6:  # near a half turn (rare): the checked function's own branch
        from armstrong.transforms import axis_angle_from_rotation

        return axis_angle_from_rotation(R)
    return v / (2 * np.sin(theta)) * theta
