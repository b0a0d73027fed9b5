"""Rokoko Studio custom streaming (JSON v3 over UDP) to wrist-frame fingertips.

Wire format, as Rokoko's own plugins (Blender, Unity, Unreal) read it: one datagram
per frame, an LZ4 frame of UTF-8 JSON (plain JSON is accepted too; the two are told
apart by the LZ4 frame magic ``04 22 4D 18``)::

    {"version": 3.0, "timecode": "...", "fps": 100.0,
     "scene": {"timestamp": 12.3,
               "actors": [{"name": "Actor", "color": [r, g, b],
                           "meta": {"hasGloves": true, "hasLeftGlove": true, "hasRightGlove": true,
                                    "hasBody": true, "hasFace": false},
                           "dimensions": {"totalHeight": .., "hipHeight": ..},
                           "body": {"hip": {"position": {"x":..,"y":..,"z":..},
                                            "rotation": {"x":..,"y":..,"z":..,"w":..}},
                                    ... 63 bones ..., "rightLittleTip": {...}}}],
               "props": []}}

Positions are metres in Unity's axes: **Y up, left-handed**. They are mirrored into a
right-handed Z-up world with the Blender plugin's mapping ``(-x, -z, y)`` before any
cross product; the wrist frame of :mod:`typetele.devices.hand_input` is then built
from the bone positions (wrist, knuckles), so it does not depend on the world's
orientation or on bone-axis conventions. Each finger has the bones
``<side><Finger>{Proximal, Medial, Distal, Tip}`` (Finger in Thumb, Index, Middle,
Ring, Little). Studio streams every hand bone even for an actor without gloves, so
the actor is the one whose ``meta`` says it has gloves (or the one named), and a hand
whose glove ``meta`` marks absent is invalid.

Each job is one pure function (:func:`decode_payload`, :func:`select_actor_entry`,
:func:`glove_sides`, :func:`hand_keypoints`, :func:`wrist_frame`,
:func:`packet_to_frame`); :func:`encode_packet` is their inverse, for simulated
senders. :class:`RokokoReceiver` owns the socket and the thread; no datagram, however
hostile, stops it (see :mod:`typetele.devices.bounded_payload` for the bounds).
"""

from __future__ import annotations

import json
import math
import reprlib
import socket
import threading
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.devices.bounded_payload import PayloadError, PayloadLimits, decode_json_datagram, is_lz4_frame
from typetele.devices.errors import DeviceError
from typetele.devices.hand_input import N_FINGERS, HandFrame, InputStatus
from typetele.devices.synthetic_hand import N_KEYPOINTS, TIP_ROWS
from typetele.robots.fingers import SIDES, Side

FloatArray = npt.NDArray[np.float64]
DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 14043
LZ4_MAGIC = b"\x04\x22\x4d\x18"
MAX_DATAGRAM = 65535
LIMITS = PayloadLimits(max_datagram_bytes=MAX_DATAGRAM, max_bytes=1 << 20, max_depth=32, max_int_digits=20)
MAX_COORDINATE_M = 1000.0  # no capture volume is larger; beyond it a bone is garbage
MAX_REACH_M = 0.5  # no fingertip is this far from its wrist
FINGER_BONES = ("Thumb", "Index", "Middle", "Ring", "Little")
PARTS = ("Proximal", "Medial", "Distal", "Tip")
DROP_REASONS = ("empty", "oversize", "malformed", "truncated", "foreign", "no_hands", "internal")
TRUNK_BONES = ("hip", "spine", "chest", "neck", "head")
LIMB_BONES = {
    side: (
        f"{side}Shoulder",
        f"{side}UpperArm",
        f"{side}LowerArm",
        f"{side}UpLeg",
        f"{side}Leg",
        f"{side}Foot",
        f"{side}Toe",
        f"{side}ToeEnd",
    )
    for side in SIDES
}
_brief = reprlib.Repr()
_brief.maxstring, _brief.maxother, _brief.maxlist, _brief.maxdict = 40, 40, 6, 4


