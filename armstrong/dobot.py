"""The workshop's ``connect()``: the same Dobot calls on the simulated and the real Magician.

>>> from armstrong.dobot import connect
>>> dobot = connect()                         # doctest: +SKIP
>>> pose = dobot.get_pose()                   # doctest: +SKIP
>>> dobot.move_to(220, 40, 20, 0)             # doctest: +SKIP

Backends (``ARMSTRONG_BACKEND`` or ``backend=``, see :mod:`armstrong.backend`):

- ``sim`` (default): the arm of the process's simulated world (``armstrong.sim.get_world(seed)
  .arm``), the one the simulated camera watches, through :mod:`armstrong.sim.dobot_driver`.
  ``transport="serial"`` (or ``ARMSTRONG_SIM_TRANSPORT=serial``) instead serves that arm on a
  pseudo-terminal in this process and drives it with the hardware driver below, byte for
  byte as the real arm would be driven.
- ``hardware``: a real Magician on ``port``, or on the first Silicon Labs CP210x / CH340
  USB-serial port found, through :class:`~armstrong.robots.magician_driver.MagicianDriver`.

The hardware driver (:mod:`armstrong.robots.magician_driver`) is pydobot with a transport that
cannot hang; it reads and clears alarms, names them in its errors, and stops the arm on Ctrl-C.

Every target goes through :func:`armstrong.arm.check_target`, and every path through
:func:`armstrong.arm.plan_path`, before anything reaches the arm; an unsafe one raises
:class:`~armstrong.errors.UnsafeTargetError` and nothing moves.

Deadlines: a reply 1 s (five tries), a move 60 s, the homing procedure 60 s (see
:mod:`armstrong.robots.magician_driver`); nothing waits longer.
"""

from __future__ import annotations

import sys
from typing import Any, Protocol

from armstrong import settings
from armstrong.arm import Pose, check_target, plan_path
from armstrong.backend import banner, resolve
from armstrong.errors import ArmstrongError, HardwareError
from armstrong.robots.magician import HOME_POSITION, HOMING_JOINTS_DEG, SUCTION_CUP_TOOL, forward
from armstrong.robots.magician_driver import DEFAULT_SPEED_PCT, HOMING_TIMEOUT_S, MagicianDriver
from armstrong.robots.magician_protocol import describe_alarm

__all__ = [
    "Dobot",
    "connect",
    "find_dobot_port",
    "USB_SERIAL_IDS",
    "TRANSPORTS",
    "DEFAULT_SPEED_PCT",
    "HOMING_TIMEOUT_S",
]

#: USB (vendor, product) ids of the serial chips in Magicians: Silicon Labs CP210x, WCH CH340/CH341.
USB_SERIAL_IDS = {(0x10C4, 0xEA60): "Silicon Labs CP210x", (0x1A86, 0x7523): "CH340", (0x1A86, 0x5523): "CH341"}
#: Ways to reach the simulated arm: straight calls, or the hardware driver over a pseudo-terminal.
TRANSPORTS = ("direct", "serial")


def find_dobot_port() -> str:
    """The serial port of a connected Magician (its CP210x or CH340 USB-serial chip).

    Raises
    ------
    HardwareError
        When no such port is present (the message lists the ports there are).
    """
    from serial.tools import list_ports

    ports = list(list_ports.comports())
    for info in ports:
        text = f"{info.description} {info.manufacturer or ''}".lower()
        if (info.vid, info.pid) in USB_SERIAL_IDS or "cp210" in text or "ch340" in text:
            return info.device
    present = ", ".join(f"{p.device} ({p.description})" for p in ports) or "none"
    raise HardwareError(
        "no Dobot found: no Silicon Labs CP210x or CH340 USB-serial port is connected "
        f"(serial ports present: {present}). Switch the Magician on and plug in its USB cable, or pass "
        "connect(port='/dev/ttyUSB0') (Windows: 'COM3'); on Linux add yourself to the 'dialout' group, and "
        "if the port appears and vanishes at once, Ubuntu's brltty took it: sudo apt remove brltty. "
        "Without the arm, use ARMSTRONG_BACKEND=sim."
    )


