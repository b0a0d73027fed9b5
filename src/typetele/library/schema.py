"""The data model of a dexterous manipulation type, parsed and checked from a dict.

A type file (JSON) looks like::

    {
      "id": "tip_pinch", "name": "Tip Pinch", "category": "general_grasp",
      "description": "...",
      "attributes": {"hand_posture": "...", "object_categories": [...], "contact_parts": [...],
                     "part_geometry": [...], "grasp_direction": "...", "purpose": [...]},
      "roles": {"hand": {"finger_roles": {"thumb": "thumb", "index": "index",
                                           "middle": "fixed", "ring": "fixed"},
                         "objects": [{"shape": "sphere", "size": [0.006], "size_class": "tiny",
                                      "pos": [x, y, z], "fingers": ["thumb", "index"]}],
                         "postures": {"leap_right": {"stretch": {joint: rad}, "contract": {joint: rad}},
                                      "leap_left": {...}}}},
      "hand_roles": {"left": "hand", "right": "hand"},
      "operator": {"open": "what the operator's open hand makes the robot do", "close": "..."}
    }

A role's ``holds`` name the test objects its contract posture must hold whatever the
direction of gravity (``{"name", "bodies": [{"name", "mass", "parts": [{shape, size, pos,
quat}]}]}``, right palm frame); a non-grasp type's ``function`` names its physics test
(``{"test": "palm_press", "posture": "contract"}``); a bimanual type's ``pair`` places both
palms around shared bodies (``{"palms": {"left": {pos, quat}, "right": ...}, "bodies": [...]}``,
pair frame). :mod:`typetele.library.hold_test` and :mod:`typetele.library.function_test` run them.

A single-hand type has one role, ``"hand"``, that either hand may take. A bimanual
type has a role per hand (``holder`` and ``operator``, say) and ``hand_roles`` says
which hand takes which. ``finger_roles`` maps each robot finger to the human finger
that drives it, or to ``"fixed"``: held at its stretch posture. Fingers a type does
not list follow the human finger of the same name.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.errors import LibraryError, UnknownNameError
from typetele.library.taxonomy import CATEGORIES, is_bimanual
from typetele.robots.fingers import FINGERS, SIDES
from typetele.robots.hands import HANDS

FloatArray = npt.NDArray[np.float64]

FIXED = "fixed"
SINGLE_HAND_ROLE = "hand"
ATTRIBUTE_TEXT_FIELDS = ("hand_posture", "grasp_direction")
ATTRIBUTE_LIST_FIELDS = ("object_categories", "contact_parts", "part_geometry", "purpose")
OBJECT_SHAPES = ("sphere", "cylinder", "box", "capsule", "loop", "none")
FUNCTION_TESTS = ("palm_press", "index_poke", "hook_pull", "edge_sweep", "palm_up_support")
POSTURE_NAMES = ("stretch", "contract")
SIZE_CLASSES = ("tiny", "small", "medium", "large", "extra_large")
_ID_PATTERN = re.compile(r"^[a-z][a-z0-9_]*$")


@dataclass(frozen=True, kw_only=True)
class Attributes:
    """The six annotated attributes of the paper (used by retrieval)."""

    hand_posture: str
    object_categories: tuple[str, ...]
    contact_parts: tuple[str, ...]
    part_geometry: tuple[str, ...]
    grasp_direction: str
    purpose: tuple[str, ...]

    def as_dict(self) -> dict[str, Any]:
        return {
            "hand_posture": self.hand_posture,
            "object_categories": list(self.object_categories),
            "contact_parts": list(self.contact_parts),
            "part_geometry": list(self.part_geometry),
            "grasp_direction": self.grasp_direction,
            "purpose": list(self.purpose),
        }


@dataclass(frozen=True, kw_only=True)
class RepresentativeObject:
    """The object a posture was designed to close on.

    Attributes:
        shape: one of ``OBJECT_SHAPES`` (see :mod:`typetele.library.shapes`).
        size: sphere (radius,), cylinder or capsule (radius, half-length), box (half-extents x3),
            loop (centre-line radius m, tube radius m, half-angle rad).
        size_class: one of ``SIZE_CLASSES``.
        pos: (3,) m centre in the palm frame of the right hand (mirrored for the left).
        quat: (4,) wxyz orientation in the same frame.
        fingers: robot fingers that close on this object (empty: every moving finger).
        travel: m; a movable part (a trigger, a pump head) that the contract posture
            pushes this far past first contact. 0 for a rigid object.
    """

    shape: str
    size: tuple[float, ...]
    size_class: str
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    fingers: tuple[str, ...] = ()
    travel: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "shape": self.shape,
            "size": list(self.size),
            "size_class": self.size_class,
            "pos": list(self.pos),
            "quat": list(self.quat),
        }
        if self.fingers:
            out["fingers"] = list(self.fingers)
        if self.travel:
            out["travel"] = self.travel
        return out


@dataclass(frozen=True, kw_only=True)
class Posture:
    """Stretch and contract joint angles of one hand, ``{joint name: rad}``."""

    stretch: Mapping[str, float]
    contract: Mapping[str, float]


@dataclass(frozen=True, kw_only=True)
class Part:
    """One solid of a test object: shape, size (as for :class:`RepresentativeObject`), pose."""

    shape: str
    size: tuple[float, ...]
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)

    def as_dict(self) -> dict[str, Any]:
        return {"shape": self.shape, "size": list(self.size), "pos": list(self.pos), "quat": list(self.quat)}


@dataclass(frozen=True, kw_only=True)
class Hinge:
    """A body's hinge to an earlier body of the same test (the two halves of a pair of scissors).

    Attributes:
        to: name of the body it turns on.
        pos: (3,) m a point on the axis; axis: (3,) its direction (same frame as the parts).
        range: (2,) rad, the turn allowed from the pose the parts are given in.
    """

    to: str
    pos: tuple[float, float, float]
    axis: tuple[float, float, float]
    range: tuple[float, float]

    def as_dict(self) -> dict[str, Any]:
        return {"to": self.to, "pos": list(self.pos), "axis": list(self.axis), "range": list(self.range)}


@dataclass(frozen=True, kw_only=True)
class HoldBody:
    """A rigid test object made of parts (poses in the right palm frame, or the pair frame).

    Attributes:
        name: what it stands for ("bead", "kettle handle").
        mass: kg, spread over the parts by volume.
        parts: its solids.
        hinge: where it turns on another body of the test; ``None``: a free body.
    """

    name: str
    mass: float
    parts: tuple[Part, ...]
    hinge: Hinge | None = None

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name, "mass": self.mass, "parts": [p.as_dict() for p in self.parts]}
        if self.hinge is not None:
            out["hinge"] = self.hinge.as_dict()
        return out


@dataclass(frozen=True, kw_only=True)
class HoldTest:
    """Objects the contract posture must hold at once (each moves < 2 cm in every gravity direction)."""

    name: str
    bodies: tuple[HoldBody, ...]

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "bodies": [b.as_dict() for b in self.bodies]}


@dataclass(frozen=True, kw_only=True)
class PalmPose:
    """A palm frame's pose in the pair frame of a bimanual type: position m, orientation wxyz."""

    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]

    def as_dict(self) -> dict[str, Any]:
        return {"pos": list(self.pos), "quat": list(self.quat)}