def bone_names(side: Side) -> tuple[str, ...]:
    """The 21 bone names of one hand in keypoint order: ``<side>Hand``, then 4 per finger."""
    return (f"{side}Hand", *(f"{side}{finger}{part}" for finger in FINGER_BONES for part in PARTS))


_BONES: dict[str, tuple[str, ...]] = {side: bone_names(side) for side in SIDES}
BODY_BONES: tuple[str, ...] = (*TRUNK_BONES, *(b for side in SIDES for b in (*LIMB_BONES[side], *_BONES[side])))


class PacketError(DeviceError):
    """A datagram that is not a usable Rokoko frame; ``reason`` is one of ``DROP_REASONS``."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"rokoko packet dropped ({reason}): {detail}")
        self.reason = reason


# --------------------------------------------------------------------------- axes


def studio_to_right_handed(points: npt.ArrayLike) -> FloatArray:
    """(..., 3) positions from Studio's left-handed Y-up axes to a right-handed Z-up world.

    The Blender plugin's mapping ``(x, y, z) -> (-x, -z, y)``: a mirror (determinant -1).
    """
    p = np.asarray(points, dtype=np.float64)
    return np.stack([-p[..., 0], -p[..., 2], p[..., 1]], axis=-1)


def right_handed_to_studio(points: npt.ArrayLike) -> FloatArray:
    """(..., 3) the inverse of :func:`studio_to_right_handed`: ``(x, y, z) -> (-x, z, -y)``."""
    p = np.asarray(points, dtype=np.float64)
    return np.stack([-p[..., 0], p[..., 2], -p[..., 1]], axis=-1)


# --------------------------------------------------------------------------- pure protocol functions


def is_lz4(data: bytes) -> bool:
    """Whether ``data`` starts like an LZ4 frame."""
    return is_lz4_frame(data)


def decode_payload(data: bytes) -> dict[str, Any]:
    """The JSON document of one datagram, decompressing LZ4 when the bytes say so.

    Bounded by :data:`LIMITS` (datagram and decompressed size, nesting, integer length).

    Raises:
        PacketError: ``empty``, ``oversize``, ``truncated``, ``malformed`` or ``foreign``.
    """
    try:
        doc = decode_json_datagram(data, LIMITS)
    except PayloadError as exc:
        raise PacketError(exc.reason, exc.detail) from None
    if not isinstance(doc, dict):
        raise PacketError("foreign", f"JSON {type(doc).__name__}, expected an object")
    return doc


def _is_v3(version: Any) -> bool:
    if isinstance(version, bool):
        return False
    if isinstance(version, (int, float)):
        return math.isfinite(version) and math.floor(version) == 3
    return isinstance(version, str) and version[:8].strip().replace(",", ".").split(".")[0] == "3"


def glove_sides(actor: Mapping[str, Any]) -> tuple[Side, ...]:
    """The sides whose glove the actor's ``meta`` marks present (``hasLeftGlove``, ``hasRightGlove``).

    A side's own flag wins; without it, ``hasGloves`` counts for both. No ``meta``: no gloves.
    """
    meta = actor.get("meta")
    if not isinstance(meta, dict):
        return ()
    both = meta.get("hasGloves")
    return tuple(side for side in SIDES if meta.get(f"has{side.capitalize()}Glove", both) is True)


def select_actor_entry(doc: Mapping[str, Any], actor: str | None = None) -> Mapping[str, Any]:
    """The actor object (``name``, ``meta``, ``body``, ...): the one named, else the first with gloves.

    Raises:
        PacketError: ``foreign`` for a document that is not Studio JSON v3 or lacks the named
            actor, ``no_hands`` when no actor has gloves.
    """
    if not _is_v3(doc.get("version")):
        raise PacketError("foreign", f"version {_brief.repr(doc.get('version'))}, expected Rokoko JSON v3")
    scene = doc.get("scene")
    actors = scene.get("actors") if isinstance(scene, dict) else None
    if not isinstance(actors, list):
        raise PacketError("foreign", "no scene.actors list")
    entries = [a for a in actors if isinstance(a, dict) and isinstance(a.get("body"), dict)]
    names = _brief.repr([a.get("name") for a in entries])
    if actor is not None:
        for entry in entries:
            if entry.get("name") == actor:
                return entry
        raise PacketError("foreign", f"no actor {actor!r}; actors: {names}")
    for entry in entries:
        if glove_sides(entry):
            return entry
    raise PacketError("no_hands", f"no actor has gloves (meta.hasGloves); actors: {names}")


def select_actor(doc: Mapping[str, Any], actor: str | None = None) -> Mapping[str, Any]:
    """The ``body`` of :func:`select_actor_entry`'s actor."""
    return select_actor_entry(doc, actor)["body"]


