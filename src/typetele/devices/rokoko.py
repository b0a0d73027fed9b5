"""Rokoko Studio custom streaming (JSON v3 over UDP) to wrist-frame fingertips.

Wire format, one datagram per frame, plain UTF-8 JSON or an LZ4 frame of it
(told apart by the LZ4 frame magic ``04 22 4D 18``)::

    {"version": 3, "fps": 100,
     "scene": {"timestamp": 12.3,
               "actors": [{"name": "Operator",
                           "body": {"leftHand": {"position": {"x":..,"y":..,"z":..},
                                                 "rotation": {"x":..,"y":..,"z":..,"w":..}},
                                    "leftThumbProximal": {...}, ..., "leftLittleTip": {...},
                                    "rightHand": {...}, ...}}]}}

Positions are metres in Studio's Y-up world. Each finger has the bones
``<side><Finger>{Proximal, Medial, Distal, Tip}`` (Finger in Thumb, Index, Middle,
Ring, Little). The wrist frame of :mod:`typetele.devices.hand_input` is built from
the bone positions (wrist, knuckles), so it does not depend on Studio's world axes
or bone-axis conventions.

Each job is one pure function (:func:`decode_payload`, :func:`select_actor`,
:func:`hand_keypoints`, :func:`wrist_frame`, :func:`packet_to_frame`);
:func:`encode_packet` is their inverse, for tests and simulated senders.
:class:`RokokoReceiver` owns the socket and the thread.
"""

from __future__ import annotations

import json
import socket
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.devices.errors import DeviceError
from typetele.devices.hand_input import N_FINGERS, HandFrame, InputStatus
from typetele.devices.synthetic_hand import N_KEYPOINTS, TIP_ROWS
from typetele.robots.fingers import SIDES, Side

FloatArray = npt.NDArray[np.float64]
DEFAULT_PORT = 14043
LZ4_MAGIC = b"\x04\x22\x4d\x18"
MAX_DATAGRAM = 65535
FINGER_BONES = ("Thumb", "Index", "Middle", "Ring", "Little")
PARTS = ("Proximal", "Medial", "Distal", "Tip")
DROP_REASONS = ("empty", "malformed", "truncated", "foreign", "no_hands")


def bone_names(side: Side) -> tuple[str, ...]:
    """The 21 bone names of one hand in keypoint order: ``<side>Hand``, then 4 per finger."""
    return (f"{side}Hand", *(f"{side}{finger}{part}" for finger in FINGER_BONES for part in PARTS))


_BONES: dict[str, tuple[str, ...]] = {side: bone_names(side) for side in SIDES}


class PacketError(DeviceError):
    """A datagram that is not a usable Rokoko frame; ``reason`` is one of ``DROP_REASONS``."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"rokoko packet dropped ({reason}): {detail}")
        self.reason = reason


# --------------------------------------------------------------------------- pure protocol functions


def is_lz4(data: bytes) -> bool:
    """Whether ``data`` starts like an LZ4 frame."""
    return data[:4] == LZ4_MAGIC


def decode_payload(data: bytes) -> dict[str, Any]:
    """The JSON document of one datagram, decompressing LZ4 when the bytes say so.

    Raises:
        PacketError: ``empty``, ``truncated`` or ``malformed``.
    """
    if not data:
        raise PacketError("empty", "zero-length datagram")
    if is_lz4(data):
        import lz4.frame

        try:
            data = lz4.frame.decompress(data)
        except RuntimeError as exc:
            reason = "truncated" if "incomplete" in str(exc).lower() else "malformed"
            raise PacketError(reason, f"LZ4 frame: {exc}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise PacketError("malformed", f"neither LZ4 nor UTF-8 JSON ({exc.reason} at byte {exc.start})") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        cut = exc.pos >= len(text.rstrip()) or exc.msg.startswith("Unterminated string")
        reason = "truncated" if cut else "malformed"
        raise PacketError(reason, f"JSON: {exc.msg} at {exc.pos} of {len(text)}") from None
    if not isinstance(doc, dict):
        raise PacketError("foreign", f"JSON {type(doc).__name__}, expected an object")
    return doc


def _is_v3(version: Any) -> bool:
    if isinstance(version, bool):
        return False
    if isinstance(version, (int, float)):
        return int(version) == 3
    return isinstance(version, str) and version.strip().split(",")[0].split(".")[0] == "3"


def select_actor(doc: Mapping[str, Any], actor: str | None = None) -> Mapping[str, Any]:
    """The ``body`` of the named actor (default: the first actor with any hand bones).

    Raises:
        PacketError: ``foreign`` for a document that is not Studio JSON v3 or lacks the actor,
            ``no_hands`` when no actor has hand bones.
    """
    if not _is_v3(doc.get("version")):
        raise PacketError("foreign", f"version {doc.get('version')!r}, expected Rokoko JSON v3")
    scene = doc.get("scene")
    actors = scene.get("actors") if isinstance(scene, dict) else None
    if not isinstance(actors, list):
        raise PacketError("foreign", "no scene.actors list")
    bodies = [(a.get("name"), a.get("body")) for a in actors if isinstance(a, dict) and isinstance(a.get("body"), dict)]
    if actor is not None:
        for name, body in bodies:
            if name == actor:
                return body
        raise PacketError("foreign", f"no actor {actor!r}; actors: {[n for n, _ in bodies]}")
    for _, body in bodies:
        if any(_BONES[side][0] in body for side in SIDES):
            return body
    raise PacketError("no_hands", "no actor has leftHand or rightHand bones")


def _vector(entry: Any, keys: str) -> list[float] | None:
    if not isinstance(entry, dict):
        return None
    values = entry.get("position" if keys == "xyz" else "rotation")
    if not isinstance(values, dict):
        return None
    out = [values.get(k) for k in keys]
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in out):
        return None
    return out  # type: ignore[return-value]


def hand_keypoints(body: Mapping[str, Any], side: Side) -> FloatArray | None:
    """(21, 3) m world positions of one hand's bones, or ``None`` if any bone is missing or bad."""
    rows = [_vector(body.get(name), "xyz") for name in _BONES[side]]
    if any(r is None for r in rows):
        return None
    points = np.array(rows, dtype=np.float64)
    return points if np.all(np.isfinite(points)) else None


