"""Type adjustment: ``q' = IK(FK(q) · T_delta)``, warm-started at the original posture.

The operator offsets one or more fingertips of a type's posture (a translation in the
fingertip's own frame or the palm frame, and optionally a rotation); IK, started from
the original joint angles so the posture stays close to the original, solves for the
new angles. The other fingertips are held where they were. Each fingertip's residual
(how far it lands from its target) is reported; an adjustment that would leave one
beyond a tolerance (1 mm by default) is refused.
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


DEFAULT_TOLERANCE_M = 1e-3  # how far an adjusted fingertip may land from where it was asked to go


@dataclass(frozen=True)
class PostureAdjustment:
    """The outcome of one adjusted posture.

    Attributes:
        q: (n_joints,) rad, the adjusted joint angles.
        residuals: per finger, m: how far its fingertip is from its target (the offset one's
            moved target, or where a held one was).
    """

    q: FloatArray
    residuals: Mapping[str, float]

    @property
    def residual(self) -> float:
        """The largest fingertip residual, m."""
        return max(self.residuals.values())


def solve_adjustment(
    hand_name: str, q: FloatArray, offsets: Sequence[FingertipOffset], *, tolerance: float = DEFAULT_TOLERANCE_M
) -> PostureAdjustment:
    """Joint angles (n_joints,) rad with the fingertips of ``offsets`` moved, and each fingertip's residual.

    Raises:
        TypeteleError: when a fingertip lands more than ``tolerance`` m from its target
            (the finger, its residual and the tolerance named).
    """
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise TypeteleError(f"tolerance must be a positive number of metres, got {tolerance!r}")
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
    reached = fk.positions(result.q)
    errors = np.linalg.norm(reached - targets, axis=1)
    residuals = {finger: float(e) for finger, e in zip(hand.fingers, errors, strict=True)}
    worst = max(residuals, key=residuals.__getitem__)
    if residuals[worst] > tolerance:
        raise TypeteleError(
            f"{hand_name}: the {worst} fingertip would land {residuals[worst] * 1000:.2f} mm from its target, "
            f"beyond the tolerance of {tolerance * 1000:.2f} mm: out of reach; use a smaller offset "
            "(or a larger --tolerance)"
        )
    return PostureAdjustment(q=result.q, residuals=residuals)


def adjust_posture(
    hand_name: str, q: FloatArray, offsets: Sequence[FingertipOffset], *, tolerance: float = DEFAULT_TOLERANCE_M
) -> tuple[FloatArray, float]:
    """Joint angles (n_joints,) rad with the fingertips of ``offsets`` moved; returns (q', largest residual m).

    Raises:
        TypeteleError: when a fingertip lands more than ``tolerance`` m from its target.
    """
    adjustment = solve_adjustment(hand_name, q, offsets, tolerance=tolerance)
    return adjustment.q, adjustment.residual


@dataclass(frozen=True)
class TypeAdjustment:
    """A new type made by :func:`adjust_type_report`, and the residuals of what was asked.

    Attributes:
        kind: the adjusted type.
        residuals: ``{(role, hand, posture): {finger: m}}`` for every adjusted posture; only
            the fingers given offsets are listed.
    """

    kind: ManipulationType
    residuals: Mapping[tuple[str, str, str], Mapping[str, float]]

    @property
    def residual(self) -> float:
        """The largest residual of an offset fingertip, m."""
        return max((r for per in self.residuals.values() for r in per.values()), default=0.0)


def adjust_type_report(
    library: TypeLibrary,
    type_id: str,
    offsets: Sequence[FingertipOffset],
    *,
    new_id: str,
    new_name: str | None = None,
    hands: Sequence[str] = ("leap_right", "leap_left"),
    role: str | None = None,
    which: str = "contract",
    tolerance: float = DEFAULT_TOLERANCE_M,
) -> TypeAdjustment:
    """A new type: ``type_id`` with the fingertips of ``offsets`` moved in ``which`` posture(s),
    with the residual of each moved fingertip.

    The left hand gets the mirror image of the offset (y negated in the palm frame).

    Raises:
        TypeteleError: a fingertip would land more than ``tolerance`` m from its target.
    """
    if which not in WHICH:
        raise TypeteleError(f"which={which!r} is not one of {', '.join(WHICH)}")
    kind = library.get(type_id)
    roles = dict(kind.roles)
    residuals: dict[tuple[str, str, str], dict[str, float]] = {}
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
                if which not in (key, "both"):
                    new[key] = q
                    continue
                adjustment = solve_adjustment(hand_name, q, side_offsets, tolerance=tolerance)
                new[key] = adjustment.q
                residuals[(name, hand_name, key)] = {o.finger: adjustment.residuals[o.finger] for o in offsets}
            postures[hand_name] = Posture(stretch=hand.mapping(new["stretch"]), contract=hand.mapping(new["contract"]))
        roles[name] = dataclasses.replace(current, postures=postures)
    adjusted = dataclasses.replace(
        kind,
        id=new_id,
        name=new_name or f"{kind.name} (adjusted)",
        description=f"{kind.description} Adjusted from {kind.id}.",
        roles=roles,
        source="<adjusted>",
    )
    return TypeAdjustment(kind=adjusted, residuals=residuals)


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
    tolerance: float = DEFAULT_TOLERANCE_M,
) -> ManipulationType:
    """The type of :func:`adjust_type_report` (same arguments), without the residuals."""
    return adjust_type_report(
        library,
        type_id,
        offsets,
        new_id=new_id,
        new_name=new_name,
        hands=hands,
        role=role,
        which=which,
        tolerance=tolerance,
    ).kind
