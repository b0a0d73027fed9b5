"""A Dynamixel Protocol 2.0 bus through the official dynamixel-sdk: ping, read, write, sync I/O, reboot.

One :class:`DynamixelBus` owns one serial port and must be used from one thread. Its
sync read collects every motor's status packet itself (rather than through
``GroupSyncRead.rxPacket``, which drops the error bytes and gives up at the first
missing motor), so that one silent motor or one corrupted reply costs that motor's
values only and every alert bit is seen.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from typetele.devices.errors import DeviceError, MissingPackageError
from typetele.devices.leap.control_table import REGISTERS, to_signed, to_unsigned

_STATUS_ERROR, _STATUS_PARAMS, _STATUS_ID = 8, 9, 4  # byte offsets in a status packet


def import_sdk() -> Any:
    """The ``dynamixel_sdk`` module, or a clear error saying how to install it."""
    try:
        import dynamixel_sdk
    except ImportError as exc:
        raise MissingPackageError(
            "the LEAP hand driver needs the dynamixel-sdk package: pip install 'typetele[hardware]' "
            "(or pip install dynamixel-sdk)") from exc
    return dynamixel_sdk


@dataclass
class SyncReadResult:
    """One sync read: ``data`` per motor that answered (raw bytes), its status ``errors``, and who was silent."""

    data: dict[int, bytes] = field(default_factory=dict)
    errors: dict[int, int] = field(default_factory=dict)
    missing: list[int] = field(default_factory=list)
    corrupt: int = 0


class DynamixelBus:
    """Motors on one serial port, Protocol 2.0.

    A single-motor call is tried again when no reply (or a corrupted one) comes within the
    SDK's timeout (about 34 ms), for up to ``patience`` seconds, so that a lost reply does
    not fail a start-up; a motor that is really absent costs that long once.

    Args:
        port: serial device (``/dev/serial/by-id/...``, ``/dev/ttyUSB0``, or an emulator's pty).
        baudrate: bit/s (the LEAP hand runs at 4 Mbaud).
        patience: how long single-motor calls keep trying, s.
    """

    def __init__(self, port: str, baudrate: int = 4_000_000, *, patience: float = 0.3) -> None:
        self.port_name = port
        self.baudrate = baudrate
        self.patience = patience
        self._sdk = import_sdk()
        self._port: Any = None
        self._ph: Any = None

    # ------------------------------------------------------------ lifetime
    def open(self) -> DynamixelBus:
        sdk = self._sdk
        port = sdk.PortHandler(self.port_name)
        try:
            opened = port.openPort()
        except Exception as exc:  # serial.SerialException and OSError
            raise DeviceError(f"cannot open the serial port {self.port_name}: {exc}") from exc
        if not opened or not port.setBaudRate(self.baudrate):
            raise DeviceError(f"cannot open {self.port_name} at {self.baudrate} bit/s")
        self._port, self._ph = port, sdk.PacketHandler(2.0)
        return self

    def close(self) -> None:
        if self._port is not None:
            try:
                self._port.closePort()
            finally:
                self._port = None

    @property
    def is_open(self) -> bool:
        return self._port is not None

    def __enter__(self) -> DynamixelBus:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _need_open(self) -> tuple[Any, Any]:
        if self._port is None:
            raise DeviceError(f"the Dynamixel bus on {self.port_name} is not open")
        return self._port, self._ph

    def result_text(self, result: int) -> str:
        return self._ph.getTxRxResult(result).removeprefix("[TxRxResult] ")

    # ------------------------------------------------------------ single motors
    def _tries(self, call: Any) -> tuple[Any, int, int]:
        """``call() -> (payload, result, error)``, retried on a timeout or a corrupted reply."""
        lost = (self._sdk.COMM_RX_TIMEOUT, self._sdk.COMM_RX_CORRUPT)
        deadline = time.monotonic() + self.patience
        while True:
            payload, result, error = call()
            if result not in lost or time.monotonic() >= deadline:
                return payload, result, error
            # let a late reply land now, so that the next call's flush drops it rather than it being
            # taken for the answer to the next request (Protocol 2.0 has no sequence numbers)
            time.sleep(0.02)

    def ping(self, dxl_id: int) -> tuple[int | None, int]:
        """``(model number or None when silent, status error byte)``."""
        port, ph = self._need_open()
        model, result, error = self._tries(lambda: ph.ping(port, dxl_id))
        return (model if result == self._sdk.COMM_SUCCESS else None), error

    def read(self, dxl_id: int, name: str) -> tuple[int | None, int]:
        """Register ``name`` of one motor: ``(value or None when it did not answer, status error byte)``."""
        port, ph = self._need_open()
        reg = REGISTERS[name]
        data, result, error = self._tries(lambda: ph.readTxRx(port, dxl_id, reg.address, reg.size))
        if result != self._sdk.COMM_SUCCESS or len(data) != reg.size:
            return None, error
        value = int.from_bytes(bytes(data), "little")
        return (to_signed(value, reg.size) if reg.signed else value), error

    def write(self, dxl_id: int, name: str, value: int) -> tuple[bool, int]:
        """Write register ``name`` and wait for the status: ``(answered, status error byte)``."""
        port, ph = self._need_open()
        reg = REGISTERS[name]
        data = list(to_unsigned(int(value), reg.size).to_bytes(reg.size, "little"))
        _, result, error = self._tries(lambda: (None, *ph.writeTxRx(port, dxl_id, reg.address, reg.size, data)))
        return result == self._sdk.COMM_SUCCESS, error

    def reboot(self, dxl_id: int) -> tuple[bool, int]:
        """REBOOT one motor (clears a latched hardware error; torque comes back off)."""
        port, ph = self._need_open()
        _, result, error = self._tries(lambda: (None, *ph.reboot(port, dxl_id)))
        return result == self._sdk.COMM_SUCCESS, error

    # ------------------------------------------------------------ many motors
    def sync_write(self, name: str, values: Mapping[int, int]) -> None:
        """One SYNC_WRITE of register ``name``: motor ID -> value (no status packets come back)."""
        port, ph = self._need_open()
        reg = REGISTERS[name]
        group = self._sdk.GroupSyncWrite(port, ph, reg.address, reg.size)
        for dxl_id, value in values.items():
            group.addParam(dxl_id, list(to_unsigned(int(value), reg.size).to_bytes(reg.size, "little")))
        result = group.txPacket()
        if result != self._sdk.COMM_SUCCESS:
            raise DeviceError(f"sync write of {name} on {self.port_name} failed: {self.result_text(result)}")

    def sync_read(self, address: int, length: int, ids: Sequence[int]) -> SyncReadResult:
        """One SYNC_READ of ``length`` bytes at ``address`` from ``ids``; every status packet is collected."""
        port, ph = self._need_open()
        sdk = self._sdk
        group = sdk.GroupSyncRead(port, ph, address, length)
        for dxl_id in ids:
            group.addParam(dxl_id)
        out = SyncReadResult()
        result = group.txPacket()
        if result != sdk.COMM_SUCCESS:
            raise DeviceError(f"sync read on {self.port_name} failed to send: {self.result_text(result)}")
        wanted = set(ids)
        for _ in range(2 * len(ids) + 2):
            if not wanted:
                break
            packet, result = ph.rxPacket(port, False)
            if result == sdk.COMM_RX_CORRUPT:
                out.corrupt += 1
                continue
            if result != sdk.COMM_SUCCESS:
                break
            dxl_id = packet[_STATUS_ID]
            if dxl_id in wanted:
                wanted.discard(dxl_id)
                out.errors[dxl_id] = packet[_STATUS_ERROR]
                payload = bytes(packet[_STATUS_PARAMS: _STATUS_PARAMS + length])
                if len(payload) == length:
                    out.data[dxl_id] = payload
        port.is_using = False
        out.missing = [i for i in ids if i not in out.data]
        return out

    def scan(self, ids: Iterable[int]) -> dict[int, tuple[int | None, int]]:
        """Ping each of ``ids``: ID -> ``(model or None, status error byte)``."""
        return {dxl_id: self.ping(dxl_id) for dxl_id in ids}