def wrist_frame(keypoints: FloatArray, side: Side) -> tuple[FloatArray, FloatArray]:
    """World pose of the wrist frame from a hand's (21, 3) keypoints: ``(origin (3,), world_R_wrist (3, 3))``.

    +x: wrist to middle knuckle; +z: dorsal (from the index and little knuckles and
    the side); +y = z x x. Returns NaNs for a degenerate (collapsed) hand.
    """
    origin = keypoints[0]
    x = keypoints[9] - origin
    across = keypoints[5] - keypoints[17]  # little knuckle to index knuckle: towards the thumb
    z = np.cross(x, across) if side == "right" else np.cross(across, x)
    x_norm, z_norm = np.linalg.norm(x), np.linalg.norm(z)
    if x_norm < 1e-6 or z_norm < 1e-9:
        return origin, np.full((3, 3), np.nan)
    x, z = x / x_norm, z / z_norm
    return origin, np.stack([x, np.cross(z, x), z], axis=1)


def to_wrist_frame(keypoints: FloatArray, side: Side) -> FloatArray:
    """(5, 3) m fingertips in the wrist frame from (21, 3) world keypoints."""
    origin, rot = wrist_frame(keypoints, side)
    return (keypoints[TIP_ROWS] - origin) @ rot


def packet_to_frame(data: bytes, timestamp: float, actor: str | None = None) -> HandFrame:
    """One datagram to a :class:`HandFrame` stamped ``timestamp``.

    Raises:
        PacketError: the datagram cannot be used (see ``DROP_REASONS``).
    """
    body = select_actor(decode_payload(data), actor)
    hands: dict[str, FloatArray | None] = {}
    for side in SIDES:
        points = hand_keypoints(body, side)
        tips = to_wrist_frame(points, side) if points is not None else None
        hands[side] = tips if tips is not None and np.all(np.isfinite(tips)) else None
    if hands["left"] is None and hands["right"] is None:
        raise PacketError("no_hands", "neither hand has all 21 bones with finite positions")
    return HandFrame.from_hands(timestamp, left=hands["left"], right=hands["right"])


def encode_packet(
    hands: Mapping[str, FloatArray],
    *,
    actor: str = "Operator",
    timestamp: float = 0.0,
    rotations: Mapping[str, FloatArray] | None = None,
    compress: bool = False,
) -> bytes:
    """A Studio JSON v3 datagram from world keypoints per side ((21, 3) m, Y-up).

    ``rotations`` gives each side's bone quaternions (21, 4) wxyz (identity by default).
    """
    body: dict[str, Any] = {}
    for side, points in hands.items():
        points = np.asarray(points, dtype=np.float64).reshape(N_KEYPOINTS, 3)
        quats = (
            np.asarray(rotations[side])
            if rotations and side in rotations
            else np.tile([1.0, 0, 0, 0], (N_KEYPOINTS, 1))
        )
        for name, p, q in zip(_BONES[side], points, quats, strict=True):
            body[name] = {
                "position": {"x": float(p[0]), "y": float(p[1]), "z": float(p[2])},
                "rotation": {"x": float(q[1]), "y": float(q[2]), "z": float(q[3]), "w": float(q[0])},
            }
    doc = {
        "version": 3,
        "fps": 100,
        "scene": {"timestamp": timestamp, "actors": [{"name": actor, "body": body}], "props": []},
    }
    raw = json.dumps(doc).encode("utf-8")
    if compress:
        import lz4.frame

        return lz4.frame.compress(raw)
    return raw


