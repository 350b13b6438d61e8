"""The simulated rig's systematic errors: named, sized, drawn per seed, injected by name.

A real rig errs in ways its random noise does not show: the camera's intrinsics differ from
what it reports, the tag is printed at a scale, the mount is not its drawing, the arm's
absolute accuracy is worse than its repeatability. Each such error is a named parameter
(:data:`FAULTS`, with its unit, its default size and where that size comes from;
``docs/simulator.md`` has the same table). Two profiles set them:

- ``realistic`` (the default, ``ARMSTRONG_SIM_PROFILE``): every error drawn per seed within
  the range a careful lab gets (uniform in ``[-range, +range]``, the sign at random);
- ``ideal``: none of them (the rig before this module existed).

Single faults go on top (``ARMSTRONG_SIM_FAULTS="focal=+3%,mount_x=+5mm,stale_frames=1"``,
``armstrong demo --fault NAME=VALUE``); a fault replaces the profile's value of that error.

The eye-in-hand rig (myCobot and flange camera) takes the same profile names: its errors are an
:class:`EyeInHandErrors` (:func:`resolve_eye_in_hand`), with no single faults on top.

Examples
--------
>>> errors = resolve(seed=1, profile="ideal", faults="focal=+3%,mount_x=5mm")
>>> errors.focal, errors.mount_x, errors.tag_scale
(0.03, 5.0, 0.0)
>>> resolve(seed=1, profile="realistic").profile
'realistic'
"""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from armstrong import settings
from armstrong.camera import DISTORTION_MODELS, Intrinsics
from armstrong.errors import ArmstrongError
from armstrong.robots import magician
from armstrong.transforms import rot_z

__all__ = [
    "Fault",
    "FAULTS",
    "ChoiceFault",
    "CHOICE_FAULTS",
    "PROFILES",
    "SimErrors",
    "parse_faults",
    "resolve",
    "apply_arm_error",
    "true_intrinsics",
    "EyeInHandErrors",
    "resolve_eye_in_hand",
    "MYCOBOT_REPEATABILITY_MM",
]

PROFILES = ("realistic", "ideal")


@dataclass(frozen=True)
class Fault:
    """One systematic error of the simulated rig.

    Attributes
    ----------
    name : str
    unit : str
        ``"%"``, ``"mm"``, ``"deg"``, ``"px"`` or ``"count"``; a ``%`` value is stored as a fraction.
    default : float
        The size "one fault alone at 1x" means (benchmarks), in the stored unit.
    realistic : float
        The half-range a careful lab's rig has it in (the ``realistic`` profile draws within it).
    what, source : str
    """

    name: str
    unit: str
    default: float
    realistic: float
    what: str
    source: str


