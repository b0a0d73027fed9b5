"""Each task's success check means done: real scene states just short of done must not count.

The states are built in the real task scene (MuJoCo contacts from ``mj_forward``):
objects are put where a run would leave them, and a hand is "holding" an object when
its arm is placed at the task's grasp pose with the hand closed around the object
(its fingers then touch the object). A check is a function of the state alone, so a
state built this way reads exactly as the same state reached by a run.
"""

from __future__ import annotations

import functools

import mujoco
import numpy as np
import pytest

from typetele.devices.robot import Pose
from typetele.sim.scripted import PostureSource
from typetele.sim.success import SuccessMonitor
from typetele.sim.tasks import make_task
from typetele.sim.tasks.base import HandGoal, cylinder_grasp, design_pose, grasp_palm, moved, set_free_pose
from typetele.sim.world import World


@functools.cache
def _scene(name: str):
    task = make_task(name)
    return task, World.create(extras=task.build, tick=task.tick)


def fresh(name: str, seed: int = 0):
    """The task's scene reset with ``seed`` (one world per task, reused)."""
    task, world = _scene(name)
    rng = np.random.default_rng(seed)
    world.reset(settle=lambda m, d: task.reset(m, d, rng))
    return task, world


@functools.lru_cache(maxsize=1)
def _postures() -> PostureSource:
    return PostureSource()


def hold(world: World, side: str, palm: Pose, type_id: str, closure: float = 1.0, **fingers: float) -> None:
    """Put ``side``'s palm at ``palm`` (world) with its hand at ``closure`` of ``type_id``."""
    world.arms[side].place(palm, frame="world")
    world.hands[side].reset(_postures().posture(HandGoal(type_id, closure, fingers), side))


def done(task, world) -> bool:
    mujoco.mj_forward(world.model, world.data)
    return bool(task.success(world.model, world.data))


def set_speed(world: World, body: str, v: tuple[float, float, float]) -> None:
    dof = world.model.jnt_dofadr[world.model.body(body).jntadr[0]]
    world.data.qvel[dof : dof + 3] = v


# ------------------------------------------------------------------ the monitor


def test_success_counts_when_the_hold_is_confirmed():
    state = {"ok": False}
    monitor = SuccessMonitor(lambda: state["ok"], hold_s=0.2)
    for t, ok in [(0.0, True), (0.1, False), (0.3, True), (0.4, True), (0.45, True), (0.5, True), (0.6, False)]:
        state["ok"] = ok
        monitor.update(t)
    assert monitor.achieved and monitor.began_at == pytest.approx(0.3) and monitor.achieved_at == pytest.approx(0.5)


# ------------------------------------------------------------------ place tasks


def test_pick_place_counts_the_ball_at_rest_in_the_basket_and_released():
    from typetele.sim.tasks import pick_place as P

    task, world = fresh("pick_place")
    rest = P.BASKET + np.array([0.02, -0.03, 0.008 + P.BALL_R])
    set_free_pose(world.model, world.data, "ball", rest)
    assert done(task, world)
    set_speed(world, "ball", (0.0, 0.0, -0.4))  # still falling or bouncing
    assert not done(task, world)
    set_free_pose(world.model, world.data, "ball", rest + np.array([0.0, 0.0, 0.12]))  # above the rim
    assert not done(task, world)
    # the ball in the hand over the basket, about to be released (the old check counted this)
    held = P.BASKET + np.array([0.0, 0.0, 0.09])
    set_free_pose(world.model, world.data, "ball", held)
    hold(world, "right", grasp_palm(Pose(held, [1, 0, 0, 0]), "power_sphere_grasp", "right", shift=P.BALL_SHIFT),
         "power_sphere_grasp")
    assert not done(task, world)


