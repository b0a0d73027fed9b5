"""Small frames for recording tests."""

from __future__ import annotations

import numpy as np
import pytest

from typetele.record.frame import RecordFrame

H, W, N = 24, 32, 64


def make_frame(i: int, *, episode: int = 0, rgb: bool = True, types=("tip_pinch", None)) -> RecordFrame:
    """Frame ``i`` of ``episode`` whose values encode (episode, i), so readers can check where rows landed."""
    rng = np.random.default_rng(1000 * episode + i)
    image = rng.integers(0, 255, (H, W, 3), dtype=np.uint8) if rgb else None
    state = np.full(44, episode * 1000 + i, dtype=np.float32)
    return RecordFrame(point_cloud=rng.random((N, 3)), state=state, action=-state, types=types,
                       timestamp=i / 15.0, rgb=image)


@pytest.fixture
def frame_factory():
    return make_frame
