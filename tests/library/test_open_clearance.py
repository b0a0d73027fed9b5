"""Test objects keep their size on a smaller hand, so they move out of its palm until its open hand
clears them as the open LEAP hand does (the gap scaled with the hand)."""

from __future__ import annotations

import numpy as np
import pytest

from typetele.library import TypeLibrary
from typetele.library.open_clearance import _key, clearance_shift, open_gap, palm_normal
from typetele.library.physics import body_in_hand
from typetele.library.posture_scene import mapped_object, mirrored_object, object_for_hand
from typetele.library.transfer import palm_map
from typetele.robots import load_hand

LIBRARY = TypeLibrary.load([])


def _design(type_id: str, role: str = "hand"):  # type: ignore[no-untyped-def]
    return LIBRARY.get(type_id).roles[role].objects[0]


@pytest.mark.parametrize("hand_name", ["shadow_right", "inspire_left"])
@pytest.mark.parametrize(("type_id", "role"), [("power_sphere_grasp", "hand"), ("thick_cylinder_grasp", "hand"),
                                               ("handover", "giver")])
def test_a_large_object_sinks_into_the_mapped_open_hand_and_is_moved_clear(type_id: str, role: str,
                                                                           hand_name: str) -> None:
    hand = load_hand(hand_name)
    obj = _design(type_id, role)
    stored = mirrored_object(obj) if hand.spec.side == "left" else obj
    leap_gap = open_gap(f"leap_{hand.spec.side}", _key([stored]))
    mapped = mapped_object(obj, hand)
    assert open_gap(hand_name, _key([mapped])) < -0.004  # the scaled map alone puts it inside the palm
    placed = object_for_hand(obj, hand)
    gap = open_gap(hand_name, _key([placed]))
    assert gap >= -1e-4
    assert gap == pytest.approx(palm_map(hand_name).scale * max(leap_gap, 0.0), abs=5e-4)
    shift = np.subtract(placed.pos, mapped.pos)
    assert shift @ palm_normal(hand_name) > 0.004  # straight out of the palm, towards the fingers' side
    assert np.linalg.norm(np.cross(shift, palm_normal(hand_name))) < 1e-9


def test_an_object_already_clear_does_not_move_and_nothing_moves_on_leap() -> None:
    bead = LIBRARY.get("tip_pinch").roles["hand"].holds[0].bodies[0]
    for hand_name in ("shadow_right", "inspire_right", "allegro_left"):
        hand = load_hand(hand_name)
        placed = body_in_hand(bead, hand).parts[0]
        assert np.allclose(placed.pos, mapped_object(bead.parts[0], hand).pos)  # type: ignore[arg-type]
    for hand_name in ("leap_right", "leap_left"):
        hand = load_hand(hand_name)
        assert np.allclose(clearance_shift(hand_name, [_design("power_sphere_grasp")],
                                           [_design("power_sphere_grasp")]), 0.0)
        assert object_for_hand(_design("power_sphere_grasp"), hand).pos == mapped_object(
            _design("power_sphere_grasp"), hand).pos


def test_a_body_of_several_parts_moves_as_one_with_its_hinge() -> None:
    """A hold body's parts (a handle and its loop, a scissors blade and its hinge) keep their places
    relative to each other: one shift for the whole body."""
    hand = load_hand("inspire_right")
    moved_any = False
    for kind in LIBRARY:
        for role in kind.roles.values():
            for hold in role.holds:
                for body in hold.bodies:
                    placed = body_in_hand(body, hand)
                    mapped = [mapped_object(p, hand) for p in body.parts]  # type: ignore[arg-type]
                    shifts = np.array([np.subtract(a.pos, b.pos) for a, b in zip(placed.parts, mapped, strict=True)])
                    assert np.allclose(shifts, shifts[0], atol=1e-12), f"{kind.id} {body.name}"
                    moved_any |= bool(np.linalg.norm(shifts[0]) > 1e-3)
                    if body.hinge is not None:
                        mapping = palm_map(hand.name)
                        hinge = mapping.point(np.asarray(body.hinge.pos)) + shifts[0]
                        assert np.allclose(placed.hinge.pos, hinge, atol=1e-12)
    assert moved_any