@dataclass(frozen=True, kw_only=True)
class PairSpec:
    """How a bimanual type's two hands share their object(s) (the pair test).

    Attributes:
        palms: side -> that hand's palm pose in the pair frame.
        bodies: the shared object(s), parts posed in the pair frame.
    """

    palms: Mapping[str, PalmPose]
    bodies: tuple[HoldBody, ...]

    def as_dict(self) -> dict[str, Any]:
        return {
            "palms": {side: pose.as_dict() for side, pose in self.palms.items()},
            "bodies": [b.as_dict() for b in self.bodies],
        }


@dataclass(frozen=True, kw_only=True)
class FunctionSpec:
    """The physics test of a non-grasp type: which one (``FUNCTION_TESTS``) and in which posture."""

    test: str
    posture: str = "contract"

    def as_dict(self) -> dict[str, Any]:
        return {"test": self.test, "posture": self.posture}


@dataclass(frozen=True, kw_only=True)
class Role:
    """What one hand does in a type: its finger roles, design object and postures per hand model."""

    name: str
    finger_roles: Mapping[str, str]
    postures: Mapping[str, Posture]
    objects: tuple[RepresentativeObject, ...] = ()
    holds: tuple[HoldTest, ...] = ()

    def human_finger(self, robot_finger: str) -> str:
        """The human finger driving ``robot_finger``, or ``"fixed"``."""
        return self.finger_roles.get(robot_finger, robot_finger)