# --------------------------------------------------------------------------- receiver


@dataclass(frozen=True)
class ReceiverCounters:
    """Datagram counts of a :class:`RokokoReceiver`; ``dropped`` by reason."""

    packets: int
    frames: int
    dropped: Mapping[str, int]

    @property
    def dropped_total(self) -> int:
        return sum(self.dropped.values())


class RokokoReceiver:
    """Listens for Rokoko Studio datagrams on a thread and keeps the newest frame.

    Bad datagrams are counted by reason and skipped; the thread never dies of one.
    Frames are stamped with ``clock()`` at receipt; a frame older than
    ``stale_after_s`` makes :meth:`status` report stale.
    """

    def __init__(
        self,
        *,
        host: str = "0.0.0.0",
        port: int = DEFAULT_PORT,
        actor: str | None = None,
        stale_after_s: float = 0.25,
        join_timeout_s: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.host, self._port, self.actor = host, port, actor
        self.stale_after_s, self.join_timeout_s = stale_after_s, join_timeout_s
        self._clock = clock
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._sock: socket.socket | None = None
        self._latest: HandFrame | None = None
        self._packets = 0
        self._frames = 0
        self._dropped = dict.fromkeys(DROP_REASONS, 0)
        self.last_error: str | None = None

    @property
    def port(self) -> int:
        """The bound port (the real one when constructed with ``port=0``)."""
        return self._sock.getsockname()[1] if self._sock is not None else self._port

    def start(self) -> None:
        """Bind the socket and start the receiving thread."""
        if self._thread is not None:
            return
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.bind((self.host, self._port))
        except OSError as exc:
            sock.close()
            raise DeviceError(
                f"cannot listen for Rokoko Studio on {self.host}:{self._port}: {exc}. "
                "Is another receiver running? Choose another --port and set it in Studio's custom streaming."
            ) from exc
        sock.settimeout(0.05)
        self._sock = sock
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="rokoko-receiver", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the thread (joined with a timeout) and close the socket."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(self.join_timeout_s)
            self._thread = None
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def __enter__(self) -> RokokoReceiver:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def handle(self, data: bytes) -> HandFrame | None:
        """Process one datagram (what the thread does with each); returns the frame or ``None``."""
        now = self._clock()
        try:
            frame = packet_to_frame(data, now, self.actor)
        except PacketError as exc:
            with self._lock:
                self._packets += 1
                self._dropped[exc.reason] += 1
                self.last_error = str(exc)
            return None
        with self._lock:
            self._packets += 1
            self._frames += 1
            self._latest = frame
        return frame

    def _run(self) -> None:
        sock = self._sock
        assert sock is not None
        while not self._stop.is_set():
            try:
                data = sock.recv(MAX_DATAGRAM)
            except TimeoutError:
                continue
            except OSError:
                if self._stop.is_set():
                    break
                continue
            self.handle(data)

    def latest(self) -> HandFrame | None:
        with self._lock:
            return self._latest

    def counters(self) -> ReceiverCounters:
        with self._lock:
            return ReceiverCounters(packets=self._packets, frames=self._frames, dropped=dict(self._dropped))

    def status(self) -> InputStatus:
        with self._lock:
            latest, frames, dropped = self._latest, self._frames, sum(self._dropped.values())
        age = None if latest is None else self._clock() - latest.timestamp
        return InputStatus(frames=frames, dropped=dropped, age_s=age, stale=age is None or age > self.stale_after_s)


__all__ = [
    "DEFAULT_PORT",
    "DROP_REASONS",
    "N_FINGERS",
    "PacketError",
    "ReceiverCounters",
    "RokokoReceiver",
    "bone_names",
    "decode_payload",
    "encode_packet",
    "hand_keypoints",
    "is_lz4",
    "packet_to_frame",
    "select_actor",
    "to_wrist_frame",
    "wrist_frame",
]
