"""An emulated LEAP hand: 16 Dynamixel X-series motors on a Protocol 2.0 bus behind a pseudo-terminal.

Run one to test a set-up without a hand (``typetele hw emulate leap --port-file F``);
the test suite drives the real :class:`~typetele.devices.leap.driver.LeapHandDriver`
and the unmodified dynamixel-sdk against it. Each motor has a 256-byte control table
(EEPROM items refuse writes while torque is on, read-only items refuse all writes),
answers PING, READ, WRITE, SYNC_READ, SYNC_WRITE and REBOOT with status packets and
error bytes, and moves its present position towards the goal (first order, 30 ms)
while torque is on. Faults to inject: motors missing from the bus, a latched hardware
error (alert bit in every status packet, torque off until REBOOT), and corrupted replies.
"""

from __future__ import annotations

import contextlib
import math
import os
import select
import termios
import threading
import time
import tty
from collections.abc import Callable, Iterable

from typetele.devices.leap import protocol2 as p2
from typetele.devices.leap.control_table import (
    ALERT_BIT,
    BAUD_RATES,
    RAD_S_PER_VELOCITY_UNIT,
    REGISTERS,
    RETURN_DELAY_UNIT_S,
    TABLE_SIZE,
    TICKS_PER_TURN,
    to_signed,
    to_unsigned,
)

ERR_RESULT_FAIL, ERR_INSTRUCTION, ERR_CRC, ERR_DATA_RANGE, ERR_DATA_LENGTH, ERR_DATA_LIMIT, ERR_ACCESS = range(1, 8)

#: Model number an emulated motor answers a PING with (XC330-M288-T).
DEFAULT_MODEL = 1240
DEFAULT_FIRMWARE = 52


