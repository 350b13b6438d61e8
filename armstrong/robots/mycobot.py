"""The myCobot 6-axis arms: kinematics, joint limits, reachable workspace (sim and real).

Two models, as data (a table per robot, as pymycobot keeps them):

- the **myCobot 320** of the eye-in-hand article (the kit's default): Elephant Robotics'
  modified Denavit-Hartenberg table (d1 = 173.9, a2 = 135, a3 = 120, d4 = 88.78, d5 = 95,
  d6 = 65.5 mm; as tabulated for the 320 M5 in Elephant Robotics' "myCobot 320 algorithm"
  documentation and the robot-kinematics catalogue), 350 mm working radius, 1 kg payload,
  +-0.5 mm repeatability (the 320 M5's parameter page);
- the **myCobot 280** (d1 = 131.22, a2 = -110.4, a3 = -96, d4 = 63.4, d5 = 75.05, d6 = 45.6 mm;
  Elephant Robotics, "myCobot 280 algorithm", docs.elephantrobotics.com, section 1.1).

Joint and coordinate limits are pymycobot's own (pymycobot 4.0.7, ``pymycobot/robot_info.py``,
``robot_limit`` for ``MyCobot320`` and ``MyCobot280``). ``T_base_ee`` is the flange's pose: on these arms with no
tool, ``ee`` *is* the flange (``get_coords()`` reports it). Coordinates are pymycobot's
``[x, y, z, rx, ry, rz]`` (mm, degrees) with ``R = rot_z(rz) @ rot_y(ry) @ rot_x(rx)``, the
convention of the article's ``CvtEulerAngleToRotationMatrix``.

Examples
--------
>>> T = forward([0, 0, 0, 0, 0, 0])
>>> T.shape, bool(T[2, 3] > 300)
((4, 4), True)
>>> np.allclose(forward(inverse(T, seed_deg=[5, 5, 5, 5, 5, 5])), T, atol=1e-6)
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from armstrong.errors import UnsafeTargetError
from armstrong.transforms import (
    as_transform,
    axis_angle_from_rotation,
    euler_xyz_from_rotation,
    make_transform,
    rot_x,
    rotation_from_euler_xyz,
)

__all__ = [
    "MyCobotModel",
    "MYCOBOT_320",
    "MYCOBOT_280",
    "MODELS",
    "MIN_FLANGE_Z_MM",
    "get_model",
    "forward",
    "inverse",
    "coords_from_transform",
    "transform_from_coords",
    "check_joints",
    "check_angles",
    "check_coords",
    "NOMINAL_T_EE_CAMERA",
]

#: The camera flange's drawing (Elephant Robotics' camera flange, as the eye-in-hand article mounts
#: its camera): the camera 60 mm out along the flange's axis, 20 mm beside it, looking along the axis.
#: All a lab knows of ``T_ee_camera`` before calibrating; views are planned with it.
NOMINAL_T_EE_CAMERA = make_transform(None, [-20.0, 0.0, 60.0])


@dataclass(frozen=True)
class MyCobotModel:
    """One arm's kinematic and safety facts.

    Attributes
    ----------
    name : str
        ``"320"`` or ``"280"``.
    mdh : numpy.ndarray, shape (6, 4)
        Modified DH rows ``(alpha_{i-1} rad, a_{i-1} mm, d_i mm, theta offset rad)``.
    joint_limits_deg : numpy.ndarray, shape (6, 2)
        ``[min, max]`` per joint, degrees.
    coords_min, coords_max : tuple of float
        pymycobot's box for ``[x, y, z, rx, ry, rz]`` (mm, degrees).
    reach_mm : float
        Working radius from the shoulder (joint 2's axis).
    max_joint_speed_deg_s : float
        Joint speed at ``speed=100`` (pymycobot's speed is a percentage of it).
    """

    name: str
    mdh: np.ndarray
    joint_limits_deg: np.ndarray
    coords_min: tuple
    coords_max: tuple
    reach_mm: float
    max_joint_speed_deg_s: float

    @property
    def shoulder_mm(self) -> np.ndarray:
        """The shoulder's position (base frame, mm): joint 2 sits ``d1`` above the base."""
        return np.array([0.0, 0.0, float(self.mdh[0, 2])])


MYCOBOT_320 = MyCobotModel(
    name="320",
    mdh=np.array(
        [
            [0.0, 0.0, 173.9, 0.0],
            [np.pi / 2, 0.0, 0.0, np.pi / 2],
            [0.0, 135.0, 0.0, 0.0],
            [0.0, 120.0, 88.78, -np.pi / 2],
            [-np.pi / 2, 0.0, 95.0, 0.0],
            [np.pi / 2, 0.0, 65.5, 0.0],
        ]
    ),
    joint_limits_deg=np.array([[-168, 168], [-135, 135], [-145, 145], [-145, 145], [-168, 168], [-180, 180]], float),
    coords_min=(-350.0, -350.0, -41.0, -180.0, -180.0, -180.0),
    coords_max=(350.0, 350.0, 523.9, 180.0, 180.0, 180.0),
    reach_mm=350.0,
    max_joint_speed_deg_s=120.0,
)

MYCOBOT_280 = MyCobotModel(
    name="280",
    mdh=np.array(
        [
            [0.0, 0.0, 131.22, 0.0],
            [np.pi / 2, 0.0, 0.0, -np.pi / 2],
            [0.0, -110.4, 0.0, 0.0],
            [0.0, -96.0, 63.4, -np.pi / 2],
            [np.pi / 2, 0.0, 75.05, np.pi / 2],
            [-np.pi / 2, 0.0, 45.6, 0.0],
        ]
    ),
    joint_limits_deg=np.array([[-168, 168], [-140, 140], [-150, 150], [-150, 150], [-155, 160], [-180, 180]], float),
    coords_min=(-281.45, -281.45, -70.0, -180.0, -180.0, -180.0),
    coords_max=(281.45, 281.45, 412.67, 180.0, 180.0, 180.0),
    reach_mm=280.0,
    max_joint_speed_deg_s=160.0,
)

MODELS = {"320": MYCOBOT_320, "280": MYCOBOT_280}
#: The lowest flange height (base frame, mm) the kit sends a myCobot to, real or simulated: a
#: camera on the flange hangs below it and must stay clear of the table.
MIN_FLANGE_Z_MM = 90.0


def get_model(model: str | MyCobotModel = "320") -> MyCobotModel:
    """A model by name (``"320"``, ``"280"``, also ``"mycobot320"``) or the model itself."""
    if isinstance(model, MyCobotModel):
        return model
    key = str(model).lower().replace("mycobot", "").replace("_", "").strip()
    if key not in MODELS:
        raise ValueError(f"unknown myCobot model {model!r}: the kit knows {', '.join(MODELS)}")
    return MODELS[key]


def _joints_rad(joints_deg: ArrayLike) -> np.ndarray:
    q = np.asarray(joints_deg, dtype=float).reshape(-1)
    if q.shape != (6,) or not np.all(np.isfinite(q)):
        raise UnsafeTargetError(f"expected six finite joint angles in degrees, got {np.asarray(joints_deg).tolist()}")
    return np.deg2rad(q)


def _link_constants(model: MyCobotModel) -> list[np.ndarray]:
    """Each row's fixed part, ``Rot_x(alpha) Trans_x(a)`` (the joint's ``Rot_z Trans_z(d)`` follows)."""
    return [make_transform(rot_x(alpha), [a, 0, 0]) for alpha, a, _, _ in model.mdh]


_CONSTANTS = {m.name: _link_constants(m) for m in (MYCOBOT_320, MYCOBOT_280)}


def _frames(q_rad: np.ndarray, model: MyCobotModel) -> list[np.ndarray]:
    constants = _CONSTANTS.get(model.name) or _link_constants(model)
    frames, T = [], np.eye(4)
    joint = np.eye(4)
    for fixed, (_, _, d, offset), theta in zip(constants, model.mdh, q_rad, strict=True):
        c, s = np.cos(theta + offset), np.sin(theta + offset)
        joint[0, 0], joint[0, 1], joint[1, 0], joint[1, 1], joint[2, 3] = c, -s, s, c, d
        T = T @ fixed @ joint
        frames.append(T)
    return frames


def forward(joints_deg: ArrayLike, model: str | MyCobotModel = "320") -> np.ndarray:
    """The flange pose ``T_base_ee`` (mm) for six joint angles (degrees).

    Examples
    --------
    >>> np.round(forward(np.zeros(6), "280")[:3, 3], 1)
    array([ 45.6, -63.4, 412.7])
    """
    return _frames(_joints_rad(joints_deg), get_model(model))[-1]


def _jacobian(frames: list[np.ndarray]) -> np.ndarray:
    """Geometric Jacobian (6, 6): rows 0-2 linear (mm/rad), rows 3-5 angular, base frame."""
    p_ee = frames[-1][:3, 3]
    J = np.empty((6, 6))
    for i, F in enumerate(frames):
        z, o = F[:3, 2], F[:3, 3]
        J[:3, i] = np.cross(z, p_ee - o)
        J[3:, i] = z
    return J


#: How many millimetres one radian of orientation error weighs in the inverse kinematics.
_IK_RAD_WEIGHT_MM = 100.0


def _solve_from(T_goal: np.ndarray, q0: np.ndarray, model: MyCobotModel, lo: np.ndarray, hi: np.ndarray):
    q = q0.copy()
    W = np.diag([1, 1, 1, _IK_RAD_WEIGHT_MM, _IK_RAD_WEIGHT_MM, _IK_RAD_WEIGHT_MM])
    best, since = np.inf, 0
    for _ in range(100):
        frames = _frames(q, model)
        T = frames[-1]
        e = np.concatenate([T_goal[:3, 3] - T[:3, 3], axis_angle_from_rotation(T_goal[:3, :3] @ T[:3, :3].T)])
        size = float(np.linalg.norm(e[:3]) + _IK_RAD_WEIGHT_MM * np.linalg.norm(e[3:]))
        if size < 1e-6:
            break
        if size < 0.99 * best:
            best, since = size, 0
        else:
            since += 1
            if since > 12:  # no progress: pinned against a joint limit, or out of reach
                break
        J = W @ _jacobian(frames)
        e_w = W @ e
        step = J.T @ np.linalg.solve(J @ J.T + 1e-2 * np.eye(6), e_w)  # damped least squares
        largest = float(np.max(np.abs(step)))
        if largest > 0.3:  # at most ~17 degrees a step: stay in the linear region
            step *= 0.3 / largest
        q = np.clip(q + step, lo, hi)
    return q, float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))