FAULTS: dict[str, Fault] = {
    f.name: f
    for f in [
        Fault(
            "focal",
            "%",
            0.01,
            0.011,
            "true fx, fy larger than the reported ones by this fraction",
            "ViSP's real hand-eye data: a RealSense's factory and calibrated focal lengths differ by 1.1 % "
            "(docs/simulator.md)",
        ),
        Fault(
            "principal_point",
            "px",
            3.0,
            6.5,
            "true principal point off the reported one by this many px",
            "ViSP's real hand-eye data: the factory and calibrated principal points differ by 6.5 px "
            "(docs/simulator.md)",
        ),
        Fault(
            "distortion",
            "%",
            0.2,
            0.05,
            "true lens distortion off the reported coefficients by this fraction",
            "reported Brown-Conrady coefficients fitted at the factory; a refit differs by several %",
        ),
        Fault(
            "tag_scale",
            "%",
            0.01,
            0.003,
            "the tag printed larger (+) or smaller (-) than tag_size_mm",
            "office laser printers: 0.1-0.5 % scale error (measure the square with calipers)",
        ),
        Fault(
            "tag_tilt",
            "deg",
            1.0,
            0.6,
            "the tag plate tilted about its x axis",
            "a printed tag glued to a 3D-printed plate: up to about half a degree",
        ),
        Fault(
            "mount_x",
            "mm",
            1.0,
            0.4,
            "the mount's true x offset (ee frame) minus the drawing's",
            "3D-printed parts: +-0.2-0.5 mm per dimension; assembly adds more",
        ),
        Fault("mount_y", "mm", 1.0, 0.4, "the same along the ee frame's y", "as mount_x"),
        Fault("mount_z", "mm", 1.0, 0.4, "the same along the ee frame's z (height)", "as mount_x"),
        Fault(
            "joint_offsets",
            "deg",
            0.3,
            0.1,
            "J2 and J3 zero offsets (J2 +v, J3 -v when injected)",
            "Magician homing switches: absolute accuracy of a few tenths of a degree",
        ),
        Fault("r_offset", "deg", 0.5, 0.2, "J4 (r) zero offset", "the end-effector servo's zero after homing"),
        Fault(
            "backlash",
            "deg",
            0.2,
            0.08,
            "J1-J3 lost motion: each joint stops half of it short of its target, on the side it came from",
            "no published figure: Dobot gives only the 0.2 mm repeatability, which ISO 9283 measures approaching "
            "from one direction; the open-dobot author blames the motors' gears for the Magician's accuracy "
            "(github.com/maxosprojects/open-dobot issue 21); 0.08 deg is 0.3-0.4 mm at the tag",
        ),
        Fault(
            "r_repeatability",
            "deg",
            0.4,
            0.2,
            "J4 (servo) stops anywhere within this many deg of its target, fresh each move",
            "a hobby servo's dead band: 4-5 us of its pulse (MG995's data sheet) on a 2000 us / 180 deg range "
            "is 0.4-0.45 deg, +-0.2 deg; Dobot publishes no figure for the end-effector servo",
        ),
        Fault(
            "link_lengths",
            "%",
            0.005,
            0.002,
            "rear arm and forearm longer (+) than the firmware's lengths",
            "machining and assembly tolerances of the Magician's links",
        ),
        Fault(
            "stale_frames",
            "count",
            1.0,
            0.0,
            "this many samples get the frame from before the last move",
            "a camera queue that still holds an old frame (a careful lab drops frames after each move)",
        ),
        Fault(
            "corner_noise",
            "px",
            1.5,
            1.0,
            "extra blur (Gaussian sigma, px) and as many times the sensor noise on the colour image",
            "lighting and focus at a lab bench (motion blur when the arm has just stopped)",
        ),
        Fault(
            "depth_bias",
            "%",
            0.02,
            0.008,
            "depth reads too far (+) by this fraction",
            "D405 datasheet: depth accuracy +-2 % at 50 cm",
        ),
    ]
}


@dataclass(frozen=True)
class ChoiceFault:
    """A fault whose value is a name, not a size (benchmarks that scale :data:`FAULTS` leave it out).

    Attributes
    ----------
    name : str
    choices : tuple of str
    what, source : str
    """

    name: str
    choices: tuple[str, ...]
    what: str
    source: str


CHOICE_FAULTS: dict[str, ChoiceFault] = {
    "distortion_model": ChoiceFault(
        "distortion_model",
        DISTORTION_MODELS,
        "the lens model the camera reports and renders with (coefficients of the same lens; none: no lens)",
        "librealsense reports inverse_brown_conrady for D4xx colour streams (src/ds/d400/d400-private.cpp "
        "lines 277 and 371; issues #9551, #10744) and brown_conrady for depth; modified_brown_conrady and "
        "kannala_brandt4 are its other models",
    ),
}


