"""Kinesthetic teaching on the simulated LEAP hand: a pushed finger yields and stays."""

from __future__ import annotations

import numpy as np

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
