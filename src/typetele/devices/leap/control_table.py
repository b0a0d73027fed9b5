"""The Dynamixel X-series control table as the LEAP hand uses it, and its unit conversions.

Addresses and sizes follow the ROBOTIS e-manual of the X series (XC330/XM430): EEPROM
items below address 64 can be written only with torque off. The LEAP hand settings are
those of LEAP_Hand_API (Protocol 2.0, 4 Mbaud, IDs 0-15, current-based position control).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt


@dataclass(frozen=True)
class Register:
    """One control-table item: ``address`` and ``size`` in bytes; ``writable``; ``eeprom`` (torque-off only)."""

    name: str
    address: int
    size: int
    writable: bool = True
    eeprom: bool = False
    signed: bool = False


def _r(name: str, address: int, size: int, **kw: bool) -> Register:
    return Register(name, address, size, **kw)


#: The items the driver, the doctor and the emulator use, by name.
REGISTERS: dict[str, Register] = {r.name: r for r in (
    _r("model_number", 0, 2, writable=False, eeprom=True),
    _r("firmware_version", 6, 1, writable=False, eeprom=True),
    _r("id", 7, 1, eeprom=True),
    _r("baud_rate", 8, 1, eeprom=True),
    _r("return_delay_time", 9, 1, eeprom=True),
    _r("drive_mode", 10, 1, eeprom=True),
    _r("operating_mode", 11, 1, eeprom=True),
    _r("protocol_type", 13, 1, eeprom=True),
    _r("temperature_limit", 31, 1, eeprom=True),
    _r("max_voltage_limit", 32, 2, eeprom=True),
    _r("min_voltage_limit", 34, 2, eeprom=True),
    _r("pwm_limit", 36, 2, eeprom=True),
    _r("current_limit", 38, 2, eeprom=True),
    _r("velocity_limit", 44, 4, eeprom=True),
    _r("max_position_limit", 48, 4, eeprom=True),
    _r("min_position_limit", 52, 4, eeprom=True),
    _r("shutdown", 63, 1, eeprom=True),
    _r("torque_enable", 64, 1),
    _r("led", 65, 1),
    _r("status_return_level", 68, 1),
    _r("registered_instruction", 69, 1, writable=False),
    _r("hardware_error_status", 70, 1, writable=False),
    _r("velocity_i_gain", 76, 2),
    _r("velocity_p_gain", 78, 2),
    _r("position_d_gain", 80, 2),
    _r("position_i_gain", 82, 2),
    _r("position_p_gain", 84, 2),
    _r("goal_pwm", 100, 2, signed=True),
    _r("goal_current", 102, 2, signed=True),
    _r("goal_velocity", 104, 4, signed=True),
    _r("profile_acceleration", 108, 4),
    _r("profile_velocity", 112, 4),
    _r("goal_position", 116, 4, signed=True),
    _r("realtime_tick", 120, 2, writable=False),
    _r("moving", 122, 1, writable=False),
    _r("moving_status", 123, 1, writable=False),
    _r("present_pwm", 124, 2, writable=False, signed=True),
    _r("present_current", 126, 2, writable=False, signed=True),
    _r("present_velocity", 128, 4, writable=False, signed=True),
    _r("present_position", 132, 4, writable=False, signed=True),
    _r("present_input_voltage", 144, 2, writable=False),
    _r("present_temperature", 146, 1, writable=False),
)}

#: First address of RAM (items at and above it may be written with torque on).
RAM_START = 64
#: Bytes of the control table the emulator models.
TABLE_SIZE = 256

#: Present current, velocity and position in one block, read by one sync read.
PRESENT_BLOCK_ADDRESS = REGISTERS["present_current"].address  # 126
PRESENT_BLOCK_SIZE = 10  # current (2) + velocity (4) + position (4)

#: Operating mode 5: current-based position control (a position loop under a current cap).
CURRENT_BASED_POSITION = 5

#: Baud Rate register values, bit/s.
BAUD_RATES = {0: 9_600, 1: 57_600, 2: 115_200, 3: 1_000_000, 4: 2_000_000, 5: 3_000_000, 6: 4_000_000,
              7: 4_500_000}

#: Hardware Error Status (register 70) bits.
HARDWARE_ERROR_BITS = {0: "input_voltage", 2: "overheating", 3: "motor_encoder", 4: "electrical_shock",
                       5: "overload"}

#: Status-packet error byte: bit 7 says a hardware error is latched; bits 0-6 are a number.
ALERT_BIT = 0x80
PACKET_ERRORS = {1: "result_fail", 2: "instruction", 3: "crc", 4: "data_range", 5: "data_length",
                 6: "data_limit", 7: "access"}

TICKS_PER_TURN = 4096
RAD_PER_TICK = 2.0 * math.pi / TICKS_PER_TURN
RAD_S_PER_VELOCITY_UNIT = 0.229 * 2.0 * math.pi / 60.0  # 0.229 rpm
RETURN_DELAY_UNIT_S = 2e-6

def hardware_error_names(bits: int) -> list[str]:
    """Names of the set bits of a Hardware Error Status value (unknown bits as ``bit<N>``)."""
    return [HARDWARE_ERROR_BITS.get(b, f"bit{b}") for b in range(8) if bits & (1 << b)]


def packet_error_name(error: int) -> str | None:
    """The error number of a status packet's error byte, by name (``None`` when 0)."""
    number = error & ~ALERT_BIT
    return None if number == 0 else PACKET_ERRORS.get(number, f"error{number}")


def to_signed(value: int, size: int) -> int:
    """A ``size``-byte register value read as two's complement."""
    bits = 8 * size
    return value - (1 << bits) if value & (1 << (bits - 1)) else value


def to_unsigned(value: int, size: int) -> int:
    """A (possibly negative) integer as the ``size``-byte register value."""
    return value & ((1 << (8 * size)) - 1)


def ticks_to_rad(ticks: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Position ticks -> motor angle, rad (2048 ticks = pi rad: the LEAP hand's flat pose)."""
    return np.asarray(ticks, dtype=np.float64) * RAD_PER_TICK


def rad_to_ticks(angle: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """Motor angle, rad -> position ticks (rounded)."""
    return np.rint(np.asarray(angle, dtype=np.float64) / RAD_PER_TICK).astype(np.int64)
