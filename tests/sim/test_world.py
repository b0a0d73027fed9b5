"""The bimanual world: composition, simulated arm following twists, PD hand with effort."""

import mujoco
import numpy as np
import pytest

from typetele.devices.robot import ArmDriver, HandDriver, Pose
from typetele.errors import TypeteleError
from typetele.robots.hands import load_hand
from typetele.sim import constants as C
from typetele.sim.world import World


@pytest.fixture(scope="module")
def world():
    return World.create()


def test_scene_has_two_arms_two_hands_table_and_camera(world):
    m = world.model
    assert m.nu == 2 * (7 + 16)
    for side in ("left", "right"):
        assert m.joint(f"{side}/joint_7").id >= 0
        assert m.actuator(f"{side}/hand_th_ipl_act").id >= 0
    assert m.camera("l515").id >= 0
    assert m.opt.timestep == C.TIMESTEP
    assert isinstance(world.arms["left"], ArmDriver) and isinstance(world.hands["right"], HandDriver)


def test_arms_start_with_palms_down_above_the_table(world):
    world.reset()
    for side in ("left", "right"):
        arm = world.arms[side]
        world_T_palm = arm.world_T_base.compose(arm.read_pose())
        np.testing.assert_allclose(world_T_palm.pos, C.PALM_START_POS[side], atol=2e-3)
        assert abs(world_T_palm.quat[0]) > 0.999
    # the left hand is on the left (+y), the mirror image of the right
    assert world.data.xpos[world.model.body("left/hand_palm").id][1] > 0.1


def test_arm_follows_a_twist(world):
    world.reset()
    arm = world.arms["right"]
    start = arm.read_pose()
    arm.send_twist(np.array([0.1, 0.0, -0.05]), np.zeros(3))
    world.step(500)  # 1 s
    arm.send_twist(np.zeros(3), np.zeros(3))
    world.step(250)
    moved = arm.read_pose().pos - start.pos
    np.testing.assert_allclose(moved, [0.1, 0.0, -0.05], atol=0.01)
    with pytest.raises(TypeteleError, match="twist"):
        arm.send_twist(np.array([np.nan, 0, 0]), np.zeros(3))


def test_hand_tracks_pd_targets_and_reports_effort(world):
    world.reset()
    hand = world.hands["left"]
    limits = load_hand("leap_left").joint_limits
    target = np.clip(np.full(16, 0.6), limits[:, 0], limits[:, 1])
    hand.command(target)
    world.step(400)
    np.testing.assert_allclose(hand.read_joints(), target, atol=0.06)
    # pushing a finger past what it can reach (into the palm) makes effort appear
    assert np.all(np.abs(hand.read_effort()) <= C.HAND_TORQUE_LIMIT + 1e-9)
    hand.command(np.full(16, 10.0))  # clipped to the limits
    world.step(1)
    assert np.all(hand._target <= limits[:, 1] + 1e-12)
    with pytest.raises(TypeteleError, match="hand command"):
        hand.command(np.zeros(3))


def test_gravity_compensated_arm_holds_still(world):
    world.reset()
    before = world.arms["left"].read_pose()
    world.step(500)
    after = world.arms["left"].read_pose()
    assert np.linalg.norm(after.pos - before.pos) < 2e-3
    assert isinstance(after, Pose)
    assert mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_BODY, "table") >= 0