def test_collect_store_needs_all_three_at_rest_below_the_rim():
    from typetele.sim.tasks import collect_store as C

    task, world = fresh("collect_store")
    floor = C.BASKET[2] + 0.008
    rest = {"doll": [-0.08, -0.1, C.TORSO_R], "broom": [0.06, 0.05, C.BRUSH_HALF[2]],
            "basketball": [-0.08, 0.1, C.BALL_R]}
    for name, (dx, dy, h) in rest.items():
        set_free_pose(world.model, world.data, name, np.array([C.BASKET[0] + dx, C.BASKET[1] + dy, floor + h]))
    assert done(task, world)
    # the doll 5 cm above the rim (the old check counted up to 5 cm above it)
    top = C.BASKET[2] + 0.008 + 2 * C.BASKET_INNER[2]
    set_free_pose(world.model, world.data, "doll", np.array([C.BASKET[0] - 0.08, C.BASKET[1] - 0.1, top + 0.05]))
    assert not done(task, world)


def test_handover_needs_the_can_in_the_right_hand_alone():
    from typetele.sim.tasks import handover as H

    task, world = fresh("handover")
    set_free_pose(world.model, world.data, "can", H.MEET)
    up = [0.0, 0.0, 1.0]
    take = cylinder_grasp(H.MEET + np.array([0, 0, H.RECEIVER_Z]), up, H.TYPE, "right", palm_normal=[0, 1, 0],
                          fingers=[1, 0, 0])
    hold(world, "right", take, H.TYPE)
    assert done(task, world)
    give = cylinder_grasp(H.MEET + np.array([0, 0, H.GIVER_Z]), up, H.TYPE, "left", palm_normal=[0, -1, 0],
                          fingers=[1, 0, 0])
    hold(world, "left", give, H.TYPE)  # the giver has not let go yet
    assert not done(task, world)


def test_pour_pan_needs_the_contents_at_rest_in_the_basket_and_the_pan_still_held():
    from typetele.sim.tasks import pour_pan as P

    task, world = fresh("pour_pan")
    pan = np.array([P.BASKET[0] - 0.05, P.BASKET[1] - 0.25, P.BASKET[2] + 2 * P.BASKET_INNER[2] + 0.12])
    set_free_pose(world.model, world.data, "pan", pan)
    grip = pan + P.GRIP_ROOT + P.GRIP_AT * P.HANDLE_DIR
    hold(world, "right", cylinder_grasp(grip, P.HANDLE_DIR, P.TYPE, "right", palm_normal=[0, 0, -1],
                                        fingers=[1, 0, 0]), P.TYPE)
    for i in range(P.N_CONTENTS):
        spot = P.BASKET + np.array([0.05 * (i - 1), 0.02, 0.008 + 0.012])
        set_free_pose(world.model, world.data, f"food{i}", spot)
    assert done(task, world)
    set_speed(world, "food1", (0.0, 0.2, -0.5))  # still tumbling in
    assert not done(task, world)
    set_speed(world, "food1", (0.0, 0.0, 0.0))
    # the pan dropped: it lies beside the basket, no hand on it
    world.arms["right"].place(Pose(pan + np.array([0.0, -0.3, 0.2]), [1, 0, 0, 0]), frame="world")
    set_free_pose(world.model, world.data, "pan", np.array([pan[0], pan[1] - 0.1, P.BASKET[2] + P.PAN_FLOOR]))
    assert not done(task, world)


# ------------------------------------------------------------------ tools


def _strip_at_cut(task, world) -> np.ndarray:
    """Put the strip where the right hand holds it for the scripted cut; returns its near end."""
    from typetele.sim.tasks import scissors as S

    near = task.layout["strip"] + np.array([0.0, 0.0, S.STRIP_UP])
    start = 0.0
    for i, length in enumerate([S.HELD_LEN] + [S.SEG_LEN] * S.N_SEG):
        set_free_pose(world.model, world.data, f"strip{i}", near + np.array([0.0, start + length / 2, 0.0]),
                      [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)])
        start += length
    return near


