"""Eye-in-hand view planning: flange poses that see the marker, their motions' rotation axes spread.

AX = XB needs motions about two rotation axes at least (Tsai and Lenz 1989, sec. III): a set whose
motions all turn about one axis leaves the mount's offset along it unknown. :func:`view_poses` draws
views on a cap above the marker, checks the set with :func:`motion_spread` and, should it be
degenerate, keeps the most spread of a larger pool, or names the condition that failed for the arm
in use. :func:`plan_views` plans from one sighting of the marker, on the real arm or the simulator.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from armstrong.errors import ArmstrongError, UnsafeTargetError
from armstrong.robots.mycobot import NOMINAL_T_EE_CAMERA, coords_from_transform, transform_from_coords
from armstrong.transforms import axis_angle_from_rotation, invert, look_at

__all__ = ["MIN_TURN_DEG", "MIN_SECOND_AXIS_DEG", "motion_spread", "view_poses", "plan_views"]

#: The planned motions must turn the camera by this much (RMS, deg) about their main axis ...
MIN_TURN_DEG = 10.0
#: ... and by this much about a second axis: AX = XB needs two rotation axes (Tsai and Lenz 1989,
#: sec. III), and the mount's offset along the first is only as good as the turns about the second.
MIN_SECOND_AXIS_DEG = 8.0
#: A degenerate first set of reachable views grows to at most this many per view wanted.
_POOL_PER_POSE = 3


def _best_three(poses: list[np.ndarray]) -> list[int]:
    """Indexes of the first pose and the two whose motions from it turn most about a second axis."""
    best, order = -1.0, [0, 1, 2]
    for j in range(1, len(poses)):
        for k in range(j + 1, len(poses)):
            second = motion_spread([poses[0], poses[j], poses[k]])[1]
            if second > best:
                best, order = second, [0, j, k]
    return order


def _best_three_first(poses: list[np.ndarray]) -> list[np.ndarray]:
    """``poses`` with the three whose two motions from the first turn most about a second axis first.

    The three-pose closed form (and a session cut short) uses the first three: they must not be
    degenerate where the whole set is not.
    """
    order = _best_three(poses)
    return [poses[i] for i in order] + [p for i, p in enumerate(poses) if i not in order]


def _most_spread(pool: list[np.ndarray], n: int) -> list[np.ndarray]:
    """``n`` of ``pool``: the best three, then one by one the pose that makes the set turn most about a second axis."""
    chosen = _best_three(pool)
    while len(chosen) < n:
        scores = [(motion_spread([pool[i] for i in (*chosen, k)])[1], k) for k in range(len(pool)) if k not in chosen]
        chosen.append(max(scores)[1])
    return [pool[i] for i in chosen]


def motion_spread(T_base_ee: list[np.ndarray]) -> tuple[float, float]:
    """How much the pairwise motions turn about their main axis and about a second one (RMS, deg).

    The motions are ``inv(E_j) @ E_i`` (the flange's, as AX = XB takes them). With ``v`` their
    rotation vectors, the square roots of the two largest eigenvalues of ``mean(v v^T)``: a
    4-axis arm's motions all turn about z, so their second is 0.

    Examples
    --------
    >>> from armstrong.transforms import make_transform, rot_x, rot_y, rot_z
    >>> [round(v, 1) for v in motion_spread([np.eye(4), make_transform(rot_x(0.5)), make_transform(rot_y(0.5))])]
    [28.4, 16.5]
    >>> motion_spread([np.eye(4), make_transform(rot_z(0.5)), make_transform(rot_z(1.0))])[1]
    0.0
    """
    v = np.array(
        [
            axis_angle_from_rotation((invert(E_j) @ E_i)[:3, :3])
            for i, E_i in enumerate(T_base_ee)
            for E_j in T_base_ee[i + 1 :]
        ]
    ).reshape(-1, 3)
    if len(v) == 0:
        return 0.0, 0.0
    values = np.sort(np.clip(np.linalg.eigvalsh(v.T @ v / len(v)), 0.0, None))[::-1]
    return round(float(np.rad2deg(np.sqrt(values[0]))), 6), round(float(np.rad2deg(np.sqrt(values[1]))), 6)


def view_poses(
    n: int,
    T_base_marker: np.ndarray,
    *,
    seed: int = 0,
    T_ee_camera: np.ndarray = NOMINAL_T_EE_CAMERA,
    distance_mm: tuple[float, float] = (150.0, 260.0),
    max_tilt_deg: float = 35.0,
    plan: Any = None,
    arm_name: str = "the arm",
) -> list[np.ndarray]:
    """``n`` flange poses ``T_base_ee`` from which the camera sees the marker, their motions' axes spread.

    Camera positions lie on a cap above the marker (``distance_mm``, up to ``max_tilt_deg``
    off the vertical), each aimed at the marker with a random roll. ``plan(coords)`` (e.g. the
    arm's ``plan_coords``) rejects a pose the arm cannot reach. The set is checked
    (:func:`motion_spread`): the motions turn :data:`MIN_TURN_DEG` about their main axis and
    :data:`MIN_SECOND_AXIS_DEG` about a second one. Should the first ``n`` reachable views fail it, more are
    drawn (up to three times as many) and the ``n`` of them kept that turn most about a second
    axis (greedily, from the best three); if they still fail, an error names the condition.

    Raises
    ------
    UnsafeTargetError
        Fewer than ``n`` reachable views.
    ArmstrongError
        The reachable views are degenerate; the message names the condition that failed and
        ``arm_name`` (e.g. ``"the myCobot 320"``).

    Examples
    --------
    >>> from armstrong.sim.eye_in_hand import make_eye_in_hand_rig
    >>> rig = make_eye_in_hand_rig(0)
    >>> poses = view_poses(4, rig.T_base_marker)
    >>> len(poses), motion_spread(poses)[1] >= MIN_SECOND_AXIS_DEG
    (4, True)
    """
    if n < 3:
        raise ArmstrongError(f"view_poses: {n} poses asked for; AX = XB needs at least 3 (10 or more for a good one)")
    rng = np.random.default_rng([seed, 5])
    target = np.asarray(T_base_marker, float)[:3, 3]
    pool: list[np.ndarray] = []
    poses: list[np.ndarray] = []
    turn, second = 0.0, 0.0
    for _ in range(200 * n):
        tilt, azimuth = np.deg2rad(rng.uniform(3.0, max_tilt_deg)), rng.uniform(-np.pi, np.pi)
        direction = np.array([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), np.cos(tilt)])
        eye = target + rng.uniform(*distance_mm) * direction
        aim = target + rng.normal(scale=8.0, size=3) * [1, 1, 0]
        T_base_ee = look_at(eye, aim, roll_deg=rng.uniform(-60, 60)) @ invert(T_ee_camera)
        if plan is not None:
            try:
                plan(coords_from_transform(T_base_ee))
            except UnsafeTargetError:
                continue
        pool.append(T_base_ee)
        if len(pool) == n:  # the first n reachable views, unless they are degenerate
            poses = list(pool)
            turn, second = motion_spread(poses)
            if turn >= MIN_TURN_DEG and second >= MIN_SECOND_AXIS_DEG:
                break
        if len(pool) == _POOL_PER_POSE * n:
            break
    if n < len(pool):  # the first n were degenerate: the n of the larger pool that turn most
        poses = _most_spread(pool, n)
        turn, second = motion_spread(poses)
    if len(pool) < n:
        raise UnsafeTargetError(
            f"{arm_name} reaches only {len(pool)} of {n} views of the marker: move the marker nearer the arm"
        )
    poses = _best_three_first(poses)
    if turn < MIN_TURN_DEG:
        raise ArmstrongError(
            f"the {n} views {arm_name} can reach turn the camera by {turn:.1f} deg (RMS) between each other, "
            f"under the {MIN_TURN_DEG:g} AX = XB needs to find the mount. Allow more tilt (max_tilt_deg) or put "
            "the marker where the arm can look at it from several sides"
        )
    if second < MIN_SECOND_AXIS_DEG:
        raise ArmstrongError(
            f"the views {arm_name} can reach all turn the camera about nearly one axis (by {second:.1f} deg RMS "
            f"about any other, at least {MIN_SECOND_AXIS_DEG:g} are needed): AX = XB cannot find the mount's "
            "offset along it. Tilt the camera in two directions: allow more tilt (max_tilt_deg) or put the "
            "marker where the arm can look at it from several sides"
        )
    return poses


def plan_views(arm: Any, T_camera_marker: np.ndarray, n_poses: int, *, seed: int = 0) -> list[np.ndarray]:
    """``n_poses`` reachable flange poses that see the marker, planned from one sighting of it.

    The marker's place comes from the arm's pose now, the camera flange's drawing
    (:data:`~armstrong.robots.mycobot.NOMINAL_T_EE_CAMERA`: what is known before calibrating)
    and ``T_camera_marker`` seen from here; the views vary tilt and roll around it.
    """
    T_base_marker = transform_from_coords(arm.get_coords()) @ NOMINAL_T_EE_CAMERA @ np.asarray(T_camera_marker)
    model = getattr(getattr(arm, "model", None), "name", None)
    name = f"the myCobot {model}" if model else "the arm"
    return view_poses(
        n_poses, T_base_marker, seed=seed, T_ee_camera=NOMINAL_T_EE_CAMERA, plan=arm.plan_coords, arm_name=name
    )
