"""The LEAP hand on dynamixel-sdk: a :class:`~typetele.devices.robot.HandDriver` with its own bus thread.

Settings from LEAP_Hand_API: Protocol 2.0 at 4 Mbaud, motor IDs 0-15, operating mode 5
(current-based position control), position gains P 600 / I 0 / D 200 (P 450, D 150 on
the side joints), goal current 350 mA on the Lite hand and 550 mA on the full one. Goal
positions go out by one SYNC_WRITE at 116 and present current, velocity and position
come back by one SYNC_READ of 10 bytes at 126. Angles cross the calibration table
(:mod:`~typetele.devices.leap.joint_map`) at this boundary only: the hand reads pi rad
per motor when flat, the project's model reads 0.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.devices.errors import DeviceError
from typetele.devices.leap.bus import DynamixelBus
from typetele.devices.leap.control_table import (
    ALERT_BIT,
    CURRENT_BASED_POSITION,
    PRESENT_BLOCK_ADDRESS,
    PRESENT_BLOCK_SIZE,
    RAD_S_PER_VELOCITY_UNIT,
    TICKS_PER_TURN,
    hardware_error_names,
    packet_error_name,
    rad_to_ticks,
    ticks_to_rad,
    to_signed,
)
from typetele.devices.leap.joint_map import JointMap, load_joint_map

FloatArray = npt.NDArray[np.float64]
log = logging.getLogger(__name__)

#: Goal current per hand variant, mA (LEAP_Hand_API: 350 for the Lite, 550 for the full hand).
CURRENT_LIMIT_MA = {"lite": 350, "full": 550}


@dataclass(frozen=True)
class LeapGains:
    """Position-loop gains in register units; ``*_side`` for the MCP side (abduction) joints."""

    p: int = 600
    i: int = 0
    d: int = 200
    p_side: int = 450
    d_side: int = 150


@dataclass(frozen=True)
class HandState:
    """One read of the hand, model order: ``q`` (n,) rad, ``qd`` (n,) rad/s, ``effort`` (n,) N m, ``stamp`` s."""

    q: FloatArray
    qd: FloatArray
    effort: FloatArray
    stamp: float


class LeapHandDriver:
    """A LEAP hand behind :class:`~typetele.devices.robot.HandDriver`.

    ``start()`` opens the port, checks that every motor answers and none has a latched
    hardware error, configures the motors (torque off, operating mode, goal current,
    gains, torque on), takes the present posture as the first target and starts the
    bus thread; ``stop()`` ends it and (by default) turns torque off. The thread writes
    the latest target and reads all motors once per cycle at ``rate_hz``. Faults (a
    motor's alert bit, silent motors, a dead port) are collected in :meth:`status`; a
    bus thread that died makes every call raise :class:`DeviceError` with the reason.

    Args:
        port: serial device of the hand (``/dev/serial/by-id/...``) or an emulator's pty.
        joint_map: calibration table: built-in name, path, or a :class:`JointMap`.
        variant: ``"lite"`` or ``"full"`` (sets the default current limit).
        current_limit_ma: goal current, mA (register units of 1 mA, as LEAP_Hand_API writes it).
        gains: position-loop gains.
        limits: (n, 2) model joint limits, rad (default: the hand model's); targets are clipped.
        rate_hz: bus cycles per second.
        baudrate: bit/s.
        current_unit_ma: mA per Present Current unit.
        torque_constant: N m per A, to report efforts (nominal; set it from the motors' datasheet).
        max_silent_cycles: consecutive cycles a motor may stay silent before it is reported lost.
        reboot_on_error: REBOOT motors with a latched hardware error at start instead of refusing.
        torque_off_on_stop: turn torque off in ``stop()`` (the hand goes limp rather than holding).
    """

    def __init__(
        self,
        port: str,
        *,
        joint_map: str | Path | JointMap = "leap_right",
        variant: str = "lite",
        current_limit_ma: int | None = None,
        gains: LeapGains | None = None,
        limits: FloatArray | None = None,
        rate_hz: float = 100.0,
        baudrate: int = 4_000_000,
        current_unit_ma: float = 1.0,
        torque_constant: float = 0.5,
        max_silent_cycles: int = 10,
        reboot_on_error: bool = False,
        torque_off_on_stop: bool = True,
    ) -> None:
        if variant not in CURRENT_LIMIT_MA:
            from typetele.errors import UnknownNameError

            raise UnknownNameError("LEAP hand variant", variant, CURRENT_LIMIT_MA)
        self.port = port
        self.map = joint_map if isinstance(joint_map, JointMap) else load_joint_map(joint_map)
        self.variant = variant
        self.current_limit_ma = int(current_limit_ma if current_limit_ma is not None else CURRENT_LIMIT_MA[variant])
        if not 0 < self.current_limit_ma <= 2000:
            raise DeviceError(f"LEAP current limit must be in (0, 2000] mA, got {self.current_limit_ma}")
        self.gains = gains or LeapGains()
        if limits is None:
            from typetele.robots.hands import load_hand

            limits = load_hand(self.map.hand).joint_limits
        self.limits = np.asarray(limits, dtype=np.float64).reshape(len(self.map.joint_names), 2)
        self.rate_hz = rate_hz
        self.baudrate = baudrate
        self.current_unit_ma = current_unit_ma
        self.torque_constant = torque_constant
        self.max_silent_cycles = max_silent_cycles
        self.reboot_on_error = reboot_on_error
        self.torque_off_on_stop = torque_off_on_stop
        self.ids = list(self.map.motor_ids)
        self.side_ids = {self.map.motor_ids[k] for k, n in enumerate(self.map.joint_names) if n.endswith("_rot")}

        self.bus: DynamixelBus | None = None
        self._lock = threading.Lock()
        self._target: FloatArray | None = None
        self._target_dirty = False
        self._state: HandState | None = None
        self._silent = dict.fromkeys(self.ids, 0)
        self._faults: dict[int, str] = {}
        self._alerts: set[int] = set()
        self._errors: deque[str] = deque(maxlen=50)
        self._cycle_stamps: deque[float] = deque(maxlen=200)
        self._loop: Any = None
        self._dead: BaseException | None = None
        self.cycles = 0

    # ------------------------------------------------------------ HandDriver
    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.map.joint_names

    def command(self, q: FloatArray) -> None:
        """Set PD targets, (n,) rad in model order, clipped to the joint limits."""
        self._check_alive()
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (len(self.ids),) or not np.all(np.isfinite(q)):
            raise DeviceError(f"LEAP hand command must be finite ({len(self.ids)},) rad, got shape {q.shape}")
        with self._lock:
            self._target = np.clip(q, self.limits[:, 0], self.limits[:, 1])
            self._target_dirty = True

    def read_joints(self) -> FloatArray:
        return self.state().q.copy()

    def read_effort(self) -> FloatArray:
        """Motor current times :attr:`torque_constant`, (n,) N m (model sign convention)."""
        return self.state().effort.copy()

    def state(self) -> HandState:
        """The latest read of the hand."""
        self._check_alive()
        with self._lock:
            state = self._state
        if state is None:
            raise DeviceError(f"LEAP hand on {self.port}: not started (call start())")
        return state

    # ------------------------------------------------------------ lifetime
    def start(self, *, thread: bool = True) -> LeapHandDriver:
        """Open, check, configure; then run the bus thread (``thread=False``: call :meth:`step` yourself)."""
        bus = DynamixelBus(self.port, self.baudrate).open()
        self.bus = bus
        try:
            self._check_motors(bus)
            self._configure(bus)
            deadline = time.monotonic() + bus.patience
            self.step()
            while self._state is None and time.monotonic() < deadline:  # a lost reply must not fail the start
                self.step()
            with self._lock:
                if self._state is None:
                    raise DeviceError(f"LEAP hand on {self.port}: the first read got no answer")
                self._target = np.clip(self._state.q, self.limits[:, 0], self.limits[:, 1])
                self._target_dirty = False
        except BaseException:
            bus.close()
            self.bus = None
            raise
        if thread:
            from typetele.control.loop import FixedRateLoop

            self._loop = FixedRateLoop(lambda now: self.step(), self.rate_hz, name=f"leap-bus {self.port}")
            self._loop.start()
        return self

    def stop(self, timeout: float = 2.0) -> None:
        """End the bus thread, turn torque off (unless told not to) and close the port. Safe to call twice."""
        if self._loop is not None:
            try:
                self._loop.stop(timeout)
            finally:
                self._loop = None
        if self.bus is not None:
            try:
                if self.torque_off_on_stop and self._dead is None:
                    # one checked write per motor: the port closes next, and a sync write is not answered
                    failed = [i for i in self.ids if not self.bus.write(i, "torque_enable", 0)[0]]
                    if failed:
                        log.warning("LEAP hand on %s: torque off got no answer from motor(s) %s", self.port,
                                    ", ".join(map(str, failed)))
            except Exception as exc:
                log.warning("LEAP hand on %s: torque off failed: %s", self.port, exc)
            finally:
                self.bus.close()
                self.bus = None

    def __enter__(self) -> LeapHandDriver:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ------------------------------------------------------------ one bus cycle
    def step(self) -> None:
        """One cycle: SYNC_WRITE the new target (if any), then SYNC_READ current, velocity and position."""
        bus = self.bus
        if bus is None:
            raise DeviceError(f"LEAP hand on {self.port}: not started")
        try:
            self._write_target(bus)
            result = bus.sync_read(PRESENT_BLOCK_ADDRESS, PRESENT_BLOCK_SIZE, self.ids)
            now = time.monotonic()
            self._absorb(bus, result, now)
        except Exception as exc:
            self._dead = exc
            raise DeviceError(f"LEAP hand on {self.port}: the serial port failed: {exc}") from exc
        self.cycles += 1
        self._cycle_stamps.append(now)

    def _write_target(self, bus: DynamixelBus) -> None:
        with self._lock:
            if not self._target_dirty or self._target is None:
                return
            motor = self.map.to_motor(self._target)
            self._target_dirty = False
        ticks = np.clip(rad_to_ticks(motor), 0, TICKS_PER_TURN - 1)
        bus.sync_write("goal_position", {dxl_id: int(t) for dxl_id, t in zip(self.ids, ticks, strict=True)})

    def _absorb(self, bus: DynamixelBus, result: Any, now: float) -> None:
        with self._lock:
            previous = self._state
        n = len(self.ids)
        pos = np.full(n, np.nan) if previous is None else self.map.to_motor(previous.q)
        vel = np.zeros(n) if previous is None else previous.qd * self.map.sign
        cur = np.zeros(n) if previous is None else previous.effort * self.map.sign
        for k, dxl_id in enumerate(self.ids):
            data = result.data.get(dxl_id)
            if data is None:
                self._silent[dxl_id] += 1
                if self._silent[dxl_id] == self.max_silent_cycles:
                    self._fault(dxl_id, f"motor {dxl_id} stopped answering ({self.max_silent_cycles} cycles)")
                continue
            if self._silent[dxl_id] >= self.max_silent_cycles:
                self._clear_fault(dxl_id, "answers again")
            self._silent[dxl_id] = 0
            current = to_signed(int.from_bytes(data[0:2], "little"), 2)
            velocity = to_signed(int.from_bytes(data[2:6], "little"), 4)
            position = to_signed(int.from_bytes(data[6:10], "little"), 4)
            pos[k] = ticks_to_rad(position)
            vel[k] = velocity * RAD_S_PER_VELOCITY_UNIT
            cur[k] = current * self.current_unit_ma * 1e-3 * self.torque_constant
            error = result.errors.get(dxl_id, 0)
            if error & ALERT_BIT and dxl_id not in self._alerts:
                self._alerts.add(dxl_id)
                bits, _ = bus.read(dxl_id, "hardware_error_status")
                names = hardware_error_names(bits or 0) or ["unknown"]
                self._fault(dxl_id, f"motor {dxl_id} hardware error: {', '.join(names)}")
            elif not error & ALERT_BIT and dxl_id in self._alerts:
                self._alerts.discard(dxl_id)
                self._clear_fault(dxl_id, "hardware error cleared")
            name = packet_error_name(error)
            if name is not None:
                self._errors.append(f"motor {dxl_id}: status error {name}")
        if result.corrupt:
            self._errors.append(f"{result.corrupt} corrupted status packet(s)")
        if np.any(np.isnan(pos)):
            return  # never read every motor yet
        state = HandState(q=self.map.to_model(pos), qd=self.map.rate_to_model(vel),
                          effort=self.map.rate_to_model(cur), stamp=now)
        with self._lock:
            self._state = state

    def _fault(self, dxl_id: int, message: str) -> None:
        self._faults[dxl_id] = message
        self._errors.append(message)
        log.error("LEAP hand on %s: %s", self.port, message)

    def _clear_fault(self, dxl_id: int, why: str) -> None:
        if self._faults.pop(dxl_id, None) is not None:
            log.warning("LEAP hand on %s: motor %d %s", self.port, dxl_id, why)

    def _check_alive(self) -> None:
        loop = self._loop
        error = self._dead or (loop.error if loop is not None else None)
        if error is not None:
            raise DeviceError(f"LEAP hand on {self.port}: bus thread stopped: {error}") from error

    # ------------------------------------------------------------ start-up
    def _check_motors(self, bus: DynamixelBus) -> None:
        found = bus.scan(self.ids)
        missing = [i for i, (model, _) in found.items() if model is None]
        if missing:
            raise DeviceError(
                f"LEAP hand on {self.port}: motor(s) {', '.join(map(str, missing))} did not answer "
                f"({len(self.ids) - len(missing)} of {len(self.ids)} found at {self.baudrate} bit/s); "
                "check power, cables and IDs, or run `typetele hw doctor --leap PORT`")
        in_error = [i for i, (_, error) in found.items() if error & ALERT_BIT]
        if in_error and self.reboot_on_error:
            for dxl_id in in_error:
                bus.reboot(dxl_id)
            time.sleep(0.1)
            in_error = [i for i in in_error if (bus.ping(i)[1] & ALERT_BIT)]
        if in_error:
            described = []
            for dxl_id in in_error:
                bits, _ = bus.read(dxl_id, "hardware_error_status")
                described.append(f"{dxl_id} ({', '.join(hardware_error_names(bits or 0)) or 'unknown'})")
            raise DeviceError(
                f"LEAP hand on {self.port}: motor(s) {'; '.join(described)} report a hardware error; "
                "remove the cause, then reboot them: `typetele hw doctor --leap PORT --reboot`")

    def _configure(self, bus: DynamixelBus) -> None:
        """Torque off, operating mode, goal current, gains, goal = present position, torque on (each write checked)."""
        g = self.gains
        plan: list[tuple[str, Any]] = [
            ("torque_enable", 0),
            ("operating_mode", CURRENT_BASED_POSITION),
            ("goal_current", self.current_limit_ma),
            ("position_p_gain", lambda i: g.p_side if i in self.side_ids else g.p),
            ("position_i_gain", g.i),
            ("position_d_gain", lambda i: g.d_side if i in self.side_ids else g.d),
        ]
        deadline = time.monotonic() + bus.patience
        present = bus.sync_read(PRESENT_BLOCK_ADDRESS, PRESENT_BLOCK_SIZE, self.ids)
        while present.missing and time.monotonic() < deadline:
            present = bus.sync_read(PRESENT_BLOCK_ADDRESS, PRESENT_BLOCK_SIZE, self.ids)
        if present.missing:
            raise DeviceError(f"LEAP hand on {self.port}: no present position from motor(s) "
                              f"{', '.join(map(str, present.missing))}")
        here = {i: to_signed(int.from_bytes(present.data[i][6:10], "little"), 4) for i in self.ids}
        # the goal starts where each motor is, so that torque on does not make the hand jump
        plan += [("goal_position", lambda i: min(max(here[i], 0), TICKS_PER_TURN - 1)), ("torque_enable", 1)]
        for name, value in plan:
            for dxl_id in self.ids:
                v = value(dxl_id) if callable(value) else value
                answered, error = bus.write(dxl_id, name, v)
                if not answered or (error & ~ALERT_BIT):
                    why = packet_error_name(error) if answered else "no answer"
                    raise DeviceError(f"LEAP hand on {self.port}: motor {dxl_id}: writing {name} = {v} failed ({why})")

    # ------------------------------------------------------------ health
    def read_hz(self) -> float:
        """Measured bus cycles per second over the last (up to) 200 cycles."""
        stamps = list(self._cycle_stamps)
        if len(stamps) < 2 or stamps[-1] <= stamps[0]:
            return 0.0
        return (len(stamps) - 1) / (stamps[-1] - stamps[0])

    def status(self) -> dict[str, Any]:
        """``{"ok", "read_hz", "faults": {id: message}, "errors": [recent messages], "cycles"}``."""
        dead = self._dead or (self._loop.error if self._loop is not None else None)
        errors = list(self._errors)
        if dead is not None:
            errors.append(f"bus thread stopped: {dead}")
        return {"ok": dead is None and not self._faults, "read_hz": round(self.read_hz(), 1),
                "faults": dict(self._faults), "errors": errors, "cycles": self.cycles}
