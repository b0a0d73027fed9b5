"""Kinesthetic teaching on the simulated LEAP hand: a pushed finger yields and stays."""

from __future__ import annotations

import numpy as np
import pytest

from typetele.errors import TypeteleError
from typetele.library import TypeLibrary
from typetele.library.teaching import AdmittanceGains, AdmittanceTeacher, taught_type
from typetele.sim.world import World, prefix


def _push(world: World, teacher: AdmittanceTeacher, joint: str, torque: float, seconds: float) -> None:
    dof = world.model.joint(f"{prefix('right')}hand_{joint}").dofadr[0]
    steps_per_update = 5
    dt = world.model.opt.timestep * steps_per_update
    for _ in range(int(seconds / dt)):
        world.data.qfrc_applied[dof] = torque
        world.step(steps_per_update)
        teacher.update(dt)
    world.data.qfrc_applied[dof] = 0.0


def test_pushed_finger_follows_the_push_and_stays_then_becomes_a_type() -> None:
    world = World.create()
    hand = world.hands["right"]
    teacher = AdmittanceTeacher(hand, AdmittanceGains())
    names = hand.joint_names
    mcp = names.index("if_mcp")
    start = hand.read_joints().copy()
    teacher.capture("stretch")
    _push(world, teacher, "if_mcp", 0.35, 1.0)  # a person pushes the index down (N m)
    _push(world, teacher, "if_mcp", 0.0, 0.5)  # and lets go
    after = hand.read_joints()
    assert after[mcp] - start[mcp] > 0.3
    others = [i for i in range(len(names)) if names[i] != "if_mcp"]
    assert np.abs(after[others] - start[others]).max() < 0.08
    contract = teacher.capture("contract")
    # a second, unpushed stretch of time changes nothing: the finger stays where it was left
    _push(world, teacher, "if_mcp", 0.0, 0.5)
    assert abs(hand.read_joints()[mcp] - contract[mcp]) < 0.03

    kind = taught_type(
        type_id="taught_index_hook",
        name="Taught Index Hook",
        category="non_grasp",
        description="Index bent by hand.",
        attributes={
            "hand_posture": "index bent",
            "object_categories": ["switch"],
            "contact_parts": ["lever"],
            "part_geometry": ["thin lever"],
            "grasp_direction": "from the front",
            "purpose": ["flip a switch"],
        },
        hand="leap_right",
        joint_names=names,
        stretch=teacher.captures["stretch"],
        contract=contract,
    )
    library = TypeLibrary([kind])
    library.validate_models(["leap_right", "leap_left"])
    vectors = library.vectors("taught_index_hook", "leap_left")
    assert vectors.contract[mcp] > vectors.stretch[mcp] + 0.3


def test_a_finger_pushed_against_its_stop_never_winds_its_target_past_the_limit() -> None:
    """A sustained push at the if_mcp stop (2.23 rad): the target stays at the limit, and the finger
    comes back as soon as it is pushed the other way (no wound-up target to unwind first)."""
    world = World.create()
    hand = world.hands["right"]
    teacher = AdmittanceTeacher(hand, AdmittanceGains())
    mcp = hand.joint_names.index("if_mcp")
    limits = hand.limits  # (n_joints, 2) rad, the model's
    high = limits[mcp, 1]
    dof = world.model.joint(f"{prefix('right')}hand_if_mcp").dofadr[0]
    dt = world.model.opt.timestep * 5
    highest = -np.inf
    for _ in range(int(3.0 / dt)):
        world.data.qfrc_applied[dof] = 0.6  # N m, well past what the finger needs to reach its stop
        world.step(5)
        target = teacher.update(dt)
        assert np.all(target >= limits[:, 0]) and np.all(target <= limits[:, 1]), target[mcp]
        highest = max(highest, target[mcp])
    assert hand.read_joints()[mcp] > high - 0.1  # it did reach the stop
    assert highest == pytest.approx(high, abs=1e-9)
    at_stop = hand.read_joints()[mcp]
    _push(world, teacher, "if_mcp", -0.35, 0.3)  # pushed back: it yields at once
    assert hand.read_joints()[mcp] < at_stop - 0.1


def test_teaching_needs_finite_joint_limits_of_the_right_shape() -> None:
    world = World.create()
    hand = world.hands["right"]
    with pytest.raises(TypeteleError, match="joint limits"):
        AdmittanceTeacher(hand, limits=np.zeros((3, 2)))
