"""What a simulated rig is made of: where the camera stands, the tag mount, the table, the objects.

The camera's placement varies with the seed (a student id can be the seed) within the range
a club would set a D405 on a stand over a Magician's workspace; the tag mount is the lab's
(the rig file's, the slides' by default) on seed 0, another plausible part on every other seed
unless the rig file says ``"lab"`` (:func:`armstrong.markers.tag.mount_for_seed`; notebook 05 draws it). A rig also
carries its systematic errors (:class:`armstrong.sim.faults.SimErrors`): the mount and the
printed tag as they really are, which differ from the drawing on the realistic profile.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from armstrong.markers.tag import T_EE_TAG, WORKSHOP_TAG, mount_for_seed
from armstrong.settings import seed_from
from armstrong.sim.faults import SimErrors
from armstrong.transforms import look_at, make_transform, rot_x, rot_y, rot_z

# The tag and its mount are the kit's physical parts (armstrong.markers.tag); the rig uses them as they are.
TAG_FAMILY = WORKSHOP_TAG.family
TAG_ID = WORKSHOP_TAG.tag_id
TAG_SIZE_MM = WORKSHOP_TAG.size_mm
#: Height of the work surface in the Dobot's base frame, mm (the base's origin sits above
#: the table; see ``armstrong.robots.magician.TABLE_Z_MM`` for where that figure comes from).
TABLE_Z_MM = -64.0


@dataclass(frozen=True)
class SceneObject:
    """A clickable object on the table.

    Attributes
    ----------
    name : str
    shape : str
        ``"box"`` or ``"cylinder"``.
    color_bgr : tuple of int
        Its colour (OpenCV's BGR order, as the camera's frames).
    center_xy_mm : tuple of float
        Centre of its footprint in the base frame, mm.
    size_mm : tuple of float
        Box: (length along its x, width, height); cylinder: (radius, radius, height).
    yaw_deg : float
        Rotation about the base's z axis (boxes), degrees.
    """

    name: str
    shape: str
    color_bgr: tuple[int, int, int]
    center_xy_mm: tuple[float, float]
    size_mm: tuple[float, float, float]
    yaw_deg: float = 0.0

    @property
    def height_mm(self) -> float:
        return float(self.size_mm[2])

    def top_center_base_mm(self, table_z_mm: float = TABLE_Z_MM) -> np.ndarray:
        """Centre of the object's top face in the base frame (mm), where click and go aims."""
        return np.array([self.center_xy_mm[0], self.center_xy_mm[1], table_z_mm + self.height_mm])

    def solid(self, table_z_mm: float = TABLE_Z_MM) -> Solid:
        """The object as a :class:`Solid` standing on the table."""
        center = [self.center_xy_mm[0], self.center_xy_mm[1], table_z_mm + self.height_mm / 2]
        return Solid(self.shape, make_transform(rot_z(self.yaw_deg, deg=True), center), self.size_mm, self.color_bgr)


@dataclass(frozen=True)
class Solid:
    """A simple solid the camera renders (an arm link, the tag post, an object).

    Attributes
    ----------
    shape : str
        ``"box"`` (centred on its frame, edges ``size_mm`` along its x, y, z) or
        ``"cylinder"`` (axis along its z, centred; ``size_mm = (radius, radius, height)``).
    T_base_solid : numpy.ndarray, shape (4, 4)
        Pose of the solid's centre in the base frame, mm.
    size_mm : tuple of float
    color_bgr : tuple of int
    """

    shape: str
    T_base_solid: np.ndarray
    size_mm: tuple[float, float, float]
    color_bgr: tuple[int, int, int]


@dataclass(frozen=True)
class Rig:
    """One simulated rig: everything fixed for a seed.

    ``T_ee_tag_drawing`` is the mount as drawn (what Practice 2 asks the student to write);
    ``T_ee_tag`` and ``tag_size_mm`` are the true mount and the printed tag's true size
    (the drawing's plus ``errors``).
    """

    seed: int
    T_base_camera: np.ndarray
    objects: tuple[SceneObject, ...]
    T_ee_tag: np.ndarray = field(default_factory=lambda: T_EE_TAG.copy())
    T_ee_tag_drawing: np.ndarray = field(default_factory=lambda: T_EE_TAG.copy())
    tag_family: str = TAG_FAMILY
    tag_id: int = TAG_ID
    tag_size_mm: float = TAG_SIZE_MM
    table_z_mm: float = TABLE_Z_MM
    errors: SimErrors = field(default_factory=SimErrors)


def seed_label(seed: str) -> str:
    """How a seed is shown: a student id keeps its text, with the rig number it hashes to.

    Examples
    --------
    >>> seed_label("7")
    '7'
    >>> seed_label("s1234567")  # doctest: +ELLIPSIS
    's1234567 (rig ...)'
    """
    number = seed_from(seed)
    return seed if seed == str(number) else f"{seed} (rig {number})"


