"""The simulated Dobot Magician: its command queue, motion time, repeatability and solids.

The simulated arm behaves like the real one where the workshop can tell:

- Every target passes :func:`armstrong.arm.check_target` first; a refused target changes
  nothing (pose, queue, clock, noise).
- Commands go through a queue with the Magician's numbering (each queued command gets the
  next index; :meth:`SimArm.current_index` is the index of the last one finished), which
  :mod:`armstrong.sim.serial_server` exposes to pydobot.
- A move takes the time the Magician's trapezoidal PTP profile takes at the current PTP
  speeds. The simulated clock :attr:`SimArm.elapsed_s` counts it; by default nothing waits
  for real (moves finish at once in wall-clock time); with ``realtime=True`` they take their
  real duration and the reported pose moves in between, with a smooth start and stop: MOVL
  along the straight line in Cartesian space, MOVJ (and JUMP, approximately) between the joint
  angles at both ends, the homing procedure through the limit-switch pose.
- A straight line (MOVL) that leaves the workspace stops where it leaves it and raises the
  alarm the firmware raises for a path it cannot follow: ``MOVE_INV_CALC`` (no joint angles
  reach the next point) or ``MOVE_INV_LIMIT`` (a joint, or the table, would be passed).
- With :attr:`SimArm.halt_on_alarm` (the virtual Dobot's ``alarm-halts-queue`` fault) the
  queue starts nothing but the homing procedure while an alarm is set, as pydobotlab
  documents the firmware doing.
- The arm stops within its repeatability of the target: the reported pose is the commanded
  one (as on the real arm, whose encoders read what the motors were told), while
  :meth:`SimArm.true_T_base_ee`, the pose the camera sees, is off by a fresh error after each
  move. The Magician's specified position repeatability is 0.2 mm; per ISO 9283 that is
  the mean plus three standard deviations of the distance from the mean position, which for
  an isotropic normal error of standard deviation ``s`` per axis is about ``3.62 s``, so
  ``s = 0.2 / 3.62 = 0.055`` mm (:data:`NOISE_SIGMA_MM`).
- On a rig with ``backlash`` (:mod:`armstrong.sim.faults`; the ``realistic`` profile has it)
  each of J1-J3 stops half its lost motion short of its target, on the side it came from: the
  error depends on the direction of the last move of each joint, so it differs from pose to pose
  and is the same for every photo at a pose. ISO 9283's repeatability approaches each pose from
  one direction, so the specified 0.2 mm does not include it. With ``r_repeatability`` the J4
  servo stops anywhere within that many degrees of its target (its dead band), fresh each move.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from armstrong.arm import CLEARANCE_MM, PATH_STEP_MM, Joints, Pose, Position, check_target, plan_path
from armstrong.errors import ArmstrongError, UnsafeTargetError
from armstrong.robots.magician import (
    HOME_POSITION,
    HOMING_JOINTS_DEG,
    SUCTION_CUP_TOOL,
    forward,
    inverse,
    inverse_unchecked,
    ptp_duration_s,
)
from armstrong.robots.magician_protocol import Alarm, describe_alarm
from armstrong.sim.arm_solids import magician_solids
from armstrong.sim.rig import Rig, Solid
from armstrong.transforms import make_transform, rot_z

__all__ = ["SimArm", "PTPParams", "HOME_POSITION", "REPEATABILITY_MM", "NOISE_SIGMA_MM", "MOTION_MODES"]

#: The Magician's specified position repeatability, mm.
REPEATABILITY_MM = 0.2
#: Standard deviation per axis of the stop error that gives that repeatability (ISO 9283), mm.
NOISE_SIGMA_MM = REPEATABILITY_MM / 3.62
#: How a PTP move is timed: straight line (the Magician's MOVL, what pydobot sends), joint
#: interpolated (MOVJ), or JUMP (up by the jump height, across, down).
MOTION_MODES = ("movl", "movj", "jump")


@dataclass
class PTPParams:
    """The Magician's PTP speed settings (what pydobot sets when it connects).

    Attributes
    ----------
    joint_velocity_deg_s, joint_acceleration_deg_s2 : list of 4 float
        Per joint, used by joint-interpolated moves.
    xyz_velocity_mm_s, xyz_acceleration_mm_s2 : float
        Along the path of straight-line moves.
    r_velocity_deg_s, r_acceleration_deg_s2 : float
        Of the end-effector's rotation in straight-line moves.
    velocity_ratio, acceleration_ratio : float
        Percentages applied to all of the above.
    jump_height_mm : float
        How high a JUMP move lifts.
    """

    joint_velocity_deg_s: list[float] = field(default_factory=lambda: [200.0] * 4)
    joint_acceleration_deg_s2: list[float] = field(default_factory=lambda: [200.0] * 4)
    xyz_velocity_mm_s: float = 200.0
    r_velocity_deg_s: float = 200.0
    xyz_acceleration_mm_s2: float = 200.0
    r_acceleration_deg_s2: float = 200.0
    velocity_ratio: float = 100.0
    acceleration_ratio: float = 100.0
    jump_height_mm: float = 10.0


@dataclass
class _Command:
    index: int
    position: tuple[float, float, float, float] | None = None  # target x, y, z, r; None: no move
    joints: tuple[float, float, float, float] | None = None
    mode: str = "movl"
    wait_s: float = 0.0
    action: Callable[[], None] | None = None
    pushed_s: float = 0.0
    start_s: float | None = None
    duration_s: float = 0.0
    start_joints: tuple[float, float, float, float] | None = None
    start_position: tuple[float, float, float, float] | None = None
    via: tuple[float, float, float, float] | None = None  # joints passed on the way (homing)
    via_fraction: float = 0.0  # the share of the duration before the via point
    alarm_at_start: int | None = None  # raised when the command starts
    alarm_at_end: int | None = None  # raised when it ends (a line stopped where it left the workspace)


class SimArm:
    """A simulated Dobot Magician with the suction cup and the kit's tag mount.

    Parameters
    ----------
    rig : armstrong.sim.rig.Rig
        The rig (table height, tag mount).
    rng : numpy.random.Generator
        Source of the stop errors; the arm draws from it only when a move finishes, so the
        same seed and the same moves give the same errors.
    realtime : bool
        Whether moves take their real duration (default: they finish at once).

    Examples
    --------
    >>> from armstrong.sim.rig import make_rig
    >>> arm = SimArm(make_rig(0), np.random.default_rng(0))
    >>> arm.move_to(220, 30, 20, 10)
    >>> arm.get_pose().position
    Position(x=220.0, y=30.0, z=20.0, r=10.0)
    >>> round(arm.elapsed_s, 3)   # simulated seconds the move took
    1.147
    """

    def __init__(self, rig: Rig, rng: np.random.Generator, *, realtime: bool = False) -> None:
        self.rig = rig
        self._realtime = bool(realtime)
        self.ptp = PTPParams()
        self._rng = rng
        self._lock = threading.RLock()
        self._position = HOME_POSITION
        self._joints = inverse(*HOME_POSITION)
        self._errors = rig.errors
        #: The direction J1-J3 last moved in (+1 or -1); the homing run ends moving up.
        self._approach = np.ones(3)
        self._servo_deg = 0.0
        self._error_mm = self._draw_error()
        self._clock_s = 0.0  # simulated time the last finished command ended at
        self._resumed_s = 0.0  # when the queue was last started
        self._t0 = time.monotonic()
        self._queue: deque[_Command] = deque()
        self._last_index = 0
        self._done_index = 0
        self._executing = True
        #: Alarm codes now set (:mod:`armstrong.robots.magician_protocol`); the arm keeps moving.
        self.alarms: set[int] = set()
        #: The end tools' state: the suction cup's pump and the gripper (True: on / closed).
        self.tools: dict[str, bool] = {"suction_cup": False, "gripper": False}
        #: Shortest time a move takes, s (the virtual Dobot's ``slow-move`` fault); 0: the PTP profile's.
        self.min_move_s = 0.0
        #: Whether the queue holds while an alarm is set (the ``alarm-halts-queue`` fault).
        self.halt_on_alarm = False
        #: The end-effector's offsets (forward, down, mm): SetEndEffectorParams' xBias, zBias.
        self.tool: tuple[float, float] = SUCTION_CUP_TOOL

    # -- clock and queue ---------------------------------------------------------------

    @property
    def realtime(self) -> bool:
        """Whether moves take their real duration; may be switched at any time."""
        return self._realtime

    @realtime.setter
    def realtime(self, value: bool) -> None:
        with self._lock:
            self._advance()
            now = self._now()
            self._realtime = bool(value)
            self._t0 = time.monotonic() - now  # the clock carries on from where it was
            self._clock_s = max(self._clock_s, now) if not self._realtime else self._clock_s

    @property
    def elapsed_s(self) -> float:
        """Simulated seconds since the arm was made (follows the wall clock when realtime)."""
        with self._lock:
            self._advance()
            return self._now()

    def _now(self) -> float:
        return time.monotonic() - self._t0 if self._realtime else self._clock_s

    def _draw_error(self) -> np.ndarray:
        return self._rng.normal(0.0, NOISE_SIGMA_MM, 3)

    def _stop(self, start: tuple[float, ...], end: tuple[float, ...]) -> None:
        """A move from joints ``start`` to ``end`` has finished: draw its stop errors."""
        self._error_mm = self._draw_error()
        step = np.subtract(end[:3], start[:3])
        moved = np.isfinite(step) & (np.abs(step) > 1e-9)
        self._approach = np.where(moved, np.sign(step), self._approach)
        band = self._errors.r_repeatability
        if band > 0:  # drawn only on rigs that have it: the ideal rig's noise stays as it was
            self._servo_deg = float(self._rng.uniform(-band, band))

    def _joint_error_deg(self) -> np.ndarray:
        """J1..J4's true angles minus the commanded ones: backlash against the approach, the servo's stop."""
        lag = -0.5 * self._errors.backlash * self._approach
        return np.array([*lag, self._servo_deg])

    def _duration_s(self, command: _Command) -> float:
        if command.position is None:
            return max(0.0, command.wait_s)
        return max(self.min_move_s, self._profile_s(command))

    def _joint_move_s(self, start: tuple[float, ...], end: tuple[float, ...]) -> float:
        p = self.ptp
        v_ratio, a_ratio = p.velocity_ratio / 100.0, p.acceleration_ratio / 100.0
        return max(
            ptp_duration_s(abs(b - a), v * v_ratio, acc * a_ratio)
            for a, b, v, acc in zip(start, end, p.joint_velocity_deg_s, p.joint_acceleration_deg_s2, strict=True)
        )

    def _profile_s(self, command: _Command) -> float:
        p = self.ptp
        v_ratio, a_ratio = p.velocity_ratio / 100.0, p.acceleration_ratio / 100.0
        if command.via is not None:
            first = self._joint_move_s(command.start_joints, command.via)
            total = first + self._joint_move_s(command.via, command.joints)
            command.via_fraction = first / total if total > 0 else 0.0
            return total
        if command.mode == "movj":
            return self._joint_move_s(command.start_joints, command.joints)
        x0, y0, z0, r0 = command.start_position
        x1, y1, z1, r1 = command.position
        path = math.dist((x0, y0, z0), (x1, y1, z1))
        if command.mode == "jump":
            path = math.dist((x0, y0), (x1, y1)) + abs(z1 - z0) + 2 * p.jump_height_mm
        return max(
            ptp_duration_s(path, p.xyz_velocity_mm_s * v_ratio, p.xyz_acceleration_mm_s2 * a_ratio),
            ptp_duration_s(abs(r1 - r0), p.r_velocity_deg_s * v_ratio, p.r_acceleration_deg_s2 * a_ratio),
        )

    def _advance(self) -> None:
        """Finish every queued command whose time has come (all of them unless realtime)."""
        now = self._now()
        while self._queue:
            command = self._queue[0]
            if command.start_s is None:
                if not self._executing or (self.halt_on_alarm and self.alarms and command.via is None):
                    return  # homing runs during an alarm, as pydobotlab documents the firmware doing
                if command.alarm_at_start is not None:
                    self.alarms.add(command.alarm_at_start)
                    command.alarm_at_start = None
                    if self.halt_on_alarm:
                        return
                # A command starts when the one before it ends, or when it arrives at an idle
                # (or just restarted) queue.
                command.start_s = max(self._clock_s, command.pushed_s, self._resumed_s)
                command.start_joints, command.start_position = self._joints, self._position
                command.duration_s = self._duration_s(command)
            end = command.start_s + command.duration_s
            if self._realtime and end > now:
                return
            self._queue.popleft()
            if command.position is not None:
                self._stop(self._joints, command.joints)
                self._position, self._joints = command.position, command.joints
            if command.action is not None:
                command.action()
            if command.alarm_at_end is not None:
                self.alarms.add(command.alarm_at_end)
            self._clock_s = end
            self._done_index = command.index

    def _push(self, command: _Command) -> int:
        self._last_index += 1
        command.index = self._last_index
        command.pushed_s = self._now()
        self._queue.append(command)
        self._advance()
        return command.index

    def queue_move(self, x: float, y: float, z: float, r: float, *, mode: str = "movl") -> int:
        """Queue a PTP move (after the safety check); returns its queued-command index.

        Raises
        ------
        UnsafeTargetError
            From :func:`armstrong.arm.check_target`; nothing is queued then.
        """
        if mode not in MOTION_MODES:
            raise ArmstrongError(f"unknown motion mode {mode!r}: use one of {', '.join(MOTION_MODES)}")
        check_target(x, y, z, r, table_z_mm=self.rig.table_z_mm, tool=self.tool)
        position = (float(x), float(y), float(z), float(r))
        with self._lock:
            alarm = None
            if mode == "movl":
                start = next((c.position for c in reversed(self._queue) if c.position is not None), self._position)
                position, alarm = self._line_stop(start, position)
            joints = inverse(*position, tool=self.tool)
            return self._push(_Command(0, position=position, joints=joints, mode=mode, alarm_at_end=alarm))

    def _line_stop(
        self, start: tuple[float, ...], target: tuple[float, float, float, float]
    ) -> tuple[tuple[float, float, float, float], int | None]:
        """Where a straight line from ``start`` stops (the target, or the last point inside), and its alarm."""
        a, b = np.asarray(start, dtype=float), np.asarray(target, dtype=float)
        steps = max(1, int(np.ceil(np.linalg.norm(b[:3] - a[:3]) / PATH_STEP_MM)))
        last = tuple(float(v) for v in a)
        table = min(self.rig.table_z_mm, a[2] - CLEARANCE_MM)  # a start on the table may rise from it
        for s in np.linspace(0.0, 1.0, steps + 1)[1:]:
            point = tuple(float(v) for v in a + (b - a) * s)
            try:
                check_target(*point, table_z_mm=table, tool=self.tool)
            except UnsafeTargetError:
                unsolvable = inverse_unchecked(*point, tool=self.tool) is None
                return last, int(Alarm.MOVE_INV_CALC if unsolvable else Alarm.MOVE_INV_LIMIT)
            last = point
        return target, None

    def pending(self) -> int:
        """How many queued commands have not finished (the one under way included)."""
        with self._lock:
            self._advance()
            return len(self._queue)

    def queue_action(
        self, action: Callable[[], None] | None = None, *, wait_s: float = 0.0, alarm_at_start: int | None = None
    ) -> int:
        """Queue a command that does not move the arm (settings, suction, a wait); returns its index.

        ``action`` runs when the command's turn comes, after ``wait_s`` simulated seconds;
        ``alarm_at_start`` is an alarm code set as it starts (a move that fails at once).
        """
        with self._lock:
            return self._push(_Command(0, wait_s=float(wait_s), action=action, alarm_at_start=alarm_at_start))

    def current_index(self) -> int:
        """Index of the last finished queued command (0 before any), as the Magician reports it."""
        with self._lock:
            self._advance()
            return self._done_index

    @property
    def last_index(self) -> int:
        """Index given to the most recently queued command."""
        return self._last_index

    @property
    def executing(self) -> bool:
        """Whether the queue runs (the Magician's ``SetQueuedCmdStartExec`` / ``StopExec``)."""
        return self._executing

    def start_queue(self) -> None:
        """Let queued commands run."""
        with self._lock:
            if not self._executing:
                self._resumed_s = self._now()
            self._executing = True
            self._advance()

    def stop_queue(self) -> None:
        """Hold queued commands that have not started (a move under way finishes)."""
        with self._lock:
            self._advance()
            self._executing = False

    def clear_queue(self) -> None:
        """Drop queued commands that have not started (the Magician's ``SetQueuedCmdClear``).

        The next command's index follows the last one kept, so the indices of what is queued
        stay contiguous after the finished one (the documents do not say how the firmware
        numbers after a clear; pydobotlab's simulator restarts at 0).
        """
        with self._lock:
            self._advance()
            running = [c for c in self._queue if c.start_s is not None]
            self._queue = deque(running)
            self._last_index = running[-1].index if running else self._done_index

    def force_stop(self) -> None:
        """Stop at once, a move under way where it is now (the Magician's ``SetQueuedCmdForceStopExec``).

        The stopped command counts as finished; the queue is held (``start_queue()`` resumes the rest).

        Examples
        --------
        >>> from armstrong.sim.rig import make_rig
        >>> arm = SimArm(make_rig(0), np.random.default_rng(0), realtime=True)
        >>> arm.min_move_s = 5.0
        >>> index = arm.queue_move(220, 60, 20, 0)
        >>> arm.force_stop()
        >>> arm.current_index() == index, arm.get_pose().position.y < 30
        (True, True)
        """
        with self._lock:
            self._advance()
            if self._queue and self._queue[0].start_s is not None:
                command = self._queue.popleft()
                if command.position is not None:
                    start = self._joints
                    self._position, self._joints = self._at(command)
                    self._stop(start, self._joints)
                self._done_index = command.index
                self._clock_s = self._now()
            self._executing = False

    def wait_for(self, index: int, timeout_s: float | None = None) -> None:
        """Return when the queued command ``index`` has finished.

        Raises
        ------
        ArmstrongError
            If the queue is stopped (it would never finish) or ``timeout_s`` passes.
        """
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while True:
            with self._lock:
                self._advance()
                if self._done_index >= index:
                    return
                if not self._executing:
                    raise ArmstrongError(
                        f"command {index} cannot finish: the arm's command queue is stopped "
                        "(start it again with start_queue(), or SetQueuedCmdStartExec over serial)"
                    )
                head = self._queue[0]
                if self.halt_on_alarm and self.alarms and head.start_s is None and head.via is None:
                    raise ArmstrongError(
                        f"command {index} cannot finish: the queue holds while an alarm is set ("
                        + "; ".join(describe_alarm(a) for a in sorted(self.alarms))
                        + ")"
                    )
                pending = self._queue[0]
                start = self._now() if pending.start_s is None else pending.start_s
                remaining = start + pending.duration_s - self._now()
            if deadline is not None and time.monotonic() > deadline:
                raise ArmstrongError(f"command {index} did not finish within {timeout_s} s")
            time.sleep(min(max(remaining, 0.001), 0.02))

    # -- the arm -----------------------------------------------------------------------

    def _current(self) -> tuple[tuple[float, float, float, float], tuple[float, float, float, float]]:
        """Reported (position, joints) now; between the ends of a move under way (realtime)."""
        self._advance()
        if self._queue and self._queue[0].start_s is not None and self._queue[0].position is not None:
            return self._at(self._queue[0])
        return self._position, self._joints

    def _at(self, command: _Command) -> tuple[tuple[float, float, float, float], tuple[float, float, float, float]]:
        """Where a move under way is now (position, joints)."""
        s = (self._now() - command.start_s) / command.duration_s if command.duration_s > 0 else 1.0
        s = min(max(s, 0.0), 1.0)
        start, end = command.start_joints, command.joints
        if command.via is not None:  # homing: to the limit switches, then on
            f = command.via_fraction
            start, end, s = (start, command.via, s / f) if f > 0 and s < f else (command.via, end, (s - f) / (1 - f))
            s = min(max(s, 0.0), 1.0)
        blend = s * s * (3.0 - 2.0 * s)  # smooth start and stop
        if command.mode == "movl" and command.via is None:
            a, b = command.start_position, command.position
            position = tuple(p + blend * (q - p) for p, q in zip(a, b, strict=True))
            joints = inverse_unchecked(*position, tool=self.tool)
            if joints is not None:
                return position, joints
        joints = tuple(a + blend * (b - a) for a, b in zip(start, end, strict=True))
        return forward(*joints, tool=self.tool), joints

    def get_pose(self) -> Pose:
        """The pose the arm's encoders report: the commanded target once a move is done.

        Returns
        -------
        armstrong.arm.Pose
            ``position`` x, y, z (mm), r (deg) in the base frame and ``joints`` (deg).
        """
        with self._lock:
            position, joints = self._current()
        return Pose(Position(*(float(v) for v in position)), Joints(*(float(v) for v in joints)))

    @property
    def joints_deg(self) -> Joints:
        """Joint angles now (deg)."""
        return self.get_pose().joints

    def move_to(self, x: float, y: float, z: float, r: float, wait: bool = True) -> None:
        """Move the end-effector to ``(x, y, z)`` mm with rotation ``r`` deg (straight where it can).

        The target is checked first (:func:`armstrong.arm.check_target`); on refusal nothing
        changes. With ``wait`` the call returns when the move is done (at once unless
        realtime).

        Raises
        ------
        UnsafeTargetError
            The target is not a number, NaN, below the table or out of reach.
        """
        try:  # a straight line where it stays in the workspace, as armstrong.dobot does
            mode = plan_path(
                tuple(self.get_pose().position), (x, y, z, r), table_z_mm=self.rig.table_z_mm, tool=self.tool
            )
        except UnsafeTargetError:
            mode = "movj"  # queue_move's own check names what is wrong with the target
        index = self.queue_move(x, y, z, r, mode=mode)
        if wait:
            self.wait_for(index)

    def home(self, wait: bool = True) -> None:
        """Go to the kit's home, :data:`HOME_POSITION` (clear of the objects, the tag in view)."""
        self.move_to(*HOME_POSITION, wait=wait)

    def queue_homing(self, x: float, y: float, z: float, r: float) -> int:
        """Queue the homing procedure (SetHOMECmd): to the limit-switch pose, then to ``(x, y, z, r)``.

        One queued command (one index, as on the Magician), joint-interpolated through the
        limit-switch pose, the joints :data:`armstrong.robots.magician.HOMING_JOINTS_DEG`
        (reported (259.1, 0, -8.5)).

        Examples
        --------
        >>> from armstrong.sim.rig import make_rig
        >>> arm = SimArm(make_rig(0), np.random.default_rng(0))
        >>> index = arm.queue_homing(*HOME_POSITION)
        >>> arm.current_index() == index, arm.get_pose().position == HOME_POSITION
        (True, True)
        """
        check_target(*forward(*HOMING_JOINTS_DEG, tool=self.tool), table_z_mm=self.rig.table_z_mm, tool=self.tool)
        check_target(x, y, z, r, table_z_mm=self.rig.table_z_mm, tool=self.tool)
        position = (float(x), float(y), float(z), float(r))
        command = _Command(0, position=position, joints=inverse(*position, tool=self.tool), mode="movj")
        command.via = tuple(float(j) for j in HOMING_JOINTS_DEG)
        with self._lock:
            return self._push(command)

    def true_T_base_ee(self) -> np.ndarray:
        """The end-effector's actual pose in the base frame, with the stop error (4x4, mm).

        Examples
        --------
        >>> from armstrong.sim.rig import make_rig
        >>> arm = SimArm(make_rig(0), np.random.default_rng(0))
        >>> T = arm.true_T_base_ee()
        >>> bool(np.linalg.norm(T[:3, 3] - arm.get_pose().position[:3]) < 0.5)
        True
        """
        with self._lock:
            (x, y, z, r), joints = self._current()
            error = self._error_mm.copy()
            joint_error = self._joint_error_deg()
        if np.any(joint_error) and np.all(np.isfinite(joints)):
            true = forward(*np.add(joints, joint_error), tool=self.tool)
            dx, dy, dz, dr = np.subtract(true, forward(*joints, tool=self.tool))
            error += (dx, dy, dz)
            r += dr
        return make_transform(rot_z(r, deg=True), np.array([x, y, z]) + error)

    def solids(self) -> list[Solid]:
        """The arm as simple solids for the camera, in its actual pose (see :mod:`armstrong.sim.arm_solids`)."""
        with self._lock:
            _, joints = self._current()
        return magician_solids(joints, self.true_T_base_ee(), self.rig)
