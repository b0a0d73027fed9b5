"""The physics fit of transferred postures: close onto the objects until the type's own tests pass."""

from __future__ import annotations

import numpy as np

from typetele.library import TypeLibrary
from typetele.library.checks import check_postures
from typetele.library.design import close_finger
from typetele.library.hold_test import hold_test
from typetele.library.posture_scene import build_posture_scene
from typetele.library.transfer import HandTransfer, transfer_type
from typetele.library.transfer_fit import GEOMETRIC, role_problems


def test_an_allegro_fingertip_body_counts_as_part_of_its_finger() -> None:
    """The Allegro's tips are jointless bodies welded to the distal links; contacts on them are the finger's."""
    scene = build_posture_scene("allegro_right")
    names = {scene.model.body(b).name for b in scene.finger_bodies("index")}
    assert "ff_tip" in names and "mf_tip" not in names and "palm" not in names
    tip = scene.model.body("ff_tip").id
    assert scene.model.body(scene.jointed_body(tip)).name != "ff_tip"
    assert scene.jointed_body(scene.model.body("palm").id) == 0


def _allegro_bottle(library: TypeLibrary):  # type: ignore[no-untyped-def]
    """thick_cylinder_grasp transferred to allegro_right unfitted: (type, transfer, role result, placed objects,
    posture scene with them)."""
    kind = library.get("thick_cylinder_grasp")
    transfer = HandTransfer("allegro_right")
    (geometric,) = transfer_type(kind, transfer, library.vectors, fit=False)
    placed = [transfer.object(o) for o in kind.roles["hand"].objects]
    return kind, transfer, geometric, placed, build_posture_scene("allegro_right", placed)


def test_a_closing_allegro_finger_stops_where_its_tip_meets_the_object(library: TypeLibrary) -> None:
    _, transfer, geometric, placed, scene = _allegro_bottle(library)
    stretch = geometric.stretch.q
    end = stretch.copy()
    idx = list(transfer.target.finger_joints["thumb"])
    end[idx] = geometric.contract.q[idx] + 0.6 * (geometric.contract.q[idx] - stretch[idx])  # well past the object
    closed, _ = close_finger(scene, "thumb", stretch.copy(), end, 0.0, [o.travel for o in placed])
    q = stretch.copy()
    q[idx] = closed
    depth = scene.object_penetration(q, bodies=scene.finger_bodies("thumb"))
    assert depth < 0.005  # stopped at the surface, not driven 1-2 cm into it


def test_the_fit_turns_a_transferred_grasp_that_fails_its_tests_into_one_that_holds(library: TypeLibrary) -> None:
    kind = library.get("thick_cylinder_grasp")
    transfer = HandTransfer("allegro_right")
    (geometric,) = transfer_type(kind, transfer, library.vectors, fit=False)
    before = role_problems(kind, "hand", "allegro_right", geometric.stretch.q, geometric.contract.q)
    assert before  # as transferred it slips (or presses too deep): the fit has work to do
    (fitted,) = transfer_type(kind, transfer, library.vectors)
    assert fitted.fit is not None and fitted.fit.candidate != GEOMETRIC and fitted.fit.problems == []
    assert fitted.fit.problems_before == before
    for hold in kind.roles["hand"].holds:  # the kept posture holds under gravity in all six directions
        held = hold_test("allegro_right", fitted.stretch.q, fitted.contract.q, hold)
        assert held.ok and max(held.displacement.values()) < 0.02, held.problems
    assert not check_postures("allegro_right", fitted.stretch.q, fitted.contract.q, (), {}).self_collisions


def test_a_posture_that_already_passes_is_kept_as_transferred(library: TypeLibrary) -> None:
    kind = library.get("index_poke")
    transfer = HandTransfer("allegro_right")
    (geometric,) = transfer_type(kind, transfer, library.vectors, fit=False)
    (fitted,) = transfer_type(kind, transfer, library.vectors)
    assert fitted.fit is not None and fitted.fit.candidate == GEOMETRIC and fitted.fit.tried == 1
    assert np.array_equal(fitted.contract.q, geometric.contract.q)


def test_the_fit_never_keeps_a_self_colliding_candidate_and_never_adds_problems(library: TypeLibrary) -> None:
    transfer = HandTransfer("allegro_left")
    for type_id in ("hook_grasp", "tripod_pinch"):
        kind = library.get(type_id)
        for result in transfer_type(kind, transfer, library.vectors, refine_iterations=4):
            assert result.fit is not None
            assert len(result.fit.problems) <= len(result.fit.problems_before)
            assert not any(p.startswith("self-collision") for p in result.fit.problems) or \
                result.fit.candidate == GEOMETRIC
            role = kind.roles[result.role]
            assert not check_postures("allegro_left", result.stretch.q, result.contract.q, (),
                                      role.finger_roles).self_collisions