@dataclass(frozen=True, kw_only=True)
class ManipulationType:
    """One dexterous manipulation type of the library.

    Attributes (beyond the file's basics):
        operator: {"open": text, "close": text}: what the robot hand does while the operator's
            hand is open (the stretch posture) and closed (the contract posture).
        function: the physics test of a non-grasp type.
        pair: the shared object(s) and palm poses of a bimanual type's pair test.
    """

    id: str
    name: str
    category: str
    description: str
    attributes: Attributes
    roles: Mapping[str, Role]
    hand_roles: Mapping[str, str]
    operator: Mapping[str, str] = field(default_factory=dict)
    function: FunctionSpec | None = None
    pair: PairSpec | None = None
    source: str = "<memory>"
    extra: Mapping[str, Any] = field(default_factory=dict)

    @property
    def bimanual(self) -> bool:
        return is_bimanual(self.category)

    @property
    def hands(self) -> tuple[str, ...]:
        """Hand models that have postures for every role of this type, sorted."""
        per_role = [set(role.postures) for role in self.roles.values()]
        return tuple(sorted(set.intersection(*per_role))) if per_role else ()

    def role_for(self, side: str) -> Role:
        """The role the ``side`` (left/right) hand takes."""
        if side not in self.hand_roles:
            raise UnknownNameError(f"side of type {self.id}", side, self.hand_roles)
        return self.roles[self.hand_roles[side]]

    def posture(self, hand: str, role: str | None = None) -> Posture:
        """Stretch and contract posture of hand model ``hand`` (e.g. ``leap_right``) in ``role``.

        ``role`` defaults to the single role of a single-hand type, or to the role the
        hand's side takes in a bimanual one.
        """
        if role is None:
            side = "left" if hand.endswith("_left") else "right"
            chosen = self.role_for(side) if side in self.hand_roles else next(iter(self.roles.values()))
        else:
            if role not in self.roles:
                raise UnknownNameError(f"role of type {self.id}", role, self.roles)
            chosen = self.roles[role]
        if hand not in chosen.postures:
            raise UnknownNameError(
                f"hand with postures for type {self.id!r} role {chosen.name!r}", hand, chosen.postures
            )
        return chosen.postures[hand]

    def as_dict(self) -> dict[str, Any]:
        """The JSON form of this type (what a type file holds)."""
        roles: dict[str, Any] = {}
        for name, role in self.roles.items():
            entry: dict[str, Any] = {"finger_roles": dict(role.finger_roles)}
            if role.objects:
                entry["objects"] = [o.as_dict() for o in role.objects]
            if role.holds:
                entry["holds"] = [h.as_dict() for h in role.holds]
            entry["postures"] = {
                hand: {"stretch": dict(p.stretch), "contract": dict(p.contract)} for hand, p in role.postures.items()
            }
            roles[name] = entry
        out: dict[str, Any] = {
            "id": self.id,
            "name": self.name,
            "category": self.category,
            "description": self.description,
            "attributes": self.attributes.as_dict(),
            "roles": roles,
            "hand_roles": dict(self.hand_roles),
        }
        if self.operator:
            out["operator"] = dict(self.operator)
        if self.function is not None:
            out["function"] = self.function.as_dict()
        if self.pair is not None:
            out["pair"] = self.pair.as_dict()
        out.update(self.extra)
        return out


