"""The scripted operator: seeded, varied between seeds, bounded, and it drives the mapper to the goals."""

from __future__ import annotations

import numpy as np
import pytest

from typetele.devices.robot import Pose
from typetele.mapping.interpolation import InterpolationMapper
from typetele.retrieval.plan import build_plan
from typetele.sim.constants import PALM_START_POS, TABLE_Z
from typetele.sim.tasks import make_task
from typetele.teleop.scripted_operator import OperatorConfig, ScriptedOperator

START = {s: Pose(PALM_START_POS[s], [1, 0, 0, 0]) for s in ("left", "right")}


def collect_store():
    task = make_task("collect_store")
    task.layout = {"doll": np.array([0.42, -0.18, TABLE_Z + 0.035]), "broom": np.array([0.62, -0.2, TABLE_Z + 0.012]),
                   "basketball": np.array([0.42, -0.40, TABLE_Z + 0.09])}
    return task


@pytest.fixture(scope="module")
def one_step_plan(library):
    return build_plan("collect", "test", [("collect all", None, "soft_object_grasp")], library)


def operator(task, plan, library, seed, **config):
    return ScriptedOperator(task.solution(), plan, library, START, seed=seed, config=OperatorConfig(**config))


def test_a_seed_gives_the_same_run_and_other_seeds_differ(library, one_step_plan):
    task = collect_store()
    a, b, c = (operator(task, one_step_plan, library, s) for s in (3, 3, 4))
    times = np.linspace(0.0, a.duration_s, 40)
    for t in times:
        assert np.array_equal(a.hand_frame(t).tips, b.hand_frame(t).tips, equal_nan=True)
        assert np.array_equal(a.wrist_frame(t).right.pos, b.wrist_frame(t).right.pos)
    assert a.commands == b.commands and a.duration_s == b.duration_s
    gap = max(np.linalg.norm(a.wrist_frame(t).right.pos - c.wrist_frame(t).right.pos) for t in times)
    assert gap > 0.002, "another seed moves differently"
    assert a.duration_s != c.duration_s


def test_delays_and_noise_stay_in_their_bounds(library, one_step_plan):
    task = collect_store()
    config = OperatorConfig()
    for seed in range(5):
        op = operator(task, one_step_plan, library, seed)
        low, high = config.reaction_s
        assert all(low <= r <= high for r in op.reactions)
        offsets = np.array(op.waypoint_offsets)
        assert np.abs(offsets[:, :3]).max() <= 2.5 * config.waypoint_noise_m + 1e-12
        assert np.abs(offsets[:, 3:]).max() <= 2.5 * config.waypoint_noise_rad + 1e-12
        phases = task.solution()
        scripted = sum(p.duration for p in phases)
        assert scripted * config.slowness[0] <= op.duration_s - config.tail_s - sum(op.reactions) + 1e-9
        assert op.duration_s - config.tail_s - sum(op.reactions) <= scripted * config.slowness[1] + 1e-9
        # after each wrist move the wrist rests near the phase's target
        for phase, (_, _t0, t1) in zip(phases, op.phase_times, strict=True):
            if "right" in phase.wrist:
                got = op.wrist_frame(t1).right.pos
                bound = np.sqrt(3) * (2.5 * config.waypoint_noise_m + config.wrist_tremor_m)
                assert np.linalg.norm(got - phase.wrist["right"].pos) <= bound + 1e-9


def test_the_mapper_reaches_each_grasps_closure(library, one_step_plan):
    task = collect_store()
    op = operator(task, one_step_plan, library, 1, closure_noise=0.0, finger_tremor_m=0.0)
    mapper = InterpolationMapper(library, op.calibration, hands={"right": "leap_right"}, type_id="soft_object_grasp")
    phases = task.solution()
    checked = 0
    for phase, (_, _, t1) in zip(phases, op.phase_times, strict=True):
        if "right" in phase.hand:
            ratios = mapper.ratios(op.hand_frame(t1).tips)[1]
            assert ratios == pytest.approx(np.full(5, phase.hand["right"].closure), abs=0.02)
            checked += 1
    assert checked >= 6


