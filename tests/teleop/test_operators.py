"""The operator models by name, corrections on and off, and the practised operator's hand watching real contacts."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from typetele.errors import UnknownNameError
from typetele.retrieval.plan import build_plan
from typetele.teleop.operators import OPERATORS, make_operator
from typetele.teleop.practised_operator import CLOSE_RATE, MAX_RETRIES, PractisedOperator, RobotView
from typetele.teleop.scripted_operator import OperatorConfig, ScriptedOperator

from .test_scripted_operator import START, collect_store

SCENE = """
<mujoco>
  <worldbody>
    <geom name="table" type="box" size="1 1 0.01" pos="0 0 -0.01"/>
    <body name="ball" pos="0 0 0.1"><freejoint/><geom type="sphere" size="0.03" mass="0.05"/></body>
    <body name="right/hand_palm" pos="0.3 0 0.3" mocap="true">
      <geom type="sphere" size="0.01" contype="0" conaffinity="0"/>
    </body>
    <body name="right/hand_if_ds" pos="0.2 0 0.1">
      <joint name="slide" type="slide" axis="1 0 0"/><geom type="sphere" size="0.01" mass="0.01"/>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture
def scene():
    model = mujoco.MjModel.from_xml_string(SCENE)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def wrong_plan(library):
    return build_plan("collect", "test", [("doll", None, "soft_object_grasp"), ("broom", None, "small_diameter_wrap"),
                                          ("ball", None, "wide_span_grasp")], library)


def test_corrections_are_said_counted_and_can_be_turned_off(library):
    clock = {"t": 0.0}
    task, plan = collect_store(), wrong_plan(library)
    on = ScriptedOperator(task.solution(), plan, library, START, seed=0, clock=lambda: clock["t"])
    off = ScriptedOperator(task.solution(), plan, library, START, seed=0, corrections=False)
    switches = [c for c in on.commands if c.text.startswith("switch ")]
    assert len(switches) == 1 and not [c for c in off.commands if c.text.startswith("switch ")]
    assert [c.text for c in off.commands] == ["next step", "next step"]  # the plan's steps still advance
    on.start()
    assert on.corrections_said() == 0
    clock["t"] = switches[0].time + 0.01
    on.poll_commands()
    assert on.corrections_said() == 1


def test_operators_are_made_by_name(library, scene):
    class Sim:
        task = collect_store()
        world = type("World", (), {"model": scene[0], "data": scene[1]})()

    options = {"seed": 0, "clock": lambda: 0.0, "human_grasps": None}
    assert set(OPERATORS) == {"practised", "scripted"}
    scripted = make_operator("scripted", Sim(), wrong_plan(library), library, START, **options)
    practised = make_operator("practised", Sim(), wrong_plan(library), library, START, **options)
    assert type(scripted) is ScriptedOperator and isinstance(practised, PractisedOperator)
    with pytest.raises(UnknownNameError, match="expert"):
        make_operator("expert", Sim(), wrong_plan(library), library, START, **options)


def test_the_view_sees_a_robot_finger_on_an_object_not_on_the_table(scene):
    model, data = scene
    view = RobotView(model, data)
    assert view.touching()["right"] == set()
    data.qpos[model.joint("slide").qposadr[0]] = -0.165  # the fingertip onto the ball
    mujoco.mj_forward(model, data)
    assert view.touching() == {"left": set(), "right": {"index"}}
    data.qpos[model.joint("slide").qposadr[0]] = 0.0
    data.qpos[2] = 0.03  # the ball down on the table: a contact, but with the table
    mujoco.mj_forward(model, data)
    assert data.ncon > 0 and view.touching()["right"] == set()


