"""The wire protocol between the operator station and the robot station (one source of truth).

Every message is ONE ZeroMQ frame (so that ``ZMQ_CONFLATE``, which keeps only the
newest single-part message, works on the streams)::

    b"TT" | version (u8) | topic (1 byte) | header length (u32, big-endian) | header | payload

The header is a msgpack map ``{"kind", "seq", "t", "fields", "arrays"}``: the message
kind, the sender's sequence number (one counter per sender and topic), the sender's
``time.monotonic()`` when it built the message (s), the kind's fields (msgpack
scalars, lists, maps), and ``[name, dtype, shape]`` of each numpy array. The payload
is the arrays' raw little-endian bytes, back to back in that order, nothing else:
no pickle, no code, no offsets to trust. Topics: ``Q`` commands (operator to station,
DEALER to ROUTER), ``R`` replies (ROUTER to DEALER), ``S`` robot state and ``C``
camera frames (PUB to SUB, one SUB socket per topic, each with CONFLATE).

:func:`decode` checks a frame against :data:`SCHEMA` within :class:`FrameLimits` and
either returns a :class:`Message` or raises :class:`MalformedFrame` with a reason
(:data:`~typetele.station.errors.FRAME_REASONS`); receivers count the reasons and drop
the frame. Nothing a peer sends can make a receiver allocate past its bounds.
"""

from __future__ import annotations

import ipaddress
import math
import socket
import struct
import threading
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.station.errors import EndpointError, MalformedFrame

MAGIC = b"TT"
VERSION = 1
PROLOGUE = struct.Struct(">2sBcI")  # magic, version, topic, header length

COMMAND, REPLY, STATE, CAMERA = b"Q", b"R", b"S", b"C"
TOPICS = {COMMAND: "command", REPLY: "reply", STATE: "state", CAMERA: "camera"}
DTYPES = ("<f8", "<f4", "|u1", "<u2")  # the only array types on the wire
MAX_SEQ = (1 << 63) - 1


@dataclass(frozen=True)
class FrameLimits:
    """Bounds a receiver enforces on each frame.

    Attributes:
        max_frame_bytes: the whole frame (also the socket's ``MAXMSGSIZE``).
        max_header_bytes: the msgpack header.
        max_arrays: arrays in one message.
        max_ndim: dimensions of one array.
        max_dim: length of one dimension.
    """

    max_frame_bytes: int
    max_header_bytes: int = 16384
    max_arrays: int = 8
    max_ndim: int = 3
    max_dim: int = 8192


COMMAND_LIMITS = FrameLimits(max_frame_bytes=65536)  # commands and replies are small
STREAM_LIMITS = FrameLimits(max_frame_bytes=64 << 20)  # a camera frame: 1280x720 RGB + float depth is 6.5 MB


@dataclass(frozen=True)
class KindSpec:
    """What one message kind carries.

    Attributes:
        topic: the socket pair it travels on.
        fields: name -> (type, required); types ``str int float bool list map`` (``float`` takes ints).
        arrays: name -> (dtype, shape); ``-1`` in a shape is any length (within the limits).
    """

    topic: bytes
    fields: Mapping[str, tuple[str, bool]] = field(default_factory=dict)
    arrays: Mapping[str, tuple[str, tuple[int, ...]]] = field(default_factory=dict)