class EmulatedMotor:
    """One motor's control table and a first-order model of its position loop.

    Args:
        dxl_id: bus ID.
        baud_value: Baud Rate register value (6 = 4 Mbaud).
        return_delay: Return Delay Time register value (2 us units; the factory value is 250).
        position: initial present position, ticks (2048 = the LEAP hand's flat pose).
        time_constant: position-loop time constant, s.
    """

    def __init__(self, dxl_id: int, *, baud_value: int = 6, return_delay: int = 0, position: int = 2048,
                 time_constant: float = 0.03, model: int = DEFAULT_MODEL) -> None:
        self.table = bytearray(TABLE_SIZE)
        self.time_constant = time_constant
        self._position = float(position)
        self._velocity = 0.0
        self._last_update: float | None = None
        defaults = {
            "model_number": model, "firmware_version": DEFAULT_FIRMWARE, "id": dxl_id, "baud_rate": baud_value,
            "return_delay_time": return_delay, "operating_mode": 3, "protocol_type": 2, "temperature_limit": 70,
            "max_voltage_limit": 70, "min_voltage_limit": 35, "pwm_limit": 885, "current_limit": 1750,
            "velocity_limit": 445, "max_position_limit": TICKS_PER_TURN - 1, "min_position_limit": 0,
            "shutdown": 0x34, "status_return_level": 2, "velocity_i_gain": 1600, "velocity_p_gain": 180,
            "position_p_gain": 800, "goal_current": 1750, "goal_position": position, "present_position": position,
            "present_input_voltage": 50, "present_temperature": 30,
        }
        for name, value in defaults.items():
            self.set(name, value)

    # ------------------------------------------------------------ register access
    def get(self, name: str) -> int:
        reg = REGISTERS[name]
        value = int.from_bytes(self.table[reg.address: reg.address + reg.size], "little")
        return to_signed(value, reg.size) if reg.signed else value

    def set(self, name: str, value: int) -> None:
        reg = REGISTERS[name]
        self.table[reg.address: reg.address + reg.size] = to_unsigned(int(value), reg.size).to_bytes(reg.size, "little")

    @property
    def id(self) -> int:
        return self.get("id")

    @property
    def torque_on(self) -> bool:
        return self.get("torque_enable") == 1

    @property
    def hardware_error(self) -> int:
        return self.get("hardware_error_status")

    def latch_hardware_error(self, bits: int) -> None:
        """Latch Hardware Error Status ``bits``: torque goes off until a REBOOT, as on the motor."""
        self.set("hardware_error_status", bits)
        if bits:
            self.set("torque_enable", 0)

    def place(self, position: int) -> None:
        """Put the motor at ``position`` ticks at rest, as if the hand had been posed before power-up."""
        self._position = float(position)
        self._velocity = 0.0
        self.set("present_position", position)
        self.set("goal_position", position)

    def reboot(self) -> None:
        """What REBOOT does: clear the latched error, torque off, goal = present position."""
        self.set("hardware_error_status", 0)
        self.set("torque_enable", 0)
        self.set("goal_position", round(self._position))
        self._velocity = 0.0

    # ------------------------------------------------------------ dynamics
    def update(self, now: float) -> None:
        """Advance the position loop to ``now`` (s) and refresh the present-value registers."""
        if self._last_update is None:
            self._last_update = now
        dt = max(0.0, now - self._last_update)
        self._last_update = now
        if self.torque_on and dt > 0:
            goal = min(max(self.get("goal_position"), self.get("min_position_limit")),
                       self.get("max_position_limit"))
            alpha = 1.0 - math.exp(-dt / self.time_constant)
            step = (goal - self._position) * alpha
            self._position += step
            self._velocity = step / dt
            error = goal - self._position
            cap = abs(self.get("goal_current"))
            current = max(-cap, min(cap, 0.5 * error))
        else:
            self._velocity = 0.0
            current = 0.0
        self.set("present_position", round(self._position))
        rpm_units = self._velocity * (2.0 * math.pi / TICKS_PER_TURN) / RAD_S_PER_VELOCITY_UNIT
        self.set("present_velocity", round(rpm_units))
        self.set("present_current", round(current))
        self.set("moving", int(abs(self._velocity) > 1.0))
        self.set("realtime_tick", int(now * 1000) % 32768)

    # ------------------------------------------------------------ instructions
    def status_error(self, number: int = 0) -> int:
        return number | (ALERT_BIT if self.hardware_error else 0)

    def read(self, address: int, length: int) -> tuple[int, bytes]:
        if length < 1 or address + length > TABLE_SIZE:
            return self.status_error(ERR_ACCESS), b""
        return self.status_error(), bytes(self.table[address: address + length])

    def write(self, address: int, data: bytes) -> int:
        """Write ``data`` at ``address``; returns the status error byte (nothing changes on an error)."""
        end = address + len(data)
        if not data or end > TABLE_SIZE:
            return self.status_error(ERR_ACCESS)
        touched = [r for r in REGISTERS.values() if r.address < end and address < r.address + r.size]
        if any(not r.writable for r in touched):
            return self.status_error(ERR_ACCESS)
        if self.torque_on and any(r.eeprom for r in touched):
            return self.status_error(ERR_ACCESS)
        torque = REGISTERS["torque_enable"]
        if torque.address in range(address, end) and data[torque.address - address] not in (0, 1):
            return self.status_error(ERR_DATA_RANGE)
        if self.hardware_error and torque.address in range(address, end) and data[torque.address - address] == 1:
            return self.status_error(ERR_RESULT_FAIL)
        goal = REGISTERS["goal_position"]
        if address <= goal.address and goal.address + goal.size <= end:
            value = to_signed(int.from_bytes(data[goal.address - address: goal.address - address + 4], "little"), 4)
            if not self.get("min_position_limit") <= value <= self.get("max_position_limit"):
                return self.status_error(ERR_DATA_LIMIT)
        was_on = self.torque_on
        self.table[address:end] = data
        if not was_on and self.torque_on:  # torque on: hold where it is
            self._position = float(self.get("present_position"))
        return self.status_error()


