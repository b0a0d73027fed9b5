"""The emulated LEAP hand checked against the vendor's own code: the unmodified dynamixel-sdk talks to it."""

from __future__ import annotations

import time

import dynamixel_sdk as sdk
import numpy as np
import pytest

from typetele.devices.leap import protocol2 as p2
from typetele.devices.leap.emulator import EmulatedLeapHand


@pytest.fixture
def port(leap_hand: EmulatedLeapHand):
    handler = sdk.PortHandler(leap_hand.port)
    assert handler.openPort() and handler.setBaudRate(4_000_000)
    yield handler
    handler.closePort()


PH = sdk.PacketHandler(2.0)
LOST = (sdk.COMM_RX_TIMEOUT, sdk.COMM_RX_CORRUPT)


def sure(call, *args):
    """Call an SDK function again when its reply was lost: the SDK waits ~34 ms, and on a loaded machine the
    emulator's thread may not get the CPU that soon (a missing motor still times out every time)."""
    for _ in range(4):
        out = call(*args)
        if out[-2] not in LOST:
            return out
    return call(*args)


def test_crc_matches_the_sdk() -> None:
    rng = np.random.default_rng(0)
    for n in (0, 1, 7, 64, 300):
        data = bytes(rng.integers(0, 256, n, dtype=np.uint8))
        assert p2.crc16(data) == PH.updateCRC(0, list(data), len(data))


def test_built_packets_pass_the_sdk_parser_with_stuffing() -> None:
    params = b"\x01\xff\xff\xfd\x02"  # needs stuffing
    packet = p2.build_status(5, 0, params)
    assert b"\xff\xff\xfd\xfd" in packet
    assert PH.updateCRC(0, list(packet[:-2]), len(packet) - 2) == int.from_bytes(packet[-2:], "little")
    unstuffed = bytes(PH.removeStuffing(list(packet)))
    assert unstuffed[9: 7 + int.from_bytes(unstuffed[5:7], "little") - 2] == params
    reader = p2.PacketReader()
    reader.feed(b"\x00\x13" + packet)  # leading garbage is skipped
    ((decoded, crc_ok),) = reader.packets()
    assert crc_ok and decoded.id == 5 and decoded.error == 0 and decoded.params == params


def test_ping_finds_sixteen_motors(port) -> None:
    for dxl_id in range(16):
        model, result, error = sure(PH.ping, port, dxl_id)
        assert (result, error, model) == (sdk.COMM_SUCCESS, 0, 1240)
    _, result, _ = PH.ping(port, 16)
    assert result == sdk.COMM_RX_TIMEOUT


def test_missing_motor_and_alert_bit() -> None:
    with EmulatedLeapHand(missing=[7], hardware_errors={3: 0x20}) as hand:
        port = sdk.PortHandler(hand.port)
        assert port.openPort() and port.setBaudRate(4_000_000)
        try:
            assert PH.ping(port, 7)[1] == sdk.COMM_RX_TIMEOUT
            _, result, error = sure(PH.ping, port, 3)
            assert result == sdk.COMM_SUCCESS and error & sdk.ERRBIT_ALERT
            assert sure(PH.read1ByteTxRx, port, 3, 70)[0] == 0x20  # Hardware Error Status: overload
            # torque cannot come on while the error is latched
            result, error = sure(PH.write1ByteTxRx, port, 3, 64, 1)
            assert error & 0x7F == sdk.ERRNUM_RESULT_FAIL and sure(PH.read1ByteTxRx, port, 3, 64)[0] == 0
            assert sure(PH.reboot, port, 3) == (sdk.COMM_SUCCESS, 0)
            assert sure(PH.read1ByteTxRx, port, 3, 70)[0] == 0
            assert sure(PH.write1ByteTxRx, port, 3, 64, 1) == (sdk.COMM_SUCCESS, 0)
        finally:
            port.closePort()


