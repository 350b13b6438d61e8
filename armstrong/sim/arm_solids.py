"""The simulated Magician's look: its links, suction cup and tag bracket as simple solids.

The renderer (:mod:`armstrong.sim.render`) draws these, so the arm hides what it would hide
from the camera on the real rig; the arm's motion and errors live in :mod:`armstrong.sim.arm`.
"""

from __future__ import annotations

import math

import numpy as np

from armstrong.robots.magician import link_points
from armstrong.sim.rig import Rig, Solid
from armstrong.transforms import make_transform, rot_z

__all__ = ["magician_solids"]

#: Height of the suction cup's body above its tip and how far below the tag plate the tag's
#: post stops (the camera draws the plate itself at ``T_base_ee @ T_ee_tag``), mm.
_CUP_TOP_MM = 50.0
_POST_GAP_MM = 3.0


def magician_solids(joints: tuple[float, float, float, float], T_base_ee: np.ndarray, rig: Rig) -> list[Solid]:
    """The arm as simple solids in the base frame (mm).

    Parameters
    ----------
    joints : tuple of 4 float
        J1..J4 (deg), the arm's reported joints.
    T_base_ee : numpy.ndarray, shape (4, 4)
        The end-effector's actual pose in the base frame (mm), stop error included.
    rig : armstrong.sim.rig.Rig
        The rig: its table height and tag mount ``T_ee_tag``.

    Returns
    -------
    list of armstrong.sim.rig.Solid
        In this order: base, rotating base, rear arm, forearm, end-effector link, suction
        cup, end-effector body, tag bracket, tag post. The post rises from the bracket
        to just below the tag plate at ``T_base_ee @ T_ee_tag`` (the camera draws the
        plate and the tag).

    Examples
    --------
    >>> from armstrong.robots.magician import HOME_POSITION, forward, inverse
    >>> from armstrong.sim.rig import make_rig
    >>> joints = inverse(*HOME_POSITION)
    >>> x, y, z, r = forward(*joints)
    >>> solids = magician_solids(joints, make_transform(rot_z(r, deg=True), [x, y, z]), make_rig(0))
    >>> [s.shape for s in solids][:3], len(solids)
    (['box', 'cylinder', 'box'], 9)
    """
    _, shoulder, elbow, wrist, tool = link_points(joints)
    table = rig.table_z_mm
    j1 = math.radians(joints[0])
    normal = np.array([-math.sin(j1), math.cos(j1), 0.0])  # the J2/J3 axes' direction
    dark, arm_grey, black, metal = (45, 45, 45), (85, 85, 90), (25, 25, 25), (170, 170, 170)

    def link(a: np.ndarray, b: np.ndarray, width: float, thickness: float, color: tuple) -> Solid:
        d = (b - a) / np.linalg.norm(b - a)
        R = np.column_stack([d, normal, np.cross(d, normal)])
        return Solid("box", make_transform(R, (a + b) / 2), (float(np.linalg.norm(b - a)), width, thickness), color)

    def in_ee(center_ee: tuple[float, float, float]) -> np.ndarray:
        return T_base_ee @ make_transform(t=center_ee)

    tag_z = float(rig.T_ee_tag[2, 3])
    tag_x, tag_y = (float(v) for v in rig.T_ee_tag[:2, 3])
    post_height = tag_z - _POST_GAP_MM - _CUP_TOP_MM
    base_top, housing_top = table + 30.0, 34.0  # the turning housing rises above the shoulder
    return [
        Solid("box", make_transform(t=[0.0, 0.0, table + 15.0]), (158.0, 158.0, 30.0), dark),
        Solid(
            "cylinder",
            make_transform(rot_z(joints[0], deg=True), [0.0, 0.0, (base_top + housing_top) / 2]),
            (55.0, 55.0, housing_top - base_top),
            dark,
        ),
        link(shoulder, elbow, 40.0, 24.0, arm_grey),
        link(elbow, wrist, 34.0, 20.0, arm_grey),
        link(wrist, tool, 30.0, 20.0, arm_grey),
        Solid("cylinder", in_ee((0.0, 0.0, 5.0)), (9.0, 9.0, 10.0), black),
        Solid("cylinder", in_ee((0.0, 0.0, (10.0 + _CUP_TOP_MM) / 2)), (15.0, 15.0, _CUP_TOP_MM - 10.0), black),
        Solid("box", in_ee((tag_x / 2, tag_y / 2, _CUP_TOP_MM - 2.0)), (abs(tag_x) + 6.0, 12.0, 4.0), metal),
        Solid("cylinder", in_ee((tag_x, tag_y, _CUP_TOP_MM + post_height / 2)), (3.0, 3.0, post_height), metal),
    ]
