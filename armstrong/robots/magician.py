"""The Dobot Magician's kinematics: joint angles <-> the pose it reports, limits, workspace.

The Magician is a 4-axis arm whose rear arm and forearm are each one side of a
parallelogram linkage, so the end-effector stays level whatever the joints do:

- J1 turns the whole arm about the base's vertical z axis;
- J2 tilts the rear arm, measured **from the vertical** (0 = rear arm straight up);
- J3 tilts the forearm, measured **from the horizontal** (0 = forearm level), independently
  of J2 thanks to the linkage;
- J4 is the end-effector's servo; the Magician reports ``r = J1 + J4``.

The reported point (frame ``ee``, see ``shared/conventions.md``) is the forearm's end moved
forward by the end-effector's offset. In the base frame (origin on J1's axis at the height of
the J2/J3 motor axes, x forward, y left, z up)::

    rho = L_REAR sin(J2) + L_FORE cos(J3) + TOOL_X_MM       # distance from the z axis
    x, y = rho cos(J1), rho sin(J1)
    z = L_REAR cos(J2) - L_FORE sin(J3) - TOOL_Z_MM
    r = J1 + J4

This is the form of ``ForwardCal`` / ``InverseCal`` in Dobot's own controller firmware
(``rtKinematicCalc.cpp``: ``h = l1 cos(90 - J2) + l2 cos(J3) + linkBlockH``,
``v = l1 sin(90 - J2) - l2 sin(J3) - linkBlockV``, ``r = J1 + J4``), which also rejects a
target whose elbow angle ``90 + J2 - J3`` leaves a range: the parallelogram's limit.

Sources of the figures (all mm and degrees):

- Rear arm 135, forearm 147, maximum reach 320, working range J1 -90..90, J2 0..85,
  J3 -10..95, J4 (servo) -90..90, position repeatability 0.2 mm, joint speed 320 deg/s
  (J1-J3) and 480 deg/s (J4): the Dobot Magician specification (Dobot Magician User Guide,
  Shenzhen Yuejiang Technology, section "Technical specifications"). Later guides and the
  Magician Lite list wider ranges (J1 up to +-125 or +-135, J4 +-135); the kit keeps the
  specification's narrower ones, which are safe on every Magician.
- End-effector offset of the suction cup kit: 59.7 forward, 0 down (the ``xBias, yBias,
  zBias`` that DobotStudio sets with ``SetEndEffectorParams`` for the suction cup). Check:
  the homing position J = (0, 45, 45, 0) then reports (259.1, 0, -8.5), as real Magicians do.
- Elbow-angle (parallelogram) limit ``20 <= 90 + J2 - J3 <= 135``: the lower bound is the
  one in Dobot's firmware (``parallelJoint12Neg``); the upper bound is chosen so that the
  farthest reachable point is 320 mm from the z axis, the specification's maximum reach.
- Table height :data:`TABLE_Z_MM`: see there.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from armstrong.errors import UnsafeTargetError

__all__ = [
    "L_REAR_MM",
    "L_FORE_MM",
    "TOOL_X_MM",
    "TOOL_Z_MM",
    "SUCTION_CUP_TOOL",
    "MAX_REACH_MM",
    "JOINT_LIMITS_DEG",
    "ELBOW_LIMITS_DEG",
    "HOMING_JOINTS_DEG",
    "TABLE_Z_MM",
    "JOINT_NAMES",
    "forward",
    "inverse",
    "inverse_unchecked",
    "joint_limit_violations",
    "is_reachable",
    "link_points",
    "ptp_duration_s",
]

#: Rear arm (J2 axis to elbow) and forearm (elbow to forearm end), mm.
L_REAR_MM = 135.0
L_FORE_MM = 147.0
#: The suction cup's end-effector offset from the forearm's end: forward, down (mm).
TOOL_X_MM = 59.7
TOOL_Z_MM = 0.0
#: The suction cup's offsets (forward, down), the kinematics' default end-effector (mm).
SUCTION_CUP_TOOL = (TOOL_X_MM, TOOL_Z_MM)
#: The specification's maximum reach (distance of the reported point from the z axis), mm.
MAX_REACH_MM = 320.0
#: Joint ranges ``(low, high)`` in degrees, J1..J4 (the specification's working range).
JOINT_LIMITS_DEG: tuple[tuple[float, float], ...] = ((-90.0, 90.0), (0.0, 85.0), (-10.0, 95.0), (-90.0, 90.0))
#: Range of the elbow angle ``90 + J2 - J3`` (deg) the parallelogram linkage allows.
ELBOW_LIMITS_DEG = (20.0, 135.0)
#: Joints after the Magician's homing procedure (it then reports x=259.1, y=0, z=-8.5, r=0).
#: The kit's parking pose, :data:`HOME_POSITION`, is higher, clear of the objects.
HOMING_JOINTS_DEG = (0.0, 45.0, 45.0, 0.0)
#: The kit's home (parking pose), x, y, z (mm), r (deg): the arm raised over the middle of the
#: workspace (J near (0, 20, 20, 0)), the tag facing up at the camera and no object hidden below
#: the arm on any rig. (The Magician's own homing position, (259.1, 0, -8.5), hangs low over the
#: objects and hides some of them from the camera.)
HOME_POSITION: tuple[float, float, float, float] = (240.0, 0.0, 75.0, 0.0)
#: The work surface in the base frame: the reported ``z`` (mm) at which the suction cup's tip
#: touches the table the Magician stands on. The base frame's origin is at the height of the
#: J2/J3 motor axes, well above the table, so this is negative. Workshops measure it by
#: lowering the cup onto the table and reading ``z``; Magicians with the suction cup read
#: about -60 to -70 there (pick-and-place scripts for the kit's small blocks use z near -47).
TABLE_Z_MM = -64.0
JOINT_NAMES = ("J1 (base)", "J2 (rear arm)", "J3 (forearm)", "J4 (end-effector servo)")

#: How far a target may exceed a limit and still count as inside (float rounding), deg.
_LIMIT_TOL_DEG = 1e-9


class _Planar(NamedTuple):
    j1: float
    j2: float
    j3: float
    j4: float


def forward(
    j1: float, j2: float, j3: float, j4: float, *, tool: tuple[float, float] | None = None
) -> tuple[float, float, float, float]:
    """The pose the Magician reports for joint angles (no limit check).

    Parameters
    ----------
    j1, j2, j3, j4 : float
        Joint angles in degrees (J2 from the vertical, J3 from the horizontal).
    tool : (float, float), optional
        The end-effector's offset forward and down, mm (the arm's GetEndEffectorParams ``xBias``
        and ``zBias``); default :data:`SUCTION_CUP_TOOL`.

    Returns
    -------
    (x, y, z, r) : tuple of float
        Position of the end-effector's reference point in the base frame (mm) and its
        rotation ``r = j1 + j4`` (deg).

    Examples
    --------
    >>> x, y, z, r = forward(0, 45, 45, 0)   # the homing position
    >>> round(x, 1), round(y, 1), round(z, 1), r
    (259.1, 0.0, -8.5, 0.0)
    """
    tool_x, tool_z = tool or SUCTION_CUP_TOOL
    a1, a2, a3 = (math.radians(float(a)) for a in (j1, j2, j3))
    rho = L_REAR_MM * math.sin(a2) + L_FORE_MM * math.cos(a3) + tool_x
    z = L_REAR_MM * math.cos(a2) - L_FORE_MM * math.sin(a3) - tool_z
    return (rho * math.cos(a1), rho * math.sin(a1), z, float(j1) + float(j4))


def _describe(x: float, y: float, z: float) -> str:
    return f"target (x={x:.1f}, y={y:.1f}, z={z:.1f})"


def inverse_unchecked(
    x: float, y: float, z: float, r: float, *, tool: tuple[float, float] | None = None
) -> tuple[float, float, float, float] | None:
    """Joint angles (deg) that put the arm at a pose, ignoring joint limits; None if too far/near.

    The Magician has one solution per reachable point (elbow up, as its firmware picks).

    Examples
    --------
    >>> [round(j, 6) for j in inverse_unchecked(259.1, 0.0, -8.5, 0.0)]
    [0.0, 45.0, 45.0, 0.0]
    >>> inverse_unchecked(600.0, 0.0, 0.0, 0.0) is None
    True
    """
    solution = _solve(float(x), float(y), float(z), float(r), tool)
    return None if isinstance(solution, str) else tuple(solution)


def _solve(x: float, y: float, z: float, r: float, tool: tuple[float, float] | None = None) -> _Planar | str:
    """The firmware's ``InverseCal`` (elbow up); a reason string when there is no solution."""
    tool_x, tool_z = tool or SUCTION_CUP_TOOL
    j1 = math.degrees(math.atan2(y, x))
    h = math.hypot(x, y) - tool_x  # horizontal distance of the forearm's end from the z axis
    v = z + tool_z  # its height above the J2 axis
    dist = math.hypot(h, v)
    cos_alpha = (L_REAR_MM**2 + dist**2 - L_FORE_MM**2) / (2 * L_REAR_MM * dist) if dist > 0 else 2.0
    if abs(cos_alpha) > 1.0:
        if dist > L_REAR_MM + L_FORE_MM:
            return (
                f"{_describe(x, y, z)} is out of the arm's reach: the forearm's end would have to be "
                f"{dist:.1f} mm from the shoulder, and the arms reach {L_REAR_MM + L_FORE_MM:.0f} mm at most"
            )
        return (
            f"{_describe(x, y, z)} is too close to the arm's base: the forearm's end would have to be "
            f"{dist:.1f} mm from the shoulder, nearer than the arms can fold ({abs(L_FORE_MM - L_REAR_MM):.0f} mm)"
        )
    theta1 = math.acos(cos_alpha) + math.atan2(v, h)  # rear arm's angle above the horizontal
    theta2 = math.atan2(L_REAR_MM * math.sin(theta1) - v, h - L_REAR_MM * math.cos(theta1))
    j2 = 90.0 - math.degrees(theta1)
    j3 = math.degrees(theta2)
    return _Planar(j1, j2, j3, r - j1)


