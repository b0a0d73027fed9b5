import numpy as np
import pytest

from typetele.devices.synthetic_hand import (
    HUMAN_GRASPS,
    SyntheticHand,
    SyntheticHandInput,
    calibration_script,
    grasp_flexion,
    synthetic_stream,
)
from typetele.errors import TypeteleError, UnknownNameError


def test_flexing_brings_every_fingertip_closer_to_the_wrist_monotonically():
    hand = SyntheticHand()
    distances = np.array([np.linalg.norm(hand.fingertips(f), axis=1) for f in np.linspace(0, 1, 11)])
    assert np.all(np.diff(distances, axis=0) < 0)
    travel = np.linalg.norm(hand.fingertips(1.0) - hand.fingertips(0.0), axis=1)
    assert np.all(travel > 0.05)  # every fingertip travels several cm


def test_stretched_hand_points_along_x_with_thumb_towards_plus_y_on_the_right():
    right, left = SyntheticHand(side="right").fingertips(0.0), SyntheticHand(side="left").fingertips(0.0)
    assert np.all(right[1:, 0] > 0.14)  # long fingers point along +x
    assert right[0, 1] > right[4, 1]  # thumb on +y, little on -y
    np.testing.assert_allclose(left, right * [1, -1, 1])


def test_keypoints_have_21_rows_and_tips_are_rows_4_8_12_16_20():
    hand = SyntheticHand()
    keypoints = hand.keypoints(0.4)
    assert keypoints.shape == (21, 3)
    np.testing.assert_allclose(keypoints[0], 0.0)
    np.testing.assert_allclose(keypoints[[4, 8, 12, 16, 20]], hand.fingertips(0.4))


def test_named_grasps_and_unknown_grasp():
    hand = SyntheticHand()
    pinch = hand.fingertips("tip_pinch")
    assert np.linalg.norm(pinch[0] - pinch[1]) < np.linalg.norm(
        hand.fingertips("stretch")[0] - hand.fingertips("stretch")[1]
    )
    assert set(HUMAN_GRASPS) >= {"stretch", "contract", "tip_pinch", "power"}
    with pytest.raises(UnknownNameError, match="tip_pinch"):
        grasp_flexion("tip_pinc")


def test_tremor_is_bounded_deterministic_and_time_varying():
    clean = SyntheticHand().fingertips(0.5)
    shaky = SyntheticHand(tremor_m=0.001, seed=3)
    a, b = shaky.fingertips(0.5, t=0.0), shaky.fingertips(0.5, t=0.013)
    assert np.abs(a - clean).max() <= 0.001 + 1e-12
    assert not np.allclose(a, b)
    np.testing.assert_allclose(SyntheticHand(tremor_m=0.001, seed=3).fingertips(0.5, t=0.013), b)


def test_calibration_error_is_a_fixed_offset():
    biased = SyntheticHand(calibration_error_m=0.003, seed=5)
    clean = SyntheticHand()
    offset0 = biased.fingertips(0.0) - clean.fingertips(0.0)
    offset1 = biased.fingertips(1.0) - clean.fingertips(1.0)
    np.testing.assert_allclose(offset0, offset1)
    assert np.abs(offset0).max() > 1e-4


def test_input_follows_its_script_on_the_injected_clock():
    now = [100.0]
    source = SyntheticHandInput(calibration_script(0.5, 0.5), clock=lambda: now[0])
    assert source.latest() is None and source.status().stale
    source.start()
    stretched = source.latest()
    now[0] += 1.5
    contracted = source.latest()
    assert stretched is not None and contracted is not None
    np.testing.assert_allclose(stretched.hand("right"), SyntheticHand().fingertips(0.0))
    np.testing.assert_allclose(contracted.hand("right"), SyntheticHand().fingertips(1.0))
    assert contracted.timestamp == pytest.approx(1.5)


def test_synthetic_stream_shapes():
    frames = synthetic_stream(5, rate_hz=50)
    assert [f.timestamp for f in frames] == pytest.approx([0, 0.02, 0.04, 0.06, 0.08])
    assert all(f.tips.shape == (2, 5, 3) and f.valid.all() for f in frames)


def test_thumb_abduction_swings_only_the_thumb_towards_the_palm_side_and_keeps_its_bones():
    hand = SyntheticHand(side="right")
    for flexion in (0.0, 0.5, 0.9):
        flat, opened = hand.keypoints(flexion), hand.keypoints(flexion, thumb_abduction=np.radians(40))
        np.testing.assert_allclose(opened[5:], flat[5:])  # the long fingers do not move
        assert np.linalg.norm(opened[4] - flat[4]) > 0.04  # the thumb tip swings several cm
        if flexion <= 0.5:
            assert opened[4, 2] < flat[4, 2] - 0.02  # out on the palm side (-z), where an object is
        bones = lambda k: np.linalg.norm(np.diff(k[[1, 2, 3, 4]], axis=0), axis=1)  # noqa: E731
        np.testing.assert_allclose(bones(opened), bones(flat))
    np.testing.assert_allclose(hand.keypoints(0.3, thumb_abduction=0.0), hand.keypoints(0.3))
    left = SyntheticHand(side="left")
    np.testing.assert_allclose(left.fingertips(0.4, thumb_abduction=0.6), hand.fingertips(0.4, thumb_abduction=0.6)
                               * [1, -1, 1])
    with pytest.raises(TypeteleError, match="finite angle"):
        hand.fingertips(0.0, thumb_abduction=float("nan"))
