import numpy as np
import pytest

from typetele.devices import HandFrame, SyntheticHand, synthetic_stream
from typetele.mapping import HandMapper
from typetele.mapping.retargeting import VectorRetargetingMapper, palm_R_wrist
from typetele.robots import load_hand


@pytest.fixture(scope="module")
def baseline() -> VectorRetargetingMapper:
    return VectorRetargetingMapper()


def test_baseline_returns_finite_targets_within_limits_in_model_order(baseline):
    assert isinstance(baseline, HandMapper)
    for side in ("left", "right"):
        assert baseline.joint_names(side) == load_hand(f"leap_{side}").joint_names
    baseline.reset()
    for frame in synthetic_stream(15, tremor_m=0.001):
        out = baseline.map(frame)
        assert out.q.shape == (32,) and np.all(np.isfinite(out.q))
        for side in ("left", "right"):
            limits = load_hand(f"leap_{side}").joint_limits
            q = out.hand(side)
            assert np.all(q >= limits[:, 0]) and np.all(q <= limits[:, 1])


def test_baseline_closes_the_fingers_when_the_human_does(baseline):
    def settle(flexion: float) -> np.ndarray:
        baseline.reset()
        right, left = SyntheticHand().fingertips(flexion), SyntheticHand(side="left").fingertips(flexion)
        f = HandFrame.from_hands(0.0, right=right, left=left)
        for _ in range(25):
            out = baseline.map(f)
        return out.hand("right")

    from typetele.kinematics import FingertipFK

    fk = FingertipFK(load_hand("leap_right"))
    reach_open = np.linalg.norm(fk.positions(settle(0.0)), axis=1)[1:]  # index, middle, ring
    reach_fist = np.linalg.norm(fk.positions(settle(1.0)), axis=1)[1:]
    assert np.all(reach_fist < reach_open - 0.01)


def test_palm_rotation_is_proper_and_mirrors_between_hands():
    right, left = palm_R_wrist(load_hand("leap_right")), palm_R_wrist(load_hand("leap_left"))
    for r in (right, left):
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(r) == pytest.approx(1.0)
    mirror = np.diag([1.0, -1.0, 1.0])
    np.testing.assert_allclose(left, mirror @ right @ mirror, atol=1e-9)
    assert right[0, 0] > 0.9  # LEAP fingers point along the human's distal axis
