"""Slots, device threads, command parsing and the plan runner on their own."""

from __future__ import annotations

import pytest

from typetele.errors import TypeteleError, UnknownNameError
from typetele.retrieval.plan import build_plan
from typetele.teleop.commands import CommandParser, CommandQueue
from typetele.teleop.plan_runner import PlanRunner
from typetele.teleop.slots import DeviceThread
from typetele.voice.grammar import CommandGrammar


class Sample:
    def __init__(self, timestamp):
        self.timestamp = timestamp


def test_device_thread_reports_new_stale_and_dead():
    now = [0.0]
    values = iter([Sample(0.0), Sample(0.0), Sample(0.1)])

    def read():
        value = next(values, None)
        if value is None:
            raise OSError("unplugged")
        return value

    device = DeviceThread("glove", read, timeout_s=0.25, clock=lambda: now[0])
    assert device.health().state == "waiting"
    assert device.poll() and not device.poll(), "a repeated timestamp is not a new sample"
    now[0] = 0.1
    assert device.poll() and device.slot.get().seq == 2
    now[0] = 0.5
    assert device.health().state == "stale"
    assert not device.poll()
    health = device.health()
    assert health.state == "dead" and "unplugged" in health.error
    assert not device.poll(), "a dead device is not read again"


class FakeMapper:
    def __init__(self):
        self.set = []

    def set_type(self, type_id):
        self.set.append(type_id)


@pytest.fixture(scope="module")
def parser(library):
    return CommandParser(CommandGrammar(library))


def test_text_and_keys_become_commands(parser):
    queue = CommandQueue(parser)
    queue.push_text("Switch left to tip pinch.")
    queue.push_text("please start recording")
    queue.push_key("n")
    queue.push_key(" ")
    assert queue.push_text("switch left to nothing at all please") is None
    commands = queue.drain()
    assert [c.kind for c in commands] == ["switch", "record_start", "next", "stop"]
    assert (commands[0].side, commands[0].type_id) == ("left", "tip_pinch")
    assert commands[2].source == "key" and queue.drain() == []
    assert len(queue.rejected) == 1
    with pytest.raises(UnknownNameError, match="Valid"):
        queue.push_key("x")


def test_plan_runner_applies_steps_switches_and_bimanual_types(library):
    plan = build_plan("t", "test", [("a", None, "power_sphere_grasp"), ("b", "tip_pinch", None)], library)
    mappers = {"left": FakeMapper(), "right": FakeMapper()}
    runner = PlanRunner(plan, mappers, library)
    assert runner.types == {"left": None, "right": "power_sphere_grasp"}
    runner.next()
    assert runner.types == {"left": "tip_pinch", "right": "power_sphere_grasp"}
    assert runner.next() == [] and runner.index == 1
    changes = runner.switch("left", "handover")
    assert {c.side for c in changes} == {"left", "right"}, "a bimanual type takes both hands"
    assert mappers["right"].set == ["power_sphere_grasp", "handover"]
    runner.previous()
    assert runner.types["right"] == "power_sphere_grasp" and runner.types["left"] == "handover"
    with pytest.raises(UnknownNameError):
        runner.switch("left", "tip_pinc")
    only_right = PlanRunner(plan, {"right": FakeMapper()}, library)
    with pytest.raises(TypeteleError, match="drives"):
        only_right.switch("left", "tip_pinch")