_NUMBER_TYPES = (int, float)  # compared by type(): bool is not a coordinate


def _position(entry: Any) -> tuple[float, float, float] | None:
    try:
        values = entry["position"]
        out = (values["x"], values["y"], values["z"])
    except (KeyError, TypeError, IndexError):
        return None
    if type(out[0]) in _NUMBER_TYPES and type(out[1]) in _NUMBER_TYPES and type(out[2]) in _NUMBER_TYPES:
        return out
    return None


def hand_keypoints(body: Mapping[str, Any], side: Side) -> FloatArray | None:
    """(21, 3) m positions of one hand's bones in a right-handed Z-up world, or ``None``.

    ``None`` when any bone is missing, not a finite number, or beyond
    :data:`MAX_COORDINATE_M`. Studio's left-handed positions are mirrored by
    :func:`studio_to_right_handed`.
    """
    rows = [_position(body.get(name)) for name in _BONES[side]]
    if None in rows:
        return None
    points = np.array(rows, dtype=np.float64)  # integers are at most LIMITS.max_int_digits long
    if not np.all(np.abs(points) <= MAX_COORDINATE_M):  # NaN fails the comparison too
        return None
    return studio_to_right_handed(points)


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def wrist_frame(keypoints: FloatArray, side: Side) -> tuple[FloatArray, FloatArray]:
    """World pose of the wrist frame from a hand's (21, 3) right-handed keypoints: ``(origin (3,), R (3, 3))``.

    +x: wrist to middle knuckle; +z: dorsal (from the index and little knuckles and
    the side); +y = z x x. Returns NaNs for a degenerate (collapsed) hand.
    """
    origin = keypoints[0]
    x = keypoints[9] - origin
    across = keypoints[5] - keypoints[17]  # little knuckle to index knuckle: towards the thumb
    z = _cross(x, across) if side == "right" else _cross(across, x)
    x_norm, z_norm = float(np.sqrt(x @ x)), float(np.sqrt(z @ z))
    if not (1e-6 < x_norm < np.inf and 1e-9 < z_norm < np.inf):
        return origin, np.full((3, 3), np.nan)
    x, z = x / x_norm, z / z_norm
    return origin, np.stack([x, _cross(z, x), z], axis=1)


def to_wrist_frame(keypoints: FloatArray, side: Side) -> FloatArray:
    """(5, 3) m fingertips in the wrist frame from (21, 3) right-handed world keypoints."""
    origin, rot = wrist_frame(keypoints, side)
    return (keypoints[TIP_ROWS] - origin) @ rot


def _plausible_tips(body: Mapping[str, Any], side: Side) -> FloatArray | None:
    points = hand_keypoints(body, side)
    if points is None:
        return None
    tips = to_wrist_frame(points, side)
    if not np.all(np.einsum("ij,ij->i", tips, tips) <= MAX_REACH_M**2):  # NaN fails the comparison too
        return None
    return tips


