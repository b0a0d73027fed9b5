"""Dynamixel Protocol 2.0 framing: CRC-16, byte stuffing, and packet parsing and building.

A packet is ``FF FF FD 00 | id | length (2, LE) | instruction | parameters | CRC (2, LE)``,
where ``length`` counts instruction, parameters and CRC after stuffing (an ``FD`` is
inserted after every ``FF FF FD`` inside the instruction and parameters). The CRC is
CRC-16 with polynomial 0x8005, initial value 0, no reflection, over everything before
it. Status packets use instruction 0x55 and carry an error byte before their
parameters. (From the ROBOTIS e-manual's Protocol 2.0 page; the emulator's tests check
this code against the unmodified dynamixel-sdk.)
"""

from __future__ import annotations

from dataclasses import dataclass

HEADER = b"\xff\xff\xfd\x00"
BROADCAST_ID = 0xFE

PING, READ, WRITE, REG_WRITE, ACTION, FACTORY_RESET, REBOOT, CLEAR = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x08, 0x10
STATUS = 0x55
SYNC_READ, SYNC_WRITE, FAST_SYNC_READ, BULK_READ, BULK_WRITE = 0x82, 0x83, 0x8A, 0x92, 0x93

#: Bytes of a packet around its parameters: header 4, id 1, length 2, instruction 1, CRC 2.
OVERHEAD = 10


def _crc_table() -> list[int]:
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return table


_CRC_TABLE = _crc_table()


def crc16(data: bytes | bytearray) -> int:
    """CRC-16 (polynomial 0x8005, init 0, MSB first) of ``data``."""
    crc = 0
    for byte in data:
        crc = ((crc << 8) ^ _CRC_TABLE[((crc >> 8) ^ byte) & 0xFF]) & 0xFFFF
    return crc


def stuff(body: bytes) -> bytes:
    """Insert ``FD`` after every ``FF FF FD`` in ``body`` (instruction and parameters)."""
    return body.replace(b"\xff\xff\xfd", b"\xff\xff\xfd\xfd")


def unstuff(body: bytes) -> bytes:
    """Undo :func:`stuff`."""
    return body.replace(b"\xff\xff\xfd\xfd", b"\xff\xff\xfd")


@dataclass(frozen=True)
class Packet:
    """One decoded packet; ``params`` are unstuffed. ``error`` is set for status packets only."""

    id: int
    instruction: int
    params: bytes
    error: int | None = None


def build(dxl_id: int, instruction: int, params: bytes = b"") -> bytes:
    """An instruction packet."""
    body = stuff(bytes([instruction]) + bytes(params))
    head = HEADER + bytes([dxl_id]) + (len(body) + 2).to_bytes(2, "little")
    packet = head + body
    return packet + crc16(packet).to_bytes(2, "little")


def build_status(dxl_id: int, error: int, params: bytes = b"") -> bytes:
    """A status packet (instruction 0x55) with ``error`` and ``params``."""
    return build(dxl_id, STATUS, bytes([error]) + bytes(params))


class PacketReader:
    """Splits a byte stream into packets: feed bytes, take whole packets.

    Garbage before a header is skipped. :meth:`packets` yields ``(packet, crc_ok)``; a
    packet whose CRC fails is still returned (with its id) so a device can answer it
    with a CRC error, as the e-manual describes.
    """

    def __init__(self, max_length: int = 4096) -> None:
        self._buffer = bytearray()
        self.max_length = max_length
        self.skipped_bytes = 0

    def feed(self, data: bytes) -> None:
        self._buffer.extend(data)

    def packets(self) -> list[tuple[Packet, bool]]:
        out: list[tuple[Packet, bool]] = []
        buf = self._buffer
        while True:
            start = buf.find(HEADER)
            if start < 0:
                keep = min(len(buf), 3)  # a header may be split across reads
                self.skipped_bytes += len(buf) - keep
                del buf[: len(buf) - keep]
                return out
            if start:
                self.skipped_bytes += start
                del buf[:start]
            if len(buf) < 7:
                return out
            length = int.from_bytes(buf[5:7], "little")
            if length < 3 or length > self.max_length:
                self.skipped_bytes += 1
                del buf[:1]
                continue
            total = 7 + length
            if len(buf) < total:
                return out
            raw = bytes(buf[:total])
            del buf[:total]
            crc_ok = crc16(raw[:-2]) == int.from_bytes(raw[-2:], "little")
            body = unstuff(raw[7:-2])
            if not body:
                continue
            instruction = body[0]
            if instruction == STATUS and len(body) >= 2:
                out.append((Packet(raw[4], instruction, body[2:], error=body[1]), crc_ok))
            else:
                out.append((Packet(raw[4], instruction, body[1:]), crc_ok))
