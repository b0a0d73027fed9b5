"""The console's 3D robot for a robot station: the local model posed from the streamed palms and hand joints."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from typetele.core.pose import Pose
from typetele.errors import TypeteleError
from typetele.sim.world import WRIST_SITE, prefix
from typetele.teleop.remote_scene import RemoteScene, hand_family_of
from typetele.teleop.rig import SimRig

SIDES = ("left", "right")


def _moved_robot(offsets: dict[str, np.ndarray], flexion: float) -> SimRig:
    """A simulated robot with each palm moved by ``offsets`` from home and the fingers part-closed."""
    robot = SimRig(None, camera=False)
    world = robot.world
    for side in SIDES:
        arm, hand = world.arms[side], world.hands[side]
        mujoco.mj_forward(world.model, world.data)
        arm.sync()
        home = arm.read_pose()
        arm.place(Pose(home.pos + offsets[side], home.quat))
        lower, upper = hand.limits[:, 0], hand.limits[:, 1]
        hand.reset(lower + flexion * (upper - lower))
    mujoco.mj_forward(world.model, world.data)
    for side in SIDES:
        world.arms[side].sync()
        world.hands[side].sync()
    return robot


def _palm(model, data, side: str) -> np.ndarray:
    return data.site_xpos[model.site(f"{prefix(side)}hand_{WRIST_SITE}").id].copy()


def _hand_bodies(model, side: str) -> list[int]:
    return [b for b in range(model.nbody) if model.body(b).name.startswith(f"{prefix(side)}hand_")]


def test_the_scene_puts_palms_and_fingers_where_the_robot_says():
    robot = _moved_robot({"left": np.array([0.05, 0.04, 0.06]), "right": np.array([-0.04, -0.05, 0.08])}, 0.4)
    scene = RemoteScene(robot.rig)
    pos, quat = scene.body_poses()
    source = robot.world
    for side in SIDES:
        np.testing.assert_allclose(_palm(scene.model, scene.data, side), _palm(source.model, source.data, side),
                                   atol=1e-3)
        bodies = _hand_bodies(scene.model, side)
        assert len(bodies) > 5
        np.testing.assert_allclose(pos[bodies], source.data.xpos[bodies], atol=1.5e-3)
        dots = np.abs(np.sum(quat[bodies] * source.data.xquat[bodies], axis=1))
        assert dots.min() > 1 - 1e-4, "every finger link turned as the robot's"
    far = _palm(scene.model, scene.data, "right")
    # the arm follows when the robot moves on
    robot.world.arms["right"].place(Pose(robot.rig.arms["right"].read_pose().pos + np.array([0.0, 0.0, -0.05]),
                                         robot.rig.arms["right"].read_pose().quat))
    mujoco.mj_forward(robot.world.model, robot.world.data)
    robot.world.arms["right"].sync()
    scene.body_poses()
    np.testing.assert_allclose(_palm(scene.model, scene.data, "right"),
                               _palm(robot.world.model, robot.world.data, "right"), atol=1e-3)
    assert np.linalg.norm(_palm(scene.model, scene.data, "right") - far) > 0.04


def test_a_hand_the_simulator_has_no_model_of_is_a_clear_error():
    assert hand_family_of({"right": SimRig(None, camera=False).world.hands["right"].joint_names}) == "leap"
    with pytest.raises(TypeteleError, match="match none of the simulator's"):
        hand_family_of({"right": ("j1", "j2")})


@pytest.mark.slow
def test_a_robot_station_process_is_posed_for_the_console():
    """A real station process streaming over the real link: the scene's palms are the station's."""
    from typetele.bench.link import station_process
    from typetele.station.remote_robot import connect_robot

    with station_process() as (_, url), connect_robot(url) as robot:
        scene = RemoteScene(robot.rig)
        scene.body_poses()
        for side in SIDES:
            world_T_palm = robot.rig.world_T_base[side].compose(robot.rig.arms[side].read_pose())
            np.testing.assert_allclose(_palm(scene.model, scene.data, side), world_T_palm.pos, atol=1e-3)
        q = robot.rig.hands["right"].read_joints()
        assert np.all(np.isfinite(q))