def joint_limit_violations(j1: float, j2: float, j3: float, j4: float) -> list[str]:
    """Which joint limits the angles break, each with by how much (empty when none).

    Examples
    --------
    >>> joint_limit_violations(0, 45, 45, 0)
    []
    >>> joint_limit_violations(0, 90, 45, 0)
    ['J2 (rear arm) would be 90.0 deg, 5.0 deg beyond its limit of 85 deg (range 0..85)']
    """
    problems = []
    for name, angle, (low, high) in zip(JOINT_NAMES, (j1, j2, j3, j4), JOINT_LIMITS_DEG, strict=True):
        if angle < low - _LIMIT_TOL_DEG or angle > high + _LIMIT_TOL_DEG:
            bound = low if angle < low else high
            problems.append(
                f"{name} would be {angle:.1f} deg, {abs(angle - bound):.1f} deg beyond its limit of "
                f"{bound:g} deg (range {low:g}..{high:g})"
            )
    elbow = 90.0 + j2 - j3
    low, high = ELBOW_LIMITS_DEG
    if elbow < low - _LIMIT_TOL_DEG or elbow > high + _LIMIT_TOL_DEG:
        bound = low if elbow < low else high
        problems.append(
            f"the elbow angle 90 + J2 - J3 would be {elbow:.1f} deg, {abs(elbow - bound):.1f} deg beyond "
            f"the parallelogram's limit of {bound:g} deg (range {low:g}..{high:g})"
        )
    return problems