def inverse(
    T_base_ee: ArrayLike,
    model: str | MyCobotModel = "320",
    *,
    seed_deg: ArrayLike | None = None,
    tolerance_mm: float = 0.01,
) -> np.ndarray:
    """Joint angles (degrees, inside the joint limits) that put the flange at ``T_base_ee``.

    A damped least-squares solve from ``seed_deg`` (the arm's current angles: the solution
    nearest to them is the one a smooth move wants), then from a few other starts.

    Raises
    ------
    UnsafeTargetError
        When no solution inside the joint limits reaches the pose within ``tolerance_mm``.

    Examples
    --------
    >>> T = forward([10, -20, 30, -40, 50, 60])
    >>> q = inverse(T, seed_deg=[0, -10, 20, -30, 40, 50])
    >>> np.allclose(forward(q), T, atol=1e-6)
    True
    """
    m = get_model(model)
    T_goal = as_transform(T_base_ee, "T_base_ee")
    lo, hi = np.deg2rad(m.joint_limits_deg).T
    starts = [np.zeros(6) if seed_deg is None else _joints_rad(seed_deg)]
    starts += [np.deg2rad(s) for s in ([0, 0, -90, 0, 90, 0], [0, 30, -100, -20, 90, 0], [0, -30, 100, 20, -90, 0])]
    best = None
    for q0 in starts:
        q, pos_mm, rot_rad = _solve_from(T_goal, np.clip(q0, lo, hi), m, lo, hi)
        if pos_mm < tolerance_mm and rot_rad < 1e-5:
            return np.rad2deg(q)
        if best is None or pos_mm < best[1]:
            best = (q, pos_mm)
    p = T_goal[:3, 3]
    raise UnsafeTargetError(
        f"the myCobot {m.name} cannot reach x={p[0]:.1f}, y={p[1]:.1f}, z={p[2]:.1f} mm with that orientation "
        f"(closest {best[1]:.1f} mm away inside its joint limits): pick a target nearer the base, or tilt the tool less"
    )


