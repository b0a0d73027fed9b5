"""The experiment's arithmetic (the paper's metrics), its chart, and the observer's reading of a real MuJoCo scene."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from PIL import Image

from typetele.experiment.observer import Diagnosis, TrialObserver
from typetele.experiment.report import bar_chart, markdown_table, summarize
from typetele.experiment.trial import TrialResult
from typetele.sim.success import SuccessMonitor


def trial(task, system, seed, success, duration, kind=None):
    failure = None if success else Diagnosis(kind or "incomplete", duration, "seen")
    return TrialResult(task, system, seed, success, duration, 1.0, failure)


def test_summary_follows_the_papers_definitions():
    trials = [trial("pick_place", "type_guided", 0, True, 10.0), trial("pick_place", "type_guided", 1, True, 12.0),
              trial("pick_place", "type_guided", 2, False, 15.0, "unstable_grasp"),
              trial("pick_place", "retargeting", 0, False, 14.0, "self_collision"),
              trial("spray", "type_guided", 0, True, 8.0)]
    rows = summarize(trials, ["spray", "pick_place"])
    assert [(r["task"], r["system"]) for r in rows] == [("spray", "type_guided"), ("pick_place", "type_guided"),
                                                         ("pick_place", "retargeting")]
    tg = rows[1]
    assert tg["success_rate"] == pytest.approx(2 / 3, abs=1e-4)
    assert tg["t_all_s"] == pytest.approx(37.0)  # failures included
    assert tg["t_single_s"] == pytest.approx(11.0)  # successes only
    assert tg["trials"] == 3 and tg["failures"] == {"unstable_grasp": 1}
    assert rows[2]["t_single_s"] is None and rows[2]["success_rate"] == 0.0
    table = markdown_table(rows, titles={"pick_place": "Pick and Place"})
    assert "| Pick and Place | type_guided | 66.7% | 100.0% | 37.0 | 11.00 | 3 | 0 | 0 | unstable_grasp 1 |" in table
    assert "| Pick and Place | retargeting | 0.0% | 95.2% | 14.0 | – | 1 | 0 | 0 | self_collision 1 |" in table


def test_the_chart_is_a_png(tmp_path):
    rows = summarize([trial("pick_place", "type_guided", 0, True, 10.0),
                      trial("pick_place", "retargeting", 0, False, 14.0)], ["pick_place"])
    path = bar_chart(rows, tmp_path / "chart.png")
    with Image.open(path) as image:
        assert image.format == "PNG" and image.width > 400 and image.height > 300


def test_success_must_hold_and_counts_when_confirmed():
    state = {"ok": False}
    monitor = SuccessMonitor(lambda: state["ok"], hold_s=0.2)
    for t, ok in [(0.0, False), (0.1, True), (0.2, False), (0.3, True), (0.4, True), (0.5, True), (0.6, False)]:
        state["ok"] = ok
        monitor.update(t)
    assert monitor.achieved and monitor.achieved_at == pytest.approx(0.5)
    assert monitor.began_at == pytest.approx(0.3)
    never = SuccessMonitor(lambda: True, hold_s=0.2)
    never.update(0.0)
    never.update(0.1)
    assert not never.achieved


SCENE = """
<mujoco>
  <worldbody>
    <body name="right/hand_palm" pos="0 0 0.5" mocap="true">
      <geom type="box" size="0.05 0.05 0.01"/>
    </body>
    <body name="ball" pos="0 0 0.2"><freejoint/><geom type="sphere" size="0.03" mass="0.05"/></body>
    <body name="right/hand_if_ds" pos="0.3 0 0.5">
      <joint type="slide" axis="1 0 0"/><geom type="sphere" size="0.02" mass="0.01"/>
    </body>
    <body name="right/hand_mf_ds" pos="0.6 0 0.5">
      <joint type="slide" axis="1 0 0"/><geom type="sphere" size="0.02" mass="0.01"/>
    </body>
  </worldbody>
</mujoco>
"""


def _scene():
    model = mujoco.MjModel.from_xml_string(SCENE)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def _place(model, data, ball_z, palm_z, tips_apart=True):
    data.qpos[:3] = [0.0, 0.0, ball_z]
    data.mocap_pos[0] = [0.0, 0.0, palm_z]
    data.qpos[8] = 0.0 if tips_apart else -0.27  # the middle tip slides onto the index tip
    mujoco.mj_forward(model, data)


def test_observer_sees_a_lift_then_a_slip():
    model, data = _scene()
    observer = TrialObserver(model, data)
    observer.start()
    _place(model, data, 0.2, 0.9)
    observer.update(0.0)
    _place(model, data, 0.26, 0.30)  # palm on the ball, the ball 6 cm up: held
    observer.update(1.0)
    _place(model, data, 0.15, 0.9)  # the palm leaves, the ball falls
    observer.update(2.0)
    diagnosis = observer.diagnose(3.0)
    assert diagnosis.kind == "unstable_grasp" and diagnosis.at_s == pytest.approx(2.0)
    held, lost = diagnosis.views  # the pair a frame shows: the ball in the hand, then gone
    assert (held.label, lost.label) == ("held", "lost") and held.body == lost.body == "ball"
    assert 1.0 <= held.at_s < 2.0 <= lost.at_s


def test_observer_sees_fingers_of_one_hand_collide_and_a_miss():
    model, data = _scene()
    observer = TrialObserver(model, data)
    observer.start()
    for k in range(6):
        _place(model, data, 0.2, 0.9, tips_apart=False)  # index and middle tips overlap
        observer.update(0.05 * k)
    diagnosis = observer.diagnose(1.0)
    assert diagnosis.kind == "self_collision" and diagnosis.side == "right"
    assert diagnosis.at_s == pytest.approx(0.15)
    (view,) = diagnosis.views  # aimed at the contact, between the two fingertips
    assert view.point is not None and abs(view.point[0] - 0.315) < 0.03 and abs(view.point[2] - 0.5) < 0.03
    clean = TrialObserver(model, data, hands=("left",))
    clean.start()
    _place(model, data, 0.2, 0.9)
    clean.update(0.0)
    miss = clean.diagnose(1.0)
    assert miss.kind == "no_contact" and miss.side == "left"  # the hand the task uses
    assert np.isfinite(clean.objects["ball"].start_z)