_REQ, _OPT = True, False
SCHEMA: dict[str, KindSpec] = {
    # operator -> station
    "hello": KindSpec(COMMAND, {"client": ("str", _REQ), "version": ("int", _REQ), "observer": ("bool", _OPT)}),
    "heartbeat": KindSpec(COMMAND),
    "twist": KindSpec(COMMAND, {"side": ("str", _REQ), "state_seq": ("int", _OPT)},
                      {"linear": ("<f8", (3,)), "angular": ("<f8", (3,))}),
    "hand": KindSpec(COMMAND, {"side": ("str", _REQ)}, {"q": ("<f8", (-1,))}),
    "halt": KindSpec(COMMAND, {"side": ("str", _REQ)}),
    "stop": KindSpec(COMMAND, {"reason": ("str", _REQ)}),
    "resume": KindSpec(COMMAND),
    "stats": KindSpec(COMMAND),
    "record": KindSpec(COMMAND, {"action": ("str", _REQ)}),
    "annotate": KindSpec(COMMAND, {"types": ("list", _REQ)}, {"action": ("<f4", (44,))}),
    "bye": KindSpec(COMMAND),
    # station -> operator
    "welcome": KindSpec(REPLY, {"station": ("str", _REQ), "watchdog_s": ("float", _REQ), "stream_port": ("int", _REQ),
                                "sides": ("list", _REQ), "joint_names": ("map", _REQ), "camera": ("list", _OPT),
                                "workspace": ("map", _OPT)},
                        {"hand_limits": ("<f8", (-1, -1, 2)), "base_pos": ("<f8", (-1, 3)),
                         "base_quat": ("<f8", (-1, 4))}),
    "ack": KindSpec(REPLY, {"ack": ("int", _REQ), "echo_t": ("float", _REQ), "rx": ("float", _REQ),
                            "ok": ("bool", _REQ), "error": ("str", _OPT)}),
    "refused": KindSpec(REPLY, {"ack": ("int", _REQ), "reason": ("str", _REQ)}),
    "report": KindSpec(REPLY, {"ack": ("int", _REQ), "stats": ("map", _REQ)}),
    # station streams
    "state": KindSpec(STATE, {"sides": ("list", _REQ), "stopped": ("bool", _REQ), "stop_reason": ("str", _REQ),
                              "driven": ("bool", _REQ)},
                      {"pos": ("<f8", (-1, 3)), "quat": ("<f8", (-1, 4)), "twist": ("<f8", (-1, 6)),
                       "q": ("<f8", (-1, -1)), "effort": ("<f8", (-1, -1))}),
    "frame": KindSpec(CAMERA, {"stamp": ("float", _REQ), "intrinsics": ("list", _REQ)},
                      {"rgb": ("|u1", (-1, -1, 3)), "depth": ("<f4", (-1, -1)), "cam_pos": ("<f8", (3,)),
                       "cam_quat": ("<f8", (4,))}),
}


@dataclass(frozen=True)
class Message:
    """A decoded message. Arrays from :func:`decode` are read-only views into the frame."""

    kind: str
    seq: int
    t: float
    fields: dict[str, Any] = field(default_factory=dict)
    arrays: dict[str, npt.NDArray[Any]] = field(default_factory=dict)

    @property
    def topic(self) -> bytes:
        return SCHEMA[self.kind].topic


def encode(kind: str, seq: int, t: float, fields: Mapping[str, Any] | None = None,
           arrays: Mapping[str, npt.ArrayLike] | None = None) -> bytes:
    """One frame of ``kind`` (its topic from :data:`SCHEMA`); arrays are cast to the schema's dtype."""
    spec = SCHEMA[kind]
    described, buffers = [], []
    for name, value in (arrays or {}).items():
        dtype = spec.arrays[name][0]
        array = np.ascontiguousarray(value, dtype=np.dtype(dtype))
        described.append([name, dtype, list(array.shape)])
        buffers.append(array.data.cast("B") if array.size else b"")
    import msgpack

    header = msgpack.packb({"kind": kind, "seq": int(seq), "t": float(t), "fields": dict(fields or {}),
                            "arrays": described}, use_bin_type=True, default=_plain)
    return b"".join([PROLOGUE.pack(MAGIC, VERSION, spec.topic, len(header)), header, *buffers])


def _plain(value: Any) -> Any:
    """numpy scalars and small arrays in fields become plain numbers and lists."""
    if isinstance(value, (np.generic, np.ndarray)):
        return value.tolist()
    raise TypeError(f"cannot put a {type(value).__name__} in a message field")


def topic_prefix(topic: bytes) -> bytes:
    """The first bytes of every frame of ``topic`` (a SUB socket's subscription)."""
    return PROLOGUE.pack(MAGIC, VERSION, topic, 0)[:4]