# --------------------------------------------------------------------------- parsing


def _is_finite_number(value: Any) -> bool:
    """A real number (not a bool) that is a finite 64-bit float; huge integers are not."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:  # an int too large for a float
        return False


def _show(value: Any, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters, so one error stays one short line."""
    try:
        text = repr(value)
    except ValueError:  # an int past Python's digit limit
        return f"an integer of about {int(value.bit_length() * 0.30103)} digits"
    return text if len(text) <= limit else f"{text[: limit - 5]}...{text[-2:]}"


class _Reader:
    """Field access that raises :class:`LibraryError` naming the file and field path."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, path: str, problem: str) -> LibraryError:
        return LibraryError(self.source, path, problem)

    def mapping(self, value: Any, path: str) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            raise self.fail(path, f"expected an object, got {type(value).__name__}")
        return value

    def get(self, obj: Mapping[str, Any], key: str, path: str) -> Any:
        if key not in obj:
            raise self.fail(f"{path}{key}", "missing (required)")
        return obj[key]

    def text(self, obj: Mapping[str, Any], key: str, path: str = "") -> str:
        value = self.get(obj, key, path)
        if not isinstance(value, str) or not value.strip():
            raise self.fail(f"{path}{key}", f"expected a non-empty string, got {_show(value)}")
        return value.strip()

    def texts(self, obj: Mapping[str, Any], key: str, path: str = "") -> tuple[str, ...]:
        value = self.get(obj, key, path)
        if not isinstance(value, list) or not value or not all(isinstance(v, str) and v.strip() for v in value):
            raise self.fail(f"{path}{key}", f"expected a non-empty list of strings, got {_show(value)}")
        return tuple(v.strip() for v in value)

    def numbers(self, value: Any, path: str, length: int | None = None) -> tuple[float, ...]:
        if not isinstance(value, list) or not all(_is_finite_number(v) for v in value):
            raise self.fail(path, f"expected a list of finite numbers, got {_show(value)}")
        if length is not None and len(value) != length:
            raise self.fail(path, f"expected {length} numbers, got {len(value)}")
        return tuple(float(v) for v in value)

    def choice(self, value: Any, path: str, valid: tuple[str, ...]) -> str:
        if value not in valid:
            raise self.fail(path, f"{_show(value)} is not one of {', '.join(valid)}")
        return str(value)


def _parse_joint_map(reader: _Reader, value: Any, path: str) -> dict[str, float]:
    joints = reader.mapping(value, path)
    if not joints:
        raise reader.fail(path, "expected at least one joint angle")
    out: dict[str, float] = {}
    for joint, angle in joints.items():
        if not _is_finite_number(angle):
            raise reader.fail(f"{path}.{joint}", f"expected an angle in radians, got {_show(angle)}")
        out[str(joint)] = float(angle)
    return out


def _parse_shape(reader: _Reader, obj: Mapping[str, Any], path: str) -> tuple[str, tuple[float, ...]]:
    """Shape name and sizes, checked: count per shape, positive, a loop's tube inside its radius."""
    from typetele.library.shapes import SHAPE_SIZES

    shape = reader.choice(reader.get(obj, "shape", f"{path}."), f"{path}.shape", OBJECT_SHAPES)
    size = reader.numbers(obj.get("size", []), f"{path}.size")
    expected = SHAPE_SIZES[shape]
    if len(size) != expected:
        raise reader.fail(f"{path}.size", f"a {shape} needs {expected} numbers, got {len(size)}")
    if any(s <= 0 for s in size):
        raise reader.fail(f"{path}.size", f"sizes must be positive metres, got {list(size)}")
    if shape == "loop" and not (size[1] < size[0] and size[2] <= np.pi + 1e-9):
        raise reader.fail(
            f"{path}.size", f"a loop is (radius, tube radius < radius, half-angle <= pi rad), got {list(size)}"
        )
    return shape, size


