"""The robot side of a session: two arms, two hands, a camera, and (in simulation) the physics.

A :class:`Rig` is what the session drives; :class:`SimRig` builds one on a task's
simulated scene. Real drivers (Kortex, Dynamixel, RealSense) fill the same fields
with ``advance=None``: their world moves on its own.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from typetele.control.safety import WorkspaceBox
from typetele.core.drivers import ArmDriver, Camera, HandDriver
from typetele.core.pose import Pose
from typetele.robots.fingers import SIDES, Side

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class Rig:
    """The devices a session commands.

    Attributes:
        arms: side -> Cartesian-twist arm driver (poses in its base frame).
        hands: side -> PD hand driver.
        hand_limits: side -> (n_joints, 2) rad joint limits.
        world_T_base: side -> the arm's base in the world.
        camera: the RGB-D camera, or ``None``.
        camera_inline: read the camera on the main loop's thread (a simulated camera
            renders with the simulation's GL context), not on a device thread.
        advance: moves the world on by the given seconds (simulation); ``None`` for hardware.
        clock: the rig's own time, s (simulated time), or ``None`` for wall time.
        workspace: side -> the box (that arm's base frame, m) its palm targets are clamped
            into: the rig's configuration (a real rig measures its table and reach; the
            simulated rig uses :func:`~typetele.sim.workspace.table_workspace`). ``None``: the
            session falls back to the simulated table's box and says so.
    """

    arms: Mapping[str, ArmDriver]
    hands: Mapping[str, HandDriver]
    hand_limits: Mapping[str, FloatArray]
    world_T_base: Mapping[str, Pose]
    camera: Camera | None = None
    camera_inline: bool = False
    advance: Callable[[float], None] | None = None
    clock: Callable[[], float] | None = None
    workspace: Mapping[str, WorkspaceBox] | None = None

    def world_T_palm(self, side: Side) -> Pose:
        """Measured palm pose of ``side`` in the world."""
        return self.world_T_base[side].compose(self.arms[side].read_pose())


class SimRig:
    """A :class:`Rig` on the simulated bimanual scene of one task.

    Args:
        task: a task from :mod:`typetele.sim.tasks` (``None``: the bare robot).
        camera: render RGB-D frames (EGL, offscreen).
        width, height: camera image size, px.
        fast_render: render the camera's fast way: one draw for RGB and depth, no shadows,
            reflections or multisampling, meshes simplified to 4 mm (depth within 1 mm at 98%
            of pixels; see :class:`~typetele.sim.camera.SimCamera`).
    """

    def __init__(self, task: object | None = None, *, camera: bool = True, width: int = 640,
                 height: int = 480, fast_render: bool = False, hand: str = "leap") -> None:
        from typetele.sim.workspace import table_workspaces
        from typetele.sim.world import World

        self.task = task
        self.hand = hand
        self.world = World.create(extras=getattr(task, "build", None), tick=getattr(task, "tick", None), hand=hand)
        self._camera = None
        if camera:
            from typetele.sim.camera import SimCamera

            # the camera's fast mode leaves the model alone (scene flags, its own mesh copy)
            self._camera = SimCamera(self.world.model, self.world.data, width=width, height=height,
                                     clock=lambda: self.world.time, quality=not fast_render)
        self.rig = Rig(
            arms=dict(self.world.arms),  # type: ignore[arg-type]
            hands=dict(self.world.hands),  # type: ignore[arg-type]
            hand_limits={s: self.world.hands[s].limits for s in SIDES},  # type: ignore[attr-defined]
            world_T_base={s: self.world.arms[s].world_T_base for s in SIDES},  # type: ignore[attr-defined]
            camera=self._camera,
            camera_inline=True,
            advance=self.advance,
            clock=lambda: self.world.time,
            workspace=table_workspaces(),
        )

    def reset(self, seed: int) -> None:
        """Arms home, hands open, the task's objects placed with ``seed``."""
        rng = np.random.default_rng(seed)
        reset = getattr(self.task, "reset", None)
        self.world.reset(settle=(lambda m, d: reset(m, d, rng)) if reset is not None else None)

    def advance(self, dt: float) -> None:
        """Step physics by ``dt`` s (rounded to whole physics steps, at least one)."""
        self.world.step(max(1, round(dt / self.world.model.opt.timestep)))

    @property
    def time(self) -> float:
        return self.world.time

    def success(self) -> bool:
        """Whether the task's success check holds now (``False`` without a task)."""
        if self.task is None:
            return False
        return bool(self.task.success(self.world.model, self.world.data))  # type: ignore[attr-defined]

    def close(self) -> None:
        if self._camera is not None:
            self._camera.close()
            self._camera = None