def grasp_phases():
    """Reach with the hand half open, close it halfway where it stands, lift, let go."""
    from typetele.devices.robot import Pose
    from typetele.sim.tasks.base import HandGoal, Phase

    t = "soft_object_grasp"
    above, at = Pose([0.5, -0.2, 0.3], [1, 0, 0, 0]), Pose([0.5, -0.2, 0.2], [1, 0, 0, 0])
    return [Phase("reach", 2.0, {"right": above}, {"right": HandGoal(t, 0.2)}), Phase("approach", 1.0, {"right": at}),
            Phase("close", 1.0, {}, {"right": HandGoal(t, 0.5)}), Phase("lift", 1.0, {"right": above}),
            Phase("let go", 1.0, {}, {"right": HandGoal(t, 0.0)})]


def test_the_practised_hand_shapes_itself_and_closes_on_until_it_sees_contact(library, scene):
    model, data = scene
    plan = build_plan("grasp", "test", [("doll", None, "soft_object_grasp")], library)
    config = OperatorConfig(closure_noise=0.0, finger_tremor_m=0.0)
    op = PractisedOperator(grasp_phases(), plan, library, START, view=RobotView(model, data), seed=1, config=config)
    scripted = ScriptedOperator(grasp_phases(), plan, library, START, seed=1, config=config)
    (grasp,) = op._closings  # the reach's half-open hand is a shape on the way, not a grasp
    # before the grasp the human hand takes the phase's shape itself: no inverse of the mapper
    t = grasp.start - 0.05
    assert op.flexion("right", t) == pytest.approx(op.closure_paths["right"](t))
    assert np.abs(op.flexion("right", t) - scripted.flexion("right", t)).max() > 5e-3  # the scripted one inverts
    index = next(h for h, robots in grasp.drives.items() if "index" in robots)
    others = [h for h in grasp.drives if h != index]
    # the index fingertip rests on the ball; every other robot finger touches nothing
    data.qpos[model.joint("slide").qposadr[0]] = -0.165
    mujoco.mj_forward(model, data)
    times = np.linspace(grasp.ramp_end, grasp.watch_end - 1e-3, 50)
    for t in times:
        flexion = op.flexion("right", t)
    planned = op.closure_paths["right"](times[-1])
    assert flexion[index] == pytest.approx(planned[index])  # it sees contact: it stops there
    gain = CLOSE_RATE * (times[-1] - times[0])
    assert flexion[others] == pytest.approx(np.minimum(planned[others] + gain, 1.0))  # the others close on
    assert flexion[others].min() > planned[others].min()
    # it holds what it added through the lift, and lets go of it with the next shape
    t, gain = (grasp.watch_end + grasp.until) / 2, CLOSE_RATE * (grasp.watch_end - grasp.ramp_end)
    assert op.flexion("right", t)[others] == pytest.approx(np.minimum(op.closure_paths["right"](t)[others] + gain, 1))
    t = grasp.until + 0.1
    assert op.flexion("right", t) == pytest.approx(op.closure_paths["right"](t))


def practised(library, scene, clock):
    plan = build_plan("grasp", "test", [("doll", None, "soft_object_grasp")], library)
    return PractisedOperator(grasp_phases(), plan, library, START, view=RobotView(*scene), seed=2,
                             clock=lambda: clock["t"])


def test_a_grasp_that_lifts_nothing_is_retried_aimed_after_the_object(library, scene):
    model, data = scene
    clock = {"t": 0.0}
    op = practised(library, scene, clock)
    (lift,) = op._lifts
    assert op.duration_s == pytest.approx(op.script_s + lift.check_at - lift.approach_start)  # time for one retry
    op.start()
    data.qpos[0] += 0.05  # the ball was pushed 5 cm along x and lies where it came to rest
    mujoco.mj_forward(model, data)
    clock["t"] = lift.check_at - 0.01
    assert op.elapsed() == pytest.approx(lift.check_at - 0.01) and op.retries == []
    clock["t"] = lift.check_at + 0.01
    assert op.elapsed() == pytest.approx(lift.approach_start)  # back to where the approach started
    assert [side for _, side in op.retries] == ["right"]
    during = (lift.approach_start + lift.check_at) / 2
    aimed = op.wrist_frame(during).right.pos - super(PractisedOperator, op).wrist_frame(during).right.pos
    np.testing.assert_allclose(aimed, [0.05, 0.0, 0.0], atol=1e-9)
    later = lift.check_at + 2.0  # the aim has faded: the script's own targets again
    scripted_pos = super(PractisedOperator, op).wrist_frame(later).right.pos
    np.testing.assert_allclose(op.wrist_frame(later).right.pos, scripted_pos)
    for retry in range(2, MAX_RETRIES + 2):  # it keeps failing: retried up to MAX_RETRIES, then it goes on
        clock["t"] += lift.check_at - lift.approach_start
        op.elapsed()
        assert len(op.retries) == min(retry, MAX_RETRIES)
    assert not op.done()
    clock["t"] += op.script_s
    assert op.done()