def inverse(
    x: float, y: float, z: float, r: float, *, tool: tuple[float, float] | None = None
) -> tuple[float, float, float, float]:
    """Joint angles (deg) for a reported pose, within the Magician's limits.

    Parameters
    ----------
    x, y, z : float
        Target position of the end-effector's reference point in the base frame, mm.
    r : float
        Target end-effector rotation, deg (``r = J1 + J4``).
    tool : (float, float), optional
        The end-effector's offset forward and down, mm (default :data:`SUCTION_CUP_TOOL`).

    Returns
    -------
    (j1, j2, j3, j4) : tuple of float
        Degrees.

    Raises
    ------
    UnsafeTargetError
        When the point is out of reach, or a joint (or the parallelogram) would leave its
        range; the message says which limit and by how much.

    Examples
    --------
    >>> [round(j, 3) for j in inverse(*forward(10, 30, 20, -5))]
    [10.0, 30.0, 20.0, -5.0]
    >>> inverse(200, 0, 150, 0)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    armstrong.errors.UnsafeTargetError: ... J2 (rear arm) would be -2.5 deg, 2.5 deg beyond its limit of 0 deg ...
    """
    values = [float(v) for v in (x, y, z, r)]
    if not all(math.isfinite(v) for v in values):
        raise UnsafeTargetError(f"target (x={x}, y={y}, z={z}, r={r}) contains NaN or infinity")
    solution = _solve(*values, tool)
    if isinstance(solution, str):
        raise UnsafeTargetError(solution + ".")
    problems = joint_limit_violations(*solution)
    if problems:
        raise UnsafeTargetError(
            f"{_describe(*values[:3])} is outside the Magician's joint limits: {'; '.join(problems)}. "
            "Choose a target nearer the middle of the workspace."
        )
    return tuple(solution)


def is_reachable(x: float, y: float, z: float, r: float) -> bool:
    """Whether the arm can reach a pose within its joint limits (no table check).

    Examples
    --------
    >>> is_reachable(259.1, 0, -8.5, 0), is_reachable(400, 0, 0, 0), is_reachable(250, 0, 0, 170)
    (True, False, False)
    """
    try:
        inverse(x, y, z, r)
    except (UnsafeTargetError, TypeError, ValueError):
        return False
    return True