def test_the_operator_corrects_the_plan_by_voice(library, one_step_plan):
    task = collect_store()
    from typetele.voice.grammar import CommandGrammar

    grammar = CommandGrammar(library)
    said = [c.text for c in operator(task, one_step_plan, library, 0).commands]
    assert [grammar.parse(t).type_id for t in said] == ["small_diameter_wrap", "power_sphere_grasp"]
    assert all(grammar.parse(t).side == "right" for t in said)
    # a plan whose types match the task's needs only "next step" between objects
    three = build_plan("collect", "test", [("doll", None, "soft_object_grasp"), ("broom", None, "small_diameter_wrap"),
                                           ("ball", None, "power_sphere_grasp")], library)
    said = [c.text for c in operator(task, three, library, 0).commands]
    assert said == ["next step", "next step"]
    # one wrong type in the plan is corrected by voice at that step
    wrong = build_plan("collect", "test", [("doll", None, "soft_object_grasp"), ("broom", None, "small_diameter_wrap"),
                                           ("ball", None, "wide_span_grasp")], library)
    said = [c.text for c in operator(task, wrong, library, 0).commands]
    assert said[:2] == ["next step", "next step"] and grammar.parse(said[2]).type_id == "power_sphere_grasp"
    op = operator(task, three, library, 0)
    times = [c.time for c in op.commands]
    assert times == sorted(times) and op.poll_commands() == []


def test_a_hand_the_solution_never_closes_is_reported_missing(library, one_step_plan):
    op = operator(collect_store(), one_step_plan, library, 0)
    assert op.hands_used == ("right",)
    frame = op.hand_frame(1.0)
    assert frame.valid.tolist() == [False, True]
    assert np.all(np.isfinite(frame.tips[1]))


def test_with_human_grasps_the_hand_takes_the_grasp_scaled_by_closure_and_says_no_type(library, one_step_plan):
    task = collect_store()
    grasps = {"soft_object_grasp": [0.7, 0.75, 0.75, 0.75, 0.75], "small_diameter_wrap": [0.9] * 5,
              "power_sphere_grasp": [0.8, 0.85, 0.85, 0.85, 0.85]}
    op = ScriptedOperator(task.solution(), one_step_plan, library, START, seed=2,
                          config=OperatorConfig(closure_noise=0.0), human_grasps=grasps)
    typed = operator(task, one_step_plan, library, 2, closure_noise=0.0)
    assert not [c for c in op.commands if c.text.startswith("switch")]
    assert [c for c in typed.commands if c.text.startswith("switch")], "the typed operator does switch"
    for phase, (_, _, t1) in zip(task.solution(), op.phase_times, strict=True):
        goal = phase.hand.get("right")
        if goal is not None:
            assert op.flexion("right", t1) == pytest.approx(goal.closure * np.array(grasps[goal.type_id]))
    with pytest.raises(Exception, match="no human grasp for type"):
        ScriptedOperator(task.solution(), one_step_plan, library, START, human_grasps={"tip_pinch": [0.5] * 5})


def test_a_human_grasp_opens_the_thumb_in_opposition_with_the_hand_shape_and_bad_grasps_are_refused(
        library, one_step_plan):
    task = collect_store()
    opened = np.radians(40)
    grasps = {"soft_object_grasp": [0.7, 0.75, 0.75, 0.75, 0.75, opened], "small_diameter_wrap": [0.9] * 5,
              "power_sphere_grasp": [0.8, 0.85, 0.85, 0.85, 0.85, opened]}
    op = ScriptedOperator(task.solution(), one_step_plan, library, START, seed=2,
                          config=OperatorConfig(closure_noise=0.0), human_grasps=grasps)
    plain = ScriptedOperator(task.solution(), one_step_plan, library, START, seed=2,
                             config=OperatorConfig(closure_noise=0.0),
                             human_grasps={k: v[:5] for k, v in grasps.items()})
    seen = []
    for phase, (_, _, t1) in zip(task.solution(), op.phase_times, strict=True):
        goal = phase.hand.get("right")
        if goal is not None:
            want = opened if len(grasps[goal.type_id]) == 6 else 0.0
            assert op.thumb_abduction("right", t1) == pytest.approx(want)  # open approaches too (closure 0)
            assert op.flexion("right", t1) == pytest.approx(goal.closure * np.array(grasps[goal.type_id][:5]))
            seen.append((goal.closure, want))
            tips, flat = op.hand_frame(t1).tips[1], plain.hand_frame(t1).tips[1]
            np.testing.assert_allclose(tips[1:], flat[1:])  # only the thumb differs
            assert (np.linalg.norm(tips[0] - flat[0]) > 0.04) == (want > 0)  # the thumb swings out or stays
    assert (0.0, opened) in seen and any(c > 0 and a == opened for c, a in seen) and any(a == 0 for _, a in seen)
    for bad in ([0.5] * 4, [0.5] * 7, [0.5, 0.5, 0.5, float("nan"), 0.5]):
        with pytest.raises(Exception, match="must be 5 finite flexions"):
            ScriptedOperator(task.solution(), one_step_plan, library, START, human_grasps={"tip_pinch": bad})