def _parse_pose(reader: _Reader, obj: Mapping[str, Any], path: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    pos = reader.numbers(obj.get("pos", [0, 0, 0]), f"{path}.pos", 3)
    quat = reader.numbers(obj.get("quat", [1, 0, 0, 0]), f"{path}.quat", 4)
    if abs(np.linalg.norm(quat) - 1.0) > 1e-3:
        raise reader.fail(f"{path}.quat", f"expected a unit quaternion (wxyz), got {list(quat)}")
    return pos, quat


def _parse_object(reader: _Reader, value: Any, path: str) -> RepresentativeObject:
    obj = reader.mapping(value, path)
    shape, size = _parse_shape(reader, obj, path)
    size_class = reader.choice(reader.get(obj, "size_class", f"{path}."), f"{path}.size_class", SIZE_CLASSES)
    pos, quat = _parse_pose(reader, obj, path)
    fingers = obj.get("fingers", [])
    if not isinstance(fingers, list):
        raise reader.fail(f"{path}.fingers", f"expected a list of fingers, got {_show(fingers)}")
    for finger in fingers:
        reader.choice(finger, f"{path}.fingers", FINGERS)
    travel = obj.get("travel", 0.0)
    if not _is_finite_number(travel) or not 0.0 <= travel <= 0.1:
        raise reader.fail(f"{path}.travel", f"expected metres between 0 and 0.1, got {_show(travel)}")
    return RepresentativeObject(
        shape=shape,
        size=size,
        size_class=size_class,
        pos=pos,  # type: ignore[arg-type]
        quat=quat,  # type: ignore[arg-type]
        fingers=tuple(fingers),
        travel=float(travel),
    )


def _parse_body(reader: _Reader, value: Any, path: str) -> HoldBody:
    raw = reader.mapping(value, path)
    mass = raw.get("mass")
    if not _is_finite_number(mass) or not 0.0 < mass <= 50.0:
        raise reader.fail(f"{path}.mass", f"expected kg, valid: more than 0 and up to 50, got {_show(mass)}")
    parts_raw = raw.get("parts")
    if not isinstance(parts_raw, list) or not parts_raw:
        raise reader.fail(f"{path}.parts", f"expected a non-empty list of parts, got {_show(parts_raw)}")
    parts = []
    for i, part in enumerate(parts_raw):
        part_path = f"{path}.parts[{i}]"
        part = reader.mapping(part, part_path)
        shape, size = _parse_shape(reader, part, part_path)
        if shape == "none":
            raise reader.fail(f"{part_path}.shape", "a part needs a solid shape, not 'none'")
        pos, quat = _parse_pose(reader, part, part_path)
        parts.append(Part(shape=shape, size=size, pos=pos, quat=quat))  # type: ignore[arg-type]
    hinge = None
    if "hinge" in raw:
        h = reader.mapping(raw["hinge"], f"{path}.hinge")
        axis = reader.numbers(reader.get(h, "axis", f"{path}.hinge."), f"{path}.hinge.axis", 3)
        if np.linalg.norm(axis) < 1e-9:
            raise reader.fail(f"{path}.hinge.axis", "expected a non-zero direction")
        low, high = reader.numbers(reader.get(h, "range", f"{path}.hinge."), f"{path}.hinge.range", 2)
        if not low < high:
            raise reader.fail(f"{path}.hinge.range", f"expected [low, high] rad with low < high, got {[low, high]}")
        hinge = Hinge(
            to=reader.text(h, "to", f"{path}.hinge."),
            pos=reader.numbers(reader.get(h, "pos", f"{path}.hinge."), f"{path}.hinge.pos", 3),  # type: ignore[arg-type]
            axis=axis,  # type: ignore[arg-type]
            range=(low, high),
        )
    name = reader.text(raw, "name", f"{path}.")
    return HoldBody(name=name, mass=float(mass), parts=tuple(parts), hinge=hinge)


def _parse_bodies(reader: _Reader, value: Any, path: str) -> tuple[HoldBody, ...]:
    if not isinstance(value, list) or not value:
        raise reader.fail(path, f"expected a non-empty list of bodies, got {_show(value)}")
    bodies = tuple(_parse_body(reader, b, f"{path}[{i}]") for i, b in enumerate(value))
    for i, body in enumerate(bodies):
        earlier = [b.name for b in bodies[:i]]
        if body.hinge is not None and body.hinge.to not in earlier:
            raise reader.fail(f"{path}[{i}].hinge.to", f"{body.hinge.to!r} is not an earlier body; valid: {earlier}")
    return bodies


def _parse_hold(reader: _Reader, value: Any, path: str) -> HoldTest:
    raw = reader.mapping(value, path)
    bodies = _parse_bodies(reader, raw.get("bodies"), f"{path}.bodies")
    return HoldTest(name=reader.text(raw, "name", f"{path}."), bodies=bodies)


def _parse_pair(reader: _Reader, value: Any) -> PairSpec:
    raw = reader.mapping(value, "pair")
    palms_raw = reader.mapping(reader.get(raw, "palms", "pair."), "pair.palms")
    if set(palms_raw) != set(SIDES):
        raise reader.fail("pair.palms", f"expected a palm pose for 'left' and 'right', got {sorted(palms_raw)}")
    palms = {}
    for side in SIDES:
        pos, quat = _parse_pose(reader, reader.mapping(palms_raw[side], f"pair.palms.{side}"), f"pair.palms.{side}")
        palms[side] = PalmPose(pos=pos, quat=quat)  # type: ignore[arg-type]
    return PairSpec(palms=palms, bodies=_parse_bodies(reader, raw.get("bodies"), "pair.bodies"))


def _parse_function(reader: _Reader, value: Any) -> FunctionSpec:
    raw = reader.mapping(value, "function")
    test = reader.choice(reader.get(raw, "test", "function."), "function.test", FUNCTION_TESTS)
    posture = reader.choice(raw.get("posture", "contract"), "function.posture", POSTURE_NAMES)
    return FunctionSpec(test=test, posture=posture)


def _parse_operator(reader: _Reader, value: Any) -> dict[str, str]:
    raw = reader.mapping(value, "operator")
    out = {}
    for key in ("open", "close"):
        out[key] = reader.text(raw, key, "operator.")
    unknown = sorted(set(raw) - {"open", "close"})
    if unknown:
        raise reader.fail(f"operator.{unknown[0]}", "unknown key; valid: open, close")
    return out


def _parse_role(reader: _Reader, name: str, value: Any) -> Role:
    path = f"roles.{name}"
    raw = reader.mapping(value, path)
    roles_raw = reader.mapping(raw.get("finger_roles", {}), f"{path}.finger_roles")
    finger_roles: dict[str, str] = {}
    for robot_finger, human in roles_raw.items():
        reader.choice(robot_finger, f"{path}.finger_roles", FINGERS)
        finger_roles[robot_finger] = reader.choice(human, f"{path}.finger_roles.{robot_finger}", (*FINGERS, FIXED))
    postures_raw = reader.mapping(reader.get(raw, "postures", f"{path}."), f"{path}.postures")
    if not postures_raw:
        raise reader.fail(f"{path}.postures", "expected postures for at least one hand (e.g. leap_right)")
    postures: dict[str, Posture] = {}
    for hand, pair in postures_raw.items():
        if hand not in HANDS:
            valid = ", ".join(sorted(HANDS))
            raise reader.fail(f"{path}.postures", f"{_show(hand)} is not a hand model; valid: {valid}")
        pair = reader.mapping(pair, f"{path}.postures.{hand}")
        stretch = _parse_joint_map(
            reader, reader.get(pair, "stretch", f"{path}.postures.{hand}."), f"{path}.postures.{hand}.stretch"
        )
        contract = _parse_joint_map(
            reader, reader.get(pair, "contract", f"{path}.postures.{hand}."), f"{path}.postures.{hand}.contract"
        )
        if set(stretch) != set(contract):
            differ = sorted(set(stretch) ^ set(contract))
            raise reader.fail(f"{path}.postures.{hand}", f"stretch and contract name different joints: {differ}")
        postures[str(hand)] = Posture(stretch=stretch, contract=contract)
    objects_raw = raw.get("objects", [])
    if not isinstance(objects_raw, list):
        raise reader.fail(f"{path}.objects", f"expected a list of objects, got {type(objects_raw).__name__}")
    objects = tuple(_parse_object(reader, o, f"{path}.objects[{i}]") for i, o in enumerate(objects_raw))
    holds_raw = raw.get("holds", [])
    if not isinstance(holds_raw, list):
        raise reader.fail(f"{path}.holds", f"expected a list of hold tests, got {type(holds_raw).__name__}")
    holds = tuple(_parse_hold(reader, h, f"{path}.holds[{i}]") for i, h in enumerate(holds_raw))
    return Role(name=name, finger_roles=finger_roles, postures=postures, objects=objects, holds=holds)


def parse_type(data: Any, source: str = "<memory>") -> ManipulationType:
    """Build a :class:`ManipulationType` from its JSON form, checking every field.

    Raises:
        LibraryError: naming ``source``, the field and what would be valid.
    """
    reader = _Reader(source)
    raw = reader.mapping(data, "<root>")
    type_id = reader.text(raw, "id")
    if not _ID_PATTERN.match(type_id):
        raise reader.fail("id", f"{type_id!r} must be lower_snake_case (letters, digits, underscores)")
    category = reader.choice(reader.get(raw, "category", ""), "category", CATEGORIES)
    attrs_raw = reader.mapping(reader.get(raw, "attributes", ""), "attributes")
    attributes = Attributes(
        hand_posture=reader.text(attrs_raw, "hand_posture", "attributes."),
        object_categories=reader.texts(attrs_raw, "object_categories", "attributes."),
        contact_parts=reader.texts(attrs_raw, "contact_parts", "attributes."),
        part_geometry=reader.texts(attrs_raw, "part_geometry", "attributes."),
        grasp_direction=reader.text(attrs_raw, "grasp_direction", "attributes."),
        purpose=reader.texts(attrs_raw, "purpose", "attributes."),
    )
    roles_raw = reader.mapping(reader.get(raw, "roles", ""), "roles")
    roles = {str(name): _parse_role(reader, str(name), value) for name, value in roles_raw.items()}
    if not roles:
        raise reader.fail("roles", "expected at least one role")
    hand_roles_raw = reader.mapping(raw.get("hand_roles", {}), "hand_roles")
    hand_roles: dict[str, str] = {}
    for side, role in hand_roles_raw.items():
        reader.choice(side, "hand_roles", SIDES)
        hand_roles[str(side)] = reader.choice(role, f"hand_roles.{side}", tuple(roles))
    if is_bimanual(category):
        if set(hand_roles) != set(SIDES):
            raise reader.fail("hand_roles", "a bimanual type must give a role to both 'left' and 'right'")
    else:
        if len(roles) != 1:
            raise reader.fail("roles", f"a single-hand type has exactly one role, got {sorted(roles)}")
        only = next(iter(roles))
        hand_roles = hand_roles or {"left": only, "right": only}
    pair = _parse_pair(reader, raw["pair"]) if "pair" in raw else None
    if pair is not None and not is_bimanual(category):
        raise reader.fail("pair", "only a bimanual type has a pair test")
    known = {"id", "name", "category", "description", "attributes", "roles", "hand_roles"}
    known |= {"operator", "function", "pair"}
    return ManipulationType(
        id=type_id,
        name=reader.text(raw, "name"),
        category=category,
        description=reader.text(raw, "description"),
        attributes=attributes,
        roles=roles,
        hand_roles=hand_roles,
        operator=_parse_operator(reader, raw["operator"]) if "operator" in raw else {},
        function=_parse_function(reader, raw["function"]) if "function" in raw else None,
        pair=pair,
        source=source,
        extra={k: v for k, v in raw.items() if k not in known},
    )
