"""A simulated Magician controller that answers the Dobot protocol.

The packets, the command table and the alarms are :mod:`armstrong.robots.magician_protocol`'s
(the real arm's driver works from the same table), re-exported here. :class:`MagicianDevice`
answers every id in :data:`~armstrong.robots.magician_protocol.PROTOCOL` as the table says:
a read with its reply layout, a write with nothing, a queued write with its ``uint64`` index.
These are simulated from a :class:`armstrong.sim.arm.SimArm`:

======  ===========================  ==========================================================
id      command                      answer
======  ===========================  ==========================================================
0, 1    Get/Set device SN, name      the text (a write sets it)
2       GetDeviceVersion             3 bytes: major, minor, revision (0.0.0: simulated)
4, 5    GetDeviceTime / GetDeviceID  ``uint32`` ms since the arm was made / 12 bytes from the seed
10      GetPose                      8 floats: x, y, z, r, j1, j2, j3, j4
20      GetAlarmsState (rw=0)        16 bytes, one bit per alarm; rw=1 (ClearAllAlarmsState) clears
30, 31  HOME params / SetHOMECmd     4 floats / one queued index (limit switches, then the params)
60      Get/SetEndEffectorParams     3 floats: x, y, z bias; a write moves the reported point
62, 63  Suction cup / gripper        2 bytes (enableCtrl, on) as last set; on only when both are 1
80-83   PTP joint, coordinate, jump  the floats set / queued index when set queued
        and common params
84      SetPTPCmd                    queued index (modes 0-9: Cartesian, joint, increments)
110     SetWAITCmd                   queued index (waits ``uint32`` ms of simulated time)
240-245 Queue start / stop /         nothing (ForceStopExec stops a move under way where it is)
        force stop / clear
246     GetQueuedCmdCurrentIndex     ``uint64``: the last finished queued command
247     GetQueuedCmdLeftSpace        ``uint32``: :data:`QUEUE_CAPACITY` less the unfinished commands
======  ===========================  ==========================================================

The other ids of the table (laser, JOG, CP, ARC, I/O, sensors) are answered by their layout:
zeros for a read, a queue index for a queued write that then does nothing. An id no source
names sets ``UNDEFINED_INSTRUCTION`` and gets an empty answer, as does a packet shorter than
its layout (the documents are silent on both; the table says so).

Refused targets: the real Magician answers an unreachable SetPTPCmd with a queued index,
sets an alarm (``PLAN_INV_CALC`` when there is no solution, ``PLAN_INV_LIMIT`` when a joint
would leave its range) and does not move; the index is still reached, so a client waiting for
it does not hang. The simulator does the same for every target
:func:`armstrong.arm.check_target` refuses (NaN, below the table, out of reach), using
``PLAN_INV_LIMIT`` for the kit's table limit. A straight line that leaves the workspace stops
there with ``MOVE_INV_*`` (:mod:`armstrong.sim.arm`). ``alarm_on_move=N`` (the
``alarm-on-move`` fault) makes the Nth SetPTPCmd raise ``LIMIT_AXIS2_POS`` as it starts,
without moving; its index is reached unless the queue halts on alarms (``alarm-halts-queue``).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from typing import TYPE_CHECKING

from armstrong.errors import UnsafeTargetError
from armstrong.robots.magician import HOME_POSITION, forward, inverse_unchecked, joint_limit_violations
from armstrong.robots.magician_protocol import (
    HEADER,
    QUEUE_CAPACITY,
    Alarm,
    CommandID,
    Packet,
    PacketReader,
    alarm_bytes,
    checksum,
    encode,
    spec,
)

if TYPE_CHECKING:
    from armstrong.sim.arm import SimArm

__all__ = [
    "HEADER",
    "CommandID",
    "Alarm",
    "Packet",
    "checksum",
    "encode",
    "PacketReader",
    "MagicianDevice",
]


#: SetPTPCmd modes (``DobotType.h:168-182``): (target kind, timing). Kinds: "xyz", "joint", "joint_inc", "xyz_inc".
_PTP_MODES = {
    0: ("xyz", "jump"),  # JUMP_XYZ
    1: ("xyz", "movj"),  # MOVJ_XYZ
    2: ("xyz", "movl"),  # MOVL_XYZ (pydobot's move_to)
    3: ("joint", "jump"),  # JUMP_ANGLE
    4: ("joint", "movj"),  # MOVJ_ANGLE
    5: ("joint", "movl"),  # MOVL_ANGLE
    6: ("joint_inc", "movj"),  # MOVJ_INC
    7: ("xyz_inc", "movl"),  # MOVL_INC
    8: ("xyz_inc", "movj"),  # MOVJ_XYZ_INC
    9: ("xyz", "jump"),  # JUMP_MOVL_XYZ
}


def _floats(params: bytes, count: int) -> tuple[float, ...]:
    return struct.unpack_from(f"<{count}f", params)


def _pack_floats(*values: float) -> bytes:
    return struct.pack(f"<{len(values)}f", *values)


def _text(params: bytes) -> bytes:
    return bytes(params).split(b"\x00", 1)[0] + b"\x00"


class MagicianDevice:
    """A simulated Magician's controller: answers protocol packets from a :class:`SimArm`.

    Parameters
    ----------
    arm : armstrong.sim.arm.SimArm
    log : callable, optional
        Called with one line of text per packet handled (``--verbose``).
    alarm_on_move : int, optional
        The Nth SetPTPCmd ends in a limit alarm without moving (the ``alarm-on-move`` fault).
    seed : int
        Makes the device id (GetDeviceID).

    Examples
    --------
    >>> import numpy as np
    >>> from armstrong.sim.arm import SimArm
    >>> from armstrong.sim.rig import make_rig
    >>> device = MagicianDevice(SimArm(make_rig(0), np.random.default_rng(0)))
    >>> answer = device.handle(Packet(CommandID.POSE))
    >>> [round(v, 1) for v in struct.unpack("<8f", answer.params)[:4]]
    [240.0, 0.0, 75.0, 0.0]
    """

    def __init__(
        self,
        arm: SimArm,
        *,
        log: Callable[[str], None] | None = None,
        alarm_on_move: int | None = None,
        seed: int = 0,
    ) -> None:
        self.arm = arm
        self.log = log
        self.alarm_on_move = alarm_on_move
        self.moves = 0
        self.home_params: tuple[float, ...] = HOME_POSITION
        self.jump_limit_mm = 200.0
        self.texts = {CommandID.DEVICE_SN: b"ARMSTRONG-SIM\x00", CommandID.DEVICE_NAME: b"Simulated Magician\x00"}
        self.device_id = struct.pack("<3I", 0x53494D00, int(seed) & 0xFFFFFFFF, 0x4B4954)
        self.tool_y_mm = 0.0
        #: (enableCtrl, on) as last written, per end tool (GetEndEffectorSuctionCup reads them back).
        self.tool_bytes = {"suction_cup": (0, 0), "gripper": (0, 0)}
        #: Why the last refused target was refused (None before any).
        self.last_refusal: str | None = None
        self._handlers: dict[int, Callable[[Packet], bytes]] = {
            CommandID.DEVICE_SN: self._device_text,
            CommandID.DEVICE_NAME: self._device_text,
            CommandID.DEVICE_VERSION: lambda p: bytes([0, 0, 0]),
            CommandID.DEVICE_TIME: lambda p: struct.pack("<I", int(arm.elapsed_s * 1000) & 0xFFFFFFFF),
            CommandID.DEVICE_ID: lambda p: self.device_id,
            CommandID.POSE: self._pose,
            CommandID.ALARMS_STATE: self._alarms,
            CommandID.HOME_PARAMS: self._home_params,
            CommandID.HOME_CMD: self._home,
            CommandID.END_EFFECTOR_PARAMS: self._end_effector_params,
            CommandID.END_EFFECTOR_SUCTION_CUP: lambda p: self._switch(p, "suction_cup"),
            CommandID.END_EFFECTOR_GRIPPER: lambda p: self._switch(p, "gripper"),
            CommandID.PTP_JOINT_PARAMS: self._ptp_joint_params,
            CommandID.PTP_COORDINATE_PARAMS: self._ptp_coordinate_params,
            CommandID.PTP_JUMP_PARAMS: self._ptp_jump_params,
            CommandID.PTP_COMMON_PARAMS: self._ptp_common_params,
            CommandID.PTP_CMD: self._ptp_cmd,
            CommandID.WAIT_CMD: self._wait,
            CommandID.QUEUED_CMD_START_EXEC: lambda p: self._queue_control(arm.start_queue),
            CommandID.QUEUED_CMD_STOP_EXEC: lambda p: self._queue_control(arm.stop_queue),
            CommandID.QUEUED_CMD_FORCE_STOP_EXEC: lambda p: self._queue_control(arm.force_stop),
            CommandID.QUEUED_CMD_CLEAR: lambda p: self._queue_control(arm.clear_queue),
            CommandID.QUEUED_CMD_CURRENT_INDEX: lambda p: struct.pack("<Q", arm.current_index()),
            CommandID.QUEUED_CMD_LEFT_SPACE: lambda p: struct.pack("<I", max(0, QUEUE_CAPACITY - arm.pending())),
        }

    # -- helpers -----------------------------------------------------------------------

    def _say(self, text: str) -> None:
        if self.log is not None:
            self.log(text)

    def raise_alarm(self, alarm: Alarm) -> None:
        """Set an alarm (what the Magician's red LED shows)."""
        self.arm.alarms.add(int(alarm))

    def active_alarms(self) -> list[Alarm | int]:
        """The alarm codes now set."""
        return [Alarm(c) if c in Alarm._value2member_map_ else c for c in sorted(self.arm.alarms)]

    def _setting(self, packet: Packet, apply: Callable[[], None]) -> bytes:
        """Apply a *set* now, or when its turn in the queue comes if it is queued."""
        if packet.is_queued:
            return struct.pack("<Q", self.arm.queue_action(apply))
        apply()
        return b""

    def _queue_control(self, action: Callable[[], None]) -> bytes:
        action()
        return b""

    def _by_layout(self, packet: Packet) -> bytes:
        """An id the simulator does not model: the answer its table row gives (zeros; a queue index)."""
        row = spec(packet.id)
        if packet.rw and row.set_params is not None:
            return self._setting(packet, lambda: None)
        layout = row.get_reply or ""
        return b"\x00" if layout == "z" else bytes(struct.calcsize("<" + layout))

    # -- commands ----------------------------------------------------------------------

    def _device_text(self, packet: Packet) -> bytes:
        if packet.rw:
            self.texts[packet.id] = _text(packet.params)
            return b""
        return self.texts[packet.id]

    def _pose(self, packet: Packet) -> bytes:
        pose = self.arm.get_pose()
        return _pack_floats(*pose.position, *pose.joints)

    def _alarms(self, packet: Packet) -> bytes:
        if packet.rw:  # ClearAllAlarmsState
            self.arm.alarms.clear()
            return b""
        return alarm_bytes(sorted(self.arm.alarms))

    def _home_params(self, packet: Packet) -> bytes:
        if not packet.rw:
            return _pack_floats(*self.home_params)
        values = _floats(packet.params, 4)
        return self._setting(packet, lambda: setattr(self, "home_params", values))

    def _home(self, packet: Packet) -> bytes:
        try:
            return struct.pack("<Q", self.arm.queue_homing(*self.home_params))
        except UnsafeTargetError as exc:
            return struct.pack("<Q", self._refuse(Alarm.PLAN_INV_LIMIT, str(exc)))

    def _end_effector_params(self, packet: Packet) -> bytes:
        if not packet.rw:
            return _pack_floats(self.arm.tool[0], self.tool_y_mm, self.arm.tool[1])
        x_bias, y_bias, z_bias = _floats(packet.params, 3)

        def apply() -> None:
            self.arm.tool, self.tool_y_mm = (x_bias, z_bias), y_bias

        return self._setting(packet, apply)

    def _switch(self, packet: Packet, which: str) -> bytes:
        if not packet.rw:
            return bytes(self.tool_bytes[which])
        enabled, on = bytes(packet.params[:2])

        def apply() -> None:
            self.tool_bytes[which] = (int(bool(enabled)), int(bool(on)))
            self.arm.tools[which] = bool(enabled and on)

        return self._setting(packet, apply)

    def _positive(self, values: tuple[float, ...]) -> bool:
        if all(math.isfinite(v) and v > 0 for v in values):
            return True
        self.raise_alarm(Alarm.PLAN_SPEED_INPUT_PARAM)
        self._say(f"  refused speed settings {values}: each must be a positive number")
        return False

    def _ptp_joint_params(self, packet: Packet) -> bytes:
        ptp = self.arm.ptp
        if not packet.rw:
            return _pack_floats(*ptp.joint_velocity_deg_s, *ptp.joint_acceleration_deg_s2)
        values = _floats(packet.params, 8)

        def apply() -> None:
            if self._positive(values):
                ptp.joint_velocity_deg_s, ptp.joint_acceleration_deg_s2 = list(values[:4]), list(values[4:])

        return self._setting(packet, apply)

    def _ptp_coordinate_params(self, packet: Packet) -> bytes:
        ptp = self.arm.ptp
        if not packet.rw:
            return _pack_floats(
                ptp.xyz_velocity_mm_s, ptp.r_velocity_deg_s, ptp.xyz_acceleration_mm_s2, ptp.r_acceleration_deg_s2
            )
        values = _floats(packet.params, 4)

        def apply() -> None:
            if self._positive(values):
                (ptp.xyz_velocity_mm_s, ptp.r_velocity_deg_s, ptp.xyz_acceleration_mm_s2, ptp.r_acceleration_deg_s2) = (
                    values
                )

        return self._setting(packet, apply)

    def _ptp_jump_params(self, packet: Packet) -> bytes:
        ptp = self.arm.ptp
        if not packet.rw:
            return _pack_floats(ptp.jump_height_mm, self.jump_limit_mm)
        height, limit = _floats(packet.params, 2)

        def apply() -> None:
            ptp.jump_height_mm, self.jump_limit_mm = abs(height), limit

        return self._setting(packet, apply)

    def _ptp_common_params(self, packet: Packet) -> bytes:
        ptp = self.arm.ptp
        if not packet.rw:
            return _pack_floats(ptp.velocity_ratio, ptp.acceleration_ratio)
        values = _floats(packet.params, 2)

        def apply() -> None:
            if self._positive(values):
                ptp.velocity_ratio, ptp.acceleration_ratio = (min(v, 100.0) for v in values)

        return self._setting(packet, apply)

    def _wait(self, packet: Packet) -> bytes:
        (milliseconds,) = struct.unpack_from("<I", packet.params)
        return struct.pack("<Q", self.arm.queue_action(wait_s=milliseconds / 1000.0))

    def _ptp_cmd(self, packet: Packet) -> bytes:
        mode = packet.params[0]
        values = _floats(packet.params[1:], 4)
        self.moves += 1
        if self.moves == self.alarm_on_move:
            self._say(f"  FAULT alarm-on-move={self.alarm_on_move}: limit alarm, no motion")
            return struct.pack("<Q", self.arm.queue_action(alarm_at_start=int(Alarm.LIMIT_AXIS2_POS)))
        if mode not in _PTP_MODES:
            self.raise_alarm(Alarm.PLAN_MOTIONTYPE)
            self._say(f"  refused PTP mode {mode}: modes are 0-9")
            return struct.pack("<Q", self.arm.queue_action())
        kind, timing = _PTP_MODES[mode]
        pose = self.arm.get_pose()
        if kind in ("joint", "joint_inc"):
            joints = values if kind == "joint" else tuple(a + b for a, b in zip(pose.joints, values, strict=True))
            problems = joint_limit_violations(*joints) if all(math.isfinite(v) for v in joints) else ["NaN"]
            if problems:
                return struct.pack("<Q", self._refuse(Alarm.PLAN_INV_LIMIT, f"joints {joints}: {'; '.join(problems)}"))
            target = forward(*joints, tool=self.arm.tool)
        else:
            target = values if kind == "xyz" else tuple(a + b for a, b in zip(pose.position, values, strict=True))
        return struct.pack("<Q", self._queue_target(target, timing))

    def _queue_target(self, target: tuple[float, ...], timing: str) -> int:
        try:
            return self.arm.queue_move(*target, mode=timing)
        except UnsafeTargetError as exc:
            unsolvable = (
                not all(math.isfinite(v) for v in target) or inverse_unchecked(*target, tool=self.arm.tool) is None
            )
            return self._refuse(Alarm.PLAN_INV_CALC if unsolvable else Alarm.PLAN_INV_LIMIT, str(exc))

    def _refuse(self, alarm: Alarm, reason: str) -> int:
        """Raise the alarm and queue a command that does nothing, as the Magician does."""
        self.raise_alarm(alarm)
        self.last_refusal = reason
        self._say(f"  REFUSED ({alarm.name}): {reason}")
        return self.arm.queue_action()

    def handle(self, packet: Packet) -> Packet:
        """The answer to one packet (same id and ctrl).

        Examples
        --------
        >>> import numpy as np
        >>> from armstrong.sim.arm import SimArm
        >>> from armstrong.sim.rig import make_rig
        >>> device = MagicianDevice(SimArm(make_rig(0), np.random.default_rng(0)))
        >>> move = Packet(CommandID.PTP_CMD, 3, bytes([2]) + _pack_floats(250, 0, 500, 0))  # too high
        >>> struct.unpack("<Q", device.handle(move).params), device.active_alarms()
        ((1,), [<Alarm.PLAN_INV_CALC: 17>])
        """
        row = spec(packet.id)
        size = None if row is None else row.params_size(packet.rw and row.set_params is not None)
        if row is None or (size is not None and len(packet.params) < size):
            self.raise_alarm(Alarm.UNDEFINED_INSTRUCTION)
            why = "no such command" if row is None else f"{len(packet.params)} bytes of params, {size} needed"
            self._say(f"<< {packet.name} ctrl={packet.ctrl}: {why} (UNDEFINED_INSTRUCTION alarm)")
            return Packet(packet.id, packet.ctrl, b"")
        if packet.rw and row.set_params is None:  # a write to a read-only id: the documents are silent
            packet = Packet(packet.id, packet.ctrl & ~0x01, packet.params)
        if not packet.rw and row.get_reply is None:  # a read of a write-only id: silent too; nothing done
            self._say(f"<< {packet.name} ctrl={packet.ctrl}: a read of a command that has none (empty answer)")
            return Packet(packet.id, packet.ctrl, b"")
        params = self._handlers.get(packet.id, self._by_layout)(packet)
        self._say(f"<< {packet.name} ctrl={packet.ctrl} params={packet.params.hex()} >> {params.hex()}")
        return Packet(packet.id, packet.ctrl, params)
