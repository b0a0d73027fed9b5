"""The network's form of the wrist orientations: the 6-D columns turn back into the recorded rotations."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from typetele.policy.errors import PolicyError
from typetele.policy.wrist_rotation import decode, encode, policy_dim


def _recorded(count: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1.0, 1.0, (count, 44))
    x[:, 3:6] = Rotation.random(count, random_state=seed).as_rotvec()
    x[:, 9:12] = Rotation.random(count, random_state=seed + 1).as_rotvec()
    x[0, 3:6] = [np.pi - 1e-4, 0.0, 0.0]  # at the wrap
    return x.astype(np.float32)


def _same_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (Rotation.from_rotvec(a).inv() * Rotation.from_rotvec(b)).magnitude()


def test_the_6d_form_gives_back_every_recorded_orientation_position_and_joint() -> None:
    recorded = _recorded(200, 0)
    features = encode(recorded, "6d")
    assert features.shape == (200, policy_dim("6d")) == (200, 50)
    back = decode(features, "6d")
    assert back.shape == (200, 44)
    for part in (slice(0, 3), slice(6, 9), slice(12, 44)):
        np.testing.assert_allclose(back[:, part], recorded[:, part], atol=1e-6)
    for part in (slice(3, 6), slice(9, 12)):
        assert _same_rotation(back[:, part], recorded[:, part]).max() < 1e-3


def test_a_turn_across_the_half_turn_is_continuous_in_the_6d_form() -> None:
    angles = np.linspace(3.0, 3.3, 31)
    rotvecs = np.stack([np.where(angles <= np.pi, angles, angles - 2 * np.pi), np.zeros(31), np.zeros(31)], axis=1)
    recorded = np.zeros((31, 44), np.float32)
    recorded[:, 3:6] = rotvecs
    assert np.abs(np.diff(recorded[:, 3])).max() > 6.0  # the rotation vector jumps
    assert np.abs(np.diff(encode(recorded, "6d"), axis=0)).max() < 0.02  # its columns do not


def test_predicted_columns_off_the_rotations_are_made_orthonormal() -> None:
    features = encode(_recorded(50, 3), "6d")
    noisy = features.copy()
    noisy[:, 3:9] *= 1.3  # longer columns, the same directions
    noisy[:, 6:9] += 0.05 * noisy[:, 3:6]  # and the second leaning towards the first
    back = decode(noisy, "6d")
    assert _same_rotation(back[:, 3:6], decode(features, "6d")[:, 3:6]).max() < 0.1
    degenerate = features[:2].copy()
    degenerate[0, 3:6] = 0.0  # no first column
    degenerate[1, 6:9] = degenerate[1, 3:6]  # parallel columns
    assert np.isnan(decode(degenerate, "6d")[:, 3:6]).all()  # no rotation: the rollout stops the robot


def test_rotation_vectors_pass_unchanged_and_bad_sizes_are_refused() -> None:
    recorded = _recorded(5, 4)
    np.testing.assert_array_equal(decode(encode(recorded, "rotvec"), "rotvec"), recorded)
    with pytest.raises(PolicyError, match="expected 44 values per frame"):
        encode(np.zeros((3, 43)), "6d")
    with pytest.raises(PolicyError, match="expected 50 values per frame"):
        decode(np.zeros((3, 44)), "6d")
    with pytest.raises(PolicyError, match="'quat' is not one of rotvec, 6d"):
        encode(recorded, "quat")