def coords_from_transform(T_base_ee: ArrayLike) -> list[float]:
    """pymycobot's ``[x, y, z, rx, ry, rz]`` (mm, degrees) of a flange pose.

    Examples
    --------
    >>> from armstrong.transforms import rot_z
    >>> coords_from_transform(make_transform(rot_z(90, deg=True), [200, 0, 150]))
    [200.0, 0.0, 150.0, 0.0, 0.0, 90.0]
    """
    T = as_transform(T_base_ee, "T_base_ee")
    angles = np.rad2deg(euler_xyz_from_rotation(T[:3, :3]))
    return [float(round(v, 6)) + 0.0 for v in (*T[:3, 3], *angles)]


def transform_from_coords(coords: ArrayLike) -> np.ndarray:
    """The flange pose ``T_base_ee`` (mm) of pymycobot coordinates ``[x, y, z, rx, ry, rz]`` (mm, deg).

    Examples
    --------
    >>> transform_from_coords([200, 0, 150, 0, 0, 90])[:3, 0].round(6)
    array([0., 1., 0.])
    """
    c = np.asarray(coords, dtype=float).reshape(-1)
    if c.shape != (6,) or not np.all(np.isfinite(c)):
        raise UnsafeTargetError(
            f"expected [x, y, z, rx, ry, rz] (mm, degrees), six finite numbers, got {np.asarray(coords).tolist()}"
        )
    return make_transform(rotation_from_euler_xyz(c[3:], deg=True), c[:3])