def link_points(joints: tuple[float, float, float, float] | np.ndarray) -> np.ndarray:
    """Points of the arm for drawing it: base foot, shoulder, elbow, forearm end, end-effector.

    Parameters
    ----------
    joints : sequence of 4 float
        ``j1, j2, j3, j4`` in degrees (``armstrong.arm.Joints`` works).

    Returns
    -------
    numpy.ndarray, shape (5, 3)
        In the base frame, mm: the base's foot on the table (:data:`TABLE_Z_MM`), the
        shoulder (the J2 axis, the origin), the elbow, the forearm's end and the
        end-effector's reference point (what :func:`forward` returns).

    Examples
    --------
    >>> points = link_points((0, 45, 45, 0))
    >>> points.shape
    (5, 3)
    >>> round(float(np.linalg.norm(points[2] - points[1])), 6)   # the rear arm
    135.0
    """
    j1, j2, j3 = (math.radians(float(a)) for a in np.asarray(joints, dtype=float).reshape(4)[:3])
    radial = np.array([math.cos(j1), math.sin(j1), 0.0])
    up = np.array([0.0, 0.0, 1.0])
    shoulder = np.zeros(3)
    elbow = shoulder + L_REAR_MM * (math.sin(j2) * radial + math.cos(j2) * up)
    wrist = elbow + L_FORE_MM * (math.cos(j3) * radial - math.sin(j3) * up)
    tool = wrist + TOOL_X_MM * radial - TOOL_Z_MM * up
    return np.array([[0.0, 0.0, TABLE_Z_MM], shoulder, elbow, wrist, tool])


def ptp_duration_s(distance: float, velocity: float, acceleration: float) -> float:
    """Time of a rest-to-rest move with bounded speed and acceleration (triangular when short), s.

    The Magician's PTP moves follow this trapezoidal profile, along the path (mm, mm/s, mm/s^2)
    or per joint (deg, deg/s, deg/s^2).

    Examples
    --------
    >>> ptp_duration_s(200.0, 100.0, 100.0)   # 1 s accelerating, 1 s cruising, 1 s braking
    3.0
    >>> ptp_duration_s(25.0, 100.0, 100.0)    # never reaches full speed
    1.0
    """
    if distance <= 0.0:
        return 0.0
    if distance <= velocity * velocity / acceleration:
        return 2.0 * math.sqrt(distance / acceleration)
    return distance / velocity + velocity / acceleration


def absolute_error(
    joints_deg: Sequence[float],
    joint_offsets_deg: Sequence[float] = (0.0, 0.0),
    r_offset_deg: float = 0.0,
    link_scale: float = 0.0,
) -> np.ndarray:
    """How far the arm really is from the pose it reports, given its zero offsets and link lengths.

    The firmware reports :func:`forward` of the joint angles it commands; the arm stands where
    the true angles (J2, J3 and J4 off by their zero offsets) and the true link lengths
    (rear arm and forearm longer by the fraction ``link_scale``) put it.

    Parameters
    ----------
    joints_deg : sequence of 4 float
        J1..J4 as reported, deg.
    joint_offsets_deg : (float, float)
        J2 and J3 zero offsets, deg.
    r_offset_deg : float
        J4 zero offset, deg.
    link_scale : float
        Fractional error of the rear arm's and the forearm's lengths.

    Returns
    -------
    numpy.ndarray, shape (4,)
        ``(dx, dy, dz)`` mm in the base frame and ``dr`` deg; zeros if a joint angle is unknown (NaN).

    Examples
    --------
    >>> np.round(absolute_error((0, 45, 45, 0), r_offset_deg=0.5), 3) + 0.0
    array([0. , 0. , 0. , 0.5])
    >>> dx, dy, dz, dr = absolute_error((0, 45, 45, 0), link_scale=0.01)
    >>> round(float(dx), 2)   # 1 % of 135 sin 45 + 147 cos 45
    1.99
    """
    j1, j2, j3, j4 = (float(j) for j in joints_deg)
    if not np.all(np.isfinite([j1, j2, j3, j4])):
        return np.zeros(4)
    d2, d3 = (float(d) for d in joint_offsets_deg)
    a1, a2, a3 = np.deg2rad([j1, j2 + d2, j3 + d3])
    scale = 1.0 + float(link_scale)
    rho = scale * (L_REAR_MM * np.sin(a2) + L_FORE_MM * np.cos(a3)) + TOOL_X_MM
    z = scale * (L_REAR_MM * np.cos(a2) - L_FORE_MM * np.sin(a3)) - TOOL_Z_MM
    x0, y0, z0, _ = forward(j1, j2, j3, j4)
    return np.array([rho * np.cos(a1) - x0, rho * np.sin(a1) - y0, z - z0, float(r_offset_deg)])