def decode(frame: bytes | memoryview, limits: FrameLimits, *, topics: tuple[bytes, ...] | None = None) -> Message:
    """Check ``frame`` and return its message; raise :class:`MalformedFrame` with a reason otherwise.

    Args:
        frame: one ZeroMQ frame.
        limits: the receiver's bounds.
        topics: the topics this receiver takes (a frame of another is refused as ``topic``).
    """
    size = len(frame)
    if size > limits.max_frame_bytes:
        raise MalformedFrame("oversize", f"{size} bytes, the bound is {limits.max_frame_bytes}")
    if size < PROLOGUE.size:
        raise MalformedFrame("short", f"{size} bytes, a frame starts with {PROLOGUE.size}")
    magic, version, topic, header_len = PROLOGUE.unpack_from(frame)
    if magic != MAGIC or version != VERSION:
        raise MalformedFrame("magic", f"starts {bytes(frame[:3])!r}, expected {MAGIC + bytes([VERSION])!r}")
    if header_len > limits.max_header_bytes or PROLOGUE.size + header_len > size:
        raise MalformedFrame("oversize", f"header of {header_len} bytes in a {size}-byte frame "
                                         f"(bound {limits.max_header_bytes})")
    header = _unpack_header(frame[PROLOGUE.size:PROLOGUE.size + header_len], limits)
    kind, seq, t = header.get("kind"), header.get("seq"), header.get("t")
    spec = SCHEMA.get(kind) if isinstance(kind, str) else None
    if spec is None:
        raise MalformedFrame("schema", f"unknown kind {kind!r}")
    if spec.topic != topic or (topics is not None and topic not in topics):
        raise MalformedFrame("topic", f"{kind!r} on the {TOPICS.get(topic, repr(topic))} topic")
    if not _is_int(seq) or not 0 <= seq <= MAX_SEQ:
        raise MalformedFrame("schema", f"sequence number {seq!r} is not an integer in [0, 2^63)")
    if not _is_float(t):
        raise MalformedFrame("schema", f"time {t!r} is not a number")
    if not math.isfinite(t):
        raise MalformedFrame("non_finite", f"time {t!r}")
    fields = header.get("fields", {})
    if not isinstance(fields, dict):
        raise MalformedFrame("schema", "'fields' is not a map")
    _check_fields(kind, spec, fields)
    arrays = _arrays(frame, PROLOGUE.size + header_len, header.get("arrays", []), spec, limits, kind)
    return Message(kind, int(seq), float(t), fields, arrays)


def _unpack_header(raw: bytes | memoryview, limits: FrameLimits) -> dict[str, Any]:
    import msgpack

    bound = limits.max_header_bytes
    try:
        header = msgpack.unpackb(bytes(raw), raw=False, strict_map_key=True, use_list=True, max_str_len=bound,
                                 max_bin_len=bound, max_array_len=bound, max_map_len=bound, max_ext_len=0)
    except Exception as exc:  # msgpack raises ValueError subclasses (ExtraData, StackError, ...) on bad input
        raise MalformedFrame("header", f"not a msgpack map: {type(exc).__name__}: {str(exc)[:80]}") from None
    if not isinstance(header, dict):
        raise MalformedFrame("header", f"a msgpack {type(header).__name__}, not a map")
    return header