def test_a_grasp_that_holds_the_object_up_is_not_retried(library, scene):
    model, data = scene
    clock = {"t": 0.0}
    op = practised(library, scene, clock)
    (lift,) = op._lifts
    op.start()
    data.qpos[2] += 0.05  # the ball 5 cm up ...
    data.qpos[model.joint("slide").qposadr[0]] = -0.165
    model.body("right/hand_if_ds").pos[2] += 0.05  # ... with the index fingertip on it
    mujoco.mj_forward(model, data)
    assert op.view.holds("right")
    clock["t"] = lift.check_at + 0.01
    assert op.elapsed() == pytest.approx(lift.check_at + 0.01) and op.retries == []


PARTS_SCENE = """
<mujoco>
  <worldbody>
    <geom name="table" type="box" size="1 1 0.01" pos="0 0 -0.01"/>
    <body name="lid" pos="0.5 0 0.1"><joint name="lid_hinge" type="hinge" axis="0 1 0"/>
      <geom type="box" size="0.1 0.1 0.005" pos="-0.1 0 0" mass="0.2"/></body>
    <body name="bottle" pos="0 0.5 0.05"><freejoint name="bottle"/><geom type="cylinder" size="0.03 0.05" mass="0.3"/>
      <body name="trigger" pos="0.04 0 0.03"><joint name="trigger_hinge" type="hinge" axis="0 1 0"/>
        <geom type="box" size="0.005 0.01 0.01" mass="0.01"/></body></body>
    <body name="right/hand_if_ds" pos="0 0 0.5" mocap="true"><geom type="sphere" size="0.01"/></body>
  </worldbody>
</mujoco>
"""


def test_a_hinged_lid_touched_is_held_a_trigger_only_with_its_bottle_up():
    """A hook on a lid that turns about its hinge holds it; a finger on a trigger holds nothing up until the
    bottle the trigger is part of is up (the operator's lift check after a grasp reads this)."""
    model = mujoco.MjModel.from_xml_string(PARTS_SCENE)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    view = RobotView(model, data)
    finger = model.body("right/hand_if_ds").mocapid[0]
    assert not view.holds("right")  # touching nothing
    data.mocap_pos[finger] = [0.42, 0.0, 0.114]  # the fingertip on the lid, near its hinge-free edge
    mujoco.mj_forward(model, data)
    assert view.touched_objects("right") == [model.body("lid").id] and view.holds("right")
    data.mocap_pos[finger] = data.xpos[model.body("trigger").id] + [0.014, 0.0, 0.0]  # on the trigger's face
    mujoco.mj_forward(model, data)
    assert view.touched_objects("right") == [model.body("trigger").id] and not view.holds("right")
    lift = np.array([0.0, 0.0, 0.05])
    data.qpos[model.joint("bottle").qposadr[0] + 2] += lift[2]  # the bottle 5 cm up, the finger still on its trigger
    data.mocap_pos[finger] += lift
    mujoco.mj_forward(model, data)
    assert view.touched_objects("right") == [model.body("trigger").id] and view.holds("right")
