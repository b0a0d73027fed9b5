import numpy as np
import pytest

from typetele.devices import HandFrame
from typetele.errors import UnknownNameError
from typetele.mapping import HandMapper, InterpolationMapper, projection_ratios
from typetele.mapping.errors import MappingError


def frame(hands, left, right, t=0.0):
    return HandFrame.from_hands(t, left=hands["left"].fingertips(left), right=hands["right"].fingertips(right))


def vectors(library, type_id, side):
    return library.vectors(type_id, f"leap_{side}")


@pytest.fixture
def mapper(library, calibration):
    return InterpolationMapper(library, calibration, type_id="power_grasp", max_step_rad=None)


def test_is_a_hand_mapper(mapper):
    assert isinstance(mapper, HandMapper)
    assert mapper.sides == ("left", "right")
    assert mapper.joint_names("right")[0] == "if_mcp"


def test_calibrated_stretch_gives_stretch_angles_and_contract_gives_contract(library, mapper, hands):
    at_stretch = mapper.map(frame(hands, 0.0, 0.0))
    at_contract = mapper.map(frame(hands, 1.0, 1.0))
    for side in ("left", "right"):
        v = vectors(library, "power_grasp", side)
        np.testing.assert_allclose(at_stretch.hand(side), v.stretch, atol=1e-9)
        np.testing.assert_allclose(at_contract.hand(side), v.contract, atol=1e-9)
    np.testing.assert_allclose(at_stretch.ratios, 0.0, atol=1e-12)
    np.testing.assert_allclose(at_contract.ratios, 1.0, atol=1e-12)


def test_monotone_between_stretch_and_contract(library, mapper, hands):
    v = vectors(library, "power_grasp", "right")
    qs = np.array([mapper.map(frame(hands, f, f)).hand("right") for f in np.linspace(0, 1, 21)])
    direction = np.sign(v.contract - v.stretch)
    steps = np.diff(qs, axis=0) * direction
    assert np.all(steps >= -1e-12)
    assert np.all(qs.max(axis=0) - qs.min(axis=0) > 0.1)


def test_clipped_outside_the_calibrated_range(library, mapper, hands, calibration):
    cal = calibration.hands["right"]
    axis = cal.contract - cal.stretch
    beyond_stretch = HandFrame.from_hands(0.0, left=hands["left"].fingertips(0), right=cal.stretch - 0.5 * axis)
    beyond_contract = HandFrame.from_hands(0.0, left=hands["left"].fingertips(0), right=cal.contract + 0.5 * axis)
    v = vectors(library, "power_grasp", "right")
    np.testing.assert_allclose(mapper.map(beyond_stretch).hand("right"), v.stretch)
    np.testing.assert_allclose(mapper.map(beyond_contract).hand("right"), v.contract)


def test_ratio_is_the_papers_projection(mapper, hands, calibration):
    rng = np.random.default_rng(0)
    tips = np.stack([hands[s].fingertips(0.4) for s in ("left", "right")]) + rng.normal(0, 0.01, (2, 5, 3))
    got = mapper.map(HandFrame.from_hands(0.0, left=tips[0], right=tips[1])).ratios
    stretch, contract = calibration.stacked()
    for h in range(2):
        for f in range(5):
            d = contract[h, f] - stretch[h, f]
            expected = np.clip(np.dot(tips[h, f] - stretch[h, f], d) / np.dot(d, d), 0, 1)
            assert got[h, f] == pytest.approx(expected)
    np.testing.assert_allclose(projection_ratios(tips, stretch, contract), got)


def test_hands_are_mapped_independently(library, mapper, hands):
    out = mapper.map(frame(hands, 1.0, 0.0))
    np.testing.assert_allclose(out.hand("left"), vectors(library, "power_grasp", "left").contract)
    np.testing.assert_allclose(out.hand("right"), vectors(library, "power_grasp", "right").stretch)


def test_finger_roles_fixed_and_reassigned(library, calibration, hands):
    mapper = InterpolationMapper(library, calibration, type_id="tip_pinch", max_step_rad=None)
    v = vectors(library, "tip_pinch", "right")
    model_joints = mapper.joint_names("right")
    middle = [model_joints.index(j) for j in ("mf_mcp", "mf_rot", "mf_pip", "mf_dip")]
    ring = [model_joints.index(j) for j in ("rf_mcp", "rf_rot", "rf_pip", "rf_dip")]
    flex = np.array([0.0, 0.0, 1.0, 1.0, 0.0])  # human middle and ring contracted, little stretched
    q = mapper.map(HandFrame.from_hands(0.0, left=hands["left"].fingertips(0), right=hands["right"].fingertips(flex)))
    np.testing.assert_allclose(q.hand("right")[middle], v.stretch[middle])  # fixed: stays at its posture
    np.testing.assert_allclose(q.hand("right")[ring], v.stretch[ring])  # follows the human little finger
    flex = np.array([0.0, 0.0, 0.0, 0.0, 1.0])
    q = mapper.map(HandFrame.from_hands(0.0, left=hands["left"].fingertips(0), right=hands["right"].fingertips(flex)))
    np.testing.assert_allclose(q.hand("right")[ring], v.contract[ring])


def test_missing_hand_holds_its_last_ratios(mapper, hands):
    first = mapper.map(frame(hands, 0.7, 0.7))
    held = mapper.map(HandFrame.from_hands(1.0, right=hands["right"].fingertips(0.0)))
    np.testing.assert_allclose(held.hand("left"), first.hand("left"))
    assert not np.allclose(held.hand("right"), first.hand("right"))


def test_unknown_type_lists_close_matches(mapper):
    with pytest.raises(UnknownNameError, match="Did you mean 'power_grasp'") as info:
        mapper.set_type("power_grap")
    assert "power_grasp" in info.value.close_matches


def test_map_before_a_type_and_uncalibrated_side_are_errors(library, calibration, hands):
    with pytest.raises(MappingError, match="set_type"):
        InterpolationMapper(library, calibration).map(frame(hands, 0, 0))
    from typetele.mapping.calibration import Calibration

    right_only = Calibration(operator="r", hands={"right": calibration.hands["right"]})
    with pytest.raises(MappingError, match="no left hand"):
        InterpolationMapper(library, right_only)
    single = InterpolationMapper(library, right_only, hands={"right": "leap_right"}, type_id="power_grasp")
    assert single.map(frame(hands, 0, 1)).q.shape == (16,)