class Driver(Protocol):
    """What :class:`Dobot` needs from a backend (the hardware's or the simulator's)."""

    def get_pose(self) -> Pose: ...
    def move_to(self, x: float, y: float, z: float, r: float, *, mode: str, wait: bool) -> None: ...
    def home(self, x: float, y: float, z: float, r: float) -> None: ...
    def set_tool(self, tool: str, on: bool) -> None: ...
    def set_speed(self, velocity_pct: float, acceleration_pct: float) -> None: ...
    def alarms(self) -> list[int]: ...
    def clear_alarms(self) -> None: ...
    def stop(self) -> None: ...
    def info(self) -> dict[str, Any]: ...
    def close(self) -> None: ...


class Dobot:
    """A connected Magician (simulated or real): what :func:`connect` returns.

    Attributes
    ----------
    backend : str
        ``"sim"`` or ``"hardware"``.
    port : str or None
        The serial port (real arm, or the simulator's serial transport).
    table_z_mm : float
        Table height used by the safety check, mm.
    """

    def __init__(self, driver: Driver, *, backend: str, port: str | None, table_z_mm: float) -> None:
        self._driver = driver
        self.backend = backend
        self.port = port
        self.table_z_mm = float(table_z_mm)
        self._closed = False
        #: Where the arm's queue will leave it: the last target sent with ``wait=False`` (None: where it is).
        self._queue_end: tuple[float, float, float, float] | None = None

    @property
    def tool(self) -> tuple[float, float]:
        """The end-effector's offset forward and down (mm) the arm reports, used by the workspace check."""
        return tuple(getattr(self._driver, "tool", SUCTION_CUP_TOOL))

    @property
    def driver(self) -> Driver:
        """The backend's driver (a :class:`~armstrong.robots.magician_driver.MagicianDriver` on a serial link)."""
        return self._live()

    def _live(self) -> Driver:
        if self._closed:
            raise HardwareError("this Dobot connection is closed: call armstrong.dobot.connect() again")
        return self._driver

    def get_pose(self) -> Pose:
        """The arm's pose: ``pose.position.x, .y, .z`` (mm), ``.r`` (deg), ``pose.joints`` (deg)."""
        return self._live().get_pose()

    def move_to(self, x: float, y: float, z: float, r: float, wait: bool = True) -> None:
        """Move the end-effector to ``(x, y, z)`` mm, rotation ``r`` deg, in the base frame.

        The target and the path are checked (:func:`armstrong.arm.plan_path`, with the arm's own
        end-effector offset) before anything is sent: a straight line where it stays in the
        workspace, else a joint move. The path starts where the arm is, or, after moves sent
        with ``wait=False``, where the last of them will leave it. With ``wait`` (the default)
        the call returns when the arm is there.

        Raises
        ------
        UnsafeTargetError
            Not a number, NaN, below the table, out of reach, or no safe path; the arm does not move.
        HardwareError
            The arm raised an alarm (named in the message), did not get there, or stopped answering.
        KeyboardInterrupt
            Ctrl-C while waiting: the arm is stopped first, the connection stays usable.
        """
        driver = self._live()
        check_target(x, y, z, r, table_z_mm=self.table_z_mm, tool=self.tool)
        target = (float(x), float(y), float(z), float(r))
        start = self._queue_end or tuple(driver.get_pose().position)
        mode = plan_path(start, target, table_z_mm=self.table_z_mm, tool=self.tool)
        self._queue_end = None  # until the move is sent: after a failure, start from the pose again
        driver.move_to(*target, mode=mode, wait=bool(wait))
        self._queue_end = None if wait else target

    def park(self, wait: bool = True) -> None:
        """Go to the kit's parking pose, ``armstrong.robots.magician.HOME_POSITION`` (240, 0, 75, 0): a plain move."""
        self.move_to(*HOME_POSITION, wait=wait)

    def home(self) -> None:
        """Run the arm's homing procedure (SetHOMECmd) and wait for it; it ends at the parking pose.

        The Magician finds its limit switches (re-zeroing its angle sensors; it passes
        (259.1, 0, -8.5)), then goes to the home parameters, set to ``HOME_POSITION``. Both points
        are checked first. Up to :data:`HOMING_TIMEOUT_S`.
        """
        driver = self._live()
        tool = self.tool
        check_target(*forward(*HOMING_JOINTS_DEG, tool=tool), table_z_mm=self.table_z_mm, tool=tool)  # limit switches
        check_target(*HOME_POSITION, table_z_mm=self.table_z_mm, tool=tool)
        self._queue_end = None
        driver.home(*HOME_POSITION)

    def suck(self, on: bool) -> None:
        """Switch the suction cup's pump on (pick up) or off (release)."""
        self._live().set_tool("suction_cup", bool(on))

    def grip(self, on: bool) -> None:
        """Close (``True``) or open the gripper."""
        self._live().set_tool("gripper", bool(on))

    def set_speed(self, velocity_pct: float = DEFAULT_SPEED_PCT, acceleration_pct: float | None = None) -> None:
        """Set speed and acceleration, percent of the arm's maximum (1-100; students: 50, the default).

        Examples
        --------
        >>> with connect(backend="sim", seed=0) as dobot:
        ...     dobot.set_speed(20)
        ...     dobot.info()["speed_pct"]
        [20.0, 20.0]
        """
        acceleration_pct = velocity_pct if acceleration_pct is None else acceleration_pct
        for name, value in (("velocity_pct", velocity_pct), ("acceleration_pct", acceleration_pct)):
            if isinstance(value, bool) or not isinstance(value, int | float) or not 1.0 <= value <= 100.0:
                raise ArmstrongError(f"{name} must be a percentage from 1 to 100, got {value!r}")
        self._live().set_speed(float(velocity_pct), float(acceleration_pct))

    def alarms(self) -> list[str]:
        """The arm's active alarms, each ``NAME: what it means and what to do`` (empty: none)."""
        return [describe_alarm(code) for code in self._live().alarms()]

    def clear_alarms(self) -> None:
        """Clear the arm's alarms (its LED turns from red to green)."""
        self._live().clear_alarms()

    def stop(self) -> None:
        """Stop the arm where it is and drop queued moves."""
        self._queue_end = None
        self._live().stop()

    def info(self) -> dict[str, Any]:
        """Facts about the arm for the files a calibration writes.

        Returns
        -------
        dict
            ``backend``, ``port``, ``name``, ``serial``, ``firmware`` (None when the arm does not
            say), ``table_z_mm``, ``speed_pct`` ([velocity, acceleration]), ``alarms_at_connect``
            and, on a serial link, ``packets_sent`` / ``packets_resent``; the simulator adds ``seed``.
        """
        return {"backend": self.backend, "table_z_mm": self.table_z_mm, **self._live().info()}

    def close(self) -> None:
        """Release the connection (the serial port); the end tools are switched off, the arm stays where it is."""
        if not self._closed:
            self._closed = True
            self._driver.close()

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self) -> Dobot:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        where = f" on {self.port}" if self.port else ""
        return f"<Dobot {self.backend}{where}{' (closed)' if self._closed else ''}>"