class EmulatedBus:
    """Protocol 2.0 devices on one bus: decodes instruction packets and returns the status bytes to send.

    Args:
        motors: the motors on the bus.
        clock: monotonic time, s (drives the motors' dynamics).
    """

    def __init__(self, motors: Iterable[EmulatedMotor], *, clock: Callable[[], float] = time.monotonic) -> None:
        self.motors = {m.id: m for m in motors}
        self.clock = clock
        self.reader = p2.PacketReader()
        self.lock = threading.Lock()
        self.corrupt_replies = 0
        self.packets_handled = 0
        self.crc_errors = 0

    def handle_bytes(self, data: bytes) -> bytes:
        """Feed received bytes; return the reply bytes (possibly empty)."""
        with self.lock:
            self.reader.feed(data)
            out = bytearray()
            for packet, crc_ok in self.reader.packets():
                self.packets_handled += 1
                out += self._handle(packet, crc_ok)
            return bytes(out)

    def return_delay_s(self) -> float:
        """The largest Return Delay Time of the motors on the bus, s."""
        return max((m.get("return_delay_time") for m in self.motors.values()), default=0) * RETURN_DELAY_UNIT_S

    # ------------------------------------------------------------
    def _reply(self, dxl_id: int, error: int, params: bytes = b"") -> bytes:
        packet = bytearray(p2.build_status(dxl_id, error, params))
        if self.corrupt_replies > 0:
            self.corrupt_replies -= 1
            packet[-1] ^= 0xFF
        return bytes(packet)

    def _targets(self, dxl_id: int) -> list[EmulatedMotor]:
        if dxl_id == p2.BROADCAST_ID:
            return list(self.motors.values())
        motor = self.motors.get(dxl_id)
        return [motor] if motor is not None else []

    def _handle(self, packet: p2.Packet, crc_ok: bool) -> bytes:
        now = self.clock()
        for motor in self.motors.values():
            motor.update(now)
        broadcast = packet.id == p2.BROADCAST_ID
        if not crc_ok:
            self.crc_errors += 1
            motor = self.motors.get(packet.id)
            return b"" if motor is None else self._reply(motor.id, motor.status_error(ERR_CRC))
        inst, params = packet.instruction, packet.params
        if inst == p2.PING:
            return b"".join(self._reply(m.id, m.status_error(), m.get("model_number").to_bytes(2, "little")
                                        + bytes([m.get("firmware_version")])) for m in self._targets(packet.id))
        if inst in (p2.SYNC_READ, p2.SYNC_WRITE):
            return self._sync(inst, params) if broadcast else b""
        if broadcast:
            for motor in self.motors.values():  # broadcast WRITE/REBOOT: act, do not answer
                self._single(motor, inst, params)
            return b""
        motor = self.motors.get(packet.id)
        if motor is None:
            return b""
        error, data = self._single(motor, inst, params)
        return self._reply(motor.id, error, data)

    def _single(self, motor: EmulatedMotor, inst: int, params: bytes) -> tuple[int, bytes]:
        if inst == p2.READ:
            if len(params) != 4:
                return motor.status_error(ERR_DATA_LENGTH), b""
            return motor.read(int.from_bytes(params[:2], "little"), int.from_bytes(params[2:4], "little"))
        if inst == p2.WRITE:
            if len(params) < 3:
                return motor.status_error(ERR_DATA_LENGTH), b""
            return motor.write(int.from_bytes(params[:2], "little"), params[2:]), b""
        if inst == p2.REBOOT:
            motor.reboot()
            return motor.status_error(), b""
        return motor.status_error(ERR_INSTRUCTION), b""

    def _sync(self, inst: int, params: bytes) -> bytes:
        if len(params) < 4:
            return b""
        address = int.from_bytes(params[:2], "little")
        length = int.from_bytes(params[2:4], "little")
        rest = params[4:]
        if inst == p2.SYNC_READ:
            out = bytearray()
            for dxl_id in rest:  # each listed motor answers in turn
                motor = self.motors.get(dxl_id)
                if motor is not None:
                    error, data = motor.read(address, length)
                    out += self._reply(motor.id, error, data)
            return bytes(out)
        stride = 1 + length
        for i in range(0, len(rest) - stride + 1, stride):
            motor = self.motors.get(rest[i])
            if motor is not None:
                motor.write(address, rest[i + 1: i + stride])
        return b""