#: Objects on every rig (their places vary a little with the seed): name, shape, BGR, size.
_OBJECT_KINDS = [
    ("red cube", "box", (40, 40, 200), (30.0, 30.0, 30.0)),
    ("blue block", "box", (200, 90, 30), (50.0, 30.0, 20.0)),
    ("green cylinder", "cylinder", (60, 170, 40), (18.0, 18.0, 40.0)),
    ("yellow puck", "cylinder", (40, 210, 230), (22.0, 22.0, 12.0)),
    ("purple block", "box", (160, 50, 140), (35.0, 35.0, 15.0)),
]
#: Nominal footprint centres (x, y) in mm: inside the Magician's reach on the table.
_OBJECT_PLACES = [(230.0, -90.0), (280.0, 40.0), (200.0, 110.0), (300.0, -30.0), (180.0, -10.0)]


def true_mount(errors: SimErrors, drawing: np.ndarray = T_EE_TAG) -> np.ndarray:
    """The mount as built: the ``drawing``'s ``T_ee_tag`` moved by ``mount_x/y/z`` (ee frame) and tilted.

    Examples
    --------
    >>> from armstrong.sim.faults import SimErrors
    >>> (true_mount(SimErrors(mount_x=5.0)) - T_EE_TAG)[:3, 3]
    array([5., 0., 0.])
    """
    T = make_transform(drawing[:3, :3] @ rot_x(errors.tag_tilt, deg=True), drawing[:3, 3])
    T[:3, 3] += [errors.mount_x, errors.mount_y, errors.mount_z]
    return T


def overhead_camera(target_mm: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """``T_base_camera`` of a camera 480-600 mm straight above a point, looking down (within 1.5 deg), any yaw.

    Looking straight down, the camera's roll in the base frame is 180 deg: where the workshop's
    Euler-angle average wraps (notebook 06's "fix the average").

    Examples
    --------
    >>> T = overhead_camera(np.zeros(3), np.random.default_rng(0))
    >>> bool(T[2, 2] < -0.99 and T[2, 3] > 400)
    True
    """
    yaw = rng.uniform(-np.pi, np.pi)
    x = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    z = np.array([0.0, 0.0, -1.0])
    # a tilt about the camera's own y only: its y axis stays level, so its roll is 180 deg exactly
    R = np.column_stack([x, np.cross(z, x), z]) @ rot_y(rng.uniform(-1.5, 1.5), deg=True)
    return make_transform(R, target_mm + [0.0, 0.0, rng.uniform(480.0, 600.0)])


def make_rig(seed: int | str | None = 0, errors: SimErrors | None = None, *, overhead: bool = False) -> Rig:
    """The rig for a seed: camera placement and object places drawn from realistic ranges.

    The camera stands in front of the arm, 480-600 mm from the middle of the workspace,
    looking down at 50-68 degrees from the horizontal, up to 35 degrees to either side;
    ``overhead=True`` moves it straight above the workspace instead (:func:`overhead_camera`).
    ``errors`` (default none: the ideal rig) sets the true mount and tag size.

    Examples
    --------
    >>> rig = make_rig(3)
    >>> bool(np.allclose(rig.T_base_camera, make_rig(3).T_base_camera))
    True
    >>> bool(rig.T_base_camera[2, 3] > 300)   # the camera is above the table
    True
    """
    seed = seed_from(seed)
    rng = np.random.default_rng([seed, 2026])
    target = np.array([240.0 + rng.uniform(-25, 25), rng.uniform(-30, 30), TABLE_Z_MM + 40.0])
    azimuth = np.deg2rad(rng.uniform(-35.0, 35.0))
    elevation = np.deg2rad(rng.uniform(50.0, 68.0))
    distance = rng.uniform(480.0, 600.0)
    offset = distance * np.array(
        [np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation)]
    )
    T_base_camera = look_at(target + offset, target, roll_deg=rng.uniform(-4.0, 4.0))
    if overhead:
        T_base_camera = overhead_camera(target, np.random.default_rng([seed, 606]))
    objects = tuple(
        SceneObject(
            name=name,
            shape=shape,
            color_bgr=color,
            center_xy_mm=(x + rng.uniform(-12, 12), y + rng.uniform(-12, 12)),
            size_mm=size,
            yaw_deg=float(rng.uniform(-40, 40)) if shape == "box" else 0.0,
        )
        for (name, shape, color, size), (x, y) in zip(_OBJECT_KINDS, _OBJECT_PLACES, strict=True)
    )
    errors = errors if errors is not None else SimErrors()
    drawing = mount_for_seed(seed)
    return Rig(
        seed=seed,
        T_base_camera=T_base_camera,
        objects=objects,
        T_ee_tag=true_mount(errors, drawing),
        T_ee_tag_drawing=drawing,
        tag_size_mm=TAG_SIZE_MM * (1.0 + errors.tag_scale),
        errors=errors,
    )