def packet_to_frame(data: bytes, timestamp: float, actor: str | None = None) -> HandFrame:
    """One datagram to a :class:`HandFrame` stamped ``timestamp``.

    A hand is valid when its glove is present (``meta``), all its 21 bones are finite
    and its fingertips lie within :data:`MAX_REACH_M` of the wrist.

    Raises:
        PacketError: the datagram cannot be used (see ``DROP_REASONS``).
    """
    entry = select_actor_entry(decode_payload(data), actor)
    gloves = glove_sides(entry)
    if not gloves:
        raise PacketError("no_hands", f"actor {_brief.repr(entry.get('name'))} has no gloves (meta)")
    body = entry["body"]
    hands = {side: _plausible_tips(body, side) if side in gloves else None for side in SIDES}
    if hands["left"] is None and hands["right"] is None:
        raise PacketError("no_hands", "no gloved hand has all 21 bones at finite, plausible positions")
    return HandFrame.from_hands(timestamp, left=hands["left"], right=hands["right"])


def _bone(position: npt.ArrayLike, quat_wxyz: npt.ArrayLike) -> dict[str, dict[str, float]]:
    p, q = np.asarray(position, dtype=np.float64), np.asarray(quat_wxyz, dtype=np.float64)
    return {
        "position": {"x": float(p[0]), "y": float(p[1]), "z": float(p[2])},
        "rotation": {"x": float(q[1]), "y": float(q[2]), "z": float(q[3]), "w": float(q[0])},
    }


def encode_packet(
    hands: Mapping[str, FloatArray],
    *,
    actor: str = "Operator",
    timestamp: float = 0.0,
    rotations: Mapping[str, FloatArray] | None = None,
    gloves: Iterable[Side] | None = None,
    compress: bool = False,
) -> bytes:
    """A Studio JSON v3 datagram from right-handed world keypoints per side ((21, 3) m).

    The keypoints are mirrored into Studio's left-handed Y-up axes
    (:func:`right_handed_to_studio`). ``rotations`` gives each side's bone quaternions
    (21, 4) wxyz, in Studio's axes, written as given (identity by default). ``gloves``
    (default: the sides in ``hands``) sets ``meta``. Like Studio, all 63 bones are
    written: a side without keypoints and the rest of the body sit at the origin.
    """
    identity = np.tile([1.0, 0.0, 0.0, 0.0], (N_KEYPOINTS, 1))
    body = {name: _bone((0.0, 0.0, 0.0), identity[0]) for name in BODY_BONES}
    for side, points in hands.items():
        studio = right_handed_to_studio(np.asarray(points, dtype=np.float64).reshape(N_KEYPOINTS, 3))
        quats = np.asarray(rotations[side]) if rotations and side in rotations else identity
        for name, p, q in zip(_BONES[side], studio, quats, strict=True):
            body[name] = _bone(p, q)
    gloved = set(hands if gloves is None else gloves)
    doc = {
        "version": 3.0,
        "timecode": "00:00:00:00",
        "fps": 100.0,
        "scene": {
            "timestamp": timestamp,
            "actors": [
                {
                    "name": actor,
                    "color": [255, 128, 0],
                    "meta": {
                        "hasGloves": bool(gloved),
                        "hasLeftGlove": "left" in gloved,
                        "hasRightGlove": "right" in gloved,
                        "hasBody": False,
                        "hasFace": False,
                    },
                    "dimensions": {"totalHeight": 1.8, "hipHeight": 1.0},
                    "body": body,
                }
            ],
            "props": [],
        },
    }
    raw = json.dumps(doc).encode("utf-8")
    if compress:
        import lz4.frame

        return lz4.frame.compress(raw)
    return raw


# --------------------------------------------------------------------------- receiver


@dataclass(frozen=True)
class ReceiverCounters:
    """Datagram counts of a :class:`RokokoReceiver`; every datagram is a frame or one drop.

    ``packets == frames + dropped_total``; ``dropped`` by reason (see ``DROP_REASONS``).
    """

    packets: int
    frames: int
    dropped: Mapping[str, int]

    @property
    def dropped_total(self) -> int:
        return sum(self.dropped.values())


