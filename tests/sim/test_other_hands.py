"""The simulator with Allegro (and Shadow) hands on the arms instead of LEAP."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from typetele.errors import TypeteleError
from typetele.library.transfer import knuckle_frame
from typetele.robots.hands import load_hand
from typetele.sim.world import World


def _knuckle_centre_world(world: World, hand_name: str, side: str) -> np.ndarray:
    hand = load_hand(hand_name)
    ids = [world.model.joint(f"{side}/hand_{hand.joint_names[hand.finger_joints[f][0]]}").id
           for f in ("index", "middle", "ring")]
    return world.data.xanchor[ids].mean(axis=0)


@pytest.fixture(scope="module")
def worlds() -> dict[str, World]:
    return {family: World.create(hand=family) for family in ("leap", "allegro")}


def test_allegro_sits_where_the_leap_knuckles_were(worlds: dict[str, World]) -> None:
    leap, allegro = worlds["leap"], worlds["allegro"]
    for side in ("left", "right"):
        site = f"{side}/hand_wrist"
        assert np.allclose(leap.data.site_xpos[leap.model.site(site).id],
                           allegro.data.site_xpos[allegro.model.site(site).id], atol=1e-6)
        a = _knuckle_centre_world(leap, f"leap_{side}", side)
        b = _knuckle_centre_world(allegro, f"allegro_{side}", side)
        assert np.linalg.norm(a - b) < 1e-3, side
        # the fingers point the same way in the world
        rl = knuckle_frame(load_hand(f"leap_{side}")).rotation[:, 0]
        ra = knuckle_frame(load_hand(f"allegro_{side}")).rotation[:, 0]
        palm_l = leap.data.xmat[leap.model.body(f"{side}/hand_palm").id].reshape(3, 3) @ rl
        palm_a = allegro.data.xmat[allegro.model.body(f"{side}/hand_palm").id].reshape(3, 3) @ ra
        assert palm_l @ palm_a > 0.999


def test_allegro_joints_follow_position_commands(worlds: dict[str, World]) -> None:
    world = worlds["allegro"]
    hand = world.hands["right"]
    assert hand.joint_names == load_hand("allegro_right").joint_names
    target = np.clip(np.full(16, 0.4), hand.limits[:, 0], hand.limits[:, 1])
    hand.command(target)
    world.step(1500)
    assert np.abs(hand.read_joints() - target).max() < 0.05
    assert np.any(np.abs(hand.read_effort()) > 0)
    world.reset()


def test_shadow_mounts_with_one_servo_per_finger_joint() -> None:
    world = World.create(hand="shadow")
    hand = world.hands["left"]
    assert hand.hand_name == "shadow_left" and len(hand.joint_names) == 24
    names = [world.model.actuator(a).name for a in range(world.model.nu)]
    hand_servos = [n for n in names if "/hand_" in n]
    assert len(hand_servos) == 2 * 24  # a servo on every joint, the wrist's included (held at 0)
    hand.command(np.zeros(24))
    world.step(10)
    assert np.all(np.isfinite(world.data.qpos))


def test_inspire_cannot_be_mounted_and_says_so() -> None:
    with pytest.raises(TypeteleError, match="one root body"):
        World.create(hand="inspire")


def test_demo_config_refuses_an_unknown_hand_family() -> None:
    from typetele.teleop.demo import DemoConfig

    with pytest.raises(TypeteleError, match="allegro"):
        DemoConfig(hand="robotiq")
    assert DemoConfig(hand="allegro").hand == "allegro"
    with pytest.raises(TypeteleError, match=r"24 joints.*holds 16 a hand.*allegro, leap"):
        DemoConfig(hand="shadow")  # it ran, and recorded not one frame
    assert mujoco.mjVERSION_HEADER > 0


@pytest.mark.parametrize("family", ["allegro", "shadow"])
def test_another_hand_picks_the_ball_and_places_it_in_the_basket(family: str) -> None:
    """The pick-and-place task's scripted solution, in physics, with Allegro or Shadow hands on their
    transferred postures (Allegro's thumb and Shadow's fingers come in more open than LEAP's, see
    ``pick_place.APPROACH_THUMB`` and ``APPROACH_FINGERS``)."""
    from typetele.sim.scripted import ScriptedRunner
    from typetele.sim.tasks import make_task

    result = ScriptedRunner(make_task("pick_place"), hand=family).run(0)
    assert result.success, result