@dataclass(frozen=True)
class SimErrors:
    """The systematic errors in force on one simulated rig (units as :data:`FAULTS`, % as fractions).

    ``principal_point`` is a vector ``(dx, dy)`` in px; ``joint_offsets`` is ``(dJ2, dJ3)``
    in deg; ``stale_frames`` a count; ``injected`` names the faults given on top of the profile.
    ``backlash`` and ``r_repeatability`` act per move (:class:`armstrong.sim.arm.SimArm`): the
    first by the direction each joint last moved in, the second fresh each time.
    """

    profile: str = "ideal"
    focal: float = 0.0
    principal_point: tuple[float, float] = (0.0, 0.0)
    distortion: float = 0.0
    tag_scale: float = 0.0
    tag_tilt: float = 0.0
    mount_x: float = 0.0
    mount_y: float = 0.0
    mount_z: float = 0.0
    joint_offsets: tuple[float, float] = (0.0, 0.0)
    r_offset: float = 0.0
    backlash: float = 0.0
    r_repeatability: float = 0.0
    link_lengths: float = 0.0
    stale_frames: int = 0
    corner_noise: float = 0.0
    depth_bias: float = 0.0
    lens: bool = False
    #: What a real D405's colour stream reports (librealsense ``src/ds/d400/d400-private.cpp``,
    #: ``get_d405_color_stream_intrinsic``, lines 295-371 at commit cacc8e7).
    distortion_model: str = "inverse_brown_conrady"
    injected: tuple[str, ...] = ()

    @property
    def moves_arm(self) -> bool:
        """Whether the arm's true pose differs from its reported one beyond repeatability."""
        return bool(any(self.joint_offsets) or self.r_offset or self.link_lengths)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: every error by name (mm, deg, px, fractions), the profile and what was injected."""
        out = asdict(self)
        out["principal_point"] = list(self.principal_point)
        out["joint_offsets"] = list(self.joint_offsets)
        out["injected"] = list(self.injected)
        return out


_VALUE = re.compile(r"^\s*([+-]?\d+(?:\.\d*)?|[+-]?\.\d+)\s*(%|mm|deg|px)?\s*$")


def _parse_value(name: str, text: str) -> float:
    fault = FAULTS[name]
    match = _VALUE.match(str(text))
    if not match:
        raise ArmstrongError(f"fault {name}={text!r}: expected a number with its unit, e.g. {_example(fault)}")
    value, unit = float(match.group(1)), match.group(2)
    if fault.unit == "count":
        if unit is not None or value < 0 or value != int(value):
            raise ArmstrongError(f"fault {name}={text!r}: expected a count of samples, e.g. {name}=1")
        return value
    if unit is None:
        raise ArmstrongError(f"fault {name}={text!r}: say its unit, e.g. {_example(fault)}")
    if unit != fault.unit:
        raise ArmstrongError(f"fault {name}={text!r}: {name} is given in {fault.unit}, e.g. {_example(fault)}")
    return value / 100.0 if unit == "%" else value


def _example(fault: Fault) -> str:
    if fault.unit == "%":
        return f"{fault.name}=+{fault.default * 100:g}%"
    if fault.unit == "count":
        return f"{fault.name}={fault.default:g}"
    return f"{fault.name}={fault.default:g}{fault.unit}"


def parse_faults(faults: str | dict[str, Any] | None) -> dict[str, Any]:
    """Faults as ``{name: value}`` (stored units) from ``"focal=+3%,mount_x=5mm"`` or a dict.

    A dict's values may be numbers (stored units: fractions for %) or strings with units;
    a :data:`CHOICE_FAULTS` value is one of its names.

    Examples
    --------
    >>> parse_faults("focal=+3%, stale_frames=1")
    {'focal': 0.03, 'stale_frames': 1.0}
    >>> parse_faults({"mount_x": "5mm", "tag_scale": -0.03})
    {'mount_x': 5.0, 'tag_scale': -0.03}
    >>> parse_faults("distortion_model=kannala_brandt4")
    {'distortion_model': 'kannala_brandt4'}
    >>> parse_faults("focus=3%")
    Traceback (most recent call last):
    ...
    armstrong.errors.ArmstrongError: unknown fault 'focus': the faults are focal, principal_point, ...
    """
    if faults is None or faults == "":
        return {}
    if isinstance(faults, str):
        items = []
        for part in faults.split(","):
            if not part.strip():
                continue
            name, sep, value = part.partition("=")
            if not sep:
                raise ArmstrongError(f"fault {part.strip()!r}: write NAME=VALUE, e.g. focal=+3%")
            items.append((name.strip(), value.strip()))
    elif isinstance(faults, dict):
        items = list(faults.items())
    else:
        raise ArmstrongError(f"faults: expected a text like 'focal=+3%' or a dict, got {type(faults).__name__}")
    out: dict[str, Any] = {}
    for name, value in items:
        if name in CHOICE_FAULTS:
            out[name] = _parse_choice(CHOICE_FAULTS[name], value)
            continue
        if name not in FAULTS:
            names = ", ".join([*FAULTS, *CHOICE_FAULTS])
            raise ArmstrongError(f"unknown fault {name!r}: the faults are {names}")
        if isinstance(value, str):
            out[name] = _parse_value(name, value)
        else:
            number = float(value)
            if not np.isfinite(number):
                raise ArmstrongError(f"fault {name}={value!r}: expected a finite number")
            out[name] = number
    return out


def _parse_choice(fault: ChoiceFault, value: Any) -> str:
    text = str(value).strip()
    if text not in fault.choices:
        raise ArmstrongError(f"fault {fault.name}={value!r}: expected one of {', '.join(fault.choices)}")
    return text


def _direction(rng: np.random.Generator) -> tuple[float, float]:
    angle = rng.uniform(0.0, 2.0 * np.pi)
    return (float(np.cos(angle)), float(np.sin(angle)))


def _realistic(seed: int) -> SimErrors:
    rng = np.random.default_rng([int(seed), 909])

    def draw(name: str) -> float:
        return float(rng.uniform(-1.0, 1.0) * FAULTS[name].realistic)

    pp = FAULTS["principal_point"].realistic * rng.uniform(0.0, 1.0)
    dx, dy = _direction(rng)
    return SimErrors(
        profile="realistic",
        focal=draw("focal"),
        principal_point=(pp * dx, pp * dy),
        distortion=draw("distortion"),
        tag_scale=draw("tag_scale"),
        tag_tilt=float(rng.choice([-1.0, 1.0]) * rng.uniform(0.4, 1.0) * FAULTS["tag_tilt"].realistic),
        mount_x=draw("mount_x"),
        mount_y=draw("mount_y"),
        mount_z=draw("mount_z"),
        joint_offsets=(draw("joint_offsets"), draw("joint_offsets")),
        r_offset=draw("r_offset"),
        link_lengths=draw("link_lengths"),
        stale_frames=0,
        corner_noise=FAULTS["corner_noise"].realistic * float(rng.uniform(1.0, 1.5)),
        depth_bias=draw("depth_bias"),
        # drawn last, so that the errors above stay what they were for each seed
        backlash=FAULTS["backlash"].realistic * float(rng.uniform(0.5, 1.0)),
        r_repeatability=FAULTS["r_repeatability"].realistic * float(rng.uniform(0.5, 1.0)),
        lens=True,
    )


def resolve(seed: int = 0, profile: str | None = None, faults: str | dict[str, Any] | None = None) -> SimErrors:
    """The errors in force for a seed: the profile's (``ARMSTRONG_SIM_PROFILE``), then the faults.

    Parameters
    ----------
    seed : int
        The rig's seed (the realistic profile draws from it).
    profile : str, optional
        ``"realistic"`` or ``"ideal"``; default ``ARMSTRONG_SIM_PROFILE`` (``realistic``).
    faults : str or dict, optional
        Default ``ARMSTRONG_SIM_FAULTS``; see :func:`parse_faults`.

    Returns
    -------
    SimErrors
    """
    name = settings.SIM_PROFILE.get(profile)
    errors = _realistic(seed) if name == "realistic" else SimErrors(profile="ideal")
    given = parse_faults(faults if faults is not None else settings.SIM_FAULTS.get())
    changes: dict[str, Any] = {}
    for fault, value in given.items():
        if fault == "principal_point":
            changes[fault] = (value, 0.0)
        elif fault == "joint_offsets":
            changes[fault] = (value, -value)
        elif fault == "stale_frames":
            changes[fault] = int(value)
        else:
            changes[fault] = value
    if "distortion" in given:
        changes["lens"] = True
    if "distortion_model" in given:
        changes["lens"] = given["distortion_model"] != "none"
    return replace(errors, **changes, injected=tuple(given))


def apply_arm_error(T_base_ee: np.ndarray, joints_deg: Any, errors: SimErrors) -> np.ndarray:
    """``T_base_ee`` (4x4, mm) where the arm really is: its reported pose moved by its absolute error.

    The Magician reports the pose its firmware computes from the joint angles it commands;
    the arm's true pose follows the true zero offsets (J2, J3, J4) and link lengths
    (:func:`armstrong.robots.magician.absolute_error`).

    Examples
    --------
    >>> T = apply_arm_error(np.eye(4), (0, 45, 45, 0), SimErrors(mount_x=1.0))
    >>> bool(np.allclose(T, np.eye(4)))
    True
    """
    delta = magician.absolute_error(joints_deg, errors.joint_offsets, errors.r_offset, errors.link_lengths)
    out = np.array(T_base_ee, dtype=float)
    out[:3, 3] += delta[:3]
    out[:3, :3] = out[:3, :3] @ rot_z(delta[3], deg=True)
    return out


def true_intrinsics(reported: Intrinsics, errors: Any) -> Intrinsics:
    """What a camera's optics really are: its reported intrinsics off by a rig's errors.

    ``errors`` has ``focal`` (fraction), ``principal_point`` (px) and optionally ``distortion``
    (fraction of every coefficient): a :class:`SimErrors` or an :class:`EyeInHandErrors`.

    Examples
    --------
    >>> from armstrong.camera import D405_INTRINSICS
    >>> true = true_intrinsics(D405_INTRINSICS[(640, 480)], SimErrors(focal=0.01, principal_point=(2.0, 0.0)))
    >>> round(true.fx / D405_INTRINSICS[(640, 480)].fx, 3), round(true.ppx - D405_INTRINSICS[(640, 480)].ppx, 3)
    (1.01, 2.0)
    """
    dx, dy = errors.principal_point
    k = 1.0 + getattr(errors, "distortion", 0.0)
    return replace(
        reported,
        fx=reported.fx * (1.0 + errors.focal),
        fy=reported.fy * (1.0 + errors.focal),
        ppx=reported.ppx + dx,
        ppy=reported.ppy + dy,
        coeffs=tuple(c * k for c in reported.coeffs),
    )


#: The myCobots' specified position repeatability, mm: +-0.5 mm for the 280 M5 and the 320 M5
#: (Elephant Robotics' product parameters, docs.elephantrobotics.com, each arm's "Product
#: parameters" page; :mod:`armstrong.robots.mycobot`).
MYCOBOT_REPEATABILITY_MM = 0.5
#: Each joint's stop error, 1 sigma (deg): with it the flange's ISO 9283 repeatability over the
#: kit's views is about :data:`MYCOBOT_REPEATABILITY_MM` (``tests/test_mycobot.py`` measures it).
MYCOBOT_JOINT_SIGMA_DEG = 0.033
#: The half-range of each joint's zero offset (deg): the myCobot is zeroed by hand, each joint set
#: to its mark by eye, and its servo (an STS3215-class bus servo) resolves 0.088 deg (4096 steps
#: per turn). No published figure: two to three steps is the kit's assumption.
MYCOBOT_ZERO_DEG = 0.2
#: Extra blur of the flange camera (Gaussian sigma, px at 640x480): the stationary camera's
#: ``corner_noise`` range scaled by the pixel size (fx 386 against 644 at 1280x720).
FLANGE_BLUR_PX = FAULTS["corner_noise"].realistic * 386.0 / 644.0


@dataclass(frozen=True)
class EyeInHandErrors:
    """The systematic and per-move errors of one simulated eye-in-hand rig (myCobot and flange camera).

    ``focal`` (fraction) and ``principal_point`` (px) are the flange camera's true intrinsics
    against the reported ones (the stationary camera's ranges, :data:`FAULTS`); ``blur`` its
    extra blur (px) and as many times the sensor noise; ``joint_offsets`` the six joints' zero
    offsets (deg, the arm's absolute accuracy); ``joint_sigma`` each joint's stop error per move
    (deg, 1 sigma: the arm's repeatability); ``lens`` whether the flange camera reports and
    renders with the D405-like lens (:data:`armstrong.camera.D405_LIKE_COEFFS`, model
    ``inverse_brown_conrady``), as a real D405's colour stream always reports one.

    Examples
    --------
    >>> resolve_eye_in_hand(0, "ideal").joint_offsets
    (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    >>> e = resolve_eye_in_hand(0, "realistic")
    >>> e.profile, e.joint_sigma == MYCOBOT_JOINT_SIGMA_DEG, abs(e.focal) <= FAULTS["focal"].realistic
    ('realistic', True, True)
    """

    profile: str = "ideal"
    focal: float = 0.0
    principal_point: tuple[float, float] = (0.0, 0.0)
    blur: float = 0.0
    joint_offsets: tuple[float, ...] = (0.0,) * 6
    joint_sigma: float = 0.0
    lens: bool = False

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: every error by name (fractions, px, deg) and the profile."""
        out = asdict(self)
        out["principal_point"] = list(self.principal_point)
        out["joint_offsets"] = list(self.joint_offsets)
        return out


def resolve_eye_in_hand(seed: int = 0, profile: str | None = None) -> EyeInHandErrors:
    """The eye-in-hand rig's errors for a seed and profile (default ``ARMSTRONG_SIM_PROFILE``).

    ``realistic`` draws the camera's intrinsics errors as the stationary rig's (ViSP's factory
    against calibrated figures), a blur of 1-1.5 times :data:`FLANGE_BLUR_PX`, the joints' zero
    offsets within :data:`MYCOBOT_ZERO_DEG`, the stop error :data:`MYCOBOT_JOINT_SIGMA_DEG` and the
    D405's lens (reported exactly, as the stationary rig's); ``ideal`` none of them.
    """
    name = settings.SIM_PROFILE.get(profile)
    if name != "realistic":
        return EyeInHandErrors()
    rng = np.random.default_rng([int(seed), 911])
    pp = FAULTS["principal_point"].realistic * rng.uniform(0.0, 1.0)
    dx, dy = _direction(rng)
    return EyeInHandErrors(
        profile="realistic",
        focal=float(rng.uniform(-1.0, 1.0) * FAULTS["focal"].realistic),
        principal_point=(pp * dx, pp * dy),
        blur=FLANGE_BLUR_PX * float(rng.uniform(1.0, 1.5)),
        joint_offsets=tuple(float(v) for v in rng.uniform(-MYCOBOT_ZERO_DEG, MYCOBOT_ZERO_DEG, 6)),
        joint_sigma=MYCOBOT_JOINT_SIGMA_DEG,
        lens=True,
    )