def _close_blades(world, *, shut: bool) -> None:
    """Set the hanging scissors open, or shut with their closed blades pointing down (as the left hand leaves them)."""
    from typetele.sim.tasks import scissors as S

    m, d = world.model, world.data
    d.qpos[m.joint("scissors_hinge").qposadr[0]] = 0.0 if shut else float(S.G["open"])
    d.qpos[m.joint("scissors_pin").qposadr[0]] = float(S.G["blades"] - S.G["root_open"]) if shut else 0.0
    mujoco.mj_forward(m, d)


def _stroke(task, world) -> None:
    """One close of the blades: open, then shut, the task's mechanism watching."""
    _close_blades(world, shut=False)
    task.tick(world.model, world.data)
    _close_blades(world, shut=True)
    task.tick(world.model, world.data)


def test_scissors_closed_without_the_strip_cut_nothing():
    task, world = fresh("scissors")  # the strip still stands in its clip, well below the blades
    _stroke(task, world)
    assert task.cut_joint is None and not task.notched
    assert np.all(world.data.eq_active == 1)
    assert not done(task, world)


def test_scissors_cut_the_strip_in_one_close_and_count_once_the_piece_has_fallen():
    from typetele.sim.tasks import scissors as S

    task, world = fresh("scissors")
    m, d = world.model, world.data
    near = _strip_at_cut(task, world)
    _stroke(task, world)
    assert task.cut_joint == S.CUT_JOINT and not task.notched
    assert d.eq_active[m.equality(f"strip_joint{S.CUT_JOINT}").id] == 0
    assert sum(d.eq_active) == S.N_SEG - 1  # the other joints hold
    hold(world, "right", S.strip_palm(near), S.HOLD)
    hold(world, "left", moved(S.palm_for(S.scissors_upright(task.layout["scissors"])), [0, -S.INSERT, 0]), S.TYPE)
    assert not done(task, world)  # severed, but the piece has not fallen away yet
    for i in range(S.CUT_JOINT + 1, 1 + S.N_SEG):  # the cut piece drops
        adr = m.jnt_qposadr[m.body(f"strip{i}").jntadr[0]]
        d.qpos[adr + 2] -= 0.05
    assert done(task, world)
    world.arms["right"].place(moved(S.strip_palm(near), [0.0, -0.15, 0.1]), frame="world")  # the strip let go
    assert not done(task, world)


def test_scissors_that_catch_half_the_strip_notch_it_and_do_not_count():
    from typetele.sim.tasks import scissors as S

    task, world = fresh("scissors")
    near = _strip_at_cut(task, world)
    for i in range(1 + S.N_SEG):  # lower the strip so that only its top edge is between the blades' tips
        body = world.model.body(f"strip{i}")
        adr = world.model.jnt_qposadr[body.jntadr[0]]
        world.data.qpos[adr + 2] -= 0.045
    _stroke(task, world)
    assert task.notched and task.cut_joint is None
    _strip_at_cut(task, world)  # a second close across the whole strip cuts it, but not in one cut
    _stroke(task, world)
    assert task.cut_joint is not None
    hold(world, "right", S.strip_palm(near), S.HOLD)
    hold(world, "left", moved(S.palm_for(S.scissors_upright(task.layout["scissors"])), [0, -S.INSERT, 0]), S.TYPE)
    for i in range(task.cut_joint + 1, 1 + S.N_SEG):
        adr = world.model.jnt_qposadr[world.model.body(f"strip{i}").jntadr[0]]
        world.data.qpos[adr + 2] -= 0.05
    assert not done(task, world)


