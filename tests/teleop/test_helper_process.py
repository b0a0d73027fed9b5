"""The live session's helper process: a real spawned child answering over a real pipe."""

from __future__ import annotations

import numpy as np
import pytest

from typetele.teleop.helper_process import HelperError, HelperProcess


@pytest.fixture
def helper():
    process = HelperProcess()
    process.start()
    yield process
    process.stop()


def test_it_answers_and_reports_a_bad_request(helper, library):
    assert helper.call("ping") == "pong"
    with pytest.raises(HelperError, match="unknown request 'fly'"):
        helper.call("fly")
    with pytest.raises(HelperError, match="thumbnail failed in the helper process: UnknownNameError"):
        helper.thumbnail("no_such_type", "right")
    assert helper.call("ping") == "pong", "a failed request leaves it serving"


def test_a_dead_helper_is_an_error_not_a_hang(helper):
    assert helper.call("ping") == "pong"
    helper._process.kill()
    helper._process.wait(5)
    with pytest.raises(HelperError, match=r"not running|died"):
        helper.call("ping")


def test_stop_ends_a_busy_helper_and_frees_the_waiting_caller(helper):
    import threading

    outcome: list[BaseException | object] = []

    def ask() -> None:
        try:
            outcome.append(helper.thumbnail("tip_pinch", "right"))  # seconds of work in the child
        except HelperError as exc:
            outcome.append(exc)

    caller = threading.Thread(target=ask)
    caller.start()
    helper.stop(timeout_s=2.0)
    caller.join(10)
    assert not caller.is_alive() and len(outcome) == 1
    assert not helper.running


@pytest.mark.slow
def test_it_plans_ranks_and_draws_in_the_child(helper, library):
    plan = helper.plan("pick up the tennis ball and put it in the basket", library)
    assert plan.steps and plan.backend == "offline"
    ranked = helper.rank("grasp the tennis ball", "power_sphere_grasp", 5)
    assert ranked[0] == "power_sphere_grasp" and len(ranked) == 5 and len(set(ranked)) == 5
    image = helper.thumbnail("tip_pinch", "left", 64)
    assert image.shape == (64, 128, 3) and image.dtype == np.uint8 and image.std() > 5
