"""The baseline operator's human grasps, tested through stock dex-retargeting on the LEAP hand."""

from __future__ import annotations

import numpy as np
import pytest

from typetele.devices.hand_input import HandFrame
from typetele.devices.synthetic_hand import SyntheticHand
from typetele.errors import UnknownNameError
from typetele.experiment.human_grasps import HUMAN_GRASP_FOR_TYPE, human_grasps
from typetele.kinematics import FingertipFK
from typetele.mapping.retargeting import VectorRetargetingMapper
from typetele.robots.hands import load_hand
from typetele.sim.tasks.base import design_object, design_pose


def _retargeted_tips(mapper, side, person, grasp, closure):
    """(4, 3) m LEAP fingertips (palm frame) once the mapper settles on the human grasp at ``closure``."""
    hand = load_hand(f"leap_{side}")
    order = [list(mapper.joint_names(side)).index(j) for j in hand.joint_names]
    mapper.reset()
    for k in range(60):
        tips = person.fingertips(grasp[:5] * closure * min(1.0, k / 30), thumb_abduction=grasp[5])
        q = np.asarray(mapper.map(HandFrame.from_hands(0.01 * k, **{side: tips})).hand(side))[order]
    return FingertipFK(hand).positions(q), hand.fingers


@pytest.mark.parametrize("side", ["left", "right"])
def test_an_opened_thumb_keeps_the_open_retargeted_hand_off_the_can_it_goes_round(side):
    """Without opposition the open robot thumb stands inside the can's place: the approach knocks it over."""
    mapper = VectorRetargetingMapper(hands={side: f"leap_{side}"})
    person = SyntheticHand(side=side)
    can = design_pose("handover", side).pos
    radius = design_object("handover", side).size[0]
    grasp = human_grasps(["handover"])["handover"]
    gaps = {}
    for name, g in (("opened", grasp), ("flat", np.r_[grasp[:5], 0.0])):
        tips, fingers = _retargeted_tips(mapper, side, person, g, 0.0)
        thumb = tips[fingers.index("thumb")]
        gaps[name] = float(np.linalg.norm((thumb - can)[[0, 2]])) - radius  # the can's axis runs along palm y
    assert gaps["flat"] < 0.0, gaps
    assert gaps["opened"] > 0.02, gaps


def test_the_table_gives_flexion_and_thumb_abduction_for_every_type_and_refuses_unknown_ones():
    grasps = human_grasps()
    assert set(grasps) == set(HUMAN_GRASP_FOR_TYPE)
    for type_id, grasp in grasps.items():
        assert grasp.shape == (6,) and np.all((grasp[:5] >= 0) & (grasp[:5] <= 1)), type_id
        assert grasp[5] == pytest.approx(np.radians(HUMAN_GRASP_FOR_TYPE[type_id][2]))
    assert grasps["handover"][5] > 0 and grasps["hook_pull"][5] == 0  # a hook needs no thumb
    with pytest.raises(UnknownNameError):
        human_grasps(["no_such_type"])