def test_a_transferred_edge_sweep_with_its_fingers_standing_out_is_flattened_until_it_sweeps(
        library: TypeLibrary) -> None:
    """The Allegro's transferred sweep leaves fingers standing out in front of its palm and fails its
    sweep; flattened, each finger is turned back behind the palm's front, the hand stays free of itself,
    and the fit keeps that posture. Flattened, a palm-up support still carries its plate."""
    from typetele.library.flat_hand import flattened
    from typetele.library.function_test import function_test, hand_points
    from typetele.library.hand_frame import palm_axes

    kind = library.get("edge_sweep")
    transfer = HandTransfer("allegro_right")
    (geometric,) = transfer_type(kind, transfer, library.vectors, fit=False)
    stretch, contract = geometric.stretch.q, geometric.contract.q
    assert function_test(kind, "allegro_right", stretch, contract).problems
    normal = palm_axes("allegro_right").normal
    flat = flattened("allegro_right", stretch)
    palm_front = hand_points("allegro_right", flat, "palm").dot(normal).max()
    for finger in ("index", "middle", "ring"):
        assert hand_points("allegro_right", flat, finger).dot(normal).max() <= palm_front
    assert not check_postures("allegro_right", flat, flat, (), kind.roles["hand"].finger_roles).self_collisions
    assert function_test(kind, "allegro_right", flat, contract).problems == []
    (fitted,) = transfer_type(kind, transfer, library.vectors)
    assert fitted.fit is not None and fitted.fit.candidate == "flattened stretch" and fitted.fit.problems == []
    support = library.get("palm_up_support")
    (carried,) = transfer_type(support, transfer, library.vectors, fit=False)
    assert function_test(support, "allegro_right", carried.stretch.q,
                         flattened("allegro_right", carried.contract.q)).problems == []


def test_allegro_palm_frame_faces_out_of_its_palm_box() -> None:
    """The Allegro's fingertip sites sit on the pads; its palm normal is still its palm box's face normal."""
    import mujoco

    from typetele.library.hand_frame import palm_axes
    from typetele.robots.hands import load_hand

    hand = load_hand("allegro_right")
    data = mujoco.MjData(hand.model)
    mujoco.mj_kinematics(hand.model, data)
    palm_box = next(g for g in range(hand.model.ngeom) if hand.model.geom_bodyid[g] == hand.model.body("palm").id
                    and hand.model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX)
    face_cosines = data.geom_xmat[palm_box].reshape(3, 3).T @ palm_axes("allegro_right").normal
    assert np.abs(face_cosines).max() > 0.999


def test_a_finger_pressing_too_deep_is_eased_back_towards_stretch_until_the_static_check_passes(
        library: TypeLibrary) -> None:
    """Carried 1.6 times as far as transferred, the Allegro's fingers sink into the bottle; eased, each
    finger that sank stops within EASED_DEPTH of the surface on its own stretch-to-contract line, and the
    fingers that did not sink are left alone."""
    from typetele.library.checks import MAX_SQUEEZE_DEPTH, check_role
    from typetele.library.transfer_fit import EASED_DEPTH, _eased, _excess

    kind, transfer, geometric, placed, scene = _allegro_bottle(library)
    stretch = geometric.stretch.q
    deep = transfer.target.clip(stretch + 1.6 * (geometric.contract.q - stretch))
    fingers = transfer.target.fingers
    excess = {f: _excess(scene, placed, deep, scene.finger_bodies(f)) for f in fingers}
    assert max(excess.values()) > MAX_SQUEEZE_DEPTH
    assert any("presses" in p for p in check_role(kind, "hand", "allegro_right", stretch, deep).problems)
    eased = _eased(transfer, scene, placed, stretch, deep)
    assert eased is not None
    for f in fingers:
        idx = list(transfer.target.finger_joints[f])
        after = _excess(scene, placed, eased, scene.finger_bodies(f))
        if excess[f] <= EASED_DEPTH:
            np.testing.assert_allclose(eased[idx], deep[idx], atol=1e-4)
            continue
        assert after <= EASED_DEPTH + 1e-3
        fraction = (eased[idx] - stretch[idx]) @ (deep[idx] - stretch[idx]) / np.sum((deep[idx] - stretch[idx]) ** 2)
        assert 0.0 <= fraction < 1.0
        np.testing.assert_allclose(eased[idx], stretch[idx] + fraction * (deep[idx] - stretch[idx]), atol=1e-3)
    assert not any("presses" in p for p in check_role(kind, "hand", "allegro_right", stretch, eased).problems)
    assert _eased(transfer, scene, placed, stretch, eased) is None  # nothing left to ease
