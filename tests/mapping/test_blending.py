import numpy as np
import pytest

from typetele.devices import HandFrame
from typetele.mapping import InterpolationMapper
from typetele.mapping.blending import RatioSmoother, StepLimiter, TypeBlend


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_type_switch_blends_without_jumps_and_arrives(library, calibration, hands):
    clock = Clock()
    mapper = InterpolationMapper(
        library, calibration, type_id="power_grasp", blend_s=0.5, max_step_rad=0.02, clock=clock
    )
    f = HandFrame.from_hands(0.0, left=hands["left"].fingertips(0.5), right=hands["right"].fingertips(0.5))
    previous = mapper.map(f).q
    mapper.set_type("hook_grasp")  # a very different posture
    target = None
    for _ in range(200):
        clock.t += 0.01
        q = mapper.map(f).q
        assert np.abs(q - previous).max() <= 0.02 + 1e-12
        previous = q
    fresh = InterpolationMapper(library, calibration, type_id="hook_grasp", max_step_rad=None)
    target = fresh.map(f).q
    np.testing.assert_allclose(previous, target, atol=1e-9)


def test_blend_without_step_limit_is_a_linear_crossfade(library, calibration, hands):
    clock = Clock()
    mapper = InterpolationMapper(
        library, calibration, type_id="power_grasp", blend_s=1.0, max_step_rad=None, clock=clock
    )
    f = HandFrame.from_hands(0.0, left=hands["left"].fingertips(0.3), right=hands["right"].fingertips(0.3))
    old = mapper.map(f).q
    new = InterpolationMapper(library, calibration, type_id="hook_grasp", max_step_rad=None).map(f).q
    mapper.set_type("hook_grasp")
    clock.t = 0.25
    np.testing.assert_allclose(mapper.map(f).q, old + 0.25 * (new - old))
    clock.t = 1.5
    np.testing.assert_allclose(mapper.map(f).q, new)


def test_step_limit_is_off_in_steady_state_unless_asked(library, calibration, hands):
    opened = HandFrame.from_hands(0.0, left=hands["left"].fingertips(0.0), right=hands["right"].fingertips(0.0))
    closed = HandFrame.from_hands(0.0, left=hands["left"].fingertips(1.0), right=hands["right"].fingertips(1.0))
    free = InterpolationMapper(library, calibration, type_id="power_grasp", max_step_rad=0.01)
    free.map(opened)
    assert np.abs(free.map(closed).q - free.map(opened).q).max() > 0.1
    limited = InterpolationMapper(library, calibration, type_id="power_grasp", max_step_rad=0.01, limit_always=True)
    a = limited.map(opened).q
    assert np.abs(limited.map(closed).q - a).max() <= 0.01 + 1e-12


def test_per_finger_smoothing(library, calibration, hands):
    alpha = np.array([1.0, 0.5, 0.5, 0.5, 0.5])  # thumb unsmoothed
    mapper = InterpolationMapper(library, calibration, type_id="power_grasp", smoothing=alpha)
    mapper.map(HandFrame.from_hands(0.0, left=hands["left"].fingertips(0.0), right=hands["right"].fingertips(0.0)))
    r = mapper.map(
        HandFrame.from_hands(0.0, left=hands["left"].fingertips(1.0), right=hands["right"].fingertips(1.0))
    ).ratios
    np.testing.assert_allclose(r[:, 0], 1.0)
    np.testing.assert_allclose(r[:, 1:], 0.5)


def test_building_blocks_validate_and_behave():
    blend = TypeBlend(2.0)
    assert blend.weight(5.0) == 1.0 and not blend.active
    blend.begin(1.0)
    assert blend.weight(2.0) == pytest.approx(0.5) and blend.active
    limiter = StepLimiter(0.1)
    np.testing.assert_allclose(limiter(np.array([1.0])), [1.0])
    np.testing.assert_allclose(limiter(np.array([0.0])), [0.9])
    with pytest.raises(Exception, match="max step"):
        StepLimiter(0.0)
    with pytest.raises(Exception, match="alpha"):
        RatioSmoother(1.5)
    with pytest.raises(Exception, match="blend duration"):
        TypeBlend(-1.0)
