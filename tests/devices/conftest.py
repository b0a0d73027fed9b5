"""Rokoko Studio datagrams built as Studio streams them, independently of typetele's encoder.

The format follows Rokoko's own plugins (the Unity plugin's JSON v3 classes, the
Blender plugin's reader): top level ``version`` 3.0, ``timecode``, ``fps`` and
``scene`` {``timestamp``, ``actors``, ``props``}; each actor ``name``, ``color``,
``meta`` (five flags), ``dimensions`` and a ``body`` of all 63 bones, each
{``position``: {x, y, z}, ``rotation``: {x, y, z, w}} in metres, Unity's axes (Y up,
left-handed), values at float32 precision as C# writes them; LZ4 frames. Positions
handed to these builders are already in Unity's axes.
"""

from __future__ import annotations

import json
import types
from collections.abc import Iterator

import lz4.frame
import numpy as np
import pytest

from typetele.devices.leap.emulator import EmulatedLeapHand

FINGERS = ("Thumb", "Index", "Middle", "Ring", "Little")
PHALANGES = ("Proximal", "Medial", "Distal", "Tip")
# The 23 body bones of the Unity plugin's BodyFrame, with a standing actor's rough positions (Unity axes).
BODY_REST = {
    "hip": (0.0, 1.0, 0.0),
    "spine": (0.0, 1.1, 0.0),
    "chest": (0.0, 1.3, 0.0),
    "neck": (0.0, 1.5, 0.0),
    "head": (0.0, 1.6, 0.0),
    "leftShoulder": (-0.05, 1.45, 0.0),
    "leftUpperArm": (-0.18, 1.45, 0.0),
    "leftLowerArm": (-0.45, 1.45, 0.0),
    "rightShoulder": (0.05, 1.45, 0.0),
    "rightUpperArm": (0.18, 1.45, 0.0),
    "rightLowerArm": (0.45, 1.45, 0.0),
    "leftUpLeg": (-0.1, 0.95, 0.0),
    "leftLeg": (-0.1, 0.5, 0.0),
    "leftFoot": (-0.1, 0.08, 0.0),
    "leftToe": (-0.1, 0.02, 0.12),
    "leftToeEnd": (-0.1, 0.02, 0.2),
    "rightUpLeg": (0.1, 0.95, 0.0),
    "rightLeg": (0.1, 0.5, 0.0),
    "rightFoot": (0.1, 0.08, 0.0),
    "rightToe": (0.1, 0.02, 0.12),
    "rightToeEnd": (0.1, 0.02, 0.2),
}


def hand_bones(side: str) -> list[str]:
    """``leftHand``, ``leftThumbProximal``, ..., ``leftLittleTip``: 21 names in keypoint order."""
    return [f"{side}Hand"] + [f"{side}{finger}{part}" for finger in FINGERS for part in PHALANGES]


def _f32(value: float) -> float:
    return float(f"{float(np.float32(value)):.9g}")


def bone(position, rotation_xyzw=(0.0, 0.0, 0.0, 1.0)) -> dict:
    """One bone entry: ``{"position": {x, y, z}, "rotation": {x, y, z, w}}``."""
    return {
        "position": dict(zip("xyz", (_f32(v) for v in position), strict=True)),
        "rotation": dict(zip("xyzw", (_f32(v) for v in rotation_xyzw), strict=True)),
    }


def tpose_hand(side: str) -> np.ndarray:
    """(21, 3) Unity-axes positions of a stretched T-pose hand at the end of the arm (palm down)."""
    sign = -1.0 if side == "left" else 1.0
    wrist = np.array([0.7 * sign, 1.45, 0.0])
    offsets = np.zeros((21, 3))
    for f, lateral in enumerate((0.03, 0.02, 0.0, -0.02, -0.035)):
        for k in range(4):
            offsets[1 + 4 * f + k] = (sign * (0.08 + 0.025 * k), 0.0, lateral)
    return wrist + offsets


def actor(
    name: str = "Actor",
    hands: dict | None = None,
    *,
    gloves: tuple[str, ...] = ("left", "right"),
    has_body: bool = True,
    has_face: bool = False,
    color=(255, 0, 0),
) -> dict:
    """An actor as Studio streams it: every hand bone is present even without gloves.

    ``hands`` maps a side to (21, 3) Unity-axes positions; a side not given gets T-pose bones.
    """
    hands = hands or {}
    body = {bone_name: bone(position) for bone_name, position in BODY_REST.items()}
    for side in ("left", "right"):
        points = np.asarray(hands[side]) if side in hands else tpose_hand(side)
        for bone_name, position in zip(hand_bones(side), points, strict=True):
            body[bone_name] = bone(position)
    entry = {
        "name": name,
        "color": list(color),
        "meta": {
            "hasGloves": bool(gloves),
            "hasLeftGlove": "left" in gloves,
            "hasRightGlove": "right" in gloves,
            "hasBody": has_body,
            "hasFace": has_face,
        },
        "dimensions": {"totalHeight": 1.75, "hipHeight": 1.0},
        "body": body,
    }
    if has_face:
        entry["face"] = {"faceId": f"{name}-face", "eyeBlinkLeft": 0.1, "jawOpen": 0.25, "tongueOut": 0.0}
    return entry


def document(actors: list[dict], *, timestamp: float = 12.5, props: list | None = None) -> dict:
    """The top-level JSON v3 document."""
    return {
        "version": 3.0,
        "timecode": "00:00:12:15",
        "fps": 100.0,
        "scene": {"timestamp": timestamp, "actors": actors, "props": props or []},
    }


def prop(name: str = "Prop") -> dict:
    return {"name": name, "color": [0, 255, 0], "type": 0, **bone((0.2, 0.9, 0.4))}


def packet(actors: list[dict], *, compress: bool = True, props: list | None = None) -> bytes:
    """The datagram: the document as compact UTF-8 JSON, in an LZ4 frame unless ``compress`` is off."""
    raw = json.dumps(document(actors, props=props), separators=(",", ":")).encode()
    return lz4.frame.compress(raw) if compress else raw


@pytest.fixture
def studio() -> types.SimpleNamespace:
    """The builders above: ``studio.actor``, ``studio.packet``, ``studio.document``, ``studio.bone``, ..."""
    return types.SimpleNamespace(
        actor=actor,
        bone=bone,
        document=document,
        hand_bones=hand_bones,
        packet=packet,
        prop=prop,
        tpose_hand=tpose_hand,
        BODY_REST=BODY_REST,
    )


@pytest.fixture
def leap_hand() -> Iterator[EmulatedLeapHand]:
    """A healthy emulated LEAP hand (16 motors, 4 Mbaud) served on a pty."""
    with EmulatedLeapHand() as hand:
        yield hand