def connect(
    port: str | None = None,
    *,
    backend: str | None = None,
    seed: int | str | None = None,
    transport: str | None = None,
    table_z_mm: float | None = None,
    speed_pct: float = DEFAULT_SPEED_PCT,
) -> Dobot:
    """Connect to the Dobot Magician: the simulated one (default) or the real one.

    Parameters
    ----------
    port : str, optional
        Serial port of the real arm (default: the first CP210x / CH340 port found).
    backend : {"sim", "hardware"}, optional
        Default ``$ARMSTRONG_BACKEND``, else ``"sim"``.
    seed : int or str, optional
        Simulated rig (default ``$ARMSTRONG_SEED``); the same world as the simulated camera's.
    transport : {"direct", "serial"}, optional
        Simulator only: ``"serial"`` drives the simulated arm with the hardware driver over a
        pseudo-terminal (default ``$ARMSTRONG_SIM_TRANSPORT``, else ``"direct"``).
    table_z_mm : float, optional
        Real arm only: the reported ``z`` (mm) at which the suction cup touches your table;
        no target below it (plus a clearance) is sent. Default ``$ARMSTRONG_TABLE_Z_MM``, else
        :data:`SAFE_TABLE_Z_MM`, a deliberately high guess: measure yours (``armstrong doctor``
        does) to reach lower. The simulator uses its rig's table.
    speed_pct : float
        Speed and acceleration, percent of the maximum (default 50: safe for students).

    Returns
    -------
    Dobot

    Raises
    ------
    HardwareError
        No arm found, its port busy or not answering (within about a second, no hang).

    Examples
    --------
    >>> with connect(backend="sim", seed=0) as dobot:
    ...     dobot.move_to(220, 0, 30, 0)
    ...     print(dobot.get_pose().position.z)
    ...     dobot.home()
    30.0
    """
    which = resolve(backend)
    if which == "hardware":
        port = port or find_dobot_port()
        table = _hardware_table_z(table_z_mm)
        driver = MagicianDriver(port, speed_pct=speed_pct)
        banner("hardware", "Dobot Magician", f" on {port}, table at z = {table:g} mm")
        return Dobot(driver, backend="hardware", port=port, table_z_mm=table)

    from armstrong.sim import get_world
    from armstrong.sim.dobot_driver import SimArmDriver
    from armstrong.sim.serial_server import serve

    mode = (transport or settings.SIM_TRANSPORT.raw()).strip().lower()
    if mode not in TRANSPORTS:
        raise ArmstrongError(
            f"unknown simulator transport {mode!r}: use 'direct' (fast, the default) or 'serial' "
            "(the hardware driver over a pseudo-terminal)"
        )
    world = get_world(seed)
    table_z = world.rig.table_z_mm
    if port:  # every time, not once per process as the banner: the student asked for a real port
        print(
            f"ArmStrong: connect(port={port!r}) drives the SIMULATED Dobot Magician, not that port: "
            "set ARMSTRONG_BACKEND=hardware (or pass backend='hardware') for the real arm",
            file=sys.stderr,
        )
    ignored = f"; port {port!r} not used" if port else ""
    if mode == "serial":
        server = serve(world.arm)
        try:
            sim_driver: Driver = MagicianDriver(server.port, speed_pct=speed_pct, on_close=server.stop)
        except BaseException:
            server.stop()
            raise
        banner("sim", "Dobot Magician", f" (seed {world.seed}, serial on {server.port}{ignored})")
        return Dobot(sim_driver, backend="sim", port=server.port, table_z_mm=table_z)
    banner("sim", "Dobot Magician", f" (seed {world.seed}{ignored})")
    return Dobot(SimArmDriver(world, speed_pct=speed_pct), backend="sim", port=None, table_z_mm=table_z)


#: The real arm's table height when none is given (mm): above every Magician's table, so a
#: wrong guess stops the arm short instead of driving the cup into the table.
SAFE_TABLE_Z_MM = float(settings.TABLE_Z_MM.default)


def _hardware_table_z(table_z_mm: float | None) -> float:
    """The real rig's table height: the argument, else ``$ARMSTRONG_TABLE_Z_MM``, else the safe default."""
    value: object = table_z_mm if table_z_mm is not None else settings.TABLE_Z_MM.raw()
    try:
        table = float(value)  # type: ignore[arg-type]
    except ValueError:
        table = float("nan")
    if not -150.0 <= table <= 150.0:
        raise ArmstrongError(
            f"table height {value!r} is not a plausible z in mm (expected about -70 to -40): "
            "lower the suction cup onto the table, read dobot.get_pose().position.z and use that"
        )
    return table