def test_spray_pump_sprays_a_burst_per_pull():
    from typetele.sim.tasks import spray as S

    task, world = fresh("spray")
    m, d = world.model, world.data
    trigger = m.joint("trigger_hinge").qposadr[0]
    parked = S.WATER.positions(d).copy()
    d.qpos[trigger] = S.TRAVEL
    mujoco.mj_forward(m, d)
    task.tick(m, d)
    moved_out = np.linalg.norm(S.WATER.positions(d) - parked, axis=1) > 1.0
    assert moved_out.sum() == S.BURST
    assert np.allclose(S.WATER.speeds(d)[moved_out], S.SPRAY_SPEED)
    nozzle = d.site_xpos[m.site("nozzle").id]
    assert np.all(np.linalg.norm(S.WATER.positions(d)[moved_out] - nozzle, axis=1) < 0.06)
    task.tick(m, d)  # held pulled: no second burst until the trigger comes back
    assert (np.linalg.norm(S.WATER.positions(d) - parked, axis=1) > 1.0).sum() == S.BURST
    d.qpos[trigger] = 0.0
    task.tick(m, d)
    d.qpos[trigger] = S.TRAVEL
    task.tick(m, d)
    assert (np.linalg.norm(S.WATER.positions(d) - parked, axis=1) > 1.0).sum() == 2 * S.BURST