class RokokoReceiver:
    """Listens for Rokoko Studio datagrams on a thread and keeps the newest frame.

    Binds ``127.0.0.1`` unless ``host`` says otherwise (``0.0.0.0`` or a LAN address
    when Studio runs on another machine). Every datagram is counted, as a frame or a
    drop by reason, and the thread goes on whatever arrives (an unforeseen error is
    counted as ``internal``). Frames are stamped with ``clock()`` at receipt; a frame
    older than ``stale_after_s`` makes :meth:`status` report stale.
    """

    def __init__(
        self,
        *,
        host: str = DEFAULT_HOST,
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
        self._arrived = threading.Event()
        self._packets = 0
        self._frames = 0
        self._dropped = dict.fromkeys(DROP_REASONS, 0)
        self.last_error: str | None = None

    @property
    def port(self) -> int:
        """The bound port (the real one when constructed with ``port=0``)."""
        return self._sock.getsockname()[1] if self._sock is not None else self._port

    @property
    def alive(self) -> bool:
        """Whether the receiving thread is running."""
        return self._thread is not None and self._thread.is_alive()

    def start(self) -> None:
        """Bind the socket and start the receiving thread."""
        if self._thread is not None:
            return
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.bind((self.host, self._port))
        except (OSError, OverflowError) as exc:
            sock.close()
            raise DeviceError(
                f"cannot listen for Rokoko Studio on {self.host}:{self._port}: {exc}. "
                "Is another receiver running? Choose another --port (or --host) and set it in Studio's "
                "custom streaming."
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
        """Process one datagram (what the thread does with each); returns the frame or ``None``.

        Never raises: a datagram that cannot be used is counted by reason.
        """
        try:
            frame = packet_to_frame(data, self._clock(), self.actor)
        except PacketError as exc:
            self._drop(exc.reason, str(exc))
            return None
        except Exception as exc:  # a bug or an input no bound foresaw: count it, keep listening
            self._drop("internal", f"rokoko packet dropped (internal): {type(exc).__name__}: {_brief.repr(exc)}")
            return None
        with self._lock:
            self._packets += 1
            self._frames += 1
            self._latest = frame
        self._arrived.set()
        return frame

    def _drop(self, reason: str, message: str) -> None:
        with self._lock:
            self._packets += 1
            self._dropped[reason] += 1
            self.last_error = message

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

    def wait_new(self, timeout_s: float) -> bool:
        """Block until a frame arrives after the last wake, at most ``timeout_s``; True when one did.

        A frame that came while nobody waited wakes the next call at once (one waiter).
        """
        arrived = self._arrived.wait(timeout_s)
        self._arrived.clear()  # before the reader's latest(): a frame after this wakes the next wait
        return arrived

    def counters(self) -> ReceiverCounters:
        """Counts so far: datagrams, frames and drops by reason."""
        with self._lock:
            return ReceiverCounters(packets=self._packets, frames=self._frames, dropped=dict(self._dropped))

    @property
    def packets(self) -> int:
        """Datagrams received so far (frames plus drops)."""
        return self.counters().packets

    @property
    def frames(self) -> int:
        """Datagrams that gave a frame."""
        return self.counters().frames

    @property
    def dropped(self) -> Mapping[str, int]:
        """Datagrams dropped, by reason (``DROP_REASONS``)."""
        return self.counters().dropped

    def status(self) -> InputStatus:
        with self._lock:
            latest, frames, dropped = self._latest, self._frames, sum(self._dropped.values())
        age = None if latest is None else self._clock() - latest.timestamp
        return InputStatus(frames=frames, dropped=dropped, age_s=age, stale=age is None or age > self.stale_after_s)


__all__ = [
    "BODY_BONES",
    "DEFAULT_HOST",
    "DEFAULT_PORT",
    "DROP_REASONS",
    "LIMITS",
    "MAX_REACH_M",
    "N_FINGERS",
    "PacketError",
    "ReceiverCounters",
    "RokokoReceiver",
    "bone_names",
    "decode_payload",
    "encode_packet",
    "glove_sides",
    "hand_keypoints",
    "is_lz4",
    "packet_to_frame",
    "right_handed_to_studio",
    "select_actor",
    "select_actor_entry",
    "studio_to_right_handed",
    "to_wrist_frame",
    "wrist_frame",
]
