"""Errors of the link between the operator station and the robot station."""

from __future__ import annotations

from typetele.devices.errors import DeviceError
from typetele.errors import TypeteleError

FRAME_REASONS = (
    "parts",  # a multipart message where one frame belongs
    "short",  # shorter than the fixed prologue
    "magic",  # not a TypeTele frame, or another protocol version
    "oversize",  # over the frame or header bound
    "header",  # the msgpack header does not decode to a map
    "schema",  # unknown kind, a missing or ill-typed field, a bad sequence number or time
    "array",  # an array description that breaks the bounds or does not match the payload
    "non_finite",  # NaN or inf where a finite number is needed
    "topic",  # a valid message on the wrong socket (a stream message sent as a command, ...)
)


class EndpointError(TypeteleError):
    """A link address that cannot be used (not ``tcp://HOST:PORT``, or off loopback without a token)."""


class MalformedFrame(TypeteleError):
    """A frame that is not a valid message; ``reason`` is one of :data:`FRAME_REASONS`."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"frame refused ({reason}): {detail}")
        self.reason, self.detail = reason, detail


class LinkError(DeviceError):
    """The robot station cannot be reached, refused this client, or has gone quiet."""


class LinkAuthError(LinkError):
    """The robot station refused this client's token (or expects none, or one)."""
