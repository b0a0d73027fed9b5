"""Type adjustment: ``q' = IK(FK(q) · T_delta)``, warm-started at the original posture.

The operator offsets one or more fingertips of a type's posture (a translation in the
fingertip's own frame or the palm frame, and optionally a rotation); IK, started from
the original joint angles so the posture stays close to the original, solves for the
new angles. The other fingertips are held where they were.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from typetele.errors import TypeteleError, UnknownNameError
from typetele.kinematics import FingertipFK, FingertipIK
from typetele.library.library import TypeLibrary
from typetele.library.schema import ManipulationType, Posture
from typetele.robots.hands import load_hand

FloatArray = npt.NDArray[np.float64]
WHICH = ("stretch", "contract", "both")


@dataclass(frozen=True, kw_only=True)
class FingertipOffset:
    """A rigid offset ``T_delta`` applied to one fingertip frame.

    Attributes:
        finger: robot finger name.
        translation: (3,) m.
        rotation: (3,) rad, a rotation vector (axis times angle).
        frame: ``"tip"`` (translation and rotation in the fingertip's own frame,
            ``FK(q) · T_delta``) or ``"palm"`` (translation in the palm frame).
    """

    finger: str
    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    frame: str = "tip"


def _rotation_matrix(rotvec: FloatArray) -> FloatArray:
    angle = float(np.linalg.norm(rotvec))
    if angle < 1e-12:
        return np.eye(3)
    k = rotvec / angle
    skew = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * skew + (1 - np.cos(angle)) * skew @ skew


def adjust_posture(hand_name: str, q: FloatArray, offsets: Sequence[FingertipOffset]) -> tuple[FloatArray, float]:
    """Joint angles (n_joints,) rad with the fingertips of ``offsets`` moved; returns (q', residual m).

    Raises:
        TypeteleError: when IK cannot reach the adjusted fingertips within 2 mm.
    """
    hand = load_hand(hand_name)
    fk = FingertipFK(hand)
    positions, rotations = fk.frames(q)
    targets, frames = positions.copy(), rotations.copy()
    rotate = False
    for offset in offsets:
        if offset.finger not in hand.fingers:
            raise UnknownNameError(f"finger of {hand_name}", offset.finger, hand.fingers)
        if offset.frame not in ("tip", "palm"):
            raise TypeteleError(f"offset frame {offset.frame!r} is not one of tip, palm")
        i = hand.fingers.index(offset.finger)
        translation = np.asarray(offset.translation, dtype=np.float64)
        delta_rotation = _rotation_matrix(np.asarray(offset.rotation, dtype=np.float64))
        if offset.frame == "tip":
            targets[i] = positions[i] + rotations[i] @ translation
        else:
            targets[i] = positions[i] + translation
        frames[i] = rotations[i] @ delta_rotation
        rotate = rotate or bool(np.any(offset.rotation))
    ik = FingertipIK(hand, max_iterations=400)
    result = ik.solve(targets, q, rotations=frames if rotate else None)
    if result.residual > 2e-3:
        raise TypeteleError(
            f"{hand_name}: the adjusted fingertips are out of reach (IK residual {result.residual * 1000:.1f} mm); "
            "use a smaller offset"
        )
    return result.q, result.residual


def adjust_type(
    library: TypeLibrary,
    type_id: str,
    offsets: Sequence[FingertipOffset],
    *,
    new_id: str,
    new_name: str | None = None,
    hands: Sequence[str] = ("leap_right", "leap_left"),
    role: str | None = None,
    which: str = "contract",
) -> ManipulationType:
    """A new type: ``type_id`` with the fingertips of ``offsets`` moved in ``which`` posture(s).

    The left hand gets the mirror image of the offset (y negated in the palm frame).
    """
    if which not in WHICH:
        raise TypeteleError(f"which={which!r} is not one of {', '.join(WHICH)}")
    kind = library.get(type_id)
    roles = dict(kind.roles)
    role_names = [role] if role else list(roles)
    for name in role_names:
        if name not in roles:
            raise UnknownNameError(f"role of type {type_id}", name, roles)
        current = roles[name]
        postures: dict[str, Posture] = dict(current.postures)
        for hand_name in hands:
            vectors = library.vectors(type_id, hand_name, name)
            hand = load_hand(hand_name)
            mirror = np.array([1.0, -1.0, 1.0]) if hand.spec.side == "left" else np.ones(3)
            # the mirror image of an offset: S t for translations (palm and tip frames alike, since a
            # mirrored tip frame is S R S), -S r for rotation vectors (pseudo-vectors)
            side_offsets = [
                dataclasses.replace(
                    o,
                    translation=tuple(np.array(o.translation) * mirror),
                    rotation=tuple(np.array(o.rotation) * mirror * (-1.0 if hand.spec.side == "left" else 1.0)),
                )
                for o in offsets
            ]
            pair: Mapping[str, FloatArray] = {"stretch": vectors.stretch, "contract": vectors.contract}
            new = {}
            for key, q in pair.items():
                new[key] = adjust_posture(hand_name, q, side_offsets)[0] if which in (key, "both") else q
            postures[hand_name] = Posture(stretch=hand.mapping(new["stretch"]), contract=hand.mapping(new["contract"]))
        roles[name] = dataclasses.replace(current, postures=postures)
    return dataclasses.replace(
        kind,
        id=new_id,
        name=new_name or f"{kind.name} (adjusted)",
        description=f"{kind.description} Adjusted from {kind.id}.",
        roles=roles,
        source="<adjusted>",
    )
