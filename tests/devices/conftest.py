"""Fixtures of the hardware-driver tests: emulated LEAP hands on pseudo-terminals."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from typetele.devices.leap.emulator import EmulatedLeapHand


@pytest.fixture
def leap_hand() -> Iterator[EmulatedLeapHand]:
    """A healthy emulated LEAP hand (16 motors, 4 Mbaud) served on a pty."""
    with EmulatedLeapHand() as hand:
        yield hand