class EmulatedLeapHand:
    """A LEAP hand's bus served on a pseudo-terminal by a thread; open :attr:`port` with any serial library.

    Args:
        ids: motor IDs on the bus (a LEAP hand: 0-15).
        missing: IDs that do not answer (a motor unplugged).
        hardware_errors: ID -> Hardware Error Status bits latched from the start (e.g. ``{5: 0x20}`` overload).
        baud_value: Baud Rate register of every motor (6 = 4 Mbaud). When the terminal's speed can be
            read and does not match, the motors ignore the traffic, like a real bus at the wrong speed.
        return_delay: Return Delay Time register of every motor (2 us units); replies wait that long.
        time_constant: motors' position-loop time constant, s.

    Use as a context manager, or :meth:`start` / :meth:`stop`.
    """

    def __init__(self, ids: Iterable[int] = range(16), *, missing: Iterable[int] = (),
                 hardware_errors: dict[int, int] | None = None, baud_value: int = 6, return_delay: int = 0,
                 time_constant: float = 0.03) -> None:
        missing = set(missing)
        self.motors = [EmulatedMotor(i, baud_value=baud_value, return_delay=return_delay,
                                     time_constant=time_constant) for i in ids if i not in missing]
        self.bus = EmulatedBus(self.motors)
        for dxl_id, bits in (hardware_errors or {}).items():
            self.motor(dxl_id).latch_hardware_error(bits)
        self.baudrate = BAUD_RATES.get(baud_value)
        self._master: int | None = None
        self._slave: int | None = None
        self.port: str | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None

    def motor(self, dxl_id: int) -> EmulatedMotor:
        """The motor with ``dxl_id`` (KeyError when it is not on the bus)."""
        return self.bus.motors[dxl_id]

    def start(self) -> EmulatedLeapHand:
        """Open the pseudo-terminal and serve it on a thread; :attr:`port` is the path to open."""
        if self._thread is not None:
            return self
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)  # no echo, no line editing until a client sets its own mode
        self.port = os.ttyname(self._slave)
        self._stop.clear()
        self._thread = threading.Thread(target=self._serve, name="leap-emulator", daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout: float = 2.0) -> None:
        """End the serving thread and close the pseudo-terminal."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None
        for fd in (self._master, self._slave):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._master = self._slave = None

    def __enter__(self) -> EmulatedLeapHand:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _speed_matches(self) -> bool:
        if self.baudrate is None or self._slave is None:
            return True
        try:
            speed = termios.tcgetattr(self._slave)[5]
        except termios.error:
            return True
        wanted = getattr(termios, f"B{self.baudrate}", None)
        return wanted is None or speed == wanted

    def _serve(self) -> None:
        master = self._master
        assert master is not None
        try:
            while not self._stop.is_set():
                ready, _, _ = select.select([master], [], [], 0.05)
                if not ready:
                    continue
                try:
                    data = os.read(master, 4096)
                except OSError:  # the client end went away for a moment
                    time.sleep(0.01)
                    continue
                if not data or not self._speed_matches():
                    continue
                reply = self.bus.handle_bytes(data)
                if reply:
                    delay = self.bus.return_delay_s()
                    if delay > 0:
                        time.sleep(delay)
                    os.write(master, reply)
        except BaseException as exc:  # surfaced through .error
            self.error = exc
