"""Fakes for session tests: in-memory arms and hands on a stepped clock, a recording recorder, test inputs."""

from __future__ import annotations

import threading
from typing import Any

import numpy as np
import pytest

from typetele.devices.hand_input import HandFrame
from typetele.devices.robot import Pose
from typetele.devices.synthetic_hand import SyntheticHand
from typetele.devices.wrist_input import WristFrame
from typetele.library import TypeLibrary
from typetele.mapping.calibration import Calibration, HandCalibration
from typetele.retrieval.plan import build_plan
from typetele.robots.hands import load_hand
from typetele.teleop.rig import Rig
from typetele.teleop.session import Session, SessionConfig, type_mappers

SIDES = ("left", "right")


class StepClock:
    """Simulated seconds, moved on only by the rig's ``advance``."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


class FakeArm:
    """An arm that integrates the commanded twist (translation only) when the rig advances."""

    def __init__(self, pos: np.ndarray) -> None:
        self.pose = Pose(pos, [1, 0, 0, 0])
        self.twist = np.zeros(6)
        self.sent: list[np.ndarray] = []

    def send_twist(self, linear: np.ndarray, angular: np.ndarray) -> None:
        self.twist = np.concatenate([linear, angular])
        self.sent.append(self.twist.copy())

    def read_pose(self) -> Pose:
        return self.pose

    def advance(self, dt: float) -> None:
        self.pose = Pose(self.pose.pos + self.twist[:3] * dt, self.pose.quat)


class FakeHand:
    """A hand whose joints follow the command exactly; remembers every command."""

    def __init__(self, side: str) -> None:
        model = load_hand(f"leap_{side}")
        self.joint_names = model.joint_names
        self.limits = model.joint_limits
        self.q = np.zeros(len(self.joint_names))
        self.commands: list[np.ndarray] = []

    def command(self, q: np.ndarray) -> None:
        self.q = np.asarray(q, dtype=np.float64).copy()
        self.commands.append(self.q.copy())

    def read_joints(self) -> np.ndarray:
        return self.q.copy()

    def read_effort(self) -> np.ndarray:
        return np.zeros_like(self.q)


class FakeRig:
    def __init__(self) -> None:
        self.clock = StepClock()
        self.arms = {s: FakeArm(np.array([0.4, 0.0, 0.3])) for s in SIDES}
        self.hands = {s: FakeHand(s) for s in SIDES}
        self.rig = Rig(arms=self.arms, hands=self.hands, hand_limits={s: h.limits for s, h in self.hands.items()},
                       world_T_base={s: Pose.identity() for s in SIDES}, advance=self.advance, clock=self.clock)

    def advance(self, dt: float) -> None:
        for arm in self.arms.values():
            arm.advance(dt)
        self.clock.t += dt


class Glove:
    """Hand input: both synthetic hands at a flexion the test sets; optionally blocks or dies."""

    def __init__(self, clock: StepClock, hands: dict[str, SyntheticHand]) -> None:
        self.clock, self.hands = clock, hands
        self.flexion = 0.0
        self.block: threading.Event | None = None
        self.calls = 0

    def start(self) -> None: ...

    def stop(self) -> None: ...

    def latest(self) -> HandFrame:
        self.calls += 1
        if self.block is not None:
            self.block.wait()
        return HandFrame.from_hands(self.clock(), left=self.hands["left"].fingertips(self.flexion),
                                    right=self.hands["right"].fingertips(self.flexion))

    def status(self) -> Any: ...


class Wrists:
    """Wrist input holding fixed targets; ``die_at`` (s) makes every later read raise."""

    def __init__(self, clock: StepClock, target: Pose) -> None:
        self.clock, self.target = clock, target
        self.die_at: float | None = None

    def start(self) -> None: ...

    def stop(self) -> None: ...

    def latest(self) -> WristFrame:
        if self.die_at is not None and self.clock() >= self.die_at:
            raise ConnectionError("controller disconnected")
        return WristFrame(left=self.target, right=self.target, timestamp=self.clock())

    def status(self) -> Any: ...


class FakeRecorder:
    """Records episode calls and samples the session's sources on every poll."""

    def __init__(self, sources: Any) -> None:
        self.sources = sources
        self.calls: list[str] = []
        self.frames: list[tuple[float, np.ndarray, np.ndarray, tuple]] = []
        self.open = False

    def start_episode(self) -> None:
        self.calls.append("start")
        self.open = True

    def end_episode(self) -> int:
        self.calls.append("end")
        self.open = False
        return 0

    def discard_episode(self) -> int:
        self.calls.append("discard")
        self.open = False
        return len(self.frames)

    def status(self) -> Any:
        class S:
            episode_frames = len(self.frames)

        return S()

    def poll(self, t: float) -> bool:
        assert self.open
        self.frames.append((t, self.sources.state(), self.sources.action(), self.sources.types()))
        return True


@pytest.fixture(scope="session")
def library() -> TypeLibrary:
    return TypeLibrary.load()


@pytest.fixture(scope="session")
def human_hands() -> dict[str, SyntheticHand]:
    return {s: SyntheticHand(side=s, seed=i) for i, s in enumerate(SIDES)}


@pytest.fixture(scope="session")
def calibration(human_hands: dict[str, SyntheticHand]) -> Calibration:
    return Calibration(operator="tester", hands={
        s: HandCalibration(stretch=h.fingertips(0.0), contract=h.fingertips(1.0)) for s, h in human_hands.items()})


@pytest.fixture
def fake_inputs(human_hands):
    """``fake_inputs(clock) -> (glove, wrists)``: the fake hand and wrist inputs on another rig's clock."""
    return lambda clock: (Glove(clock, human_hands), Wrists(clock, Pose([0.4, 0.0, 0.3], [1, 0, 0, 0])))


@pytest.fixture
def make_session(library, calibration, human_hands):
    """``make_session(**config) -> (session, rig, glove, wrists, recorder box)`` on fake devices."""

    def make(steps=(("grasp the ball", None, "power_sphere_grasp"), ("pinch", "tripod_pinch", "tripod_pinch")),
             target=None, planner=None, **config):
        target = target or Pose([0.4, 0.0, 0.3], [1, 0, 0, 0])
        fake = FakeRig()
        glove = Glove(fake.clock, human_hands)
        wrists = Wrists(fake.clock, target)
        plan = build_plan("test task", "test", steps, library)
        box: dict[str, FakeRecorder] = {}

        def recorder(sources):
            box["recorder"] = FakeRecorder(sources)
            return box["recorder"]

        session = Session(SessionConfig.simulated(**config), rig=fake.rig, hand_input=glove, wrist_input=wrists,
                          mappers=type_mappers(library, calibration, clock=fake.clock), plan=plan, library=library,
                          recorder=recorder, planner=planner)
        return session, fake, glove, wrists, box

    return make