def check_joints(joints_deg: ArrayLike, model: str | MyCobotModel = "320") -> np.ndarray:
    """The joint angles as an array, or a clear refusal naming the joint out of its range."""
    m = get_model(model)
    q = np.rad2deg(_joints_rad(joints_deg))
    for i, (value, (low, high)) in enumerate(zip(q, m.joint_limits_deg, strict=True)):
        if not low <= value <= high:
            raise UnsafeTargetError(
                f"joint {i + 1} = {value:.1f} deg is outside the myCobot {m.name}'s range [{low:.0f}, {high:.0f}] deg"
            )
    return q


def check_angles(joints_deg: ArrayLike, model: str | MyCobotModel = "320") -> np.ndarray:
    """:func:`check_joints`, and refuse angles that bring the flange below :data:`MIN_FLANGE_Z_MM`.

    Examples
    --------
    >>> check_angles([0, 90, 60, 0, 0, 0])
    Traceback (most recent call last):
    ...
    armstrong.errors.UnsafeTargetError: these angles put the flange at z = ... mm, below the 90 mm ...
    """
    m = get_model(model)
    q = check_joints(joints_deg, m)
    flange_z = float(forward(q, m)[2, 3])
    if flange_z < MIN_FLANGE_Z_MM:
        raise UnsafeTargetError(
            f"these angles put the flange at z = {flange_z:.0f} mm, below the {MIN_FLANGE_Z_MM:.0f} mm "
            "the kit keeps between the flange camera and the table"
        )
    return q


def check_coords(coords: ArrayLike, model: str | MyCobotModel = "320", *, min_z_mm: float = 0.0) -> np.ndarray:
    """Refuse a flange target outside the model's box, beyond its reach or below ``min_z_mm``.

    Examples
    --------
    >>> check_coords([200, 0, 200, 180, 0, 0]).shape
    (6,)
    >>> check_coords([500, 0, 200, 180, 0, 0])
    Traceback (most recent call last):
    ...
    armstrong.errors.UnsafeTargetError: x = 500.0 mm is outside the myCobot 320's range [-350, 350] mm...
    """
    m = get_model(model)
    transform_from_coords(coords)  # validates shape and finiteness
    c = np.asarray(coords, dtype=float).reshape(6)
    for name, value, low, high in zip(("x", "y", "z"), c[:3], m.coords_min[:3], m.coords_max[:3], strict=True):
        if not low <= value <= high:
            raise UnsafeTargetError(
                f"{name} = {value:.1f} mm is outside the myCobot {m.name}'s range [{low:.0f}, {high:.0f}] mm: "
                "send a target inside its workspace"
            )
    if c[2] < min_z_mm:
        raise UnsafeTargetError(
            f"z = {c[2]:.1f} mm would bring the flange (and its camera) closer than {min_z_mm:.0f} mm to the table: "
            "keep the flange higher"
        )
    distance = float(np.linalg.norm(c[:3] - m.shoulder_mm))
    if distance > m.reach_mm:
        raise UnsafeTargetError(
            f"({c[0]:.0f}, {c[1]:.0f}, {c[2]:.0f}) mm is {distance:.0f} mm from the shoulder, beyond the myCobot "
            f"{m.name}'s {m.reach_mm:.0f} mm reach: bring the target nearer the base"
        )
    return c
