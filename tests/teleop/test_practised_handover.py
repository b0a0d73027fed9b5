"""The practised operator takes an object from its other hand as that hand holds it (a handover).

Real physics and mappers, the baseline's dex-retargeting on a tuning seed: the baseline's
giver holds the can tilted, so the receiver's scripted reach (made for an upright can)
misses it unless the operator aims at the can as it is.
"""

from __future__ import annotations

import numpy as np
import pytest

from typetele.experiment.human_grasps import human_grasps
from typetele.experiment.runner import retrieve_plans
from typetele.experiment.trial import TrialContext
from typetele.teleop.episode import operator_session, run_episode
from typetele.teleop.practised_operator import PractisedOperator

SEED = 2  # a tuning seed (0-99)


@pytest.fixture(scope="module")
def context():
    ctx = TrialContext(retrieve_plans(["handover"]))
    yield ctx
    ctx.close()


def _episode(context, system):
    sim = context.rig("handover")
    sim.reset(SEED)
    baseline = system == "retargeting"
    session, operator = operator_session(
        sim, context.plan("handover"), context.library, SEED, system=system,
        retargeting=context.retargeting() if baseline else None, human_grasps=human_grasps() if baseline else None,
        operator="practised")
    outcome = run_episode(sim, session, operator, stop_on_success=True)
    looks = [t.correction for t in operator._takes if t.side == "right" and t.looked]
    return outcome, looks


def _turn_deg(pose):
    return float(np.degrees(2 * np.arccos(min(1.0, abs(float(pose.quat[0]))))))


def test_the_receiver_reaches_for_the_can_as_the_giver_holds_it(context):
    outcome, looks = _episode(context, "retargeting")
    assert len(looks) == 1 and looks[0] is not None  # it looked once, at its reach, and saw the can held
    assert _turn_deg(looks[0]) > 20  # the baseline's giver holds the can well off upright
    assert outcome.success


def test_without_that_look_the_same_handover_fails(context, monkeypatch):
    monkeypatch.setattr(PractisedOperator, "_look_at_held", lambda self, side, t, grasp_at: None)
    outcome, _ = _episode(context, "retargeting")
    assert not outcome.success


def test_an_upright_can_changes_the_type_guided_reach_by_little(context):
    outcome, looks = _episode(context, "type_guided")
    assert len(looks) == 1 and looks[0] is not None
    assert _turn_deg(looks[0]) < 10
    assert outcome.success