def _is_int(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_float(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


_CHECKS = {"str": lambda v: isinstance(v, str), "int": _is_int, "float": _is_float,
           "bool": lambda v: isinstance(v, bool), "list": lambda v: isinstance(v, list),
           "map": lambda v: isinstance(v, dict)}


def _check_fields(kind: str, spec: KindSpec, fields: dict[str, Any]) -> None:
    for name, (type_name, required) in spec.fields.items():
        if name not in fields or fields[name] is None:
            if required:
                raise MalformedFrame("schema", f"{kind!r} lacks field {name!r}")
            fields.pop(name, None)
            continue
        value = fields[name]
        if not _CHECKS[type_name](value):
            raise MalformedFrame("schema", f"{kind}.{name} is a {type(value).__name__}, expected {type_name}")
        if type_name == "float" and not math.isfinite(value):
            raise MalformedFrame("non_finite", f"{kind}.{name} = {value!r}")


def _arrays(frame: bytes | memoryview, offset: int, described: Any, spec: KindSpec, limits: FrameLimits,
            kind: str) -> dict[str, npt.NDArray[Any]]:
    if not isinstance(described, list) or len(described) > limits.max_arrays:
        raise MalformedFrame("array", f"'arrays' must be a list of at most {limits.max_arrays}")
    out: dict[str, npt.NDArray[Any]] = {}
    for entry in described:
        if not (isinstance(entry, list) and len(entry) == 3 and isinstance(entry[0], str)
                and isinstance(entry[1], str) and isinstance(entry[2], list)):
            raise MalformedFrame("array", f"an array entry must be [name, dtype, shape], got {str(entry)[:60]}")
        name, dtype, shape = entry
        if name not in spec.arrays or name in out:
            raise MalformedFrame("array", f"{kind!r} has no array {name!r} (or it came twice)")
        want_dtype, want_shape = spec.arrays[name]
        if dtype != want_dtype:
            raise MalformedFrame("array", f"{kind}.{name} is {dtype!r}, expected {want_dtype!r}")
        if (len(shape) != len(want_shape) or len(shape) > limits.max_ndim
                or not all(_is_int(d) and 0 <= d <= limits.max_dim for d in shape)
                or any(w >= 0 and d != w for d, w in zip(shape, want_shape, strict=True))):
            raise MalformedFrame("array", f"{kind}.{name} has shape {str(shape)[:60]}, expected "
                                          f"{['any' if w < 0 else w for w in want_shape]} (each <= {limits.max_dim})")
        item = np.dtype(dtype)
        count = math.prod(shape)
        nbytes = count * item.itemsize
        if offset + nbytes > len(frame):
            raise MalformedFrame("array", f"{kind}.{name} needs {nbytes} bytes, the frame has "
                                          f"{len(frame) - offset} left")
        array = np.frombuffer(frame, dtype=item, count=count, offset=offset).reshape(shape)
        if item.kind == "f" and not np.all(np.isfinite(array)):
            raise MalformedFrame("non_finite", f"{kind}.{name} holds NaN or inf")
        out[name] = array
        offset += nbytes
    if offset != len(frame):
        raise MalformedFrame("array", f"{len(frame) - offset} bytes after the last array")
    missing = [n for n in spec.arrays if n not in out]
    if missing:
        raise MalformedFrame("array", f"{kind!r} lacks array(s) {', '.join(missing)}")
    return out


class DropCounter:
    """Thread-safe counts of refused frames by reason, plus the newest detail."""

    def __init__(self) -> None:
        self._counts: Counter[str] = Counter()
        self._lock = threading.Lock()
        self.last: str | None = None

    def count(self, reason: str, detail: str = "") -> None:
        with self._lock:
            self._counts[reason] += 1
            self.last = f"{reason}: {detail}" if detail else reason

    def total(self) -> int:
        with self._lock:
            return sum(self._counts.values())

    def as_dict(self) -> dict[str, int]:
        with self._lock:
            return dict(self._counts)


# --------------------------------------------------------------------------- endpoints


@dataclass(frozen=True)
class Endpoint:
    """A ``tcp://HOST:PORT`` address; ``port`` 0 asks the binder for a free port."""

    host: str
    port: int

    def url(self, port: int | None = None) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"tcp://{host}:{self.port if port is None else port}"

    @property
    def ipv6(self) -> bool:
        return ":" in self.host

    @property
    def loopback(self) -> bool:
        """Whether every address the host names is a loopback address (``*`` is every interface: no)."""
        if self.host == "*":
            return False
        if self.host == "localhost":
            return True
        try:
            return ipaddress.ip_address(self.host).is_loopback
        except ValueError:
            pass
        try:
            infos = socket.getaddrinfo(self.host, None)
        except OSError as exc:
            raise EndpointError(f"cannot resolve the host {self.host!r}: {exc}") from exc
        return all(ipaddress.ip_address(info[4][0]).is_loopback for info in infos)


def parse_endpoint(text: str, *, what: str = "address") -> Endpoint:
    """``tcp://HOST:PORT`` (``HOST`` an IP, a name, ``*`` or ``[v6]``; ``PORT`` 0-65535) -> :class:`Endpoint`."""
    if not isinstance(text, str) or not text.startswith("tcp://"):
        raise EndpointError(f"{what} {text!r} must look like tcp://HOST:PORT (e.g. tcp://127.0.0.1:5555)")
    rest = text[len("tcp://"):]
    if rest.startswith("["):
        host, sep, port_text = rest[1:].partition("]:")
    else:
        host, sep, port_text = rest.rpartition(":")
    if not sep or not host or not port_text.isdigit() or not 0 <= int(port_text) <= 65535 or "/" in host:
        raise EndpointError(f"{what} {text!r} must look like tcp://HOST:PORT with a port 0-65535")
    return Endpoint(host, int(port_text))