def _wet_target(world, count: int) -> None:
    from typetele.sim.tasks import spray as S

    floor = S.TARGET + np.array([0.0, 0.0, S.TARGET_WALL + S.WATER.radius])
    points = S.WATER.positions(world.data).copy()
    if count:
        points[:count] = floor + np.array([[0.02 * (i % 4) - 0.03, 0.02 * (i // 4) - 0.03, 0.0] for i in range(count)])
    else:
        points[:] = S.PARKED + np.array([0.0, 0.0, S.WATER.radius])  # none sprayed yet
    S.WATER.place(world.data, points)


def test_spray_needs_water_on_the_target_with_the_bottle_held():
    from typetele.sim.tasks import spray as S

    task, world = fresh("spray")
    _wet_target(world, S.WETTED)
    assert not done(task, world)  # the bottle still on the table (dropped, or never lifted)
    bottle = Pose(task.layout["bottle"] + np.array([0.0, 0.0, S.LIFT]), [1, 0, 0, 0])
    set_free_pose(world.model, world.data, "bottle", bottle.pos)
    hold(world, "right", grasp_palm(bottle.compose(S.GRIP_T_BOTTLE.inverse()), S.TYPE, "right", 0), S.TYPE, index=0.0)
    assert done(task, world)
    _wet_target(world, 0)
    assert not done(task, world)  # held, but no water out yet


def _kettle_held(task, world):
    from typetele.sim.tasks import kettle as K

    lifted = task.layout["kettle"] + np.array([0.0, 0.0, 0.2])
    set_free_pose(world.model, world.data, "kettle", lifted)
    handle = lifted + np.array([0.0, 0.0, K.HANDLE_Z])
    hold(world, "right", cylinder_grasp(handle, [0, 1, 0], K.TYPE, "right", palm_normal=[0, 0, -1],
                                        fingers=[1, 0, 0]), K.TYPE)


def _pour(world, count: int, centre: np.ndarray) -> None:
    from typetele.sim.tasks import kettle as K

    points = K.WATER.positions(world.data).copy()
    if count:
        points[:count] = centre + np.array([[0.02 * (i % 3) - 0.02, 0.02 * (i // 3) - 0.02, 0.013]
                                            for i in range(count)])
    K.WATER.place(world.data, points)


def test_kettle_needs_water_in_the_bowl_with_the_kettle_held():
    from typetele.sim.tasks import kettle as K

    task, world = fresh("kettle")
    _pour(world, K.POURED, K.BOWL)
    assert not done(task, world)  # water in the bowl, the kettle on the table
    _kettle_held(task, world)
    assert done(task, world)
    _pour(world, K.POURED, K.BOWL + np.array([0.2, 0.0, 0.0]))  # poured beside the bowl
    assert not done(task, world)


def test_kettle_water_stays_in_upright_and_runs_out_of_the_spout_when_tipped():
    from typetele.sim.tasks import kettle as K

    task, world = fresh("kettle")
    m, d = world.model, world.data
    world.step(250)  # 0.5 s upright on the table
    inside = np.linalg.norm(K.WATER.positions(d)[:, :2] - task.layout["kettle"][:2], axis=1) < K.BODY_R
    assert inside.all()
    # tipped forwards (spout down) by 60 degrees, held up in the air: the water leaves by the spout
    up = task.layout["kettle"] + np.array([0.0, 0.0, 0.25])
    angle = np.radians(60)
    set_free_pose(m, d, "kettle", up, [np.cos(angle / 2), np.sin(angle / 2), 0.0, 0.0])
    m.body_gravcomp[m.body("kettle").id] = 1.0  # the kettle hangs in the air as if held
    try:
        points = K.WATER.positions(d)
        local = points - task.layout["kettle"]
        rot = np.array([[1, 0, 0], [0, np.cos(angle), -np.sin(angle)], [0, np.sin(angle), np.cos(angle)]])
        K.WATER.place(d, up + local @ rot.T)
        world.step(500)  # 1 s
        tip = d.site_xpos[m.site("spout_tip").id]
        out = np.linalg.norm(K.WATER.positions(d) - up, axis=1) > K.BODY_R + 0.05
        assert out.sum() >= K.WATER.count // 2
        assert np.all(K.WATER.positions(d)[out][:, 2] < tip[2])  # out of the spout, falling
    finally:
        m.body_gravcomp[m.body("kettle").id] = 0.0


def test_large_box_needs_the_lid_open_and_the_item_held_above_the_rim():
    from typetele.sim.tasks import large_box as L

    task, world = fresh("large_box")
    m, d = world.model, world.data
    item = np.array([L.BOX_POS[0], L.BOX_POS[1] - 0.04, L.TOP + 0.08])
    set_free_pose(m, d, "item", item)
    hold(world, "right", grasp_palm(Pose(item, [1, 0, 0, 0]), "power_sphere_grasp", "right", shift=L.BALL_SHIFT),
         "power_sphere_grasp")
    d.qpos[m.joint("lid_hinge").qposadr[0]] = np.radians(85)
    assert done(task, world)
    d.qpos[m.joint("lid_hinge").qposadr[0]] = np.radians(20)  # the lid lifted only slightly
    assert not done(task, world)
    d.qpos[m.joint("lid_hinge").qposadr[0]] = np.radians(85)
    inside = np.array([item[0], item[1], L.TOP - 0.02])  # held, but still inside the box
    set_free_pose(m, d, "item", inside)
    hold(world, "right", grasp_palm(Pose(inside, [1, 0, 0, 0]), "power_sphere_grasp", "right",
                                    shift=L.BALL_SHIFT), "power_sphere_grasp")
    assert not done(task, world)


def test_two_objects_needs_both_held_up_in_one_hand():
    from typetele.sim.tasks import two_objects as T

    task, world = fresh("two_objects")
    m, d = world.model, world.data
    cyl = task.layout["cylinder"] + np.array([0.0, 0.0, 0.1])
    grip = cyl + np.array([0.0, 0.0, T.CYL_HALF - T.GRIP_BELOW_TOP])
    palm = grasp_palm(Pose(grip, [1, 0, 0, 0]), T.TYPE, "right", 1, shift=T.CYL_SHIFT)
    cup_palm = design_pose(T.TYPE, "right", 0)
    cup = palm.compose(Pose(cup_palm.pos + T.CUP_SHIFT, cup_palm.quat)).pos
    set_free_pose(m, d, "cylinder", cyl)
    set_free_pose(m, d, "cup", cup)
    hold(world, "right", palm, T.TYPE)
    assert done(task, world)
    set_free_pose(m, d, "cylinder", task.layout["cylinder"])  # the cup held, the cylinder left on the table
    assert not done(task, world)