def test_eeprom_is_locked_while_torque_is_on(port) -> None:
    assert sure(PH.write1ByteTxRx, port, 0, 11, 5) == (sdk.COMM_SUCCESS, 0)
    assert sure(PH.write1ByteTxRx, port, 0, 64, 1) == (sdk.COMM_SUCCESS, 0)
    assert sure(PH.write1ByteTxRx, port, 0, 11, 3)[1] == sdk.ERRNUM_ACCESS
    assert sure(PH.read1ByteTxRx, port, 0, 11)[0] == 5
    assert sure(PH.write2ByteTxRx, port, 0, 126, 5)[1] == sdk.ERRNUM_ACCESS  # present current is read-only


def test_stuffed_values_round_trip(port) -> None:
    value = 0x00FDFFFF  # little-endian bytes FF FF FD 00: stuffed on the way in and out
    assert sure(PH.write4ByteTxRx, port, 2, 112, value) == (sdk.COMM_SUCCESS, 0)
    assert sure(PH.read4ByteTxRx, port, 2, 112) == (value, sdk.COMM_SUCCESS, 0)


def test_sync_write_and_sync_read_through_the_sdk(port, leap_hand: EmulatedLeapHand) -> None:
    writer = sdk.GroupSyncWrite(port, PH, 116, 4)
    reader = sdk.GroupSyncRead(port, PH, 126, 10)
    goals = {i: 1500 + 60 * i for i in range(16)}
    for i in range(16):
        assert sure(PH.write1ByteTxRx, port, i, 64, 1) == (sdk.COMM_SUCCESS, 0)
        writer.addParam(i, list(goals[i].to_bytes(4, "little")))
        reader.addParam(i)
    assert writer.txPacket() == sdk.COMM_SUCCESS
    time.sleep(0.3)  # ten time constants of the emulated position loop
    assert any(reader.txRxPacket() == sdk.COMM_SUCCESS for _ in range(4))
    for i in range(16):
        assert reader.isAvailable(i, 132, 4)
        assert abs(reader.getData(i, 132, 4) - goals[i]) <= 2
    assert [leap_hand.motor(i).get("goal_position") for i in range(16)] == [goals[i] for i in range(16)]


def test_out_of_range_goal_is_refused(port) -> None:
    assert sure(PH.write4ByteTxRx, port, 1, 116, 5000)[1] == sdk.ERRNUM_DATA_LIMIT


def test_bad_crc_gets_a_crc_error(port) -> None:
    packet = bytearray(p2.build(4, p2.READ, (132).to_bytes(2, "little") + (4).to_bytes(2, "little")))
    packet[-1] ^= 0x55
    port.clearPort()
    port.writePort(bytes(packet))
    port.setPacketTimeoutMillis(2000)
    status, result = PH.rxPacket(port, False)
    assert result == sdk.COMM_SUCCESS and status[4] == 4 and status[8] == sdk.ERRNUM_CRC


def test_corrupted_reply_is_caught_by_the_sdk(port, leap_hand: EmulatedLeapHand) -> None:
    results = []
    for _ in range(4):  # a reply that came too late is a timeout, not what this test is about
        leap_hand.bus.corrupt_replies = 1
        results.append(PH.ping(port, 0)[1])
        if results[-1] != sdk.COMM_RX_TIMEOUT:
            break
    assert results[-1] == sdk.COMM_RX_CORRUPT
    assert sure(PH.ping, port, 0)[1] == sdk.COMM_SUCCESS


def test_wrong_baud_rate_gets_no_answer(leap_hand: EmulatedLeapHand) -> None:
    port = sdk.PortHandler(leap_hand.port)
    assert port.openPort() and port.setBaudRate(57_600)
    try:
        assert PH.ping(port, 0)[1] == sdk.COMM_RX_TIMEOUT
        assert port.setBaudRate(4_000_000)
        assert sure(PH.ping, port, 0)[1] == sdk.COMM_SUCCESS
    finally:
        port.closePort()
